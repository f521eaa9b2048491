#!/usr/bin/env python3
"""bench/python: environment steps per second from Python vs from C++ (the binding's overhead).

Both sides step the same C++ environment with the same actions and seed in the same process and
build: the C++ loop is parallax._core._cpp_step_loop / _cpp_vec_step_loop (no Python inside the
loop), the Python loop calls NavEnv.step / VecEnv.step and receives numpy observations and info
dicts. Runs alternate between the two sides so machine noise hits both; the median of --runs is
printed. Single envs are timed in thread CPU time (a loaded machine's wall time measures the other
processes), VecEnvs in wall time (they use several threads). Episode resets are not timed for the
single env (a new map each), as in bench/sim.
Usage (after building the module, see README "Python"):
  PYTHONPATH=build/python python3 bench/python/nav_env_bench.py [--steps 1000] [--runs 5] [--threads N]
"""
import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

import parallax
from parallax import _core


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def policy(steps, n, seed):
    r = np.random.default_rng(seed)  # bench/sim's policy: forward-biased, some sideways and yaw
    a = np.stack([r.uniform(0.5, 3, (steps, n)), r.uniform(-1, 1, (steps, n)), r.uniform(-0.3, 0.3, (steps, n)),
                  r.uniform(-0.5, 0.5, (steps, n))], axis=-1)
    return a.astype(np.float32)


def python_single(world, resolution, actions, seed, params):
    env = parallax.NavEnv(world=world, resolution=resolution, **params)
    env.reset(seed=seed)
    seconds = 0.0
    for a in actions:
        if env.done:
            env.reset()
        t0 = time.thread_time()  # CPU time of this thread, as the C++ loop measures
        env.step(a)
        seconds += time.thread_time() - t0
    return seconds


def python_vec(n, world, resolution, threads, actions, seed):
    envs = parallax.VecEnv(n, world=world, resolution=resolution, threads=threads)
    envs.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        envs.step(a)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1000, help="steps per timed run (single env; VecEnv: steps / n per env)")
    ap.add_argument("--runs", type=int, default=5, help="timed runs per side (median printed)")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="VecEnv threads")
    args = ap.parse_args()

    print(f"# parallax {parallax.__version__} Python binding: env steps/s from Python vs C++ (same build, same actions)")
    print(f"# {cpu_model()}, {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.2f}; "
          f"Python {platform.python_version()}, numpy {np.__version__}; median of {args.runs} runs")
    rows = []
    for world, res, params in (("indoor", 64, {}), ("indoor", 32, {}), ("indoor", 32, {"render_right": False}), ("outdoor", 64, {})):
        actions = policy(args.steps, 1, 1)[:, 0]
        py, cpp = [], []
        python_single(world, res, actions[:50], 0, params)  # warm-up: first-touch pages, caches
        for _ in range(args.runs):
            py.append(python_single(world, res, actions, 7, params))
            cpp.append(_core._cpp_step_loop(world, res, actions, 7, json.dumps(params)))
        eyes = "stereo" if params.get("render_right", True) else "left only"
        rows.append((f"NavEnv {world} {res}x{res} {eyes}, CPU time", args.steps, statistics.median(py), statistics.median(cpp)))

    n = 4 * args.threads
    vsteps = max(1, args.steps // n)
    actions = policy(vsteps, n, 2)
    py, cpp = [], []
    for _ in range(args.runs):
        py.append(python_vec(n, "indoor", 64, args.threads, actions, 9))
        cpp.append(_core._cpp_vec_step_loop(n, "indoor", 64, args.threads, actions, 9, ""))
    rows.append((f"VecEnv({n}) indoor 64x64, {args.threads} thr, wall", n * vsteps, statistics.median(py), statistics.median(cpp)))

    print(f"{'':44s} {'Python steps/s':>15s} {'C++ steps/s':>12s} {'Python/C++':>11s} {'overhead':>14s}")
    for name, count, tp, tc in rows:
        print(f"{name:44s} {count / tp:15.0f} {count / tc:12.0f} {tc / tp:10.1%} {1e6 * (tp - tc) / count:9.1f} us/step")
    print("# overhead = (Python time - C++ time) per env step: argument conversion, numpy observation and info")
    print("# assembly, GIL release/acquire; VecEnv steps are counted per env (n per call)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
