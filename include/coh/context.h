/* Contexts, devices and buffers.
 *
 * A coh_ctx is one back end: an OpenCL device with a context and an in-order or out-of-order
 * command queue (the engine's own, or the caller's), or the plain-C reference back end (cpu-ref).
 *
 * Threading: a coh_ctx and the buffers made with it belong to one thread at a time (it caches
 * kernels, whose arguments are per-object state in OpenCL). Different coh_ctx objects may be used
 * from different threads at once, also when they are created over the same caller cl_context
 * (each creates its own cl_kernel objects); give each its own queue or serialise use of a shared
 * queue yourself. The last-error text is per thread. */
#ifndef COH_CONTEXT_H
#define COH_CONTEXT_H

#include <stddef.h>
#include <stdint.h>

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_ctx coh_ctx;
typedef struct coh_buffer coh_buffer;

typedef enum coh_backend { COH_BACKEND_CPU_REF = 0, COH_BACKEND_OPENCL = 1 } coh_backend;

typedef struct coh_device_info {
  char id[32]; /* "cl:0", "cl:1", ..., or "cpu-ref" */
  char platform[256];
  char name[256];
  char vendor[256];
  char version[256]; /* device version string */
  char type[16];     /* "gpu", "cpu", "accelerator", "other", "reference" */
  unsigned compute_units;
  uint64_t global_mem_bytes;
  uint64_t max_alloc_bytes; /* CL_DEVICE_MAX_MEM_ALLOC_SIZE: no single buffer may exceed it */
  uint64_t local_mem_bytes;
  size_t max_work_group_size;
  size_t preferred_work_group_multiple; /* from the first kernel a context builds: 0 before;
                                         1 on cpu-ref */
  int fp64;                             /* cl_khr_fp64 (or OpenCL >= 1.2 double support) */
  int is_default;                       /* the device an unspecified choice picks */
} coh_device_info;

/* Every OpenCL device, in a stable order (platforms sorted by name and version, devices in the
 * platform's order), then cpu-ref. An OpenCL runtime that is missing or has no platform gives a
 * list with cpu-ref alone. Free with coh_devices_free(). */
COH_API coh_status coh_devices_list(coh_device_info **devices, size_t *count);
COH_API void coh_devices_free(coh_device_info **devices);

/* What this process may still take in host memory: the least of RLIMIT_AS less its address
 * space, RLIMIT_DATA less its data and the system's MemAvailable (Linux; UINT64_MAX when none is
 * known). *bound, when not NULL, names the tightest ("MemAvailable (/proc/meminfo)", ...), or
 * NULL. For checking a request against the machine before allocating for it. */
COH_API uint64_t coh_host_memory_available(const char **bound);

/* device: "cl:N", "cl:TEXT" (first device whose platform or device name contains TEXT, case
 * insensitive), "cpu-ref", or NULL/"" for $COH_DEVICE, else the default: the first OpenCL GPU,
 * else the first OpenCL device, else cpu-ref (with a one-line notice on stderr).
 * Profiling is on when $COH_PROFILE is set to a non-zero value (see coh_ctx_set_profiling). */
COH_API coh_status coh_ctx_create(coh_ctx **ctx, const char *device);

/* Over a caller's context and queue: the engine creates no context or queue of its own, retains
 * the two and releases only what it retained. The queue may be out of order (the engine orders
 * its own commands with events) and may lack profiling (device timings are then skipped). */
COH_API coh_status coh_ctx_create_from_cl(coh_ctx **ctx, cl_context context,
                                          cl_command_queue queue);

/* Waits for the context's work, prints the profile table if profiling is on, releases
 * everything, sets *ctx to NULL. Accepts NULL and *ctx == NULL. */
COH_API void coh_ctx_destroy(coh_ctx **ctx);

/* Waits until every command the engine enqueued on the context's queue has completed. */
COH_API coh_status coh_ctx_finish(coh_ctx *ctx);

COH_API coh_backend coh_ctx_backend(const coh_ctx *ctx);
COH_API const coh_device_info *coh_ctx_device(const coh_ctx *ctx);
/* NULL on cpu-ref. */
COH_API cl_context coh_ctx_cl_context(const coh_ctx *ctx);
COH_API cl_command_queue coh_ctx_cl_queue(const coh_ctx *ctx);

/* Per-op profile table printed to stderr by coh_ctx_destroy when enabled (also by COH_PROFILE). */
COH_API void coh_ctx_set_profiling(coh_ctx *ctx, int enabled);
/* Writes the profile table now (calls, total and mean time, bytes moved per op) to file_stream
 * (a FILE *; NULL for stderr). */
COH_API void coh_ctx_print_profile(coh_ctx *ctx, void *file_stream);

/* Buffers: device memory on OpenCL, host memory on cpu-ref. Requests above the device's
 * CL_DEVICE_MAX_MEM_ALLOC_SIZE fail with COH_ERROR_OUT_OF_MEMORY naming the limit; modules split
 * large data into chunks below it (coh_ctx_device(ctx)->max_alloc_bytes). */
COH_API coh_status coh_buffer_create(coh_ctx *ctx, size_t bytes, coh_buffer **buffer);
/* Wraps a caller's cl_mem (retained, released on destroy); the memory stays the caller's. */
COH_API coh_status coh_buffer_wrap(coh_ctx *ctx, cl_mem mem, coh_buffer **buffer);
COH_API void coh_buffer_destroy(coh_buffer **buffer);
COH_API size_t coh_buffer_size(const coh_buffer *buffer);
COH_API cl_mem coh_buffer_cl(const coh_buffer *buffer);  /* NULL on cpu-ref */
COH_API void *coh_buffer_host(const coh_buffer *buffer); /* NULL on OpenCL */
/* Blocking copies, ordered after everything the engine enqueued before. */
COH_API coh_status coh_buffer_write(coh_ctx *ctx, coh_buffer *buffer, size_t offset, size_t bytes,
                                    const void *src);
COH_API coh_status coh_buffer_read(coh_ctx *ctx, const coh_buffer *buffer, size_t offset,
                                   size_t bytes, void *dst);
/* A device-side copy between (or within, without overlap) buffers of the context, enqueued after
 * the engine's previous command; not blocking on OpenCL. */
COH_API coh_status coh_buffer_copy(coh_ctx *ctx, const coh_buffer *src, size_t src_offset,
                                   coh_buffer *dst, size_t dst_offset, size_t bytes);
/* Zeroes bytes [offset, offset + bytes) of a buffer, enqueued after the engine's previous
 * command; not blocking on OpenCL. */
COH_API coh_status coh_buffer_fill_zero(coh_ctx *ctx, coh_buffer *buffer, size_t offset,
                                        size_t bytes);

#ifdef __cplusplus
}
#endif
#endif
