#!/usr/bin/env bash
# scripts/main.sh: the main job. Installs the dependencies, configures, builds and runs
# examples/pipeline.cpp with its embedded default configuration. Arguments are passed on to the
# program (for example a JSON configuration file to override the defaults).
#   bash scripts/main.sh [pipeline arguments...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if [[ ! -f examples/pipeline.cpp ]]; then
    echo "main.sh: examples/pipeline.cpp does not exist yet: the main job program has not been written," >&2
    echo "main.sh: so there is nothing to run. (bash scripts/test.sh builds and runs the tests.)" >&2
    exit 1
fi

bash scripts/install_deps.sh
build="${PARALLAX_MAIN_BUILD_DIR:-build-main}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DPARALLAX_BUILD_TESTS=OFF -DPARALLAX_BUILD_EXAMPLES=ON -DPARALLAX_BUILD_BENCH=OFF
cmake --build "$build" --target pipeline
exec "$build/examples/pipeline" "$@"
