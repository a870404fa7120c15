#!/usr/bin/env bash
# .npy inputs as numpy writes them (issue 25, item 7), end to end through the coh program:
# - the same volume saved C-order float32, Fortran order, big-endian, float64 (and all three at
#   once) gives byte-identical `coh diffuse` outputs; the same for Nyström columns (as
#   np.save(T[:, idx]) writes them: Fortran order), truth and int64 indices, in core and streamed;
# - the bad-input corpus: malformed headers, unsupported dtypes, shape/size mismatches and values
#   that do not fit, each exit 2 with its message fragment and nothing left where output goes.
# usage: test_corpus_npy.sh COH DATA_DIR
set -u
COH=$1
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect, expect_clean

PY=
for p in /usr/bin/python3 python3; do
  if "$p" -c 'import numpy' >/dev/null 2>&1; then PY=$p; break; fi
done
if [ -z "$PY" ]; then echo "skipped: no python with numpy"; exit 77; fi

D=$T/in   # inputs
O=$T/dest # where outputs go (checked empty after each failure)
mkdir -p "$D" "$O"

# ---- one volume, five layouts ---------------------------------------------------------------
"$PY" - "$D" <<'PY'
import sys
import numpy as np
d = sys.argv[1]
rng = np.random.default_rng(25)
vol = {'kappa': rng.uniform(0.05, 0.3, (5, 6, 7)).astype(np.float32),
       'mu': rng.uniform(0.01, 0.1, (5, 6, 7)).astype(np.float32)}
for name, v in vol.items():
    np.save('%s/%s_c.npy' % (d, name), v)
    np.save('%s/%s_fortran.npy' % (d, name), np.asfortranarray(v))
    np.save('%s/%s_big.npy' % (d, name), v.astype('>f4'))
    np.save('%s/%s_f64.npy' % (d, name), v.astype(np.float64))
    np.save('%s/%s_all.npy' % (d, name), np.asfortranarray(v.astype('>f8')))
# The files really are what they claim (numpy could change its mind about a.T or asfortranarray).
for kind, want in (('fortran', "'fortran_order': True"), ('big', "'>f4'"), ('all', "'>f8'")):
    head = open('%s/kappa_%s.npy' % (d, kind), 'rb').read(128).decode('latin-1')
    assert want in head, (kind, head)
PY
for kind in c fortran big f64 all; do
  expect 0 "diffuse with $kind volumes" -- "$COH" diffuse --kappa "$D/kappa_$kind.npy" \
    --mu "$D/mu_$kind.npy" --light spot:3,3,2 --out-phi "$T/phi_$kind.npy" \
    --out-radiance "$T/rad_$kind.npy" --device cpu-ref
done
for kind in fortran big f64 all; do
  for out in phi rad; do
    cmp -s "$T/${out}_c.npy" "$T/${out}_$kind.npy" && ok ||
      bad "diffuse: $out from $kind volumes differs from the C-order float32 one"
  done
done
# (cpu-ref only: the layouts are settled when the file is read, before any device; a cold PoCL
# compile would cost this test a minute.)

# ---- Nyström columns, indices and truth, as users save them -------------------------------
S=$T/s
expect 0 "nystrom sample" -- "$COH" nystrom sample \
  --synthetic "dipole:pixels=16x16,lights=8x8,sigma_a=0.1,sigma_s=1,spacing=0.1" --columns 12 \
  --truth --out-dir "$S"
