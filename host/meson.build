# One module a block; add a module's files in its own block.
lib_sources = files(
  'core/status.c',
  'core/error.c',
  'core/alloc.c',
  'core/timer.c',
  'core/array.c',

  'runtime/device.c',
  'runtime/context.c',
  'runtime/program.c',
  'runtime/kernel_source.c',
  'runtime/buffer.c',
  'runtime/op.c',
  'runtime/profile.c',

  'io/atomic_file.c',
  'io/npy.c',
  'io/exr.c',
  'io/image.c',
  'io/image_oiio.cpp',
  'io/mesh.c',
  'io/mesh_write.c',

  'diffusion/operator.c',
  'diffusion/operator_ref.c',
  'diffusion/operator_check.c',

  'selftest/selftest.c',
)

# Both kinds: the shared library is what is installed and what users link; the static one lets
# tests reach internal functions, which the shared library hides.
libcoh_both = both_libraries('coh', lib_sources, embedded_kernels_c,
  include_directories: inc,
  dependencies: [opencl_dep, openexr_dep, oiio_dep, assimp_dep, m_dep, thread_dep],
  version: meson.project_version(),
  soversion: version_parts[0],
  gnu_symbol_visibility: 'hidden',
  install: true)

libcoh = libcoh_both.get_shared_lib()
libcoh_dep = declare_dependency(link_with: libcoh, include_directories: inc,
                                dependencies: [opencl_dep, m_dep])
libcoh_internal_dep = declare_dependency(link_with: libcoh_both.get_static_lib(),
  include_directories: inc,
  dependencies: [opencl_dep, openexr_dep, oiio_dep, assimp_dep, m_dep, thread_dep])

install_headers(files(
  '../include/coh/coh.h',
  '../include/coh/status.h',
  '../include/coh/array.h',
  '../include/coh/context.h',
  '../include/coh/npy.h',
  '../include/coh/exr.h',
  '../include/coh/image.h',
  '../include/coh/mesh.h',
  '../include/coh/diffusion.h',
  '../include/coh/selftest.h',
  ),
  subdir: 'coh')

pkg = import('pkgconfig')
pkg.generate(libcoh, name: 'coh', description: 'Coherence: OpenCL engine for translucent-material appearance',
             subdirs: [], requires: ['OpenCL'])

coh_exe = executable('coh',
  files(
    'cli/main.c',
    'cli/cli_util.c',
    'cli/cmd_info.c',
    'cli/cmd_convert.c',
    'cli/cmd_selftest.c',
    'cli/cmd_demo.c',
  ),
  include_directories: inc,
  dependencies: [libcoh_dep, m_dep],
  install: true)
