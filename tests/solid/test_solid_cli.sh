#!/usr/bin/env bash
# End-to-end checks of `coh solid`: precompute, volume (npy loadable by numpy, slices), cut (equal
# to the matching volume slice), surface (PLY), chain (the thesis' 6778), JSON reports, and bad
# inputs answered with exit 2 and a message, leaving no output behind. With ../shared present, a
# GPL exemplar from there is also run (never copied into the project).
# usage: test_solid_cli.sh COH DATA_DIR SHARED_DATA_DIR
set -u
COH=$1
DATA=$2
SHARED=${3:-}
. "$(dirname "$0")/../cli_checks.sh"  # $T, ok, bad, expect

EX=$DATA/exemplars/gravel_64.png
# cpu-ref unless a command names a device: small requests, and no OpenCL start-up per process
# (the OpenCL path is covered by the synthesis test and by the one volume below).
export COH_DEVICE=cpu-ref
expect 0 "coh solid --help" -- "$COH" solid --help
for sub in precompute volume cut surface chain; do
  expect 0 "coh solid $sub --help" -- "$COH" solid "$sub" --help
  grep -q -- "--help" "$T/out" || bad "coh solid $sub --help does not describe its options"
done
expect 2 "coh solid without a command" -- "$COH" solid
expect 2 "coh solid frobnicate" -- "$COH" solid frobnicate

# Pre-computation, twice: the same bytes.
expect 0 "precompute" -- "$COH" solid precompute --exemplar "$EX" --out "$T/g.cands" --json
python3 - "$T/out" <<'PY' && ok || bad "precompute --json is not the promised JSON"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["shared"] == 1 and d["levels"] == 4 and d["file_bytes"] > 0, d
assert len(d["mean_kept"]) == 4 and all(1 <= k <= 12 for k in d["mean_kept"]), d
for k in ("levels", "ann", "crossbar_filter", "cands2d", "pca", "probe", "total"):
    assert d["seconds"][k] >= 0, k
assert d["pca_dims"] == [8, 8] and d["reuse_beta"] == 1.0 and d["probe_size"] == 32, d
assert len(d["max_reuse_weight"]) == 4 and all(1.0 <= w <= 8.0 for w in d["max_reuse_weight"]), d
PY
expect 0 "precompute again" -- "$COH" solid precompute --exemplar "$EX" --out "$T/g2.cands"
cmp -s "$T/g.cands" "$T/g2.cands" && ok || bad "two pre-computations differ"

# Volume, with slices; numpy reads it with the documented shape.
expect 0 "volume" -- "$COH" solid volume --cands "$T/g.cands" --size 20,18,16 --origin -4,3,9 \
  --seed 4 --out "$T/v.npy" --slices "$T/sl" --json
python3 - "$T/out" <<'PY' && ok || bad "volume --json is not the promised JSON"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["size"] == [20, 18, 16] and d["requested"] == 20 * 18 * 16, d
assert len(d["levels"]) == 4 and d["chain"] > d["requested"], d
assert all(l["voxels"] > 0 for l in d["levels"]), d
for k in ("mask", "init", "upsample", "correct", "color", "synthesis"):
    assert d["seconds"][k] >= 0, k
assert d["seconds"]["correct"] > 0, d["seconds"]  # --json asks for phase timings
PY
# numpy reads the volume (an independent reader) wherever a python with numpy is found
NUMPY_PY=""
for py in python3 /usr/bin/python3; do
  if [ -z "$NUMPY_PY" ] && "$py" -c "import numpy" 2>/dev/null; then NUMPY_PY=$py; fi
done
if [ -n "$NUMPY_PY" ]; then
  "$NUMPY_PY" -c "
