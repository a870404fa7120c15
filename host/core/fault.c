#include "fault.h"

#include <errno.h>
#include <stdlib.h>

static long read_threshold(const char *env) {
  const char *text = getenv(env);
  if (!text || !*text) return -1;
  char *end = NULL;
  errno = 0;
  const long n = strtol(text, &end, 10);
  return (errno || *end || n < 1) ? -1 : n; /* anything but a decimal N >= 1 leaves it off */
}

long coh_fault_count(coh_fault_site *site) {
  long at = atomic_load(&site->at);
  if (at == 0) {
    at = read_threshold(site->env);
    atomic_store(&site->at, at);
  }
  if (at < 0) return 0;
  const long call = atomic_fetch_add(&site->calls, 1) + 1;
  return call >= at ? call : 0;
}
