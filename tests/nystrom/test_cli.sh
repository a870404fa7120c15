#!/usr/bin/env bash
# coh nystrom end to end: sample -> estimate -> reconstruct (in core, out of core, blocks) ->
# relight (npy and image lights), adaptive, experiment, demo; the memory bound, --force, and every
# bad input answered with exit code 2, a message and no output file.
# usage: test_cli.sh COH DEVICE (an empty DEVICE is the default device)
set -u
COH=$1
DEV=$2
. "$(dirname "$0")/../cli_checks.sh"  # $T, ok, bad, expect
# json_check FILE PYTHON-EXPRESSION-ON-d: the JSON holds what is promised
json_check() {
  python3 - "$1" "$2" <<'PY' && ok || bad "json check failed: $2 on $(head -c 400 "$1")"
import json, sys
d = json.load(open(sys.argv[1]))
assert eval(sys.argv[2]), sys.argv[2]
PY
}
# npy_f32 PATH SHAPE EXPR: a float32 .npy written without numpy (EXPR: a Python list of values)
npy_f32() {
  python3 - "$@" <<'PY'
import math, struct, sys
path, shape, vals = sys.argv[1], sys.argv[2], [float(v) for v in eval(sys.argv[3])]
hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': %s, }" % shape
hdr += ' ' * ((64 - (10 + len(hdr) + 1) % 64) % 64) + '\n'
with open(path, 'wb') as f:
    f.write(b'\x93NUMPY\x01\x00' + struct.pack('<H', len(hdr)) + hdr.encode())
    f.write(struct.pack('<%df' % len(vals), *vals))
PY
}
npy_i32() {
  python3 - "$@" <<'PY'
import struct, sys
path, vals = sys.argv[1], [int(v) for v in sys.argv[2].split(',')]
hdr = "{'descr': '<i4', 'fortran_order': False, 'shape': (%d,), }" % len(vals)
hdr += ' ' * ((64 - (10 + len(hdr) + 1) % 64) % 64) + '\n'
with open(path, 'wb') as f:
    f.write(b'\x93NUMPY\x01\x00' + struct.pack('<H', len(hdr)) + hdr.encode())
    f.write(struct.pack('<%di' % len(vals), *vals))
PY
}

expect 0 "nystrom --help" -- "$COH" nystrom --help
for v in estimate reconstruct relight sample adaptive experiment demo; do
  expect 0 "nystrom $v --help" -- "$COH" nystrom "$v" --help
  grep -q -- "--help" "$T/out" || bad "nystrom $v --help does not list its options"
done
expect 2 "nystrom without a verb" -- "$COH" nystrom
expect 2 "unknown verb" -- "$COH" nystrom frobnicate
expect 2 "unknown option" -- "$COH" nystrom reconstruct --bogus

# Samples of smooth dipole transport (1/40 of the diffusion length), with the truth.
SPEC="dipole:pixels=48x48,lights=24x24,sigma_a=0.1,sigma_s=1,spacing=0.0363"
S=$T/s
# Random samples (the thesis' validation; the default pattern, cvt, is checked below against them).
expect 0 "sample" -- "$COH" nystrom sample --synthetic "$SPEC" --columns 40 --pattern random --truth --out-dir "$S"
for f in columns col_index rows row_index truth; do [ -s "$S/$f.npy" ] && ok || bad "sample wrote no $f.npy"; done
IN=(--columns "$S/columns.npy" --col-index "$S/col_index.npy" --rows "$S/rows.npy" --row-index "$S/row_index.npy")

expect 0 "estimate --json" -- "$COH" nystrom estimate "${IN[@]}" --sweep 5 --json
cp "$T/out" "$T/est.json"
json_check "$T/est.json" "0.001 <= d['channels'][0]['gamma'] <= 1000 and d['channels'][0]['rank_factor'] >= 1 and len(d['channels'][0]['sweep']) == 5"

expect 0 "reconstruct --truth --json" -- "$COH" nystrom reconstruct "${IN[@]}" --out "$T/T.npy" \
  --truth "$S/truth.npy" --json --device "$DEV"
cp "$T/out" "$T/rec.json"
json_check "$T/rec.json" "all(k in d for k in ('gamma', 'rank_factor', 'seconds', 'gflops', 'relative_error', 'unsampled_error', 'peak_rss_mb'))"
json_check "$T/rec.json" "d['unsampled_error'] < 0.05 and d['rows'] == 2304 and d['cols'] == 576"
[ "$(stat -c %s "$T/T.npy")" -eq $((128 + 2304 * 576 * 4)) ] && ok || bad "T.npy has the wrong size"
expect 0 "plain Nystrom" -- "$COH" nystrom reconstruct "${IN[@]}" --kernel identity --out "$T/P.npy" \
  --truth "$S/truth.npy" --json --device "$DEV"
