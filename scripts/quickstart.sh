#!/usr/bin/env bash
# The README's main job: install the Debian packages, build, and run nbvgrasp on the shipped data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/cli/nbvgrasp objects check
