# tests for solid (lazy solid texture synthesis). The candidate and mask tests need no device;
# the synthesis test runs once per back end (on OpenCL it also compares with cpu-ref bit for bit).
test('solid_cands', executable('test_solid_cands', 'test_solid_cands.c',
                               dependencies: test_internal_dep),
     suite: 'solid', timeout: 120)
test('solid_mask', executable('test_solid_mask', 'test_solid_mask.c',
                              dependencies: test_internal_dep),
     suite: 'solid', timeout: 120)
test('solid_measure', executable('test_solid_measure', 'test_solid_measure.c',
                                  dependencies: [test_internal_dep, solid_measure_dep]),
     suite: 'solid', timeout: 60)
solid_synth_exe = executable('test_solid_synth', 'test_solid_synth.c',
                             include_directories: include_directories('../../bench'),
                             dependencies: [test_internal_dep, solid_measure_dep])
foreach backend : test_backends
  test('solid_synth@' + backend, solid_synth_exe, args: [test_data_dir], suite: 'solid',
       timeout: 180,
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'solid_synth-' + backend.replace(':', '')])
endforeach
test('solid_cli', find_program('test_solid_cli.sh'),
     args: [coh_exe, test_data_dir, shared_dir / 'data'], suite: 'solid', timeout: 300,
     env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'solid_cli'])