import numpy, sys
v = numpy.load('$T/v.npy')
assert v.shape == (16, 18, 20) and v.dtype == numpy.uint8, (v.shape, v.dtype)
assert v.std() > 2, v.std()
" && ok || bad "numpy does not read the volume as (16, 18, 20) uint8"
fi
[ -f "$T/sl/z0000.png" ] && [ -f "$T/sl/z0015.png" ] && [ -f "$T/sl/x0010.png" ] &&
  [ -f "$T/sl/y0009.png" ] && ok || bad "slices missing: $(ls "$T/sl" 2>/dev/null | head -3)"

# A cut normal to z through z = 9 + 5 + 0.5, centred so that its pixels are the voxels of the
# volume's slice 5: the two PNGs carry the same pixels.
expect 0 "cut" -- "$COH" solid cut --cands "$T/g.cands" --seed 4 --plane 6,12,14.5,0,0,1 \
  --res 16 --out "$T/cut.png"
expect 0 "crop of the slice" -- "$COH" solid volume --cands "$T/g.cands" --size 16,16,1 \
  --origin -2,4,14 --seed 4 --out "$T/s.npy" --slices "$T/s"
cmp -s "$T/cut.png" "$T/s/z0000.png" && ok || bad "the cut differs from the matching volume slice"
expect 0 "cut at an angle" -- "$COH" solid cut --cands "$T/g.cands" --seed 4 \
  --plane 0,0,0,1,2,3 --res 24 --out "$T/cut2.png" --json
grep -q '"chain"' "$T/out" && ok || bad "cut --json has no chain"
expect 0 "cut at an angle, small tiles, coarse levels not shared" -- "$COH" solid cut \
  --cands "$T/g.cands" --seed 4 --plane 0,0,0,1,2,3 --res 24 --tile 8 --no-share \
  --out "$T/cut3.png"
expect 0 "cut at an angle, small tiles, shared coarse levels" -- "$COH" solid cut \
  --cands "$T/g.cands" --seed 4 --plane 0,0,0,1,2,3 --res 24 --tile 8 --out "$T/cut4.png"
cmp -s "$T/cut2.png" "$T/cut3.png" && cmp -s "$T/cut2.png" "$T/cut4.png" && ok ||
  bad "a cut depends on its tiles or on sharing their coarse levels"

# A mesh surface.
expect 0 "surface" -- "$COH" solid surface --cands "$T/g.cands" --seed 4 \
  --mesh "$DATA/meshes/cube.obj" --scale 8 --out "$T/cube.ply" --json
head -c 200 "$T/cube.ply" | grep -q "property uchar red" && ok || bad "PLY without colours"

# The chain of one voxel (thesis: 6778 with 2 passes and 3 levels).
expect 0 "chain" -- "$COH" solid chain --levels 3 --json
python3 -c "import json,sys; d=json.load(open('$T/out')); assert d['chain']==6778, d['chain']" &&
  ok || bad "chain of one voxel is not 6778"

# The same volume on the first OpenCL device, when there is one, gives the same file.
if COH_DEVICE= "$COH" info --json 2>/dev/null | grep -q '"cl:0"'; then
  expect 0 "volume on cl:0" -- "$COH" solid volume --cands "$T/g.cands" --size 20,18,16 \
    --origin -4,3,9 --seed 4 --out "$T/v_cl.npy" --device cl:0
  cmp -s "$T/v.npy" "$T/v_cl.npy" && ok || bad "the cl:0 volume differs from cpu-ref's"
else
  echo "skipped: no OpenCL device for the cl:0 volume"
fi

# 2D candidates only and the sub-pass rule run too.
expect 0 "volume --2d --rule subpasses" -- "$COH" solid volume --cands "$T/g.cands" --size 8 \
  --seed 4 --2d --rule subpasses --levels 2 --out "$T/v2.npy"

# Bad inputs: exit 2, a message, no output.
: >"$T/empty.png"
expect 2 "missing exemplar" -- "$COH" solid precompute --exemplar "$T/none.png" --out "$T/bad.cands"
expect 2 "empty exemplar" -- "$COH" solid precompute --exemplar "$T/empty.png" --out "$T/bad.cands"
expect 2 "too small exemplar" -- "$COH" solid precompute --exemplar "$DATA/images/rgb_24x16.png" \
  --out "$T/bad.cands"
