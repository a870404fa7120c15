/* The one .npy header reader (host/io/npy_internal.h).
 *
 * Layout (numpy.lib.format): "\x93NUMPY", major and minor version bytes, the header length
 * (little-endian uint16 for 1.0, uint32 for 2.0 and 3.0), then a Python dict literal such as
 * "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }" padded with spaces and a final
 * '\n', then the raw payload (C or Fortran order, as the header says).
 *
 * Every size the header claims is checked against the file's real size before anything is
 * allocated for it, so a hostile or damaged header can cost at most the header itself. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "npy_internal.h"

#define NPY_MAX_HEADER (1u << 20) /* real headers are ~128 bytes; refuse to buffer absurd ones */
#define NPY_MAX_NESTING 32        /* bounds recursion when skipping values we do not use */
#define NPY_STRINGIFY_(x) #x
#define NPY_STRINGIFY(x) NPY_STRINGIFY_(x)
#define NPY_STR_MAX 64 /* longest string value we need to keep (keys, descr) */

/* Writes a printable, quoted excerpt of untrusted bytes into buf, for error messages. */
static const char *excerpt(const char *s, size_t n, char *buf, size_t cap) {
  size_t o = 0, limit = cap > 8 ? cap - 8 : 0; /* leave room for an escape, "..." and NUL */
  buf[o++] = '\'';
  for (size_t i = 0; i < n && o < limit; i++) {
    unsigned char c = (unsigned char)s[i];
    if (c >= 0x20 && c < 0x7f && c != '\\')
      buf[o++] = (char)c;
    else if (c == '\n')
      o += (size_t)snprintf(buf + o, cap - o, "\\n");
    else
      o += (size_t)snprintf(buf + o, cap - o, "\\x%02x", c);
    if (i + 1 < n && o >= limit) o += (size_t)snprintf(buf + o, cap - o, "...");
  }
  buf[o++] = '\'';
  buf[o] = '\0';
  return buf;
}

/* ---- header dictionary parser -------------------------------------------------------------------
 * Parses the subset of Python literal syntax that .npy headers use: a dict with string keys,
 * string / bool / int-tuple values, in any order, any whitespace, optional trailing commas, either
 * quote style. Values of unknown keys (and structured descrs) are skipped generically. */

typedef struct npy_cursor {
  const char *begin, *p, *end;
} npy_cursor;

typedef struct npy_header {
  int have_descr, have_fortran, have_shape;
  char descr[NPY_STR_MAX];
  int descr_is_string; /* 0: a list or other structure (a structured dtype) */
  int fortran_order;
  int ndim;
  size_t shape[COH_MAX_DIMS];
} npy_header;

static coh_status syntax_error(const npy_cursor *c, const char *expected) {
  char found[48];
  size_t left = (size_t)(c->end - c->p);
  if (left == 0)
    strcpy(found, "the end of the header");
  else
    excerpt(c->p, left < 16 ? left : 16, found, sizeof found);
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "malformed header dictionary: expected %s at offset %zu, found %s", expected,
                  (size_t)(c->p - c->begin), found);
}

static void skip_space(npy_cursor *c) {
  while (c->p < c->end && (*c->p == ' ' || *c->p == '\t' || *c->p == '\n' || *c->p == '\r'))
    c->p++;
}

/* Consumes ch (after whitespace) if it is next; returns whether it was. */
static int accept(npy_cursor *c, char ch) {
  skip_space(c);
  if (c->p < c->end && *c->p == ch) {
    c->p++;
    return 1;
  }
  return 0;
}

static int is_name_char(char ch) {
  return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
         ch == '_' || ch == '.' || ch == '+' || ch == '-';
}

/* A quoted string, optionally with a u/b prefix (Python 2 era writers). Content longer than
 * NPY_STR_MAX-1 is truncated in out but still consumed; *full_len reports the real length. */
