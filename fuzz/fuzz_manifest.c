/* libFuzzer target: measurement manifests (JSON) and the maps they name. The folder holds the maps
 * the seeds name (written once by the engine's npy writer), so fuzzed manifests reach them. */
#include "coh/coh.h"
#include "fuzz_input.h"

enum { MAP_NX = 6, MAP_NY = 5, MAPS = 2 };

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  static float v[MAP_NX * MAP_NY];
  static const char *const kinds[] = {"light", "radiance", "mask"};
  for (int q = 0; q < MAP_NX * MAP_NY; q++)
    v[q] = 0.25f * (float)(q % 4);
  coh_array a = {COH_DTYPE_F32, 2, {MAP_NY, MAP_NX}, v};
  for (int m = 0; m < MAPS; m++)
    for (int k = 0; k < 3; k++) {
      char path[700];
      snprintf(path, sizeof path, "%s/%s_%03d.npy", fuzz_dir(), kinds[k], m);
      if (coh_npy_write(path, &a) != COH_SUCCESS) abort();
    }
  return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  coh_inverse_measurements ms;
  if (coh_inverse_manifest_read(fuzz_file("manifest.json", data, size), MAP_NX, MAP_NY, &ms) ==
      COH_SUCCESS)
    coh_inverse_measurements_free(&ms);
  return 0;
}
