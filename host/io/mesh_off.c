/* Face indices of ASCII OFF files, checked against the vertex count (see mesh_off.h). The format:
 * a header token ending in "OFF" (OFF, COFF, NOFF, STOFF, ...), the counts "V F E" (on the same
 * line or the next), V vertex lines, then F face lines "K i1 .. iK [colour]"; '#' starts a
 * comment. */
#include "mesh_off.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../core/error.h"

typedef struct off_reader {
  FILE *fp;
  char *line;
  size_t cap;
  size_t number; /* of the line in the file, for messages */
} off_reader;

/* The next line with something other than blanks and a comment, or NULL at the end. */
static char *next_content_line(off_reader *r) {
  while (getline(&r->line, &r->cap, r->fp) >= 0) {
    r->number++;
    char *hash = strchr(r->line, '#');
    if (hash) *hash = '\0';
    if (r->line[strspn(r->line, " \t\r\n")]) return r->line;
  }
  return NULL;
}

/* A decimal integer token at *p, moving *p past it; 0 when there is none. */
static int read_long(char **p, long *out) {
  char *end = NULL;
  errno = 0;
  const long v = strtol(*p, &end, 10);
  if (end == *p || errno || (*end && !strchr(" \t\r\n", *end))) return 0;
  *out = v;
  *p = end;
  return 1;
}

/* Checks the face lines once the header said V vertices and F faces. */
static coh_status check_faces(off_reader *r, const char *path, long vertices, long faces) {
  for (long v = 0; v < vertices; v++)
    if (!next_content_line(r)) return COH_SUCCESS; /* ends early: Assimp's to report */
  for (long f = 0; f < faces; f++) {
    char *p = next_content_line(r);
    long corners = 0;
    if (!p || !read_long(&p, &corners) || corners < 1) return COH_SUCCESS;
    for (long k = 0; k < corners; k++) {
      long index = 0;
      if (!read_long(&p, &index)) return COH_SUCCESS;
      if (index < 0 || index >= vertices)
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "mesh '%s' line %zu: face %ld uses vertex index %ld, outside 0..%ld (the "
                        "header declares %ld vertices)",
                        path, r->number, f, index, vertices - 1, vertices);
    }
  }
  return COH_SUCCESS;
}

coh_status coh_mesh_off_check_indices(const char *path) {
  off_reader r = {fopen(path, "rb"), NULL, 0, 0};
  if (!r.fp) return COH_SUCCESS; /* the reader reports what cannot be opened */
  coh_status st = COH_SUCCESS;
  char *p = next_content_line(&r);
  const size_t magic = p ? strcspn(p + strspn(p, " \t"), " \t\r\n") : 0;
  const char *word = p ? p + strspn(p, " \t") : NULL;
  /* nOFF/4OFF (other dimensions) and binary OFF are left to Assimp. */
  if (word && magic >= 3 && !strncmp(word + magic - 3, "OFF", 3) && !strchr("n4", word[0]) &&
      !strstr(word, "BINARY")) {
    p = (char *)word + magic;
    if (!p[strspn(p, " \t\r\n")]) p = next_content_line(&r);
    long vertices = 0, faces = 0;
    if (p && read_long(&p, &vertices) && read_long(&p, &faces) && vertices >= 0 && faces >= 0)
      st = check_faces(&r, path, vertices, faces);
  }
  free(r.line);
  fclose(r.fp);
  return st;
}
