#!/usr/bin/env bash
# Every command under a 600 MB address-space limit (issue 25's check): each small job either works
# or exits 3 with a message, and a failed one leaves no output or temporary behind. Not under
# AddressSanitizer, which reserves terabytes of shadow address space.
# usage: test_corpus_limits.sh COH DATA
set -u
COH=$1
DATA=$2
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad
if ldd "$COH" 2>/dev/null | grep -q libasan; then
  echo "0 passed, 0 failed, 1 skipped (ASan build: ulimit -v cannot apply)"
  exit 0
fi
LIMIT_KB=${COH_TEST_LIMIT_KB:-600000}
I=$T/in   # inputs made without a limit
O=$T/out_dir
mkdir -p "$I" "$O"
worked=0 refused=0

# limited DESCRIPTION -- command...: exit 0, or exit 3 with a message and $O as it was.
limited() {
  local what=$1; shift 2
  local before after code=0
  before=$(cd "$O" && find . -mindepth 1 | LC_ALL=C sort)
  (ulimit -v "$LIMIT_KB" && exec "$@") >"$T/out" 2>"$T/err" || code=$?
  after=$(cd "$O" && find . -mindepth 1 | LC_ALL=C sort)
  if [ "$code" -eq 0 ]; then
    ok
    worked=$((worked + 1))
  elif [ "$code" -eq 3 ] && [ -s "$T/err" ] && [ "$before" = "$after" ]; then
    ok
    refused=$((refused + 1))
    echo "  $what: exit 3: $(head -c 200 "$T/err")" >&2
  else
    bad "$what under ulimit -v $LIMIT_KB: exit $code; stderr: $(head -c 400 "$T/err");" \
      "new in the output folder: $(comm -13 <(echo "$before") <(echo "$after") | tr '\n' ' ')"
  fi
}

# Inputs, made without a limit.
printf 'OFF\n8 6 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n' >"$I/cube.off"
"$COH" solid precompute --exemplar "$DATA/images/grey_32.png" --levels 2 --out "$I/g.cands" \
  >/dev/null 2>&1 || bad "could not pre-compute $I/g.cands"
"$COH" polygrid build --mesh "$I/cube.off" --cube-size 0.5 --res 4 --out "$I/cube.pg" \
  >/dev/null 2>&1 || bad "could not build $I/cube.pg"
SPEC="dipole:pixels=16x16,lights=8x8,sigma_a=0.1,sigma_s=1,spacing=0.07"
"$COH" nystrom sample --synthetic "$SPEC" --columns 12 --truth --out-dir "$I/s" >/dev/null 2>&1 ||
  bad "could not sample $I/s"
IN=(--columns "$I/s/columns.npy" --col-index "$I/s/col_index.npy" --rows "$I/s/rows.npy"
    --row-index "$I/s/row_index.npy")
"$COH" diffuse --grid 8,8,4 --sigma-a 0.05 --sigma-s 1 --out-radiance "$I/rad.npy" >/dev/null \
  2>&1 || bad "could not make $I/rad.npy"

limited "coh --help" -- "$COH" --help
limited "coh info" -- "$COH" info
for dev in cpu-ref cl:0; do
  limited "selftest on $dev" -- "$COH" selftest --device "$dev"
  limited "diffuse on $dev" -- "$COH" diffuse --grid 16,16,8 --sigma-a 0.05 --sigma-s 1 \
    --device "$dev" --out-phi "$O/phi_$dev.npy" --out-radiance "$O/rad_$dev.exr"
  limited "nystrom reconstruct on $dev" -- "$COH" nystrom reconstruct "${IN[@]}" --device "$dev" \
    --out "$O/T_$dev.npy"
done
limited "convert npy to EXR" -- "$COH" convert "$I/rad.npy" "$O/rad.exr"
limited "convert npy to PNG" -- "$COH" convert "$I/rad.npy" "$O/rad.png"
limited "inverse" -- "$COH" inverse --synthetic 8x8x4 --lights 2 --max-iter 2 --homogeneous-iter 1 \
  --quiet --out-kappa "$O/kappa.npy"
limited "nystrom sample" -- "$COH" nystrom sample --synthetic "$SPEC" --columns 12 --out-dir "$O/s"
limited "nystrom estimate" -- "$COH" nystrom estimate "${IN[@]}"
limited "nystrom adaptive" -- "$COH" nystrom adaptive --synthetic "$SPEC" --out-dir "$O/ad"
limited "solid precompute" -- "$COH" solid precompute --exemplar "$DATA/images/grey_32.png" \
  --levels 2 --out "$O/g.cands"
limited "solid volume" -- "$COH" solid volume --cands "$I/g.cands" --size 16 --out "$O/v.npy"
limited "solid cut" -- "$COH" solid cut --cands "$I/g.cands" --plane 6,12,14.5,0,0,1 --res 16 \
  --out "$O/cut.png"
limited "solid surface" -- "$COH" solid surface --cands "$I/g.cands" --mesh "$I/cube.off" \
  --scale 8 --out "$O/cube.ply"
limited "polygrid polycube" -- "$COH" polygrid polycube --mesh "$I/cube.off" --cube-size 0.5
limited "polygrid build" -- "$COH" polygrid build --mesh "$I/cube.off" --cube-size 0.5 --res 4 \
  --out "$O/cube.pg"
limited "polygrid solve" -- "$COH" polygrid solve --polygrid "$I/cube.pg" --light dir:0,0,-1 \
  --out-image "$O/pg.png"
limited "render" -- "$COH" render --mesh "$I/cube.off" --out "$O/r.png"

echo "  under ulimit -v $LIMIT_KB: $worked jobs worked, $refused exited 3 with a message" >&2
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
