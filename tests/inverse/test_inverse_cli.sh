#!/usr/bin/env bash
# coh inverse end to end: a small synthetic acquisition (E falls below the homogeneous fit's),
# resumption bit-identical to an uninterrupted run (after a clean stop and after kill -9 at an
# arbitrary moment), the same run from a manifest folder, and malformed manifests and options
# answered with exit 2 and a message, no output file.
# usage: test_inverse_cli.sh COH DEVICE
set -u
COH=$1
DEV=$2
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect
expect_msg() { grep -q -- "$1" "$T/err" && ok || bad "message lacks '$1': $(head -c 300 "$T/err")"; }
json() { python3 -c "import json,sys; d=json.load(open('$T/out')); print($1)"; }

RUN=(--synthetic 14x12x5 --spacing 0.4 --lights 2 --homogeneous-iter 6 --device "$DEV" --quiet)

# A synthetic run: the objective falls, E after the heterogeneous stage is below E_initial.
expect 0 "synthetic run" -- "$COH" inverse "${RUN[@]}" --max-iter 12 --json --out-kappa "$T/k.npy" \
  --out-mu "$T/mu.npy" --out-picture "$T/pic.png"
if [ -s "$T/out" ]; then
  [ "$(json "d['objective_final'] < 0.5 * d['objective_homogeneous'] < d['objective_initial']")" = True ] &&
    ok || bad "objective did not fall: $(json "d['objective_initial'], d['objective_homogeneous'], d['objective_final']")"
  [ "$(json "d['E_final'] < d['E_initial']")" = True ] && ok ||
    bad "E did not fall: $(json "d['E_initial'], d['E_final']")"
  [ "$(json "d['gradients'] > 0 and d['reused_fields'] > 0 and d['adjoint_solves'] == d['measurements'] * d['gradients']")" = True ] &&
    ok || bad "gradients did not reuse the stored fields: $(head -c 400 "$T/out")"
else
  bad "the synthetic run printed no JSON report"
fi
[ -s "$T/k.npy" ] && [ -s "$T/mu.npy" ] && [ -s "$T/pic.png" ] && ok || bad "outputs missing"

# Resume: 5 iterations, then 12 in all from the checkpoint, equals 12 uninterrupted.
expect 0 "first half" -- "$COH" inverse "${RUN[@]}" --max-iter 5 --checkpoint "$T/ck" \
  --checkpoint-every 2 --out-kappa "$T/k5.npy"
expect 0 "resumed" -- "$COH" inverse "${RUN[@]}" --max-iter 12 --checkpoint "$T/ck" --resume \
  --out-kappa "$T/kr.npy" --out-mu "$T/mur.npy" --json
[ "$(json "d['resumed']")" = True ] && ok || bad "the resumed run did not say so"
cmp -s "$T/k.npy" "$T/kr.npy" && cmp -s "$T/mu.npy" "$T/mur.npy" && ok ||
  bad "the resumed run differs from the uninterrupted one"
ls -a "$T" | grep -q '^\.ck' && bad "a finished run left a checkpoint temporary" || ok

# kill -9 at an arbitrary moment, then resume: still bit-identical, the checkpoint never damaged.
rm -f "$T/ck2"
"$COH" inverse "${RUN[@]}" --max-iter 12 --checkpoint "$T/ck2" --checkpoint-every 1 \
  --out-kappa "$T/kk.npy" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 1 200); do [ -e "$T/ck2" ] && break; sleep 0.05; done
sleep 0.$((RANDOM % 9 + 1))
kill -9 "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
if [ -e "$T/ck2" ]; then
  expect 0 "resume after kill -9" -- "$COH" inverse "${RUN[@]}" --max-iter 12 --checkpoint "$T/ck2" \
    --resume --out-kappa "$T/kk.npy"
  cmp -s "$T/k.npy" "$T/kk.npy" && ok || bad "the run resumed after kill -9 differs"
else
  bad "no checkpoint was written before the kill"
fi
# (A temporary the killed process was writing may remain: SIGKILL allows no clean-up; the
# checkpoint itself is whole, as the resume above read it.)

# The same experiment through a manifest folder gives the same result.
mkdir -p "$T/meas"
expect 0 "save measurements" -- "$COH" inverse "${RUN[@]}" --max-iter 0 --out-measurements "$T/meas"
[ -s "$T/meas/manifest.json" ] && ok || bad "no manifest written"
expect 0 "from the manifest" -- "$COH" inverse --manifest "$T/meas/manifest.json" --grid 14,12,5 \
  --spacing 0.4 --homogeneous-iter 6 --max-iter 12 --device "$DEV" --quiet --out-kappa "$T/km.npy"
cmp -s "$T/k.npy" "$T/km.npy" && ok || bad "the manifest run differs from the synthetic one"

# RGB maps: each channel solved on its own (channel c's checkpoint FILE.cC); a (NZ,NY,NX,3) output.
mkdir -p "$T/rgb"
python3 - "$T/meas" "$T/rgb" <<'PY'
import json, struct, sys
src, dst = sys.argv[1], sys.argv[2]
def read(p):
    b = open(p, "rb").read(); n = struct.unpack("<H", b[8:10])[0]
    return b[10 + n:]
