/* Internal: setting the last-error text, and the single-exit cleanup idiom.
 *
 *   coh_status st = COH_SUCCESS;
 *   COH_TRY(st, step_one(...));                 // jumps to cleanup on failure
 *   if (bad) { st = coh_fail(COH_ERROR_BAD_INPUT, "%s: ...", path); goto cleanup; }
 * cleanup:
 *   release everything; return st;
 */
#ifndef COH_CORE_ERROR_H
#define COH_CORE_ERROR_H

#include "coh/status.h"

#if defined(__GNUC__)
#define COH_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define COH_PRINTF(a, b)
#endif

/* coh_fail (public, in coh/status.h) sets the last-error text and returns status, so that
 * `return coh_fail(...)` reads well. */
/* Prefixes the current last-error text with more context ("reading x.npy: " + old text). */
coh_status coh_fail_context(coh_status status, const char *fmt, ...) COH_PRINTF(2, 3);
/* For OpenCL calls: "clCreateBuffer(1024 bytes): CL_MEM_OBJECT_ALLOCATION_FAILURE". */
coh_status coh_fail_cl(int cl_err, const char *what);

#define COH_TRY(st, expr)                                                                          \
  do {                                                                                             \
    (st) = (coh_status)(expr);                                                                     \
    if ((st) != COH_SUCCESS) goto cleanup;                                                         \
  } while (0)

#endif
