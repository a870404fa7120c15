#!/usr/bin/env bash
# End-to-end checks of the coh program: help, exit codes, device listing, conversions, and every
# malformed-input case answered with exit code 2 and a message, never a crash or a stray file.
# usage: test_cli.sh COH DATA_DIR
set -u
COH=$1
DATA=$2
. "$(dirname "$0")/../cli_checks.sh"  # $T, ok, bad, expect

expect 0 "coh --help" -- "$COH" --help
expect 2 "coh with no command" -- "$COH"
expect 2 "unknown command" -- "$COH" frobnicate
for sub in info convert selftest demo; do
  expect 0 "coh $sub --help" -- "$COH" "$sub" --help
  grep -q -- "--help" "$T/out" || bad "coh $sub --help does not describe its options"
done
expect 2 "unknown option" -- "$COH" info --bogus
expect 2 "convert without arguments" -- "$COH" convert

# Device listing: JSON with cpu-ref and a default.
expect 0 "coh info --json" -- "$COH" info --json
python3 - "$T/out" <<'PY' && ok || bad "coh info --json is not the promised JSON"
import json, sys
d = json.load(open(sys.argv[1]))
ids = [x["id"] for x in d["devices"]]
assert "cpu-ref" in ids and d["default"] in ids, ids
for x in d["devices"]:
    for k in ("id", "platform", "name", "vendor", "version", "type", "compute_units", "global_mem_bytes", "fp64"):
        assert k in x, k
assert sum(1 for x in d["devices"] if x["default"]) == 1
PY
expect 0 "coh info" -- "$COH" info
grep -q "cpu-ref" "$T/out" && ok || bad "coh info does not list cpu-ref"
expect 2 "a device that does not exist" -- "$COH" selftest --device cl:99
expect 2 "a malformed device name" -- "$COH" selftest --device gpu0
COH_DEVICE=cl:99 "$COH" selftest >/dev/null 2>"$T/err"; [ $? -eq 2 ] && grep -q "COH_DEVICE" "$T/err" && ok || bad "COH_DEVICE=cl:99 is not reported as such"

# No OpenCL runtime at all (an ICD list that names nothing): cpu-ref alone, as the default, with
# a one-line notice when a device had to be chosen.
OCL_ICD_VENDORS=/nonexistent "$COH" info --json >"$T/out" 2>"$T/err"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['default']=='cpu-ref' and [x['id'] for x in d['devices']]==['cpu-ref']" "$T/out" && ok || bad "without OpenCL, coh info --json is not cpu-ref alone: $(cat "$T/out")"
# The same run checks the self-check's table on cpu-ref and the profile table (each run costs
# seconds).
OCL_ICD_VENDORS=/nonexistent COH_DEVICE= COH_PROFILE=1 "$COH" selftest >"$T/out" 2>"$T/err"
[ $? -eq 0 ] && grep -q "no OpenCL device found; using the cpu-ref" "$T/err" && ok || bad "without OpenCL, selftest did not fall back to cpu-ref with a notice: $(cat "$T/err")"
grep -q "passed, 0 failed" "$T/out" && ok || bad "selftest on cpu-ref: $(tail -n 5 "$T/out")"
grep -q "diffusion.apply" "$T/err" && ok || bad "COH_PROFILE=1 printed no per-op table: $(cat "$T/err")"

