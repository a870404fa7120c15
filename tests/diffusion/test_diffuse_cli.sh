#!/usr/bin/env bash
# coh diffuse end to end: outputs (npy, EXR, PNG, R_d rows, JSON) and their consistency, and every
# malformed input answered with exit code 2 and a message naming the option or file, never a
# crash or an output file. No NumPy needed: a few lines of Python write and read .npy.
# usage: test_diffuse_cli.sh COH DEVICE
set -u
COH=$1
DEV=$2
. "$(dirname "$0")/../cli_checks.sh"  # $T, ok, bad, expect
# expect_msg TEXT: the last failure's message contains TEXT
expect_msg() { grep -q -- "$1" "$T/err" && ok || bad "message lacks '$1': $(head -c 300 "$T/err")"; }

npy() { # npy OUT SHAPE VALUE [INDEX BADVALUE]: a float32 array filled with VALUE
  python3 - "$@" <<'PY'
import struct, sys
out, shape, value = sys.argv[1], tuple(int(s) for s in sys.argv[2].split(",")), float(sys.argv[3])
n = 1
for s in shape: n *= s
data = [value] * n
if len(sys.argv) > 5: data[int(sys.argv[4])] = float(sys.argv[5])
header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%s), }" % "".join("%d," % s for s in shape)
header += " " * (-(len(header) + 11) % 64) + "\n"
with open(out, "wb") as f:
    f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode())
    f.write(struct.pack("<%df" % n, *data))
PY
}
readnpy() { # readnpy FILE: prints shape and values as JSON
  python3 - "$1" <<'PY'
import ast, json, struct, sys
b = open(sys.argv[1], "rb").read()
hl = struct.unpack("<H", b[8:10])[0]
h = ast.literal_eval(b[10:10 + hl].decode())
n = 1
for s in h["shape"]: n *= s
print(json.dumps({"shape": list(h["shape"]), "v": list(struct.unpack("<%df" % n, b[10 + hl:10 + hl + 4 * n]))}))
PY
}

expect 0 "coh diffuse --help" -- "$COH" diffuse --help
grep -q -- "--out-rd" "$T/out" && ok || bad "coh diffuse --help does not describe its options"
expect 0 "coh bench --help" -- "$COH" bench --help
expect 2 "coh bench of nothing" -- "$COH" bench no_such_bench
expect 2 "coh bench of a path" -- "$COH" bench ../x

D=(--device "$DEV")
BASE=(--grid 17,15,9 --spacing 0.2 --sigma-a 0.05 --sigma-s 2)

# A solve with every output (the boundary injection of eq. 8.8, whose outputs go negative in the spot).
expect 0 "spot light, all outputs" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --light spot:1.6,1.4,0.65 \
  --inject boundary --out-phi "$T/phi.npy" --out-radiance "$T/rad.exr" --out-exitance "$T/exit.npy" --json
cp "$T/out" "$T/boundary.json"
python3 - "$T/out" <<'PY' && ok || bad "diffuse --json lacks fields or did not converge: $(cat "$T/out")"
import json, sys
d = json.load(open(sys.argv[1]))
for k in ("cycles", "residuals", "convergence_factor", "seconds", "setup_seconds", "build_seconds",
          "device", "unknowns", "C", "centering"):
    assert k in d, k
assert d["converged"] and d["residuals"][-1] <= 1e-6 and d["unknowns"] == 17 * 15 * 9
assert d["centering"] == "vertex" and abs(d["C"] - 2.6021) < 1e-3
PY
[ -s "$T/rad.exr" ] && ok || bad "no radiance EXR"
readnpy "$T/phi.npy" >"$T/phi.json" && readnpy "$T/exit.npy" >"$T/exit.json" &&
python3 - "$T/phi.json" "$T/exit.json" <<'PY' && ok || bad "phi/exitance files inconsistent"
import json, sys
phi, ex = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert phi["shape"] == [9, 15, 17] and ex["shape"] == [15, 17], (phi["shape"], ex["shape"])
C = 2.6020616; fdr = (C - 1) / (C + 1)
# front-face exitance = phi/(2C) - L_i/C with L_i = 1 inside the spot (r 0.65 mm at (1.6, 1.4)),
# clamped at 0 and counted in the report
negative = 0
for j in range(15):
    for i in range(17):
        L = 1.0 if (i * 0.2 - 1.6) ** 2 + (j * 0.2 - 1.4) ** 2 <= 0.65 ** 2 else 0.0
        want = phi["v"][j * 17 + i] / (2 * C) - L / C
        negative += want < 0
        assert abs(ex["v"][j * 17 + i] - max(0.0, want)) <= 1e-5 * (1 + abs(want)), (i, j)
