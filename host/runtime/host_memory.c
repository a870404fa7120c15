#include "runtime/host_memory.h"

#include "coh/context.h"

#include <stdio.h>
#include <string.h>
#include <sys/resource.h>

/* A "Name:   N kB" line of a /proc file, in bytes; 0 when absent (not Linux, or no such line). */
static uint64_t proc_kib(const char *file, const char *name) {
  FILE *fp = fopen(file, "r");
  if (!fp) return 0;
  char line[256];
  unsigned long long kib = 0;
  const size_t len = strlen(name);
  while (fgets(line, sizeof line, fp))
    if (strncmp(line, name, len) == 0 && sscanf(line + len, " %llu", &kib) == 1) break;
  fclose(fp);
  return (uint64_t)kib * 1024u;
}

static void consider(coh_host_headroom *h, const char *bound, uint64_t limit, uint64_t in_use) {
  const uint64_t left = limit > in_use ? limit - in_use : 0;
  if (left >= h->bytes) return;
  h->bytes = left;
  h->bound = bound;
  h->limit = limit;
  h->in_use = in_use;
}

static void consider_rlimit(coh_host_headroom *h, int resource, const char *bound,
                            const char *status_line) {
  struct rlimit rl;
  if (getrlimit(resource, &rl) != 0 || rl.rlim_cur == RLIM_INFINITY) return;
  consider(h, bound, (uint64_t)rl.rlim_cur, proc_kib("/proc/self/status", status_line));
}

uint64_t coh_host_memory_available(const char **bound) {
  const coh_host_headroom h = coh_host_memory_headroom();
  if (bound) *bound = h.bound;
  return h.bytes;
}

coh_host_headroom coh_host_memory_headroom(void) {
  coh_host_headroom h = {UINT64_MAX, NULL, 0, 0};
  consider_rlimit(&h, RLIMIT_AS, "RLIMIT_AS (ulimit -v)", "VmSize:");
  consider_rlimit(&h, RLIMIT_DATA, "RLIMIT_DATA (ulimit -d)", "VmData:");
  const uint64_t available = proc_kib("/proc/meminfo", "MemAvailable:");
  if (available) consider(&h, "MemAvailable (/proc/meminfo)", available, 0);
  return h;
}
