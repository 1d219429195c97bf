#!/usr/bin/env bash
# CLI-level tests of untrusted input (ctest label `security`): the built
# seedsim program runs on crafted scenes in a temporary folder; each case
# checks the exit code and the message. Usage:
#   untrusted_input_test.sh SEEDSIM_BINARY DATA_DIR
# Every case listed in issue 11 ("Why") has one check here.
set -u
source "$(dirname "$0")/lib.sh"  # cli_setup
cli_setup untrusted "$1" "$2"
CACHE="$T/cache"
failures=0
cases=0

# check NAME EXPECTED_RC MESSAGE_REGEX -- seedsim args...
# Runs with a 60 s timeout (a hang is a failure); stderr+stdout to $T/last.out.
check() {
  local name=$1 want=$2 regex=$3
  shift 4
  cases=$((cases + 1))
  timeout 60 "$SEEDSIM" "$@" >"$T/last.stdout" 2>"$T/last.stderr" </dev/null
  local rc=$?
  cat "$T/last.stdout" "$T/last.stderr" >"$T/last.out"
  if [ "$rc" != "$want" ]; then
    echo "FAIL [$name]: exit code $rc, expected $want"; sed 's/^/    /' "$T/last.out" | head -5
    failures=$((failures + 1))
    return 1
  fi
  if [ -n "$regex" ] && ! grep -Eq -- "$regex" "$T/last.out"; then
    echo "FAIL [$name]: message does not match /$regex/"; sed 's/^/    /' "$T/last.out" | head -5
    failures=$((failures + 1))
    return 1
  fi
  echo "ok   [$name] exit $rc"
  return 0
}
# expect NAME CONDITION-COMMAND...: an extra assertion.
expect() {
  local name=$1
  shift
  cases=$((cases + 1))
  if "$@"; then echo "ok   [$name]"; else echo "FAIL [$name]"; failures=$((failures + 1)); fi
}
absent() { [ ! -e "$1" ]; }
no_match() { ! grep -Eq -- "$1" "$2"; }
empty_file() { [ ! -s "$1" ]; }

# --- 1. circuit.params names never become ngspice commands ----------------
cat >inj_shell.toml <<EOT
[circuit.params]
"r.xchain.xdiff.r1 = 20e3; shell touch $T/PWNED #" = 10e3
EOT
check params-shell 3 "inj_shell.toml:2: key 'circuit.params" -- run inj_shell.toml --out out --cache "$CACHE"
expect params-shell-no-file absent "$T/PWNED"

cat >inj_tick.toml <<EOT
[circuit.params]
"r.xchain.xdiff.r1\`touch $T/PWNED2\`" = 10e3
EOT
check params-backtick 3 "inj_tick.toml:2: key 'circuit.params" -- run inj_tick.toml --out out --cache "$CACHE"
expect params-backtick-no-file absent "$T/PWNED2"

cat >inj_json.toml <<'EOT'
[circuit.params]
"r.xchain.xdiff.r1 = 20e3; cd /; shell pwd" = 10e3
EOT
check params-json 3 "circuit.params" -- run inj_json.toml --out out --cache "$CACHE" --json
expect params-json-stdout-empty empty_file "$T/last.stdout"

printf '[circuit.params]\nquit = 1\n' >inj_quit.toml
check params-quit 3 "inj_quit.toml:2: key 'circuit.params.quit'" -- run inj_quit.toml --out out --cache "$CACHE"
printf '[circuit.params]\n"source" = 1\n' >inj_source.toml
check params-source 3 "key 'circuit.params.source'" -- run inj_source.toml --out out --cache "$CACHE"
printf '[circuit.params]\n"r.xchain.xdiff.r9" = 1e3\n' >unknown_inst.toml
check params-unknown-instance 3 "unknown_inst.toml:2: key 'circuit.params.r.xchain.xdiff.r9': no instance" -- run unknown_inst.toml --out out --cache "$CACHE"
printf '[circuit.params]\n"r.xchain.xdiff.r1" = nan\n' >param_nan.toml
check params-nan 3 "param_nan.toml:2: .*finite" -- run param_nan.toml --out out --cache "$CACHE"
printf '[circuit.params]\n"r.xchain.xdiff.r1" = inf\n' >param_inf.toml
check params-inf 3 "param_inf.toml:2: .*finite" -- run param_inf.toml --out out --cache "$CACHE"
printf '[circuit.params]\n"r.xchain.xdiff.r1" = 101e3\n' >param_ok.toml
check params-valid 0 "" -- run param_ok.toml --out out --cache "$CACHE" --json
# Listing the circuit's instances must not leak onto standard output: one JSON object there.
expect params-valid-json-only python3 -c 'import json,sys; s=open(sys.argv[1]).read(); json.loads(s); assert s.count("\n") == 1' "$T/last.stdout"

