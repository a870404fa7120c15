/* libFuzzer target: polygrid files (.pg): the grid and the mesh it was built on. */
#include "coh/coh.h"
#include "fuzz_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  coh_polygrid grid;
  coh_mesh mesh;
  memset(&grid, 0, sizeof grid);
  memset(&mesh, 0, sizeof mesh);
  if (coh_polygrid_load(fuzz_file("input.pg", data, size), &grid, &mesh) == COH_SUCCESS) {
    coh_polygrid_free(&grid);
    coh_mesh_free(&mesh);
  }
  return 0;
}
