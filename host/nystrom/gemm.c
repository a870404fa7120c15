/* The GEMM routes of kernel Nyström: OpenBLAS sgemm on host memory (cpu-ref, and CPU OpenCL
 * devices, whose buffers live in host memory and are mapped, not copied) or CLBlastSgemm on the
 * context's queue. Row major, no transposes, C = A B. */
#include <cblas.h>
#include <clblast_c.h>
#include <string.h>

#include "core/error.h"
#include "nystrom/nystrom_internal.h"

const char *nys_route_name(coh_nystrom_gemm route) {
  switch (route) {
  case COH_NYSTROM_GEMM_HOST_BLAS: return "host-blas";
  case COH_NYSTROM_GEMM_CLBLAST: return "clblast";
  case COH_NYSTROM_GEMM_AUTO: break;
  }
  return "auto";
}

coh_status nys_route_resolve(coh_ctx *ctx, coh_nystrom_gemm requested, coh_nystrom_gemm *route) {
  const int opencl = coh_ctx_backend(ctx) == COH_BACKEND_OPENCL;
  switch (requested) {
  case COH_NYSTROM_GEMM_AUTO:
    *route = opencl && strcmp(coh_ctx_device(ctx)->type, "cpu") != 0 ? COH_NYSTROM_GEMM_CLBLAST
                                                                     : COH_NYSTROM_GEMM_HOST_BLAS;
    return COH_SUCCESS;
  case COH_NYSTROM_GEMM_HOST_BLAS: *route = requested; return COH_SUCCESS;
  case COH_NYSTROM_GEMM_CLBLAST:
    if (!opencl)
      return coh_fail(COH_ERROR_UNSUPPORTED,
                      "the CLBlast GEMM route needs an OpenCL device; this context is cpu-ref");
    *route = requested;
    return COH_SUCCESS;
  }
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "unknown GEMM route %d", (int)requested);
}

coh_status nys_host_buffer(coh_ctx *ctx, size_t bytes, coh_buffer **buf) {
  *buf = NULL;
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) return coh_buffer_create(ctx, bytes, buf);
  const coh_device_info *info = coh_ctx_device(ctx);
  if (bytes == 0 || bytes > info->max_alloc_bytes)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "a buffer of %zu bytes exceeds the device's largest allocation "
                    "(CL_DEVICE_MAX_MEM_ALLOC_SIZE = %llu bytes on %s)",
                    bytes, (unsigned long long)info->max_alloc_bytes, info->name);
  cl_int err = CL_SUCCESS;
  cl_mem mem = clCreateBuffer(coh_ctx_cl_context(ctx), CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR,
                              bytes, NULL, &err);
  if (err != CL_SUCCESS)
    return coh_fail(err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES
                        ? COH_ERROR_OUT_OF_MEMORY
                        : (coh_status)err,
                    "clCreateBuffer(%zu bytes, host-mappable) on %s failed: %s", bytes, info->name,
                    coh_status_name(err));
  coh_status st = coh_buffer_wrap(ctx, mem, buf); /* retains */
  clReleaseMemObject(mem);
  return st;
}

typedef struct mapping {
  cl_mem mem;
  float *ptr;
} mapping;

static coh_status host_view(coh_ctx *ctx, nys_operand op, size_t floats, cl_map_flags flags,
                            float **ptr, mapping *map) {
  map->mem = NULL;
  map->ptr = NULL;
  if (op.host) {
    *ptr = op.host + op.offset;
    return COH_SUCCESS;
  }
  if (!op.buf) return coh_fail(COH_ERROR_INTERNAL, "nystrom GEMM: an operand has no storage");
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) {
    *ptr = (float *)coh_buffer_host(op.buf) + op.offset;
    return COH_SUCCESS;
  }
  cl_int err = CL_SUCCESS;
  void *p =
      clEnqueueMapBuffer(coh_ctx_cl_queue(ctx), coh_buffer_cl(op.buf), CL_TRUE, flags,
                         op.offset * sizeof(float), floats * sizeof(float), 0, NULL, NULL, &err);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "clEnqueueMapBuffer (nystrom GEMM operand)");
  map->mem = coh_buffer_cl(op.buf);
  map->ptr = p;
  *ptr = p;
  return COH_SUCCESS;
}

