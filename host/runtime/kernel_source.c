#include "runtime/kernel_source.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"

#define MAX_FILES 64
#define MAX_DEPTH 16

typedef struct text {
  char *data;
  size_t length, capacity;
} text;

typedef struct loader {
  const char *dir;
  char *seen[MAX_FILES];
  unsigned seen_count;
  text out;
} loader;

static coh_status append(text *t, const char *s, size_t n) {
  if (t->length + n + 1 > t->capacity) {
    size_t cap = (t->length + n + 1) * 2;
    char *grown = realloc(t->data, cap);
    if (!grown) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory reading kernels");
    t->data = grown;
    t->capacity = cap;
  }
  memcpy(t->data + t->length, s, n);
  t->length += n;
  t->data[t->length] = '\0';
  return COH_SUCCESS;
}

static coh_status read_file(const char *path, char **out) {
  *out = NULL;
  FILE *f = fopen(path, "rb");
  if (!f) return coh_fail(COH_ERROR_IO, "cannot open kernel source '%s'", path);
  text t = {0};
  char chunk[8192];
  size_t n;
  coh_status st = append(&t, "", 0);
  while (st == COH_SUCCESS && (n = fread(chunk, 1, sizeof chunk, f)) > 0)
    st = append(&t, chunk, n);
  if (st == COH_SUCCESS && ferror(f))
    st = coh_fail(COH_ERROR_IO, "cannot read kernel source '%s'", path);
  fclose(f);
  if (st != COH_SUCCESS) {
    free(t.data);
    return st;
  }
  *out = t.data;
  return COH_SUCCESS;
}

/* The name in `#include "name"`, or NULL when the line is not such an include. */
static const char *include_name(const char *line, const char *end, size_t *length) {
  const char *p = line;
  while (p < end && isspace((unsigned char)*p))
    p++;
  if (p == end || *p != '#') return NULL;
  p++;
  while (p < end && isspace((unsigned char)*p))
    p++;
  if ((size_t)(end - p) < 7 || strncmp(p, "include", 7) != 0) return NULL;
  p += 7;
  while (p < end && isspace((unsigned char)*p))
    p++;
  if (p == end || *p != '"') return NULL;
  const char *name = ++p;
  while (p < end && *p != '"')
    p++;
  if (p == end) return NULL;
  *length = (size_t)(p - name);
  return name;
}

static coh_status inline_file(loader *l, const char *file_name, int depth) {
  if (depth > MAX_DEPTH)
    return coh_fail(COH_ERROR_BAD_INPUT, "kernel includes nest deeper than %d at '%s'", MAX_DEPTH,
                    file_name);
  for (unsigned i = 0; i < l->seen_count; i++)
    if (strcmp(l->seen[i], file_name) == 0) return COH_SUCCESS; /* once, like #pragma once */
  if (l->seen_count == MAX_FILES)
    return coh_fail(COH_ERROR_BAD_INPUT, "more than %d kernel files included", MAX_FILES);
  char *name = coh_strdup(file_name);
  if (!name) return COH_ERROR_OUT_OF_MEMORY;
  l->seen[l->seen_count++] = name;

  char path[4096], marker[512];
  snprintf(path, sizeof path, "%s/%s", l->dir, file_name);
  char *source = NULL;
  coh_status st = read_file(path, &source);
  if (st != COH_SUCCESS) return st;
  snprintf(marker, sizeof marker, "#line 1 \"%s\"\n", file_name);
  st = append(&l->out, marker, strlen(marker));
  int line_number = 1;
  for (const char *line = source; st == COH_SUCCESS && *line; line_number++) {
    const char *end = strchr(line, '\n');
    const char *next = end ? end + 1 : line + strlen(line);
    if (!end) end = next;
    size_t name_length = 0;
    const char *included = include_name(line, end, &name_length);
    if (included) {
      char inc[256];
      snprintf(inc, sizeof inc, "%.*s", (int)name_length, included);
      st = inline_file(l, inc, depth + 1);
      snprintf(marker, sizeof marker, "#line %d \"%s\"\n", line_number + 1, file_name);
      if (st == COH_SUCCESS) st = append(&l->out, marker, strlen(marker));
    } else {
      st = append(&l->out, line, (size_t)(next - line));
      if (st == COH_SUCCESS && next == end && end > line) st = append(&l->out, "\n", 1);
    }
    line = next;
  }
  free(source);
  return st;
}

coh_status coh_kernel_source_load(const char *dir, const char *file_name, char **out) {
  *out = NULL;
  loader l = {.dir = dir};
  coh_status st = inline_file(&l, file_name, 0);
  for (unsigned i = 0; i < l.seen_count; i++)
    free(l.seen[i]);
  if (st != COH_SUCCESS) {
    free(l.out.data);
    return coh_fail_context(st, "loading kernels from COH_KERNEL_DIR '%s'", dir);
  }
  *out = l.out.data;
  return COH_SUCCESS;
}
