/* Row-block access to .npy matrices, for out-of-core reconstruction: the reader seeks to row
 * blocks of a (rows, cols[, channels]) array without loading it; the writer streams row blocks
 * into a temporary file renamed into place on commit (host/io/atomic_file.h).
 *
 * The reader takes what coh_npy_read takes (the one header parser, host/io/npy_internal.h): any
 * supported dtype and byte order, converted to float32 block by block with the same checks.
 * A Fortran-order file (what np.save(T[:, idx]) often writes) is read in place, strided: a block
 * of b rows is cols x channels runs of b elements each, one pread per run (one in all when the
 * block is the whole matrix), then put into C order in memory. The bytes read are the same as
 * for C order; the cost is the number of reads (measured in docs/nystrom.md). */
#include <errno.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "io/atomic_file.h"
#include "io/npy_internal.h"

struct coh_nystrom_npy_reader {
  FILE *fp;
  char *path;
  int rows, cols, channels;
  coh_npy_layout layout;
  unsigned char *raw, *ordered; /* per-block scratch: as read, and in C order */
  size_t scratch_bytes;
};

coh_status coh_nystrom_npy_open(const char *path, coh_nystrom_npy_reader **out) {
  if (!path || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy reader: NULL argument");
  *out = NULL;
  coh_status st = COH_SUCCESS;
  coh_nystrom_npy_reader *r = coh_calloc(1, sizeof *r, "an npy reader");
  if (!r) return COH_ERROR_OUT_OF_MEMORY;
  r->fp = fopen(path, "rb");
  if (!r->fp) {
    st = coh_fail(COH_ERROR_IO, "%s: cannot open: %s", path, strerror(errno));
    goto cleanup;
  }
  r->path = coh_strdup(path);
  if (!r->path) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  const coh_npy_layout *l = &r->layout;
  if ((st = coh_npy_read_layout(r->fp, &r->layout)) != COH_SUCCESS) {
    coh_fail_context(st, "%s", path);
    goto cleanup;
  }
  if ((l->ndim != 2 && l->ndim != 3) || (l->ndim == 3 && l->shape[2] != 1 && l->shape[2] != 3) ||
      l->shape[0] < 1 || l->shape[1] < 1 || l->shape[0] > INT_MAX || l->shape[1] > INT_MAX) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "%s: shape of rank %d (%zu, %zu, %zu); a matrix (rows, cols) or (rows, cols, "
                  "1|3) with rows, cols >= 1 is needed",
                  path, l->ndim, l->ndim > 0 ? l->shape[0] : 0, l->ndim > 1 ? l->shape[1] : 0,
                  l->ndim > 2 ? l->shape[2] : 0);
    goto cleanup;
  }
  r->rows = (int)l->shape[0];
  r->cols = (int)l->shape[1];
  r->channels = l->ndim == 3 ? (int)l->shape[2] : 1;
cleanup:
  if (st != COH_SUCCESS) {
    coh_nystrom_npy_close(&r);
    return st;
  }
  *out = r;
  return COH_SUCCESS;
}

void coh_nystrom_npy_shape(const coh_nystrom_npy_reader *r, int *rows, int *cols, int *channels) {
  if (rows) *rows = r ? r->rows : 0;
  if (cols) *cols = r ? r->cols : 0;
  if (channels) *channels = r ? r->channels : 0;
}

/* pread of exactly n bytes at offset `at`. */
static coh_status read_at(const coh_nystrom_npy_reader *r, void *dst, size_t n, uint64_t at,
                          int row0, int count) {
  unsigned char *p = dst;
  while (n > 0) {
    ssize_t got = pread(fileno(r->fp), p, n, (off_t)at);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0)
      return coh_fail(got < 0 ? COH_ERROR_IO : COH_ERROR_BAD_INPUT, "%s: reading rows %d..%d: %s",
                      r->path, row0, row0 + count - 1,
                      got < 0 ? strerror(errno) : "the file ended (it shrank while open)");
    p += got;
    n -= (size_t)got;
    at += (uint64_t)got;
  }
  return COH_SUCCESS;
}

static coh_status ensure_scratch(coh_nystrom_npy_reader *r, size_t bytes) {
  if (bytes <= r->scratch_bytes) return COH_SUCCESS;
  free(r->raw);
  free(r->ordered);
  r->raw = coh_malloc(bytes, "npy reader rows");
  r->ordered = r->layout.fortran_order ? coh_malloc(bytes, "npy reader rows") : NULL;
  r->scratch_bytes = r->raw && (r->ordered || !r->layout.fortran_order) ? bytes : 0;
  return r->scratch_bytes ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
}

