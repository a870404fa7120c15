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
  for (size_t i = 0; i < count; i++, p += item)
    for (size_t a = 0, b = item - 1; a < b; a++, b--) {
      unsigned char t = p[a];
      p[a] = p[b];
      p[b] = t;
    }
}

/* One run of the first axis (contiguous on disk) scattered to its C-order places. A constant
 * item size lets the compiler turn memcpy into one load and one store. */
#define SCATTER_RUN(ITEM)                                                                          \
  for (size_t i = 0; i < run; i++)                                                                 \
    memcpy(d + (base + i * step) * (ITEM), s + (done + i) * (ITEM), (ITEM));

void coh_npy_fortran_to_c(const void *src, void *dst, int ndim, const size_t *shape, size_t item) {
  size_t count = 1;
  for (int k = 0; k < ndim; k++)
    count *= shape[k];
  if (count == 0) return;
  if (ndim < 2) { /* one axis: both orders are the same */
    memcpy(dst, src, count * item);
    return;
  }
  size_t cstride[COH_MAX_DIMS], idx[COH_MAX_DIMS] = {0};
  cstride[ndim - 1] = 1;
  for (int k = ndim - 2; k >= 0; k--)
    cstride[k] = cstride[k + 1] * shape[k + 1];
  const unsigned char *s = src;
  unsigned char *d = dst;
  const size_t run = shape[0], step = cstride[0];
  size_t base = 0; /* C-order offset of (0, i1, ..., i_n-1) */
  /* The source is read in order (first index fastest); writes stride by the C stride of axis 0. */
  for (size_t done = 0; done < count; done += run) {
    switch (item) {
    case 1: SCATTER_RUN(1) break;
    case 2: SCATTER_RUN(2) break;
    case 4: SCATTER_RUN(4) break;
    default: SCATTER_RUN(8) break;
    }
    for (int k = 1; k < ndim; k++) { /* the odometer over axes 1.. */
      base += cstride[k];
      if (++idx[k] < shape[k]) break;
      base -= cstride[k] * shape[k];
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