static coh_status parse_string(npy_cursor *c, char *out, size_t *full_len) {
  skip_space(c);
  if (c->p < c->end && (*c->p == 'u' || *c->p == 'b') && c->p + 1 < c->end &&
      (c->p[1] == '\'' || c->p[1] == '"'))
    c->p++;
  if (c->p >= c->end || (*c->p != '\'' && *c->p != '"')) return syntax_error(c, "a quoted string");
  char quote = *c->p++;
  size_t n = 0;
  while (c->p < c->end && *c->p != quote) {
    if (*c->p == '\n') break;
    if (*c->p == '\\' && c->p + 1 < c->end) c->p++; /* keep the escaped character as is */
    if (n + 1 < NPY_STR_MAX) out[n] = *c->p;
    n++;
    c->p++;
  }
  if (c->p >= c->end || *c->p != quote) return syntax_error(c, "the closing quote of a string");
  c->p++;
  out[n < NPY_STR_MAX ? n : NPY_STR_MAX - 1] = '\0';
  if (full_len) *full_len = n;
  return COH_SUCCESS;
}

/* A bare word: True, False, None or a number. */
static size_t scan_name(npy_cursor *c, const char **start) {
  skip_space(c);
  *start = c->p;
  while (c->p < c->end && is_name_char(*c->p))
    c->p++;
  return (size_t)(c->p - *start);
}

static coh_status skip_value(npy_cursor *c, int depth);

/* Skips the items of a (), [] or {} container whose opening bracket was consumed. */
static coh_status skip_container(npy_cursor *c, char close, int is_dict, int depth) {
  for (;;) {
    if (accept(c, close)) return COH_SUCCESS;
    coh_status st = skip_value(c, depth + 1);
    if (st != COH_SUCCESS) return st;
    if (is_dict) {
      if (!accept(c, ':')) return syntax_error(c, "':'");
      if ((st = skip_value(c, depth + 1)) != COH_SUCCESS) return st;
    }
    if (accept(c, close)) return COH_SUCCESS;
    if (!accept(c, ',')) return syntax_error(c, "',' or a closing bracket");
  }
}

static coh_status skip_value(npy_cursor *c, int depth) {
  if (depth > NPY_MAX_NESTING)
    return syntax_error(c, "values nested at most " NPY_STRINGIFY(NPY_MAX_NESTING) " deep");
  skip_space(c);
  if (accept(c, '(')) return skip_container(c, ')', 0, depth);
  if (accept(c, '[')) return skip_container(c, ']', 0, depth);
  if (accept(c, '{')) return skip_container(c, '}', 1, depth);
  if (c->p < c->end && (*c->p == '\'' || *c->p == '"' ||
                        ((*c->p == 'u' || *c->p == 'b') && c->p + 1 < c->end &&
                         (c->p[1] == '\'' || c->p[1] == '"')))) {
    char scratch[NPY_STR_MAX];
    return parse_string(c, scratch, NULL);
  }
  const char *start;
  if (scan_name(c, &start) == 0) return syntax_error(c, "a value");
  return COH_SUCCESS;
}

static coh_status parse_descr(npy_cursor *c, npy_header *h) {
  skip_space(c);
  const char *start = c->p;
  if (c->p < c->end && (*c->p == '[' || *c->p == '(' || *c->p == '{')) {
    /* A structured or sub-array dtype: remember an excerpt to name it in the error. */
    coh_status st = skip_value(c, 0);
    if (st != COH_SUCCESS) return st;
    excerpt(start, (size_t)(c->p - start), h->descr, sizeof h->descr);
    h->descr_is_string = 0;
    return COH_SUCCESS;
  }
  size_t len;
  coh_status st = parse_string(c, h->descr, &len);
  if (st != COH_SUCCESS) return st;
  if (len >= sizeof h->descr) strcpy(h->descr + sizeof h->descr - 4, "...");
  h->descr_is_string = 1;
  return COH_SUCCESS;
}

static coh_status parse_bool(npy_cursor *c, int *out) {
  const char *start;
  size_t n = scan_name(c, &start);
  if (n == 4 && memcmp(start, "True", 4) == 0)
    *out = 1;
  else if (n == 5 && memcmp(start, "False", 5) == 0)
    *out = 0;
  else {
    c->p = start;
    return syntax_error(c, "True or False for 'fortran_order'");
  }
  return COH_SUCCESS;
}