printf '[outputs]\nnode_waveforms = ["v(out); shell touch %s/PWNED6"]\n' "$T" >inj_save.toml
check node-waveforms-command 3 "inj_save.toml:2: key 'outputs.node_waveforms': .* is not a vector name" -- run inj_save.toml --out out --cache "$CACHE"
expect node-waveforms-no-file absent "$T/PWNED6"

# --- 1. bench netlists: confined, circuits only, no foreign lines quoted ---
printf '[circuit]\nbench_netlist = "/etc/passwd"\n' >nl_abs.toml
check netlist-absolute-outside 3 "nl_abs.toml:2: key 'circuit.bench_netlist'.*outside" -- run nl_abs.toml --out out --cache "$CACHE"
expect netlist-absolute-no-quote no_match "root:" "$T/last.out"
printf '[circuit]\nbench_netlist = "../../../../../../../../etc/passwd"\n' >nl_dotdot.toml
check netlist-dotdot 3 "key 'circuit.bench_netlist'.*outside" -- run nl_dotdot.toml --out out --cache "$CACHE"
expect netlist-dotdot-no-quote no_match "root:" "$T/last.out"
printf '[circuit]\nbench_netlist = "/dev/zero"\n' >nl_zero.toml
check netlist-dev-zero 3 "key 'circuit.bench_netlist'" -- run nl_zero.toml --out out --cache "$CACHE"
mkdir -p sub
cat >sub/control.cir <<EOT
bench with a control block
.include $SEEDSIM_DATA_DIR/netlists/chain.cir
Vsens1 s1 0 external
Vsens2 s2 0 external
Vdd vdd 0 dc 5
.control
shell touch $T/PWNED3
.endc
.end
EOT
printf '[circuit]\nbench_netlist = "control.cir"\n' >sub/nl_control.toml
check netlist-control-block 3 "control.cir:6: '.control' blocks" -- run sub/nl_control.toml --out out --cache "$CACHE"
expect netlist-control-no-file absent "$T/PWNED3"
printf 'bench\nshell touch %s/PWNED4\n.end\n' "$T" >sub/shell.cir
printf '[circuit]\nbench_netlist = "shell.cir"\n' >sub/nl_shell.toml
check netlist-shell-line 3 "shell.cir:2: 'shell' is a simulator command" -- run sub/nl_shell.toml --out out --cache "$CACHE"
expect netlist-shell-no-file absent "$T/PWNED4"
printf 'bench\n.include /etc/shadow\n.end\n' >sub/inc.cir
printf '[circuit]\nbench_netlist = "inc.cir"\n' >sub/nl_inc.toml
check netlist-include-outside 3 "inc.cir:2: included file '/etc/shadow' resolves outside" -- run sub/nl_inc.toml --out out --cache "$CACHE"
printf 'bench\n.include ../../../../../../etc/passwd\n.end\n' >sub/inc2.cir
printf '[circuit]\nbench_netlist = "inc2.cir"\n' >sub/nl_inc2.toml
check netlist-include-dotdot 3 "included file .* resolves outside" -- run sub/nl_inc2.toml --out out --cache "$CACHE"
expect netlist-include-no-quote no_match "root:" "$T/last.out"
printf '*ng_script\nshell touch %s/PWNED5\n' "$T" >sub/script.cir
printf '[circuit]\nbench_netlist = "script.cir"\n' >sub/nl_script.toml
check netlist-ng-script 3 "ng_script" -- run sub/nl_script.toml --out out --cache "$CACHE"
expect netlist-script-no-file absent "$T/PWNED5"

