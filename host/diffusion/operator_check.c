/* Self-check of diffusion.apply: the device against the cpu-ref twin, norm-wise (ARCHITECTURE.md
 * conventions 6-8), on awkward, anisotropic and high-contrast grids, and the symmetry of the
 * device operator, which needs no reference. */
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
#include "diffusion/operator_internal.h"

typedef struct check_case {
  const char *name;
  int nx, ny, nz;
  double hx, hy, hz;
  int jump; /* kappa x1000 on alternate 8^3 blocks */
  uint32_t seed;
} check_case;

static const check_case cases[] = {
    {"2x3x5", 2, 3, 5, 0.5, 0.4, 0.3, 0, 11}, /* every node on the boundary */
    {"7x9x11", 7, 9, 11, 0.5, 0.5, 0.5, 0, 1},
    {"33x33x33", 33, 33, 33, 0.25, 0.25, 0.25, 0, 2},
    {"64x64x64", 64, 64, 64, 0.125, 0.125, 0.125, 0, 3},
    {"33x33x33 hz=0.1hx", 33, 33, 33, 0.2, 0.2, 0.02, 0, 4},
    {"33x33x33 jump1000", 33, 33, 33, 0.25, 0.25, 0.25, 1, 5},
};

/* Counter-based hash (lowbias32): values depend only on (seed, stream, index), never on call
 * order, so every run and back end sees the same data. */
static double uniform01(uint32_t seed, uint32_t stream, size_t index) {
  uint32_t h = coh_hash32((uint32_t)index ^ coh_hash32(seed * 0x9e3779b9U + stream * 0x85ebca6bU));
  return (double)(h >> 8) * (1.0 / 16777216.0);
}

static void fill_case(const check_case *c, float *kappa, float *mu, float *u, float *v) {
  size_t p = 0;
  for (int k = 0; k < c->nz; k++)
    for (int j = 0; j < c->ny; j++)
      for (int i = 0; i < c->nx; i++, p++) {
        double kap = 0.05 + 0.95 * uniform01(c->seed, 0, p);
        if (c->jump && ((i / 8 + j / 8 + k / 8) & 1)) kap *= 1000.0;
        kappa[p] = (float)kap;
        mu[p] = (float)(0.01 + uniform01(c->seed, 1, p));
        u[p] = (float)(2.0 * uniform01(c->seed, 2, p) - 1.0); /* crosses zero */
        v[p] = (float)(2.0 * uniform01(c->seed, 3, p) - 1.0);
      }
}

/* Writes the inputs, applies and reads back: the time a caller sees, transfers included. */
static coh_status timed_apply(coh_ctx *ctx, const coh_grid *grid, double C, coh_buffer *const b[4],
                              const float *kappa, const float *mu, const float *x, float *y,
                              double *seconds) {
  coh_status st = COH_SUCCESS;
  const size_t bytes = coh_grid_nodes(grid) * sizeof(float);
  double t0 = coh_now_seconds();
  COH_TRY(st, coh_buffer_write(ctx, b[0], 0, bytes, kappa));
  COH_TRY(st, coh_buffer_write(ctx, b[1], 0, bytes, mu));
  COH_TRY(st, coh_buffer_write(ctx, b[2], 0, bytes, x));
  COH_TRY(st, coh_diffusion_apply_enqueue(ctx, grid, C, b[0], b[1], b[2], b[3], 0, NULL, NULL));
  COH_TRY(st, coh_buffer_read(ctx, b[3], 0, bytes, y));
  *seconds = coh_now_seconds() - t0;
cleanup:
  return st;
}

static void report(coh_check_sink sink, void *user, int *failures, const char *case_name,
                   const char *metric, double error, double device_s, double reference_s) {
  coh_check_result r;
  memset(&r, 0, sizeof r);
  snprintf(r.op, sizeof r.op, "%s", "diffusion.apply");
  snprintf(r.case_name, sizeof r.case_name, "%s", case_name);
  snprintf(r.metric, sizeof r.metric, "%s", metric);
  r.error = error;
  r.tolerance = COH_DIFFUSION_APPLY_TOL;
  r.passed = error <= r.tolerance; /* false for NaN */
  r.device_seconds = device_s;
  r.reference_seconds = reference_s;
  if (!r.passed) (*failures)++;
  if (sink) sink(&r, user);
}

static double dot(const float *a, const float *b, size_t n) {
  double s = 0.0;
  for (size_t p = 0; p < n; p++)
    s += (double)a[p] * (double)b[p];
  return s;
}

static double dot_abs(const double *a, const float *b, size_t n) {
  double s = 0.0;
  for (size_t p = 0; p < n; p++)
    s += fabs(a[p]) * fabs((double)b[p]);
  return s;
}

