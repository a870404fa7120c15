/* The diffusion operator y = A x on the back end named by $COH_DEVICE: device against cpu-ref,
 * closed forms that need no reference, operator properties, and bad input. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "test_random.h"
#include "coh/context.h"
#include "coh/diffusion.h"
#include "coh/selftest.h"
#include "diffusion/operator_internal.h"

#define TOL COH_DIFFUSION_APPLY_TOL
#define EPS ((double)FLT_EPSILON)

static float *alloc_f(size_t n) { return calloc(n, sizeof(float)); }

static double dot(const float *a, const float *b, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; i++)
    s += (double)a[i] * (double)b[i];
  return s;
}

static coh_diffusion_params params_of(const coh_grid *g, double C) {
  coh_diffusion_params d;
  memset(&d, 0, sizeof d);
  coh_status st = coh_diffusion_params_make(g, C, &d);
  CHECK(st == COH_SUCCESS, "params for %dx%dx%d: %s", g->nx, g->ny, g->nz, coh_last_error());
  return d;
}

static void sink(const coh_check_result *r, void *user) {
  (void)user;
  printf("  %-16s %-28s error %9.3g (tol %g) %s  device %.2f ms, ref %.2f ms\n", r->op,
         r->case_name, r->error, r->tolerance, r->passed ? "ok" : "FAIL", 1e3 * r->device_seconds,
         1e3 * r->reference_seconds);
}

static void test_against_reference(coh_ctx *ctx, coh_ctx *ref) {
  int failures = 0;
  CHECK_OK(coh_diffusion_operator_check(ctx, ref, sink, NULL, &failures));
  CHECK(failures == 0, "%d self-check results out of tolerance", failures);
}

/* Homogeneous kappa, mu: interior rows of A phi for phi = a + b.r (zero diffusion) and for
 * phi = c.(x^2, y^2, z^2) (-div grad phi = -2 (cx+cy+cz), exact for quadratics). */
static void test_closed_forms(coh_ctx *ctx) {
  const coh_grid g = {9, 8, 7, 0.3, 0.5, 0.2};
  const double kap = 0.7, mu = 0.3, C = 2.5;
  const size_t n = coh_grid_nodes(&g);
  float *kappa = alloc_f(n), *muv = alloc_f(n), *phi = alloc_f(n), *y = alloc_f(n);
  const double V = g.hx * g.hy * g.hz;
  const double gx = kap * g.hy * g.hz / g.hx, gy = kap * g.hx * g.hz / g.hy,
               gz = kap * g.hx * g.hy / g.hz;
  for (size_t p = 0; p < n; p++) {
    kappa[p] = (float)kap;
    muv[p] = (float)mu;
  }
  /* Field values and the expected interior rows, per case. */
  const double lin[4] = {0.4, -1.5, 2.0, 0.75};                  /* a, b */
  const double quad[2][3] = {{1.0, 0.0, 0.0}, {1.0, 2.0, -1.0}}; /* x^2 alone, then all axes */
  for (int c = 0; c < 3; c++) {
    size_t p = 0;
    for (int k = 0; k < g.nz; k++)
      for (int j = 0; j < g.ny; j++)
        for (int i = 0; i < g.nx; i++, p++) {
          double X = i * g.hx, Y = j * g.hy, Z = k * g.hz;
          phi[p] = (float)(c == 0 ? lin[0] + lin[1] * X + lin[2] * Y + lin[3] * Z
                                  : quad[c - 1][0] * X * X + quad[c - 1][1] * Y * Y +
                                        quad[c - 1][2] * Z * Z);
        }
    CHECK_OK(coh_diffusion_apply(ctx, &g, C, kappa, muv, phi, y));
    double worst = 0.0;
    p = 0;
    for (int k = 0; k < g.nz; k++)
      for (int j = 0; j < g.ny; j++)
        for (int i = 0; i < g.nx; i++, p++) {
          if (i == 0 || j == 0 || k == 0 || i == g.nx - 1 || j == g.ny - 1 || k == g.nz - 1)
            continue;
          double lap = c == 0 ? 0.0 : 2.0 * (quad[c - 1][0] + quad[c - 1][1] + quad[c - 1][2]);
          double want = -kap * V * lap + mu * V * phi[p];
          /* |A||phi| of this row: the scale of the norm-wise bound. */
          const size_t sy = (size_t)g.nx, sz = (size_t)g.nx * (size_t)g.ny;
          double ap = fabs(phi[p]);
          double scale = gx * (2 * ap + fabs(phi[p - 1]) + fabs(phi[p + 1])) +
                         gy * (2 * ap + fabs(phi[p - sy]) + fabs(phi[p + sy])) +
                         gz * (2 * ap + fabs(phi[p - sz]) + fabs(phi[p + sz])) + mu * V * ap;
          double e = fabs(y[p] - want) / (EPS * scale);
          if (!(e <= worst)) worst = e;
        }
    printf("  closed form %s: worst interior error %.3g eps |A||phi|\n",
           c == 0   ? "linear"
           : c == 1 ? "x^2"
                    : "x^2+2y^2-z^2",
           worst);
    CHECK(worst <= TOL, "closed form case %d: error %g eps (tol %g)", c, worst, TOL);
  }
  free(kappa);
  free(muv);
  free(phi);
  free(y);
}

