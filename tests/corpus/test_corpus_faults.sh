#!/usr/bin/env bash
# Fault runs (issue 25): the N-th host allocation failing (COH_FAIL_ALLOC_AT, swept over every N of
# a small diffuse and a small solid job), a broken kernel folder (COH_KERNEL_DIR), a device lost
# at the op layer (COH_FAULT_DEVICE_LOST_AT) and buffers beyond the process's memory limit
# (ulimit -v). Each must end with exit 3 and a message, no crash and no output or temporary left;
# under ./do test --sanitize a leak on any of these paths makes the run exit non-zero as well.
# usage: test_corpus_faults.sh COH DATA
set -u
COH=$1
DATA=$2
KERNELS=$(cd "$DATA/../../kernels" && pwd)
. "$(dirname "$0")/../cli_checks.sh" # $T, ok, bad, expect, expect_clean
O=$T/outputs
mkdir -p "$O"

DIFFUSE=(diffuse --grid 6,5,4 --spacing 0.5 --sigma-a 0.05 --sigma-s 2
         --out-phi "$O/phi.npy" --out-radiance "$O/radiance.exr")
SOLID=(solid precompute --exemplar "$DATA/images/grey_32.png" --levels 1 --pca-dims 1 --out "$O/g.cands")

# allocations MAX -- command...: how many allocations the command makes (the least N at which
# COH_FAIL_ALLOC_AT=N no longer fails it, less one), by bisection; MAX+1 when it needs more.
allocations() {
  local lo=1 hi=$(($1 + 1)); shift 2
  while [ "$lo" -lt "$hi" ]; do
    local mid=$(((lo + hi) / 2))
    if COH_FAIL_ALLOC_AT=$mid "$@" >/dev/null 2>&1; then hi=$mid; else lo=$((mid + 1)); fi
    rm -rf "${O:?}"/* "$O"/.[!.]* 2>/dev/null
  done
  echo $((lo - 1))
}

# sweep NAME MAX -- command...: the command with its N-th allocation failing, for every N it
# makes: each run is exit 3 naming the injected failure with nothing left in $O. MAX bounds the
# sweep (a job that allocates more fails the test: shrink the job).
sweep() {
  local name=$1 max=$2; shift 3
  local count
  count=$(allocations "$max" -- "$@")
  if [ "$count" -gt "$max" ] || [ "$count" -lt 1 ]; then
    bad "$name: $count allocations, outside 1..$max"
    return
  fi
  for n in $(seq 1 "$count"); do
    expect_clean 3 "injected by COH_FAIL_ALLOC_AT" "$O" "$name, allocation $n of $count failing" \
      -- env COH_FAIL_ALLOC_AT="$n" "$@"
  done
  echo "$name: $count allocations, each failure handled" >&2
}

sweep "diffuse on cpu-ref" 400 -- "$COH" "${DIFFUSE[@]}" --device cpu-ref
sweep "solid precompute" 400 -- "$COH" "${SOLID[@]}"

# A broken kernel folder: every kernel file fails to compile; the message names the file.
mkdir -p "$T/kernels"
cp "$KERNELS"/*.cl "$KERNELS"/*.h "$T/kernels/" 2>/dev/null
for f in "$T/kernels"/*.cl; do printf '\nthis is not OpenCL C;\n' >>"$f"; done
expect_clean 3 ".cl" "$O" "diffuse with a broken COH_KERNEL_DIR" -- \
  env COH_KERNEL_DIR="$T/kernels" "$COH" "${DIFFUSE[@]}" --device cl:0
grep -q "COH_ERROR_KERNEL_BUILD\|build" "$T/err" && ok || bad "no build failure named: $(head -c 300 "$T/err")"
# A kernel folder without the file the op needs: the path's problem (exit 2).
mkdir -p "$T/nokernels"
expect_clean 2 "diffusion_" "$O" "diffuse with an empty COH_KERNEL_DIR" -- \
  env COH_KERNEL_DIR="$T/nokernels" "$COH" "${DIFFUSE[@]}" --device cl:0

# A device lost at the first op and part-way through, on both back ends.
for dev in cpu-ref cl:0; do
  for at in 1 40; do
    expect_clean 3 "CL_DEVICE_NOT_AVAILABLE" "$O" "diffuse on $dev, device lost at op $at" -- \
      env COH_FAULT_DEVICE_LOST_AT=$at "$COH" "${DIFFUSE[@]}" --device "$dev"
  done
done
"$COH" "${SOLID[@]}" --out "$T/g.cands" >/dev/null 2>&1 || bad "could not pre-compute $T/g.cands"
for dev in cpu-ref cl:0; do
  expect_clean 3 "CL_DEVICE_NOT_AVAILABLE" "$O" "solid volume on $dev, device lost" -- \
    env COH_FAULT_DEVICE_LOST_AT=2 COH_DEVICE=$dev "$COH" solid volume --cands "$T/g.cands" \
    --size 8 --out "$O/v.npy"
done

# Buffers beyond the process's address-space limit: a clear exit 3 before PoCL allocates (it
# asserted on p->mem_ptr before). Not under ASan, which cannot run under ulimit -v.
if ldd "$COH" 2>/dev/null | grep -q libasan; then
  echo "SKIP: ulimit -v case (ASan build)" >&2
else
  # Which allocation meets the limit first (a host array or a checked buffer naming RLIMIT_AS)
  # varies from run to run with the OpenCL runtime's threads; either is exit 3 naming the memory.
  expect_clean 3 "COH_ERROR_OUT_OF_MEMORY" "$O" "diffuse 128^3 under ulimit -v 600000" -- \
    bash -c 'ulimit -v 600000 && exec "$@"' _ "$COH" diffuse --grid 128,128,128 --spacing 0.1 \
    --sigma-a 0.05 --sigma-s 2 --device cl:0 --out-phi "$O/big.npy"
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
