/* Payload transforms for .npy reading (host/io/npy_internal.h): byte order, Fortran to C order,
 * and checked conversion of any supported dtype to float32, float64 or int32. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../core/error.h"
#include "npy_internal.h"

void coh_npy_swap_bytes(void *data, size_t count, size_t item) {
  unsigned char *p = data;
  if (item == 2) {
    for (size_t i = 0; i < count; i++, p += 2) {
      uint16_t v;
      memcpy(&v, p, 2);
      v = __builtin_bswap16(v);
      memcpy(p, &v, 2);
    }
  } else if (item == 4) {
    for (size_t i = 0; i < count; i++, p += 4) {
      uint32_t v;
      memcpy(&v, p, 4);
      v = __builtin_bswap32(v);
      memcpy(p, &v, 4);
    }
  } else if (item == 8) {
    for (size_t i = 0; i < count; i++, p += 8) {
      uint64_t v;
      memcpy(&v, p, 8);
      v = __builtin_bswap64(v);
      memcpy(p, &v, 8);
    }
  }
}

#define TILE 8 /* tile edge of the blocked transpose (measured: 8 beats 16 and 32 at 256^3) */

/* dst[i0 * dst_stride + il] = src[i0 + il * src_stride] for i0 < n0, il < nl, tile by tile, so
 * that reads and writes both use whole cache lines. A constant item size lets the compiler turn
 * memcpy into one load and one store. */
#define TRANSPOSE(ITEM)                                                                            \
  for (size_t a0 = 0; a0 < n0; a0 += TILE)                                                         \
    for (size_t al = 0; al < nl; al += TILE) {                                                     \
      const size_t e0 = a0 + TILE < n0 ? a0 + TILE : n0, el = al + TILE < nl ? al + TILE : nl;     \
      for (size_t il = al; il < el; il++)                                                          \
        for (size_t i0 = a0; i0 < e0; i0++)                                                        \
          memcpy(d + (i0 * dst_stride + il) * (ITEM), s + (i0 + il * src_stride) * (ITEM),         \
                 (ITEM));                                                                          \
    }

static void transpose(const unsigned char *s, unsigned char *d, size_t n0, size_t nl,
                      size_t src_stride, size_t dst_stride, size_t item) {
  switch (item) {
  case 1: TRANSPOSE(1) break;
  case 2: TRANSPOSE(2) break;
  case 4: TRANSPOSE(4) break;
  default: TRANSPOSE(8) break;
  }
}

/* A Fortran array of shape (d0, ..., dl) is, for each index of the middle axes, a d0 x dl matrix
 * stored with axis 0 contiguous; in C order axis l is contiguous: one blocked transpose per
 * middle index. */
void coh_npy_fortran_to_c(const void *src, void *dst, int ndim, const size_t *shape, size_t item) {
  size_t count = 1;
  for (int k = 0; k < ndim; k++)
    count *= shape[k];
  if (count == 0) return;
  if (ndim < 2) { /* one axis: both orders are the same */
    memcpy(dst, src, count * item);
    return;
  }
  const int last = ndim - 1;
  size_t cstride[COH_MAX_DIMS], idx[COH_MAX_DIMS] = {0}, middle = 1;
  cstride[last] = 1;
  for (int k = last - 1; k >= 0; k--)
    cstride[k] = cstride[k + 1] * shape[k + 1];
  for (int k = 1; k < last; k++)
    middle *= shape[k];
  const unsigned char *s = src;
  unsigned char *d = dst;
  size_t dst_middle = 0; /* C offset of (0, i1, ..., 0) */
  for (size_t m = 0; m < middle; m++) {
    transpose(s + m * shape[0] * item, d + dst_middle * item, shape[0], shape[last],
              shape[0] * middle, cstride[0], item);
    for (int k = 1; k < last; k++) { /* the middle indices in Fortran order, axis 1 fastest */
      dst_middle += cstride[k];
      if (++idx[k] < shape[k]) break;
      dst_middle -= cstride[k] * shape[k];
      idx[k] = 0;
    }
  }
}

/* IEEE binary16 to float32: exact, every half value is a float. */
static float half_to_float(uint16_t h) {
  const uint32_t sign = (uint32_t)(h & 0x8000u) << 16, exp = (h >> 10) & 0x1fu, man = h & 0x3ffu;
  uint32_t bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (man << 13); /* Inf, NaN (payload kept) */
  } else if (exp == 0) {
    const float sub = (float)man * 0x1p-24f; /* zero and subnormals: man * 2^-24, exact */
    memcpy(&bits, &sub, sizeof bits);
    bits |= sign;
  } else {
    bits = sign | ((exp + 112u) << 23) | (man << 13); /* rebias 15 -> 127 */
  }
  float f;
  memcpy(&f, &bits, sizeof f);
  return f;
}

