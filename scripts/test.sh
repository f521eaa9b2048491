#!/usr/bin/env bash
# scripts/test.sh: install the dependencies, then build and run every test stage of parallax and
# print one summary. The last line is "N passed, M failed" over all stages; the exit status is
# non-zero if anything failed. CI runs exactly `bash scripts/test.sh` (.ci/run).
#
# Stages (each is counted; a build or setup that fails counts as one failed test):
#   static      umbrella up to date (scripts/gen_umbrella.py --check), inline specifiers
#               (scripts/check_inline.py and its self-test)
#   cmake-gcc   GCC 12, -Wall -Wextra: tests, examples (and benches outside CI) built, all at -O1 and
#               portable (examples and benches are tested here, not timed: scripts/main.sh and the
#               README's bench commands build them -O3 -march=native); ctest runs the doctest programs,
#               the compile-fail cases, the examples' end-to-end checks and dist/ under mpirun -np 2
#   python      the pybind11 module parallax and its C++ reference program (built in the cmake-gcc
#               folder), then pytest python/tests; a missing pybind11 is a failure, since
#               install_deps.sh installs it; the torch test is skipped where python3-torch is absent
#   meson-clang Clang 14 through Meson (warning_level=2): the same tests and compile-fail cases, so
#               every test is built by both compilers, and one self-containment check per public
#               header (once is enough: both compilers read the same libstdc++, and a header's own
#               warnings fire in the tests that instantiate it; -DPARALLAX_HEADER_CHECKS=ON, the
#               CMake default, registers them with ctest too)
#   sanitize    Clang ASan + UBSan: the unit tests of the io/ and vision/ loaders, and every fuzz
#               harness (tests/fuzz/) for a few seconds on its seed corpus and past crash inputs
#   one-tu      tests/one_tu_test.cpp compiled alone with Clang -ftime-trace, against a budget
#   consumers   find_package after install, add_subdirectory, Meson subproject, pkg-config
#
# Environment: PARALLAX_BUILD_ROOT (default build-test), PARALLAX_JOBS (default nproc),
# PARALLAX_FUZZ_SMOKE_S (default 3: seconds per fuzz harness in the sanitize stage),
# PARALLAX_ONE_TU_BUDGET_S (default 120), PARALLAX_SKIP_DEPS=1 (do not run install_deps.sh),
# PARALLAX_WERROR (default 1: warnings are errors), PARALLAX_PYTHON (default /usr/bin/python3, where
# Debian's numpy and pytest live, else python3 on PATH).
# `--clean` wipes the build root first (CI starts from a clean clone anyway).
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo="$(pwd)"
t_start=$SECONDS

root="${PARALLAX_BUILD_ROOT:-build-test}"
jobs="${PARALLAX_JOBS:-$(nproc 2>/dev/null || echo 2)}"
budget="${PARALLAX_ONE_TU_BUDGET_S:-120}"
# The tree is -Wall -Wextra clean with both compilers, and warnings are errors so it stays that way
# (PARALLAX_WERROR=0 turns them back into counted warnings, e.g. to see every one at once).
# Benches are not tests: CI (CI=true) skips building them to stay inside its time budget;
# PARALLAX_BUILD_BENCH=ON|OFF overrides either way.
if [[ "${CI:-}" == true ]]; then bench="${PARALLAX_BUILD_BENCH:-OFF}"; else bench="${PARALLAX_BUILD_BENCH:-ON}"; fi
if [[ "${PARALLAX_WERROR:-1}" == 1 ]]; then werror_cmake=ON; werror_meson=true; else werror_cmake=OFF; werror_meson=false; fi
for arg in "$@"; do
    case "$arg" in
        --clean) rm -rf "$root" ;;
        -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
        *) echo "test.sh: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
    esac
done

if [[ "${PARALLAX_SKIP_DEPS:-0}" != 1 ]]; then
    bash scripts/install_deps.sh || { echo "test.sh: installing the dependencies failed"; echo "0 passed, 1 failed"; exit 1; }
fi
mkdir -p "$root/logs"
root="$(cd "$root" && pwd)"
logs="$root/logs"

pick() { for c in "$@"; do command -v "$c" >/dev/null 2>&1 && { echo "$c"; return; }; done; echo "$1"; }
gxx="$(pick g++-12 g++)"
# The interpreter the module is built for and tested with: Debian's, which has numpy and pytest
# (a pyenv or venv python3 earlier on PATH usually has neither).
python="${PARALLAX_PYTHON:-$(pick /usr/bin/python3 python3)}"
clangxx="$(pick clang++-14 clang++)"
echo "test.sh: GCC $("$gxx" -dumpfullversion 2>/dev/null), Clang $("$clangxx" -dumpversion 2>/dev/null), $jobs jobs, build root $root"

