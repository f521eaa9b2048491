#!/usr/bin/env python3
"""Compile time of every example and of one program per net, with GCC and Clang: what a user waits for.

    python3 scripts/compile_times.py [--cxx g++ --cxx clang++] [--opt -O3] [--repeat 1] [--only NAME]
                                     [--out results/compile_times]

Each program is compiled and linked alone, one job at a time, with the flags CMake gives the examples
(-std=c++20 <opt> -march=native -DNDEBUG, the warnings left out), and timed by the compiler's CPU time
(user + system of the compiler and linker processes, from getrusage: other jobs on a shared machine
do not inflate it much) and peak memory. The one-net programs are bench/compile/one_net.cpp with
PARALLAX_NET set: a net at the CPU preset, 64x64, with safetensors load/save and training steps.
Writes <out>.md (a table with the targets) and <out>.json, and prints the table.
Targets (issue 13): examples/pipeline.cpp <= 30 s, a one-net program <= 20 s of CPU.
"""
import argparse
import datetime
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
NETS = ["cnn_ed", "cnn_unet", "swin_ed", "swin_unet"]
TARGETS = {"pipeline": 30.0, **{f"one_net {n}": 20.0 for n in NETS}}


def programs():
    ex = sorted(f[:-4] for f in os.listdir(os.path.join(ROOT, "examples")) if f.endswith(".cpp"))
    out = [(name, os.path.join(ROOT, "examples", name + ".cpp"), []) for name in ex]
    out += [(f"one_net {n}", os.path.join(ROOT, "bench", "compile", "one_net.cpp"), [f"-DPARALLAX_NET={n}"]) for n in NETS]
    return out


def include_flags():
    flags = ["-I" + os.path.join(ROOT, "include")]
    for pkg in ("eigen3", "stb"):
        try:
            flags += subprocess.run(["pkg-config", "--cflags", pkg], capture_output=True, text=True, check=True).stdout.split()
        except (OSError, subprocess.CalledProcessError):
            flags += {"eigen3": ["-I/usr/include/eigen3"], "stb": ["-I/usr/include/stb"]}[pkg]
    return flags


def compiler_version(cxx):
    try:
        return subprocess.run([cxx, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except OSError:
        return None


def timed(cmd):
    """Runs cmd; returns (ok, cpu seconds of the children, peak RSS in MB, wall seconds, output)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    # ru_maxrss of the children is the largest any child has reached: each measurement runs in its
    # own python process (--child), so this is that compile's peak.
    return p.returncode == 0, cpu, after.ru_maxrss / 1024.0, wall, p.stdout + p.stderr


def measure_one(cxx, src, extra, opt, out_dir):
    exe = os.path.join(out_dir, "a.out")
    cmd = [cxx, "-std=c++20", opt, "-march=native", "-DNDEBUG", *include_flags(), *extra, src, "-o", exe, "-pthread"]
    ok, cpu, rss, wall, text = timed(cmd)
    return {"ok": ok, "cpu_s": round(cpu, 2), "peak_mb": round(rss), "wall_s": round(wall, 2), "error": None if ok else text[-2000:]}


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":  # one measurement in a fresh process (exact peak RSS)
        cxx, src, opt, out_dir, extra = sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6:]
        print(json.dumps(measure_one(cxx, src, extra, opt, out_dir)))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cxx", action="append", help="compilers (default: g++ and clang++, those installed)")
    ap.add_argument("--opt", default="-O3", help="optimisation flag (default -O3, what CMake gives the examples)")
    ap.add_argument("--repeat", type=int, default=1, help="compiles per program; the median is reported")
    ap.add_argument("--only", default="", help="only programs whose name contains this (the other rows of OUT.json are kept)")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "compile_times"), help="writes OUT.md and OUT.json")
    args = ap.parse_args()
    compilers = [c for c in (args.cxx or ["g++", "clang++"]) if shutil.which(c)]
    if not compilers:
        print("compile_times: no compiler found", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, src, extra in programs():
            if args.only and args.only not in name:
                continue
            row = {"program": name, "source": os.path.relpath(src, ROOT), "flags": extra, "by_compiler": {}}
            for cxx in compilers:
                runs = []
                for _ in range(max(1, args.repeat)):
                    p = subprocess.run([sys.executable, __file__, "--child", cxx, src, args.opt, tmp, *extra], capture_output=True, text=True)
                    runs.append(json.loads(p.stdout))
                runs.sort(key=lambda r: r["cpu_s"])
                r = dict(runs[len(runs) // 2], cpu_s_all=[x["cpu_s"] for x in runs])
                row["by_compiler"][cxx] = r
                status = "ok" if r["ok"] else "FAILED"
                print(f"  {name:<28} {cxx:<8} {r['cpu_s']:7.1f} s CPU {r['peak_mb']:6.0f} MB  {status}", flush=True)
            rows.append(row)
    if args.only and os.path.exists(args.out + ".json"):  # re-measured some programs: keep the others' rows
        with open(args.out + ".json") as f:
            kept = {r["program"]: r for r in json.load(f)["rows"]}
        kept.update({r["program"]: r for r in rows})
        rows = [kept[name] for name, _, _ in programs() if name in kept]
    machine = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            machine = next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), machine)
    except OSError:
        pass
    try:
        load = open("/proc/loadavg").read().split()[:3]
    except OSError:
        load = []
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    meta = {"date": datetime.date.today().isoformat(), "commit": commit, "machine": machine, "cores": os.cpu_count(),
            "load_average_at_end": load, "opt": args.opt, "compilers": {c: compiler_version(c) for c in compilers},
            "targets_cpu_s": TARGETS}

    with open(args.out + ".json", "w") as f:
        json.dump({"meta": meta, "rows": rows}, f, indent=1)
    md = [f"# Compile times ({args.opt} -march=native, one job, CPU seconds of the compiler and linker)", "",
          f"Measured by `python3 scripts/compile_times.py` on {meta['date']} at {commit}: {machine}, {meta['cores']} cores, "
          f"load average {' '.join(load)} at the end (CPU time: less sensitive to other jobs than wall time, not immune). "
          + "; ".join(f"{c}: {v}" for c, v in meta["compilers"].items()) + ".", "",
          "| program | " + " | ".join(f"{c} CPU s | {c} peak MB" for c in compilers) + " | target |",
          "|---|" + "---:|---:|" * len(compilers) + "---|"]
    md.insert(3, "Median of the compiles made; the range in brackets where a program was compiled more than once (`--repeat`).")
    for row in rows:
        cells = []
        for c in compilers:
            r = row["by_compiler"][c]
            spread = r.get("cpu_s_all", [])
            cpu = f"{r['cpu_s']:.1f}" + (f" ({spread[0]:.1f}-{spread[-1]:.1f})" if len(spread) > 1 else "")
            cells += [cpu if r["ok"] else "failed", f"{r['peak_mb']:.0f}"]
        target = TARGETS.get(row["program"])
        verdict = ""
        if target:
            worst = max(row["by_compiler"][c]["cpu_s"] for c in compilers)
            verdict = f"<= {target:.0f} s: " + ("met" if worst <= target else "not met")
        md.append(f"| {row['program']} | " + " | ".join(cells) + f" | {verdict} |")
    md += ["", "one_net NAME is bench/compile/one_net.cpp with -DPARALLAX_NET=NAME: the net (CPU preset, 64x64), "
           "safetensors load and save, and view-synthesis training steps (forward, loss, backward, AdamW)."]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(md) + "\n")
    print("\n".join(md))
    return 0 if all(r["ok"] for row in rows for r in row["by_compiler"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
