# tests for inverse diffusion (docs/inverse.md): the adjoint gradient against finite differences on
# every back end; the optimiser needs no device.
exe = executable('test_inverse_gradient', 'test_gradient.c', dependencies: test_dep)
foreach backend : test_backends
  test('inverse_gradient@' + backend, exe, suite: 'inverse', timeout: 180,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'inverse_gradient-' + backend.replace(':', '')])
endforeach

exe = executable('test_inverse_bssrdf', 'test_bssrdf.c', dependencies: test_dep)
foreach backend : test_backends
  test('inverse_bssrdf@' + backend, exe, suite: 'inverse', timeout: 120,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'inverse_bssrdf-' + backend.replace(':', '')])
endforeach

inverse_cli = find_program('test_inverse_cli.sh')
foreach backend : test_backends
  test('inverse_cli@' + backend, inverse_cli, args: [coh_exe, backend], suite: 'inverse',
       timeout: 300,
       env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'inverse_cli-' + backend.replace(':', '')])
endforeach
