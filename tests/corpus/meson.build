# The bad-input corpus (issue 25): generated inputs, one case per kind of fault and per command,
# each with its exit code, a fragment of its message, and no output or temporary left behind.
# One script per area; each sources tests/cli_checks.sh and uses expect_clean.
test('corpus_npy', find_program('test_corpus_npy.sh'), args: [coh_exe, test_data_dir],
     suite: 'corpus', timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'corpus_npy'])
test('corpus_writes', find_program('test_corpus_writes.sh'), args: [coh_exe, test_data_dir],
     suite: 'corpus', timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'corpus_writes'])
test('corpus_inputs', find_program('test_corpus_inputs.sh'), args: [coh_exe, test_data_dir],
     suite: 'corpus', timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'corpus_inputs'])
test('corpus_faults', find_program('test_corpus_faults.sh'), args: [coh_exe, test_data_dir],
     suite: 'corpus', timeout: 600, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'corpus_faults'])
test('corpus_limits', find_program('test_corpus_limits.sh'), args: [coh_exe, test_data_dir],
     suite: 'corpus', timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'corpus_limits'])
