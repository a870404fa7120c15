/* Self-check of inverse.gradient: the device against the cpu-ref twin on awkward sizes, with
 * anisotropic spacing, 1:1000 kappa jumps and non-zero accumulators (the op adds to them). Both
 * compute in double in the same order, so the bound is a few ulps of the largest value. */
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
#include "inverse/inverse_internal.h"
#include "selftest/checks.h"

typedef struct grad_case {
  const char *name;
  coh_grid g;
} grad_case;

static const grad_case cases[] = {
    {"2x2x2", {2, 2, 2, 1.0, 1.0, 1.0}},
    {"7x5x3 aniso", {7, 5, 3, 0.3, 0.2, 0.05}},
    {"33x17x9 jump1000", {33, 17, 9, 0.1, 0.1, 0.1}},
};

/* Runs the op on ctx; out holds gk then gm (2n doubles), in: the accumulators' start. */
static coh_status run_on(coh_ctx *ctx, const coh_grid *g, const float *kappa, const double *phi,
                         const double *psi, double *out, double *seconds) {
  const size_t n = coh_grid_nodes(g);
  coh_buffer *b[5] = {NULL, NULL, NULL, NULL, NULL};
  coh_status st = COH_SUCCESS;
  const double t0 = coh_now_seconds();
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &b[0]));
  for (int i = 1; i < 5; i++)
    COH_TRY(st, coh_buffer_create(ctx, n * sizeof(double), &b[i]));
  COH_TRY(st, coh_buffer_write(ctx, b[0], 0, n * sizeof(float), kappa));
  COH_TRY(st, coh_buffer_write(ctx, b[1], 0, n * sizeof(double), phi));
  COH_TRY(st, coh_buffer_write(ctx, b[2], 0, n * sizeof(double), psi));
  COH_TRY(st, coh_buffer_write(ctx, b[3], 0, n * sizeof(double), out));
  COH_TRY(st, coh_buffer_write(ctx, b[4], 0, n * sizeof(double), out + n));
  COH_TRY(st, coh_inverse_gradient_enqueue(ctx, g, b[0], b[1], b[2], b[3], b[4]));
  COH_TRY(st, coh_buffer_read(ctx, b[3], 0, n * sizeof(double), out));
  COH_TRY(st, coh_buffer_read(ctx, b[4], 0, n * sizeof(double), out + n));
  *seconds = coh_now_seconds() - t0;
cleanup:
  for (int i = 0; i < 5; i++)
    coh_buffer_destroy(&b[i]);
  return st;
}

static coh_status run_case(const grad_case *c, coh_ctx *device, coh_ctx *reference,
                           coh_check_sink sink, void *user, int *failures) {
  const size_t n = coh_grid_nodes(&c->g);
  float *kappa = coh_malloc(n * sizeof *kappa, "check kappa");
  double *phi = coh_malloc(n * sizeof *phi, "check phi"), *psi = coh_malloc(n * sizeof *psi, "psi");
  double *dev = coh_malloc(2 * n * sizeof *dev, "check output");
  double *ref = coh_malloc(2 * n * sizeof *ref, "check output");
  coh_status st = COH_SUCCESS;
  if (!kappa || !phi || !psi || !dev || !ref) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t p = 0; p < n; p++) {
    const int block = (int)(p / 7 % 2); /* alternating runs: jumps of 1:1000 */
    kappa[p] = (float)((block ? 1.0 : 1e-3) * (0.5 + coh_hash_uniform(1, p)));
    phi[p] = 1.0 + coh_hash_uniform(2, p);
    psi[p] = coh_hash_uniform(3, p) - 0.5;
    dev[p] = ref[p] = coh_hash_uniform(4, p);
    dev[n + p] = ref[n + p] = -coh_hash_uniform(5, p);
  }
  double t_dev = 0.0, t_ref = 0.0;
  COH_TRY(st, run_on(device, &c->g, kappa, phi, psi, dev, &t_dev));
  COH_TRY(st, run_on(reference, &c->g, kappa, phi, psi, ref, &t_ref));
  double worst = 0.0, scale = 0.0;
  for (size_t i = 0; i < 2 * n && !isnan(worst); i++) { /* a NaN stays: fmax would drop it */
    scale = fmax(scale, fabs(ref[i]));
    const double d = fabs(dev[i] - ref[i]);
    worst = isnan(d) ? NAN : fmax(worst, d);
  }
  coh_check_result r;
  memset(&r, 0, sizeof r);
  snprintf(r.op, sizeof r.op, "inverse.gradient");
  snprintf(r.case_name, sizeof r.case_name, "%s", c->name);
  snprintf(r.metric, sizeof r.metric, "|g-g_ref|_inf / (eps64 |g_ref|_inf)");
  r.error = worst / (DBL_EPSILON * fmax(scale, DBL_MIN));
  r.tolerance = 16.0;
  r.passed = r.error <= r.tolerance;
  r.device_seconds = t_dev;
  r.reference_seconds = t_ref;
  if (!r.passed) (*failures)++;
  if (sink) sink(&r, user);
cleanup:
  free(kappa);
  free(phi);
  free(psi);
  free(dev);
  free(ref);
  if (st != COH_SUCCESS) coh_fail_context(st, "inverse gradient check %s", c->name);
  return st;
}

coh_status coh_inverse_gradient_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                      void *user, int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse gradient check: NULL argument");
  if (!coh_ctx_device(device)->fp64) return COH_SUCCESS; /* the op needs fp64, as the solver */
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    coh_status st = run_case(&cases[c], device, reference, sink, user, failures);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}