assert min(phi["v"]) > 0
rep = json.load(open(sys.argv[2].replace("exit.json", "boundary.json")))
assert rep["injection"] == "boundary" and rep["exitance_clamped"] == negative > 0, (rep, negative)
assert rep["radiance_clamped"] > 0, rep
PY

# The default injection (the collided beam below the face): radiance non-negative everywhere,
# nothing clamped, and brightest at the spot's centre (no dark disc in a bright ring).
expect 0 "spot light, default injection" -- "$COH" diffuse "${D[@]}" --grid 33,33,11 --spacing 0.1 \
  --sigma-a 0.01 --sigma-s 1 --light spot:1.6,1.6,0.8 --out-radiance "$T/rad_def.npy" --json
cp "$T/out" "$T/default.json"
readnpy "$T/rad_def.npy" >"$T/rad_def.json" &&
python3 - "$T/rad_def.json" "$T/default.json" <<'PY' && ok || bad "default injection: negative or ring-shaped radiance"
import json, sys
r, rep = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert rep["injection"] == "exponential" and rep["radiance_clamped"] == 0, rep
v = r["v"]
centre = v[16 * 33 + 16]
assert min(v) >= 0 and centre == max(v), (centre, max(v))
row = v[16 * 33 + 16:16 * 33 + 33]
assert all(a >= b for a, b in zip(row, row[1:])), row  # falls monotonically from the centre
PY

# RGB from a (NZ,NY,NX,3) volume, point light, R_d rows; PNG radiance; back face lit.
npy "$T/ss_rgb.npy" 9,15,17,3 2.0
expect 0 "RGB point light R_d rows" -- "$COH" diffuse "${D[@]}" --spacing 0.2 --sigma-a 0.05 \
  --sigma-s "$T/ss_rgb.npy" --light point:1.0,1.4 --out-rd "$T/rd.npy" --out-radiance "$T/rad.png" \
  --out-phi "$T/phi3.npy"
readnpy "$T/rd.npy" >"$T/rd.json" && python3 - "$T/rd.json" <<'PY' && ok || bad "R_d rows wrong"
import json, sys
d = json.load(open(sys.argv[1]))
rows, cols = d["shape"]
assert cols == 7 and rows == 17 - 5, d["shape"]
v = d["v"]
assert abs(v[7] - 0.2) < 1e-6                     # r of the second row
assert all(v[r * 7 + 1] > v[(r + 1) * 7 + 1] > 0 for r in range(1, rows - 1))  # R_d decays
assert abs(v[7 + 1] - v[7 + 2]) <= 1e-6 * v[7 + 1]  # equal channels give equal R_d
PY
[ -s "$T/rad.png" ] && ok || bad "no radiance PNG"
expect 0 "back face, vcycle, warm start" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --face back \
  --out-face front --solver vcycle --warm "$T/phi.npy" --tol 1e-5
expect 0 "point source, fmg" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --source point:1.6,1.4,0.8,2 \
  --solver fmg --out-rd "$T/rd2.npy"
npy "$T/k2.npy" 9,15,17 0.1
npy "$T/m2.npy" 9,15,17 0.5
expect 0 "--kappa/--mu and --C" -- "$COH" diffuse "${D[@]}" --kappa "$T/k2.npy" --mu "$T/m2.npy" \
  --C 2.1489 --light uniform --json
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['C'] == 2.1489 and d['converged']" "$T/out" && ok || bad "--C not used"
expect 0 "float-float precision" -- "$COH" diffuse "${D[@]}" --kappa "$T/k2.npy" --mu "$T/m2.npy" \
  --light uniform --precision float-float --tol 1e-9 --json
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['precision'] == 'float-float' and d['converged'] and d['residual'] <= 1e-9, d" "$T/out" && ok || bad "--precision float-float"

