#!/usr/bin/env python3
"""Compile-fail tests: misuse of parallax must not compile, and the error must say why.

Each case tests/compile_fail/<case>.cpp compiles twice (as Eigen's ei_add_failtest does):
  1. as written: it must compile (so the case is not broken for an unrelated reason);
  2. with -DPARALLAX_SHOULD_FAIL: it must fail, and the compiler's output must contain every
     `// expect: <text>` line of the file. `// expect-gcc: <text>` and `// expect-clang: <text>`
     apply to one compiler only. Whitespace runs and typographic quotes are normalised first,
     because GCC and Clang wrap and quote differently.
Only the front end runs (-fsyntax-only): static_asserts fire during template instantiation,
which -fsyntax-only performs, so no object code is made.

    python3 tests/compile_fail/run.py --cxx g++ [CASE.cpp ...] -- -std=c++20 -Iinclude -isystem ...

With no CASE every *.cpp beside this script runs. Prints one line per case and a summary
"compile-fail: N passed, M failed"; exits 1 if any case failed.
To add a case: copy an existing one, put the misuse under `#ifdef PARALLAX_SHOULD_FAIL`, and write
the message you promise users on an `// expect:` line. CMake and Meson pick the file up by glob.
"""
import argparse
import glob
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def normalise(text: str) -> str:
    text = text.replace("\u2018", "'").replace("\u2019", "'").replace("\u201c", '"').replace("\u201d", '"')
    return re.sub(r"\s+", " ", text)


def compiler_family(cxx: str) -> str:
    try:
        out = subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=60).stdout
    except OSError:
        return "unknown"
    return "clang" if "clang" in out.lower() else "gcc"


def expectations(path: str, family: str) -> list:
    exp = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            m = re.match(r"\s*//\s*expect(?:-(gcc|clang))?:\s*(.*\S)\s*$", line)
            if m and (m.group(1) is None or m.group(1) == family):
                exp.append(m.group(2))
    return exp


def compile_once(cxx: str, flags: list, path: str, should_fail: bool):
    cmd = [cxx, *flags, "-fsyntax-only", path]
    if should_fail:
        cmd.insert(1, "-DPARALLAX_SHOULD_FAIL")
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        return None, "timeout after 600 s: " + " ".join(cmd)
    return p.returncode, p.stdout + p.stderr


def run_case(cxx: str, family: str, flags: list, path: str):
    name = os.path.splitext(os.path.basename(path))[0]
    exp = expectations(path, family)
    if not exp:
        return False, f"{name}: no `// expect:` line (a compile-fail case must say which message it pins)"
    with open(path, encoding="utf-8") as f:
        if "PARALLAX_SHOULD_FAIL" not in f.read():
            return False, f"{name}: no `#ifdef PARALLAX_SHOULD_FAIL` block"
    rc, out = compile_once(cxx, flags, path, should_fail=False)
    if rc != 0:
        return False, f"{name}: does not compile even without PARALLAX_SHOULD_FAIL:\n{out}"
    rc, out = compile_once(cxx, flags, path, should_fail=True)
    if rc is None:
        return False, f"{name}: {out}"
    if rc == 0:
        return False, f"{name}: compiled with PARALLAX_SHOULD_FAIL, but it must not"
    got = normalise(out)
    missing = [e for e in exp if normalise(e) not in got]
    if missing:
        shown = out if len(out) < 6000 else out[:6000] + "\n[... cut ...]"
        return False, f"{name}: failed to compile as expected, but the output lacks: {missing}\n{shown}"
    return True, f"{name}: ok (fails with {len(exp)} expected text(s))"


def main() -> int:
    argv = sys.argv[1:]
    flags = []
    if "--" in argv:
        i = argv.index("--")
        argv, flags = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cxx", default=os.environ.get("CXX", "c++"))
    ap.add_argument("cases", nargs="*")
    args = ap.parse_args(argv)
    cases = args.cases or sorted(glob.glob(os.path.join(HERE, "*.cpp")))
    family = compiler_family(args.cxx)
    passed = failed = 0
    for c in cases:
        ok, msg = run_case(args.cxx, family, flags, c)
        print(("PASS " if ok else "FAIL ") + msg, flush=True)
        passed += ok
        failed += not ok
    print(f"compile-fail ({family}): {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
