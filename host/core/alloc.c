#include "alloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"
#include "fault.h"

/* COH_FAIL_ALLOC_AT=N: the N-th allocation through coh_malloc/coh_calloc (strdup included) fails
 * as if the host were out of memory; the tests sweep N to walk every error path. */
static coh_fault_site alloc_fault = COH_FAULT_SITE("COH_FAIL_ALLOC_AT");

static void *injected_failure(size_t bytes, const char *what) {
  coh_fail(COH_ERROR_OUT_OF_MEMORY,
           "out of host memory allocating %zu bytes for %s (injected by COH_FAIL_ALLOC_AT)", bytes,
           what);
  return NULL;
}

static int injected(void) {
  const long call = coh_fault_count(&alloc_fault);
  return call != 0 && call == atomic_load(&alloc_fault.at);
}

void *coh_malloc(size_t bytes, const char *what) {
  if (injected()) return injected_failure(bytes, what);
  void *p = malloc(bytes ? bytes : 1);
  if (!p)
    coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory allocating %zu bytes for %s", bytes,
             what);
  return p;
}

void *coh_calloc(size_t count, size_t size, const char *what) {
  size_t bytes;
  if (!coh_mul_size(count, size, &bytes)) return NULL;
  if (injected()) return injected_failure(bytes, what);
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
