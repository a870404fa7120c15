#!/bin/bash
# The bad-input corpus for silent wrong input and the one classification of failures (issue 25,
# items 4, 5, 9): every input is generated here; each case checks its exit code, a fragment of its
# message and that nothing is left where the command was told to write.
# usage: test_corpus_inputs.sh COH DATA_DIR
COH=$1
DATA=$2
. "$(dirname "$0")/../cli_checks.sh"
O=$T/out_dir # where the failing commands are told to write
mkdir -p "$O"
export COH_DEVICE=cpu-ref # the faults here are the inputs': no kernel compile needed

# npy FILE SHAPE DTYPE EXPR: a .npy written without numpy (EXPR: a Python expression for the list).
npy() {
  python3 - "$@" <<'PY'
import math, struct, sys
path, shape, code, vals = sys.argv[1], sys.argv[2], sys.argv[3], eval(sys.argv[4])
hdr = "{'descr': '<%s4', 'fortran_order': False, 'shape': %s, }" % (code, shape)
hdr += ' ' * ((64 - (10 + len(hdr) + 1) % 64) % 64) + '\n'
with open(path, 'wb') as f:
    f.write(b'\x93NUMPY\x01\x00' + struct.pack('<H', len(hdr)) + hdr.encode())
    f.write(struct.pack('<%d%s' % (len(vals), code), *vals))
PY
}

# A unit cube as OFF: off FILE SCALE [FACE5]: the last face replaced by FACE5 when given.
off() {
  python3 - "$@" <<'PY'
import sys
path, scale = sys.argv[1], float(sys.argv[2])
V = [(0,0,0),(1,0,0),(1,1,0),(0,1,0),(0,0,1),(1,0,1),(1,1,1),(0,1,1)]
Q = ["0 3 2 1", "4 5 6 7", "0 1 5 4", "2 3 7 6", "1 2 6 5", "0 4 7 3"]
if len(sys.argv) > 3: Q[5] = sys.argv[3]
if len(sys.argv) > 4: Q = [" ".join(reversed(q.split())) for q in Q]
with open(path, "w") as f:
    f.write("OFF\n8 6 0\n")
    for v in V: f.write("%r %r %r\n" % tuple(c * scale for c in v))
    for q in Q: f.write("4 %s\n" % q)
PY
}

off "$T/cube.off" 1
off "$T/far_index.off" 1 "0 4 7 8"
off "$T/negative_index.off" 1 "0 4 7 -1"
off "$T/huge.off" 1e30
off "$T/inside_out.off" 1 "0 4 7 3" flip

# ---- item 4: silent wrong input -----------------------------------------------------------------
for cmd in "polygrid polycube --cube-size 0.25" "render --out $O/r.png" \
           "solid surface --cands $T/none.cands --out $O/s.ply"; do
  # shellcheck disable=SC2086 # the command's words
  expect_clean 2 "face 5 uses vertex index 8, outside 0..7" "$O" "OFF index past the end: $cmd" \
    -- "$COH" $cmd --mesh "$T/far_index.off"
  # shellcheck disable=SC2086
  expect_clean 2 "vertex index -1" "$O" "negative OFF index: $cmd" \
    -- "$COH" $cmd --mesh "$T/negative_index.off"
done
expect 0 "the good cube reads" -- "$COH" polygrid polycube --mesh "$T/cube.off" --cube-size 0.25

# Binary PLY (found by fuzz/fuzz_mesh: Assimp's reader crashed on both): a face index past the
# vertices, and data that do not start right after end_header's line end.
python3 - "$T" <<'PY'
import struct, sys
hdr = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
       b"property float y\nproperty float z\nelement face 1\n"
       b"property list uchar int vertex_indices\nend_header")
v = struct.pack('<9f', 0, 0, 0, 1, 0, 0, 0, 1, 0)
open(sys.argv[1] + '/far_index.ply', 'wb').write(hdr + b"\n" + v + struct.pack('<B3i', 3, 0, 1, 7))
open(sys.argv[1] + '/no_line_end.ply', 'wb').write(hdr + b"?" + v + struct.pack('<B3i', 3, 0, 1, 2))
hdr2 = hdr.replace(b"element face 1", b"element face 2")
open(sys.argv[1] + '/empty_face.ply', 'wb').write(hdr2 + b"\n" + v + struct.pack('<B3iB', 3, 0, 1, 2, 0))
ascii_hdr = hdr2.replace(b"binary_little_endian", b"ascii")
open(sys.argv[1] + '/empty_face_ascii.ply', 'wb').write(ascii_hdr + b"\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0\n")
wide = hdr.replace(b"list uchar int", b"list double int")
open(sys.argv[1] + '/wide_count.ply', 'wb').write(wide + b"\n" + v + struct.pack('<d3i', 3, 0, 1, 2))
open(sys.argv[1] + '/comment_end.ply', 'wb').write(
    b"ply\nformat binary_little_endian 1.0\ncomment written by end_header\n" + v)