cp "$T/out" "$T/plain.json"
python3 - "$T/rec.json" "$T/plain.json" <<'PY' && ok || bad "kernel Nystrom is not below plain Nystrom"
import json, sys
k, p = (json.load(open(f)) for f in sys.argv[1:3])
assert k['unsampled_error'] < p['unsampled_error'], (k['unsampled_error'], p['unsampled_error'])
PY
expect 0 "fixed gamma and rcond" -- "$COH" nystrom reconstruct "${IN[@]}" --gamma 0.1 --rcond 1e-5 \
  --out "$T/G.npy" --json --device "$DEV"
json_check "$T/out" "abs(d['gamma'][0] - 0.1) < 1e-12 and d['rcond'][0] == 1e-5"
# The thesis' eq. 5.9 gamma is an option; the default (held-out) gamma is no worse than it.
expect 0 "eq. 5.9 gamma" -- "$COH" nystrom reconstruct "${IN[@]}" --gamma objective --truth "$S/truth.npy" \
  --out "$T/H.npy" --json --device "$DEV"
json_check "$T/out" "abs(d['objective_gamma'][0] - d['gamma'][0]) < 1e-9 and abs(json.load(open('$T/rec.json'))['objective_gamma'][0] - d['gamma'][0]) < 1e-9 and json.load(open('$T/rec.json'))['unsampled_error'] <= d['unsampled_error'] * 1.05"