/* A non-negative decimal integer that must fit size_t; Python 2 'L' suffixes are accepted. */
static coh_status parse_dim(npy_cursor *c, size_t *out) {
  skip_space(c);
  const char *start = c->p;
  if (c->p < c->end && *c->p == '-') {
    char found[32];
    size_t left = (size_t)(c->end - c->p);
    return coh_fail(COH_ERROR_BAD_INPUT, "header shape has a negative dimension %s",
                    excerpt(c->p, left < 8 ? left : 8, found, sizeof found));
  }
  if (c->p < c->end && *c->p == '+') c->p++;
  if (c->p >= c->end || *c->p < '0' || *c->p > '9') {
    c->p = start;
    return syntax_error(c, "a dimension (a non-negative integer)");
  }
  size_t v = 0;
  while (c->p < c->end && *c->p >= '0' && *c->p <= '9') {
    unsigned d = (unsigned)(*c->p++ - '0');
    if (v > (SIZE_MAX - d) / 10) {
      while (c->p < c->end && *c->p >= '0' && *c->p <= '9')
        c->p++;
      return coh_fail(COH_ERROR_BAD_INPUT, "header shape dimension %.*s is too large",
                      (int)(c->p - start < 40 ? c->p - start : 40), start);
    }
    v = v * 10 + d;
  }
  if (c->p < c->end && (*c->p == 'L' || *c->p == 'l')) c->p++;
  *out = v;
  return COH_SUCCESS;
}

/* A tuple of dimensions: "()", "(5,)", "(3, 4)" or "(3, 4,)". */
static coh_status parse_shape(npy_cursor *c, npy_header *h) {
  if (!accept(c, '(')) return syntax_error(c, "a shape tuple such as (3, 4)");
  h->ndim = 0;
  if (accept(c, ')')) return COH_SUCCESS;
  int commas = 0;
  for (;;) {
    size_t dim = 0;
    coh_status st = parse_dim(c, &dim);
    if (st != COH_SUCCESS) return st;
    if (h->ndim == COH_MAX_DIMS)
      return coh_fail(COH_ERROR_UNSUPPORTED, "arrays of more than %d dimensions are not supported",
                      COH_MAX_DIMS);
    h->shape[h->ndim++] = dim;
    if (accept(c, ')')) break;
    if (!accept(c, ',')) return syntax_error(c, "',' or ')' in the shape tuple");
    commas++;
    if (accept(c, ')')) break;
  }
  /* Python reads "(5)" as the integer 5, not a tuple; numpy rejects it, and so do we. */
  if (h->ndim == 1 && commas == 0)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "header shape (%zu) is not a tuple; a one-dimensional shape is written (%zu,)",
                    h->shape[0], h->shape[0]);
  return COH_SUCCESS;
}

static coh_status parse_entry(npy_cursor *c, npy_header *h) {
  char key[NPY_STR_MAX];
  coh_status st = parse_string(c, key, NULL);
  if (st != COH_SUCCESS) return st;
  if (!accept(c, ':')) return syntax_error(c, "':' after a key");
  /* Repeated keys: the last one wins, as in a Python dict literal. */
  if (strcmp(key, "descr") == 0) {
    h->have_descr = 1;
    return parse_descr(c, h);
  }
  if (strcmp(key, "fortran_order") == 0) {
    h->have_fortran = 1;
    return parse_bool(c, &h->fortran_order);
  }
  if (strcmp(key, "shape") == 0) {
    h->have_shape = 1;
    return parse_shape(c, h);
  }
  return skip_value(c, 0); /* numpy never writes other keys; tolerate them */
}

static coh_status parse_header(const char *text, size_t len, npy_header *h) {
  npy_cursor c = {text, text, text + len};
  memset(h, 0, sizeof *h);
  if (!accept(&c, '{')) return syntax_error(&c, "'{' opening the header dictionary");
  for (;;) {
    if (accept(&c, '}')) break;
    coh_status st = parse_entry(&c, h);
    if (st != COH_SUCCESS) return st;
    if (accept(&c, '}')) break;
    if (!accept(&c, ',')) return syntax_error(&c, "',' or '}' after a dictionary entry");
  }
  /* Padding is spaces and '\n'; tolerate NULs that some writers use instead. */
  while (c.p < c.end &&
         (*c.p == ' ' || *c.p == '\t' || *c.p == '\n' || *c.p == '\r' || *c.p == '\0'))
    c.p++;
  if (c.p != c.end) return syntax_error(&c, "only padding after the header dictionary");
  const char *missing = !h->have_descr     ? "descr"
                        : !h->have_fortran ? "fortran_order"
                        : !h->have_shape   ? "shape"
                                           : NULL;
  if (missing) return coh_fail(COH_ERROR_BAD_INPUT, "header dictionary has no '%s' key", missing);
  return COH_SUCCESS;
}

