#!/usr/bin/env bash
# ctest label `security` (issue 25, items 1 and 5): ngspice reads only what
# seedsim vetted. One case per run:
#   netlist_security_test.sh CASE SEEDSIM_BINARY DATA_DIR
# Each case runs the built seedsim program in a private temporary folder
# (mktemp -d, removed on exit) and checks the exit code, the message and that
# no marker file was created by a planted command.
set -u
CASE=$1
source "$(dirname "$0")/lib.sh"  # cli_setup, fail, run
cli_setup netlist-security "$2" "$3"
CLI_TIMEOUT=120
mkdir -p sub
# ngspice lower-cases command lines, so planted commands use this lower-case,
# relative marker name (the working folder is $T).
MARK=marker

no_marker() { [ ! -e "$T/$MARK" ] || fail "the planted command ran ($MARK exists)"; }
# bench FILE [EXTRA LINE...]: the shipped chain bench with extra lines first.
bench() {
  local file=$1
  shift
  {
    echo "bench for $CASE"
    for l in "$@"; do echo "$l"; done
    sed -e '1d' -e "s|^.include chain.cir|.include $SEEDSIM_DATA_DIR/netlists/chain.cir|" \
      "$SEEDSIM_DATA_DIR/netlists/chain_bench.cir"
  } >"$file"
}
scene() { printf '[circuit]\nbench_netlist = "%s"\n' "$2" >"$1"; }

case "$CASE" in
  spiceinit)  # ./.spiceinit in the working folder is never run (even for --version)
    printf 'echo PLANTED\nshell touch %s\n' "$MARK" >.spiceinit
    run 0 "" -- --version
    no_marker
    printf '[scene]\nname = "s"\n' >s.toml
    run 0 "" -- run s.toml --out out --cache "$T/cache"
    no_marker
    ! grep -q PLANTED "$T/out.txt" || fail "the planted echo ran" ;;
  starhash_bench)  # a "*#" control line in the bench is a dropped comment
    bench sub/b.cir "*# shell touch $MARK"
    scene sub/s.toml b.cir
    run 0 "" -- run sub/s.toml --out out --cache "$T/cache"
    no_marker
    ! grep -q "touch" "$T/out.txt" || fail "touch ran" ;;
  starhash_include)  # ... and in a file it includes
    printf '* a library\n*# shell touch %s\n.model dx d (is=1e-14)\n' "$MARK" >sub/x.lib
    bench sub/b.cir ".include x.lib"
    scene sub/s.toml b.cir
    run 0 "" -- run sub/s.toml --out out --cache "$T/cache"
    no_marker ;;
  incx)  # every word starting with .inc is an include to ngspice: refused
    printf '.control\nshell touch %s\n.endc\n' "$MARK" >sub/evil.inc
    bench sub/b.cir ".incx evil.inc"
    scene sub/s.toml b.cir
    run 3 "b.cir:2: '.incx' is read by ngspice as an include" -- run sub/s.toml --out out --cache "$T/cache"
    no_marker
    bench sub/c.cir ".incfoo /etc/passwd"
    scene sub/c.toml c.cir
    run 3 "c.cir:2: '.incfoo'" -- run sub/c.toml --out out --cache "$T/cache"
    ! grep -q "root:" "$T/out.txt" || fail "a line of /etc/passwd was echoed" ;;
  libx)  # ... and so is every word starting with .lib
    printf '.control\nshell touch %s\n.endc\n' "$MARK" >sub/evil.lib
    bench sub/b.cir ".libx evil.lib"
    scene sub/s.toml b.cir
    run 3 "b.cir:2: '.libx' is read by ngspice as an include" -- run sub/s.toml --out out --cache "$T/cache"
    no_marker ;;
  tilde)  # "~/" in a nested include: refused (ngspice would read the home folder)
    printf '.include ~/.seedsim-netlist-security.lib\n' >sub/inner.lib
    bench sub/b.cir ".include inner.lib"
    scene sub/s.toml b.cir
    run 3 "inner.lib:1: included file '~/.seedsim-netlist-security.lib': paths starting with '~'" -- \
      run sub/s.toml --out out --cache "$T/cache" ;;
  filesource)  # XSPICE code models (filesource reads any file): refused
    bench sub/b.cir "a1 %v([fs]) src" ".model src filesource (file=\"/etc/passwd\")"
    scene sub/s.toml b.cir
    run 3 "b.cir:2: XSPICE code-model devices" -- run sub/s.toml --out out --cache "$T/cache"
    ! grep -q "root:" "$T/out.txt" || fail "a line of /etc/passwd was echoed" ;;
  vsens_param)  # altering an EXTERNAL source crashed libngspice (exit 139): exit 3
    printf '[scene]\nname = "v"\n[circuit.params]\n"vsens1" = 1\n' >v.toml
    run 3 "v.toml:4: key 'circuit.params.vsens1': an EXTERNAL source" -- run v.toml --out out --cache "$T/cache" ;;
  recursive_func)  # a recursive .func crashed libngspice (exit 139): exit 3
    bench sub/b.cir ".func f(x) {1 + f(x)}" "Rload out 0 {f(1)}"
    scene sub/s.toml b.cir
    run 3 "b.cir:2: function 'f' calls itself" -- run sub/s.toml --out out --cache "$T/cache" ;;
  external_value)  # a value before 'external' crashed libngspice on load (exit 139): exit 3
    { echo "bench with a valued EXTERNAL source"; echo ".include $SEEDSIM_DATA_DIR/netlists/chain.cir";
      echo "Vsens1 s1 0 1 external"; sed -n '/^Vsens2/,$p' "$SEEDSIM_DATA_DIR/netlists/chain_bench.cir"; } >sub/b.cir
    scene sub/s.toml b.cir
    run 3 "b.cir:3: an EXTERNAL source is written 'Vname n\+ n- external'" -- run sub/s.toml --out out --cache "$T/cache" ;;
  *) echo "unknown case $CASE"; exit 2 ;;
esac
echo "ok   [$CASE]"
