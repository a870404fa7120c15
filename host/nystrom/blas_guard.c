/* OpenBLAS (Debian 12: 0.3.21) takes a work buffer per thread on first use and, when the
 * address space cannot hold one, retries its mmap forever (OpenMathLib/OpenBLAS#5289; releases
 * since 0.3.30 exit instead). Both are worse than an error, so the room is checked first. */
#include <cblas.h>
#include <stdatomic.h>
#include <stdint.h>
#include <string.h>

#include "core/error.h"
#include "nystrom/nystrom_internal.h"
#include "runtime/host_memory.h"

/* BUFFER_SIZE of OpenBLAS's common_x86_64.h (32 << 22), measured as 128 MiB + 8 KiB per mmap. */
#define OPENBLAS_BUFFER_BYTES ((uint64_t)128 << 20)
#define ROOM_FOR_THE_REST ((uint64_t)32 << 20) /* the caller's own arrays after the check */

static atomic_int checked_ok;

coh_status nys_blas_ready(const char *what) {
  if (atomic_load(&checked_ok)) return COH_SUCCESS;
  const coh_host_headroom h = coh_host_memory_headroom();
  const int threads = openblas_get_num_threads();
  const uint64_t one = OPENBLAS_BUFFER_BYTES + ROOM_FOR_THE_REST;
  /* Only the rlimits bound an mmap: untouched buffer pages do not take MemAvailable. */
  const int rlimit = h.bytes != UINT64_MAX && strncmp(h.bound, "RLIMIT", 6) == 0;
  if (!rlimit || h.bytes >= (uint64_t)threads * OPENBLAS_BUFFER_BYTES + ROOM_FOR_THE_REST) {
    atomic_store(&checked_ok, 1);
    return COH_SUCCESS;
  }
  if (h.bytes >= one) {
    openblas_set_num_threads(1); /* slower, but within the limit */
    atomic_store(&checked_ok, 1);
    return COH_SUCCESS;
  }
  return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                  "%s: OpenBLAS needs about %llu MiB of address space for its work buffers and "
                  "%s = %llu MiB leaves %llu MiB (%llu in use)",
                  what, (unsigned long long)one >> 20, h.bound, (unsigned long long)h.limit >> 20,
                  (unsigned long long)h.bytes >> 20, (unsigned long long)h.in_use >> 20);
}
