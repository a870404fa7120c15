#!/usr/bin/env bash
# Coherence set-up and tasks. On a fresh Debian 12 machine:
#   ./do demo    install what is missing, build, run the engine's jobs on embedded defaults
#   ./do test    install what is missing, build, run every test on every back end
# Also:
#   ./do build                 only build (into build/)
#   ./do coh ARGS...           build quietly if needed, then run the coh program with ARGS
#   ./do test --sanitize       the tests under ASan+UBSan+float-cast-overflow (build-sanitize/)
#   ./do test --valgrind       the tests under valgrind memcheck (slow; cpu-ref and I/O tests)
#   ./do test -- ARGS...       extra arguments for `meson test` (e.g. --suite io)
#   ./do bench                 the benchmark programs in bench/
#   ./do fuzz [TARGET|all] [SECONDS]  the libFuzzer targets in fuzz/ (clang, build-fuzz/;
#                              default: all, 60 s each; `./do fuzz list` names them)
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")"

PACKAGES=(
  gcc g++ python3 meson ninja-build pkg-config
  pocl-opencl-icd ocl-icd-opencl-dev opencl-headers clinfo
  libopenexr-dev libopenimageio-dev libflann-dev liblapacke-dev libopenblas-dev libclblast-dev
  libassimp-dev zlib1g-dev valgrind clang-format
  python3-numpy
  libhypre-dev openmpi-bin libopenmpi-dev
)
# Only for ./do fuzz: clang and its libFuzzer runtime.
FUZZ_PACKAGES=(clang libclang-rt-14-dev)

say() { printf '%s\n' "$*" >&2; }

