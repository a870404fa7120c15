#!/usr/bin/env bash
# coh polygrid polycube end to end: a closed mesh gives a report and a closed PLY surface; an open
# mesh, a missing file and cube sizes that lose the shape are exit 2 with a message, no output.
# usage: test_polygrid_cli.sh COH DATA_DIR
set -u
COH=$1
DATA=$2
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect
expect_msg() { grep -q -- "$1" "$T/err" && ok || bad "message lacks '$1': $(head -c 300 "$T/err")"; }

expect 0 "cube mesh" -- "$COH" polygrid polycube --mesh "$DATA/meshes/cube.obj" --cube-size 0.25 \
  --out-ply "$T/pc.ply" --json
python3 - "$T/out" <<'PY' && ok || bad "report: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["genus"] == 0 and d["components"] == 1 and d["euler_characteristic"] == 2, d
assert d["cubes"] > 0 and d["boundary_faces"] > 0, d
PY
[ -s "$T/pc.ply" ] && head -c 3 "$T/pc.ply" | grep -q ply && ok || bad "no PLY surface"
expect 0 "the surface is a closed mesh again" -- "$COH" polygrid polycube --mesh "$T/pc.ply" \
  --cube-size 0.125 --json
expect 2 "open mesh" -- "$COH" polygrid polycube --mesh "$DATA/meshes/open_box.obj" --cube-size 0.2 \
  --out-ply "$T/never.ply"
expect_msg "boundary edges"
expect 2 "missing mesh" -- "$COH" polygrid polycube --mesh "$T/none.obj" --cube-size 0.2
expect 2 "cube larger than the object" -- "$COH" polygrid polycube --mesh "$DATA/meshes/tetra.off" \
  --cube-size 50 --out-ply "$T/never.ply"
expect_msg "smaller cube size"
expect 2 "no cube size" -- "$COH" polygrid polycube --mesh "$DATA/meshes/cube.obj"
# solve: the polycube's polygrid under a directional light; outputs and report
expect 0 "solve" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" --cube-size 0.5 --res 4 \
  --light dir:1,0.2,-0.5 --out-ply "$T/rad.ply" --out-image "$T/top.png" --json --device cpu-ref
python3 - "$T/out" <<'PY' && ok || bad "solve report: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["levels"] == 2 and len(d["iterations"]) == 2 and d["node_updates"] > 0, d
assert d["nodes"] == d["cubes"] * 64 and d["radiance_max"] > 0, d
PY
[ -s "$T/rad.ply" ] && [ -s "$T/top.png" ] && ok || bad "solve outputs missing"
expect 2 "solve without a light" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" \
  --cube-size 0.5 --out-ply "$T/never.ply"
expect 2 "solve with a zero light" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" \
  --cube-size 0.5 --light dir:0,0,0 --out-ply "$T/never.ply"
expect 2 "solve on an open mesh" -- "$COH" polygrid solve --mesh "$DATA/meshes/open_box.obj" \
  --cube-size 0.5 --light dir:1,0,0 --out-ply "$T/never.ply"
[ ! -e "$T/never.ply" ] && ok || bad "a failed run left an output"

echo "test_polygrid_cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
