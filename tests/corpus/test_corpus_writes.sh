#!/usr/bin/env bash
# Bad-input corpus, writes (issue 25 items 1, 2, 3, 6): every image writer on a full disk, the
# multi-file outputs, temporaries under SIGINT/SIGTERM/SIGHUP, image support that cannot be loaded,
# and commands under a tight address-space limit. Each failure: its exit code, a message, and no
# output or temporary left behind.
# usage: test_corpus_writes.sh COH DATA_DIR
set -u
COH=$1
DATA=$2
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect, expect_clean
export COH_DEVICE=cpu-ref
# numpy for the inputs: /usr/bin/python3 has it where a python3 earlier on PATH may not.
PY=python3
/usr/bin/python3 -c 'import numpy' 2>/dev/null && PY=/usr/bin/python3
asan=0
{ [ -n "${ASAN_OPTIONS:-}" ] || ldd "$COH" 2>/dev/null | grep -q libasan; } && asan=1

# Inputs: images of random pixels (they do not compress, so sizes are predictable).
"$PY" - "$T" <<'PY' || { echo "cannot generate the inputs (numpy)"; exit 1; }
import numpy as np, sys
d = sys.argv[1]
g = np.random.default_rng(25)
np.save(d + '/big.npy', g.random((300, 300, 3)).astype(np.float32))    # ~270 KB as PNG
np.save(d + '/small.npy', g.random((100, 100, 3)).astype(np.float32))  # ~30 KB as PNG
np.save(d + '/wide.npy', np.full((1, 65501), 0.5, np.float32))         # beyond JPEG's sides
PY

# ---- image support is a module loaded on first use -------------------------------------------
mkdir -p "$T/o"
expect_clean 2 "COH_OIIO_MODULE" "$T/o" "convert with the image module missing" -- \
  env COH_OIIO_MODULE=/nonexistent/libcoh_oiio.so "$COH" convert "$T/small.npy" "$T/o/x.png"
expect 0 "npy and EXR need no image module" -- \
  env COH_OIIO_MODULE=/nonexistent/libcoh_oiio.so "$COH" convert "$T/small.npy" "$T/o/x.exr"
rm -f "$T/o/x.exr"
expect_clean 2 "JPEG's limit" "$T/o" "a JPEG wider than libjpeg allows (it would exit())" -- \
  "$COH" convert "$T/wide.npy" "$T/o/wide.jpg"
# Round trips through every writer: what is written reads back.
for e in png jpg tif exr npy; do
  expect 0 "convert to $e" -- "$COH" convert "$T/small.npy" "$T/o/r.$e"
  expect 0 "read back $e" -- "$COH" convert "$T/o/r.$e" "$T/o/back_$e.npy"
done

expect 0 "precompute" -- "$COH" solid precompute --exemplar "$DATA/exemplars/gravel_64.png" \
  --out "$T/g.cands"