grep -q "too small" "$T/err" && ok || bad "too small exemplar: $(cat "$T/err")"
expect 2 "not an image" -- "$COH" solid precompute --exemplar "$DATA/meshes/cube.obj" \
  --out "$T/bad.cands"
[ ! -e "$T/bad.cands" ] && ok || bad "a failed precompute left a file"
head -c 1000 "$T/g.cands" >"$T/trunc.cands"
expect 2 "truncated candidate file" -- "$COH" solid volume --cands "$T/trunc.cands" --size 4 \
  --out "$T/bad.npy"
expect 2 "candidate file that is an image" -- "$COH" solid volume --cands "$EX" --size 4 \
  --out "$T/bad.npy"
expect 2 "missing candidate file" -- "$COH" solid volume --cands "$T/none.cands" --size 4 \
  --out "$T/bad.npy"
expect 2 "bad size" -- "$COH" solid volume --cands "$T/g.cands" --size 4,x --out "$T/bad.npy"
expect 2 "bad passes" -- "$COH" solid volume --cands "$T/g.cands" --size 4 --passes 9 \
  --out "$T/bad.npy"
expect 2 "bad rule" -- "$COH" solid volume --cands "$T/g.cands" --size 4 --rule gauss \
  --out "$T/bad.npy"
expect 2 "bad start tiling" -- "$COH" solid volume --cands "$T/g.cands" --size 4 --start cubes \
  --out "$T/bad.npy"
expect 2 "bad reuse beta" -- "$COH" solid precompute --exemplar "$EX" --reuse-beta nan \
  --out "$T/bad.cands"
expect 2 "bad PCA dimensions" -- "$COH" solid precompute --exemplar "$EX" --pca-dims 13 \
  --out "$T/bad.cands"
[ ! -e "$T/bad.cands" ] && ok || bad "a refused precompute left a file"
expect 2 "origin out of range" -- "$COH" solid volume --cands "$T/g.cands" --size 4 \
  --origin 99999999,0,0 --out "$T/bad.npy"
[ ! -e "$T/bad.npy" ] && ok || bad "a failed volume left a file"
expect 2 "zero normal" -- "$COH" solid cut --cands "$T/g.cands" --plane 0,0,0,0,0,0 \
  --out "$T/bad.png"
expect 2 "bad plane" -- "$COH" solid cut --cands "$T/g.cands" --plane 1,2,3 --out "$T/bad.png"
expect 2 "missing mesh" -- "$COH" solid surface --cands "$T/g.cands" --mesh "$T/none.obj" \
  --out "$T/bad.ply"
expect 2 "bad scale" -- "$COH" solid surface --cands "$T/g.cands" --mesh "$DATA/meshes/cube.obj" \
  --scale -1 --out "$T/bad.ply"
[ ! -e "$T/bad.png" ] && [ ! -e "$T/bad.ply" ] && ok || bad "a failed cut or surface left a file"
expect 2 "a device that does not exist" -- "$COH" solid volume --cands "$T/g.cands" --size 4 \
  --device cl:99 --out "$T/bad.npy"

# Extended: an RGB exemplar from ../shared (GPL; used in place, never copied).
if [ -n "$SHARED" ] && [ -f "$SHARED/exemplars/gimp_terra.png" ]; then
  expect 0 "precompute gimp_terra (shared)" -- "$COH" solid precompute \
    --exemplar "$SHARED/exemplars/gimp_terra.png" --out "$T/t.cands"
  expect 0 "volume from gimp_terra (shared)" -- "$COH" solid volume --cands "$T/t.cands" \
    --size 12 --seed 2 --out "$T/t.npy"
else
  echo "skipped: the ../shared exemplars (extended check)"
fi

echo "solid cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
