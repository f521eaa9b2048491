#!/usr/bin/env bash
# Installs what parallax needs to build and test, from Debian 12 packages (nothing is downloaded
# from anywhere else). Idempotent: when every package is already installed it does nothing, so a
# warm machine needs no network.
#   bash scripts/install_deps.sh           # build + test: compilers, CMake, Meson, the header libraries,
#                                          # pybind11, numpy and pytest for the Python module, Open MPI
#   bash scripts/install_deps.sh --bench   # also the bench baselines and reference scripts (OpenBLAS, OpenCV, PyTorch)
set -euo pipefail

# fonts-dejavu-core: the text of the PNG figures (io/plot.hpp; without it they are drawn without text).
packages=(libeigen3-dev libxsimd-dev doctest-dev libstb-dev nlohmann-json3-dev fonts-dejavu-core
          cmake meson ninja-build g++ clang libclang-rt-14-dev pkg-config python3  # libclang-rt: ASan, UBSan, libFuzzer
          python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pytest   # the Python module and its tests
          libopenmpi-dev openmpi-bin)  # dist/ (parallax::mpi) and its tests under mpirun
bench_packages=(libopenblas-dev libopencv-dev python3-torch python3-skimage)

for arg in "$@"; do
    case "$arg" in
        --bench) packages+=("${bench_packages[@]}") ;;
        -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
        *) echo "install_deps: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
    esac
done

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "install_deps: not a Debian system; install the equivalents of: ${packages[*]}" >&2
    exit 0
fi

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
    echo "install_deps: all ${#packages[@]} packages already installed"
    exit 0
fi

echo "install_deps: installing ${missing[*]}"
sudo=()
if [[ $(id -u) -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
        sudo=(sudo)
    else
        echo "install_deps: missing packages (${missing[*]}) and not root: run as root or install them" >&2
        exit 1
    fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
