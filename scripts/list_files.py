#!/usr/bin/env python3
"""Print files under a directory, one per line, sorted: Meson's stand-in for CMake's GLOB_RECURSE.

    python3 scripts/list_files.py ROOT --suffix _test.cpp [--exclude consumers --exclude compile_fail] [--relative]

Paths are relative to ROOT with --relative, otherwise ROOT joined with them. Directories named by
--exclude (any path component) and any `detail` directory with --no-detail are skipped. Meson runs
this once at configure time, so a new file needs `meson setup --reconfigure` (CMake's
CONFIGURE_DEPENDS glob notices it by itself).
"""
import argparse
import os
import sys


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("--suffix", action="append", required=True, help="file name ending, e.g. _test.cpp (repeatable)")
    ap.add_argument("--exclude", action="append", default=[], help="skip directories with this name (repeatable)")
    ap.add_argument("--no-detail", action="store_true", help="skip detail/ directories (implementation headers)")
    ap.add_argument("--skip", action="append", default=[], help="skip this relative path (repeatable)")
    ap.add_argument("--relative", action="store_true")
    ap.add_argument("--max-depth", type=int, default=-1, help="0 = only ROOT itself")
    args = ap.parse_args()

    excluded = set(args.exclude) | ({"detail"} if args.no_detail else set())
    out = []
    root = os.path.normpath(args.root)
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = os.path.relpath(dirpath, root)
        depth = 0 if rel_dir == "." else rel_dir.count(os.sep) + 1
        dirnames[:] = [d for d in dirnames if d not in excluded and not d.startswith(".")]
        if args.max_depth >= 0 and depth >= args.max_depth:
            dirnames[:] = []
        for f in filenames:
            if any(f.endswith(s) for s in args.suffix):
                rel = os.path.normpath(os.path.join(rel_dir, f))
                if rel.replace(os.sep, "/") in args.skip:
                    continue
                out.append(rel if args.relative else os.path.join(root, rel))
    for p in sorted(p.replace(os.sep, "/") for p in out):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