PY
# NUL bytes inside a PLY header (fuzz_mesh): Assimp parses it otherwise and makes a face
# without indices, on which its triangulation aborted the process.
base64 -d >"$T/nul_header.ply" <<'B64'
cGx5CmZvcm1hdCBiaW5hcnlfbGl0dGxlX2VuZGlhbiAxLjAKY29tbWVudCB3cml0dGVuIGJ5IENvaGVyZW5jZQplbGVt
ZW50IHZlcnRleCA0CnByb3BlcnR5IGZsb2F0IHgKcHJvcGVydHkgZmxvYXQgeQoAAAAAAAAAAAAAAAAAAAAAAAAAAAAA
AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAABwcm9wZXJ0eSBmbG9hdCB6CmVsZW1lbnQg
ZmFjZSA0CnByb3BlcnR5IGxpc3QgdWNoYXIgaW50IHZlcnRleF9pbmRpY2VzCmVuZF9oZWFkZXIKAAAAAAAAAAAAAAAA
AAAAAAAAgD8AAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AwAAAAABAAAAAgAAAAMAAAAAAgAAAAMAAAADAAAAAAMA
AAABAAAAAgIAAAABAAAAAwAAAA==
B64
expect_clean 2 "has no vertex indices" "$O" "PLY whose header holds NUL bytes" \
  -- "$COH" render --mesh "$T/nul_header.ply" --out "$O/r.png"
printf 'ply\377\377\nformat ascii 1.0\nend_header\n' >"$T/bad_magic.ply" # Assimp looped forever
expect_clean 2 "first line must be 'ply'" "$O" "PLY with garbage after its magic" \
  -- "$COH" render --mesh "$T/bad_magic.ply" --out "$O/r.png"
printf 'pLy\nformat binary_little_endian 1.0\nelement vertex 8\nend_he\n' >"$T/mixed_case.ply"
expect_clean 2 "no PLY end_header" "$O" "PLY with its magic in mixed case (Assimp read it: SEGV)" \
  -- "$COH" render --mesh "$T/mixed_case.ply" --out "$O/r.png"
printf 'ply\nformat ascii 1.0\nelement vertex 0\nproperty list\nend_header\n' >"$T/bare_list.ply"
expect_clean 2 "a property of unknown type" "$O" "PLY 'property list' without its types" \
  -- "$COH" render --mesh "$T/bare_list.ply" --out "$O/r.png"
# An 8-byte list count type (fuzz_mesh: the pre-parser read it into a 4-byte buffer).
expect_clean 2 "binary PLY data ends" "$O" "binary PLY with a double list count" \
  -- "$COH" render --mesh "$T/wide_count.ply" --out "$O/r.png"
expect_clean 2 "no PLY end_header" "$O" "PLY whose end_header is inside a comment" \
  -- "$COH" render --mesh "$T/comment_end.ply" --out "$O/r.png"
# A face without vertices made Assimp's triangulation assert and abort the process.
expect_clean 2 "face 1 has no vertices" "$O" "binary PLY face without vertices" \
  -- "$COH" render --mesh "$T/empty_face.ply" --out "$O/r.png"
expect_clean 2 "face 1 has 0 vertices" "$O" "ASCII PLY face without vertices" \
  -- "$COH" render --mesh "$T/empty_face_ascii.ply" --out "$O/r.png"
expect_clean 2 "face 0 uses vertex index 7 of 3 vertices" "$O" "binary PLY index past the end" \
  -- "$COH" render --mesh "$T/far_index.ply" --out "$O/r.png"
expect_clean 2 "end_header not followed by a line end" "$O" "binary PLY without end_header's line end" \
  -- "$COH" render --mesh "$T/no_line_end.ply" --out "$O/r.png"

