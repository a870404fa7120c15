/* Checkpoints and candidate files end with an FNV-1a 64 checksum of every byte before it (in
 * little-endian order): a fuzzer would almost never get past it, so these harnesses take the body
 * and append its checksum, and their seeds are valid files without their last 8 bytes. */
#ifndef COH_FUZZ_CHECKSUM_H
#define COH_FUZZ_CHECKSUM_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A new buffer (the caller frees it) of size + 8 bytes: data, then its checksum. */
static uint8_t *with_checksum(const uint8_t *data, size_t size) {
  uint8_t *out = malloc(size + 8);
  if (!out) abort();
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < size; i++) {
    out[i] = data[i];
    h = (h ^ data[i]) * 1099511628211ull;
  }
  for (int i = 0; i < 8; i++)
    out[size + (size_t)i] = (uint8_t)(h >> (8 * i));
  return out;
}

#endif
