/* The scheduler: runs an op on the context's back end. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/fault.h"
#include "core/timer.h"
#include "runtime/context_internal.h"

static coh_status check_args(const coh_ctx *ctx, const coh_op *op, const coh_arg *args,
                             const coh_range *range) {
  if (!range || range->dims < 1 || range->dims > 3)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "op %s: range must have 1 to 3 dimensions",
                    op->name);
  for (unsigned d = 0; d < range->dims; d++)
    if (range->global[d] == 0)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "op %s: empty range in dimension %u", op->name,
                      d);
  for (unsigned i = 0; i < op->arg_count; i++) {
    if (args[i].kind != op->signature[i])
      return coh_fail(COH_ERROR_INTERNAL, "op %s: argument %u has kind %d, the signature says %d",
                      op->name, i, (int)args[i].kind, (int)op->signature[i]);
    if (args[i].kind != COH_ARG_BUFFER) continue;
    const coh_buffer *b = args[i].v.buffer;
    int usable = b && (ctx->backend == COH_BACKEND_OPENCL ? b->mem != NULL : b->host != NULL);
    if (usable && b->mem && b->ctx->context != ctx->context)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "op %s: buffer argument %u belongs to another cl_context", op->name, i);
    if (!usable)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "op %s: buffer argument %u is %s for this %s context", op->name, i,
                      b ? "from the other back end" : "NULL",
                      ctx->backend == COH_BACKEND_OPENCL ? "OpenCL" : "cpu-ref");
  }
  if (op->needs_fp64 && !ctx->info.fp64)
    return coh_fail(COH_ERROR_UNSUPPORTED, "op %s needs double precision, which %s lacks", op->name,
                    ctx->info.name);
  return COH_SUCCESS;
}

static coh_status set_kernel_args(cl_kernel kernel, const coh_op *op, const coh_arg *args) {
  for (unsigned i = 0; i < op->arg_count; i++) {
    cl_int err;
    switch (args[i].kind) {
    case COH_ARG_BUFFER:
      err = clSetKernelArg(kernel, i, sizeof(cl_mem), &args[i].v.buffer->mem);
      break;
    case COH_ARG_I32: err = clSetKernelArg(kernel, i, sizeof(cl_int), &args[i].v.i32); break;
    case COH_ARG_U32: err = clSetKernelArg(kernel, i, sizeof(cl_uint), &args[i].v.u32); break;
    case COH_ARG_F32: err = clSetKernelArg(kernel, i, sizeof(cl_float), &args[i].v.f32); break;
    case COH_ARG_F64: err = clSetKernelArg(kernel, i, sizeof(cl_double), &args[i].v.f64); break;
    default: err = CL_INVALID_ARG_VALUE;
    }
    if (err != CL_SUCCESS)
      return coh_fail((coh_status)err, "op %s: clSetKernelArg(%u) failed: %s", op->name, i,
                      coh_status_name(err));
  }
  return COH_SUCCESS;
}

static coh_status enqueue_cl(coh_ctx *ctx, const coh_op *op, const coh_arg *args,
                             const coh_range *range, size_t bytes, cl_uint wait_count,
                             const cl_event *wait_list, cl_event *event) {
  if (wait_count > 0 && !wait_list)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "op %s: wait_count %u with no wait_list", op->name,
                    (unsigned)wait_count);
  if (wait_count > 65536)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "op %s: a wait list of %u events", op->name,
                    (unsigned)wait_count);
  cl_kernel kernel;
  coh_status st = coh_ctx_check_previous(ctx);
  if (st != COH_SUCCESS) return st;
  st = coh_program_kernel(ctx, op, &kernel);
  if (st != COH_SUCCESS) return st;
  st = set_kernel_args(kernel, op, args);
  if (st != COH_SUCCESS) return st;
  /* Caller's wait list plus the engine's previous command: program order on any queue. */
  cl_event stack_waits[16];
  cl_event *waits = stack_waits;
  cl_uint n = 0;
  if (wait_count + 1 > 16) {
    waits = coh_calloc(wait_count + 1, sizeof *waits, "an event wait list");
    if (!waits) return COH_ERROR_OUT_OF_MEMORY;
  }
  for (cl_uint i = 0; i < wait_count; i++)
    waits[n++] = wait_list[i];
  if (ctx->last_event) waits[n++] = ctx->last_event;
  cl_event done = NULL;
  double t0 = coh_now_seconds();
  cl_int err =
      clEnqueueNDRangeKernel(ctx->queue, kernel, range->dims, NULL, range->global,
                             range->local[0] ? range->local : NULL, n, n ? waits : NULL, &done);
  double t1 = coh_now_seconds();
  if (waits != stack_waits) free(waits);
  if (err != CL_SUCCESS)
    return coh_fail((coh_status)err, "op %s: clEnqueueNDRangeKernel(%zu x %zu x %zu) failed: %s",
                    op->name, range->global[0], range->dims > 1 ? range->global[1] : 1,
                    range->dims > 2 ? range->global[2] : 1, coh_status_name(err));
  coh_ctx_set_last_event(ctx, done);
  /* The command is enqueued either way; a profile that cannot grow loses only its timing. */
  (void)coh_profile_record(ctx, op, t1 - t0, bytes, done);
  if (event) {
    clRetainEvent(done);
    *event = done;
  }
  return COH_SUCCESS;
}

/* COH_FAULT_DEVICE_LOST_AT=N: from the N-th op on, every op fails as on a device that is gone
 * (CL_DEVICE_NOT_AVAILABLE), on either back end, so the tests reach the paths a lost GPU takes. */
static coh_fault_site device_lost = COH_FAULT_SITE("COH_FAULT_DEVICE_LOST_AT");

coh_status coh_op_enqueue(coh_ctx *ctx, const coh_op *op, const coh_arg *args,
                          const coh_range *range, size_t bytes_moved, cl_uint wait_count,
                          const cl_event *wait_list, cl_event *event) {
  if (event) *event = NULL;
  if (!ctx || !op)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_op_enqueue: NULL context or op");
  coh_status st = check_args(ctx, op, args, range);
  if (st != COH_SUCCESS) return st;
  const long lost_at = coh_fault_count(&device_lost);
  if (lost_at)
    return coh_fail((coh_status)CL_DEVICE_NOT_AVAILABLE,
                    "op %s on %s: CL_DEVICE_NOT_AVAILABLE: the device is lost (simulated by "
                    "COH_FAULT_DEVICE_LOST_AT, op %ld)",
                    op->name, ctx->info.name, lost_at);
  if (ctx->backend == COH_BACKEND_OPENCL)
    return enqueue_cl(ctx, op, args, range, bytes_moved, wait_count, wait_list, event);
  double t0 = coh_now_seconds();
  st = op->reference(args, range);
  double t1 = coh_now_seconds();
  if (st != COH_SUCCESS) return st;
  return coh_profile_record(ctx, op, t1 - t0, bytes_moved, NULL);
}
