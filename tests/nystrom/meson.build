# tests for nystrom: estimation needs no device; reconstruction runs once per back end; the CLBlast
# route compiles CLBlast's kernels on first use (7-9 s on PoCL), so it has one small test of its own.
exe = executable('test_nystrom_estimate', 'test_estimate.c', dependencies: test_dep)
test('nystrom_estimate', exe, suite: 'nystrom', timeout: 60)

# sampling patterns: definitions by brute force, and their effect on cpu-ref (no device)
exe = executable('test_nystrom_sampling', 'test_sampling.c', dependencies: test_dep)
test('nystrom_sampling', exe, suite: 'nystrom', timeout: 60)

exe = executable('test_nystrom_reconstruct', 'test_reconstruct.c', dependencies: test_internal_dep)
foreach backend : test_backends
  test('nystrom_reconstruct@' + backend, exe, suite: 'nystrom', timeout: 120,
       env: ['COH_DEVICE=' + backend, 'POCL_CACHE_DIR=' + pocl_cache_root / 'nystrom_reconstruct-' + backend.replace(':', '')])
endforeach

exe = executable('test_nystrom_clblast', 'test_clblast.c', dependencies: test_dep)
test('nystrom_clblast@cl:0', exe, suite: 'nystrom', timeout: 180,
     env: ['COH_DEVICE=cl:0', 'POCL_CACHE_DIR=' + pocl_cache_root / 'nystrom_clblast-cl0'])

# The program end to end, once, on the default device (most of its time is process start-up).
test('nystrom_cli', find_program('test_cli.sh'), args: [coh_exe, ''], suite: 'nystrom',
     timeout: 180, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'nystrom_cli'])

# the defaults against the thesis' rules, and the adaptive stop estimate against the true error
exe = executable('test_nystrom_defaults', 'test_defaults.c', dependencies: test_dep)
test('nystrom_defaults', exe, suite: 'nystrom', timeout: 120)
