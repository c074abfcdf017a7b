#!/usr/bin/env bash
# Installs the build/ tree into build/install and builds and runs examples/custom_policy against
# the installed package (find_package(nbvgrasp)): what a project outside this build sees.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc 2>/dev/null || echo 2)"
cmake --install build --prefix build/install > /dev/null
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S examples/custom_policy -B build/example -DCMAKE_PREFIX_PATH="$PWD/build/install" \
  "${launcher[@]}" > /dev/null
cmake --build build/example -j"${jobs}"
NBVGRASP_DATA_DIR="$PWD/data" build/example/custom_policy
