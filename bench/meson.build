# Benchmark programs: engine vs cpu-ref (and peers, as modules bring them); `./do bench` runs all.
executable('bench_operator', 'bench_operator.c', dependencies: [libcoh_dep, m_dep])
executable('bench_npy', 'bench_npy.c', dependencies: [libcoh_dep])
executable('bench_nystrom', 'bench_nystrom.c', dependencies: [libcoh_dep, m_dep, nystrom_deps])
# The solid quality measure and ground-truth solids (plain C on libm): bench_solid links it, and
# tests/solid/test_solid_measure.c tests it.
solid_measure_lib = static_library('solid_measure', 'solid_measure.c', dependencies: [m_dep])
solid_measure_dep = declare_dependency(link_with: solid_measure_lib, dependencies: [m_dep],
                                       include_directories: include_directories('.'))
executable('bench_solid', 'bench_solid.c', 'solid_quality.c', dependencies: [libcoh_dep, m_dep, solid_measure_dep])
# The ground-truth solids and the measure's figures of truth, flat, i.i.d. and shuffled volumes.
executable('bench_solid_truth', 'bench_solid_truth.c',
           dependencies: [libcoh_dep, m_dep, solid_measure_dep])
executable('bench_solid_dynamics', 'bench_solid_dynamics.c',
           dependencies: [libcoh_internal_dep, m_dep])
# The diffusion solver against hypre: the peer program is built only where hypre and MPI are found
# (libhypre-dev, libopenmpi-dev); without it bench_diffusion says so and leaves out the column.
executable('bench_diffusion', 'bench_diffusion.c', dependencies: [libcoh_dep, m_dep])
mpi_dep = dependency('mpi', language: 'c', required: false)
hypre_lib = cc.find_library('HYPRE', required: false)
if mpi_dep.found() and hypre_lib.found() and cc.has_header('hypre/HYPRE_struct_ls.h')
  executable('diffusion_hypre_peer', 'diffusion_hypre_peer.c',
             dependencies: [mpi_dep, hypre_lib, m_dep],
             include_directories: include_directories('/usr/include/hypre'))
endif
# Inverse diffusion: gradient cost and the E-vs-n table of thesis Fig. 6.3 (runs `coh inverse`).
executable('bench_inverse', 'bench_inverse.c', '../host/cli/cli_plot.c',
           include_directories: inc, dependencies: [libcoh_dep, m_dep])
# Polygrid diffusion: error vs node updates of thesis Fig. 6.13, warm frames, bytes per node.
executable('bench_polygrid', 'bench_polygrid.c', '../host/cli/cli_plot.c',
           include_directories: inc, dependencies: [libcoh_dep, m_dep])
