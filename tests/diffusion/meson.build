# tests for diffusion (the operator test reaches its internal reference functions)
exe = executable('test_operator', 'test_operator.c', dependencies: test_internal_dep)
foreach backend : test_backends
  test('diffusion_operator@' + backend, exe, suite: 'diffusion', timeout: 120,
       env: ['COH_DEVICE=' + backend, 'POCL_CACHE_DIR=' + pocl_cache_root / 'diffusion_operator-' + backend.replace(':', '')])
endforeach

slabs = executable('test_operator_slabs', 'test_operator_slabs.c', dependencies: test_dep)
foreach backend : test_backends
  test('diffusion_operator_slabs@' + backend, slabs, suite: 'diffusion', timeout: 120,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'diffusion_operator_slabs-' + backend.replace(':', '')])
endforeach

# The multigrid solver (docs/diffusion-solver.md): its ops against their twins, then the solver.
foreach t : ['multigrid_ops', 'solver']
  exe = executable('test_' + t, 'test_' + t + '.c', dependencies: t == 'solver' ? test_dep : test_internal_dep)
  foreach backend : test_backends
    test('diffusion_' + t + '@' + backend, exe, suite: 'diffusion', timeout: 300,
         env: ['COH_DEVICE=' + backend,
               'POCL_CACHE_DIR=' + pocl_cache_root / 'diffusion_' + t + '-' + backend.replace(':', '')])
  endforeach
endforeach

diffuse_cli = find_program('test_diffuse_cli.sh')
foreach backend : test_backends
  test('diffusion_cli@' + backend, diffuse_cli, args: [coh_exe, backend], suite: 'diffusion',
       timeout: 300,
       env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'diffusion_cli-' + backend.replace(':', '')])
endforeach
test('diffusion_rap_generated', find_program('test_rap_generated.sh'),
     args: [meson.project_source_root()], suite: 'diffusion')

# the light injections against a seeded Monte Carlo photon tracer of a slab (cpu-ref, no device)
exe = executable('test_photon_slab', 'test_photon_slab.c', dependencies: test_dep)
test('diffusion_photon_slab', exe, suite: 'diffusion', timeout: 120)
