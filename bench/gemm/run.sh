#!/usr/bin/env bash
# Runs bench/gemm twice: OpenBLAS as this environment configures it, and with its CPU detection free
# (OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset for that command alone), which is the bar.
# Usage: bench/gemm/run.sh [binary] [runs] [case filter]
set -euo pipefail
bin=${1:-build/bench/gemm_bench}
shift || true
echo "== OpenBLAS as the environment sets it"
"$bin" "$@"
echo "== OpenBLAS with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset"
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$bin" "$@"
