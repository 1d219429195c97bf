#!/usr/bin/env bash
# ctest label `security` (issue 25, items 2 and 7): seedsim replaces or writes
# into only output folders it wrote (their .seedsim-manifest.json lists every
# entry), and user or environment errors exit with their documented code, not
# 1. One case per run:
#   output_security_test.sh CASE SEEDSIM_BINARY DATA_DIR
# Each case runs the built seedsim program in a private temporary folder
# (mktemp -d, removed on exit) and checks the exit code, the message and that
# the user's files are untouched.
set -u
CASE=$1
source "$(dirname "$0")/lib.sh"  # cli_setup, fail, run
cli_setup output-security "$2" "$3"
CACHE="$T/cache"

# intact FILE TEXT: the user's file still holds TEXT.
intact() { [ "$(cat "$1" 2>/dev/null)" = "$2" ] || fail "$1 was changed or removed"; }
# listed DIR NAME...: DIR's manifest lists every NAME.
listed() {
  local d=$1
  shift
  python3 - "$d" "$@" <<'EOF' || fail "manifest of $d does not list $*"
import json, sys
files = json.load(open(sys.argv[1] + "/.seedsim-manifest.json"))["files"]
sys.exit(0 if all(n in files for n in sys.argv[2:]) else 1)
EOF
}

printf '[scene]\nname = "t"\n[outputs]\nreading = false\nforce_csv = true\n' >t.toml
cat >tiny.toml <<'EOT'
[bed]
sma_g_cm2 = [0.4, 0.8, 1.2, 1.6]
[calibration]
seed_types = [1]
freqs_hz = [11]
amps_mm = [4]
repeats = 2
fit_repeats = 1
offgrid_freqs_hz = [11.5]
offgrid_amps_mm = [4.5]
EOT
MC_SCENE="$SEEDSIM_DATA_DIR/libsim/montecarlo/testdata/small.toml"

case "$CASE" in
  user_folder_run)  # a user folder of .md/.csv files where `run` puts its folder: refused, not deleted
    mkdir -p out/t
    echo "my notes" >out/t/notes.md
    echo "1,2" >out/t/data.csv
    run 3 "--out: 'out/t' holds 'data.csv', which seedsim did not write" -- run t.toml --out out --cache "$CACHE"
    intact out/t/notes.md "my notes"
    intact out/t/data.csv "1,2"
    ;;
  user_folder_calibrate)  # the same for `calibrate --out`, refused before the sweep
    mkdir cal
    echo "my report" >cal/report.md
    run 3 "--out: 'cal' holds 'report.md', which seedsim did not write" -- calibrate tiny.toml --out cal --cache "$CACHE"
    intact cal/report.md "my report"
    ;;
  user_file_added_later)  # seedsim's own folder is replaced; once a user file is added, it is not
    run 0 "" -- run t.toml --out out --cache "$CACHE"
    listed out/t force.csv summary.json
    run 0 "" -- run t.toml --out out --cache "$CACHE"
    echo "mine" >out/t/mine.csv
    run 3 "'out/t' holds 'mine.csv'.*not listed in its .seedsim-manifest.json" -- run t.toml --out out --cache "$CACHE"
    intact out/t/mine.csv "mine"
    [ -f out/t/force.csv ] || fail "seedsim's own files were removed"
    ;;
  bad_manifest)  # a manifest that does not parse is no licence to replace the folder
    mkdir -p out/t
    echo "not json" >out/t/.seedsim-manifest.json
    echo "x" >out/t/report.md
    run 3 "out/t.*is not a seedsim manifest" -- run t.toml --out out --cache "$CACHE"
    intact out/t/report.md "x"
    ;;
  planted_staging)  # a user folder named like a dead run's staging folder is not removed
    mkdir -p out/.t.partial-2147483646
    echo "keep" >out/.t.partial-2147483646/keep.txt
    run 0 "" -- run t.toml --out out --cache "$CACHE"
    intact out/.t.partial-2147483646/keep.txt "keep"
    ;;
  montecarlo_user_folder)  # montecarlo --out never overwrites a user's report.md; merge --out neither
    mkdir mc
    echo "my report" >mc/report.md
    run 3 "--out: 'mc' holds 'report.md', which seedsim did not write" -- montecarlo "$MC_SCENE" --samples 1 --seed 1 --out mc
    intact mc/report.md "my report"
    [ ! -e mc/results.sqlite ] || fail "montecarlo wrote into the refused folder"
    run 0 "" -- montecarlo "$MC_SCENE" --samples 1 --seed 1 --out run1
    listed run1 results.sqlite cache report.md samples.csv summary.json
    run 0 "" -- montecarlo "$MC_SCENE" --samples 1 --seed 1 --out run1  # its own folder: resumed
    mkdir merged
    echo "my summary" >merged/summary.json
    run 3 "--out: 'merged' holds 'summary.json', which seedsim did not write" -- merge run1 --scene "$MC_SCENE" --out merged
    intact merged/summary.json "my summary"
    echo "mine" >run1/notes.txt
    run 3 "'run1' holds 'notes.txt'" -- montecarlo "$MC_SCENE" --samples 1 --seed 1 --out run1
    intact run1/notes.txt "mine"
    ;;
  tables_user_file)  # calibrate --tables overwrites only tables seedsim wrote; other files stay
    mkdir tabs
    echo "my table" >tabs/calibration.csv
    run 3 "--tables: 'tabs' holds 'calibration.csv', which seedsim did not write" -- \
      calibrate tiny.toml --out cal --tables tabs --cache "$CACHE"
    intact tabs/calibration.csv "my table"
    [ ! -e cal ] || fail "the sweep ran although --tables was refused"
    mkdir tabs2
    echo "my scene" >tabs2/my.toml
    run 0 "" -- calibrate tiny.toml --out cal --tables tabs2 --cache "$CACHE"
    listed tabs2 calibration.csv global.csv interpolation.csv errors.csv readings.csv
    intact tabs2/my.toml "my scene"
    run 0 "" -- calibrate tiny.toml --out cal --tables tabs2 --cache "$CACHE"  # its own tables: rewritten
    ;;
  bench_user_folder)  # bench --out writes in place: only into a folder seedsim wrote
    mkdir b
    echo "my bench" >b/bench.md
    run 3 "--out: 'b' holds 'bench.md', which seedsim did not write" -- bench --quick --out b --scene "$SEEDSIM_DATA_DIR/calibration/default.toml"
    intact b/bench.md "my bench"
    ;;
  committed_manifests)  # the committed output folders carry a manifest listing every file in them
    for d in reports/calibration reports/montecarlo; do
      python3 - "$SEEDSIM_DATA_DIR/$d" <<'EOF' || fail "$d: manifest does not list every file"