"$PY" - "$S" <<'PY'
import sys
import numpy as np
s = sys.argv[1]
T = np.load(s + '/truth.npy')
ci = np.load(s + '/col_index.npy')
cols = np.load(s + '/columns.npy')
sampled = T[:, ci.astype(np.int64)]  # what a user would save: Fortran order for a C-order T
assert np.array_equal(sampled, cols), 'sample --columns is not T[:, J]'
np.save(s + '/cols_fortran.npy', sampled)
assert "'fortran_order': True" in open(s + '/cols_fortran.npy', 'rb').read(128).decode('latin-1')
np.save(s + '/cols_big.npy', cols.astype('>f4'))
np.save(s + '/cols_f64.npy', cols.astype(np.float64))
np.save(s + '/ci_i64.npy', ci.astype(np.int64))  # numpy's default integer
np.save(s + '/rows_fortran.npy', np.asfortranarray(np.load(s + '/rows.npy')))
np.save(s + '/truth_fortran.npy', np.asfortranarray(T))
np.save(s + '/truth_f64_big.npy', T.astype('>f8'))
PY
nys() { # TAG COLUMNS INDEX ROWS TRUTH [options]: reconstruct to $T/T_TAG.npy
  local tag=$1 cols=$2 index=$3 rows=$4 truth=$5; shift 5
  expect 0 "nystrom reconstruct ($tag)" -- "$COH" nystrom reconstruct --columns "$S/$cols.npy" \
    --col-index "$S/$index.npy" --rows "$S/$rows.npy" --row-index "$S/row_index.npy" --truth "$S/$truth.npy" --block-rows 50 \
    --out "$T/T_$tag.npy" --json --device cpu-ref "$@"
  grep -o '"unsampled_error": *[^,}]*' "$T/out" >"$T/T_$tag.err"
  case $tag in *_streamed) grep -q '"out_of_core": *true' "$T/out" && ok ||
    bad "nystrom ($tag) did not stream the columns: $(head -c 300 "$T/out")" ;; esac
}
nys c columns col_index rows truth
for kind in fortran big f64; do
  nys "$kind" "cols_$kind" col_index rows truth
  nys "${kind}_streamed" "cols_$kind" col_index rows truth --mem-limit 0.02
done
nys i64 columns ci_i64 rows truth
nys rows_fortran columns col_index rows_fortran truth
nys truth_fortran columns col_index rows truth_fortran
nys truth_f64_big columns col_index rows truth_f64_big
for tag in fortran big f64 fortran_streamed big_streamed f64_streamed i64 rows_fortran \
  truth_fortran truth_f64_big; do
  cmp -s "$T/T_c.npy" "$T/T_$tag.npy" && ok || bad "nystrom: T from $tag differs from C float32"
  cmp -s "$T/T_c.err" "$T/T_$tag.err" && ok ||
    bad "nystrom: error against the truth from $tag: $(cat "$T/T_$tag.err") vs $(cat "$T/T_c.err")"
done

# ---- the bad-input corpus -------------------------------------------------------------------
# bad NAME DICT BYTES: a v1.0 file with the header text DICT (padded as numpy pads) and BYTES
# zero bytes of payload.
bad_npy() {
  "$PY" - "$D/$1.npy" "$2" "$3" <<'PY'
import struct, sys
path, dict_text, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
hdr = dict_text + ' ' * ((64 - (10 + len(dict_text) + 1) % 64) % 64) + '\n'
with open(path, 'wb') as f:
    f.write(b'\x93NUMPY\x01\x00' + struct.pack('<H', len(hdr)) + hdr.encode('latin-1'))
    f.write(b'\0' * n)
PY
}
hdr() { echo "{'descr': $1, 'fortran_order': $2, 'shape': $3, }"; }
# name; descr; fortran_order; shape; payload bytes; message fragment
CASES=$(cat <<'EOF'
complex;'<c8';False;(5, 6, 7);1680;dtype '<c8' is not supported
complex_fortran;'<c16';True;(5, 6, 7);3360;dtype '<c16' is not supported
unicode;'<U4';False;(5, 6, 7);3360;dtype '<U4' is not supported
object;'|O';False;(5, 6, 7);1680;dtype '|O' is not supported
bytes;'|S8';False;(5, 6, 7);1680;dtype '|S8' is not supported
structured;[('k', '<f4'), ('m', '<f4')];False;(5, 6, 7);1680;structured dtype
uint16;'<u2';False;(5, 6, 7);420;dtype '<u2' is not supported
short;'<f4';False;(5, 6, 7);839;expected 840 bytes of data
short_fortran;'>f8';True;(5, 6, 7);1679;expected 1680 bytes of data
overflow_shape;'<f4';False;(4294967296, 4294967296, 16);64;overflows
negative_dim;'<f4';False;(5, -6, 7);840;negative dimension
not_tuple;'<f4';False;(210);840;not a tuple
bad_order;'<f4';Maybe;(5, 6, 7);840;True or False
EOF
)
while IFS=';' read -r name descr fortran shape bytes fragment; do
  bad_npy "$name" "$(hdr "$descr" "$fortran" "$shape")" "$bytes"