# --- 2. outputs stay where the user said ----------------------------------
mkdir -p nest
printf '[scene]\nname = "../escaped"\n[outputs]\nreading = false\nforce_csv = true\n' >name_dotdot.toml
check name-dotdot 3 "name_dotdot.toml:2: key 'scene.name': a name, not a path" -- run name_dotdot.toml --out nest/out --cache "$CACHE"
expect name-dotdot-nothing-written absent "$T/nest/escaped"
printf '[scene]\nname = "%s/abs"\n[outputs]\nreading = false\nforce_csv = true\n' "$T" >name_abs.toml
check name-absolute 3 "key 'scene.name'" -- run name_abs.toml --out nest/out --cache "$CACHE"
expect name-absolute-nothing-written absent "$T/abs"
# A rerun replaces the folder as a whole: no file of the older run is left.
printf '[scene]\nname = "mix"\n[outputs]\nreading = false\nforce_csv = true\n' >mix1.toml
printf '[scene]\nname = "mix"\n[outputs]\nreading = false\nsensor_csv = true\n' >mix2.toml
check rerun-first 0 "" -- run mix1.toml --out nest/out --cache "$CACHE"
check rerun-second 0 "" -- run mix2.toml --out nest/out --cache "$CACHE"
expect rerun-no-mixture absent "$T/nest/out/mix/force.csv"
expect rerun-new-files test -f "$T/nest/out/mix/sensors.csv" -a -f "$T/nest/out/mix/summary.json"
expect rerun-no-staging-left test -z "$(ls -A "$T/nest/out" | grep partial)"

# --- 3. gates that cannot be bypassed --------------------------------------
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
for bad in -1 nan inf 0 -inf; do
  check "max-error-$bad" 2 "max-error" -- calibrate tiny.toml --out cal --cache "$CACHE" "--max-error=$bad"
done
check gate-line-passed 0 "gate passed: [0-9.]+ % <= 50" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 50
check gate-line-failed 5 "GATE FAILED" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 0.000001
check gate-json 0 '"gate":\{"max_error_pct":50' -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 50 --json
for bad in -1 nan 0; do
  check "max-offgrid-error-$bad" 2 "max-offgrid-error" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 50 "--max-offgrid-error=$bad"
done
check offgrid-gate-needs-max-error 2 "needs --max-error" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-offgrid-error 5
# A loose headline bound but an impossible off-grid bound fails on the off-grid settings alone.
check offgrid-gate-failed 5 "GATE FAILED: off grid [0-9.]+ % > [0-9.]+ % \(--max-offgrid-error\)" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 50 --max-offgrid-error 0.000001
check offgrid-gate-passed 0 "off-grid gate passed" -- calibrate tiny.toml --out cal --cache "$CACHE" --max-error 50 --max-offgrid-error 50

