# Mesh reading (Assimp), welding, topology and PLY/STL writing. Arguments: the committed meshes
# and the shared mesh folder (its genus-2 eight.off is checked when present).
# threads: concurrent reads check that Assimp's process-wide error text is not shared.
test('mesh', executable('test_mesh', 'test_mesh.c',
                        dependencies: [test_dep, dependency('threads')]),
     args: [test_data_dir / 'meshes', shared_dir / 'data' / 'meshes'],
     suite: 'io')
