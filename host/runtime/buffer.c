/* Buffers: device memory on OpenCL, host memory on cpu-ref; or a caller's cl_mem, wrapped. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "runtime/context_internal.h"
#include "runtime/host_memory.h"

/* Room a device in host memory leaves for the OpenCL implementation's own allocations. */
#define HOST_RESERVE_BYTES ((uint64_t)64 << 20)

/* Checked before clCreateBuffer: past these limits the OpenCL implementation may fail later, at
 * first use, with an assertion instead of an error (PoCL's CPU device: "p->mem_ptr != NULL"). */
static coh_status check_room(const coh_ctx *ctx, size_t bytes) {
  const coh_device_info *d = &ctx->info;
  if (bytes > d->max_alloc_bytes)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "a buffer of %zu bytes exceeds the device's largest allocation "
                    "(CL_DEVICE_MAX_MEM_ALLOC_SIZE or COH_MAX_ALLOC_BYTES = %llu bytes on %s)",
                    bytes, (unsigned long long)d->max_alloc_bytes, d->name);
  if (ctx->backend != COH_BACKEND_OPENCL) return COH_SUCCESS;
  if (d->global_mem_bytes && bytes > d->global_mem_bytes - ctx->buffer_bytes)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "a buffer of %zu bytes beside the %llu bytes of buffers already on %s exceeds "
                    "its memory (CL_DEVICE_GLOBAL_MEM_SIZE = %llu bytes)",
                    bytes, (unsigned long long)ctx->buffer_bytes, d->name,
                    (unsigned long long)d->global_mem_bytes);
  if (strcmp(d->type, "cpu") != 0) return COH_SUCCESS;
  const coh_host_headroom h = coh_host_memory_headroom();
  if (h.bound && ((uint64_t)bytes > h.bytes || h.bytes - bytes < HOST_RESERVE_BYTES))
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "a buffer of %zu bytes on %s (a device in host memory) does not fit under %s "
                    "= %llu bytes with %llu in use (%llu MiB kept for the OpenCL runtime)",
                    bytes, d->name, h.bound, (unsigned long long)h.limit,
                    (unsigned long long)h.in_use, (unsigned long long)(HOST_RESERVE_BYTES >> 20));
  return COH_SUCCESS;
}

static int is_out_of_memory(cl_int err) {
  return err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES ||
         err == CL_OUT_OF_HOST_MEMORY || err == CL_INVALID_BUFFER_SIZE;
}

coh_status coh_buffer_create(coh_ctx *ctx, size_t bytes, coh_buffer **out) {
  if (!ctx || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_buffer_create: NULL argument");
  *out = NULL;
  if (bytes == 0) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_buffer_create: zero bytes");
  coh_status st = check_room(ctx, bytes);
  if (st != COH_SUCCESS) return st;
  coh_buffer *buf = coh_calloc(1, sizeof *buf, "a buffer descriptor");
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  buf->ctx = ctx;
  buf->bytes = bytes;
  if (ctx->backend == COH_BACKEND_OPENCL) {
    /* In host memory, allocate now: PoCL otherwise allocates at first use, where a failure is an
     * assertion; with CL_MEM_ALLOC_HOST_PTR it is CL_OUT_OF_HOST_MEMORY here. */
    const cl_mem_flags flags =
        CL_MEM_READ_WRITE | (strcmp(ctx->info.type, "cpu") == 0 ? CL_MEM_ALLOC_HOST_PTR : 0);
    cl_int err = CL_SUCCESS;
    buf->mem = clCreateBuffer(ctx->context, flags, bytes, NULL, &err);
    if (err != CL_SUCCESS) {
      free(buf);
      return coh_fail(is_out_of_memory(err) ? COH_ERROR_OUT_OF_MEMORY : (coh_status)err,
                      "clCreateBuffer(%zu bytes) on %s failed: %s", bytes, ctx->info.name,
                      coh_status_name(err));
    }
    buf->counted = 1;
    ctx->buffer_bytes += bytes;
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
  if (buf->counted) buf->ctx->buffer_bytes -= buf->bytes;
  if (buf->mem) clReleaseMemObject(buf->mem);
  free(buf->host);
  free(buf);
  *pbuf = NULL;
}

size_t coh_buffer_size(const coh_buffer *buf) { return buf ? buf->bytes : 0; }
cl_mem coh_buffer_cl(const coh_buffer *buf) { return buf ? buf->mem : NULL; }
void *coh_buffer_host(const coh_buffer *buf) { return buf ? buf->host : NULL; }

static coh_status check_range(const coh_ctx *ctx, const coh_buffer *buf, size_t offset,
                              size_t bytes, const void *host, const char *what) {
  if (!ctx || !buf || (bytes && !host))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: %s is NULL", what,
                    !ctx   ? "ctx"
                    : !buf ? "buffer"
                           : "the host pointer");
  if (ctx->backend != buf->ctx->backend || (buf->mem && buf->ctx->context != ctx->context))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: the buffer belongs to another context", what);
  if (offset > buf->bytes || bytes > buf->bytes - offset)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: bytes %zu..%zu outside a buffer of %zu bytes",
                    what, offset, offset + bytes, buf->bytes);
  return COH_SUCCESS;
}

