/* Row-block access to float32 .npy matrices, for out-of-core reconstruction: the reader seeks to
 * row blocks of a (rows, cols[, channels]) array without loading it; the writer streams row blocks
 * into a temporary file renamed into place on commit (host/io/atomic_file.h). The header parser
 * accepts what numpy writes for such arrays (format 1.0-3.0, '<f4', C order). */
#include <errno.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "io/atomic_file.h"

struct coh_nystrom_npy_reader {
  FILE *fp;
  char *path;
  int rows, cols, channels;
  long long data_offset;
};

/* The value after 'key': in the header dictionary (NULL when absent). */
static const char *dict_value(const char *header, const char *key) {
  char quoted[2][32];
  snprintf(quoted[0], sizeof quoted[0], "'%s'", key);
  snprintf(quoted[1], sizeof quoted[1], "\"%s\"", key);
  for (int q = 0; q < 2; q++) {
    const char *p = strstr(header, quoted[q]);
    if (!p) continue;
    p += strlen(quoted[q]);
    while (*p == ' ')
      p++;
    if (*p != ':') continue;
    p++;
    while (*p == ' ')
      p++;
    return p;
  }
  return NULL;
}

static coh_status parse_header(const char *path, const char *h, size_t *shape, int *ndim) {
  const char *descr = dict_value(h, "descr");
  const char *order = dict_value(h, "fortran_order");
  const char *sh = dict_value(h, "shape");
  if (!descr || !order || !sh)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s: .npy header lacks descr, fortran_order or shape",
                    path);
  if (strncmp(descr + 1, "<f4", 3) != 0 && strncmp(descr + 1, "=f4", 3) != 0)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "%s: dtype %.6s; streaming needs little-endian float32 ('<f4')", path, descr);
  if (strncmp(order, "False", 5) != 0)
    return coh_fail(COH_ERROR_UNSUPPORTED, "%s: Fortran order; streaming needs C order", path);
  if (*sh != '(') return coh_fail(COH_ERROR_BAD_INPUT, "%s: malformed shape in header", path);
  const char *p = sh + 1;
  *ndim = 0;
  for (;;) {
    while (*p == ' ')
      p++;
    if (*p == ')') break;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(p, &end, 10);
    if (end == p || errno || *ndim >= 3)
      return coh_fail(COH_ERROR_BAD_INPUT, "%s: shape must be (rows, cols) or (rows, cols, ch)",
                      path);
    shape[(*ndim)++] = (size_t)v;
    p = end;
    while (*p == ' ')
      p++;
    if (*p == ',') p++;
  }
  return COH_SUCCESS;
}

coh_status coh_nystrom_npy_open(const char *path, coh_nystrom_npy_reader **out) {
  if (!path || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy reader: NULL argument");
  *out = NULL;
  coh_status st = COH_SUCCESS;
  char *header = NULL;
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
  unsigned char pre[12];
  if (fread(pre, 1, 10, r->fp) != 10 || memcmp(pre, "\x93NUMPY", 6) != 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: not a .npy file (bad magic)", path);
    goto cleanup;
  }
  size_t hlen, prefix;
  if (pre[6] == 1) {
    hlen = (size_t)pre[8] | (size_t)pre[9] << 8;
    prefix = 10;
  } else if (pre[6] == 2 || pre[6] == 3) {
    if (fread(pre + 10, 1, 2, r->fp) != 2) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s: truncated .npy header", path);
      goto cleanup;
    }
    hlen = (size_t)pre[8] | (size_t)pre[9] << 8 | (size_t)pre[10] << 16 | (size_t)pre[11] << 24;
    prefix = 12;
  } else {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "%s: .npy format version %d.%d", path, pre[6], pre[7]);
    goto cleanup;
  }
  if (hlen > (1u << 20)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: .npy header of %zu bytes", path, hlen);
    goto cleanup;
  }
  header = coh_malloc(hlen + 1, "an npy header");
  if (!header) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  if (fread(header, 1, hlen, r->fp) != hlen) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: truncated .npy header", path);
    goto cleanup;
  }
  header[hlen] = '\0';
  size_t shape[3] = {0, 0, 1};
  int ndim = 0;
  COH_TRY(st, parse_header(path, header, shape, &ndim));
  if (ndim < 2 || (ndim == 3 && shape[2] != 1 && shape[2] != 3) || shape[0] < 1 || shape[1] < 1 ||
      shape[0] > INT_MAX || shape[1] > INT_MAX) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "%s: shape of rank %d (%zu, %zu, %zu); a matrix (rows, cols) or (rows, cols, "
                  "1|3) with rows, cols >= 1 is needed",
                  path, ndim, shape[0], ndim > 1 ? shape[1] : 0, ndim > 2 ? shape[2] : 0);
    goto cleanup;
  }
  r->rows = (int)shape[0];
  r->cols = (int)shape[1];
  r->channels = ndim == 3 ? (int)shape[2] : 1;
  r->data_offset = (long long)(prefix + hlen);
  struct stat sb;
  const double need =
      (double)r->data_offset + 4.0 * (double)shape[0] * (double)shape[1] * (double)r->channels;
  if (fstat(fileno(r->fp), &sb) != 0 || (double)sb.st_size < need) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: the header promises %.0f bytes, the file has %lld",
                  path, need, (long long)sb.st_size);
    goto cleanup;
  }
cleanup:
  free(header);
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

coh_status coh_nystrom_npy_read_rows(void *user, int row0, int count, float *dst) {
  coh_nystrom_npy_reader *r = user;
  if (!r || !dst || count < 1 || row0 < 0 || row0 > r->rows - count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "npy reader: rows %d..%d of %d", row0,
                    row0 + count - 1, r ? r->rows : 0);
  const size_t row_floats = (size_t)r->cols * (size_t)r->channels;
  const long long at = r->data_offset + (long long)row0 * (long long)row_floats * 4;
  if (fseeko(r->fp, (off_t)at, SEEK_SET) != 0)
    return coh_fail(COH_ERROR_IO, "%s: seek to row %d: %s", r->path, row0, strerror(errno));
  const size_t floats = (size_t)count * row_floats;
  if (fread(dst, sizeof(float), floats, r->fp) != floats)
    return coh_fail(COH_ERROR_IO, "%s: reading rows %d..%d failed", r->path, row0,
                    row0 + count - 1);
  return COH_SUCCESS;
}

void coh_nystrom_npy_close(coh_nystrom_npy_reader **pr) {
  if (!pr || !*pr) return;
  if ((*pr)->fp) fclose((*pr)->fp);
  free((*pr)->path);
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
