#include "io/mesh_counts.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "core/error.h"

enum { HEADER_BYTES = 8192 }; /* counts come early in both formats; later bytes are data */

static coh_status check(const char *path, const char *what, unsigned long long count,
                        uint64_t file_size) {
  if (count <= file_size) return COH_SUCCESS;
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "mesh '%s': the header claims %llu %s, more than its %llu bytes can hold", path,
                  count, what, (unsigned long long)file_size);
}

/* The next decimal number after p, skipping blanks and '#' comments; ULLONG_MAX when it
 * overflows, 0 with *end = NULL when there is none. */
static unsigned long long next_number(const char *p, const char **end) {
  for (;;) {
    while (*p && isspace((unsigned char)*p))
      p++;
    if (*p != '#') break;
    while (*p && *p != '\n')
      p++;
  }
  if (!isdigit((unsigned char)*p)) {
    *end = NULL;
    return 0;
  }
  char *stop;
  errno = 0;
  unsigned long long v = strtoull(p, &stop, 10);
  *end = stop;
  return errno ? ULLONG_MAX : v;
}

/* "[ST][C][N][4][n]OFF [nv nf ne]": the first two numbers after the keyword. */
static coh_status check_off(const char *text, const char *path, uint64_t file_size) {
  const char *p = strstr(text, "OFF");
  if (!p) return COH_SUCCESS;
  p += 3;
  const char *end;
  const unsigned long long nv = next_number(p, &end);
  if (!end) return COH_SUCCESS;
  const unsigned long long nf = next_number(end, &end);
  coh_status st = check(path, "vertices", nv, file_size);
  return st == COH_SUCCESS && end ? check(path, "faces", nf, file_size) : st;
}

/* ---- PLY: the header parsed, and binary data walked, before Assimp sees it ---- */

enum { PLY_MAX_ELEMENTS = 16, PLY_MAX_PROPERTIES = 64 };
enum { PLY_VERTEX = 1, PLY_FACE = 2 };

typedef struct ply_property {
  int list;             /* "property list COUNT ITEM NAME" */
  int size, count_size; /* bytes of the scalar (or list item) and of the list's count */
} ply_property;

typedef struct ply_element {
  unsigned long long count;
  int kind; /* PLY_VERTEX, PLY_FACE or 0 */
  int properties;
  ply_property property[PLY_MAX_PROPERTIES];
} ply_element;

static int ply_type_size(const char *t) {
  static const char *const names[] = {"char",  "uchar",   "int8",   "uint8",  "short", "ushort",
                                      "int16", "uint16",  "int",    "uint",   "int32", "uint32",
                                      "float", "float32", "double", "float64"};
  static const int sizes[] = {1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 4, 4, 8, 8};
  for (size_t i = 0; i < sizeof sizes / sizeof *sizes; i++)
    if (strcmp(t, names[i]) == 0) return sizes[i];
  return 0;
}

static coh_status ply_bad(const char *path, const char *why, int line) {
  return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': PLY header line %d: %s", path, line, why);
}

/* One header line into the element list. */
static coh_status ply_line(char *line, int number, const char *path, uint64_t file_size,
                           ply_element *el, int *elements, int *binary) {
  char *word[6] = {0};
  int words = 0;
  char *save = NULL;
  for (char *tok = strtok_r(line, " \t\r", &save); tok && words < 6;
       tok = strtok_r(NULL, " \t\r", &save))
    word[words++] = tok;
  if (words == 0 || !strcmp(word[0], "comment") || !strcmp(word[0], "obj_info")) return COH_SUCCESS;
  if (!strcmp(word[0], "format")) {
    if (words < 2) return ply_bad(path, "format without a name", number);
    *binary = strcmp(word[1], "ascii") != 0;
    if (*binary && strcmp(word[1], "binary_little_endian") && strcmp(word[1], "binary_big_endian"))
      return ply_bad(path, "unknown format", number);
    return COH_SUCCESS;
  }
  if (!strcmp(word[0], "element")) {
    const char *end;
    if (words < 3 || *elements == PLY_MAX_ELEMENTS)
      return ply_bad(path, "an element without a count, or too many elements", number);
    const unsigned long long n = next_number(word[2], &end);
    if (!end || *end) return ply_bad(path, "an element count that is not a number", number);
    coh_status st = check(path, "elements", n, file_size);
    if (st != COH_SUCCESS) return st;
    const int kind = !strcmp(word[1], "vertex") ? PLY_VERTEX
                     : !strcmp(word[1], "face") ? PLY_FACE
                                                : 0;
    el[(*elements)++] = (ply_element){n, kind, 0, {{0, 0, 0}}};
    return COH_SUCCESS;
  }
  if (!strcmp(word[0], "property")) {
    if (*elements == 0) return ply_bad(path, "a property before any element", number);
    ply_element *e = &el[*elements - 1];
    if (e->properties == PLY_MAX_PROPERTIES) return ply_bad(path, "too many properties", number);
    ply_property *p = &e->property[e->properties++];
    p->list = words >= 2 && !strcmp(word[1], "list");
    p->size = ply_type_size(p->list ? (words >= 4 ? word[3] : "") : (words >= 3 ? word[1] : ""));
    p->count_size = p->list ? ply_type_size(words >= 3 ? word[2] : "") : 0;
    if (!p->size || (p->list && !p->count_size))
      return ply_bad(path, "a property of unknown type", number);
    return COH_SUCCESS;
  }
  return ply_bad(path, "an unknown keyword", number);
}

