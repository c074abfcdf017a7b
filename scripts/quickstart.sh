#!/usr/bin/env bash
# The README's main job: install the Debian packages, build, and run one closed-loop active grasping
# trial (paper Fig. 2) on the shipped occluded scene with the default (embedded ODE) setup.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/cli/nbvgrasp objects check
mkdir -p out
./build/cli/nbvgrasp trial --scene data/scenes/occluded_soup_can.json --policy semantic --backend ode --seed 0 \
  --record out/quickstart_trial --out out/quickstart_trial.jsonl
