#!/usr/bin/env bash
# Builds and runs the consumer projects: tests/consumers/run.sh WORK_DIR
#   cmake_find_package      parallax installed with `cmake --install` into WORK_DIR/prefix
#   cmake_add_subdirectory  the source tree as a subdirectory
#   meson_subproject        the source tree as subprojects/parallax (a symlink)
#   pkg_config              WORK_DIR/prefix/share/pkgconfig/parallax.pc and a bare compiler call
# Each must build tests/consumers/forward.cpp, run it, and print a number; all four must agree.
# Prints one line per consumer and "consumers: N passed, M failed"; exits 1 if any failed.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
work="${1:?usage: tests/consumers/run.sh WORK_DIR}"
mkdir -p "$work"
work="$(cd "$work" && pwd)"
cxx="${CXX:-c++}"
log="$work/logs"
rm -rf "$log" && mkdir -p "$log"
passed=0 failed=0 first=""

check_output() {  # name, output
    if [[ ! "$2" =~ ^-?[0-9]+\.[0-9]+$ ]]; then
        echo "FAIL $1: printed '$2', not a number"; return 1
    fi
    if [[ -n "$first" && "$2" != "$first" ]]; then
        echo "FAIL $1: printed $2, but the first consumer printed $first"; return 1
    fi
    first="${first:-$2}"
    echo "PASS $1: $2"
}

consumer() {  # name, command...
    local name="$1"; shift
    local out
    if out="$("$@" 2>"$log/$name.err")" && check_output "$name" "$(tail -n1 <<<"$out")"; then
        passed=$((passed + 1))
    else
        echo "FAIL $name (log: $log/$name.err)"; tail -n 30 "$log/$name.err"
        failed=$((failed + 1))
    fi
}

build_find_package() {
    rm -rf "$work/install-build" "$work/prefix" "$work/find_package" &&
    cmake -S "$repo" -B "$work/install-build" -G Ninja -DPARALLAX_BUILD_TESTS=OFF -DPARALLAX_BUILD_EXAMPLES=OFF \
        -DPARALLAX_BUILD_BENCH=OFF >&2 &&
    cmake --install "$work/install-build" --prefix "$work/prefix" >&2 &&
    cmake -S "$here/cmake_find_package" -B "$work/find_package" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" \
        -DCMAKE_CXX_COMPILER="$cxx" >&2 &&
    cmake --build "$work/find_package" >&2 &&
    "$work/find_package/consumer"
}

build_add_subdirectory() {
    rm -rf "$work/add_subdirectory" &&
    cmake -S "$here/cmake_add_subdirectory" -B "$work/add_subdirectory" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" \
        -DPARALLAX_SOURCE_DIR="$repo" >&2 &&
    cmake --build "$work/add_subdirectory" >&2 &&
    "$work/add_subdirectory/consumer"
}

build_meson_subproject() {
    local src="$work/meson_src"
    rm -rf "$src" "$work/meson_build" && mkdir -p "$src/subprojects" &&
    cp "$here/meson_subproject/meson.build" "$here/forward.cpp" "$src/" &&
    ln -s "$repo" "$src/subprojects/parallax" &&
    CXX="$cxx" meson setup "$work/meson_build" "$src" >&2 &&
    meson compile -C "$work/meson_build" >&2 &&
    "$work/meson_build/consumer"
}

build_pkg_config() {
    # Uses the prefix that build_find_package installed.
    [[ -f "$work/prefix/share/pkgconfig/parallax.pc" ]] || { echo "no parallax.pc under $work/prefix" >&2; return 1; }
    local flags
    flags="$(PKG_CONFIG_PATH="$work/prefix/share/pkgconfig" pkg-config --cflags --libs parallax)" || return 1
    echo "pkg-config --cflags --libs parallax: $flags" >&2
    # shellcheck disable=SC2086  # the flags are meant to split
    "$cxx" "$here/forward.cpp" -o "$work/pkg_config_consumer" $flags >&2 &&
    "$work/pkg_config_consumer"
}

consumer cmake_find_package build_find_package
consumer cmake_add_subdirectory build_add_subdirectory
consumer meson_subproject build_meson_subproject
consumer pkg_config build_pkg_config
echo "consumers: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
