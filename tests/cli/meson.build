test('cli', find_program('test_cli.sh'), args: [coh_exe, test_data_dir], suite: 'cli',
     timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'cli'])