def write(p, data, shape):
    h = "{'descr': '<f4', 'fortran_order': False, 'shape': (%s), }" % "".join("%d," % s for s in shape)
    h += " " * (-(len(h) + 11) % 64) + "\n"
    open(p, "wb").write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h.encode() + data)
m = json.load(open(src + "/manifest.json"))
for e in m["measurements"]:
    for k in ("light", "radiance"):  # light and radiance scaled together by powers of two
        v = struct.unpack("<%df" % (len(read(src + "/" + e[k])) // 4), read(src + "/" + e[k]))
        rgb = [x * s for x in v for s in (1.0, 0.5, 2.0)]
        write(dst + "/" + e[k], struct.pack("<%df" % len(rgb), *rgb), (12, 14, 3))
    open(dst + "/" + e["mask"], "wb").write(open(src + "/" + e["mask"], "rb").read())
json.dump(m, open(dst + "/manifest.json", "w"))
PY
expect 0 "RGB manifest" -- "$COH" inverse --manifest "$T/rgb/manifest.json" --grid 14,12,5 --spacing 0.4 \
  --homogeneous-iter 6 --max-iter 12 --device "$DEV" --quiet --out-kappa "$T/krgb.npy" --json \
  --checkpoint "$T/rgb.ck"
[ "$(json "len(d['channels'])")" = 3 ] && ok || bad "RGB: no three channel reports"
[ -e "$T/rgb.ck.c0" ] && [ -e "$T/rgb.ck.c2" ] && ok || bad "RGB: per-channel checkpoints missing"
python3 - "$T/krgb.npy" "$T/k.npy" <<'PY' && ok || bad "RGB: shape or channel values wrong"
import struct, sys
def read(p):
    b = open(p, "rb").read(); n = struct.unpack("<H", b[8:10])[0]
    return b[10:10 + n].decode(), struct.unpack("<%df" % ((len(b) - 10 - n) // 4), b[10 + n:])
hr, rgb = read(sys.argv[1]); h1, one = read(sys.argv[2])
assert "(5, 12, 14, 3)" in hr, hr
# transport is linear and the objective normalised by sum L^2: light and radiance scaled by a
# power of two (exact in floating point) recover the very same volume, bit for bit
for c in range(3):
    assert all(rgb[3 * i + c] == one[i] for i in range(len(one))), c
PY

# Malformed input: exit 2, a message, no output.
M="$T/meas/manifest.json"
bad_manifest() { # bad_manifest DESCRIPTION TEXT EXPECTED-MESSAGE
  printf '%s' "$2" >"$T/bad.json"
  expect 2 "$1" -- "$COH" inverse --manifest "$T/bad.json" --grid 14,12,5 --spacing 0.4 \
    --device "$DEV" --out-kappa "$T/never.npy"
  expect_msg "$3"
}
cp "$T/meas/"*.npy "$T/"
bad_manifest "not JSON" 'setup: back' "JSON error"
bad_manifest "no setup" '{"measurements": [{"light": "light_000.npy", "radiance": "radiance_000.npy"}]}' '"setup"'
bad_manifest "bad setup" '{"setup": "side", "measurements": []}' 'front or back'
bad_manifest "no measurements" '{"setup": "back", "measurements": []}' 'no "measurements"'
bad_manifest "no radiance" '{"setup": "back", "measurements": [{"light": "light_000.npy"}]}' '"radiance"'
bad_manifest "missing file" '{"setup": "back", "measurements": [{"light": "light_000.npy", "radiance": "nope.npy"}]}' 'nope.npy'
expect 2 "grid disagrees" -- "$COH" inverse --manifest "$M" --grid 15,12,5 --spacing 0.4 --device "$DEV"
expect_msg "front face is 15x12"
python3 - "$T/meas/radiance_001.npy" <<'PY'
import sys
b = bytearray(open(sys.argv[1], "rb").read())
b[-4:] = b"\x00\x00\xc0\x7f"  # the last pixel becomes NaN
open(sys.argv[1], "wb").write(bytes(b))
PY
expect 2 "NaN pixel" -- "$COH" inverse --manifest "$M" --grid 14,12,5 --spacing 0.4 --device "$DEV"
expect_msg "radiance_001.npy: pixel (13, 11) is nan"
expect 2 "front with one light" -- "$COH" inverse --synthetic 8x8x4 --setup front --lights 1 --device "$DEV"
expect_msg "no pixel"
expect 2 "both inputs" -- "$COH" inverse --synthetic 8x8x4 --manifest "$M" --device "$DEV"
expect 2 "no spacing" -- "$COH" inverse --manifest "$M" --grid 14,12,5 --device "$DEV"
expect 2 "resume without a checkpoint file" -- "$COH" inverse "${RUN[@]}" --checkpoint "$T/none" --resume
expect 2 "negative lambda" -- "$COH" inverse "${RUN[@]}" --lambda -1
printf 'garbage%.0s' $(seq 1 20) >"$T/garbage.ck"
expect 2 "damaged checkpoint" -- "$COH" inverse "${RUN[@]}" --checkpoint "$T/garbage.ck" --resume
expect_msg "checksum"
expect 2 "checkpoint of other data" -- "$COH" inverse "${RUN[@]}" --lights 1 --checkpoint "$T/ck" --resume
expect_msg "other measurements"
[ ! -e "$T/never.npy" ] && ok || bad "a failed run left an output"

echo "test_inverse_cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
