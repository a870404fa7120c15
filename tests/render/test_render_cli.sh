#!/usr/bin/env bash
# coh render end to end: a coloured PLY quad (colours read through the mesh reader) rendered with
# an orthographic camera that maps it onto the image shows the linear colour ramp at the pixel
# centres (EXR, read back through coh convert); the background fills the rest; exposure halves all;
# PNG is written; bad options, a bad camera and a missing mesh are exit 2 with a message and leave
# no output.
# usage: test_render_cli.sh COH
set -u
COH=$1
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect
expect_msg() { grep -q -- "$1" "$T/err" && ok || bad "message lacks '$1': $(head -c 300 "$T/err")"; }

# A 2x2 quad in z = 0 facing +z; red runs 0..255 from x = -1 to 1, green 255..0 with y, blue 128.
cat >"$T/quad.ply" <<'EOF'
ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
element face 2
property list uchar int vertex_indices
end_header
-1 -1 0 0 255 128
1 -1 0 255 255 128
1 1 0 255 0 128
-1 1 0 0 0 128
3 0 1 2
3 0 2 3
EOF

# Reads an EXR through coh convert (to .npy) and checks pixels against the ramp.
# check_ramp EXR SCALE BACKGROUND_CHECK(0/1)
check_ramp() {
  "$COH" convert "$1" "$T/img.npy" >/dev/null 2>"$T/conv_err" || { bad "convert: $(cat "$T/conv_err")"; return; }
  python3 - "$T/img.npy" "$2" "$3" <<'PY' && ok || bad "ramp in $1 is wrong"
import array, ast, struct, sys
raw = open(sys.argv[1], "rb").read()
assert raw[:6] == b"\x93NUMPY"
hlen = struct.unpack("<H", raw[8:10])[0]
hdr = ast.literal_eval(raw[10:10 + hlen].decode())
assert hdr["descr"] == "<f4", hdr
h, w, c = hdr["shape"]
px = array.array("f", raw[10 + hlen:])
scale, ring = float(sys.argv[2]), sys.argv[3] == "1"
worst = 0.0
for j in range(h):
    for i in range(w):
        p = px[(j * w + i) * c:(j * w + i) * c + 3]
        if ring:  # quad covers the middle half of a 64x64 image with view height 4
            if not (16 <= i < 48 and 16 <= j < 48):
                assert abs(p[0] - 0.25) < 1e-3 and abs(p[1] - 0.5) < 1e-3 and abs(p[2] - 1) < 1e-3, (i, j, p)
                continue
            x = ((i + 0.5) - 32) / 16.0
            y = (32 - (j + 0.5)) / 16.0
        else:
            x = (i + 0.5) / 32.0 - 1
            y = 1 - (j + 0.5) / 32.0
        want = ((x + 1) / 2, (1 - y) / 2, 128 / 255)
        for k in range(3):
            worst = max(worst, abs(p[k] - scale * want[k]))
assert worst < 2e-3, worst  # EXR half precision
PY
}

expect 0 "exr" -- "$COH" render --mesh "$T/quad.ply" --camera eye:0,0,5,at:0,0,0,ortho:2 \
  --size 64x64 --out "$T/quad.exr"
check_ramp "$T/quad.exr" 1 0
# Exposure -1 halves everything, the background included.
expect 0 "background, exposure" -- "$COH" render --mesh "$T/quad.ply" \
  --camera eye:0,0,5,at:0,0,0,ortho:4 --size 64x64 --out "$T/bg.exr" --background 0.5,1,2 \
  --exposure -1
check_ramp "$T/bg.exr" 0.5 1
expect 0 "png, auto camera" -- "$COH" render --mesh "$T/quad.ply" --camera auto:0.2,0.3,1 \
  --size 80x60 --out "$T/quad.png"
head -c 8 "$T/quad.png" | od -An -c | grep -q "P   N   G" && ok || bad "not a PNG"
grep -q "perspective camera" "$T/out" && ok || bad "no summary line: $(cat "$T/out")"
expect 0 "seen from behind: culled, background only" -- "$COH" render --mesh "$T/quad.ply" \
  --camera eye:0,0,-5,at:0,0,0,ortho:2 --size 8x8 --out "$T/behind.exr" --background 0.5
expect 0 "two-sided" -- "$COH" render --mesh "$T/quad.ply" --camera eye:0,0,-5,at:0,0,0,ortho:2 \
  --size 8x8 --out "$T/two.exr" --two-sided
"$COH" convert "$T/behind.exr" "$T/behind.npy" >/dev/null 2>&1 &&
  "$COH" convert "$T/two.exr" "$T/two.npy" >/dev/null 2>&1 &&
  python3 - "$T/behind.npy" "$T/two.npy" <<'PY' && ok || bad "back faces: culled or two-sided wrong"
import array, struct, sys
def read(p):
    raw = open(p, "rb").read()
    hlen = struct.unpack("<H", raw[8:10])[0]
    return array.array("f", raw[10 + hlen:])
b, t = read(sys.argv[1]), read(sys.argv[2])
assert all(abs(v - 0.5) < 1e-3 for v in b), "culled view is not all background"
assert max(t) > 0.9 and abs(t[2] - 128 / 255) < 2e-3, "two-sided view lacks the quad"
PY

# bad input: exit 2, a message, no output
expect 2 "missing mesh" -- "$COH" render --mesh "$T/none.ply" --out "$T/never.png"
expect 2 "bad camera" -- "$COH" render --mesh "$T/quad.ply" --camera eye:0,0,5,at:0,0,0,fov:400 \
  --out "$T/never.png"
expect_msg "'fov:'"
expect 2 "camera part" -- "$COH" render --mesh "$T/quad.ply" --camera eye:0,0,at:0,0,0 \
  --out "$T/never.png"
expect_msg "'eye' needs 3"
expect 2 "bad size" -- "$COH" render --mesh "$T/quad.ply" --size 0x5 --out "$T/never.png"
expect_msg "--size"
expect 2 "unknown image type" -- "$COH" render --mesh "$T/quad.ply" --out "$T/never.bmp"
expect_msg ".png or .exr"
expect 2 "bad background" -- "$COH" render --mesh "$T/quad.ply" --background 1,2 --out "$T/never.png"
expect 2 "no output" -- "$COH" render --mesh "$T/quad.ply"
[ ! -e "$T/never.png" ] && [ ! -e "$T/never.bmp" ] && ok || bad "a failed run left an output"
ls "$T" | grep -q '\.tmp' && bad "temporaries left: $(ls "$T")" || ok

echo "test_render_cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
