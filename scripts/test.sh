#!/usr/bin/env bash
# The README's test command (and what CI runs): install, build, build and run the example against
# the installed package, run the whole GoogleTest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/check-format.sh
bash scripts/check-deps.sh
bash scripts/build.sh
bash scripts/example.sh
jobs="$(nproc 2>/dev/null || echo 2)"
ctest --test-dir build --output-on-failure -j"${jobs}" --timeout 900
