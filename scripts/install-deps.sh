#!/usr/bin/env bash
# Installs the Debian 12 packages nbvgrasp builds against. Idempotent: safe to run again.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  clang-format  # scripts/check-format.sh (the test command checks the formatting first)
  libeigen3-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libopencv-dev
  libcgal-dev libgmp-dev libmpfr-dev
  libceres-dev
  libode-dev
  libsimbody-dev
  libtbb-dev
  libxgboost-dev  # the learned grasp quality (grasp::GraspQualityModel)
  libgtest-dev libgmock-dev libbenchmark-dev
  libtorch-dev  # optional: the vgn grasp detector (CMake NBVGRASP_WITH_TORCH=AUTO finds it)
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
