# Every test is a meson test; `./do test` runs them and prints "N passed, N failed, N skipped".
# Device tests run once per back end. Each gets its own PoCL kernel cache: PoCL has crashed when
# parallel processes share one (pocl issues 430, 586, 1480).
test_inc = include_directories('.')
test_dep = declare_dependency(include_directories: test_inc, dependencies: [libcoh_dep])
# For tests that reach internal functions (host/...): the static library, where they are visible.
test_internal_dep = declare_dependency(include_directories: test_inc,
                                       dependencies: [libcoh_internal_dep])
test_backends = ['cpu-ref', 'cl:0']
pocl_cache_root = meson.current_build_dir() / 'pocl-cache'
test_data_dir = meson.current_source_dir() / 'data'
shared_dir = meson.project_source_root() / '..' / 'shared'

subdir('runtime')
subdir('npy')
subdir('image')
subdir('mesh')
subdir('diffusion')
subdir('nystrom')
subdir('solid')
subdir('optimize')
subdir('inverse')
subdir('polygrid')
subdir('render')
subdir('cli')
subdir('corpus')
