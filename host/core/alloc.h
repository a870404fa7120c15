/* Internal: host allocation that sets the last error (with what was being allocated). Every call
 * counts for the fault-injection switch COH_FAIL_ALLOC_AT=N (core/fault.h): the N-th fails. */
#ifndef COH_CORE_ALLOC_H
#define COH_CORE_ALLOC_H

#include <stddef.h>

void *coh_malloc(size_t bytes, const char *what);
void *coh_calloc(size_t count, size_t size, const char *what);
/* count*size with overflow detection; returns 0 (and sets the error) on overflow. */
int coh_mul_size(size_t a, size_t b, size_t *out);
char *coh_strdup(const char *s);

#endif