/* Maps a descr to a dtype and whether the payload needs byte swapping on this host. */

typedef struct npy_type {
  const char *code; /* descr without its byte-order character */
  coh_dtype dtype;
} npy_type;

static const npy_type npy_types[] = {
    {"b1", COH_DTYPE_BOOL}, {"u1", COH_DTYPE_U8},  {"i2", COH_DTYPE_I16}, {"i4", COH_DTYPE_I32},
    {"i8", COH_DTYPE_I64},  {"f2", COH_DTYPE_F16}, {"f4", COH_DTYPE_F32}, {"f8", COH_DTYPE_F64},
};

static coh_status decode_descr(const npy_header *h, coh_dtype *dtype, int *swap) {
  static const char *supported = "supported: bool, uint8, int16, int32, int64, float16, float32 "
                                 "and float64 ('|b1', '|u1', '<i2', '<i4', '<i8', '<f2', '<f4', "
                                 "'<f8'), either byte order ('>' or '<')";
  if (!h->descr_is_string)
    return coh_fail(COH_ERROR_UNSUPPORTED, "structured dtype %s is not supported (%s)", h->descr,
                    supported);
  const char order = h->descr[0];
  for (size_t i = 0; order && i < sizeof npy_types / sizeof npy_types[0]; i++) {
    if (strcmp(h->descr + 1, npy_types[i].code) != 0) continue;
    const int single_byte = coh_dtype_size(npy_types[i].dtype) == 1;
    /* numpy writes '|' for single bytes and '<' or '>' otherwise; '=' means the host's order. */
    if (order == '=' || (single_byte && (order == '|' || order == '<' || order == '>')) ||
        (!single_byte && (order == '<' || order == '>'))) {
      *dtype = npy_types[i].dtype;
      *swap = !single_byte && order != '=' && (order == '<') != coh_npy_host_little();
      return COH_SUCCESS;
    }
  }
  char shown[NPY_STR_MAX * 4 + 8]; /* the descr came from the file: escape it */
  return coh_fail(COH_ERROR_UNSUPPORTED, "dtype %s is not supported (%s)",
                  excerpt(h->descr, strlen(h->descr), shown, sizeof shown), supported);
}

/* ---- the preamble and the payload's size ---- */

coh_status coh_npy_read_exact(FILE *fp, void *buf, size_t n, const char *what) {
  if (fread(buf, 1, n, fp) == n) return COH_SUCCESS;
  if (ferror(fp)) return coh_fail(COH_ERROR_IO, "reading the %s failed: %s", what, strerror(errno));
  /* The size was checked against fstat(), so a short read means the file shrank meanwhile. */
  return coh_fail(COH_ERROR_BAD_INPUT, "the file ended while reading the %s", what);
}

static uint32_t read_le(const unsigned char *b, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; i--)
    v = (v << 8) | b[i];
  return v;
}

