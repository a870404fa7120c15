/* Buffers: device memory on OpenCL, host memory on cpu-ref; or a caller's cl_mem, wrapped. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "runtime/context_internal.h"

coh_status coh_buffer_create(coh_ctx *ctx, size_t bytes, coh_buffer **out) {
  if (!ctx || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_buffer_create: NULL argument");
  *out = NULL;
  if (bytes == 0) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_buffer_create: zero bytes");
  if (bytes > ctx->info.max_alloc_bytes)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "a buffer of %zu bytes exceeds the device's largest allocation "
                    "(CL_DEVICE_MAX_MEM_ALLOC_SIZE or COH_MAX_ALLOC_BYTES = %llu bytes on %s)",
                    bytes, (unsigned long long)ctx->info.max_alloc_bytes, ctx->info.name);
  coh_buffer *buf = coh_calloc(1, sizeof *buf, "a buffer descriptor");
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  buf->ctx = ctx;
  buf->bytes = bytes;
  if (ctx->backend == COH_BACKEND_OPENCL) {
    cl_int err = CL_SUCCESS;
    buf->mem = clCreateBuffer(ctx->context, CL_MEM_READ_WRITE, bytes, NULL, &err);
    if (err != CL_SUCCESS) {
      free(buf);
      return coh_fail(err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES ||
                              err == CL_INVALID_BUFFER_SIZE
                          ? COH_ERROR_OUT_OF_MEMORY
                          : (coh_status)err,
                      "clCreateBuffer(%zu bytes) on %s failed: %s", bytes, ctx->info.name,
                      coh_status_name(err));
    }
  } else {
    buf->host = coh_calloc(1, bytes, "a reference buffer");
    if (!buf->host) {
      free(buf);
      return COH_ERROR_OUT_OF_MEMORY;
    }
  }
  *out = buf;
  return COH_SUCCESS;
}

coh_status coh_buffer_wrap(coh_ctx *ctx, cl_mem mem, coh_buffer **out) {
  if (!ctx || !mem || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_buffer_wrap: NULL argument");
  *out = NULL;
  if (ctx->backend != COH_BACKEND_OPENCL)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "coh_buffer_wrap: the context is cpu-ref, not OpenCL");
  cl_context mem_context = NULL;
  size_t bytes = 0;
  cl_int err = clGetMemObjectInfo(mem, CL_MEM_CONTEXT, sizeof mem_context, &mem_context, NULL);
  if (err == CL_SUCCESS) err = clGetMemObjectInfo(mem, CL_MEM_SIZE, sizeof bytes, &bytes, NULL);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "coh_buffer_wrap: clGetMemObjectInfo");
  if (mem_context != ctx->context)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "coh_buffer_wrap: the cl_mem belongs to another cl_context");
  coh_buffer *buf = coh_calloc(1, sizeof *buf, "a buffer descriptor");
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  clRetainMemObject(mem);
  buf->ctx = ctx;
  buf->bytes = bytes;
  buf->mem = mem;
  *out = buf;
  return COH_SUCCESS;
}

void coh_buffer_destroy(coh_buffer **pbuf) {
  if (!pbuf || !*pbuf) return;
  coh_buffer *buf = *pbuf;
  if (buf->mem) clReleaseMemObject(buf->mem);
  free(buf->host);
  free(buf);
  *pbuf = NULL;
}

size_t coh_buffer_size(const coh_buffer *buf) { return buf ? buf->bytes : 0; }
cl_mem coh_buffer_cl(const coh_buffer *buf) { return buf ? buf->mem : NULL; }
void *coh_buffer_host(const coh_buffer *buf) { return buf ? buf->host : NULL; }

static coh_status check_range(const coh_buffer *buf, size_t offset, size_t bytes,
                              const char *what) {
  if (!buf) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: buffer is NULL", what);
  if (offset > buf->bytes || bytes > buf->bytes - offset)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: bytes %zu..%zu outside a buffer of %zu bytes",
                    what, offset, offset + bytes, buf->bytes);
  return COH_SUCCESS;
}

coh_status coh_buffer_write(coh_ctx *ctx, coh_buffer *buf, size_t offset, size_t bytes,
                            const void *src) {
  coh_status st = check_range(buf, offset, bytes, "coh_buffer_write");
  if (st != COH_SUCCESS || bytes == 0) return st;
  if (!buf->mem) {
    memcpy((char *)buf->host + offset, src, bytes);
    return COH_SUCCESS;
  }
  /* Waits for the engine's previous command, which may still read this buffer. */
  cl_int err = clEnqueueWriteBuffer(ctx->queue, buf->mem, CL_TRUE, offset, bytes, src,
                                    ctx->last_event ? 1 : 0,
                                    ctx->last_event ? &ctx->last_event : NULL, NULL);
  return err == CL_SUCCESS ? COH_SUCCESS : coh_fail_cl(err, "clEnqueueWriteBuffer");
}

coh_status coh_buffer_read(coh_ctx *ctx, const coh_buffer *buf, size_t offset, size_t bytes,
                           void *dst) {
  coh_status st = check_range(buf, offset, bytes, "coh_buffer_read");
  if (st != COH_SUCCESS || bytes == 0) return st;
  if (!buf->mem) {
    memcpy(dst, (const char *)buf->host + offset, bytes);
    return COH_SUCCESS;
  }
  cl_int err =
      clEnqueueReadBuffer(ctx->queue, buf->mem, CL_TRUE, offset, bytes, dst,
                          ctx->last_event ? 1 : 0, ctx->last_event ? &ctx->last_event : NULL, NULL);
  return err == CL_SUCCESS ? COH_SUCCESS : coh_fail_cl(err, "clEnqueueReadBuffer");
}