/* sum_p (A 1)_p = S / (2C) + mu |Omega|: the diffusion terms cancel in pairs (and vanish exactly
 * for a constant field), leaving boundary area and volume; random kappa, anisotropic spacing. */
static void test_row_sum(coh_ctx *ctx) {
  const coh_grid grids[2] = {{13, 6, 9, 0.7, 0.2, 0.05}, {2, 2, 2, 1.0, 3.0, 0.5}};
  for (int gi = 0; gi < 2; gi++) {
    const coh_grid *g = &grids[gi];
    const size_t n = coh_grid_nodes(g);
    const double mu = 0.37, C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
    float *kappa = alloc_f(n), *muv = alloc_f(n), *one = alloc_f(n), *y = alloc_f(n);
    test_fill(kappa, n, 7, 0.01, 3.0);
    for (size_t p = 0; p < n; p++) {
      muv[p] = (float)mu;
      one[p] = 1.0f;
    }
    CHECK_OK(coh_diffusion_apply(ctx, g, C, kappa, muv, one, y));
    double sum = 0.0;
    for (size_t p = 0; p < n; p++)
      sum += y[p];
    double X = (g->nx - 1) * g->hx, Y = (g->ny - 1) * g->hy, Z = (g->nz - 1) * g->hz;
    double want = 2.0 * (X * Y + Y * Z + X * Z) / (2.0 * C) + mu * X * Y * Z;
    double rel = fabs(sum - want) / want;
    printf("  row sum %dx%dx%d: %.9g vs %.9g, relative %.3g eps\n", g->nx, g->ny, g->nz, sum, want,
           rel / EPS);
    CHECK(rel <= TOL * EPS, "row sum %g, want %g (relative %g)", sum, want, rel);
    free(kappa);
    free(muv);
    free(one);
    free(y);
  }
}

/* Symmetry, positivity and linearity on random data (positivity with mu = 0 too: the Robin
 * term alone makes A definite). */
