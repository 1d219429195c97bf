# Sourced by the tests/cli/*_test.sh scripts, never run on its own: the
# private working folder and the helpers their cases share.
#
# cli_setup NAME SEEDSIM_BINARY DATA_DIR
#   SEEDSIM: the program (absolute path); SEEDSIM_DATA_DIR exported (absolute);
#   T: a private folder (mktemp -d, ${TMPDIR:-/tmp}/seedsim-NAME.XXXXXX),
#   made writable again and removed on exit (after the command in CLI_ON_EXIT,
#   if a script sets it, e.g. to stop a background run); the working folder
#   is $T; TMPDIR=$T/tmp; SEEDSIM_CACHE_KEY=$T/key/cache.key (never the
#   user's key, ~/.config/seedsim).
# fail MESSAGE...
#   "FAIL [$CASE]: MESSAGE" and the last lines of $T/out.txt; exits 1.
# run WANT_RC REGEX -- seedsim args...
#   runs seedsim (timeout CLI_TIMEOUT s, default 300; stdin /dev/null),
#   stdout + stderr in $T/out.txt; fails unless it exits WANT_RC and, for a
#   non-empty REGEX, the output matches it (grep -E).

CLI_ON_EXIT=""
CLI_TIMEOUT=300

cli_cleanup() {
  [ -z "$CLI_ON_EXIT" ] || eval "$CLI_ON_EXIT"
  chmod -R u+w "$T" 2>/dev/null
  rm -rf "$T"
}

cli_setup() {
  SEEDSIM=$(realpath "$2")
  SEEDSIM_DATA_DIR=$(realpath "$3")
  export SEEDSIM_DATA_DIR
  T=$(mktemp -d "${TMPDIR:-/tmp}/seedsim-$1.XXXXXX") || { echo "FAIL: mktemp"; exit 1; }
  trap cli_cleanup EXIT
  cd "$T" || exit 1
  export SEEDSIM_CACHE_KEY="$T/key/cache.key"
  export TMPDIR="$T/tmp"
  mkdir -p "$TMPDIR"
}

fail() {
  echo "FAIL [${CASE:-}]: $*"
  sed 's/^/    /' "$T/out.txt" 2>/dev/null | tail -12
  exit 1
}

run() {
  local want=$1 regex=$2
  shift 3
  timeout "$CLI_TIMEOUT" "$SEEDSIM" "$@" >"$T/out.txt" 2>&1 </dev/null
  local rc=$?
  [ "$rc" = "$want" ] || fail "seedsim $*: exit code $rc, expected $want"
  [ -z "$regex" ] || grep -Eq -- "$regex" "$T/out.txt" || fail "seedsim $*: message does not match /$regex/"
}
