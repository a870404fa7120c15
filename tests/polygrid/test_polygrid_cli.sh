#!/usr/bin/env bash
# coh polygrid end to end: polycube (a closed mesh gives a report and a closed PLY surface; an open
# mesh, a missing file and cube sizes that lose the shape are exit 2 with a message, no output),
# build, and solve with its solution files, schemes and forms.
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
# two boxes as one OFF file: touching at a corner (coincident vertices, welded by the reader
# into a pinch: split, two components kept), and overlapping (refused, the crossing named)
python3 - "$T" <<'PY'
import sys
def boxes(path, offsets):
    v, f = [], []
    for o in offsets:
        b = len(v)
        v += [(o[0] + (i & 1), o[1] + (i >> 1 & 1), o[2] + (i >> 2 & 1)) for i in range(8)]
        for t in ((0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
                  (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)):
            f.append(tuple(b + i for i in t))
    with open(path, "w") as out:
        out.write("OFF\n%d %d 0\n" % (len(v), len(f)))
        out.writelines("%g %g %g\n" % p for p in v)
        out.writelines("3 %d %d %d\n" % t for t in f)
boxes(sys.argv[1] + "/pinch.off", [(0, 0, 0), (1, 1, 1)])
boxes(sys.argv[1] + "/overlap.off", [(0, 0, 0), (0.5, 0.3, 0.2)])
PY
expect 0 "two boxes pinched at a corner" -- "$COH" polygrid build --mesh "$T/pinch.off" --res 2 \
  --out "$T/pinch.pg" --json
python3 - "$T/out" <<'PY' && ok || bad "pinch: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["pinches_split"] == 1 and d["pinch_copies"] == 1 and d["components"] == 2, d
assert d["euler_characteristic"] == 4 and d["genus"] == 0, d
PY
expect 2 "overlapping boxes" -- "$COH" polygrid build --mesh "$T/overlap.off" --out "$T/never.pg"
expect_msg "intersects itself: triangles"
expect 2 "missing mesh" -- "$COH" polygrid polycube --mesh "$T/none.obj" --cube-size 0.2
# a cube larger than the object: the one cube that covers it keeps its topology (a ball)
expect 0 "cube larger than the object" -- "$COH" polygrid polycube --mesh "$DATA/meshes/tetra.off" \
  --cube-size 50 --json
python3 - "$T/out" <<'PY' && ok || bad "one cube: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["cubes"] == 1 and d["genus"] == 0 and d["lattice"] == [1, 1, 1], d
PY
expect 2 "no cube size" -- "$COH" polygrid polycube --mesh "$DATA/meshes/cube.obj"
expect 0 "polycube at the automatic size" -- "$COH" polygrid polycube \
  --mesh "$DATA/meshes/cube.obj" --cube-size auto --json
cp "$T/out" "$T/pc_auto.json"
expect 0 "build at the automatic size" -- "$COH" polygrid build --mesh "$DATA/meshes/cube.obj" \
  --out "$T/auto.pg" --json
python3 - "$T/pc_auto.json" "$T/out" <<'PY' && ok || bad "auto: $(cat "$T/pc_auto.json")"
import json, sys
p, b = (json.load(open(f)) for f in sys.argv[1:])
assert p["genus"] == 0 and p["components"] == 1 and p["cubes"] == b["cubes"], (p, b)
assert abs(p["cube_size"] - b["cube_size"]) < 1e-6 * b["cube_size"], (p, b)
PY
# build: the polygrid fitted to the mesh, saved; solve from the file, with the solution saved,
# then against it as the reference, warm from it, adaptive, phi' form; bad input
expect 0 "build" -- "$COH" polygrid build --mesh "$DATA/meshes/cube.obj" --cube-size 0.25 --res 4 \
  --out "$T/cube.pg" --json
python3 - "$T/out" <<'PY' && ok || bad "build report: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["nodes"] == d["cubes"] * 64 and d["boundary_nodes"] > 0, d
assert d["inverted"] == 0 and d["degenerate_links"] == 0 and d["min_weight_ratio"] > 0, d
PY
expect 0 "solve" -- "$COH" polygrid solve --polygrid "$T/cube.pg" --light dir:1,0.2,-0.5 \
  --out-ply "$T/rad.ply" --out-image "$T/view.png" --size 96x64 --save-solution "$T/sol.npy" \
  --tol 1e-9 --json --device cpu-ref
cp "$T/out" "$T/first.json"
python3 - "$T/out" <<'PY' && ok || bad "solve report: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["fitted"] and d["levels"] == 2 and len(d["iterations"]) == 2 and d["node_updates"] > 0, d
assert d["nodes"] == d["cubes"] * 64 and d["radiance_max"] > 0 and d["bytes_per_node"] <= 64, d
PY
[ -s "$T/rad.ply" ] && [ -s "$T/view.png" ] && [ -s "$T/sol.npy" ] && ok || bad "solve outputs missing"
expect 0 "reference: the same solve has no error" -- "$COH" polygrid solve --polygrid "$T/cube.pg" \
  --light dir:1,0.2,-0.5 --reference "$T/sol.npy" --tol 1e-6 --json --device cpu-ref
cp "$T/out" "$T/ref.json"
expect 0 "warm from the solution" -- "$COH" polygrid solve --polygrid "$T/cube.pg" \
  --light dir:1,0.25,-0.5 --warm "$T/sol.npy" --scheme flat --tol 1e-6 --json --device cpu-ref
cp "$T/out" "$T/warm.json"
expect 0 "cold flat" -- "$COH" polygrid solve --polygrid "$T/cube.pg" --light dir:1,0.25,-0.5 \
  --scheme flat --tol 1e-6 --json --device cpu-ref
python3 - "$T/ref.json" "$T/warm.json" "$T/out" <<'PY' && ok || bad "reference/warm reports"
import json, sys
ref, warm, cold = (json.load(open(p)) for p in sys.argv[1:4])
assert ref["error"] <= 1e-6 and ref["relative_l2"] <= 1e-3, ref
assert warm["warm"] and warm["node_updates"] < cold["node_updates"], (warm, cold)
PY
expect 0 "adaptive, phi' form, point light, halves" -- "$COH" polygrid solve \
  --polygrid "$T/cube.pg" --light point:-1,0.5,0.5,2 --scheme adaptive --depths 0.1 \
  --form phi-prime --half --json --device cpu-ref
python3 - "$T/out" <<'PY' && ok || bad "adaptive report: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["scheme"] == "adaptive" and d["form"] == "phi-prime" and d["half"], d
assert d["depths"] == [0.1], d
assert d["active_nodes"][-1] < d["nodes"] + d["boundary_nodes"] and d["radiance_max"] > 0, d
PY
# automatic depths: chosen against the reference before the solve, the candidates reported; the
# solve with them reaches the target, and every candidate fixing more nodes has a floor >= it
expect 0 "adaptive, depths chosen from the reference" -- "$COH" polygrid solve \
  --polygrid "$T/cube.pg" --light dir:1,0.2,-0.5 --scheme adaptive --depths auto \
  --reference "$T/sol.npy" --tol 0.005 --json --device cpu-ref
python3 - "$T/out" <<'PY' && ok || bad "automatic depths: $(head -c 600 "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
c = d["depth_choice"]
cand = c["candidates"]
assert d["scheme"] == "adaptive" and c["error_target"] == 0.005 and len(cand) >= 2, d
k = c["chosen"]
assert 0 <= k < len(cand) and d["depths"] == cand[k]["depths"], d
assert cand[k]["floor"] < 0.005 and d["error"] <= 0.005, d
assert all(x["floor"] >= 0.005 for x in cand if sum(x["fixed"]) > sum(cand[k]["fixed"])), c
assert d["active_nodes"][-1] == d["nodes"] + d["boundary_nodes"] - cand[k]["fixed"][0], d
PY
# the chosen depths as printed, given back by hand: the same nodes fixed, the same answer. At R 6
# (h = 1/24) and target 2.2e-4 the choice is k = 3, depth 0.1458333..: printed to 6 digits it
# would fall 3e-7 (more than 1e-6 h) below that layer and fix it
expect 0 "build R 6" -- "$COH" polygrid build --mesh "$DATA/meshes/cube.obj" --cube-size 0.25 \
  --res 6 --out "$T/cube6.pg"
expect 0 "solve R 6" -- "$COH" polygrid solve --polygrid "$T/cube6.pg" --light dir:1,0.2,-0.5 \
  --save-solution "$T/sol6.npy" --tol 1e-9 --device cpu-ref
expect 0 "adaptive R 6, depths chosen at 2.2e-4" -- "$COH" polygrid solve \
  --polygrid "$T/cube6.pg" --light dir:1,0.2,-0.5 --scheme adaptive --depths auto \
  --reference "$T/sol6.npy" --tol 2.2e-4 --json --device cpu-ref
cp "$T/out" "$T/auto.json"
given=$(python3 -c 'import json, sys; print(",".join(repr(x) for x in json.load(open(sys.argv[1]))["depths"]))' "$T/auto.json")
expect 0 "adaptive R 6, the chosen depths given back" -- "$COH" polygrid solve \
  --polygrid "$T/cube6.pg" --light dir:1,0.2,-0.5 --scheme adaptive --depths "$given" \
  --reference "$T/sol6.npy" --tol 2.2e-4 --json --device cpu-ref
python3 - "$T/auto.json" "$T/out" <<'PY' && ok || bad "depths given back: $given: $(head -c 300 "$T/out")"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:])
c = a["depth_choice"]
assert c["candidates"][c["chosen"]]["steps"] == [3], c  # the case that needs all digits
assert a["depths"] == b["depths"] and a["active_nodes"] == b["active_nodes"], (a, b)
assert a["error"] == b["error"] and a["node_updates"] == b["node_updates"], (a, b)
PY
# --scheme adaptive alone: depths by the rule against a converged solve made first; given back
# against the flat converged solution they reach its target
expect 0 "adaptive alone" -- "$COH" polygrid solve --polygrid "$T/cube.pg" \
  --light dir:1,0.2,-0.5 --scheme adaptive --json --device cpu-ref
