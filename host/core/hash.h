/* Internal: the counter-based integer hash every module keys its reproducible data on (lowbias32,
 * Chris Wellons' integer hash); header-only so the CLI and benchmarks can share it. */
#ifndef COH_CORE_HASH_H
#define COH_CORE_HASH_H

#include <stdint.h>

static inline uint32_t coh_hash32(uint32_t v) {
  v ^= v >> 16;
  v *= 0x7feb352dU;
  v ^= v >> 15;
  v *= 0x846ca68bU;
  v ^= v >> 16;
  return v;
}

/* Uniform in [0, 1) with 24 bits, from (stream, index). */
static inline double coh_hash_uniform(uint32_t stream, uint64_t i) {
  return (double)(coh_hash32((uint32_t)i * 0x9e3779b9U ^ coh_hash32(stream)) >> 8) / 16777216.0;
}

#endif
