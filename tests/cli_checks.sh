# Shared by the end-to-end shell tests (sourced): a scratch folder $T removed on exit, counters,
# and `expect CODE DESCRIPTION -- command...`, which checks the exit code and, for failures, that
# a message reached stderr. The command's output is left in $T/out and $T/err.
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0 fail=0

ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }

expect() {
  local want=$1 what=$2; shift 3
  "$@" >"$T/out" 2>"$T/err"
  local got=$?
  if [ "$got" -ne "$want" ]; then
    bad "$what: exit $got, wanted $want; stderr: $(head -c 600 "$T/err")"
  elif [ "$want" -ne 0 ] && [ ! -s "$T/err" ]; then
    bad "$what: exit $got without a message on stderr"
  else
    ok
  fi
}

# expect_clean CODE FRAGMENT DIR DESCRIPTION -- command...: the bad-input corpus' check. The exit
# code is CODE, stderr holds FRAGMENT (fixed string, case-sensitive; "" for any message) and DIR
# (where the command was told to write) holds exactly the files it held before: no output and no
# temporary left behind.
expect_clean() {
  local want=$1 fragment=$2 dir=$3 what=$4; shift 5
  local before after
  before=$(cd "$dir" && find . -mindepth 1 | LC_ALL=C sort)
  "$@" >"$T/out" 2>"$T/err"
  local got=$?
  after=$(cd "$dir" && find . -mindepth 1 | LC_ALL=C sort)
  if [ "$got" -ne "$want" ]; then
    bad "$what: exit $got, wanted $want; stderr: $(head -c 600 "$T/err")"
  elif [ "$want" -ne 0 ] && [ ! -s "$T/err" ]; then
    bad "$what: exit $got without a message on stderr"
  elif [ -n "$fragment" ] && ! grep -qF -- "$fragment" "$T/err"; then
    bad "$what: stderr does not say '$fragment': $(head -c 600 "$T/err")"
  elif [ "$want" -ne 0 ] && [ "$before" != "$after" ]; then
    bad "$what: left files behind in $dir: $(comm -13 <(echo "$before") <(echo "$after") | head -c 300)"
  else
    ok
  fi
}
