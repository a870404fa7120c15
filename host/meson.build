# One module a block; add a module's files in its own block.
lib_sources = files(
  'core/status.c',
  'core/error.c',
  'core/alloc.c',
  'core/fault.c',
  'core/timer.c',
  'core/array.c',

  'runtime/device.c',
  'runtime/context.c',
  'runtime/program.c',
  'runtime/kernel_source.c',
  'runtime/buffer.c',
  'runtime/host_memory.c',
  'runtime/op.c',
  'runtime/profile.c',

  'io/atomic_file.c',
  'io/temp_registry.c',
  'io/output_dir.c',
  'io/output_set.c',
  'io/npy.c',
  'io/npy_convert.c',
  'io/npy_header.c',
  'io/exr.c',
  'io/image.c',
  'io/image_module.c',
  'io/mesh.c',
  'io/mesh_off.c',
  'io/mesh_counts.c',
  'io/mesh_write.c',
  'io/json_reader.c',
  'io/read_file.c',

  'diffusion/operator.c',
  'diffusion/operator_ref.c',
  'diffusion/operator_check.c',
  'diffusion/multigrid_ops.c',
  'diffusion/multigrid_ref.c',
  'diffusion/multigrid_rap_ref.c',
  'diffusion/multigrid_interp_ref.c',
  'diffusion/plan.c',
  'diffusion/plan_coarsest.c',
  'diffusion/solve.c',
  'diffusion/light.c',
  'diffusion/light_ref.c',
  'diffusion/light_inject.c',
  'diffusion/multigrid_check.c',

  'nystrom/kernel_estimate.c',
  'nystrom/plan.c',
  'nystrom/truncation.c',
  'nystrom/map_ops.c',
  'nystrom/map_check.c',
  'nystrom/gemm.c',
  'nystrom/blas_guard.c',
  'nystrom/execute.c',
  'nystrom/stream_npy.c',
  'nystrom/synthetic.c',
  'nystrom/errors.c',
  'nystrom/adaptive.c',
  'nystrom/folder.c',
  'nystrom/sampling.c',

  'solid/exemplar.c',
  'solid/pca.c',
  'solid/knn.c',
  'solid/cands3d.c',
  'solid/cands2d.c',
  'solid/precompute.c',
  'solid/probe.c',
  'solid/cands_file.c',
  'solid/mask.c',
  'solid/jitter.c',
  'solid/synth_ref.c',
  'solid/synth_ops.c',
  'solid/synth.c',
  'solid/requests.c',
  'solid/surface.c',
  'solid/quality.c',
  'solid/synthetic.c',
  'solid/solid_check.c',

  'optimize/ncg.c',

  'inverse/gradient.c',
  'inverse/gradient_ref.c',
  'inverse/problem.c',
  'inverse/synthetic.c',
  'inverse/checkpoint.c',
  'inverse/acquire.c',
  'inverse/manifest.c',
  'inverse/gradient_check.c',

  'polygrid/polycube.c',
  'polygrid/polygrid.c',
  'polygrid/relax.c',
  'polygrid/relax_ref.c',
  'polygrid/relax_check.c',
  'polygrid/coefficients.c',
  'polygrid/fit.c',
  'polygrid/mesh_index.c',
  'polygrid/validity.c',
  'polygrid/file.c',
  'polygrid/plan.c',
  'polygrid/solve.c',
  'polygrid/depths.c',
  'polygrid/light.c',

  'render/camera.c',
  'render/mesh_check.c',
  'render/raster.c',
  'render/transfer.c',

  'selftest/selftest.c',
)

# nystrom: LAPACKE (SVD of f(A)), OpenBLAS (cblas_sgemm), CLBlast (CLBlastSgemm).
nystrom_deps = [dependency('lapacke'), dependency('openblas'), dependency('clblast')]
# solid: FLANN (C API) for the candidate pre-computation's nearest neighbours.
solid_deps = [dependency('flann')]

# OpenImageIO (some 260 shared libraries, whose initialisers crash under tight memory limits) is
# a module of its own, loaded with dlopen on first image use (io/image_module.h): installed beside
# libcoh, and found in this folder by what runs from the build tree.
coh_oiio_module = shared_module('coh_oiio', files('io/image_oiio.cpp'),
  name_prefix: 'lib',
  include_directories: inc,
  dependencies: [oiio_dep],
  gnu_symbol_visibility: 'hidden',
  install: true,
  install_dir: get_option('libdir'))
oiio_module_dir_arg = '-DCOH_OIIO_BUILD_DIR="@0@"'.format(meson.current_build_dir())

# Both kinds: the shared library is what is installed and what users link; the static one lets
# tests reach internal functions, which the shared library hides.
libcoh_both = both_libraries('coh', lib_sources, embedded_kernels_c,
  include_directories: inc,
  c_args: [oiio_module_dir_arg],
  dependencies: [opencl_dep, openexr_dep, assimp_dep, m_dep, thread_dep, nystrom_deps,
                 solid_deps, dependency('zlib'), # zlib: io/image.c checks PNG image data
                 dependency('dl')],
  version: meson.project_version(),
  soversion: version_parts[0],
  gnu_symbol_visibility: 'hidden',
  install: true)

libcoh = libcoh_both.get_shared_lib()
libcoh_dep = declare_dependency(link_with: libcoh, include_directories: inc,
                                dependencies: [opencl_dep, m_dep])
libcoh_internal_dep = declare_dependency(link_with: libcoh_both.get_static_lib(),
  include_directories: inc,
  dependencies: [opencl_dep, openexr_dep, assimp_dep, m_dep, thread_dep,
                  nystrom_deps, solid_deps, dependency('zlib'), dependency('dl')])

install_headers(files(
  '../include/coh/coh.h',
  '../include/coh/status.h',
  '../include/coh/array.h',
  '../include/coh/context.h',
  '../include/coh/npy.h',
  '../include/coh/exr.h',
  '../include/coh/image.h',
  '../include/coh/output_dir.h',
  '../include/coh/mesh.h',
  '../include/coh/diffusion.h',
  '../include/coh/nystrom.h',
  '../include/coh/solid.h',
  '../include/coh/optimize.h',
  '../include/coh/inverse.h',
  '../include/coh/polygrid.h',
  '../include/coh/render.h',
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
    'cli/cli_volume.c',
    'cli/cli_plot.c',
    'cli/cmd_info.c',
    'cli/cmd_convert.c',
    'cli/cmd_selftest.c',
    'cli/cmd_demo.c',
    'cli/cmd_diffuse.c',
    'cli/cmd_diffuse_load.c',
    'cli/cmd_diffuse_run.c',
    'cli/cmd_demo_diffusion.c',
    'cli/cmd_bench.c',
    'cli/cmd_nystrom.c',
    'cli/cmd_nystrom_common.c',
    'cli/cmd_nystrom_reconstruct.c',
    'cli/cmd_nystrom_experiment.c',
    'cli/cmd_solid.c',
    'cli/cmd_inverse.c',
    'cli/cmd_inverse_load.c',
    'cli/cmd_inverse_run.c',
    'cli/cmd_polygrid.c',
    'cli/cmd_polygrid_solve.c',
    'cli/cli_polygrid_run.c',
    'cli/cli_polygrid_demo.c',
    'cli/cmd_render.c',
  ),
  include_directories: inc,
  dependencies: [libcoh_dep, m_dep],
  install: true)