# Sampling patterns: spread lights with colocated rows (each row the pixel under its light: the
# pixel grid is twice as fine and spans the same square, so light (x, y) sits on pixel (2x, 2y)
# rounded as 47/23 scales it), then a reconstruction far better than from random samples.
expect 0 "sample --pattern spread" -- "$COH" nystrom sample --synthetic "$SPEC" --columns 40 --pattern spread --out-dir "$T/sp"
python3 - "$T/sp" <<'PY' && ok || bad "spread samples: rows not under their lights"
import struct, sys
def ints(path):
    b = open(path, 'rb').read(); n = struct.unpack('<H', b[8:10])[0]
    d = b[10 + n:]; return list(struct.unpack('<%di' % (len(d) // 4), d))
ci, ri = ints(sys.argv[1] + '/col_index.npy'), ints(sys.argv[1] + '/row_index.npy')
assert len(set(ci)) == 40 and len(set(ri)) == 40
for j, i in zip(ci, ri):
    tx, ty = (j % 24) * 47 / 23, (j // 24) * 47 / 23
    assert (i % 48 - tx) ** 2 + (i // 48 - ty) ** 2 <= 0.5, (j, i)
PY
SP=(--columns "$T/sp/columns.npy" --col-index "$T/sp/col_index.npy" --rows "$T/sp/rows.npy" --row-index "$T/sp/row_index.npy")
expect 0 "reconstruct from spread samples" -- "$COH" nystrom reconstruct "${SP[@]}" --truth "$S/truth.npy" --out "$T/SP.npy" --json --device "$DEV"
json_check "$T/out" "d['unsampled_error'] < 0.5 * json.load(open('$T/rec.json'))['unsampled_error']"
# cvt: the same colocation, other (relaxed) lights, and an error close to spread's (one sample
# set: 2.65e-4 against 2.32e-4 here; over 8 sets cvt is the lower, docs/nystrom.md Results).
cp "$T/out" "$T/sp.json"
expect 0 "sample --pattern cvt" -- "$COH" nystrom sample --synthetic "$SPEC" --columns 40 --pattern cvt --out-dir "$T/cv"
python3 - "$T/cv" "$T/sp" <<'PY' && ok || bad "cvt samples: not distinct, not under their lights, or the spread ones"
import struct, sys
def ints(path):
    b = open(path, 'rb').read(); n = struct.unpack('<H', b[8:10])[0]
    d = b[10 + n:]; return list(struct.unpack('<%di' % (len(d) // 4), d))
ci, ri = ints(sys.argv[1] + '/col_index.npy'), ints(sys.argv[1] + '/row_index.npy')
assert len(set(ci)) == 40 and len(set(ri)) == 40
assert set(ci) != set(ints(sys.argv[2] + '/col_index.npy'))
for j, i in zip(ci, ri):
    tx, ty = (j % 24) * 47 / 23, (j // 24) * 47 / 23
    assert (i % 48 - tx) ** 2 + (i // 48 - ty) ** 2 <= 0.5, (j, i)
PY
CV=(--columns "$T/cv/columns.npy" --col-index "$T/cv/col_index.npy" --rows "$T/cv/rows.npy" --row-index "$T/cv/row_index.npy")
expect 0 "reconstruct from cvt samples" -- "$COH" nystrom reconstruct "${CV[@]}" --truth "$S/truth.npy" --out "$T/CV.npy" --json --device "$DEV"
json_check "$T/out" "d['unsampled_error'] <= 1.25 * json.load(open('$T/sp.json'))['unsampled_error']"
expect 2 "unknown pattern" -- "$COH" nystrom sample --synthetic "$SPEC" --pattern grid --out-dir "$T/q"

# Out of core: the same block rows give the same bytes; a block request is a slice of them.
expect 0 "in core, 100-row blocks" -- "$COH" nystrom reconstruct "${IN[@]}" --block-rows 100 --out "$T/A.npy" --device "$DEV"
expect 0 "out of core, 100-row blocks" -- "$COH" nystrom reconstruct "${IN[@]}" --block-rows 100 \
  --mem-limit 0.8 --out "$T/B.npy" --json --device "$DEV"
json_check "$T/out" "d['out_of_core'] is True"
cmp -s "$T/A.npy" "$T/B.npy" && ok || bad "out-of-core result differs from in-core"
expect 0 "row and column span" -- "$COH" nystrom reconstruct "${IN[@]}" --row-span 100:130 --col-span 7:17 \
  --out "$T/blk.npy" --json --device "$DEV"
json_check "$T/out" "d['rows'] == 30 and d['cols'] == 10"

# Memory: a matrix 8x the bound (73 MB of output, --mem-limit 9) stays within the bound plus the
# process's baseline (the same command on a tiny matrix) plus 8 MB of library scratch.
BIG="dipole:pixels=128x64,lights=48x48,sigma_a=0.1,sigma_s=1,spacing=0.02"
expect 0 "big samples" -- "$COH" nystrom sample --synthetic "$BIG" --columns 40 --out-dir "$T/big"
expect 0 "tiny samples" -- "$COH" nystrom sample --synthetic "dipole:pixels=8x8,lights=8x8" --columns 10 --out-dir "$T/tiny"
BIN() { echo --columns "$1/columns.npy" --col-index "$1/col_index.npy" --rows "$1/rows.npy" --row-index "$1/row_index.npy"; }
expect 0 "tiny run" -- "$COH" nystrom reconstruct $(BIN "$T/tiny") --out "$T/tiny.npy" --json --device "$DEV"
cp "$T/out" "$T/tiny.json"
expect 0 "bounded run" -- "$COH" nystrom reconstruct $(BIN "$T/big") --mem-limit 9 --out "$T/big.npy" --json --device "$DEV"
cp "$T/out" "$T/big.json"
# (Not under AddressSanitizer, whose shadow memory and quarantine inflate RSS.)
{ [ -n "${ASAN_OPTIONS:-}" ] || ldd "$COH" 2>/dev/null | grep -q libasan; } && echo "  peak RSS check skipped under ASan" ||
python3 - "$T/tiny.json" "$T/big.json" <<'PY' && ok || bad "peak RSS above the bound"
import json, sys
t, b = (json.load(open(f)) for f in sys.argv[1:3])
grew = b['peak_rss_mb'] - t['peak_rss_mb']
print(f"  peak RSS {b['peak_rss_mb']:.1f} MB for {b['rows'] * b['cols'] * 4 / 2**20:.0f} MB of output, baseline {t['peak_rss_mb']:.1f} MB: +{grew:.1f} MB (bound 9 + 8)")
assert grew < 9 + 8, grew
PY
rm -f "$T/big.npy"

# Over 4 GiB needs --force (refused before any work, no file left).
npy_f32 "$T/tall.npy" "(40000, 2)" "[0.5] * 80000"
npy_i32 "$T/tall_ci.npy" "0,1"
npy_f32 "$T/tall_r.npy" "(2, 30000)" "[0.5] * 60000"
npy_i32 "$T/tall_ri.npy" "5,9"
TALL=(--columns "$T/tall.npy" --col-index "$T/tall_ci.npy" --rows "$T/tall_r.npy" --row-index "$T/tall_ri.npy")
expect 2 "4.5 GiB without --force" -- "$COH" nystrom reconstruct "${TALL[@]}" --out "$T/huge.npy" --device "$DEV"
grep -q -- "--force" "$T/err" && ok || bad "the refusal does not mention --force"
[ ! -e "$T/huge.npy" ] && ok || bad "a refused run left an output"
expect 0 "a block of it is fine" -- "$COH" nystrom reconstruct "${TALL[@]}" --row-span 0:10 --out "$T/few.npy" --device "$DEV"

# Relighting: npy lights (two vectors) and an EXR light image on the light grid.
npy_f32 "$T/L.npy" "(576, 2)" "[(j % 7) / 7.0 for j in range(576 * 2)]"
expect 0 "relight npy" -- "$COH" nystrom relight "${IN[@]}" --lights "$T/L.npy" --out "$T/B.npy" --json --device "$DEV"
json_check "$T/out" "d['lights'] == 2"
[ "$(stat -c %s "$T/B.npy")" -eq $((128 + 2304 * 2 * 4)) ] && ok || bad "B.npy has the wrong size"
npy_f32 "$T/spot.npy" "(24, 24)" "[1 if (i // 24 - 12)**2 + (i % 24 - 12)**2 < 9 else 0 for i in range(576)]"
expect 0 "light image" -- "$COH" convert "$T/spot.npy" "$T/spot.exr"
expect 0 "relight EXR -> PNG" -- "$COH" nystrom relight "${IN[@]}" --lights "$T/spot.exr" --out "$T/relit.png" --exposure 2 --device "$DEV"
[ -s "$T/relit.png" ] && ok || bad "no relit.png"
expect 2 "light image on the wrong grid" -- "$COH" nystrom relight "${IN[@]}" --lights "$T/spot.exr" --light-grid 32x18 --out "$T/x.png" --device "$DEV"

# Reciprocity: a symmetric generator, columns only.
expect 0 "reciprocal sample" -- "$COH" nystrom sample --synthetic "dipole:pixels=24x24,lights=24x24,sigma_a=0.1,sigma_s=1,spacing=0.07" --columns 30 --reciprocal --truth --out-dir "$T/rs"
[ ! -e "$T/rs/rows.npy" ] && ok || bad "reciprocal sample wrote rows"
expect 0 "reciprocal reconstruct" -- "$COH" nystrom reconstruct --columns "$T/rs/columns.npy" --col-index "$T/rs/col_index.npy" \
  --reciprocal --out "$T/R.npy" --truth "$T/rs/truth.npy" --json --device "$DEV"
json_check "$T/out" "d['reciprocal'] is True and d['unsampled_error'] < 0.05"
expect 2 "reciprocal with rows" -- "$COH" nystrom reconstruct "${IN[@]}" --reciprocal --out "$T/x.npy"

# A folder of EXR images with a manifest: the same samples as the .npy files give the same result.
expect 0 "sample as EXR images" -- "$COH" nystrom sample --synthetic "$SPEC" --columns 40 --pattern random --format exr --out-dir "$T/f"
[ -s "$T/f/manifest.json" ] && ls "$T/f"/col_*.exr >/dev/null 2>&1 && ok || bad "no manifest or images"
expect 0 "reconstruct --folder" -- "$COH" nystrom reconstruct --folder "$T/f" --out "$T/F.npy" --truth "$S/truth.npy" --json --device "$DEV"
cp "$T/out" "$T/folder.json"
python3 - "$T/rec.json" "$T/folder.json" <<'PY' && ok || bad "folder and npy samples disagree"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
assert abs(a['unsampled_error'] - b['unsampled_error']) < 1e-6 and a['gamma'] == b['gamma'], (a, b)
PY
expect 0 "adaptive --folder" -- "$COH" nystrom adaptive --folder "$T/f" --batch 8 --json
json_check "$T/out" "d['samples'] <= 40 and len(d['steps']) >= 1"
expect 2 "adaptive --folder with a pattern" -- "$COH" nystrom adaptive --folder "$T/f" --pattern spread
echo '{"pixels": [48, 48], "lights": [24 24], "columns": []}' >"$T/f/manifest.json"
expect 2 "malformed manifest" -- "$COH" nystrom reconstruct --folder "$T/f" --out "$T/x.npy"
grep -q "manifest.json" "$T/err" && ok || bad "manifest error does not name the file: $(cat "$T/err")"

# Adaptive sampling, experiment, demo (small).
expect 0 "adaptive" -- "$COH" nystrom adaptive --synthetic "$SPEC" --json --out-dir "$T/ad"
json_check "$T/out" "d['converged'] and d['stop'] == 'heldout' and d['steps'][-1]['estimate'][0] < d['epsilon'] and d['samples'] == 10 * len(d['steps'])"
expect 0 "adaptive --stop rank" -- "$COH" nystrom adaptive --synthetic "$SPEC" --stop rank --json
json_check "$T/out" "d['converged'] and d['stop'] == 'rank' and d['steps'][-1]['ratio'] < 0.05 and d['samples'] == 10 * len(d['steps'])"
[ -s "$T/ad/columns.npy" ] && ok || bad "adaptive wrote no samples"
expect 0 "experiment" -- "$COH" nystrom experiment --synthetic "dipole:pixels=24x24,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.07" \
  --samples 10:30:10 --repeats 2 --sweep 4 --json "$T/exp.json" --out-dir "$T/exp" --device "$DEV"
json_check "$T/exp.json" "len(d['samples']) == 3 and all(s['tsvd'] <= s['plain_mean'] for s in d['samples']) and len(d['sweep']['points']) == 4"
[ -s "$T/exp/errors_vs_samples.png" ] && [ -s "$T/exp/gamma_sweep.png" ] && ok || bad "experiment wrote no plots"
expect 0 "adaptive --pattern spread" -- "$COH" nystrom adaptive --synthetic "$SPEC" --pattern spread --json
json_check "$T/out" "d['converged']"
expect 0 "demo" -- "$COH" nystrom demo --out "$T/demo" --frames 2 --samples 20 --size 24 --device "$DEV"
[ -s "$T/demo/relit_01.png" ] && ok || bad "demo wrote no frames"

# Bad input: exit 2, a message naming the problem, no output.
cp "$S/col_index.npy" "$T/ci.npy"
npy_i32 "$T/dup.npy" "$(python3 -c "print(','.join(['3'] * 40))")"
npy_i32 "$T/far.npy" "$(python3 -c "print(','.join(str(j) for j in range(39)) + ',900')")"
npy_i32 "$T/short.npy" "1,2,3"
npy_f32 "$T/nan.npy" "(2304, 40)" "[math.nan] + [0.5] * (2304 * 40 - 1)"
npy_f32 "$T/neg.npy" "(2304, 40)" "[-0.25] + [0.5] * (2304 * 40 - 1)"
R=(--rows "$S/rows.npy" --row-index "$S/row_index.npy")
expect 2 "duplicate column index" -- "$COH" nystrom reconstruct --columns "$S/columns.npy" --col-index "$T/dup.npy" "${R[@]}" --out "$T/x.npy"
grep -q "twice" "$T/err" && ok || bad "duplicate index message: $(cat "$T/err")"
expect 2 "index out of range" -- "$COH" nystrom reconstruct --columns "$S/columns.npy" --col-index "$T/far.npy" "${R[@]}" --out "$T/x.npy"
grep -q "900" "$T/err" && ok || bad "out-of-range message: $(cat "$T/err")"
expect 2 "index count mismatch" -- "$COH" nystrom reconstruct --columns "$S/columns.npy" --col-index "$T/short.npy" "${R[@]}" --out "$T/x.npy"
expect 2 "NaN entry" -- "$COH" nystrom reconstruct --columns "$T/nan.npy" --col-index "$T/ci.npy" "${R[@]}" --out "$T/x.npy"
grep -qi "nan" "$T/err" && ok || bad "NaN message: $(cat "$T/err")"
expect 2 "negative refused" -- "$COH" nystrom reconstruct --columns "$T/neg.npy" --col-index "$T/ci.npy" "${R[@]}" --negative refuse --out "$T/x.npy"
expect 0 "negative clamped" -- "$COH" nystrom reconstruct --columns "$T/neg.npy" --col-index "$T/ci.npy" "${R[@]}" --out "$T/y.npy" --json
json_check "$T/out" "d['negatives_clamped'] == 1 and d['most_negative'] == -0.25"
grep -q "clamped" "$T/err" && ok || bad "no notice of clamped negatives"
expect 2 "row count mismatch" -- "$COH" nystrom reconstruct --columns "$S/columns.npy" --col-index "$T/ci.npy" \
  --rows "$T/tall_r.npy" --row-index "$T/short.npy" --out "$T/x.npy"
expect 2 "missing file" -- "$COH" nystrom reconstruct --columns "$T/none.npy" --col-index "$T/ci.npy" "${R[@]}" --out "$T/x.npy"
expect 2 "bad gamma" -- "$COH" nystrom reconstruct "${IN[@]}" --gamma -1 --out "$T/x.npy"
expect 2 "bad spec" -- "$COH" nystrom sample --synthetic "dipole:pixels=0x3" --out-dir "$T/q"
expect 2 "too small a bound" -- "$COH" nystrom reconstruct "${IN[@]}" --mem-limit 0.05 --out "$T/x.npy"
[ ! -e "$T/x.npy" ] && ok || bad "a failed run left x.npy"
ls "$T"/.x.npy* >/dev/null 2>&1 && bad "a failed run left a temporary" || ok

echo "nystrom cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