done <<<"$CASES"
printf '\x93NUMPY\x04\x00\x10\x00{}' >"$D/version4.npy"
printf 'PK\x03\x04 a zip archive (.npz), not an .npy' >"$D/npz.npy"
printf '\x93NUMPY\x01\x00\xff\xff{' >"$D/header_beyond.npy"
"$PY" - "$D" <<'PY'
import sys
import numpy as np
d = sys.argv[1]
k = np.full((5, 6, 7), 0.1)
k[2, 3, 4], k[4, 0, 0] = 2.0**130, -1e300  # beyond float32 in a float64 volume
np.save(d + '/kappa_f64_overflow.npy', np.asfortranarray(k))
np.save(d + '/mu_wrong_shape.npy', np.full((5, 6), 0.05, np.float32))
np.save(d + '/ci_i64_huge.npy', np.array([0, 2**31, 5], np.int64))
np.save(d + '/ci_fraction.npy', np.array([0, 2.5, 5]))
PY

bad_volume() { # NAME FRAGMENT: NAME.npy as --kappa is exit 2 naming it, nothing written
  expect_clean 2 "$2" "$O" "--kappa $1.npy" -- "$COH" diffuse --kappa "$D/$1.npy" \
    --mu "$D/mu_c.npy" --out-phi "$O/phi.npy" --device cpu-ref
  grep -qF "$1.npy" "$T/err" && ok || bad "--kappa $1.npy: the message does not name the file"
}
while IFS=';' read -r name descr fortran shape bytes fragment; do
  bad_volume "$name" "$fragment"
  expect_clean 2 "$fragment" "$O" "convert $name.npy" -- "$COH" convert "$D/$name.npy" "$O/x.exr"
done <<<"$CASES"
bad_volume version4 "unsupported .npy format version 4.0"
bad_volume npz "not an .npy file"
bad_volume header_beyond "beyond the end of the file"
bad_volume kappa_f64_overflow "element (2, 3, 4) is 1.3611294676837539e+39: beyond the float32 range"
expect_clean 2 "mu_wrong_shape.npy" "$O" "--mu of rank 2" -- "$COH" diffuse \
  --kappa "$D/kappa_c.npy" --mu "$D/mu_wrong_shape.npy" --out-phi "$O/phi.npy" --device cpu-ref

# The streamed Nyström columns and the truth (read by rows) take the same reader.
ROWS=(--rows "$S/rows.npy" --row-index "$S/row_index.npy")
NYS=(nystrom reconstruct --col-index "$S/col_index.npy" "${ROWS[@]}" --device cpu-ref)
for name in complex short_fortran structured header_beyond; do
  expect_clean 2 "$name.npy" "$O" "streamed --columns $name.npy" -- "$COH" "${NYS[@]}" \
    --columns "$D/$name.npy" --mem-limit 0.001 --out "$O/T.npy"
done
expect_clean 2 "dtype '<c16' is not supported" "$O" "--truth complex" -- "$COH" "${NYS[@]}" \
  --columns "$S/columns.npy" --truth "$D/complex_fortran.npy" --out "$O/T.npy"
expect_clean 2 "element (1,) is 2147483648: outside the int32 range" "$O" "int64 index > int32" \
  -- "$COH" nystrom reconstruct --columns "$S/columns.npy" --col-index "$D/ci_i64_huge.npy" \
  "${ROWS[@]}" --out "$O/T.npy" --device cpu-ref
expect_clean 2 "element (1,) is 2.5: not an integer" "$O" "fractional index" -- "$COH" \
  nystrom reconstruct --columns "$S/columns.npy" --col-index "$D/ci_fraction.npy" "${ROWS[@]}" \
  --out "$O/T.npy" --device cpu-ref

echo "corpus npy: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
