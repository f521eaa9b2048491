#!/usr/bin/env python3
"""Time the compilation of tests/one_tu_test.cpp (the whole library from the umbrella) against a budget.

    python3 scripts/time_one_tu.py --cxx clang++ --out DIR [--budget 120] [--src tests/one_tu_test.cpp] -- <flags>

Compiles to an object (-c) once, single job, and prints the wall time. With Clang it adds
-ftime-trace and lists where the front end spent its time (the slowest headers and templates), so
a regression can be traced to its header. Prints "one-TU compile: <s> s with <cxx> (budget <b> s)"
and exits 1 if the compile fails or takes longer than the budget.
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def summarise_trace(path: str, top: int = 8) -> None:
    try:
        with open(path) as f:
            events = json.load(f).get("traceEvents", [])
    except (OSError, ValueError):
        return
    totals = {e["name"]: e.get("dur", 0) / 1e6 for e in events if e.get("name", "").startswith("Total ")}
    for key in ("Total Frontend", "Total Source", "Total InstantiateClass", "Total InstantiateFunction", "Total Backend"):
        if key in totals:
            print(f"  {key[6:]:<22} {totals[key]:7.2f} s")
    for kind in ("Source", "InstantiateClass", "InstantiateFunction"):
        rows = [(e.get("dur", 0) / 1e6, e.get("args", {}).get("detail", "?")) for e in events
                if e.get("name") == kind and e.get("ph") == "X"]
        rows.sort(reverse=True)
        if rows:
            print(f"  slowest {kind}:")
            for dur, detail in rows[:top]:
                detail = os.path.relpath(detail, ROOT) if detail.startswith(ROOT) else detail
                print(f"    {dur:6.2f} s  {detail[:140]}")


def main() -> int:
    argv = sys.argv[1:]
    flags = []
    if "--" in argv:
        i = argv.index("--")
        argv, flags = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser()
    ap.add_argument("--cxx", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--budget", type=float, default=120.0)
    ap.add_argument("--src", default=os.path.join(ROOT, "tests", "one_tu_test.cpp"))
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    obj = os.path.join(args.out, "one_tu_test.o")
    clang = "clang" in os.path.basename(args.cxx)
    cmd = [args.cxx, *flags, *(["-ftime-trace"] if clang else []), "-c", args.src, "-o", obj]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        print(p.stdout + p.stderr)
        print(f"one-TU compile: FAILED with {args.cxx} after {wall:.1f} s")
        return 1
    if p.stderr.strip():
        print(p.stderr.strip())
    print(f"one-TU compile: {wall:.1f} s with {args.cxx} (budget {args.budget:g} s)")
    if clang:
        summarise_trace(os.path.splitext(obj)[0] + ".json")
    if wall > args.budget:
        print(f"one-TU compile: over budget by {wall - args.budget:.1f} s: find the slow header above")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
