#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) in build-fuzz/ and
# runs each for a bounded time on the committed corpus (tests/fuzz/corpus/).
# Usage: tests/fuzz/run_fuzzers.sh [SECONDS_PER_TARGET, default 20]
# Prints, per target, the executions and the coverage (edges, features) at the
# end; exits non-zero if any target crashes (the input is kept under
# build-fuzz/artifacts/ and should become a test and a corpus entry).
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-20}
command -v clang++ >/dev/null || { echo "run_fuzzers: clang++ not found (bash .ci/setup installs it)" >&2; exit 1; }
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
      -DSEEDSIM_FUZZ=ON >/dev/null
targets=(scene param_name calibration_tables merge_record cache_entry)
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]/#/fuzz_}" >&2
mkdir -p build-fuzz/artifacts
status=0
for t in "${targets[@]}"; do
  work=build-fuzz/corpus-$t
  mkdir -p "$work"
  # New inputs go to the work folder; the committed corpus is only read.
  if ! ./build-fuzz/tests/fuzz/fuzz_$t -max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix=build-fuzz/artifacts/$t- "$work" "tests/fuzz/corpus/$t" >"build-fuzz/$t.log" 2>&1; then
    echo "run_fuzzers: fuzz_$t FAILED; see build-fuzz/$t.log and build-fuzz/artifacts/" >&2
    tail -30 "build-fuzz/$t.log" >&2
    status=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build-fuzz/$t.log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -E '^#[0-9]+' "build-fuzz/$t.log" | grep -o 'cov: [0-9]* ft: [0-9]*' | tail -1 || true)
  corpus=$(grep -E '^#[0-9]+' "build-fuzz/$t.log" | grep -o 'corp: [0-9]*/[0-9]*[a-zA-Z]*' | tail -1 || true)
  echo "fuzz_$t: ${seconds} s, ${execs} executions, ${cov:-cov: ?} (edges, features), ${corpus:-corp: ?}"
done
exit $status
