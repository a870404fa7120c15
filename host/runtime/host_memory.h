/* Internal: how much host memory the process may still take, so that buffers of a device that
 * lives in host memory (PoCL's CPU device) fail with a message instead of an assertion inside the
 * OpenCL implementation when a limit is reached. */
#ifndef COH_RUNTIME_HOST_MEMORY_H
#define COH_RUNTIME_HOST_MEMORY_H

#include <stdint.h>

typedef struct coh_host_headroom {
  uint64_t bytes;    /* what is left under the tightest bound; UINT64_MAX when none is known */
  const char *bound; /* which: "RLIMIT_AS (ulimit -v)", "RLIMIT_DATA (ulimit -d)", "MemAvailable" */
  uint64_t limit;    /* that bound's value */
  uint64_t in_use;   /* what the process already counts against it */
} coh_host_headroom;

/* The least of RLIMIT_AS less VmSize, RLIMIT_DATA less VmData and the system's MemAvailable. */
coh_host_headroom coh_host_memory_headroom(void);

#endif
