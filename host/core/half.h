/* Internal: IEEE binary16 ("half") conversions for device data stored at 16 bits (read on the
 * device by vload_half, which needs no cl_khr_fp16): float to half rounds to nearest, ties to
 * even, with subnormals, infinities and NaN; half to float is exact. */
#ifndef COH_CORE_HALF_H
#define COH_CORE_HALF_H

#include <stdint.h>
#include <string.h>

static inline uint16_t coh_float_to_half(float f) {
  uint32_t x;
  memcpy(&x, &f, sizeof x);
  const uint32_t sign = (x >> 16) & 0x8000u, abs = x & 0x7fffffffu;
  if (abs >= 0x7f800000u) /* inf or NaN */
    return (uint16_t)(sign | 0x7c00u | (abs > 0x7f800000u ? 0x200u : 0u));
  if (abs >= 0x477ff000u) return (uint16_t)(sign | 0x7c00u); /* rounds past 65504: inf */
  if (abs < 0x38800000u) { /* a half subnormal (or zero): shift with rounding */
    if (abs < 0x33000000u) return (uint16_t)sign; /* below half the smallest subnormal */
    const uint32_t mant = (abs & 0x7fffffu) | 0x800000u;
    const int shift = 126 - (int)(abs >> 23); /* 14..24 */
    const uint32_t q = mant >> shift, rem = mant & ((1u << shift) - 1u), half = 1u << (shift - 1);
    return (uint16_t)(sign | (q + (rem > half || (rem == half && (q & 1u)))));
  }
  const uint32_t q = (abs - 0x38000000u) >> 13, rem = abs & 0x1fffu;
  return (uint16_t)(sign | (q + (rem > 0x1000u || (rem == 0x1000u && (q & 1u)))));
}

static inline float coh_half_to_float(uint16_t h) {
  const uint32_t sign = (uint32_t)(h & 0x8000u) << 16, e = (h >> 10) & 0x1fu, m = h & 0x3ffu;
  uint32_t x;
  if (e == 0x1f) {
    x = sign | 0x7f800000u | (m << 13);
  } else if (e) {
    x = sign | ((e + 112u) << 23) | (m << 13);
  } else if (m) { /* subnormal: normalise */
    int k = -1;
    uint32_t mm = m;
    do {
      k++;
      mm <<= 1;
    } while (!(mm & 0x400u));
    x = sign | ((uint32_t)(112 - k) << 23) | ((mm & 0x3ffu) << 13);
  } else {
    x = sign;
  }
  float f;
  memcpy(&f, &x, sizeof f);
  return f;
}

#endif
