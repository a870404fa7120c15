/* Internal: the op table. An op is one OpenCL kernel and its plain-C reference twin with the same
 * arguments. Modules describe an op once (a static const coh_op) and call coh_op_enqueue(); the
 * scheduler sets the kernel arguments and enqueues it on the context's queue with wait lists and
 * out events (OpenCL), or calls the reference with the buffers' host memory (cpu-ref). Modules
 * never call clEnqueueNDRangeKernel themselves.
 *
 * Adding a kernel: write kernels/NAME.cl (list it in kernels/meson.build), write the reference
 * function, describe the pair as a coh_op, and add its check to host/selftest/selftest.c. */
#ifndef COH_RUNTIME_OP_H
#define COH_RUNTIME_OP_H

#include <stddef.h>
#include <stdint.h>

#include "coh/context.h"

typedef enum coh_arg_kind {
  COH_ARG_BUFFER, /* coh_buffer*: cl_mem on OpenCL, host pointer in the reference */
  COH_ARG_I32,
  COH_ARG_U32,
  COH_ARG_F32,
  COH_ARG_F64,
} coh_arg_kind;

typedef struct coh_arg {
  coh_arg_kind kind;
  union {
    coh_buffer *buffer;
    int32_t i32;
    uint32_t u32;
    float f32;
    double f64;
  } v;
} coh_arg;

#define COH_ARG_BUF(b) ((coh_arg){.kind = COH_ARG_BUFFER, .v.buffer = (b)})
#define COH_ARG_INT(x) ((coh_arg){.kind = COH_ARG_I32, .v.i32 = (int32_t)(x)})
#define COH_ARG_UINT(x) ((coh_arg){.kind = COH_ARG_U32, .v.u32 = (uint32_t)(x)})
#define COH_ARG_FLOAT(x) ((coh_arg){.kind = COH_ARG_F32, .v.f32 = (float)(x)})
#define COH_ARG_DOUBLE(x) ((coh_arg){.kind = COH_ARG_F64, .v.f64 = (double)(x)})

/* The index space: 1 to 3 dimensions; local[0] == 0 lets the runtime choose. */
typedef struct coh_range {
  unsigned dims;
  size_t global[3];
  size_t local[3];
} coh_range;

/* The reference twin: same arguments; buffers are reached with coh_ref_ptr(args[i]). It runs the
 * whole index space and may use double internally. */
typedef coh_status (*coh_reference_fn)(const coh_arg *args, const coh_range *range);

typedef struct coh_op {
  const char *name;    /* "diffusion.apply": the name in profiles and self-checks */
  const char *program; /* "diffusion_operator.cl" */
  const char *kernel;  /* the __kernel function's name */
  unsigned arg_count;
  const coh_arg_kind *signature; /* arg_count kinds, checked on every enqueue */
  coh_reference_fn reference;
  int needs_fp64; /* refuse (COH_ERROR_UNSUPPORTED) on devices without fp64 */
} coh_op;

/* Enqueues (OpenCL) or runs (cpu-ref) one op. bytes_moved feeds the profile (0 if unknown).
 * On OpenCL the command waits for wait_list and for the engine's previous command (so
 * out-of-order queues keep program order); event, when not NULL, receives a retained event
 * the caller releases. On cpu-ref the op runs at once, the wait list is ignored and *event is
 * set to NULL. */
coh_status coh_op_enqueue(coh_ctx *ctx, const coh_op *op, const coh_arg *args,
                          const coh_range *range, size_t bytes_moved, cl_uint wait_count,
                          const cl_event *wait_list, cl_event *event);

static inline void *coh_ref_ptr(coh_arg arg) { return coh_buffer_host(arg.v.buffer); }

#endif