coh_status coh_nystrom_npy_read_rows(void *user, int row0, int count, float *dst) {
  coh_nystrom_npy_reader *r = user;
  if (!r || !dst || count < 1 || row0 < 0 || row0 > r->rows - count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy reader: rows %d..%d of %d", row0,
                    row0 + count - 1, r ? r->rows : 0);
  const coh_npy_layout *l = &r->layout;
  const size_t item = coh_dtype_size(l->dtype), runs = (size_t)r->cols * (size_t)r->channels;
  const size_t n = (size_t)count * runs, bytes = n * item;
  const int direct = l->dtype == COH_DTYPE_F32 && !l->swap && !l->fortran_order;
  coh_status st = direct ? COH_SUCCESS : ensure_scratch(r, bytes);
  if (st != COH_SUCCESS) return st;
  unsigned char *raw = direct ? (unsigned char *)dst : r->raw;
  if (!l->fortran_order || count == r->rows) {
    /* C order: the block is contiguous; a whole Fortran matrix is too. */
    st = read_at(r, raw, bytes, l->data_offset + (uint64_t)row0 * runs * item, row0, count);
  } else {
    /* Run (col, ch) of the block: elements row0.. of column col + cols * ch on disk. */
    for (size_t k = 0; k < runs && st == COH_SUCCESS; k++)
      st = read_at(r, raw + k * (size_t)count * item, (size_t)count * item,
                   l->data_offset + ((uint64_t)k * (uint64_t)r->rows + (uint64_t)row0) * item, row0,
                   count);
  }
  if (st != COH_SUCCESS || direct) return st;
  if (l->swap) coh_npy_swap_bytes(raw, n, item);
  if (l->fortran_order) {
    const size_t block_shape[3] = {(size_t)count, (size_t)r->cols, (size_t)r->channels};
    coh_npy_fortran_to_c(raw, r->ordered, l->ndim, block_shape, item);
    raw = r->ordered;
  }
  const coh_npy_frame frame = {l->ndim, l->shape, (size_t)row0 * runs};
  st = coh_npy_convert(raw, l->dtype, dst, COH_DTYPE_F32, n, &frame);
  if (st != COH_SUCCESS)
    coh_fail_context(st, "%s: %s data read as float32", r->path, coh_dtype_name(l->dtype));
  return st;
}

void coh_nystrom_npy_close(coh_nystrom_npy_reader **pr) {
  if (!pr || !*pr) return;
  if ((*pr)->fp) fclose((*pr)->fp);
  free((*pr)->path);
  free((*pr)->raw);
  free((*pr)->ordered);
  free(*pr);
  *pr = NULL;
}

struct coh_nystrom_npy_writer {
  coh_atomic_file file;
  int rows, cols, channels;
  int next_row;
};

coh_status coh_nystrom_npy_create(const char *path, int rows, int cols, int channels,
                                  coh_nystrom_npy_writer **out) {
  if (!path || !out || rows < 1 || cols < 1 || (channels != 1 && channels != 3))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy writer: %s, shape (%d, %d, %d)",
                    path ? path : "(no path)", rows, cols, channels);
  *out = NULL;
  coh_nystrom_npy_writer *w = coh_calloc(1, sizeof *w, "an npy writer");
  if (!w) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_atomic_open(&w->file, path);
  if (st != COH_SUCCESS) {
    free(w);
    return st;
  }
  w->rows = rows;
  w->cols = cols;
  w->channels = channels;
  char dict[160];
  if (channels == 1)
    snprintf(dict, sizeof dict, "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, %d), }",
             rows, cols);
  else
    snprintf(dict, sizeof dict, "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, %d, %d), }",
             rows, cols, channels);
  size_t len = strlen(dict), total = 10 + len + 1;
  size_t padded = (total + 63) / 64 * 64, hlen = padded - 10;
  unsigned char pre[10] = {0x93,
                           'N',
                           'U',
                           'M',
                           'P',
                           'Y',
                           1,
                           0,
                           (unsigned char)(hlen & 0xff),
                           (unsigned char)(hlen >> 8)};
  int ok = fwrite(pre, 1, 10, w->file.fp) == 10 && fwrite(dict, 1, len, w->file.fp) == len;
  for (size_t i = len; ok && i + 1 < hlen; i++)
    ok = fputc(' ', w->file.fp) != EOF;
  ok = ok && fputc('\n', w->file.fp) != EOF;
  if (!ok) {
    st = coh_fail(COH_ERROR_IO, "%s: writing the .npy header failed", path);
    coh_nystrom_npy_abort(&w);
    return st;
  }
  *out = w;
  return COH_SUCCESS;
}

coh_status coh_nystrom_npy_write_rows(void *user, int row0, int count, const float *src) {
  coh_nystrom_npy_writer *w = user;
  if (!w || !src || count < 1 || row0 != w->next_row || row0 > w->rows - count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "npy writer: rows %d..%d arrive out of order (next is %d of %d)", row0,
                    row0 + count - 1, w ? w->next_row : 0, w ? w->rows : 0);
  const size_t floats = (size_t)count * (size_t)w->cols * (size_t)w->channels;
  if (fwrite(src, sizeof(float), floats, w->file.fp) != floats)
    return coh_fail(COH_ERROR_IO, "%s: writing rows %d..%d failed: %s", w->file.target_path, row0,
                    row0 + count - 1, strerror(errno));
  w->next_row += count;
  return COH_SUCCESS;
}

coh_status coh_nystrom_npy_commit(coh_nystrom_npy_writer **pw) {
  if (!pw || !*pw) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy writer: NULL");
  coh_nystrom_npy_writer *w = *pw;
  coh_status st;
  if (w->next_row != w->rows) {
    st = coh_fail(COH_ERROR_INTERNAL, "%s: %d of %d rows written at commit", w->file.target_path,
                  w->next_row, w->rows);
    coh_nystrom_npy_abort(pw);
    return st;
  }
  st = coh_atomic_commit(&w->file);
  free(w);
  *pw = NULL;
  return st;
}

void coh_nystrom_npy_abort(coh_nystrom_npy_writer **pw) {
  if (!pw || !*pw) return;
  coh_atomic_abort(&(*pw)->file);
  free(*pw);
  *pw = NULL;
}
