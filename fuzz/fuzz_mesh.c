/* libFuzzer target: meshes through Assimp and the engine's welding and checks. Assimp chooses its
 * importer by the file's extension, so the first byte picks one of the formats the engine reads. */
#include "coh/coh.h"
#include "fuzz_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static const char *const names[] = {"input.obj", "input.off", "input.ply", "input.stl",
                                      "input.gltf"};
  if (size < 1) return 0;
  const char *path = fuzz_file(names[data[0] % 5], data + 1, size - 1);
  coh_mesh mesh;
  memset(&mesh, 0, sizeof mesh);
  if (coh_mesh_read(path, 1.0, &mesh) == COH_SUCCESS) {
    coh_mesh_topology topology;
    (void)coh_mesh_topology_check(&mesh, &topology);
    coh_mesh_free(&mesh);
  }
  unlink(path); /* the next input may pick another extension */
  return 0;
}