# A JPEG cut at 60%: libjpeg would fill the missing rows with grey.
npy "$T/img.npy" "(64, 48, 3)" f "[((i // 3) % 48) / 47.0 if i % 3 == 0 else 0.5 for i in range(64 * 48 * 3)]"
expect 0 "a JPEG to cut" -- "$COH" convert "$T/img.npy" "$T/img.jpg"
head -c $(($(stat -c %s "$T/img.jpg") * 6 / 10)) "$T/img.jpg" >"$T/cut.jpg"
expect_clean 2 "truncated JPEG" "$O" "truncated JPEG" -- "$COH" convert "$T/cut.jpg" "$O/c.npy"
expect 0 "the whole JPEG reads" -- "$COH" convert "$T/img.jpg" "$T/whole.npy"
# A damaged file (found by fuzz/fuzz_image) that OpenImageIO's camera-RAW reader took for an 8 GB
# image: only PNG, JPEG and TIFF are read through OpenImageIO.
base64 -d >"$T/raw.png" <<'B64'
cWt0awAQSkZJRgABAQAAAQABAAD/4QBYRXhpZgAASUkqAAgAAAABAGmHBAABAP//////////////////////////////
/////////////////////////////////////////11dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1d
XV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1dXV1d////
//////////////////////////////////////////////////////////////////////////////8AABoAAAAAAAAA
BAAAkAcABAAAADAyMzEBkQcABAAAAAECAwAAoAcABAAAADAxMDABoAMAAQAAAAEAAAAAAAAA/9sAQwD/////////////
////////Qf/////////////////////////////////////////////////hWFlaY2RlZmdoaWpz////////////////
/////////////////////////////////////////////////////////wEBAQICAgICAgICAgMDBAMDAwMDAgIDBAMD
hIWGh4iJipKTlJWWl5iZmjU1NaKjpKWmp6ipqrKztLW2t7i5usLDxMXGx8jJytLT1NXW19jZ2uFYWVpjZGVmZ2hpanN0
dXZ3eHl6goOExcbHyMnK0tPU1dbX2Nna4uPk5ebn6Onq8vP09fb3+Pn6/9oADAMBAAIRAxEAPwD9PPDnidvhLp/wx1Lw
dDe6VY/An9s34q/se/Dvw5a6xKdEsvCFuMYpf//Z
B64
expect_clean 2 "reads it as 'raw'" "$O" "a RAW camera file named .png" -- "$COH" convert "$T/raw.png" \
  "$O/raw.npy"

# Hexadecimal (and inf, nan) are not numbers a user typed.
expect_clean 2 "--size" "$O" "render --size 0x40x32" -- "$COH" render --mesh "$T/cube.off" \
  --size 0x40x32 --out "$O/r.png"
expect_clean 2 "--lights" "$O" "inverse --lights 0x2" -- "$COH" inverse --synthetic 8x8x4 \
  --lights 0x2 --out-kappa "$O/k.npy"
expect_clean 2 "--exposure" "$O" "convert --exposure 0x10" -- "$COH" convert "$T/img.npy" \
  "$O/e.exr" --exposure 0x10
expect_clean 2 "--exposure" "$O" "convert --exposure inf" -- "$COH" convert "$T/img.npy" \
  "$O/e.exr" --exposure inf
expect_clean 2 "--res" "$O" "polygrid build --res 0x8" -- "$COH" polygrid build \
  --mesh "$T/cube.off" --cube-size 0.5 --res 0x8 --out "$O/p.pg"
expect_clean 2 "--res" "$O" "polygrid build --res ' 8'" -- "$COH" polygrid build \
  --mesh "$T/cube.off" --cube-size 0.5 --res " 8" --out "$O/p.pg"
expect_clean 2 "--sigma-a '0x1'" "$O" "diffuse --sigma-a 0x1" -- "$COH" diffuse --grid 8,8,8 \
  --sigma-a 0x1 --sigma-s 1 --out-phi "$O/f.npy"
# A grid too large for the machine: refused before anything is allocated, naming both sizes.
expect_clean 2 "GB of host memory for its fields" "$O" "diffuse --grid past the host memory" -- \
  "$COH" diffuse --grid 100000,100000,1000 --sigma-a 0.1 --sigma-s 1 --out-phi "$O/f.npy"
expect_clean 2 "--size" "$O" "polygrid solve --size 0x40x32" -- "$COH" polygrid solve \
  --mesh "$T/cube.off" --cube-size 0.5 --light dir:0,0,-1 --size 0x40x32 --out-image "$O/i.png"