static coh_status run_case(const check_case *c, coh_ctx *device, coh_ctx *reference,
                           coh_check_sink sink, void *user, int *failures) {
  coh_status st = COH_SUCCESS;
  const coh_grid grid = {c->nx, c->ny, c->nz, c->hx, c->hy, c->hz};
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  const size_t n = coh_grid_nodes(&grid), bytes = n * sizeof(float);
  float *kappa = NULL, *mu = NULL, *u = NULL, *v = NULL, *yu = NULL, *yv = NULL, *yr = NULL;
  double *abs_u = NULL, *abs_v = NULL;
  coh_buffer *bd[4] = {NULL, NULL, NULL, NULL}, *br[4] = {NULL, NULL, NULL, NULL};
  coh_diffusion_params d;
  COH_TRY(st, coh_diffusion_params_make(&grid, C, &d));

  float **fl[7] = {&kappa, &mu, &u, &v, &yu, &yv, &yr};
  for (int a = 0; a < 7; a++)
    if (!(*fl[a] = coh_malloc(bytes, "diffusion check arrays"))) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
  abs_u = coh_calloc(n, sizeof(double), "diffusion check |A||u|");
  abs_v = coh_calloc(n, sizeof(double), "diffusion check |A||v|");
  if (!abs_u || !abs_v) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int b = 0; b < 4; b++) {
    COH_TRY(st, coh_buffer_create(device, bytes, &bd[b]));
    COH_TRY(st, coh_buffer_create(reference, bytes, &br[b]));
  }
  fill_case(c, kappa, mu, u, v);
  coh_diffusion_rows_ref(&d, kappa, mu, u, 1, abs_u);
  coh_diffusion_rows_ref(&d, kappa, mu, v, 1, abs_v);

  /* Each apply twice, timing the second: the first may build the kernel. */
  double t_dev = 0.0, t_ref = 0.0, t_dev_v = 0.0;
  for (int rep = 0; rep < 2; rep++) {
    COH_TRY(st, timed_apply(device, &grid, C, bd, kappa, mu, u, yu, &t_dev));
    COH_TRY(st, timed_apply(reference, &grid, C, br, kappa, mu, u, yr, &t_ref));
  }
  COH_TRY(st, timed_apply(device, &grid, C, bd, kappa, mu, v, yv, &t_dev_v));

  /* ||y_dev - y_ref||_inf / (eps || |A||u| ||_inf); any NaN makes the error NaN. */
  double diff = 0.0, scale = 0.0;
  int nan = 0;
  for (size_t p = 0; p < n; p++) {
    double e = fabs((double)yu[p] - (double)yr[p]);
    if (isnan(e))
      nan = 1;
    else if (e > diff)
      diff = e;
    if (abs_u[p] > scale) scale = abs_u[p];
  }
  double error = nan ? NAN : diff == 0.0 ? 0.0 : diff / (FLT_EPSILON * scale);
  report(sink, user, failures, c->name, "|y-y_ref|_inf / (eps |(|A||x|)|_inf)", error, t_dev,
         t_ref);

  /* Symmetry of the device operator: a float A u is within TOL eps |A||u| of the exact one, so
   * |<Au,v> - <u,Av>| <= TOL eps (<|A||u|,|v|> + <|u|,|A||v|>) for a symmetric A. */
  double asym = fabs(dot(yu, v, n) - dot(u, yv, n));
  double bound = FLT_EPSILON * (dot_abs(abs_u, v, n) + dot_abs(abs_v, u, n));
  double sym_error = isnan(asym) ? NAN : asym == 0.0 ? 0.0 : asym / bound;
  char sym_name[64];
  snprintf(sym_name, sizeof sym_name, "%s symmetry", c->name);
  report(sink, user, failures, sym_name, "|<Au,v>-<u,Av>| / (eps (<|A||u|,|v|>+<|u|,|A||v|>))",
         sym_error, t_dev_v, 0.0);

cleanup:
  for (int b = 0; b < 4; b++) {
    coh_buffer_destroy(&bd[b]);
    coh_buffer_destroy(&br[b]);
  }
  free(kappa);
  free(mu);
  free(u);
  free(v);
  free(yu);
  free(yv);
  free(yr);
  free(abs_u);
  free(abs_v);
  if (st != COH_SUCCESS) coh_fail_context(st, "diffusion.apply check %s", c->name);
  return st;
}

coh_status coh_diffusion_operator_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                        void *user, int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion.apply check: device, reference and failures must not be NULL");
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    coh_status st = run_case(&cases[c], device, reference, sink, user, failures);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}