/* An unsigned little- or big-endian integer of `size` bytes (at most 8). */
static uint64_t ply_uint(const unsigned char *c, int size, int big_endian) {
  uint64_t v = 0;
  for (int k = 0; k < size && k < 8; k++)
    v |= (uint64_t)c[big_endian ? size - 1 - k : k] << (8 * k);
  return v;
}

/* A face's index list: every index (read as unsigned, so a negative one is huge) below the
 * vertex count, since Assimp's binary reader indexes its vertex array with them unchecked. */
static coh_status ply_face_indices(FILE *fp, const char *path, uint64_t n, int size, int big_endian,
                                   unsigned long long face, unsigned long long vertices) {
  for (uint64_t k = 0; k < n; k++) {
    unsigned char c[8];
    if (fread(c, 1, (size_t)size, fp) != (size_t)size)
      return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': binary PLY data ends in face %llu", path,
                      face);
    const uint64_t index = ply_uint(c, size, big_endian);
    if (index >= vertices)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "mesh '%s': face %llu uses vertex index %llu of %llu vertices", path, face,
                      (unsigned long long)index, vertices);
  }
  return COH_SUCCESS;
}

/* Binary data: every element's bytes, list counts read as they come, within the file; face
 * index lists checked against the vertex count. */
static coh_status ply_walk(FILE *fp, const char *path, uint64_t left, const ply_element *el,
                           int elements, int big_endian) {
  unsigned long long vertices = 0;
  for (int e = 0; e < elements; e++)
    if (el[e].kind == PLY_VERTEX) vertices = el[e].count;
  for (int e = 0; e < elements; e++)
    for (unsigned long long i = 0; i < el[e].count; i++)
      for (int q = 0; q < el[e].properties; q++) {
        const ply_property *p = &el[e].property[q];
        uint64_t bytes = (uint64_t)p->size;
        if (p->list) {
          unsigned char c[8] = {0}; /* a count may be declared with an 8-byte type */
          if ((uint64_t)p->count_size > left ||
              fread(c, 1, (size_t)p->count_size, fp) != (size_t)p->count_size)
            goto truncated;
          left -= (uint64_t)p->count_size;
          const uint64_t n = ply_uint(c, p->count_size, big_endian);
          bytes = n * (uint64_t)p->size;
          if (el[e].kind == PLY_FACE && p->size <= 8) {
            if (n == 0) /* Assimp's triangulation asserts (abort) on a face without vertices */
              return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': face %llu has no vertices", path, i);
            if (bytes > left) goto truncated;
            coh_status st = ply_face_indices(fp, path, n, p->size, big_endian, i, vertices);
            if (st != COH_SUCCESS) return st;
            left -= bytes;
            continue;
          }
        }
        if (bytes > left || fseek(fp, (long)bytes, SEEK_CUR) != 0) goto truncated;
        left -= bytes;
      }
  return COH_SUCCESS;
truncated:
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "mesh '%s': binary PLY data ends before its header's elements", path);
}

/* ASCII data, one element per line: a face's list (its first property) must have vertices, all
 * below the vertex count, as in binary data. Lines too long for the buffer are left to Assimp. */
