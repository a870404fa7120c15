# The mesh viewer (docs/render.md): rasteriser, camera specs, vertex colours from samples, and
# coh render end to end. Host only, no device.
test('render_raster', executable('test_render_raster', 'test_raster.c', dependencies: test_dep),
     suite: 'render')
test('render_camera', executable('test_render_camera', 'test_camera.c', dependencies: test_dep),
     suite: 'render')
test('render_transfer', executable('test_render_transfer', 'test_transfer.c',
                                   dependencies: test_dep),
     suite: 'render')
test('render_cli', find_program('test_render_cli.sh'), args: [coh_exe], suite: 'render')