static void test_properties(coh_ctx *ctx) {
  const coh_grid g = {17, 13, 11, 0.2, 0.25, 0.1};
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  const size_t n = coh_grid_nodes(&g);
  const coh_diffusion_params d = params_of(&g, C);
  float *kappa = alloc_f(n), *mu = alloc_f(n), *zero = alloc_f(n), *u = alloc_f(n), *v = alloc_f(n),
        *w = alloc_f(n), *au = alloc_f(n), *av = alloc_f(n), *aw = alloc_f(n);
  double *abs_u = calloc(n, sizeof(double)), *abs_v = calloc(n, sizeof(double)),
         *abs_w = calloc(n, sizeof(double));
  test_fill(kappa, n, 21, 0.02, 2.0);
  test_fill(mu, n, 22, 0.0, 1.5);
  test_fill(u, n, 23, -1.0, 1.0);
  test_fill(v, n, 24, -1.0, 1.0);
  const float a = 0.75f, b = -1.25f;
  for (size_t p = 0; p < n; p++)
    w[p] = a * u[p] + b * v[p];
  CHECK_OK(coh_diffusion_apply(ctx, &g, C, kappa, mu, u, au));
  CHECK_OK(coh_diffusion_apply(ctx, &g, C, kappa, mu, v, av));
  CHECK_OK(coh_diffusion_apply(ctx, &g, C, kappa, mu, w, aw));
  coh_diffusion_rows_ref(&d, kappa, mu, u, 1, abs_u);
  coh_diffusion_rows_ref(&d, kappa, mu, v, 1, abs_v);
  coh_diffusion_rows_ref(&d, kappa, mu, w, 1, abs_w);

  double bound = 0.0;
  for (size_t p = 0; p < n; p++)
    bound += abs_u[p] * fabs(v[p]) + fabs(u[p]) * abs_v[p];
  double asym = fabs(dot(au, v, n) - dot(u, av, n)) / (EPS * bound);
  printf("  symmetry: |<Au,v>-<u,Av>| = %.3g eps (<|A||u|,|v|>+<|u|,|A||v|>)\n", asym);
  CHECK(asym <= TOL, "symmetry error %g", asym);

  double uau = dot(u, au, n);
  CHECK(uau > 0.0, "<u,Au> = %g", uau);
  float *az = alloc_f(n);
  CHECK_OK(coh_diffusion_apply(ctx, &g, C, kappa, zero, u, az));
  double uazu = dot(u, az, n);
  CHECK(uazu > 0.0, "<u,A0 u> = %g with mu = 0", uazu);
  free(az);

  /* |A w - (a A u + b A v)| <= TOL eps (|A||w| + |a||A||u| + |b||A||v|) per row. */
  double worst = 0.0;
  for (size_t p = 0; p < n; p++) {
    double lhs = aw[p], rhs = (double)a * au[p] + (double)b * av[p];
    double scale = abs_w[p] + fabs(a) * abs_u[p] + fabs(b) * abs_v[p];
    double e = fabs(lhs - rhs) / (EPS * scale);
    if (!(e <= worst)) worst = e;
  }
  printf("  linearity: worst %.3g eps (|A||w| + |a||A||u| + |b||A||v|)\n", worst);
  CHECK(worst <= TOL, "linearity error %g", worst);

  free(kappa);
  free(mu);
  free(zero);
  free(u);
  free(v);
  free(w);
  free(au);
  free(av);
  free(aw);
  free(abs_u);
  free(abs_v);
  free(abs_w);
}

