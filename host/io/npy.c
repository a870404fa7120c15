/* NumPy .npy reading and writing (include/coh/npy.h). The header is read by the one parser in
 * npy_header.c; the payload is then put into host byte order, into C order (a Fortran-order file
 * costs one extra copy of the payload: peak memory twice its size, for the time of the copy) and,
 * for coh_npy_read_as, converted with range checks (npy_convert.c). */
#include "coh/npy.h"

#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "atomic_file.h"
#include "npy_internal.h"

#define NPY_ALIGN 64         /* numpy pads the header so data starts on this boundary */
#define NPY_GROWTH_DIGITS 21 /* numpy's GROWTH_AXIS_MAX_DIGITS spare space, see writer */

/* ---- reading --------------------------------------------------------------------------------- */

/* The payload as stored, in host byte order and C order. */
static coh_status read_payload(FILE *fp, const coh_npy_layout *l, coh_array *out) {
  coh_status st = COH_SUCCESS;
  coh_array raw = {0};
  const size_t item = coh_dtype_size(l->dtype);
  COH_TRY(st, coh_array_alloc(&raw, l->dtype, l->ndim, l->shape));
  COH_TRY(st, coh_npy_read_exact(fp, raw.data, l->data_bytes, "array data"));
  if (l->swap) coh_npy_swap_bytes(raw.data, l->count, item);
  if (l->dtype == COH_DTYPE_BOOL) /* numpy reads any non-zero byte as True */
    for (size_t i = 0; i < l->count; i++)
      ((unsigned char *)raw.data)[i] = ((unsigned char *)raw.data)[i] != 0;
  if (l->fortran_order && l->ndim > 1) {
    COH_TRY(st, coh_array_alloc(out, l->dtype, l->ndim, l->shape));
    coh_npy_fortran_to_c(raw.data, out->data, l->ndim, l->shape, item);
    coh_array_free(&raw);
    return COH_SUCCESS;
  }
  *out = raw;
  return COH_SUCCESS;
cleanup:
  coh_array_free(&raw);
  return st;
}

static coh_status check_target(const char *who, coh_dtype as) {
  if (as == COH_DTYPE_F32 || as == COH_DTYPE_F64 || as == COH_DTYPE_I32) return COH_SUCCESS;
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: %s is not offered (float32, float64 or int32)",
                  who, coh_dtype_name(as));
}

coh_status coh_array_convert(const coh_array *in, coh_dtype as, coh_array *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!in || !out || in->ndim < 0 || in->ndim > COH_MAX_DIMS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_array_convert: NULL or invalid array");
  coh_status st = check_target("coh_array_convert", as);
  if (st != COH_SUCCESS) return st;
  const coh_npy_frame frame = {in->ndim, in->shape, 0};
  COH_TRY(st, coh_array_alloc(out, as, in->ndim, in->shape));
  st = coh_npy_convert(in->data, in->dtype, out->data, as, coh_array_count(in), &frame);
  if (st != COH_SUCCESS)
    coh_fail_context(st, "%s data read as %s", coh_dtype_name(in->dtype), coh_dtype_name(as));
cleanup:
  if (st != COH_SUCCESS) coh_array_free(out);
  return st;
}

/* Reads path into out, converted to `as` unless as_native. */
static coh_status read_path(const char *path, int as_native, coh_dtype as, coh_array *out) {
  coh_status st = COH_SUCCESS;
  coh_array stored = {0};
  coh_npy_layout l;
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "cannot open '%s' for reading: %s", path, strerror(errno));
  COH_TRY(st, coh_npy_read_layout(fp, &l));
  COH_TRY(st, read_payload(fp, &l, &stored));
  if (as_native || stored.dtype == as) {
    *out = stored;
    stored = (coh_array){0};
  } else {
    st = coh_array_convert(&stored, as, out);
  }
cleanup:
  fclose(fp);
  coh_array_free(&stored);
  if (st != COH_SUCCESS) {
    coh_array_free(out);
    coh_fail_context(st, "reading '%s'", path);
  }
  return st;
}

coh_status coh_npy_read(const char *path, coh_array *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!path || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_npy_read: path and out must not be NULL");
  return read_path(path, 1, COH_DTYPE_F32, out);
}

coh_status coh_npy_read_as(const char *path, coh_dtype as, coh_array *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!path || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_npy_read_as: path and out must not be NULL");
  coh_status st = check_target("coh_npy_read_as", as);
  return st != COH_SUCCESS ? st : read_path(path, 0, as, out);
}

/* ---- writing --------------------------------------------------------------------------------- */

static int append(char *buf, size_t cap, size_t *len, const char *fmt, ...) COH_PRINTF(4, 5);
static int append(char *buf, size_t cap, size_t *len, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(buf + *len, cap - *len, fmt, ap);
  va_end(ap);
  if (n < 0 || (size_t)n >= cap - *len) return 0;
  *len += (size_t)n;
  return 1;
}

