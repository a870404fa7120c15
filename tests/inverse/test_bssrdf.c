/* The BSSRDF error E along a run: a reference that keeps one diffusion plan and replaces its
 * material on every compare must give the E of an independent computation (a fresh plan per
 * volume through coh_inverse_render, the sum of §6.3.5 written out here), whatever volumes were
 * compared before; E of the truth itself is 0. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "coh/inverse.h"
#include "test_random.h"

static const double C_TEST = 2.6;

/* E with every front node a source, each volume rendered on its own plan. */
static double independent_e(coh_ctx *ctx, const coh_grid *g, const float *kt, const float *mt,
                            const float *k, const float *m) {
  const size_t nf = (size_t)g->nx * g->ny;
  float *light = calloc(nf * nf, sizeof *light), *rt = calloc(nf * nf, sizeof *rt),
        *re = calloc(nf * nf, sizeof *re);
  int *at = calloc(nf, sizeof *at);
  for (size_t s = 0; s < nf; s++) {
    int li = 0, lj = 0;
    CHECK_OK(coh_diffusion_light_point(g, (double)(s % (size_t)g->nx) * g->hx,
                                       (double)(s / (size_t)g->nx) * g->hy, light + s * nf, &li,
                                       &lj));
    at[s] = li + g->nx * lj;
  }
  CHECK_OK(
      coh_inverse_render(ctx, g, C_TEST, 1.0, COH_DIFFUSION_FRONT, kt, mt, (int)nf, light, rt));
  CHECK_OK(coh_inverse_render(ctx, g, C_TEST, 1.0, COH_DIFFUSION_FRONT, k, m, (int)nf, light, re));
  double num = 0.0, den = 0.0;
  for (size_t s = 0; s < nf; s++)
    for (size_t q = 0; q < nf; q++)
      if ((int)q != at[s]) {
        const double t = rt[s * nf + q], e = re[s * nf + q];
        num += (e - t) * (e - t);
        den += t * t;
      }
  free(light);
  free(rt);
  free(re);
  free(at);
  return num / den;
}

static void random_material(size_t n, unsigned seed, float *kappa, float *mu) {
  float *sa = calloc(n, sizeof *sa), *ss = calloc(n, sizeof *ss);
  double *x = calloc(2 * n, sizeof *x);
  test_fill(sa, n, seed, 0.02, 0.2);
  test_fill(ss, n, seed + 1, 0.5, 3.0);
  coh_inverse_parameters(n, sa, ss, x);
  coh_inverse_material(n, x, kappa, mu);
  free(sa);
  free(ss);
  free(x);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_inverse_bssrdf", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_inverse_bssrdf");
  if (!coh_ctx_device(ctx)->fp64) {
    coh_ctx_destroy(&ctx);
    return check_skip("test_inverse_bssrdf", "the device has no fp64, which the solver needs");
  }
  const coh_grid g = {7, 6, 4, 0.3, 0.3, 0.25};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kt = calloc(n, sizeof *kt), *mt = calloc(n, sizeof *mt);
  float *ka = calloc(n, sizeof *ka), *ma = calloc(n, sizeof *ma);
  float *kb = calloc(n, sizeof *kb), *mb = calloc(n, sizeof *mb);
  random_material(n, 10, kt, mt);
  random_material(n, 20, ka, ma);
  random_material(n, 30, kb, mb);

  coh_inverse_bssrdf *r = NULL;
  CHECK_OK(coh_inverse_bssrdf_create(ctx, &g, C_TEST, kt, mt, (int)nf, &r));
  double ea = -1.0, eb = -1.0, ea2 = -1.0, et = -1.0;
  CHECK_OK(coh_inverse_bssrdf_compare(r, ka, ma, &ea));
  CHECK_OK(coh_inverse_bssrdf_compare(r, kb, mb, &eb));
  CHECK_OK(coh_inverse_bssrdf_compare(r, ka, ma, &ea2));
  CHECK_OK(coh_inverse_bssrdf_compare(r, kt, mt, &et));
  coh_inverse_bssrdf_destroy(&r);
  CHECK(r == NULL);

  const double ia = independent_e(ctx, &g, kt, mt, ka, ma),
               ib = independent_e(ctx, &g, kt, mt, kb, mb);
  printf("E(a) %.9e (independent %.9e), E(b) %.9e (%.9e), E(a) again %.9e, E(truth) %.3e\n", ea, ia,
         eb, ib, ea2, et);
  CHECK(ia > 1e-4 && ib > 1e-4, "the test volumes are too close to the truth: %g %g", ia, ib);
  /* float32 solves to tol 1e-8: the plan's update and a fresh plan agree to rounding */
  CHECK(fabs(ea - ia) <= 1e-5 * ia, "E(a) %.9e, independently %.9e", ea, ia);
  CHECK(fabs(eb - ib) <= 1e-5 * ib, "E(b) %.9e, independently %.9e", eb, ib);
  CHECK(ea2 == ea, "E(a) changed after comparing b: %.9e then %.9e", ea, ea2);
  CHECK(et >= 0.0 && et <= 1e-10, "E of the truth itself is %.3e", et);

  CHECK_FAILS_WITH(coh_inverse_bssrdf_compare(NULL, ka, ma, &ea), COH_ERROR_INVALID_ARGUMENT);
  free(kt);
  free(mt);
  free(ka);
  free(ma);
  free(kb);
  free(mb);
  coh_ctx_destroy(&ctx);
  return check_finish("test_inverse_bssrdf");
}