static coh_status ply_walk_ascii(FILE *fp, const char *path, const ply_element *el, int elements) {
  unsigned long long vertices = 0;
  for (int e = 0; e < elements; e++)
    if (el[e].kind == PLY_VERTEX) vertices = el[e].count;
  char line[4096];
  for (int e = 0; e < elements; e++)
    for (unsigned long long i = 0; i < el[e].count; i++) {
      if (!fgets(line, sizeof line, fp)) return COH_SUCCESS; /* short data: Assimp says so */
      if (!strchr(line, '\n') && !feof(fp)) return COH_SUCCESS;
      if (el[e].kind != PLY_FACE || el[e].properties < 1 || !el[e].property[0].list) continue;
      char *p = line, *end;
      const long long n = strtoll(p, &end, 10);
      if (end == p) continue; /* not a number: Assimp's parser reports it */
      if (n <= 0)
        return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': face %llu has %lld vertices", path, i, n);
      for (long long k = 0; k < n; k++) {
        p = end;
        const long long index = strtoll(p, &end, 10);
        if (end == p) break;
        if (index < 0 || (unsigned long long)index >= vertices)
          return coh_fail(COH_ERROR_BAD_INPUT,
                          "mesh '%s': face %llu uses vertex index %lld of %llu vertices", path, i,
                          index, vertices);
      }
    }
  return COH_SUCCESS;
}

static coh_status check_ply(FILE *fp, char *text, const char *path, uint64_t file_size) {
  /* A line of its own: "end_header" inside a comment does not end the header (Assimp reads on). */
  char *header_end = strstr(text, "\nend_header");
  if (header_end) header_end++;
  if (!header_end)
    return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': no PLY end_header in its first %d bytes", path,
                    HEADER_BYTES);
  /* The data start right after "end_header" and its line end (Assimp reads them from there). */
  char *data = header_end + strlen("end_header");
  if (*data == '\r') data++;
  if (*data != '\n')
    return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': PLY end_header not followed by a line end",
                    path);
  data++;
  *header_end = '\0';
  ply_element el[PLY_MAX_ELEMENTS];
  int elements = 0, binary = 0, number = 1;
  coh_status st = COH_SUCCESS;
  for (char *line = strchr(text, '\n') + 1; st == COH_SUCCESS && line && *line; number++) {
    char *next = strchr(line, '\n');
    if (next) *next++ = '\0';
    st = ply_line(line, number + 1, path, file_size, el, &elements, &binary);
    line = next;
  }
  if (st != COH_SUCCESS) return st;
  int kinds = 0;
  for (int e = 0; e < elements; e++)
    kinds |= el[e].kind;
  if (kinds != (PLY_VERTEX | PLY_FACE))
    return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': the PLY header declares no %s element", path,
                    kinds & PLY_VERTEX ? "face" : "vertex");
  const long offset = (long)(data - text);
  if (fseek(fp, offset, SEEK_SET) != 0) return COH_SUCCESS; /* the read error is reported later */
  if (!binary) return ply_walk_ascii(fp, path, el, elements);
  return ply_walk(fp, path, file_size - (uint64_t)offset, el, elements,
                  strstr(text, "binary_big_endian") != NULL);
}

coh_status coh_mesh_check_counts(FILE *fp, const char *path, uint64_t file_size) {
  char text[HEADER_BYTES + 1];
  const size_t n = fread(text, 1, HEADER_BYTES, fp);
  text[n] = '\0';
  for (size_t i = 0; i < n; i++)
    if (text[i] == '\0') text[i] = ' '; /* binary data after the header stays out of the way */
  if (n >= 3 && strncasecmp(text, "ply", 3) == 0) { /* Assimp matches it in any case */
    /* Assimp takes any "ply..." start for PLY, and looped forever on "ply" and garbage */
    if (n < 4 || (text[3] != '\n' && text[3] != '\r'))
      return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': a PLY file's first line must be 'ply'",
                      path);
    return check_ply(fp, text, path, file_size);
  }
  const char *first = text;
  while (*first && isspace((unsigned char)*first))
    first++;
  /* the OFF keyword family: OFF, COFF, NOFF, STOFF, 4OFF, nOFF and their combinations */
  const size_t prefix = strspn(first, "STCN4n");
  if (strncmp(first + prefix, "OFF", 3) == 0) return check_off(first + prefix, path, file_size);
  return COH_SUCCESS;
}
