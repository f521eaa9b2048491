#!/usr/bin/env bash
# Builds bench/stereo/sgm_bench.cpp with OpenCV (libopencv-dev, found by pkg-config) and runs it.
# The CMake target builds the same file without OpenCV when its headers are not on the include path.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${BUILD_DIR:-$root/build}/sgm_bench_opencv
mkdir -p "$(dirname "$out")"
${CXX:-g++} -std=c++20 -O3 -march=native -Wall -Wextra -DEIGEN_DONT_PARALLELIZE -I"$root/include" -I"$root/bench" \
    -isystem /usr/include/eigen3 -isystem /usr/include/stb $(pkg-config --cflags opencv4) "$here/sgm_bench.cpp" -o "$out" \
    $(pkg-config --libs-only-L opencv4) -lopencv_calib3d -lopencv_core -pthread
"$out" "$@"
