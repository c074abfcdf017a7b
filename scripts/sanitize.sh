#!/usr/bin/env bash
# Builds the test suite with AddressSanitizer + UndefinedBehaviorSanitizer (NBVGRASP_SANITIZE=ON, in
# build-asan/) and runs it; any sanitizer report fails the run. Prints the build and test times.
#
#   scripts/sanitize.sh                        the whole suite through ctest
#   scripts/sanitize.sh core_test calib_test   only these test binaries (built and run directly)
#
# Environment: NBVGRASP_ASAN_BUILD_DIR (default build-asan), NBVGRASP_JOBS (default nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"
bdir="${NBVGRASP_ASAN_BUILD_DIR:-${root}/build-asan}"
jobs="${NBVGRASP_JOBS:-$(nproc 2>/dev/null || echo 2)}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_init_order=1}"
# Leaks inside Simbody itself (see the file); everything else is reported.
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=${root}/scripts/lsan.supp:print_suppressions=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export NBVGRASP_DATA_DIR="${root}/data"

t0=$(date +%s)
cmake -S "${root}" -B "${bdir}" -DCMAKE_BUILD_TYPE=Release -DNBVGRASP_SANITIZE=ON -DNBVGRASP_BUILD_TESTS=ON \
  -DNBVGRASP_BUILD_BENCHMARKS=OFF >/dev/null
if [[ $# -gt 0 ]]; then
  cmake --build "${bdir}" --target "$@" -j"${jobs}"
else
  cmake --build "${bdir}" -j"${jobs}"
fi
t1=$(date +%s)

rc=0
if [[ $# -gt 0 ]]; then
  for t in "$@"; do
    echo "== ${t}"
    "${bdir}/tests/${t}" --gtest_brief=1 || rc=1
  done
else
  ctest --test-dir "${bdir}" --output-on-failure -j"${jobs}" --timeout 3600 || rc=1
fi
t2=$(date +%s)

echo "sanitize.sh: build $((t1 - t0)) s, tests $((t2 - t1)) s, total $((t2 - t0)) s on ${jobs} job(s)"
if [[ "${rc}" != 0 ]]; then
  echo "sanitize.sh: FAILED (a test failed or a sanitizer reported; see the output above)" >&2
  exit 1
fi
echo "sanitize.sh: clean"
