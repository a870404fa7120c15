# tests for npy (see tests/meson.build for the variables available)
test('npy', executable('test_npy', 'test_npy.c', dependencies: test_dep), suite: 'io')
# Cross-check with NumPy; skipped (exit 77) when no python with numpy is found. The configured
# python is tried first, then /usr/bin/python3 and python3 from PATH.
test('npy-numpy', executable('test_npy_numpy', 'test_npy_numpy.c', dependencies: test_dep),
     args: [python.full_path()], suite: 'io')
# Every dtype x order x byte order x version, made byte by byte; conversions; the row streamer.
test('npy-layouts', executable('test_npy_layouts', 'test_npy_layouts.c', dependencies: test_dep),
     suite: 'io')