/* Reads magic, version and header length; leaves fp at the start of the header text. */
static coh_status read_preamble(FILE *fp, uint64_t file_size, int *version, size_t *header_len,
                                size_t *header_start) {
  unsigned char pre[12];
  char found[64];
  size_t got = fread(pre, 1, NPY_MAGIC_LEN + 2, fp);
  if (got < NPY_MAGIC_LEN + 2 && ferror(fp))
    return coh_fail(COH_ERROR_IO, "reading the preamble failed: %s", strerror(errno));
  if (got < NPY_MAGIC_LEN + 2 || memcmp(pre, NPY_MAGIC, NPY_MAGIC_LEN) != 0)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "not an .npy file: expected the magic '\\x93NUMPY' and a version, found %s "
                    "(file is %llu bytes)",
                    excerpt((const char *)pre, got, found, sizeof found),
                    (unsigned long long)file_size);
  int major = pre[6], minor = pre[7];
  if (!((major == 1 || major == 2 || major == 3) && minor == 0))
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "unsupported .npy format version %d.%d (1.0, 2.0 and 3.0 are supported)", major,
                    minor);
  int len_bytes = major == 1 ? 2 : 4; /* 2.0 widened the header length to 32 bits */
  size_t start = NPY_MAGIC_LEN + 2 + (size_t)len_bytes;
  if (file_size < start)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "file is %llu bytes, too short for a version %d.0 preamble",
                    (unsigned long long)file_size, major);
  coh_status st = coh_npy_read_exact(fp, pre + 8, (size_t)len_bytes, "header length");
  if (st != COH_SUCCESS) return st;
  uint32_t hlen = read_le(pre + 8, len_bytes);
  if ((uint64_t)hlen > file_size - start)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "header length %lu reaches beyond the end of the file (%llu bytes follow the "
                    "preamble)",
                    (unsigned long)hlen, (unsigned long long)(file_size - start));
  if (hlen > NPY_MAX_HEADER)
    return coh_fail(COH_ERROR_BAD_INPUT, "header length %lu exceeds the limit of %u bytes",
                    (unsigned long)hlen, NPY_MAX_HEADER);
  *version = major;
  *header_len = hlen;
  *header_start = start;
  return COH_SUCCESS;
}

/* Checks the claimed payload size against what the file really holds. */
static coh_status check_payload(const npy_header *h, coh_dtype dtype, uint64_t available,
                                size_t *count_out, size_t *bytes_out) {
  size_t count = 1;
  for (int i = 0; i < h->ndim; i++)
    count = h->shape[i] ? count : 0; /* (0, 2**63) is valid */
  for (int i = 0; i < h->ndim && count; i++) {
    if (count > SIZE_MAX / h->shape[i])
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "header shape's element count overflows at dimension %d (%zu)", i,
                      h->shape[i]);
    count *= h->shape[i];
  }
  size_t item = coh_dtype_size(dtype);
  if (count > SIZE_MAX / item)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "header shape's byte size overflows (%zu elements of %zu bytes)", count, item);
  size_t bytes = count * item;
  if ((uint64_t)bytes > available)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "truncated data: expected %zu bytes of data (%zu x %s), file has %llu", bytes,
                    count, coh_dtype_name(dtype), (unsigned long long)available);
  *count_out = count;
  *bytes_out = bytes;
  return COH_SUCCESS;
}

coh_status coh_npy_read_layout(FILE *fp, coh_npy_layout *out) {
  coh_status st = COH_SUCCESS;
  char *header = NULL;
  npy_header h;
  size_t header_len = 0, header_start = 0;
  struct stat sb;
  memset(out, 0, sizeof *out);
  if (fstat(fileno(fp), &sb) != 0)
    return coh_fail(COH_ERROR_IO, "fstat failed: %s", strerror(errno));
  if (S_ISDIR(sb.st_mode)) return coh_fail(COH_ERROR_IO, "it is a directory");
  /* The size bounds every later claim, so only regular files (with a known size) are read. */
  if (!S_ISREG(sb.st_mode)) return coh_fail(COH_ERROR_IO, "not a regular file");
  const uint64_t file_size = (uint64_t)sb.st_size;

  COH_TRY(st, read_preamble(fp, file_size, &out->version, &header_len, &header_start));
  header = coh_malloc(header_len + 1, "an .npy header");
  if (!header) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, coh_npy_read_exact(fp, header, header_len, "header"));
  header[header_len] = '\0';
  COH_TRY(st, parse_header(header, header_len, &h));
  COH_TRY(st, decode_descr(&h, &out->dtype, &out->swap));
  out->data_offset = header_start + header_len;
  COH_TRY(st, check_payload(&h, out->dtype, file_size - out->data_offset, &out->count,
                            &out->data_bytes));
  out->fortran_order = h.fortran_order;
  out->ndim = h.ndim;
  memcpy(out->shape, h.shape, sizeof h.shape);
cleanup:
  free(header);
  return st;
}
