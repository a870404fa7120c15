/* Per-op profile: calls, time and bytes. Device times come from OpenCL profiling events, which
 * are kept until the context finishes (reading them earlier would force a host wait per op);
 * cpu-ref times are wall clock. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "runtime/context_internal.h"

#define MAX_PENDING 4096 /* beyond this, resolve early rather than hold unbounded events */

static int find_row(coh_ctx *ctx, const coh_op *op) {
  for (unsigned i = 0; i < ctx->row_count; i++)
    if (ctx->rows[i].op_name == op->name || strcmp(ctx->rows[i].op_name, op->name) == 0)
      return (int)i;
  coh_profile_row *grown = realloc(ctx->rows, (ctx->row_count + 1) * sizeof *ctx->rows);
  if (!grown) return -1;
  ctx->rows = grown;
  memset(&ctx->rows[ctx->row_count], 0, sizeof ctx->rows[0]);
  ctx->rows[ctx->row_count].op_name = op->name;
  return (int)ctx->row_count++;
}

coh_status coh_profile_record(coh_ctx *ctx, const coh_op *op, double wall_seconds, size_t bytes,
                              cl_event event) {
  int row = find_row(ctx, op);
  if (row < 0) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory for the profile");
  coh_profile_row *r = &ctx->rows[row];
  r->calls++;
  r->bytes += (double)bytes;
  if (!event) {
    r->seconds += wall_seconds;
    r->timed++;
    return COH_SUCCESS;
  }
  if (!ctx->profiling || !ctx->queue_profiling) return COH_SUCCESS;
  if (ctx->pending_count == MAX_PENDING) coh_profile_resolve(ctx);
  if (ctx->pending_count == ctx->pending_capacity) {
    unsigned cap = ctx->pending_capacity ? ctx->pending_capacity * 2 : 64;
    coh_pending_event *grown = realloc(ctx->pending, cap * sizeof *grown);
    if (!grown) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory for the profile");
    ctx->pending = grown;
    ctx->pending_capacity = cap;
  }
  clRetainEvent(event);
  ctx->pending[ctx->pending_count].event = event;
  ctx->pending[ctx->pending_count].row = (unsigned)row;
  ctx->pending_count++;
  return COH_SUCCESS;
}

void coh_profile_resolve(coh_ctx *ctx) {
  for (unsigned i = 0; i < ctx->pending_count; i++) {
    cl_event e = ctx->pending[i].event;
    cl_ulong start = 0, end = 0;
    if (clWaitForEvents(1, &e) == CL_SUCCESS &&
        clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_START, sizeof start, &start, NULL) ==
            CL_SUCCESS &&
        clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_END, sizeof end, &end, NULL) ==
            CL_SUCCESS &&
        end >= start) {
      coh_profile_row *r = &ctx->rows[ctx->pending[i].row];
      r->seconds += 1e-9 * (double)(end - start);
      r->timed++;
    }
    clReleaseEvent(e);
  }
  ctx->pending_count = 0;
}

void coh_profile_release(coh_ctx *ctx) {
  for (unsigned i = 0; i < ctx->pending_count; i++)
    clReleaseEvent(ctx->pending[i].event);
  free(ctx->pending);
  free(ctx->rows);
  ctx->pending = NULL;
  ctx->rows = NULL;
  ctx->pending_count = ctx->pending_capacity = ctx->row_count = 0;
}

void coh_ctx_print_profile(coh_ctx *ctx, void *stream) {
  FILE *out = stream ? (FILE *)stream : stderr;
  if (ctx->backend == COH_BACKEND_OPENCL) coh_profile_resolve(ctx);
  fprintf(out, "coh profile on %s (%s): %s\n", ctx->info.id, ctx->info.name,
          ctx->backend == COH_BACKEND_CPU_REF ? "wall-clock times"
          : ctx->queue_profiling              ? "device times from OpenCL profiling events"
                                              : "no device times: the queue lacks profiling");
  fprintf(out, "  %-28s %8s %12s %12s %12s %10s\n", "op", "calls", "total ms", "mean us",
          "MB moved", "GB/s");
  for (unsigned i = 0; i < ctx->row_count; i++) {
    const coh_profile_row *r = &ctx->rows[i];
    if (!r->timed) {
      fprintf(out, "  %-28s %8lu %12s %12s %12.3f %10s\n", r->op_name, r->calls, "-", "-",
              r->bytes / 1e6, "-");
      continue;
    }
    double mean = r->seconds / (double)r->timed;
    double per_call_bytes = r->calls ? r->bytes / (double)r->calls : 0;
    fprintf(out, "  %-28s %8lu %12.3f %12.1f %12.3f %10.2f\n", r->op_name, r->calls,
            1e3 * r->seconds, 1e6 * mean, r->bytes / 1e6,
            mean > 0 ? per_call_bytes / mean / 1e9 : 0.0);
  }
  if (!ctx->row_count) fprintf(out, "  (no ops ran)\n");
}
