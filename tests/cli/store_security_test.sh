#!/usr/bin/env bash
# ctest label `security` (issue 25, item 4): Monte Carlo stores that cannot mix.
# One case per run:
#   store_security_test.sh CASE SEEDSIM_BINARY DATA_DIR
# Each case runs the built seedsim program on the small test scene
# (libsim/montecarlo/testdata/small.toml, one sample = 3 readings) in a private
# temporary folder (mktemp -d, removed on exit), crafts stores with the sqlite3
# program where it needs a hostile one, and checks exit codes and messages.
set -u
CASE=$1
SRC=$(cd "$(dirname "$0")/../.." && pwd)
source "$SRC/tests/cli/lib.sh"  # cli_setup, fail, run
BG=""
cli_setup store-security "$2" "$3"
CLI_ON_EXIT='[ -z "$BG" ] || { kill "$BG" 2>/dev/null; wait "$BG" 2>/dev/null; }'
cp "$SRC/libsim/montecarlo/testdata/small.toml" s.toml
S=s.toml
command -v sqlite3 >/dev/null || { echo "FAIL [$CASE]: the sqlite3 program is needed (bash .ci/setup)"; exit 1; }

# mc OUT SAMPLES SEED [args...]: a Monte Carlo run of the small scene that must succeed.
mc() {
  local out=$1 n=$2 seed=$3
  shift 3
  run 0 "" -- montecarlo $S --samples "$n" --seed "$seed" --out "$out" "$@"
}
q() { sqlite3 -batch "$1/results.sqlite" "$2"; }

