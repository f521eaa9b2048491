#!/usr/bin/env bash
# scripts/fuzz.sh: builds the fuzz harnesses (tests/fuzz/) with Clang, libFuzzer, ASan and UBSan and
# runs each for SECONDS on its seed corpus plus its past crash inputs, printing the exec counts.
#   bash scripts/fuzz.sh 60                  # every harness, 60 s each
#   bash scripts/fuzz.sh 600 png checkpoint  # some harnesses
#   bash scripts/fuzz.sh --replay            # no mutation: every corpus and regression input once
# New interesting inputs go to $PARALLAX_FUZZ_WORK/<harness>/ (default build-fuzz/work), never into
# the repository; a crash input is written to build-fuzz/findings/<harness>/ and should be added to
# tests/fuzz/regressions/<harness>/ once fixed (CI replays that folder). Environment: CXX (clang++),
# PARALLAX_FUZZ_BUILD (build-fuzz), PARALLAX_FUZZ_JOBS (1 process per harness), PARALLAX_FUZZ_RSS_MB (2048).
# Without libFuzzer's runtime (Debian: libclang-rt-14-dev) only --replay works, through replay_main.cpp.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo="$(pwd)"

all=(png json_config safetensors checkpoint kitti_calibration velodyne split_file stereo_manifest)
replay=0 seconds=""
names=()
for arg in "$@"; do
    case "$arg" in
        --replay) replay=1 ;;
        -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
        *[!0-9]*) names+=("$arg") ;;
        *) seconds="$arg" ;;
    esac
done
[[ ${#names[@]} -eq 0 ]] && names=("${all[@]}")
if [[ $replay -eq 0 && -z "$seconds" ]]; then echo "fuzz.sh: give SECONDS per harness, or --replay (try --help)" >&2; exit 2; fi

pick() { for c in "$@"; do command -v "$c" >/dev/null 2>&1 && { echo "$c"; return; }; done; echo "$1"; }
cxx="${CXX:-$(pick clang++-14 clang++)}"
build="${PARALLAX_FUZZ_BUILD:-build-fuzz}"
mkdir -p "$build"
flags=(-std=c++20 -O1 -g -Iinclude -isystem /usr/include/eigen3 -isystem /usr/include/stb -DEIGEN_DONT_PARALLELIZE
       -DPARALLAX_TEST_DATA_DIR="\"$repo/tests/data\"" -fno-omit-frame-pointer -fno-sanitize-recover=undefined)

# One program for all harnesses (tests/fuzz/all_fuzz.cpp); rebuilt when a header or harness changed.
stamp() { find include tests/fuzz -name '*.hpp' -o -name '*.cpp' | sort | xargs cat | cksum | cut -d' ' -f1; }
build_one() {  # output, sanitizers, extra sources...
    local out="$1" san="$2"; shift 2
    local key; key="$(stamp)-$san"
    if [[ -x "$out" && -f "$out.key" && "$(cat "$out.key")" == "$key" ]]; then return 0; fi
    echo "fuzz.sh: building $out ($cxx -fsanitize=$san)"
    local t0=$SECONDS
    "$cxx" "${flags[@]}" -fsanitize="$san" tests/fuzz/all_fuzz.cpp "$@" -o "$out" || return 1
    echo "$key" > "$out.key"
    echo "fuzz.sh: built in $((SECONDS - t0)) s"
}

# libFuzzer's runtime is libclang-rt-14-dev (a Recommends of clang, so --no-install-recommends may skip it).
if [[ $replay -eq 0 ]] && ! echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
        "$cxx" -fsanitize=fuzzer -x c++ - -o "$build/probe" >/dev/null 2>&1; then
    echo "fuzz.sh: $cxx has no libFuzzer runtime (install libclang-rt-14-dev); replaying the corpora instead"
    replay=1
fi
rm -f "$build/probe"

if [[ $replay -eq 1 ]]; then
    build_one "$build/parallax_replay" address,undefined tests/fuzz/replay_main.cpp || exit 1
    fail=0
    for n in "${names[@]}"; do
        dirs=(tests/fuzz/corpus/"$n")
        [[ -d tests/fuzz/regressions/$n ]] && dirs+=(tests/fuzz/regressions/"$n")
        if out="$(PARALLAX_FUZZ_TARGET="$n" "$build/parallax_replay" "${dirs[@]}" 2>&1)"; then
            printf '%-18s %s\n' "$n" "$(tail -n1 <<<"$out")"
        else
            printf '%-18s FAILED\n%s\n' "$n" "$out"; fail=1
        fi
    done
    exit $fail
fi

build_one "$build/parallax_fuzz" fuzzer,address,undefined || exit 1
work="${PARALLAX_FUZZ_WORK:-$build/work}"
rss="${PARALLAX_FUZZ_RSS_MB:-2048}"
fail=0
printf '%-18s %12s %10s %8s  %s\n' harness execs exec/s corpus result
for n in "${names[@]}"; do
    mkdir -p "$work/$n" "$build/findings/$n"
    dirs=("$work/$n" tests/fuzz/corpus/"$n")
    [[ -d tests/fuzz/regressions/$n ]] && dirs+=(tests/fuzz/regressions/"$n")
    log="$build/findings/$n/log.txt"
    PARALLAX_FUZZ_TARGET="$n" "$build/parallax_fuzz" -max_total_time="$seconds" -rss_limit_mb="$rss" -max_len=65536 \
        -timeout=10 -artifact_prefix="$build/findings/$n/" -print_final_stats=1 "${dirs[@]}" >"$log" 2>&1
    rc=$?
    execs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -n1)"
    rate="$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -n1)"
    corpus="$(grep -oE 'corp: [0-9]+' "$log" | tail -n1 | grep -oE '[0-9]+')"
    if [[ $rc -eq 0 ]]; then result="no findings"; else result="FINDING (exit $rc): $(ls "$build/findings/$n" | grep -v log.txt | head -n1), see $log"; fail=1; fi
    printf '%-18s %12s %10s %8s  %s\n' "$n" "${execs:-?}" "${rate:-?}" "${corpus:-?}" "$result"
done
exit $fail