total_pass=0 total_fail=0
summary=()
record() {  # stage, passed, failed, seconds[, note]
    total_pass=$((total_pass + $2))
    total_fail=$((total_fail + $3))
    summary+=("$(printf '%-12s %4d passed %4d failed %6ds  %s' "$1" "$2" "$3" "$4" "${5:-}")")
}
section() { echo; echo "=== $* ==="; }
# Runs a command, shows its output, keeps a log; returns its status.
logged() {  # logname, command...
    local name="$1"; shift
    "$@" 2>&1 | tee "$logs/$name.log"
    return "${PIPESTATUS[0]}"
}

# ---------------------------------------------------------------------------------------------
section "static checks"
t0=$SECONDS; p=0; f=0
if logged umbrella python3 scripts/gen_umbrella.py --check; then p=$((p + 1)); else f=$((f + 1)); fi
if logged check_inline_self python3 scripts/check_inline.py --self-test; then p=$((p + 1)); else f=$((f + 1)); fi
if logged check_inline python3 scripts/check_inline.py; then p=$((p + 1)); else f=$((f + 1)); fi
record static "$p" "$f" $((SECONDS - t0))

# ---------------------------------------------------------------------------------------------
section "CMake + GCC ($gxx): build"
t0=$SECONDS; p=0; f=0; note=""
gcc_dir="$root/cmake-gcc"
if logged cmake_gcc_configure cmake -S . -B "$gcc_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CXX_COMPILER="$gxx" -DPARALLAX_WERROR="$werror_cmake" -DPARALLAX_BUILD_TESTS=ON \
        -DPARALLAX_BUILD_EXAMPLES=ON -DPARALLAX_BUILD_BENCH="$bench" -DPARALLAX_HEADER_CHECKS=OFF \
        -DPARALLAX_FAST_OPT=-O1 -DPARALLAX_NATIVE=OFF \
        -DPython_EXECUTABLE="$python" -UPARALLAX_BUILD_PYTHON; then  # -U: re-decide from whether pybind11 is found now
    # -k 0: build everything that can be built, so one broken test does not hide the others.
    if logged cmake_gcc_build ninja -C "$gcc_dir" -j "$jobs" -k 0; then
        p=$((p + 1))
    else
        f=$((f + 1)); note="build failed: $(grep -c '^FAILED:' "$logs/cmake_gcc_build.log") target(s), see $logs/cmake_gcc_build.log"
    fi
    # Not a skip: install_deps.sh installs Open MPI, so without it dist/'s tests would silently not run.
    if ! grep -q '^PARALLAX_WITH_MPI:BOOL=ON' "$gcc_dir/CMakeCache.txt"; then
        f=$((f + 1)); note="$note MPI not found (install_deps.sh installs libopenmpi-dev, openmpi-bin): dist/ untested"
    fi
    section "CMake + GCC: ctest"
    (cd "$gcc_dir" && logged ctest ctest -j "$jobs" --timeout 600 --output-on-failure)
    line="$(grep -E '^[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$logs/ctest.log" | tail -n1)"
    if [[ "$line" =~ ([0-9]+)\ tests?\ failed\ out\ of\ ([0-9]+) ]]; then
        p=$((p + BASH_REMATCH[2] - BASH_REMATCH[1])); f=$((f + BASH_REMATCH[1]))
    else
        f=$((f + 1)); note="$note ctest did not report"
    fi
else
    f=$((f + 1)); note="configure failed"
fi
record cmake-gcc "$p" "$f" $((SECONDS - t0)) "$note"

# ---------------------------------------------------------------------------------------------
section "Python module ($python): build + pytest"
t0=$SECONDS; p=0; f=0; note=""
if ! grep -q '^PARALLAX_BUILD_PYTHON:BOOL=ON' "$gcc_dir/CMakeCache.txt" 2>/dev/null; then
    # Not a skip: install_deps.sh installs pybind11, so its absence is a broken setup.
    f=1; note="module not configured: pybind11 or python3-dev not found (install_deps.sh installs pybind11-dev, python3-dev)"
