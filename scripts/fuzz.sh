#!/usr/bin/env bash
# Runs every libFuzzer target of tests/fuzz for N seconds (default 60) and fails on any crash, hang,
# oversized allocation, leak or sanitizer report (docs/RELIABILITY.md).
#
#   scripts/fuzz.sh [--seconds N] [--targets "scene config ..."] [--no-build]
#
# Builds build-fuzz/ with clang (libFuzzer + ASan + UBSan) when needed. Seeds come from
# tests/fuzz/corpus/<target>/ (read-only); what the fuzzer adds goes to build-fuzz/fuzz-corpus/<target>/
# and crashing inputs to build-fuzz/fuzz-artifacts/<target>/. A finding is reproduced with
#   build-fuzz/tests/fuzz/fuzz_<target> <artifact>
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"

seconds=60
targets="scene config mesh_ply mesh_obj mesh_stl calib_yaml poses_csv detections results_jsonl replay_recording tum serve_message"
build=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --seconds=*) seconds="${1#*=}"; shift ;;
    --targets) targets="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if ! [[ "${seconds}" =~ ^[0-9]+$ ]] || [[ "${seconds}" -lt 1 ]]; then
  echo "fuzz.sh: --seconds needs a positive integer, got '${seconds}'" >&2
  exit 2
fi

bdir="${NBVGRASP_FUZZ_BUILD_DIR:-${root}/build-fuzz}"
cxx="${NBVGRASP_FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}"
if [[ "${build}" == 1 ]]; then
  if [[ -z "${cxx}" ]]; then
    echo "fuzz.sh: clang++ not found (apt-get install clang-14 libclang-rt-14-dev)" >&2
    exit 2
  fi
  if [[ ! -f "${bdir}/CMakeCache.txt" ]]; then
    cmake -S "${root}" -B "${bdir}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="${cxx}" \
      -DNBVGRASP_BUILD_FUZZERS=ON -DNBVGRASP_BUILD_TESTS=OFF -DNBVGRASP_BUILD_BENCHMARKS=OFF >/dev/null
  fi
  build_targets=()
  for t in ${targets}; do build_targets+=("fuzz_${t}"); done
  cmake --build "${bdir}" --target "${build_targets[@]}" -j"${NBVGRASP_FUZZ_BUILD_JOBS:-$(nproc 2>/dev/null || echo 2)}"
fi

scratch="$(mktemp -d "${TMPDIR:-/tmp}/nbvgrasp-fuzz.XXXXXX")"
trap 'rm -rf "${scratch}"' EXIT
export NBVGRASP_FUZZ_TMP="${scratch}"
export NBVGRASP_DATA_DIR="${root}/data"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# Meshes may be large; every other input is a hand-sized text file.
max_len_of() {
  case "$1" in
    mesh_*) echo 65536 ;;
    *) echo 16384 ;;
  esac
}

failed=()
summary=()
for t in ${targets}; do
  exe="${bdir}/tests/fuzz/fuzz_${t}"
  seeds="${root}/tests/fuzz/corpus/${t}"
  work="${bdir}/fuzz-corpus/${t}"
  artifacts="${bdir}/fuzz-artifacts/${t}"
  if [[ ! -x "${exe}" ]]; then
    echo "fuzz.sh: ${exe} is not built" >&2
    failed+=("${t}(not built)")
    continue
  fi
  rm -rf "${artifacts}"
  mkdir -p "${work}" "${artifacts}"
  log="${bdir}/fuzz-${t}.log"
  echo "== fuzz_${t}: ${seconds} s"
  rc=0
  # -timeout: one input may take at most 10 s (a hang); -rss_limit_mb / -malloc_limit_mb: no input
  # of at most max_len bytes may make the loader allocate without bound.
  dict=()
  [[ -f "${root}/tests/fuzz/dict/${t}.dict" ]] && dict=(-dict="${root}/tests/fuzz/dict/${t}.dict")
  "${exe}" -max_total_time="${seconds}" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
    -max_len="$(max_len_of "${t}")" -print_final_stats=1 -artifact_prefix="${artifacts}/" "${dict[@]}" \
    "${work}" "${seeds}" >"${log}" 2>&1 || rc=$?
  execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "${log}" | grep -o '[0-9]*$' | tail -1 || true)"
  rate="$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "${log}" | grep -o '[0-9]*$' | tail -1 || true)"
  cov="$(grep -o 'cov: [0-9]*' "${log}" | tail -1 | grep -o '[0-9]*' || true)"
  found="$(find "${artifacts}" -type f | wc -l)"
  summary+=("$(printf '%-14s rc=%-3s executions=%-9s exec/s=%-7s cov=%-6s artifacts=%s' "${t}" "${rc}" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${found}")")
  if [[ "${rc}" != 0 ]] || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: ' "${log}"; then
    failed+=("${t}")
    echo "   FAILED (log ${log}):"
    grep -m5 -E 'ERROR:|runtime error:|SUMMARY:|invariant|terminate' "${log}" | sed 's/^/   /' || true
  fi
done

echo
echo "fuzz summary (${seconds} s per target):"
printf '  %s\n' "${summary[@]}"
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "fuzz.sh: FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: no findings"