# Bad input: exit 2, a message naming the problem, no output file. Parsing is the same on every
# device (inputs are checked before one is opened), so this part runs on cpu-ref only.
if [ "$DEV" != cpu-ref ]; then
  echo "test_diffuse_cli: $pass passed, $fail failed (bad-input cases run with cpu-ref)"
  [ "$fail" -eq 0 ]
  exit
fi
expect 2 "empty grid" -- "$COH" diffuse "${D[@]}" --grid 0,3,3 --sigma-a 0.1 --sigma-s 1
expect_msg "--grid"
expect 2 "one-node axis" -- "$COH" diffuse "${D[@]}" --grid 4,1,3 --sigma-a 0.1 --sigma-s 1
expect_msg "ny"
expect 2 "negative sigma_a" -- "$COH" diffuse "${D[@]}" --grid 5,5,5 --sigma-a -0.1 --sigma-s 1
expect_msg "--sigma-a"
expect 2 "zero sigma_s" -- "$COH" diffuse "${D[@]}" --grid 5,5,5 --sigma-a 0.1 --sigma-s 0
expect 2 "NaN sigma_a" -- "$COH" diffuse "${D[@]}" --grid 5,5,5 --sigma-a nan --sigma-s 1
npy "$T/neg.npy" 9,15,17 1.0 100 -2.0
expect 2 "negative value in a file" -- "$COH" diffuse "${D[@]}" --sigma-a 0.1 --sigma-s "$T/neg.npy" \
  --out-phi "$T/never.npy"
expect_msg "neg.npy"
expect_msg "(x 15, y 5, z 0)"
npy "$T/wrong.npy" 9,15,16 1.0
expect 2 "shape mismatch between files" -- "$COH" diffuse "${D[@]}" --sigma-a "$T/ss_rgb.npy" \
  --sigma-s "$T/wrong.npy"
expect_msg "wrong.npy"
expect 2 "shape mismatch with --grid" -- "$COH" diffuse "${D[@]}" --grid 5,5,5 --sigma-a 0.1 \
  --sigma-s "$T/wrong.npy"
npy "$T/k.npy" 9,15,17 0.5
npy "$T/m.npy" 9,15,17 1.0
expect 2 "kappa > 1/(3 mu)" -- "$COH" diffuse "${D[@]}" --kappa "$T/k.npy" --mu "$T/m.npy"
expect_msg "1/(3 mu)"
expect 2 "spot outside the face" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --light spot:9,1,1
expect_msg "outside"
expect 2 "point light outside" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --light point:-1,1
expect 2 "source outside" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --source point:1,1,9
expect_msg "--source"
expect 2 "light map of the wrong shape" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --light "$T/k.npy"
expect 2 "missing light file" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --light "$T/none.npy"
expect 2 "warm of the wrong shape" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --warm "$T/wrong.npy"
expect_msg "--warm"
expect 2 "unknown solver" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --solver multigrid
expect 2 "unknown precision" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --precision quad
expect_msg "--precision"
expect 2 "bad tol" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --tol 2
expect 2 "bad face" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --face side
expect 2 "both material forms" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --kappa "$T/k.npy"
expect 2 "half a material" -- "$COH" diffuse "${D[@]}" --grid 5,5,5 --sigma-a 0.1
expect 2 "no grid" -- "$COH" diffuse "${D[@]}" --sigma-a 0.1 --sigma-s 1
expect 2 "R_d without a point" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --out-rd "$T/never.npy"
expect 2 "unknown --inject" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --inject sideways \
  --out-phi "$T/never.npy"
expect_msg "--inject 'sideways'"
expect 2 "an image for --out-phi" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --out-phi "$T/never.png"
expect 2 "bad eta" -- "$COH" diffuse "${D[@]}" "${BASE[@]}" --eta 0.5
[ ! -e "$T/never.npy" ] && [ ! -e "$T/never.png" ] && ok || bad "a failed run left an output file"
ls "$T" | grep -q '^\.' && bad "temporary files left behind" || ok

echo "test_diffuse_cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