# --- 4. caches that cannot lie ------------------------------------------------
C2="$T/cache2"
printf '[bed]\nsma_g_cm2 = 0.5\n[scene]\nname = "k05"\n' >k05.toml
printf '[bed]\nsma_g_cm2 = 1.5\n[scene]\nname = "k15"\n' >k15.toml
check cache-fill-a 0 "" -- run k05.toml --out out --cache "$C2" --json
ra=$(grep -o '"reading_v":[^,}]*' "$T/last.stdout" | head -1)
check cache-fill-b 0 "" -- run k15.toml --out out --cache "$C2" --json
rb=$(grep -o '"reading_v":[^,}]*' "$T/last.stdout" | head -1)
mapfile -t entries < <(ls -t "$C2"/circuit/*.bin)
if [ ${#entries[@]} -eq 2 ]; then
  mv "${entries[0]}" "$T/swap" && mv "${entries[1]}" "${entries[0]}" && mv "$T/swap" "${entries[1]}"
fi
check cache-swap-detected 0 "belongs to another input" -- run k05.toml --out out --cache "$C2" --json
ra2=$(grep -o '"reading_v":[^,}]*' "$T/last.stdout" | head -1)
expect cache-swap-same-reading test "$ra" = "$ra2" -a "$ra" != "$rb"
check cache-swap-once 0 "" -- run k05.toml --out out --cache "$C2" --json
expect cache-swap-reported-once no_match "belongs to another input" "$T/last.out"
for f in "$C2"/force/*.wf; do printf 'X' | dd of="$f" bs=1 seek=200 conv=notrunc status=none; done
check force-cache-damage-reported 0 "force cache entry .* corrupt" -- run k15.toml --out out2 --cache "$T/cache2"

# --- 5. exit codes that mean what the README says ---------------------------
printf '[vibration]\ndirection = [1, 0, 0]\n' >dir_x.toml
check direction-x 3 "dir_x.toml:2: key 'vibration.direction'" -- run dir_x.toml --out out --cache "$CACHE"
printf '[vibration]\ndirection = [0, 0.6, 0.8]\n' >dir_tilt.toml
check direction-tilted 3 "key 'vibration.direction'" -- run dir_tilt.toml --out out --cache "$CACHE"
for n in 2 3; do
  printf '[outputs]\nspectra = true\n[circuit]\naverage_cycles = %d\n' "$n" >spectra$n.toml
  check "spectra-average-cycles-$n" 0 "" -- run spectra$n.toml --out out --cache "$CACHE" --json
  expect "spectra-average-cycles-$n-psi" grep -q '"psi_deg"' "$T/last.stdout"
done
# chain's numbers stay in the scene keys' ranges: no internal error (exit 1) from inf or 1e22.
for v in inf 1e400 1e22 nan -3; do
  check "chain-freq-$v" 2 "--freq-hz must be in 5..20 Hz" -- chain --freq-hz "$v" --duration-s 0.2
done
check chain-weight-inf 2 "--weights-n: weights must be in 0..100 N" -- chain --weights-n 0,inf --duration-s 0.2
touch afile
check out-is-a-file 3 "--out" -- run param_ok.toml --out afile --cache "$CACHE"
check out-unwritable 3 "--out" -- run param_ok.toml --out /proc/seedsim-out --cache "$CACHE"
check calibrate-out-is-a-file 3 "--out" -- calibrate tiny.toml --out afile --cache "$CACHE"
check calibrate-out-unwritable 3 "--out" -- calibrate tiny.toml --out /proc/seedsim-out --cache "$CACHE"
for d in 0.05 0.1 0.36; do
  printf '[force]\nduration_s = %s\n' "$d" >dur.toml
  check "duration-$d" 3 "dur.toml:2: key 'force.duration_s': .* shorter than" -- run dur.toml --out out --cache "$CACHE"
done
printf '[force]\nduration_s = 0.37\n' >dur_ok.toml
check duration-0.37 0 "" -- run dur_ok.toml --out out --cache "$CACHE"
check jobs-1000 2 "--jobs" -- calibrate tiny.toml --out cal --cache "$CACHE" --jobs 1000
check jobs-0 2 "--jobs" -- calibrate tiny.toml --out cal --cache "$CACHE" --jobs 0
printf '[force]\nmodel = "full"\n[bed]\npatch_mm = 5\n' >patch_small.toml
check full-model-small-patch 3 "patch_small.toml:2: key 'force.model': the full force model cannot run this scene: patch too small" -- run patch_small.toml --out out --cache "$CACHE"
mkfifo fifo.toml
check fifo-scene 3 "fifo.toml: not a regular file" -- run fifo.toml --out out --cache "$CACHE"
mkdir dir.toml
check directory-scene 3 "dir.toml: is a directory" -- run dir.toml --out out --cache "$CACHE"
check calibrate-fifo-scene 3 "not a regular file" -- calibrate fifo.toml --out cal --cache "$CACHE"

echo "$((cases - failures)) of $cases checks passed"
[ "$failures" -eq 0 ]
