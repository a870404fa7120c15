# Mesh reading (Assimp), welding, topology and PLY/STL writing. Arguments: the committed meshes
# and the shared mesh folder (its genus-2 eight.off is checked when present).
test('mesh', executable('test_mesh', 'test_mesh.c', dependencies: test_dep),
     args: [test_data_dir / 'meshes', shared_dir / 'data' / 'meshes'],
     suite: 'io')
