#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) in build-fuzz/ and
# runs each until it has made RUNS executions (libFuzzer -runs), or for at
# most MAX_SECONDS, on the committed corpus (tests/fuzz/corpus/).
# Usage: tests/fuzz/run_fuzzers.sh [RUNS, default 100000] [MAX_SECONDS per target, default 900]
#        tests/fuzz/run_fuzzers.sh --merge   (grow and minimise the committed corpora, see below)
# Prints, per target, the executions, the time and the coverage (edges,
# features) at the end, and a WARNING when a target stopped at MAX_SECONDS
# before RUNS; exits non-zero if any target crashes (the input is kept under
# build-fuzz/artifacts/ and should become a test and a corpus entry).
# New inputs go to build-fuzz/corpus-TARGET/, which persists between runs
# (keep build-fuzz/corpus-* in the CI cache to keep the corpus).
# SEEDSIM_FUZZ_SEED (default 1) is libFuzzer's -seed: a gate that passes or
# fails the same way on every run of one commit from a fresh clone. 0 lets
# libFuzzer pick a new seed each run (exploratory fuzzing: run it that way
# between landings, and turn each finding into a test and a corpus entry).
#
# --merge: seeds each target from the project's real files (netlists/,
# scenes/, calibration/, the instance names the scenes alter) plus what
# build-fuzz/corpus-TARGET/ found, and rewrites tests/fuzz/corpus/TARGET/
# with libFuzzer's -merge=1 (the smallest set keeping all coverage).
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v clang++ >/dev/null || { echo "run_fuzzers: clang++ not found (bash .ci/setup installs it)" >&2; exit 1; }
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
      -DSEEDSIM_FUZZ=ON >/dev/null
targets=(scene param_name calibration_tables merge_record netlist_reader cache_entry)
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]/#/fuzz_}" >&2
mkdir -p build-fuzz/artifacts

if [ "${1:-}" = "--merge" ]; then
  seeds=$(mktemp -d "${TMPDIR:-/tmp}/seedsim-fuzz-seeds.XXXXXX")
  trap 'rm -rf "$seeds"' EXIT
  mkdir -p "$seeds"/{scene,param_name,calibration_tables,merge_record,netlist_reader,cache_entry}
  for f in scenes/*.toml calibration/*.toml; do cp "$f" "$seeds/scene/$(echo "$f" | tr / _)"; done
  # Instance names: every `alter` target the scenes and docs name, and the
  # element names of the shipped netlists with their subcircuit paths.
  grep -rhoE '"[a-z]\.[a-z0-9_.#]+"' scenes calibration README.md 2>/dev/null | tr -d '"' | sort -u |
    while read -r n; do printf '%s' "$n" >"$seeds/param_name/$(printf '%s' "$n" | sha1sum | cut -c1-40)"; done
  for f in netlists/*.cir; do
    awk 'NR > 1 && $1 ~ /^[a-zA-Z]/ { print tolower(substr($1, 1, 1)) ".xchain." tolower($1) }' "$f" | sort -u |
      while read -r n; do printf '%s' "$n" >"$seeds/param_name/$(printf '%s' "$n" | sha1sum | cut -c1-40)"; done
  done
  { cat calibration/calibration.csv; printf '\0'; cat calibration/global.csv; } >"$seeds/calibration_tables/committed"
  { head -5 calibration/calibration.csv; printf '\0'; head -3 calibration/global.csv; } >"$seeds/calibration_tables/head"
  # Netlists: each shipped file as the bench, and benches including each
  # other (inputs are files separated by a line "---", see fuzz_netlist_reader.cc).
  for f in netlists/*.cir; do cp "$f" "$seeds/netlist_reader/$(basename "$f")"; done
  for f in netlists/*.cir; do
    b=$(basename "$f")
    { echo "bench including $b"; echo ".include inc1.cir"; echo "---"; sed 1d "$f"; } >"$seeds/netlist_reader/inc-$b"
  done
  { echo "lib bench"; echo ".lib inc2.lib typ"; echo "---"; echo "r1 a 0 1k"; echo "---"; echo ".lib typ";
    echo ".model dx d (is=1e-14)"; echo "d1 a 0 dx"; echo ".endl"; } >"$seeds/netlist_reader/lib-section"
  for t in "${targets[@]}"; do
    mkdir -p "build-fuzz/corpus-$t" "build-fuzz/merged-$t" "tests/fuzz/corpus/$t"
    rm -rf "build-fuzz/merged-$t"/*
    ./build-fuzz/tests/fuzz/fuzz_$t -merge=1 -timeout=10 -rss_limit_mb=2048 "build-fuzz/merged-$t" \
      "tests/fuzz/corpus/$t" "$seeds/$t" "build-fuzz/corpus-$t" >"build-fuzz/merge-$t.log" 2>&1
    rm -rf "tests/fuzz/corpus/$t"
    mkdir -p "tests/fuzz/corpus/$t"
    cp "build-fuzz/merged-$t"/* "tests/fuzz/corpus/$t/"
    echo "fuzz_$t: corpus of $(ls "tests/fuzz/corpus/$t" | wc -l) files ($(grep -o 'MERGE-OUTER: [0-9]* new files' "build-fuzz/merge-$t.log" | tail -1))"
  done
  exit 0
fi

# A small quarantine and no malloc fill: these targets allocate much per
# input, and the defaults made them several times slower.
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=16:max_malloc_fill_size=0}
runs=${1:-100000}
fuzz_seed=${SEEDSIM_FUZZ_SEED:-1}
case "$fuzz_seed" in ''|*[!0-9]*) echo "run_fuzzers: SEEDSIM_FUZZ_SEED must be a number >= 0" >&2; exit 2 ;; esac
max_seconds=${2:-900}
status=0
for t in "${targets[@]}"; do
  work=build-fuzz/corpus-$t
  mkdir -p "$work"
  start=$(date +%s)
  # New inputs go to the work folder; the committed corpus is only read.
  if ! ./build-fuzz/tests/fuzz/fuzz_$t -seed="$fuzz_seed" -runs="$runs" -max_total_time="$max_seconds" -print_final_stats=1 -timeout=10 \
       -rss_limit_mb=2048 -artifact_prefix=build-fuzz/artifacts/$t- "$work" "tests/fuzz/corpus/$t" \
       >"build-fuzz/$t.log" 2>&1; then
    echo "run_fuzzers: fuzz_$t FAILED; see build-fuzz/$t.log and build-fuzz/artifacts/" >&2
    tail -30 "build-fuzz/$t.log" >&2
    status=1
  fi
  seconds=$(($(date +%s) - start))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build-fuzz/$t.log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -E '^#[0-9]+' "build-fuzz/$t.log" | grep -o 'cov: [0-9]* ft: [0-9]*' | tail -1 || true)
  corpus=$(grep -E '^#[0-9]+' "build-fuzz/$t.log" | grep -o 'corp: [0-9]*/[0-9]*[a-zA-Z]*' | tail -1 || true)
  echo "fuzz_$t: seed ${fuzz_seed}, ${execs} executions in ${seconds} s, ${cov:-cov: ?} (edges, features), ${corpus:-corp: ?}"
  if [ "$execs" != "?" ] && [ "$execs" -lt "$runs" ]; then
    echo "run_fuzzers: WARNING: fuzz_$t stopped at ${max_seconds} s with ${execs} of ${runs} executions" >&2
  fi
done
exit $status