cp "$T/out" "$T/alone.json"
python3 - "$T/alone.json" <<'PY' && ok || bad "adaptive alone: $(head -c 400 "$T/alone.json")"
import json, sys
d = json.load(open(sys.argv[1]))
c = d["depth_choice"]
assert d["scheme"] == "adaptive" and d["depth_reference"] == "computed", d
assert c["candidates"][c["chosen"]]["floor"] < 0.005 and d["depths"], d
PY
given=$(python3 -c 'import json, sys; print(",".join(repr(x) for x in json.load(open(sys.argv[1]))["depths"]))' "$T/alone.json")
expect 0 "adaptive alone, its depths against the flat solution" -- "$COH" polygrid solve \
  --polygrid "$T/cube.pg" --light dir:1,0.2,-0.5 --scheme adaptive --depths "$given" \
  --reference "$T/sol.npy" --json --device cpu-ref
python3 - "$T/out" <<'PY' && ok || bad "adaptive alone vs flat: $(head -c 300 "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["error"] <= 0.005, d
PY
expect 2 "automatic depths with another scheme" -- "$COH" polygrid solve --polygrid "$T/cube.pg" \
  --light dir:1,0,0 --scheme hier --depths auto --out-ply "$T/never.ply"
expect_msg "needs --scheme adaptive"
expect 2 "automatic depths against another light's solution" -- "$COH" polygrid solve \
  --polygrid "$T/cube.pg" --light dir:-1,0.2,0.5 --scheme adaptive --depths auto \
  --reference "$T/sol.npy" --out-ply "$T/never.ply" --device cpu-ref