static void test_bad_input(coh_ctx *ctx) {
  const coh_grid g = {5, 4, 6, 0.5, 0.5, 0.5};
  const size_t n = coh_grid_nodes(&g);
  float *kappa = alloc_f(n), *mu = alloc_f(n), *x = alloc_f(n), *y = alloc_f(n);
  test_fill(kappa, n, 31, 0.1, 1.0);
  test_fill(mu, n, 32, 0.1, 1.0);
  test_fill(x, n, 33, -1.0, 1.0);
  CHECK_OK(coh_diffusion_apply(ctx, &g, 2.6, kappa, mu, x, y));

  const size_t bad = 2 + 5 * (1 + 4 * 3); /* node (2,1,3) */
  kappa[bad] = NAN;
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, kappa, mu, x, y), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "kappa") && strstr(coh_last_error(), "(2,1,3)"),
        "error text '%s' should name kappa at (2,1,3)", coh_last_error());
  kappa[bad] = INFINITY;
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, kappa, mu, x, y), COH_ERROR_BAD_INPUT);
  kappa[bad] = 0.5f;
  mu[n - 1] = -0.25f;
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, kappa, mu, x, y), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "mu") && strstr(coh_last_error(), "(4,3,5)") &&
            strstr(coh_last_error(), "-0.25"),
        "error text '%s' should name mu = -0.25 at (4,3,5)", coh_last_error());
  mu[n - 1] = 0.5f;

  coh_grid flat = g;
  flat.nx = 1;
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &flat, 2.6, kappa, mu, x, y),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(coh_last_error(), "nx") != NULL, "'%s' should name nx", coh_last_error());
  coh_grid neg = g;
  neg.hz = -0.5;
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &neg, 2.6, kappa, mu, x, y),
                   COH_ERROR_INVALID_ARGUMENT);
  neg.hz = NAN;
  CHECK_FAILS_WITH(coh_grid_validate(&neg), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_grid_validate(NULL), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 0.0, kappa, mu, x, y), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, -1.0, kappa, mu, x, y), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, NAN, kappa, mu, x, y), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, NULL, mu, x, y), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_apply(NULL, &g, 2.6, kappa, mu, x, y), COH_ERROR_INVALID_ARGUMENT);

  /* Enqueue form: undersized and aliased buffers are refused before anything is enqueued. */
  coh_buffer *bk = NULL, *bm = NULL, *bx = NULL, *small = NULL;
  const size_t bytes = n * sizeof(float);
  CHECK_OK(coh_buffer_create(ctx, bytes, &bk));
  CHECK_OK(coh_buffer_create(ctx, bytes, &bm));
  CHECK_OK(coh_buffer_create(ctx, bytes, &bx));
  CHECK_OK(coh_buffer_create(ctx, bytes - sizeof(float), &small));
  if (bk && bm && bx && small) {
    CHECK_FAILS_WITH(coh_diffusion_apply_enqueue(ctx, &g, 2.6, bk, bm, bx, small, 0, NULL, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    CHECK_FAILS_WITH(coh_diffusion_apply_enqueue(ctx, &g, 2.6, bk, bm, bx, bx, 0, NULL, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    CHECK_FAILS_WITH(coh_diffusion_apply_enqueue(ctx, &g, 2.6, bk, bm, NULL, bx, 0, NULL, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
  }
  coh_buffer_destroy(&small);
  coh_buffer_destroy(&bx);
  coh_buffer_destroy(&bm);
  coh_buffer_destroy(&bk);
  free(kappa);
  free(mu);
  free(x);
  free(y);
}

static void test_grid_and_constant(void) {
  const coh_grid g = {7, 9, 11, 1.0, 1.0, 1.0};
  CHECK(coh_grid_nodes(&g) == 693, "nodes %zu", coh_grid_nodes(&g));
  CHECK(coh_grid_nodes(NULL) == 0, "NULL grid");
  CHECK_OK(coh_grid_validate(&g));
  /* By hand: F_dr(1.3) = -1.440/1.69 + 0.710/1.3 + 0.668 + 0.0636*1.3
   *                    = -0.852071 + 0.546154 + 0.668 + 0.082680 = 0.444763,
   * C = 1.444763 / 0.555237 = 2.60207. */
  double fdr = coh_fresnel_diffuse_reflectance(1.3, COH_FDR_GROENHUIS);
  double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  CHECK(fabs(fdr - 0.444763) < 1e-6, "F_dr(1.3) = %.9g", fdr);
  CHECK(fabs(C - 2.60207) < 1e-5, "C(1.3) = %.9g, want 2.60207", C);
  CHECK(fabs(C - 2.60) < 0.005, "C(1.3) = %.9g, want about 2.60", C);
  /* Matched index: almost no internal reflection; below 1 the fit does not apply. */
  double c1 = coh_boundary_constant(1.0, COH_FDR_GROENHUIS);
  CHECK(fabs(c1 - 1.0032) < 1e-3, "C(1.0) = %g", c1);
  CHECK(isnan(coh_boundary_constant(0.8, COH_FDR_GROENHUIS)), "eta < 1 gives NaN");
  CHECK(isnan(coh_boundary_constant(NAN, COH_FDR_GROENHUIS)), "NaN eta gives NaN");
}

int main(void) {
  test_grid_and_constant();
  coh_ctx *ctx = NULL, *ref = NULL;
  coh_status st = coh_ctx_create(&ctx, NULL);
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_operator", coh_last_error());
  CHECK_OK(st);
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  if (ctx && ref) {
    printf("device: %s (%s)\n", coh_ctx_device(ctx)->name, coh_ctx_device(ctx)->id);
    test_against_reference(ctx, ref);
    test_closed_forms(ctx);
    test_row_sum(ctx);
    test_properties(ctx);
    test_bad_input(ctx);
  }
  coh_ctx_destroy(&ref);
  coh_ctx_destroy(&ctx);
  return check_finish("test_operator");
}
