project('coherence', ['c', 'cpp'],
  version: '0.1.0',
  license: 'MIT',
  meson_version: '>=1.0.0',
  default_options: ['c_std=c11', 'cpp_std=c++17', 'warning_level=2', 'buildtype=debugoptimized',
                    'b_ndebug=if-release'])

cc = meson.get_compiler('c')
# POSIX and BSD interfaces (clock_gettime, mkstemps, fsync) on top of strict C11.
add_project_arguments('-D_DEFAULT_SOURCE', '-DCL_TARGET_OPENCL_VERSION=120',
                      language: ['c', 'cpp'])

m_dep = cc.find_library('m', required: false)
thread_dep = dependency('threads')
opencl_dep = dependency('OpenCL')
openexr_dep = dependency('OpenEXR')
oiio_dep = dependency('OpenImageIO')
assimp_dep = dependency('assimp')

version_parts = meson.project_version().split('.')
subdir('include/coh')  # -> version_h

inc = include_directories('include', 'host')
python = import('python').find_installation()

subdir('kernels')   # -> embedded_kernels_c
subdir('host')      # -> libcoh, coh_exe
subdir('examples')
subdir('bench')
subdir('tests')
subdir('fuzz')    # -Dfuzz=true: libFuzzer targets