case "$CASE" in
  refused_merge_store)  # a refused merge leaves nothing a later run could "resume"
    mc a 1 5
    mc b 1 6
    run 3 "b/results.sqlite is another run \(seed = 6" -- merge --scene $S a b --out m
    [ ! -e m/results.sqlite ] || fail "the refused merge left m/results.sqlite"
    mc m 1 6
    cmp -s m/samples.csv b/samples.csv || fail "the seed-6 run in the refused merge's folder is not the seed-6 run"
    # A store with samples but no run record (as older merges left them) is refused, not resumed.
    mkdir x && cp a/results.sqlite a/.seedsim-manifest.json x/ && q x "DELETE FROM meta"
    run 3 "x/results.sqlite: holds samples but no run record" -- montecarlo $S --samples 1 --seed 5 --out x
    run 3 "x/results.sqlite: no run record" -- merge --scene $S x --out m2 ;;
  samples_negative)  # --samples -1 does not wrap to 2^64-1 (and materialise the queue)
    ulimit -v 4000000 2>/dev/null
    run 2 "--samples must be in 1\.\.10000000, got -1" -- montecarlo $S --samples -1 --seed 5 --out o
    run 2 "--samples must be in 1\.\.10000000, got 0" -- montecarlo $S --samples 0 --seed 5 --out o
    run 2 "--samples must be in" -- montecarlo $S --samples 10000001 --seed 5 --out o
    [ ! -e o ] || fail "a refused run created its output folder" ;;
  jobs_huge)  # --jobs 100000 is refused
    run 2 "--jobs must be in 1\.\.1024, got 100000" -- montecarlo $S --samples 1 --seed 5 --jobs 100000 --out o
    run 2 "--jobs must be in" -- montecarlo $S --samples 1 --seed 5 --jobs 0 --out o
    [ ! -e o ] || fail "a refused run created its output folder" ;;
  seed_negative)  # --seed -1 does not wrap
    run 2 "--seed must be >= 0, got -1" -- montecarlo $S --samples 1 --seed -1 --out o
    [ ! -e o ] || fail "a refused run created its output folder" ;;
  replay_negative)  # --replay -2 is refused, not a whole run
    run 2 "--replay K needs 0 <= K < --samples \(1\), got -2" -- montecarlo $S --samples 1 --seed 5 --replay -2 --out o
    run 2 "--replay K needs" -- montecarlo $S --samples 1 --seed 5 --replay -1 --out o
    [ ! -e o ] || fail "a refused replay ran" ;;
  other_seed_store)  # a store of another seed is refused (exit 3, file named) and left as it was
    mc a 1 5
    cp a/samples.csv before.csv
    run 3 "a/results.sqlite holds a different run \(seed = 5, this run: 6\)" -- montecarlo $S --samples 1 --seed 6 --out a
    run 3 "a/results.sqlite holds a different run \(samples = 1, this run: 2\)" -- montecarlo $S --samples 2 --seed 5 --out a
    [ "$(q a 'SELECT count(*) FROM samples')" = 1 ] || fail "the refused runs changed the store"
    cmp -s a/samples.csv before.csv || fail "samples.csv changed" ;;
  shard_index_out_of_range)  # a shard holding sample 6 of a 4-sample run is refused
    mc s 4 5 --shard 0/4
    mc t 4 5 --shard 1/4
    cp -r s s6 && q s6 "UPDATE samples SET idx = 6, record = replace(record, '\"index\":0', '\"index\":6')"
    run 3 "s6/results.sqlite: mc 6: index 6 outside 0\.\.3" -- merge --scene $S s6 t --out m
    [ ! -e m/results.sqlite ] || fail "the refused merge wrote m/results.sqlite"
    # ... and so is a sample of another shard, and a row whose record is another index.
    cp -r s s1 && q s1 "UPDATE samples SET idx = 1, record = replace(record, '\"index\":0', '\"index\":1')"
    run 3 "s1/results.sqlite: mc 1: .*(not those of this index|does not belong to shard 0/4)" -- merge --scene $S s1 t --out m
    cp -r s s2 && q s2 "UPDATE samples SET idx = 4"
    run 3 "s2/results.sqlite: mc row 4 holds the record of index 0" -- merge --scene $S s2 t --out m
    run 0 "" -- merge --scene $S s t --out m ;;
  readonly_shard)  # read-only shards merge, and are not changed by it
    mc s0 2 5 --shard 0/2
    mc s1 2 5 --shard 1/2
    for d in s0 s1; do q $d "PRAGMA journal_mode=DELETE" >/dev/null; done
    chmod -R a-w s0 s1
    before=$(find s0 s1 -printf "%p %s %m %T@\n" | sort; sha256sum s0/results.sqlite s1/results.sqlite)
    run 0 "2 inputs" -- merge --scene $S s0 s1 --out m
    after=$(find s0 s1 -printf "%p %s %m %T@\n" | sort; sha256sum s0/results.sqlite s1/results.sqlite)
    [ "$before" = "$after" ] || fail "merge changed its inputs: $(diff <(echo "$before") <(echo "$after"))"
    [ "$(q m 'SELECT count(*) FROM samples')" = 2 ] || fail "the merge does not hold 2 samples" ;;
  locked_folder)  # a second run on a folder in use is refused up front (exit 3), the first is unharmed
    # The first run's worker hangs on sample 1 (test hook), so it holds the folder for sure.
    SEEDSIM_TEST_HANG_SAMPLES=1 "$SEEDSIM" montecarlo $S --samples 2 --seed 5 --out o >first.txt 2>&1 </dev/null &
    BG=$!
    for i in $(seq 1 600); do
      [ "$(q o 'SELECT count(*) FROM samples' 2>/dev/null)" = 1 ] && break
      sleep 0.2
    done
    [ "$(q o 'SELECT count(*) FROM samples' 2>/dev/null)" = 1 ] || fail "the first run did not start"
    run 3 "o: in use by another seedsim montecarlo or merge" -- montecarlo $S --samples 2 --seed 5 --out o
    ! grep -q "computed" "$T/out.txt" || fail "the second run computed"
    mc a 2 5 --shard 0/2
    run 3 "o: in use by another seedsim" -- merge --scene $S a --out o
    kill "$BG"; wait "$BG" 2>/dev/null; BG=""
    [ "$(q o 'SELECT count(*) FROM samples')" = 1 ] || fail "the store of the first run changed"
    # Its lock died with it: the same command resumes.
    mc o 2 5
    [ "$(q o 'SELECT count(*) FROM samples')" = 2 ] || fail "the resumed run did not finish" ;;
  nonphysical_draw)  # R <= 0 drawn: the sample fails with its reason, the others are computed
    # r1 uniform on 100 kohm +- 300 kohm: below 0 for u < 1/3, so exactly one of 3 LHS samples.
    sed -i 's/^nominal = 100e3$/nominal = 100e3\nkind = "absolute"/; s/^tol = 0.001$/tol = 300e3/' $S
    grep -q 'tol = 300e3' $S || fail "could not edit the scene"
    mc o 3 5 --jobs 2
    neg=$(q o "SELECT count(*) FROM samples WHERE json_extract(record, '\$.values') LIKE '-%'")
    bad=$(q o "SELECT count(*) FROM samples WHERE status = 'failed' AND json_extract(record, '\$.reason') LIKE 'non-physical draw: r.xchain.xdiff.r1 = -% (a resistance must be > 0 ohm)'")
    [ "$neg" -ge 1 ] || fail "no draw below 0 (the test's premise)"
    [ "$bad" = "$neg" ] || fail "$neg draws below 0 but $bad samples failed as non-physical"
    grep -q "non-physical draw: r.xchain.xdiff.r1 = -" o/samples.csv || fail "samples.csv does not give the reason"
    grep -Eq '"failed": '"$neg"'[,}]' o/summary.json || fail "summary.json does not count them as failed"
    # Replay gives the same row.
    k=$(q o "SELECT idx FROM samples WHERE status = 'failed' LIMIT 1")
    run 0 '"identical":true' -- montecarlo $S --samples 3 --seed 5 --replay "$k" --json --out o ;;
  unknown_target)  # an unknown tolerance target is refused at load (exit 3, file and line)
    printf '\n[[tolerance]]\ntarget = "r.xchain.xdiff.r99"\nnominal = 1e3\ntol = 0.01\n' >>$S
    line=$(grep -n 'r.xchain.xdiff.r99' $S | cut -d: -f1)
    run 3 "s.toml:$((line - 1)): key 'tolerance.target': unknown target 'r.xchain.xdiff.r99'" -- montecarlo $S --samples 1 --seed 5 --out o
    [ ! -e o/results.sqlite ] || fail "a refused run created a store"
    run 3 "unknown target 'r.xchain.xdiff.r99'" -- montecarlo $S --samples 1 --seed 5 --replay 0 --out o ;;
  inf_record)  # a record with worst = inf is refused (the old merge looped forever)
    mc s0 2 5 --shard 0/2
    mc s1 2 5 --shard 1/2
    q s0 "UPDATE samples SET record = json_set(record, '\$.worst', 'inf;inf')"
    run 3 "s0/results.sqlite: mc 0: an infinite reading or error" -- merge --scene $S s0 s1 --out m
    cp -r s1 s2 && q s2 "UPDATE samples SET record = json_set(record, '\$.readings', '1e999;0;0')"
    run 3 "s2/results.sqlite: mc 1: an infinite reading or error" -- merge --scene $S s2 --out m
    cp -r s1 s3 && q s3 "UPDATE samples SET record = json_set(record, '\$.wall_s', 'x')"
    run 3 "s3/results.sqlite: mc row 1: field 'wall_s' is not a number" -- merge --scene $S s3 --out m
    [ ! -e m/results.sqlite ] || fail "a refused merge wrote m/results.sqlite" ;;
  recursive_view)  # a shard whose samples table is an endless recursive view is refused at once
    mc s0 2 5 --shard 0/2
    q s0 "ALTER TABLE samples RENAME TO s2; CREATE VIEW samples AS WITH RECURSIVE r(kind, idx, record, status) AS (SELECT kind, idx, record, status FROM s2 UNION ALL SELECT kind, idx + 2, record, status FROM r) SELECT * FROM r"
    run 3 "s0/results.sqlite: 'samples' is a view, not a table" -- merge --scene $S s0 --out m
    run 3 "'samples' is a view, not a table" -- montecarlo $S --samples 2 --seed 5 --shard 0/2 --out s0 ;;
  short_arrays)  # a record with short arrays is refused without a crash
    mc s0 2 5 --shard 0/2
    mc s1 2 5 --shard 1/2
    q s0 "UPDATE samples SET record = json_set(record, '\$.readings', '0.5', '\$.err_nominal', '', '\$.err_factory', '')"
    run 3 "s0/results.sqlite: mc 0: 1 readings, the plan has 3" -- merge --scene $S s0 s1 --out m
    cp -r s1 s2 && q s2 "UPDATE samples SET record = json_set(record, '\$.values', '1;2')"
    run 3 "s2/results.sqlite: mc 1: 2 drawn values, the plan has 6" -- merge --scene $S s2 --out m
    cp -r s1 s3 && q s3 "UPDATE samples SET record = json_set(record, '\$.worst', '1')"
    run 3 "s3/results.sqlite: mc row 1: field 'worst' needs 2 numbers" -- merge --scene $S s3 --out m ;;
  incomplete_shard)  # a shard killed part-way is not merged as if it were finished
    mc s0 4 5 --shard 0/2
    q s0 "DELETE FROM samples WHERE idx = 2"
    run 3 "s0/results.sqlite: shard 0/2 holds 1 of its 2 samples" -- merge --scene $S s0 --out m ;;
  *) echo "unknown case $CASE"; exit 2 ;;
esac
echo "ok [$CASE]"