elif logged python_build ninja -C "$gcc_dir" -j "$jobs" parallax_python parallax_python_reference; then
    PYTHONPATH="$gcc_dir/python" PARALLAX_PYTHON_BUILD="$gcc_dir/python" \
        logged pytest "$python" -m pytest python/tests -q -rs -p no:cacheprovider
    last="$(grep -E '[0-9]+ (passed|failed|errors?|skipped)' "$logs/pytest.log" | tail -n1)"
    if [[ -n "$last" ]]; then
        n_of() { grep -oE "[0-9]+ $1" <<<"$last" | grep -oE '^[0-9]+' || echo 0; }
        p=$(n_of passed); f=$(( $(n_of failed) + $(n_of "errors?") ))
        skipped=$(n_of skipped); [[ $skipped -gt 0 ]] && note="$skipped skipped (see $logs/pytest.log)"
    else
        f=1; note="pytest did not report (is python3-pytest installed for $python?)"
    fi
else
    f=1; note="module build failed, see $logs/python_build.log"
fi
record python "$p" "$f" $((SECONDS - t0)) "$note"

# ---------------------------------------------------------------------------------------------
section "Meson + Clang ($clangxx): build"
t0=$SECONDS; p=0; f=0; note=""
meson_dir="$root/meson-clang"
if [[ -f "$meson_dir/build.ninja" ]]; then
    setup=(meson setup --reconfigure "$meson_dir")  # Meson does not glob: pick up new tests
else
    setup=(meson setup "$meson_dir")
fi
if CXX="$clangxx" logged meson_setup "${setup[@]}" -Dwerror="$werror_meson" -Dwarning_level=2 -Doptimization=1 -Ddebug=false; then
    if logged meson_build ninja -C "$meson_dir" -j "$jobs" -k 0; then
        p=$((p + 1))
    else
        f=$((f + 1)); note="build failed: $(grep -c '^FAILED:' "$logs/meson_build.log") target(s), see $logs/meson_build.log"
    fi
    section "Meson + Clang: meson test"
    logged meson_test meson test -C "$meson_dir" --no-rebuild --num-processes "$jobs" --print-errorlogs -t 1
    get() { grep -E "^$1:" "$logs/meson_test.log" | tail -n1 | grep -oE '[0-9]+' || echo 0; }
    ok=$(get Ok); xfail=$(get 'Expected Fail'); bad=$(get Fail); xpass=$(get 'Unexpected Pass'); tmo=$(get Timeout)
    if grep -qE '^Ok:' "$logs/meson_test.log"; then
        p=$((p + ok + xfail)); f=$((f + bad + xpass + tmo))
    else
        f=$((f + 1)); note="$note meson test did not report"
    fi
else
    f=$((f + 1)); note="meson setup failed"
fi
record meson-clang "$p" "$f" $((SECONDS - t0)) "$note"

