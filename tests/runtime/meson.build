test_context = executable('test_context', 'test_context.c', dependencies: test_dep)
foreach backend : test_backends
  test('context@' + backend, test_context, suite: 'runtime', timeout: 120,
       args: [meson.project_source_root() / 'kernels'],
       env: ['COH_DEVICE=' + backend,
             'POCL_CACHE_DIR=' + pocl_cache_root / 'context-' + backend.replace(':', '')])
endforeach
# The embedding example, built in examples/, run as a test: caller-owned context, an out-of-order
# queue without profiling, caller-owned buffers and events.
test('example_embed', example_embed, suite: 'runtime', timeout: 120,
     env: ['POCL_CACHE_DIR=' + pocl_cache_root / 'example_embed', 'COH_PROFILE=1'])
