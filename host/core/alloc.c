#include "alloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"

void *coh_malloc(size_t bytes, const char *what) {
  void *p = malloc(bytes ? bytes : 1);
  if (!p)
    coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory allocating %zu bytes for %s", bytes,
             what);
  return p;
}

void *coh_calloc(size_t count, size_t size, const char *what) {
  size_t bytes;
  if (!coh_mul_size(count, size, &bytes)) return NULL;
  void *p = calloc(bytes ? bytes : 1, 1);
  if (!p)
    coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory allocating %zu bytes for %s", bytes,
             what);
  return p;
}

int coh_mul_size(size_t a, size_t b, size_t *out) {
  if (a != 0 && b > SIZE_MAX / a) {
    coh_fail(COH_ERROR_OUT_OF_MEMORY, "size %zu x %zu overflows", a, b);
    return 0;
  }
  *out = a * b;
  return 1;
}

char *coh_strdup(const char *s) {
  size_t n = strlen(s) + 1;
  char *p = coh_malloc(n, "a string");
  if (p) memcpy(p, s, n);
  return p;
}