static const char *descr_for(coh_dtype dtype) {
  int little = coh_npy_host_little();
  switch (dtype) {
  case COH_DTYPE_F32: return little ? "<f4" : ">f4";
  case COH_DTYPE_F64: return little ? "<f8" : ">f8";
  case COH_DTYPE_U8: return "|u1";
  case COH_DTYPE_I32: return little ? "<i4" : ">i4";
  case COH_DTYPE_BOOL: return "|b1";
  case COH_DTYPE_I16: return little ? "<i2" : ">i2";
  case COH_DTYPE_I64: return little ? "<i8" : ">i8";
  case COH_DTYPE_F16: return little ? "<f2" : ">f2";
  }
  return NULL;
}

/* Builds the complete preamble + header exactly as numpy.lib.format does (sorted keys, repr()
 * values, GROWTH_AXIS_MAX_DIGITS spare spaces, space padding and '\n' to a 64-byte boundary),
 * so our files are byte-identical to numpy.save's. Returns the total length. */
static size_t build_header(const coh_array *a, char *buf, size_t cap) {
  char dict[512];
  size_t n = 0;
  append(dict, sizeof dict, &n, "{'descr': '%s', 'fortran_order': False, 'shape': (",
         descr_for(a->dtype));
  for (int i = 0; i < a->ndim; i++)
    append(dict, sizeof dict, &n, i == 0 ? "%zu" : ", %zu", a->shape[i]);
  append(dict, sizeof dict, &n, "%s), }", a->ndim == 1 ? "," : "");
  if (a->ndim > 0) {
    char first[32];
    int digits = snprintf(first, sizeof first, "%zu", a->shape[0]);
    for (int i = digits; i < NPY_GROWTH_DIGITS; i++)
      dict[n++] = ' ';
  }
  size_t hlen = n + 1; /* + the final '\n' */
  int version = 1;
  size_t prefix = NPY_MAGIC_LEN + 2 + 2;
  size_t pad = NPY_ALIGN - (prefix + hlen) % NPY_ALIGN;
  if (hlen + pad > 65535) {
    version = 2;
    prefix = NPY_MAGIC_LEN + 2 + 4;
    pad = NPY_ALIGN - (prefix + hlen) % NPY_ALIGN;
  }
  size_t total = prefix + hlen + pad;
  if (total > cap) return 0;
  uint32_t stored = (uint32_t)(hlen + pad);
  memcpy(buf, NPY_MAGIC, NPY_MAGIC_LEN);
  buf[6] = (char)version;
  buf[7] = 0;
  for (size_t i = 0; i < prefix - 8; i++)
    buf[8 + i] = (char)((stored >> (8 * i)) & 0xff);
  memcpy(buf + prefix, dict, n);
  memset(buf + prefix + n, ' ', pad);
  buf[total - 1] = '\n';
  return total;
}

static coh_status check_array(const coh_array *a, const char *path, size_t *bytes) {
  if (!descr_for(a->dtype))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing '%s': invalid dtype %d", path,
                    (int)a->dtype);
  if (a->ndim < 0 || a->ndim > COH_MAX_DIMS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing '%s': array rank %d outside 0..%d", path,
                    a->ndim, COH_MAX_DIMS);
  size_t count = 1;
  for (int i = 0; i < a->ndim; i++)
    if (!coh_mul_size(count, a->shape[i], &count))
      return coh_fail_context(COH_ERROR_INVALID_ARGUMENT, "writing '%s': array shape", path);
  if (!coh_mul_size(count, coh_dtype_size(a->dtype), bytes))
    return coh_fail_context(COH_ERROR_INVALID_ARGUMENT, "writing '%s': array size", path);
  if (*bytes > 0 && !a->data)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing '%s': array has no data", path);
  return COH_SUCCESS;
}

coh_status coh_npy_write(const char *path, const coh_array *array) {
  if (!path || !array)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_npy_write: path and array must not be NULL");
  size_t bytes = 0;
  coh_status st = check_array(array, path, &bytes);
  if (st != COH_SUCCESS) return st;
  char header[1024]; /* 8 dimensions of 20 digits need well under this */
  size_t header_len = build_header(array, header, sizeof header);
  if (header_len == 0)
    return coh_fail(COH_ERROR_INTERNAL, "writing '%s': .npy header does not fit", path);

  coh_atomic_file f;
  st = coh_atomic_open(&f, path);
  if (st != COH_SUCCESS) return st; /* the text already names the path */
  if (fwrite(header, 1, header_len, f.fp) != header_len ||
      (bytes > 0 && fwrite(array->data, 1, bytes, f.fp) != bytes)) {
    st = coh_fail(COH_ERROR_IO, "writing '%s' failed: %s", path, strerror(errno));
    coh_atomic_abort(&f);
    return st;
  }
  return coh_atomic_commit(&f);
}