/* A blocking copy between host memory and a buffer, after the engine's previous command (which
 * may still use the buffer). A failed copy drops that command so that nothing waits on it. */
static coh_status transfer(coh_ctx *ctx, const coh_buffer *buf, int to_device, size_t offset,
                           size_t bytes, void *host) {
  if (!buf->mem) {
    if (to_device)
      memcpy((char *)buf->host + offset, host, bytes);
    else
      memcpy(host, (const char *)buf->host + offset, bytes);
    return COH_SUCCESS;
  }
  coh_status st = coh_ctx_check_previous(ctx);
  if (st != COH_SUCCESS) return st;
  const cl_uint waits = ctx->last_event ? 1 : 0;
  const cl_event *wait_list = waits ? &ctx->last_event : NULL;
  cl_int err = to_device ? clEnqueueWriteBuffer(ctx->queue, buf->mem, CL_TRUE, offset, bytes, host,
                                                waits, wait_list, NULL)
                         : clEnqueueReadBuffer(ctx->queue, buf->mem, CL_TRUE, offset, bytes, host,
                                               waits, wait_list, NULL);
  if (err == CL_SUCCESS) return COH_SUCCESS;
  coh_ctx_set_last_event(ctx, NULL);
  return coh_fail_cl(err, to_device ? "clEnqueueWriteBuffer" : "clEnqueueReadBuffer");
}

coh_status coh_buffer_write(coh_ctx *ctx, coh_buffer *buf, size_t offset, size_t bytes,
                            const void *src) {
  coh_status st = check_range(ctx, buf, offset, bytes, src, "coh_buffer_write");
  if (st != COH_SUCCESS || bytes == 0) return st;
  return transfer(ctx, buf, 1, offset, bytes, (void *)src);
}

coh_status coh_buffer_read(coh_ctx *ctx, const coh_buffer *buf, size_t offset, size_t bytes,
                           void *dst) {
  coh_status st = check_range(ctx, buf, offset, bytes, dst, "coh_buffer_read");
  if (st != COH_SUCCESS || bytes == 0) return st;
  return transfer(ctx, buf, 0, offset, bytes, dst);
}

coh_status coh_buffer_copy(coh_ctx *ctx, const coh_buffer *src, size_t src_offset, coh_buffer *dst,
                           size_t dst_offset, size_t bytes) {
  static const char what[] = "coh_buffer_copy";
  coh_status st = check_range(ctx, src, src_offset, bytes, "", what);
  if (st == COH_SUCCESS) st = check_range(ctx, dst, dst_offset, bytes, "", what);
  if (st != COH_SUCCESS || bytes == 0) return st;
  if (src == dst && src_offset < dst_offset + bytes && dst_offset < src_offset + bytes)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: the source and destination ranges overlap",
                    what);
  if (!src->mem) {
    memcpy((char *)dst->host + dst_offset, (const char *)src->host + src_offset, bytes);
    return COH_SUCCESS;
  }
  if ((st = coh_ctx_check_previous(ctx)) != COH_SUCCESS) return st;
  const cl_uint waits = ctx->last_event ? 1 : 0;
  cl_event done = NULL;
  const cl_int err = clEnqueueCopyBuffer(ctx->queue, src->mem, dst->mem, src_offset, dst_offset,
                                         bytes, waits, waits ? &ctx->last_event : NULL, &done);
  if (err != CL_SUCCESS) {
    coh_ctx_set_last_event(ctx, NULL);
    return coh_fail_cl(err, "clEnqueueCopyBuffer");
  }
  coh_ctx_set_last_event(ctx, done);
  return COH_SUCCESS;
}

coh_status coh_buffer_fill_zero(coh_ctx *ctx, coh_buffer *buffer, size_t offset, size_t bytes) {
  static const char what[] = "coh_buffer_fill_zero";
  coh_status st = check_range(ctx, buffer, offset, bytes, "", what);
  if (st != COH_SUCCESS || bytes == 0) return st;
  if (!buffer->mem) {
    memset((char *)buffer->host + offset, 0, bytes);
    return COH_SUCCESS;
  }
  if ((st = coh_ctx_check_previous(ctx)) != COH_SUCCESS) return st;
  /* a one-byte pattern: any offset and size is a multiple of it */
  const cl_uchar zero = 0;
  const cl_uint waits = ctx->last_event ? 1 : 0;
  cl_event done = NULL;
  const cl_int err = clEnqueueFillBuffer(ctx->queue, buffer->mem, &zero, sizeof zero, offset, bytes,
                                         waits, waits ? &ctx->last_event : NULL, &done);
  if (err != CL_SUCCESS) {
    coh_ctx_set_last_event(ctx, NULL);
    return coh_fail_cl(err, "clEnqueueFillBuffer");
  }
  coh_ctx_set_last_event(ctx, done);
  return COH_SUCCESS;
}
