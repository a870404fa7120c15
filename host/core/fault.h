/* Internal: fault injection for the tests (README, Development). Always compiled and inert unless
 * its environment variable is set, so that the build the tests run is the build users get. */
#ifndef COH_CORE_FAULT_H
#define COH_CORE_FAULT_H

#include <stdatomic.h>

typedef struct coh_fault_site {
  const char *env;   /* e.g. "COH_FAIL_ALLOC_AT": a decimal N >= 1 */
  atomic_long at;    /* 0: not read yet; -1: off; else N */
  atomic_long calls; /* calls counted so far */
} coh_fault_site;

#define COH_FAULT_SITE(env_name)                                                                   \
  { (env_name), 0, 0 }

/* Counts one call at the site; returns its 1-based number when the fault is armed and this call
 * is number N or later (the caller decides whether only N or every call from N fails), else 0. */
long coh_fault_count(coh_fault_site *site);

#endif
