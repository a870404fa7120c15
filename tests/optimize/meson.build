# the generic optimiser (include/coh/optimize.h): no device
test('optimize_ncg', executable('test_ncg', 'test_ncg.c', dependencies: test_dep), suite: 'optimize')
