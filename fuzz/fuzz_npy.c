/* libFuzzer target: the npy reader (every dtype, byte order, version and order it accepts). */
#include "coh/coh.h"
#include "fuzz_input.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  coh_array a;
  memset(&a, 0, sizeof a);
  if (coh_npy_read(fuzz_file("input.npy", data, size), &a) == COH_SUCCESS) coh_array_free(&a);
  return 0;
}