# Sampled Nystrom rows and columns that are all zero: no light to reconstruct from.
npy "$T/zero_cols.npy" "(16, 4)" f "[0.0] * 64"
npy "$T/zero_rows.npy" "(4, 16)" f "[0.0] * 64"
npy "$T/some_cols.npy" "(16, 4)" f "[1.0 + (i % 5) for i in range(64)]"
npy "$T/ci.npy" "(4,)" i "[0, 5, 10, 15]"
npy "$T/far_ci.npy" "(4,)" f "[0, 5, 10, 1e30]"
npy "$T/nan_ci.npy" "(4,)" f "[0, 5, float('nan'), 15]"
expect_clean 2 "all 64 entries are 0" "$O" "nystrom all-zero rows" -- "$COH" nystrom reconstruct \
  --columns "$T/some_cols.npy" --col-index "$T/ci.npy" --rows "$T/zero_rows.npy" \
  --row-index "$T/ci.npy" --out "$O/T.npy"
expect_clean 2 "all 64 entries are 0" "$O" "nystrom all-zero columns" -- "$COH" nystrom reconstruct \
  --columns "$T/zero_cols.npy" --col-index "$T/ci.npy" --reciprocal --out "$O/T.npy"
expect_clean 2 "--gamma '0x1'" "$O" "nystrom --gamma 0x1" -- "$COH" nystrom reconstruct \
  --columns "$T/some_cols.npy" --col-index "$T/ci.npy" --reciprocal --gamma 0x1 --out "$O/T.npy"
expect_clean 2 "element (3,) is 1.0000000150474662e+30: outside the int32 range" "$O" "nystrom index 1e30" -- "$COH" nystrom \
  reconstruct --columns "$T/some_cols.npy" --col-index "$T/far_ci.npy" --reciprocal --out "$O/T.npy"
expect_clean 2 "element (2,) is nan: not an integer" "$O" "nystrom index NaN" -- "$COH" nystrom \
  reconstruct --columns "$T/some_cols.npy" --col-index "$T/nan_ci.npy" --reciprocal --out "$O/T.npy"

# polygrid solve: every --kappa/--mu voxel counts, not only those the nodes interpolate.
expect 0 "a polygrid to solve" -- "$COH" polygrid build --mesh "$T/cube.off" --cube-size 0.5 \
  --res 4 --out "$T/cube.pg"
npy "$T/kappa.npy" "(4, 4, 4)" f "[0.3] * 64"
npy "$T/mu_negative.npy" "(4, 4, 4)" f "[0.1] * 21 + [-0.5] + [0.1] * 42"
npy "$T/kappa_nan.npy" "(4, 4, 4)" f "[0.3] * 63 + [float('nan')]"
SOLVE=("$COH" polygrid solve --polygrid "$T/cube.pg" --light dir:0,0,-1)
expect_clean 2 "--mu '$T/mu_negative.npy': voxel [1, 1, 1] (z, y, x; flat index 21) is -0.5" "$O" \
  "negative mu voxel" -- "${SOLVE[@]}" --kappa "$T/kappa.npy" --mu "$T/mu_negative.npy" \
  --out-image "$O/i.png"
expect_clean 2 "voxel [3, 3, 3] (z, y, x; flat index 63) is nan" "$O" "NaN kappa voxel" \
  -- "${SOLVE[@]}" --kappa "$T/kappa_nan.npy" --mu "$T/kappa.npy" --out-image "$O/i.png"

# ---- item 5: bad input, not a failure ----------------------------------------------------------
expect_clean 2 "more than 2^26" "$O" "polycube --cube-size 1e-300" -- "$COH" polygrid polycube \
  --mesh "$T/cube.off" --cube-size 1e-300 --out-ply "$O/p.ply"
expect_clean 2 "more than 2^26" "$O" "mesh coordinates near 1e30" -- "$COH" polygrid build \
  --mesh "$T/huge.off" --cube-size 1 --out "$O/p.pg"
expect_clean 2 "--voxel" "$O" "solid chain --voxel 1e30" -- "$COH" solid chain --voxel 1e30,0,0
expect_clean 2 "--voxel" "$O" "solid chain --voxel 0.5" -- "$COH" solid chain --voxel 0.5,0,0
expect_clean 2 "cl:99' does not exist" "$O" "a device the machine lacks" -- "$COH" polygrid solve \
  --polygrid "$T/cube.pg" --light dir:0,0,-1 --device cl:99 --out-image "$O/i.png"