# ---- full disk: a 64 KiB tmpfs ---------------------------------------------------------------
D=$T/disk
mkdir -p "$D"
if mount -t tmpfs -o size=64k tmpfs "$D" 2>/dev/null; then
  trap 'umount "$D" 2>/dev/null; rm -rf "$T"' EXIT
  # fill KIB: leave the disk with a KIB-KiB file, so writes fail early (0) or late (near full).
  # (64: no block left at all.)
  fill() { rm -rf "${D:?}"/* "$D"/.[!.]*; [ "$1" -gt 0 ] && dd if=/dev/zero of="$D/fill" bs=1k count="$1" 2>/dev/null; true; }
  for kib in 0 40 60; do
    for e in png jpg tif exr npy; do
      fill $kib
      expect_clean 2 "No space left on device" "$D" "convert to a full disk ($e, $kib KiB used)" -- \
        "$COH" convert "$T/big.npy" "$D/out.$e"
    done
  done
  fill 64 # the writers that go through coh_image_write, each one command
  expect_clean 2 "No space left on device" "$D" "diffuse --out-radiance x.png on a full disk" -- \
    "$COH" diffuse --grid 48,48,4 --sigma-a 0.05 --sigma-s 1 --out-radiance "$D/x.png"
  expect_clean 2 "No space left on device" "$D" "solid cut on a full disk" -- \
    "$COH" solid cut --cands "$T/g.cands" --seed 4 --plane 6,12,14.5,0,0,1 --res 96 \
    --out "$D/cut.png"
  # Multi-file outputs: all or nothing (no partial set, no staging folder).
  fill 30
  expect_clean 2 "No space left on device" "$D" "solid volume --slices on a full disk" -- \
    "$COH" solid volume --cands "$T/g.cands" --size 20,18,16 --seed 4 --out "$D/v.npy" \
    --slices "$D/sl"
  mkdir -p "$D/sl2" && echo keep >"$D/sl2/keep.txt"
  expect_clean 2 "No space left on device" "$D" "solid volume --slices into an existing folder" -- \
    "$COH" solid volume --cands "$T/g.cands" --size 20,18,16 --seed 4 --out "$T/o/v.npy" \
    --slices "$D/sl2"
  [ ! -e "$T/o/v.npy" ] && ok || bad "the volume stayed although its slices failed"
  fill 40
  expect_clean 2 "No space left on device" "$D" "inverse --out-measurements on a full disk" -- \
    "$COH" inverse --synthetic 14x12x5 --spacing 0.4 --lights 2 --homogeneous-iter 6 --quiet \
    --max-iter 0 --out-measurements "$D/meas"
  expect_clean 2 "No space left on device" "$D" "nystrom sample --out-dir on a full disk" -- \
    "$COH" nystrom sample --synthetic "dipole:pixels=48x48,lights=24x24" --columns 40 --truth \
    --out-dir "$D/s"
  fill 0
  expect 0 "solid volume --slices with room" -- "$COH" solid volume --cands "$T/g.cands" \
    --size 8,8,4 --seed 4 --out "$T/o/v8.npy" --slices "$D/sl"
  [ "$(find "$D/sl" -name '*.png' | wc -l)" -eq 6 ] && ok || bad "slices: $(ls -A "$D/sl")"
  [ -z "$(find "$D" -name '.*' ! -name . | head -1)" ] && ok || bad "a temporary stayed: $(ls -A "$D")"
  umount "$D" && trap 'rm -rf "$T"' EXIT
else
  echo "  full-disk cases skipped: cannot mount a tmpfs here (needs root)"
fi

# ---- signals during a streamed write ---------------------------------------------------------
# A 64 MiB matrix written in 9 MiB row blocks: long enough to be caught writing. Job control (set
# -m) so that the background command gets SIGINT's default action, not the ignored one.
expect 0 "samples for the signal runs" -- "$COH" nystrom sample \
  --synthetic "dipole:pixels=128x128,lights=64x32,sigma_a=0.1,sigma_s=1,spacing=0.02" \
  --columns 40 --out-dir "$T/big"
mkdir -p "$T/sig"
set -m
for sig in INT TERM HUP; do
  "$COH" nystrom reconstruct --columns "$T/big/columns.npy" --col-index "$T/big/col_index.npy" \
    --rows "$T/big/rows.npy" --row-index "$T/big/row_index.npy" --mem-limit 9 \
    --out "$T/sig/T.npy" >/dev/null 2>&1 &
  pid=$!
  for _ in $(seq 300); do # until the temporary exists (30 s at most)
    ls -A "$T/sig" | grep -q '^\.T\..*\.npy$' && break
    sleep 0.1
  done
  kill -s "$sig" "$pid" 2>/dev/null
  wait "$pid"
  got=$?
  want=$((128 + $(kill -l "$sig")))
  left=$(ls -A "$T/sig")
  if [ -n "$left" ] && [ "$got" -eq 0 ]; then
    rm -f "$T/sig/T.npy" # it finished before the signal came: not a finding
    echo "  SIG$sig came after the write finished; not checked"
  elif [ "$got" -ne "$want" ]; then
    bad "SIG$sig during reconstruct: exit $got, wanted $want"
  elif [ -n "$left" ]; then
    bad "SIG$sig during reconstruct left: $left"
  else
    ok
  fi
done
set +m

# ---- tight address-space limit: works, or exit 3 with a message ------------------------------
# (Not under AddressSanitizer, which reserves terabytes of shadow address space.)
if [ "$asan" -eq 1 ]; then
  echo "  ulimit -v cases skipped under ASan"
else
  limited() { (ulimit -v 600000 && exec "$@"); }
  expect 0 "coh --help under ulimit -v 600000" -- limited "$COH" --help
  expect 0 "coh info under ulimit -v 600000" -- limited "$COH" info
  expect 0 "diffuse to npy under ulimit -v 600000" -- limited "$COH" diffuse --grid 16,16,4 \
    --sigma-a 0.05 --sigma-s 1 --out-radiance "$T/o/rad.npy"
  expect 0 "convert npy to EXR under ulimit -v 600000" -- limited "$COH" convert "$T/small.npy" \
    "$T/o/lim.exr"
  # OpenImageIO's libraries crash while loading at this limit; that is found in a child process.
  code=0
  limited "$COH" convert "$T/small.npy" "$T/o/lim.png" >"$T/out" 2>"$T/err" || code=$?
  if [ "$code" -eq 0 ]; then
    ok # image support fits here after all
  elif [ "$code" -eq 3 ] && grep -q "memory limit" "$T/err"; then
    ok
  else
    bad "convert to PNG under ulimit -v 600000: exit $code: $(head -c 400 "$T/err")"
  fi
  [ ! -e "$T/o/lim.png" ] || [ "$code" -eq 0 ] && ok || bad "a failed limited write left lim.png"
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