static int is_integer_dtype(coh_dtype t) {
  return t == COH_DTYPE_BOOL || t == COH_DTYPE_U8 || t == COH_DTYPE_I16 || t == COH_DTYPE_I32 ||
         t == COH_DTYPE_I64;
}

static int64_t integer_at(const unsigned char *p, coh_dtype t) {
  int16_t i16;
  int32_t i32;
  int64_t i64;
  switch (t) {
  case COH_DTYPE_I16: memcpy(&i16, p, 2); return i16;
  case COH_DTYPE_I32: memcpy(&i32, p, 4); return i32;
  case COH_DTYPE_I64: memcpy(&i64, p, 8); return i64;
  case COH_DTYPE_BOOL: return *p != 0;
  default: return *p; /* U8 */
  }
}

static double float_at(const unsigned char *p, coh_dtype t) {
  uint16_t h;
  float f;
  double d;
  switch (t) {
  case COH_DTYPE_F16: memcpy(&h, p, 2); return half_to_float(h);
  case COH_DTYPE_F32: memcpy(&f, p, 4); return f;
  default: memcpy(&d, p, 8); return d; /* F64 */
  }
}

/* "(3, 1, 2)": element `flat` of the frame's array in numpy's index notation. */
static const char *index_text(const coh_npy_frame *frame, size_t flat, char *buf, size_t cap) {
  size_t idx[COH_MAX_DIMS];
  for (int k = frame->ndim - 1; k >= 0; k--) {
    idx[k] = frame->shape[k] ? flat % frame->shape[k] : 0;
    flat = frame->shape[k] ? flat / frame->shape[k] : 0;
  }
  size_t o = (size_t)snprintf(buf, cap, "(");
  for (int k = 0; k < frame->ndim && o < cap; k++)
    o += (size_t)snprintf(buf + o, cap - o, k ? ", %zu" : "%zu", idx[k]);
  if (o < cap) snprintf(buf + o, cap - o, frame->ndim == 1 ? ",)" : ")");
  return buf;
}

static coh_status bad_element(const coh_npy_frame *frame, size_t i, const char *value,
                              const char *why) {
  char where[COH_MAX_DIMS * 22 + 8];
  return coh_fail(COH_ERROR_BAD_INPUT, "element %s is %s: %s",
                  index_text(frame, frame->first + i, where, sizeof where), value, why);
}

static coh_status bad_float(const coh_npy_frame *frame, size_t i, double v, const char *why) {
  char value[40];
  snprintf(value, sizeof value, "%.17g", v);
  return bad_element(frame, i, value, why);
}

coh_status coh_npy_convert(const void *src, coh_dtype from, void *dst, coh_dtype to, size_t count,
                           const coh_npy_frame *frame) {
  const unsigned char *s = src;
  const size_t item = coh_dtype_size(from);
  const int from_int = is_integer_dtype(from);
  if (from == to && from != COH_DTYPE_BOOL) {
    memcpy(dst, src, count * item);
    return COH_SUCCESS;
  }
  if (from == COH_DTYPE_F64 && to == COH_DTYPE_F32) { /* the common case, kept to a tight loop */
    const double *x = src;
    float *y = dst;
    int overflow = 0;
    for (size_t i = 0; i < count; i++) {
      y[i] = (float)x[i];
      overflow |= isinf(y[i]) && !isinf(x[i]);
    }
    if (!overflow) return COH_SUCCESS; /* otherwise the loop below finds and names the first */
  }
  for (size_t i = 0; i < count; i++, s += item) {
    if (to == COH_DTYPE_I32) {
      int64_t v;
      if (from_int) {
        v = integer_at(s, from);
        if (v < INT32_MIN || v > INT32_MAX) {
          char value[24];
          snprintf(value, sizeof value, "%lld", (long long)v);
          return bad_element(frame, i, value, "outside the int32 range");
        }
      } else {
        const double x = float_at(s, from);
        if (!(x == floor(x))) return bad_float(frame, i, x, "not an integer (int32 wanted)");
        if (x < INT32_MIN || x > INT32_MAX)
          return bad_float(frame, i, x, "outside the int32 range");
        v = (int64_t)x;
      }
      ((int32_t *)dst)[i] = (int32_t)v;
    } else if (to == COH_DTYPE_F32) {
      float f;
      if (from_int) {
        f = (float)integer_at(s, from); /* rounds to nearest beyond 2^24, as numpy does */
      } else {
        const double x = float_at(s, from);
        f = (float)x;
        if (isinf(f) && isfinite(x))
          return bad_float(frame, i, x, "beyond the float32 range (largest 3.4028235e+38)");
      }
      ((float *)dst)[i] = f;
    } else {
      ((double *)dst)[i] = from_int ? (double)integer_at(s, from) : float_at(s, from);
    }
  }
  return COH_SUCCESS;
}