ensure_packages() { # ensure_packages [PACKAGE...]: those given, else PACKAGES
  local wanted=("$@")
  [ $# -gt 0 ] || wanted=("${PACKAGES[@]}")
  if ! command -v dpkg-query >/dev/null 2>&1; then
    say "do: no dpkg here; make sure these are installed: ${wanted[*]}"
    return 0
  fi
  local missing=()
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
      sudo=(sudo -n)
    else
      say "do: these packages are missing: ${missing[*]}"
      say "do: installing needs root; run as root or give sudo without a password, or install them:"
      say "    sudo apt-get install ${missing[*]}"
      exit 1
    fi
  fi
  say "do: installing ${missing[*]}"
  local log
  log=$(mktemp)
  if ! { "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q &&
         "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
    tail -n 30 "$log" >&2
    rm -f "$log"
    say "do: apt-get could not install: ${missing[*]}"
    exit 1
  fi
  rm -f "$log"
}

# configure DIR [meson options...]: sets up DIR once; later calls only rebuild. Warnings are
# errors in every folder this script builds, also one first set up by hand.
configure() {
  local dir=$1; shift
  if [ -f "$dir/build.ninja" ] && ! grep -q '"name": "werror", "value": true' \
       "$dir/meson-info/intro-buildoptions.json" 2>/dev/null; then
    meson configure "$dir" -Dwerror=true >/dev/null
  fi
  if [ ! -f "$dir/build.ninja" ]; then
    meson setup "$dir" -Dwerror=true "$@" >"$dir.setup.log" 2>&1 || {
      cat "$dir.setup.log" >&2; say "do: meson setup failed (log above)"; exit 1; }
    rm -f "$dir.setup.log"
  fi
}

# float-cast-overflow is not part of -fsanitize=undefined and meson's b_sanitize takes only fixed
# values, so it comes through the compiler and linker arguments; a folder set up before it gets
# them added.
FLOAT_CAST=-fsanitize=float-cast-overflow
configure_sanitize() { # configure_sanitize DIR [meson options...]
  local dir=$1; shift
  local extra=(-Dc_args="$FLOAT_CAST" -Dcpp_args="$FLOAT_CAST" -Dc_link_args="$FLOAT_CAST"
               -Dcpp_link_args="$FLOAT_CAST")
  if [ -f "$dir/build.ninja" ] && ! grep -q -- "$FLOAT_CAST" \
       "$dir/meson-info/intro-buildoptions.json" 2>/dev/null; then
    meson configure "$dir" "${extra[@]}" >/dev/null
  fi
  configure "$dir" -Db_sanitize=address,undefined -Db_lundef=false -Dbuildtype=debug "${extra[@]}" \
    "$@"
}

build() { # build DIR [quiet]
  local dir=$1 quiet=${2:-}
  if [ -n "$quiet" ]; then
    local log; log=$(mktemp)
    ninja -C "$dir" >"$log" 2>&1 || { cat "$log" >&2; rm -f "$log"; say "do: build failed"; exit 1; }
    rm -f "$log"
  else
    ninja -C "$dir"
  fi
}

# One ICD in tests: with several installed, PoCL alone keeps runs comparable (COH_TEST_ALL_ICDS=1
# tests every installed one).
pin_pocl() {
  if [ -z "${COH_TEST_ALL_ICDS:-}" ] && [ -f /etc/OpenCL/vendors/pocl.icd ]; then
    export OCL_ICD_VENDORS=/etc/OpenCL/vendors/pocl.icd
  fi
}

summarise() { # summarise LOG: the closing line from meson's JSON test log
  python3 - "$1" <<'PY'
import json, sys
passed = failed = skipped = 0
for line in open(sys.argv[1]):
    r = json.loads(line).get("result")
    if r in ("OK", "EXPECTEDFAIL"): passed += 1
    elif r == "SKIP": skipped += 1
    else: failed += 1
print(f"{passed} passed, {failed} failed, {skipped} skipped")
sys.exit(1 if failed else 0)
PY
}

run_tests() {
  # Timeouts are generous (x2): a loaded 2-core machine runs PoCL's compiles slowly.
  local dir=build wrap=() extra=() multiplier=2
  while [ $# -gt 0 ]; do
    case $1 in
      --sanitize) dir=build-sanitize; shift ;;
      --valgrind) wrap=(--wrap "valgrind --quiet --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite --suppressions=$PWD/tests/valgrind.supp"); multiplier=10; shift ;;
      --) shift; extra+=("$@"); break ;;
      *) extra+=("$1"); shift ;;
    esac
  done
  ensure_packages
  if [ "$dir" = build-sanitize ]; then
    configure_sanitize "$dir"
    export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
    # use_tls=0: Debian 12's LeakSanitizer (GCC 12) crashes scanning the dynamic TLS of the
    # dlopen()ed image module ("Tracer caught signal 11", DTLS at 0x1d62). Without it, memory
    # reachable only from thread-local storage is reported as a leak: stricter, not laxer.
    export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0:use_tls=0}
    export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  else
    configure "$dir"
  fi
  build "$dir" quiet
  pin_pocl
  rm -f "$dir"/meson-logs/testlog*.json
  local rc=0
  meson test -C "$dir" --print-errorlogs --num-processes "$(nproc)" --timeout-multiplier "$multiplier" \
    "${wrap[@]}" "${extra[@]}" || rc=$?
  local log  # testlog.json, or testlog-valgrind.json under --wrap
  log=$(ls -t "$dir"/meson-logs/testlog*.json 2>/dev/null | head -n 1)
  if [ -n "$log" ]; then
    summarise "$log" || rc=1
  else
    echo "0 passed, 1 failed, 0 skipped"; rc=1
  fi
  return $rc
}

FUZZ_TARGETS=(npy image mesh manifest cands pg checkpoint)