# ---------------------------------------------------------------------------------------------
# The loaders read untrusted files: their unit tests run under ASan + UBSan (built once, here), and
# each fuzz harness runs briefly on its seeds and on every input that once crashed (issue 18).
section "sanitizers ($clangxx -fsanitize=address,undefined)"
t0=$SECONDS; p=0; f=0; note=""
san_dir="$root/sanitize"
mkdir -p "$san_dir"
san_flags=(-std=c++20 -O1 -g0 -Wall -Wextra -Iinclude -isystem /usr/include/eigen3 -isystem /usr/include/stb -DEIGEN_DONT_PARALLELIZE
           -DDOCTEST_CONFIG_SUPER_FAST_ASSERTS -DPARALLAX_TEST_DATA_DIR="\"$repo/tests/data\"" -fsanitize=address,undefined
           -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# The loaders' tests, named (not globbed): each costs CI time under the sanitizers.
san_tests=(tests/io/{atomic_file,checkpoint,json_config,png,safetensors}_test.cpp tests/vision/kitti_raw_test.cpp tests/vision/kitti_splits_test.cpp tests/vision/stereo_folder_test.cpp
           tests/vision/stereo_loader_test.cpp)
export clangxx san_dir
export san_flags_joined="${san_flags[*]}"
san_build() {  # one test program: tests/io/png_test.cpp -> $san_dir/io_png_test
    local src="$1" name; name="$(sed -e 's|^tests/||' -e 's|\.cpp$||' -e 's|/|_|g' <<<"$src")"
    # shellcheck disable=SC2086
    "$clangxx" $san_flags_joined "$src" "$san_dir/main.o" -o "$san_dir/$name" > "$san_dir/$name.build.log" 2>&1 || { cat "$san_dir/$name.build.log"; return 1; }
}
export -f san_build
# The fuzz program (one TU, about a minute of Clang) builds and runs beside the unit tests' builds.
smoke="${PARALLAX_FUZZ_SMOKE_S:-3}"
PARALLAX_FUZZ_BUILD="$san_dir/fuzz" PARALLAX_FUZZ_WORK="$san_dir/fuzz/work" bash scripts/fuzz.sh "$smoke" >"$logs/fuzz_smoke.log" 2>&1 &
fuzz_pid=$!
if logged sanitize_main "$clangxx" "${san_flags[@]}" -c tests/main.cpp -o "$san_dir/main.o" &&
        printf '%s\n' "${san_tests[@]}" | xargs -P "$jobs" -I{} bash -c 'san_build {}' 2>&1 | tee "$logs/sanitize_build.log"; then :; fi
for src in "${san_tests[@]}"; do
    name="$(sed -e 's|^tests/||' -e 's|\.cpp$||' -e 's|/|_|g' <<<"$src")"
    if [[ -x "$san_dir/$name" ]] && (cd "$san_dir" && ASAN_OPTIONS=detect_leaks=1 "./$name" >"$san_dir/$name.log" 2>&1); then
        p=$((p + 1))
    else
        f=$((f + 1)); note="$note $name"; tail -n 30 "$san_dir/$name.log" 2>/dev/null
    fi
done
wait "$fuzz_pid"
cat "$logs/fuzz_smoke.log"
pf="$(grep -cE ' (no findings|inputs, no findings)$' "$logs/fuzz_smoke.log")"
ff="$(grep -cE 'FINDING|FAILED' "$logs/fuzz_smoke.log")"
[[ $((pf + ff)) -eq 0 ]] && ff=1  # the build failed: nothing ran
p=$((p + pf)); f=$((f + ff))
[[ $ff -gt 0 ]] && note="$note fuzz: see $logs/fuzz_smoke.log"
record sanitize "$p" "$f" $((SECONDS - t0)) "$note"

# ---------------------------------------------------------------------------------------------
section "one-TU compile time (budget ${budget} s)"
t0=$SECONDS; p=0; f=0
dep_flags=()
for flag in $(pkg-config --cflags eigen3 nlohmann_json stb 2>/dev/null); do
    [[ "$flag" == -I* && "$flag" != -I/usr/include && "$flag" != -I/usr/local/include ]] && dep_flags+=(-isystem "${flag#-I}")
done
if logged one_tu python3 scripts/time_one_tu.py --cxx "$clangxx" --out "$root/one-tu" --budget "$budget" -- \
        -std=c++20 -O1 -Wall -Wextra -Werror -Iinclude "${dep_flags[@]}" -DEIGEN_DONT_PARALLELIZE \
        -DDOCTEST_CONFIG_SUPER_FAST_ASSERTS -DPARALLAX_TEST_DATA_DIR="\"$repo/tests/data\""; then
    p=1
else
    f=1
fi
# GCC's time for the same TU, from the CMake build's ninja log (measured under a parallel build).
gcc_ms="$(awk '$4 ~ /one_tu_test\.cpp\.o$/ { d = $2 - $1 } END { if (d) print d }' "$gcc_dir/.ninja_log" 2>/dev/null)"
note="$(grep -oE '[0-9.]+ s with' "$logs/one_tu.log" | head -n1 | sed 's/ with/ clang/')"
[[ -n "$gcc_ms" ]] && note="$note, $(awk -v ms="$gcc_ms" 'BEGIN { printf "%.1f s", ms / 1000 }') gcc (in the parallel build)"
record one-tu "$p" "$f" $((SECONDS - t0)) "$note"

# ---------------------------------------------------------------------------------------------
section "consumers"
t0=$SECONDS; p=0; f=0
CXX="$gxx" logged consumers bash tests/consumers/run.sh "$root/consumers"
line="$(grep -E '^consumers: [0-9]+ passed, [0-9]+ failed' "$logs/consumers.log" | tail -n1)"
if [[ "$line" =~ ([0-9]+)\ passed,\ ([0-9]+)\ failed ]]; then
    p=${BASH_REMATCH[1]}; f=${BASH_REMATCH[2]}
else
    f=1
fi
record consumers "$p" "$f" $((SECONDS - t0))

# ---------------------------------------------------------------------------------------------
section "summary (logs in $logs)"
printf '%s\n' "${summary[@]}"
warn() { if [[ -f "$logs/$1" ]]; then grep -c 'warning:' "$logs/$1"; else echo 0; fi; }
echo "compiler warnings: $(warn cmake_gcc_build.log) (GCC build), $(warn meson_build.log) (Clang build)"
echo "total time $((SECONDS - t_start)) s"
echo "$total_pass passed, $total_fail failed"
[[ $total_fail -eq 0 ]]
