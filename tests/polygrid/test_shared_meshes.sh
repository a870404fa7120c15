#!/usr/bin/env bash
# Extended check (only where ../shared is present): every closed mesh of ../shared/data/meshes
# gets a polygrid with --cube-size auto under the default node budget and is solved, or is
# refused with exit 2 and a message that names why (no crash, no other exit). Each outcome is
# printed, for the measured table in docs/polygrid.md.
# usage: test_shared_meshes.sh COH SHARED_DIR
set -u
COH=$1
DIR=$2/data/meshes
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad
if [ ! -d "$DIR" ]; then
  echo "SKIP: no $DIR"
  exit 77
fi
for m in "$DIR"/*; do
  "$COH" polygrid solve --mesh "$m" --light dir:0,0,-1 --tol 1e-3 --device cpu-ref --json \
    >"$T/out" 2>"$T/err"
  rc=$?
  name=$(basename "$m")
  if [ $rc -eq 0 ]; then
    python3 - "$T/out" "$name" <<'PY' && ok || bad "$name: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["nodes"] > 0 and d["radiance_max"] > 0, d
print("  %-14s solved: %d cubes, R %d, %d + %d nodes" % (sys.argv[2], d["cubes"], d["res"],
      d["nodes"], d["boundary_nodes"]))
PY
  elif [ $rc -eq 2 ] && grep -qE "intersects itself|keeps the mesh's topology|raise --max-nodes|not closed" "$T/err"; then
    echo "  $name refused: $(cut -c1-240 "$T/err")"
    ok
  else
    bad "$name: exit $rc: $(head -c 400 "$T/err")"
  fi
done
echo "test_shared_meshes: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
