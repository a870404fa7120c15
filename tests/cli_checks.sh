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
