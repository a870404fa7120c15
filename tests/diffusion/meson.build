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
