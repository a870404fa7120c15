/* NumPy .npy reading and writing.
 *
 * Layout (numpy.lib.format): "\x93NUMPY", major and minor version bytes, the header length
 * (little-endian uint16 for 1.0, uint32 for 2.0 and 3.0), then a Python dict literal such as
 * "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }" padded with spaces and a final
 * '\n', then the raw C-order payload.
 *
 * Every size the header claims is checked against the file's real size before anything is
 * allocated for it, so a hostile or damaged header can cost at most the header itself. */
#include "coh/npy.h"

#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "atomic_file.h"

#define NPY_MAGIC "\x93NUMPY"
#define NPY_MAGIC_LEN 6
#define NPY_ALIGN 64              /* numpy pads the header so data starts on this boundary */
#define NPY_GROWTH_DIGITS 21      /* numpy's GROWTH_AXIS_MAX_DIGITS spare space, see writer */
#define NPY_MAX_HEADER (1u << 20) /* real headers are ~128 bytes; refuse to buffer absurd ones */
#define NPY_MAX_NESTING 32        /* bounds recursion when skipping values we do not use */
#define NPY_STRINGIFY_(x) #x
#define NPY_STRINGIFY(x) NPY_STRINGIFY_(x)
#define NPY_STR_MAX 64 /* longest string value we need to keep (keys, descr) */

/* ---- small helpers --------------------------------------------------------------------------- */

static int host_is_little_endian(void) {
  const uint16_t one = 1;
  unsigned char first;
  memcpy(&first, &one, 1);
  return first == 1;
}

static void swap_bytes(unsigned char *data, size_t count, size_t item) {
  for (size_t i = 0; i < count; i++, data += item)
    for (size_t a = 0, b = item - 1; a < b; a++, b--) {
      unsigned char t = data[a];
      data[a] = data[b];
      data[b] = t;
    }
}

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
static coh_status decode_descr(const npy_header *h, coh_dtype *dtype, int *swap) {
  static const char *supported = "supported: '<f4', '<f8', '|u1', '<i4' and big-endian '>f4', "
                                 "'>f8', '>i4'";
  if (!h->descr_is_string)
    return coh_fail(COH_ERROR_UNSUPPORTED, "structured dtype %s is not supported (%s)", h->descr,
                    supported);
  const char *d = h->descr;
  char order = d[0];
  const char *code = d + 1;
  if (strcmp(code, "u1") == 0 && (order == '|' || order == '<' || order == '>' || order == '=')) {
    *dtype = COH_DTYPE_U8;
    *swap = 0;
    return COH_SUCCESS;
  }
  if (order == '<' || order == '>') {
    int found = 1;
    if (strcmp(code, "f4") == 0)
      *dtype = COH_DTYPE_F32;
    else if (strcmp(code, "f8") == 0)
      *dtype = COH_DTYPE_F64;
    else if (strcmp(code, "i4") == 0)
      *dtype = COH_DTYPE_I32;
    else
      found = 0;
    if (found) {
      *swap = (order == '<') != host_is_little_endian();
      return COH_SUCCESS;
    }
  }
  char shown[NPY_STR_MAX * 4 + 8]; /* the descr came from the file: escape it */
  return coh_fail(COH_ERROR_UNSUPPORTED, "dtype %s is not supported (%s)",
                  excerpt(d, strlen(d), shown, sizeof shown), supported);
}

/* ---- reading --------------------------------------------------------------------------------- */

static coh_status read_exact(FILE *fp, void *buf, size_t n, const char *what) {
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
static coh_status read_preamble(FILE *fp, uint64_t file_size, size_t *header_len,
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
  coh_status st = read_exact(fp, pre + 8, (size_t)len_bytes, "header length");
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
  *header_len = hlen;
  *header_start = start;
  return COH_SUCCESS;
}

/* Checks the claimed payload size against what the file really holds. */
static coh_status check_payload(const npy_header *h, coh_dtype dtype, uint64_t available,
                                size_t *bytes_out) {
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
  *bytes_out = bytes;
  return COH_SUCCESS;
}

static coh_status read_open_file(FILE *fp, coh_array *out) {
  coh_status st = COH_SUCCESS;
  char *header = NULL;
  npy_header h;
  coh_dtype dtype = COH_DTYPE_F32;
  int swap = 0;
  size_t header_len = 0, header_start = 0, bytes = 0;
  struct stat sb;
  if (fstat(fileno(fp), &sb) != 0)
    return coh_fail(COH_ERROR_IO, "fstat failed: %s", strerror(errno));
  if (S_ISDIR(sb.st_mode)) return coh_fail(COH_ERROR_IO, "it is a directory");
  /* The size bounds every later claim, so only regular files (with a known size) are read. */
  if (!S_ISREG(sb.st_mode)) return coh_fail(COH_ERROR_IO, "not a regular file");
  uint64_t file_size = (uint64_t)sb.st_size;

  COH_TRY(st, read_preamble(fp, file_size, &header_len, &header_start));
  header = coh_malloc(header_len + 1, "an .npy header");
  if (!header) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, read_exact(fp, header, header_len, "header"));
  header[header_len] = '\0';

  COH_TRY(st, parse_header(header, header_len, &h));
  COH_TRY(st, decode_descr(&h, &dtype, &swap));
  if (h.fortran_order) {
    st = coh_fail(COH_ERROR_UNSUPPORTED,
                  "Fortran-order arrays ('fortran_order': True) are not supported; save a "
                  "C-order array (numpy.ascontiguousarray)");
    goto cleanup;
  }
  COH_TRY(st, check_payload(&h, dtype, file_size - header_start - header_len, &bytes));
  COH_TRY(st, coh_array_alloc(out, dtype, h.ndim, h.shape));
  COH_TRY(st, read_exact(fp, out->data, bytes, "array data"));
  if (swap) swap_bytes(out->data, bytes / coh_dtype_size(dtype), coh_dtype_size(dtype));

cleanup:
  free(header);
  if (st != COH_SUCCESS) coh_array_free(out);
  return st;
}

coh_status coh_npy_read(const char *path, coh_array *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!path || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_npy_read: path and out must not be NULL");
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "cannot open '%s' for reading: %s", path, strerror(errno));
  coh_status st = read_open_file(fp, out);
  fclose(fp);
  if (st != COH_SUCCESS) coh_fail_context(st, "reading '%s'", path);
  return st;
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
  int little = host_is_little_endian();
  switch (dtype) {
  case COH_DTYPE_F32: return little ? "<f4" : ">f4";
  case COH_DTYPE_F64: return little ? "<f8" : ">f8";
  case COH_DTYPE_U8: return "|u1";
  case COH_DTYPE_I32: return little ? "<i4" : ">i4";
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
