/* Counter-based test data: a value depends only on (stream, index), never on call order, so test
 * inputs are reproducible across back ends and runs. */
#ifndef COH_TESTS_TEST_RANDOM_H
#define COH_TESTS_TEST_RANDOM_H

#include <stddef.h>
#include <stdint.h>

/* lowbias32 (Chris Wellons' integer hash). */
static inline uint32_t test_hash32(uint32_t v) {
  v ^= v >> 16;
  v *= 0x7feb352dU;
  v ^= v >> 15;
  v *= 0x846ca68bU;
  v ^= v >> 16;
  return v;
}

/* Uniform in [0, 1) with 24 bits. */
static inline double test_uniform(uint32_t stream, size_t i) {
  return (double)(test_hash32((uint32_t)i * 0x9e3779b9U ^ test_hash32(stream)) >> 8) / 16777216.0;
}

/* a[i] uniform in [lo, hi). */
static inline void test_fill(float *a, size_t n, uint32_t stream, double lo, double hi) {
  for (size_t i = 0; i < n; i++)
    a[i] = (float)(lo + (hi - lo) * test_uniform(stream, i));
}

#endif
