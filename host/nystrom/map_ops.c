/* The two elementwise ops of kernel Nyström (kernels/nystrom_map.cl) and their cpu-ref twins,
 * which compute in double and round once. */
#include <limits.h>
#include <math.h>

#include "core/error.h"
#include "nystrom/nystrom_internal.h"

static const coh_arg_kind map_signature[] = {
    COH_ARG_BUFFER, COH_ARG_BUFFER,              /* src, dst */
    COH_ARG_I32,    COH_ARG_I32,    COH_ARG_I32, /* count, channels, channel */
    COH_ARG_I32,    COH_ARG_F32,    COH_ARG_F32, /* mode, exponent, scale */
};

static const coh_op forward_op = {
    .name = "nystrom.forward",
    .program = "nystrom_map.cl",
    .kernel = "coh_nystrom_forward",
    .arg_count = sizeof map_signature / sizeof map_signature[0],
    .signature = map_signature,
    .reference = nys_forward_ref,
    .needs_fp64 = 0,
};

static const coh_op inverse_op = {
    .name = "nystrom.inverse",
    .program = "nystrom_map.cl",
    .kernel = "coh_nystrom_inverse",
    .arg_count = sizeof map_signature / sizeof map_signature[0],
    .signature = map_signature,
    .reference = nys_inverse_ref,
    .needs_fp64 = 0,
};

coh_status nys_forward_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *src = coh_ref_ptr(args[0]);
  float *dst = coh_ref_ptr(args[1]);
  const int count = args[2].v.i32, channels = args[3].v.i32, channel = args[4].v.i32;
  const int mode = args[5].v.i32;
  const double gamma = args[6].v.f32, inv_scale = args[7].v.f32;
  if (!src || !dst) return coh_fail(COH_ERROR_INTERNAL, "nystrom.forward reference: no host data");
  for (int e = 0; e < count; e++) {
    double x = src[(size_t)e * (size_t)channels + (size_t)channel];
    x = (x > 0.0 ? x : 0.0) * inv_scale;
    dst[e] = (float)(mode ? pow(x, gamma) : x);
  }
  return COH_SUCCESS;
}

coh_status nys_inverse_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *src = coh_ref_ptr(args[0]);
  float *dst = coh_ref_ptr(args[1]);
  const int count = args[2].v.i32, channels = args[3].v.i32, channel = args[4].v.i32;
  const int mode = args[5].v.i32;
  const double inv_gamma = args[6].v.f32, scale = args[7].v.f32;
  if (!src || !dst) return coh_fail(COH_ERROR_INTERNAL, "nystrom.inverse reference: no host data");
  for (int e = 0; e < count; e++) {
    double v = src[e];
    /* !(v > 0) also maps NaN to 0, as fmax does on the device. */
    double t = mode ? scale * (v > 0.0 ? pow(v, inv_gamma) : 0.0) : scale * v;
    dst[(size_t)e * (size_t)channels + (size_t)channel] = (float)t;
  }
  return COH_SUCCESS;
}

static coh_status check_map(const char *name, coh_buffer *src, coh_buffer *dst, size_t count,
                            int channels, int channel, size_t src_stride, size_t dst_stride) {
  if (!src || !dst || count == 0 || count > INT_MAX || channels < 1 || channel < 0 ||
      channel >= channels)
    return coh_fail(COH_ERROR_INTERNAL, "%s: count %zu, channel %d of %d", name, count, channel,
                    channels);
  if (coh_buffer_size(src) < count * src_stride * sizeof(float) ||
      coh_buffer_size(dst) < count * dst_stride * sizeof(float))
    return coh_fail(COH_ERROR_INTERNAL, "%s: buffers of %zu and %zu bytes for %zu elements", name,
                    coh_buffer_size(src), coh_buffer_size(dst), count);
  return COH_SUCCESS;
}

static coh_status run_map(coh_ctx *ctx, const coh_op *op, coh_buffer *src, coh_buffer *dst,
                          size_t count, int channels, int channel, int mode, float exponent,
                          float scale, size_t bytes, cl_uint wait_count,
                          const cl_event *wait_list) {
  const coh_arg args[] = {
      COH_ARG_BUF(src),     COH_ARG_BUF(dst),  COH_ARG_INT(count),      COH_ARG_INT(channels),
      COH_ARG_INT(channel), COH_ARG_INT(mode), COH_ARG_FLOAT(exponent), COH_ARG_FLOAT(scale),
  };
  /* A fixed work-group size, the global size rounded up to it: PoCL compiles a kernel once per
   * local size, and a size of its own choosing changes with every block length. */
  size_t local = 64;
  const size_t max_wg = coh_ctx_device(ctx)->max_work_group_size;
  if (max_wg && max_wg < local) local = max_wg;
  const coh_range range = {
      .dims = 1, .global = {(count + local - 1) / local * local, 1, 1}, .local = {local, 1, 1}};
  return coh_op_enqueue(ctx, op, args, &range, bytes, wait_count, wait_list, NULL);
}

coh_status nys_forward_enqueue(coh_ctx *ctx, coh_buffer *src, coh_buffer *dst, size_t count,
                               int channels, int channel, int mode, float gamma, float inv_scale,
                               cl_uint wait_count, const cl_event *wait_list) {
  coh_status st =
      check_map("nystrom.forward", src, dst, count, channels, channel, (size_t)channels, 1);
  if (st != COH_SUCCESS) return st;
  return run_map(ctx, &forward_op, src, dst, count, channels, channel, mode, gamma, inv_scale,
                 2 * count * sizeof(float), wait_count, wait_list);
}

coh_status nys_inverse_enqueue(coh_ctx *ctx, coh_buffer *src, coh_buffer *dst, size_t count,
                               int channels, int channel, int mode, float inv_gamma, float scale,
                               cl_uint wait_count, const cl_event *wait_list) {
  coh_status st =
      check_map("nystrom.inverse", src, dst, count, channels, channel, 1, (size_t)channels);
  if (st != COH_SUCCESS) return st;
  return run_map(ctx, &inverse_op, src, dst, count, channels, channel, mode, inv_gamma, scale,
                 2 * count * sizeof(float), wait_count, wait_list);
}