expect_msg "no candidate reaches error"
# volumes: constant kappa, mu volumes sample to the constants' solve; a wrong shape is refused
python3 - "$T" <<'PY'
import struct, sys
def save_constant(path, shape, value):  # .npy v1.0, float32, written by hand (no numpy needed)
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%s), }" % (
        "".join("%d, " % n for n in shape) if len(shape) > 1 else "%d," % shape[0])
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    count = 1
    for n in shape:
        count *= n
    with open(path, "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode("latin1"))
        f.write(struct.pack("<%df" % count, *([value] * count)))
save_constant(sys.argv[1] + "/k.npy", (3, 4, 5), 1.0 / (3.0 * (0.1 + 1.0)))
save_constant(sys.argv[1] + "/mu.npy", (3, 4, 5), 0.1)
save_constant(sys.argv[1] + "/flat.npy", (4, 5), 0.0)
PY
expect 0 "constant volumes" -- "$COH" polygrid solve --polygrid "$T/cube.pg" \
  --light dir:1,0.2,-0.5 --kappa "$T/k.npy" --mu "$T/mu.npy" --tol 1e-9 --json --device cpu-ref
python3 - "$T/first.json" "$T/out" <<'PY' && ok || bad "volumes: $(cat "$T/out")"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert abs(a["radiance_max"] - b["radiance_max"]) <= 1e-5 * a["radiance_max"], (a, b)
PY
expect 2 "a 2D kappa volume" -- "$COH" polygrid solve --polygrid "$T/cube.pg" --light dir:1,0,0 \
  --kappa "$T/flat.npy" --mu "$T/mu.npy" --out-ply "$T/never.ply"
expect_msg "shape"
# an explicit polycube (an L of three cubes): an axis-aligned grid, solved under a directional
# light shadowed by its cubes; a malformed list is refused with its line
printf '# an L\n0 0 0\n1 0 0\n\n1 1 0  # the corner\n' > "$T/L.txt"
expect 0 "build from a cube list" -- "$COH" polygrid build --cubes "$T/L.txt" --cube-size 0.5 \
  --res 4 --out "$T/L.pg" --json
python3 - "$T/out" <<'PY' && ok || bad "cube-list build: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["cubes"] == 3 and not d["fitted"] and d["nodes"] == 3 * 64, d
PY
expect 0 "solve the axis-aligned grid" -- "$COH" polygrid solve --polygrid "$T/L.pg" \
  --light dir:1,0.5,-0.3 --out-image "$T/L.png" --size 64x48 --json --device cpu-ref
[ -s "$T/L.png" ] && grep -q '"fitted": false' "$T/out" && ok || bad "axis-aligned solve"
printf '0 0 0\n1 x 0\n' > "$T/bad.txt"
expect 2 "a malformed cube list" -- "$COH" polygrid build --cubes "$T/bad.txt" --cube-size 0.5 \
  --out "$T/never.pg"
expect_msg "line 2"
expect 2 "a point light on an axis-aligned grid" -- "$COH" polygrid solve --polygrid "$T/L.pg" \
  --light point:0,0,1 --out-ply "$T/never.ply"
expect 2 "a warm file of another grid" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" \
  --cube-size 0.5 --res 4 --light dir:1,0,0 --warm "$T/sol.npy" --out-ply "$T/never.ply"
expect_msg "not a solution of this polygrid"
head -c 100 "$T/cube.pg" > "$T/short.pg"
expect 2 "a truncated polygrid file" -- "$COH" polygrid solve --polygrid "$T/short.pg" \
  --light dir:1,0,0 --out-ply "$T/never.ply"
expect_msg "truncated"
expect 2 "solve without a light" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" \
  --cube-size 0.5 --out-ply "$T/never.ply"
expect 2 "solve with a zero light" -- "$COH" polygrid solve --mesh "$DATA/meshes/cube.obj" \
  --cube-size 0.5 --light dir:0,0,0 --out-ply "$T/never.ply"
expect 2 "solve on an open mesh" -- "$COH" polygrid solve --mesh "$DATA/meshes/open_box.obj" \
  --cube-size 0.5 --light dir:1,0,0 --out-ply "$T/never.ply"
[ ! -e "$T/never.ply" ] && [ ! -e "$T/never.pg" ] && ok || bad "a failed run left an output"

echo "test_polygrid_cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
