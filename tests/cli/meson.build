test('cli', find_program('test_cli.sh'), args: [coh_exe, test_data_dir], suite: 'cli',
     timeout: 300, env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'cli'])
test('format', find_program('test_format.sh'), args: [meson.project_source_root()], suite: 'lint')
test('install', find_program('test_install.sh'),
     args: [meson.project_build_root(), meson.project_source_root()], suite: 'cli', timeout: 120,
     env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'install'])
