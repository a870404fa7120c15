/* libFuzzer target: the solid-synthesis candidate files (.cands), their checksum appended by the
 * harness (fuzz_checksum.h). */
#include "coh/coh.h"
#include "fuzz_checksum.h"
#include "fuzz_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  uint8_t *file = with_checksum(data, size);
  const char *path = fuzz_file("input.cands", file, size + 8);
  free(file);
  coh_solid_cands *cands = NULL;
  if (coh_solid_cands_load(path, &cands) == COH_SUCCESS) coh_solid_cands_destroy(&cands);
  return 0;
}