# Malformed .npy files: each is exit 2, a message naming the file, and no output written.
npy_header() { # DICT -> a v1.0 header padded to 64 bytes
  local dict=$1 len=$(( ${#1} + 1 ))
  local total=$(( (10 + len + 63) / 64 * 64 )) pad
  pad=$(( total - 10 - len ))
  printf '\x93NUMPY\x01\x00'
  printf "\\x$(printf %02x $(( (total - 10) & 255 )))\\x$(printf %02x $(( (total - 10) >> 8 )))"
  printf '%s%*s\n' "$dict" "$pad" ''
}
printf 'not a numpy file at all' >"$T/magic.npy"
: >"$T/empty.npy"
{ npy_header "{'descr': '<c8', 'fortran_order': False, 'shape': (2, 2), }"; head -c 32 /dev/zero; } >"$T/dtype.npy"
# Fortran order is read (tests/corpus/test_corpus_npy.sh); a truncated Fortran file is not.
{ npy_header "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }"; head -c 12 /dev/zero; } >"$T/fortran.npy"
{ npy_header "{'descr': '<f4', 'fortran_order': False, 'shape': (64, 64), }"; head -c 100 /dev/zero; } >"$T/truncated.npy"
{ npy_header "{'descr': '<f4', 'fortran_order': False, 'shape': (100000000000, 100000000000, 100000), }"; head -c 16 /dev/zero; } >"$T/absurd.npy"
{ npy_header "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2, }"; head -c 16 /dev/zero; } >"$T/syntax.npy"
printf '\x93NUMPY\x01\x00\xff\xff{' >"$T/header_beyond.npy"
for f in magic empty dtype fortran truncated absurd syntax header_beyond; do
  expect 2 "corrupt npy ($f)" -- "$COH" convert "$T/$f.npy" "$T/out_$f.exr"
  grep -q "$f.npy" "$T/err" || bad "the message for $f.npy does not name the file: $(cat "$T/err")"
  [ -e "$T/out_$f.exr" ] && bad "a failed conversion of $f.npy left an output file"
done
expect 2 "missing input" -- "$COH" convert "$T/nonexistent.npy" "$T/x.png"
expect 2 "unknown extension" -- "$COH" convert "$T/magic.npy" "$T/x.bmpx"
printf 'garbage' >"$T/garbage.png"
expect 2 "a text file named .png" -- "$COH" convert "$T/garbage.png" "$T/x.npy"
printf 'garbage' >"$T/garbage.exr"
expect 2 "a text file named .exr" -- "$COH" convert "$T/garbage.exr" "$T/x.npy"

# Conversions: a committed CC0 image through npy, EXR and back.
if [ -f "$DATA/images/grey_32.png" ]; then
  expect 0 "png -> npy" -- "$COH" convert "$DATA/images/grey_32.png" "$T/g.npy"
  expect 0 "npy -> exr" -- "$COH" convert "$T/g.npy" "$T/g.exr" --float
  expect 0 "exr -> png" -- "$COH" convert "$T/g.exr" "$T/g.png"
  expect 0 "png -> npy again" -- "$COH" convert "$T/g.png" "$T/g2.npy"
  cmp -s "$T/g.npy" "$T/g2.npy" && ok || bad "png -> npy -> exr -> png -> npy changed the values"
else
  bad "missing test image $DATA/images/grey_32.png"
fi
# A volume slice: (nz=3, ny=4, nx=5) float32 with value = 100 z + 10 y + x.
{
  npy_header "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4, 5), }"
  python3 -c "
import struct, sys
sys.stdout.buffer.write(b''.join(struct.pack('<f', 100*z + 10*y + x) for z in range(3) for y in range(4) for x in range(5)))"
} >"$T/vol.npy"
expect 0 "slice z=2 to npy" -- "$COH" convert "$T/vol.npy" "$T/s.npy" --slice z=2
python3 - "$T/s.npy" <<'PY' && ok || bad "the z=2 slice has the wrong shape or values"
import struct, sys
b = open(sys.argv[1], 'rb').read()
hl = struct.unpack('<H', b[8:10])[0]
h = b[10:10 + hl].decode()
assert "(4, 5)" in h, h
v = struct.unpack('<20f', b[10 + hl:])
assert all(v[y * 5 + x] == 200 + 10 * y + x for y in range(4) for x in range(5)), v
PY
expect 0 "slice x=1 to exr" -- "$COH" convert "$T/vol.npy" "$T/s.exr" --slice x=1 --float
expect 2 "slice out of range" -- "$COH" convert "$T/vol.npy" "$T/s2.npy" --slice z=3
expect 2 "a volume to an image without --slice" -- "$COH" convert "$T/vol.npy" "$T/v.png"
expect 2 "a bad exposure" -- "$COH" convert "$T/vol.npy" "$T/v.png" --slice z=0 --exposure abc
expect 0 "exposure to 8-bit" -- "$COH" convert "$T/vol.npy" "$T/v.png" --slice z=0 --exposure -8
expect 2 "writing into a missing folder" -- "$COH" convert "$T/vol.npy" "$T/no/such/dir/v.npy"
# A failure after the temporary exists: the target is a non-empty folder, so the final rename
# fails. Neither a temporary nor anything else may be left behind.
mkdir -p "$T/taken.npy/inside" "$T/taken.png/inside"
expect 2 "an output path that is a folder (npy)" -- "$COH" convert "$T/vol.npy" "$T/taken.npy" --slice z=0
expect 2 "an output path that is a folder (png)" -- "$COH" convert "$T/vol.npy" "$T/taken.png" --slice z=0
leftover=$(ls -A "$T" | grep '^\.' || true)
[ -z "$leftover" ] && ok || bad "temporary files were left behind: $leftover"

# The self-check: every registered op against cpu-ref, as JSON, on PoCL when this machine has a
# device (else on cpu-ref).
json_device=cpu-ref
if "$COH" info --json | python3 -c "import json,sys; sys.exit(0 if any(d['id']=='cl:0' for d in json.load(sys.stdin)['devices']) else 1)"; then
  json_device=cl:0
fi
expect 0 "selftest --json on $json_device" -- "$COH" selftest --device "$json_device" --json
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['failed']==0 and d['passed']>0" "$T/out" && ok || bad "selftest --json on $json_device: $(head -c 600 "$T/out")"

echo "cli: $pass checks passed, $fail failed"
[ "$fail" -eq 0 ]
