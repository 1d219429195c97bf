#!/usr/bin/env bash
# `seedsim calibrate` killed with SIGKILL several times and rerun with the same
# command finishes with tables bit-identical to an uninterrupted run, reuses
# exactly the readings finished before the kills, and says how many.
# Usage: resume_test.sh SEEDSIM_BINARY DATA_DIR   (ctest label `security`)
set -u
source "$(dirname "$0")/lib.sh"  # cli_setup, fail
cli_setup resume "$1" "$2"
cat >tiny.toml <<'EOT'
[bed]
sma_g_cm2 = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6]
[calibration]
seed_types = [1]
freqs_hz = [10, 11, 12]
amps_mm = [4]
repeats = 4
fit_repeats = 2
offgrid_freqs_hz = [11.5]
offgrid_amps_mm = [4.5]
EOT
TABLES="calibration.csv global.csv errors.csv readings.csv"

"$SEEDSIM" calibrate tiny.toml --out ref --cache refcache --jobs 2 2>ref.log || fail "reference run: $(tail -3 ref.log)"
total=$(grep -o '[0-9]* of [0-9]* readings reused' ref.log | awk '{print $3}')
[ "$total" -gt 0 ] || fail "no reading count in the reference log"

# Kill the same command at increasing moments until it has been killed while
# running at least 3 times (or finished by itself). Each rerun reuses what the
# last one finished, so the job (about 100 readings) must outlast several
# short runs even when a reading takes 30 ms (the split reading); the first
# moments are short for the same reason.
kills=0
for delay in 0.2 0.3 0.4 0.5 0.6 0.8 1.0 1.3 1.6 2.0 2.5 3.0 4.0 5.0; do
  "$SEEDSIM" calibrate tiny.toml --out res --cache rescache --jobs 2 >/dev/null 2>kill.log &
  pid=$!
  sleep "$delay"
  if kill -KILL "$pid" 2>/dev/null; then
    kills=$((kills + 1))
  fi
  wait "$pid" 2>/dev/null
  # The report folder is never half-written: absent, or complete.
  if [ -d res ]; then
    for f in $TABLES summary.json report.md; do [ -f "res/$f" ] || fail "killed run left res/ without $f"; done
  fi
  done_entries=$(ls rescache/circuit/*.bin 2>/dev/null | wc -l)
  echo "kill after ${delay} s: killed=$kills, finished readings in the cache: $done_entries of $total"
  [ "$kills" -ge 3 ] && [ "$done_entries" -ge 2 ] && break
done
[ "$kills" -ge 3 ] || fail "could not kill the run 3 times (machine too fast?)"
before=$(ls rescache/circuit/*.bin 2>/dev/null | wc -l)

"$SEEDSIM" calibrate tiny.toml --out res --cache rescache --jobs 2 2>final.log || fail "final run: $(tail -3 final.log)"
line=$(grep -o '[0-9]* of [0-9]* readings reused from the cache ([^)]*), [0-9]* computed' final.log)
[ -n "$line" ] || fail "final run does not say how many readings it reused"
reused=$(echo "$line" | awk '{print $1}')
computed=$(echo "$line" | sed 's/.*), \([0-9]*\) computed/\1/')
echo "final run: $line (cache held $before finished readings)"
[ "$reused" -eq "$before" ] || fail "reused $reused readings, but $before were finished"
[ $((reused + computed)) -eq "$total" ] || fail "reused + computed != $total"
for f in $TABLES; do
  cmp -s "ref/$f" "res/$f" || fail "$f differs from the uninterrupted run"
done
echo "ok: $kills kills, $reused of $total readings reused, tables bit-identical ($TABLES)"