import json, os, sys
d = sys.argv[1]
files = set(json.load(open(d + "/.seedsim-manifest.json"))["files"])
sys.exit(0 if all(n in files for n in os.listdir(d) if n != ".seedsim-manifest.json") else 1)
EOF
    done
    listed "$SEEDSIM_DATA_DIR/calibration" calibration.csv global.csv interpolation.csv errors.csv readings.csv
    ;;
  # --- item 7: user or environment errors exit with their documented code, not 1
  nyquist_scene)  # each value in range, together impossible: a scene error naming file, line and key
    printf '[force]\nsample_hz = 5000\n[sensors]\nnatural_freq_hz = 20000\n' >nyq.toml
    run 3 "nyq.toml:4: key 'sensors.natural_freq_hz'.*below half of force.sample_hz" -- run nyq.toml --out out --cache "$CACHE"
    printf '[force]\nsample_hz = 5000\n[sensors]\nfrontend_bandwidth_hz = 3000\n' >nyq2.toml
    run 3 "nyq2.toml:4: key 'sensors.frontend_bandwidth_hz'" -- run nyq2.toml --out out --cache "$CACHE"
    printf '[force]\nsample_hz = 5000\n[sensors]\nnoise_v_per_sqrt_hz = 1e-6\nnoise_bandwidth_hz = 4000\n' >nyq3.toml
    run 3 "nyq3.toml:5: key 'sensors.noise_bandwidth_hz'" -- run nyq3.toml --out out --cache "$CACHE"
    ;;
  cache_dir_file)  # --cache-dir names a file
    echo "not a folder" >afile
    run 3 "afile" -- run t.toml --out out --cache-dir afile
    intact afile "not a folder"
    ;;
  out_disk_full | cache_disk_full | out_read_only | cache_read_only | montecarlo_read_only)
    # A small tmpfs (full disk) or a read-only mount, in a private user and
    # mount namespace (skipped where the kernel does not allow one).
    unshare -rm true 2>/dev/null || { echo "skip [$CASE]: no user namespaces here"; exit 77; }
    mkdir -p mnt
    case "$CASE" in
      *disk_full) opts="size=16k" ;;
      *) opts="ro" ;;
    esac
    case "$CASE" in
      out_*) args=(run t.toml --out "$T/mnt/out" --cache "$CACHE") ;;
      cache_*) args=(run t.toml --out "$T/out" --cache "$T/mnt/cache") ;;
      montecarlo_*) args=(montecarlo "$MC_SCENE" --samples 1 --seed 1 --out "$T/mnt/mc") ;;
    esac
    timeout 300 unshare -rm bash -c 'mount -t tmpfs -o "$1" tmpfs "$2" && shift 2 && exec "$@"' _ "$opts" "$T/mnt" \
      "$SEEDSIM" "${args[@]}" >"$T/out.txt" 2>&1 </dev/null
    rc=$?
    [ "$rc" = 3 ] || fail "seedsim ${args[*]} on a ${opts} mount: exit code $rc, expected 3"
    grep -Eq "No space left|Read-only file system|not writable" "$T/out.txt" || fail "the message does not say why"
    ;;
  *)
    echo "unknown case $CASE"
    exit 2
    ;;
esac
echo "ok [$CASE]"
