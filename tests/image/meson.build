# tests for image (see tests/meson.build for the variables available)
# openexr_dep: the test writes tiled / offset / uint EXR layouts itself through the Core API;
# zlib: it builds PNG files itself.
test('image', executable('test_image', 'test_image.c',
                         dependencies: [test_dep, openexr_dep, dependency('zlib')]),
     suite: 'io', timeout: 120)
# internal: the atomic file's checks (io/atomic_file.h)
test('writes', executable('test_writes', 'test_writes.c', dependencies: [test_internal_dep]),
     suite: 'io', timeout: 60)
