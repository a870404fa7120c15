/* Internal: what a coh_ctx holds. Only host/runtime/ touches these fields. */
#ifndef COH_RUNTIME_CONTEXT_INTERNAL_H
#define COH_RUNTIME_CONTEXT_INTERNAL_H

#include "coh/context.h"
#include "runtime/op.h"

typedef struct coh_program_entry {
  const char *file_name; /* points into the embedded table or op descriptor: not owned */
  cl_program program;
} coh_program_entry;

typedef struct coh_kernel_entry {
  const coh_op *op;
  cl_kernel kernel;
} coh_kernel_entry;

typedef struct coh_profile_row {
  const char *op_name; /* from the op descriptor (static storage) */
  unsigned long calls;
  double seconds;      /* device time from profiling events, or wall clock on cpu-ref */
  unsigned long timed; /* calls whose time is known */
  double bytes;
} coh_profile_row;

typedef struct coh_pending_event {
  cl_event event;
  unsigned row;
} coh_pending_event;

struct coh_ctx {
  coh_backend backend;
  coh_device_info info;
  cl_device_id device;
  cl_context context; /* retained (own or caller's) */
  cl_command_queue queue;
  int out_of_order;
  int queue_profiling;
  cl_event last_event;   /* the engine's previous command: orders out-of-order queues */
  uint64_t buffer_bytes; /* of the live buffers the engine created here (not the wrapped ones) */

  coh_program_entry *programs;
  unsigned program_count;
  coh_kernel_entry *kernels;
  unsigned kernel_count;

  int profiling;
  int profiling_notice_given;
  coh_profile_row *rows;
  unsigned row_count;
  coh_pending_event *pending;
  unsigned pending_count, pending_capacity;
};

struct coh_buffer {
  coh_ctx *ctx;
  size_t bytes;
  cl_mem mem;  /* OpenCL */
  void *host;  /* cpu-ref */
  int counted; /* created by coh_buffer_create: its bytes are in ctx->buffer_bytes */
};

/* device.c */
coh_status coh_device_choose(const char *spec, coh_device_info *info, cl_platform_id *platform,
                             cl_device_id *device);
coh_status coh_device_describe(cl_platform_id platform, cl_device_id device, coh_device_info *info);
void coh_device_describe_reference(coh_device_info *info);

/* program.c */
coh_status coh_program_kernel(coh_ctx *ctx, const coh_op *op, cl_kernel *kernel);
void coh_program_release_all(coh_ctx *ctx);

/* profile.c */
coh_status coh_profile_record(coh_ctx *ctx, const coh_op *op, double wall_seconds, size_t bytes,
                              cl_event event);
void coh_profile_resolve(coh_ctx *ctx);
void coh_profile_release(coh_ctx *ctx);

/* context.c */
void coh_runtime_prepare_environment(void); /* once, before the first OpenCL call */
/* context.c: a failing status (and the last command dropped) when the engine's previous command
 * failed; call before chaining a new command on it. */
coh_status coh_ctx_check_previous(coh_ctx *ctx);
/* context.c: appends the engine's new last command, releasing the previous one. */
void coh_ctx_set_last_event(coh_ctx *ctx, cl_event event);

#endif