static coh_status gemm_host(coh_ctx *ctx, int M, int N, int K, nys_operand a, nys_operand b,
                            nys_operand c, cl_event *done) {
  coh_status st = COH_SUCCESS;
  mapping maps[3] = {{NULL, NULL}, {NULL, NULL}, {NULL, NULL}};
  cl_event unmapped[3];
  cl_uint unmap_count = 0;
  float *pa, *pb, *pc;
  COH_TRY(st, nys_blas_ready("host GEMM"));
  COH_TRY(st, host_view(ctx, a, (size_t)M * (size_t)K, CL_MAP_READ, &pa, &maps[0]));
  COH_TRY(st, host_view(ctx, b, (size_t)K * (size_t)N, CL_MAP_READ, &pb, &maps[1]));
  COH_TRY(st,
          host_view(ctx, c, (size_t)M * (size_t)N, CL_MAP_WRITE_INVALIDATE_REGION, &pc, &maps[2]));
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, M, N, K, 1.0f, pa, K, pb, N, 0.0f, pc, N);
cleanup:
  for (int i = 0; i < 3; i++) {
    if (!maps[i].mem) continue;
    cl_int err = clEnqueueUnmapMemObject(coh_ctx_cl_queue(ctx), maps[i].mem, maps[i].ptr, 0, NULL,
                                         &unmapped[unmap_count]);
    if (err == CL_SUCCESS)
      unmap_count++;
    else if (st == COH_SUCCESS)
      st = coh_fail_cl(err, "clEnqueueUnmapMemObject (nystrom GEMM operand)");
  }
  if (unmap_count && st == COH_SUCCESS && done) {
    cl_int err = clEnqueueMarkerWithWaitList(coh_ctx_cl_queue(ctx), unmap_count, unmapped, done);
    if (err != CL_SUCCESS) st = coh_fail_cl(err, "clEnqueueMarkerWithWaitList");
  }
  if (unmap_count && st != COH_SUCCESS) clWaitForEvents(unmap_count, unmapped);
  for (cl_uint i = 0; i < unmap_count; i++)
    clReleaseEvent(unmapped[i]);
  return st;
}

static coh_status gemm_clblast(coh_ctx *ctx, int M, int N, int K, nys_operand a, nys_operand b,
                               nys_operand c, cl_event *done) {
  if (!a.buf || !b.buf || !c.buf)
    return coh_fail(COH_ERROR_INTERNAL, "nystrom GEMM (CLBlast): an operand is not a buffer");
  cl_command_queue queue = coh_ctx_cl_queue(ctx);
  /* CLBlast takes no wait list: on an out-of-order queue the barrier orders it after the
   * engine's earlier commands. */
  cl_int err = clEnqueueBarrierWithWaitList(queue, 0, NULL, NULL);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "clEnqueueBarrierWithWaitList");
  cl_event event = NULL;
  CLBlastStatusCode s = CLBlastSgemm(
      CLBlastLayoutRowMajor, CLBlastTransposeNo, CLBlastTransposeNo, (size_t)M, (size_t)N,
      (size_t)K, 1.0f, coh_buffer_cl(a.buf), a.offset, (size_t)K, coh_buffer_cl(b.buf), b.offset,
      (size_t)N, 0.0f, coh_buffer_cl(c.buf), c.offset, (size_t)N, &queue, &event);
  if (s != CLBlastSuccess)
    return coh_fail(s < 0 && s > -1000 ? (coh_status)s : COH_ERROR_INTERNAL,
                    "CLBlastSgemm(%d x %d x %d) failed with CLBlast status %d", M, N, K, (int)s);
  if (done)
    *done = event;
  else if (event)
    clReleaseEvent(event);
  return COH_SUCCESS;
}

coh_status nys_gemm(coh_ctx *ctx, coh_nystrom_gemm route, int M, int N, int K, nys_operand a,
                    nys_operand b, nys_operand c, cl_event *done) {
  if (done) *done = NULL;
  if (M < 1 || N < 1 || K < 1)
    return coh_fail(COH_ERROR_INTERNAL, "nystrom GEMM: shape %d x %d x %d", M, N, K);
  if (route == COH_NYSTROM_GEMM_CLBLAST) return gemm_clblast(ctx, M, N, K, a, b, c, done);
  return gemm_host(ctx, M, N, K, a, b, c, done);
}