# A .pg whose header claims 2^31 - 1 cubes: refused against the file size, before allocating.
python3 - "$T/cube.pg" "$T/huge_count.pg" <<'PY'
import struct, sys
data = bytearray(open(sys.argv[1], 'rb').read())
data[12:16] = struct.pack('<i', 2**31 - 1)  # magic (8), R (4), then the cube count
open(sys.argv[2], 'wb').write(data)
PY
expect_clean 2 "the header's counts need" "$O" ".pg header with a huge cube count" \
  -- "$COH" polygrid solve --polygrid "$T/huge_count.pg" --light dir:0,0,-1 --out-image "$O/i.png"

# A NaN warm start is named, not reported as a diverged solve.
expect 0 "a solution to warm from" -- "${SOLVE[@]}" --save-solution "$T/sol.npy"
python3 - "$T/sol.npy" "$T/nan_warm.npy" <<'PY'
import struct, sys
data = bytearray(open(sys.argv[1], 'rb').read())
start = 10 + struct.unpack('<H', data[8:10])[0]
data[start + 4 * 7:start + 4 * 8] = struct.pack('<f', float('nan'))
open(sys.argv[2], 'wb').write(data)
PY
expect_clean 2 "value 7 (node 7) is nan" "$O" "NaN warm start" -- "${SOLVE[@]}" \
  --warm "$T/nan_warm.npy" --out-image "$O/i.png"

# ---- item 9: smaller ---------------------------------------------------------------------------
expect_clean 2 "the mesh is inside out" "$O" "inside-out mesh" -- "$COH" polygrid build \
  --mesh "$T/inside_out.off" --cube-size 0.25 --out "$O/p.pg"
expect_clean 2 "--depths" "$O" "--depths -1" -- "${SOLVE[@]}" --scheme adaptive --depths -1 \
  --out-image "$O/i.png"
cp "$T/cube.off" "$O/self.off"
expect_clean 2 "is the input --mesh" "$O" "build --out equal to --mesh" -- "$COH" polygrid build \
  --mesh "$O/self.off" --cube-size 0.5 --out "$O/self.off"
cmp -s "$T/cube.off" "$O/self.off" && ok || bad "build --out = --mesh changed the mesh"
rm "$O/self.off"
expect_clean 2 "--exposure 1e+06: 2^1e+06 is not a usable scale" "$O" "convert --exposure 1e6" -- "$COH" convert "$T/img.npy" \
  "$O/e.exr" --exposure 1e6
expect_clean 2 "half EXR" "$O" "convert --exposure 20 to half" -- "$COH" convert "$T/img.npy" \
  "$O/e.exr" --exposure 20
expect 0 "convert --exposure 20 --float" -- "$COH" convert "$T/img.npy" "$T/e.exr" --exposure 20 \
  --float
npy "$T/nan.npy" "(4, 4)" f "[0.5] * 6 + [float('nan')] + [0.5] * 9"
expect_clean 2 "pixel (2, 1) channel 0 is nan" "$O" "NaN to PNG" -- "$COH" convert "$T/nan.npy" \
  "$O/n.png"
printf '0 0 0\n0 0 0\n' >"$T/twice.txt"
expect_clean 2 "cube (0, 0, 0) is listed twice" "$O" "cube listed twice" -- "$COH" polygrid build \
  --cubes "$T/twice.txt" --cube-size 1 --out "$O/p.pg"
[ "$(grep -o "twice.txt" "$T/err" | wc -l)" -eq 1 ] && ok || bad "the cube list is named twice: $(cat "$T/err")"
printf '0 0 99999999999\n' >"$T/wide.txt"
expect_clean 2 "line 1: expected three integers i j k in 0..4095" "$O" "cube coordinate past int" \
  -- "$COH" polygrid build --cubes "$T/wide.txt" --cube-size 1 --out "$O/p.pg"
expect_clean 2 "unknown command 'foo'" "$O" "polygrid foo" -- "$COH" polygrid foo
expect 0 "--out-measurements DIR is created" -- "$COH" inverse --synthetic 8x8x4 --lights 2 \
  --max-iter 0 --homogeneous-iter 1 --quiet --out-measurements "$T/meas_new"
[ -s "$T/meas_new/manifest.json" ] && ok || bad "--out-measurements did not create its folder"
expect 0 "coh --help" -- "$COH" --help
grep -q "^  3  the device, the runtime or the system" "$T/out" && ok || bad "coh --help has no exit-code table"

echo "corpus inputs: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
