# tests for polygrids (docs/polygrid.md): the polycube (no device); COH_SHARED_DIR points the
# extended check at ../shared's meshes.
test('polygrid_polycube', executable('test_polycube', 'test_polycube.c', dependencies: test_dep),
     suite: 'polygrid', env: ['COH_SHARED_DIR=' + shared_dir])
test('polygrid_thin_parts',
     executable('test_thin_parts', 'test_thin_parts.c', dependencies: test_dep), suite: 'polygrid')
test('polygrid_shared_meshes', find_program('test_shared_meshes.sh'), args: [coh_exe, shared_dir],
     suite: 'polygrid', timeout: 300)
test('polygrid_cli', find_program('test_polygrid_cli.sh'), args: [coh_exe, test_data_dir],
     suite: 'polygrid')
exe = executable('test_polygrid_relax', 'test_relax.c', dependencies: test_dep)
foreach backend : test_backends
  test('polygrid_relax@' + backend, exe, suite: 'polygrid', timeout: 180,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'polygrid_relax-' + backend.replace(':', '')])
endforeach
exe = executable('test_polygrid_fit', 'test_fit.c', dependencies: test_dep)
foreach backend : test_backends
  test('polygrid_fit@' + backend, exe, suite: 'polygrid', timeout: 180,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'polygrid_fit-' + backend.replace(':', '')])
endforeach
exe = executable('test_polygrid_depths', 'test_depths.c', dependencies: test_dep)
foreach backend : test_backends
  test('polygrid_depths@' + backend, exe, suite: 'polygrid', timeout: 120,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'polygrid_depths-' + backend.replace(':', '')])
endforeach