# ./do fuzz [TARGET|all] [SECONDS]: each target from its seeds (made by fuzz/make_seeds with the
# engine's writers) and the corpus it grew before (build-fuzz/fuzz-corpus/TARGET); a finding is
# left as build-fuzz/fuzz-findings/TARGET/crash-* (or leak-*, timeout-*) and fails the task.
run_fuzz() {
  local which=${1:-all} seconds=${2:-60}
  if [ "$which" = list ]; then printf '%s\n' "${FUZZ_TARGETS[@]}"; return 0; fi
  local targets=("${FUZZ_TARGETS[@]}")
  if [ "$which" != all ]; then
    [[ " ${FUZZ_TARGETS[*]} " == *" $which "* ]] || {
      say "do: no fuzz target '$which' (targets: ${FUZZ_TARGETS[*]})"; exit 2; }
    targets=("$which")
  fi
  [[ "$seconds" =~ ^[0-9]+$ ]] && [ "$seconds" -ge 1 ] || {
    say "do: fuzz SECONDS must be a whole number >= 1, not '$seconds'"; exit 2; }
  ensure_packages; ensure_packages "${FUZZ_PACKAGES[@]}"
  local cov=-fsanitize=fuzzer-no-link,float-cast-overflow
  # -fno-sanitize=vptr: the image module is C++ but is dlopen()ed by C programs, whose UBSan
  # runtime lacks the C++ part (__ubsan_vptr_type_cache).
  CC=clang CXX=clang++ configure build-fuzz -Dfuzz=true -Db_sanitize=address,undefined \
    -Db_lundef=false -Dc_args="$cov" -Dcpp_args="$cov -fno-sanitize=vptr" \
    -Dc_link_args=-fsanitize=float-cast-overflow \
    -Dcpp_link_args=-fsanitize=float-cast-overflow
  local log; log=$(mktemp)
  # libcoh_oiio.so: the image module (loaded on first image use) that the seeds and fuzz_image need
  ninja -C build-fuzz host/libcoh_oiio.so fuzz/make_seeds "${targets[@]/#/fuzz/fuzz_}" >"$log" 2>&1 || {
    cat "$log" >&2; rm -f "$log"; say "do: fuzz build failed"; exit 1; }
  rm -f "$log"
  local seeds=build-fuzz/fuzz-seeds
  [ -d "$seeds/checkpoint" ] || build-fuzz/fuzz/make_seeds "$seeds" tests/data/meshes
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:allocator_may_return_null=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  local rc=0 t
  for t in "${targets[@]}"; do
    local corpus=build-fuzz/fuzz-corpus/$t findings=build-fuzz/fuzz-findings/$t
    mkdir -p "$corpus" "$findings"
    say "do: fuzz $t for ${seconds}s"
    # rss_limit: the engine refuses what does not fit its inputs' stated sizes, so a reader that
    # takes more than 2 GB for a small input is a finding too.
    # Assimp leaks on some damaged OBJ files (its own error paths); tests/lsan.supp names it, which
    # needs full unwinding through its frames (slower, so only for the mesh target).
    local asan=$ASAN_OPTIONS
    [ "$t" = mesh ] && asan="$asan:fast_unwind_on_malloc=0"
    if ! ASAN_OPTIONS=$asan LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/lsan.supp:print_suppressions=0} \
         build-fuzz/fuzz/fuzz_"$t" ${COH_FUZZ_SEED:+-seed="$COH_FUZZ_SEED"} \
         -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=25 \
         -max_len=65536 -print_final_stats=1 -artifact_prefix="$findings/" "$corpus" "$seeds/$t" \
         </dev/null >"build-fuzz/fuzz-$t.log" 2>&1; then
      tail -n 40 "build-fuzz/fuzz-$t.log" >&2
      say "do: fuzz $t: a finding (build-fuzz/fuzz-$t.log, $findings/)"; rc=1
    else
      grep -E '^#[0-9]+.*DONE|stat::number_of_executed_units|stat::average_exec_per_sec' \
        "build-fuzz/fuzz-$t.log" | tr '\n' ' ' >&2; echo >&2
    fi
  done
  return $rc
}

cmd=${1:-help}
[ $# -gt 0 ] && shift
case $cmd in
  demo)
    ensure_packages; configure build; build build quiet
    exec build/host/coh demo --out results "$@" ;;
  test)
    run_tests "$@" ;;
  build)
    ensure_packages; configure build; build build ;;
  coh)
    ensure_packages; configure build; build build quiet
    exec build/host/coh "$@" ;;
  bench)
    ensure_packages; configure build; build build quiet
    # bench_inverse's full table takes hours: `./do bench` runs its --quick mode
    # (`./do coh bench inverse` runs the full, resumable table).
    for b in build/bench/bench_*; do
      if [ -f "$b" ] && [ -x "$b" ]; then
        case "$b" in */bench_inverse) "$b" --quick "$@" ;; *) "$b" "$@" ;; esac
      fi
    done ;;
  fuzz)
    run_fuzz "$@" ;;
  help|-h|--help)
    sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' ;;
  *)
    say "do: unknown task '$cmd'"; sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2 ;;
esac
