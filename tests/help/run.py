#!/usr/bin/env python3
"""Checks a program's --help: exit status 0 and a help text that names the options.

  run.py example PROGRAM   the examples (examples/cli.hpp): the text lists "--key=default" options,
                           "usage:" and "example:"; a near miss of the first option exits non-zero
                           with the parser's did-you-mean message, and so does a stray argument
  run.py bench PROGRAM     the benches (bench/bench.hpp): the text has a "usage:" line

Every run has a timeout: a program that ignored --help would start its real work.
"""
import re
import subprocess
import sys


def run(args):
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        sys.exit(f"help check: {' '.join(args)} did not finish in 60 s (did it start working instead?)")


def fail(msg, r):
    sys.exit(f"help check: {msg}\n--- stdout\n{r.stdout}\n--- stderr\n{r.stderr}")


def main():
    if len(sys.argv) != 3 or sys.argv[1] not in ("example", "bench"):
        sys.exit(__doc__)
    kind, prog = sys.argv[1], sys.argv[2]
    r = run([prog, "--help"])
    if r.returncode != 0:
        fail(f"{prog} --help exited {r.returncode}", r)
    if "usage:" not in r.stdout:
        fail(f"{prog} --help prints no usage line", r)
    if kind == "bench":
        return
    options = re.findall(r"^  --([A-Za-z0-9_.\-]+)=\S*", r.stdout, re.M)
    if not options or "example:" not in r.stdout:
        fail(f"{prog} --help lists no --key=default options or no example", r)
    key = options[0]
    bad = run([prog, f"--{key}x=1"])
    if bad.returncode == 0 or f"did you mean '{key}'" not in bad.stderr:
        fail(f"{prog} --{key}x=1 should exit non-zero with \"did you mean '{key}'\" (exit {bad.returncode})", bad)
    stray = run([prog, "stray-argument"])
    if stray.returncode == 0 or "stray-argument" not in stray.stderr:
        fail(f"{prog} stray-argument should exit non-zero naming the argument (exit {stray.returncode})", stray)
    print(f"{prog}: --help lists {len(options)} options; --{key}x and a stray argument are refused")


if __name__ == "__main__":
    main()
