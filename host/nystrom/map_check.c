/* Self-check of the kernel Nyström maps (nystrom.forward, nystrom.inverse): the device against
 * the cpu-ref twin in ulps of the reference, on awkward sizes, both modes, interleaved channels,
 * and inputs that cross zero, underflow and span the float range. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/timer.h"
#include "nystrom/nystrom_internal.h"
#include "selftest/checks.h"

typedef struct map_case {
  const char *name;
  int inverse;
  int count, channels, channel, mode;
  double exponent, scale;
} map_case;

static const map_case cases[] = {
    {"forward 7 gamma=0.0625", 0, 7, 1, 0, NYS_MODE_POWER, 0.0625, 0.25},
    {"forward 33x3 ch2 gamma=2.5", 0, 33, 3, 2, NYS_MODE_POWER, 2.5, 1.0 / 3.0},
    {"forward 1000 identity", 0, 1000, 1, 0, NYS_MODE_IDENTITY, 1.0, 0.125},
    {"inverse 7 1/gamma=16", 1, 7, 1, 0, NYS_MODE_POWER, 16.0, 3.5},
    {"inverse 93x3 ch1 1/gamma=0.4", 1, 93, 3, 1, NYS_MODE_POWER, 0.4, 0.01},
    {"inverse 4097 1/gamma=1", 1, 4097, 1, 0, NYS_MODE_POWER, 1.0, 2.0},
    {"inverse 1000 identity", 1, 1000, 1, 0, NYS_MODE_IDENTITY, 1.0, 7.0},
};

/* Values in [-0.1, 1.2] with some exact zeros and tiny ones: what C blocks and K blocks hold. */
static float sample_value(size_t i) {
  uint32_t h = coh_hash32((uint32_t)i * 0x9e3779b9U + 17u);
  double u = (double)(h >> 8) / 16777216.0;
  switch (h & 7u) {
  case 0: return 0.0f;
  case 1: return (float)(1e-30 * (1.0 + u));
  case 2: return (float)(-0.1 * u);
  default: return (float)(1.2 * u);
  }
}

static coh_status run_on(coh_ctx *ctx, const map_case *c, const float *in, float *out,
                         double *seconds) {
  coh_status st = COH_SUCCESS;
  coh_buffer *src = NULL, *dst = NULL;
  const size_t in_floats = c->inverse ? (size_t)c->count : (size_t)c->count * c->channels;
  const size_t out_floats = c->inverse ? (size_t)c->count * c->channels : (size_t)c->count;
  double t0 = coh_now_seconds();
  COH_TRY(st, coh_buffer_create(ctx, in_floats * sizeof(float), &src));
  COH_TRY(st, coh_buffer_create(ctx, out_floats * sizeof(float), &dst));
  COH_TRY(st, coh_buffer_write(ctx, src, 0, in_floats * sizeof(float), in));
  /* Untouched interleaved slots must stay as they were: fill them with a marker. */
  for (size_t i = 0; i < out_floats; i++)
    out[i] = -7.0f;
  COH_TRY(st, coh_buffer_write(ctx, dst, 0, out_floats * sizeof(float), out));
  if (c->inverse)
    COH_TRY(st, nys_inverse_enqueue(ctx, src, dst, (size_t)c->count, c->channels, c->channel,
                                    c->mode, (float)c->exponent, (float)c->scale, 0, NULL));
  else
    COH_TRY(st, nys_forward_enqueue(ctx, src, dst, (size_t)c->count, c->channels, c->channel,
                                    c->mode, (float)c->exponent, (float)c->scale, 0, NULL));
  COH_TRY(st, coh_buffer_read(ctx, dst, 0, out_floats * sizeof(float), out));
  *seconds = coh_now_seconds() - t0;
cleanup:
  coh_buffer_destroy(&src);
  coh_buffer_destroy(&dst);
  return st;
}

static coh_status run_case(const map_case *c, coh_ctx *device, coh_ctx *reference,
                           coh_check_sink sink, void *user, int *failures) {
  const size_t in_floats = c->inverse ? (size_t)c->count : (size_t)c->count * c->channels;
  const size_t out_floats = c->inverse ? (size_t)c->count * c->channels : (size_t)c->count;
  float *in = coh_malloc(in_floats * sizeof(float), "map check input");
  float *dev = coh_malloc(out_floats * sizeof(float), "map check output");
  float *ref = coh_malloc(out_floats * sizeof(float), "map check output");
  coh_status st = COH_SUCCESS;
  if (!in || !dev || !ref) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < in_floats; i++)
    in[i] = sample_value(i);
  double t_dev = 0.0, t_ref = 0.0;
  COH_TRY(st, run_on(device, c, in, dev, &t_dev));
  COH_TRY(st, run_on(reference, c, in, ref, &t_ref));
  double worst = 0.0;
  for (size_t i = 0; i < out_floats && !isnan(worst); i++) {
    double d = fabs((double)dev[i] - (double)ref[i]);
    double e = d == 0.0 ? 0.0 : d / fmax(FLT_EPSILON * fabs((double)ref[i]), FLT_MIN);
    if (isnan(d)) worst = NAN;
    if (e > worst) worst = e;
  }
  coh_check_result r;
  memset(&r, 0, sizeof r);
  snprintf(r.op, sizeof r.op, "%s", c->inverse ? "nystrom.inverse" : "nystrom.forward");
  snprintf(r.case_name, sizeof r.case_name, "%s", c->name);
  snprintf(r.metric, sizeof r.metric, "|y-y_ref| / max(eps |y_ref|, FLT_MIN)");
  r.error = worst;
  r.tolerance = NYS_MAP_TOL_ULP(c->exponent);
  r.passed = worst <= r.tolerance;
  r.device_seconds = t_dev;
  r.reference_seconds = t_ref;
  if (!r.passed) (*failures)++;
  if (sink) sink(&r, user);
cleanup:
  free(in);
  free(dev);
  free(ref);
  if (st != COH_SUCCESS) coh_fail_context(st, "nystrom map check %s", c->name);
  return st;
}

coh_status coh_nystrom_map_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                 void *user, int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "nystrom map check: device, reference and failures must not be NULL");
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    coh_status st = run_case(&cases[c], device, reference, sink, user, failures);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}
