#!/usr/bin/env python3
"""Header self-containment: every public header compiles on its own, and twice in a row.

For each include/parallax/**/*.hpp (detail/ excluded: those are implementation helpers; dist/ too: it
needs <mpi.h>, and tests/dist/mpi_test.cpp includes it first, alone) a TU
    #include "parallax/<header>"
    #include "parallax/<header>"      // include guard / #pragma once works
is generated under --out and compiled with -fsyntax-only (front end only: cheap, and warnings
still fire). A header that leans on something its includer happened to include fails here.

    python3 tests/headers/run.py --cxx g++ --out BUILD/headers [-j 2] [core/shape.hpp ...] -- <flags>

With no header arguments every public header is checked. Prints one line per header and
"headers (<compiler>): N passed, M failed"; exits 1 if any failed.
"""
import argparse
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
INCLUDE = os.path.join(ROOT, "include", "parallax")


def public_headers() -> list:
    out = []
    for dirpath, dirnames, filenames in os.walk(INCLUDE):
        dirnames[:] = [d for d in dirnames if d != "detail" and not (dirpath == INCLUDE and d == "dist")]
        for f in filenames:
            if f.endswith(".hpp"):
                out.append(os.path.relpath(os.path.join(dirpath, f), INCLUDE).replace(os.sep, "/"))
    return sorted(out)


def check(cxx: str, flags: list, out_dir: str, header: str):
    tu = os.path.join(out_dir, re.sub(r"[^A-Za-z0-9_]", "_", header) + ".cpp")
    text = f'#include "parallax/{header}"\n#include "parallax/{header}"\n'
    # Rewrite only when changed, so an incremental build system sees a stable file.
    if not os.path.exists(tu) or open(tu).read() != text:
        with open(tu, "w") as f:
            f.write(text)
    cmd = [cxx, *flags, "-fsyntax-only", tu]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        return header, False, "timeout after 600 s"
    return header, p.returncode == 0, (p.stdout + p.stderr).strip()


def main() -> int:
    argv = sys.argv[1:]
    flags = []
    if "--" in argv:
        i = argv.index("--")
        argv, flags = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cxx", default=os.environ.get("CXX", "c++"))
    ap.add_argument("--out", required=True, help="folder for the generated TUs")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--list", action="store_true", help="print the public headers and exit")
    ap.add_argument("headers", nargs="*", help="paths relative to include/parallax")
    args = ap.parse_args(argv)
    if args.list:
        print("\n".join(public_headers()))
        return 0
    headers = args.headers or public_headers()
    os.makedirs(args.out, exist_ok=True)
    family = "clang" if "clang" in os.path.basename(args.cxx) else os.path.basename(args.cxx)
    passed = failed = 0
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        for header, ok, out in ex.map(lambda h: check(args.cxx, flags, args.out, h), headers):
            print(("PASS " if ok else "FAIL ") + header, flush=True)
            if out:
                print(out, flush=True)
            passed += ok
            failed += not ok
    print(f"headers ({family}): {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
