/* Self-check of polygrid.relax_interior and polygrid.relax_boundary (and their _half forms, with
 * the coefficients as 16-bit halves): 20 Jacobi sweeps on a
 * heterogeneous L of three cubes (cross-block links, every face class) on the device against the
 * cpu-ref twins, in float ulps of the largest value. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/timer.h"
#include "polygrid/polygrid_internal.h"
#include "selftest/checks.h"

coh_status coh_polygrid_relax_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                    void *user, int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid check: NULL argument");
  const int L[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0};
  const double origin[3] = {0.5, -1.0, 2.0};
  coh_polycube pc;
  coh_polygrid g;
  memset(&g, 0, sizeof g);
  coh_status st = coh_polycube_from_list(L, 3, 0.7, origin, &pc);
  if (st == COH_SUCCESS) st = coh_polygrid_from_polycube(&pc, 7, &g);
  coh_polycube_free(&pc);
  if (st != COH_SUCCESS) return st;
  const size_t n = g.nodes, nb = g.boundary;
  float *kappa = coh_malloc(n * 4, "check"), *mu = coh_malloc(n * 4, "check");
  float *src = coh_malloc(n * 4, "check"), *q = coh_malloc(nb * 4, "check");
  float *phi[2] = {coh_calloc(n, 4, "check"), coh_calloc(n, 4, "check")};
  float *phib[2] = {coh_calloc(nb, 4, "check"), coh_calloc(nb, 4, "check")};
  double seconds[2] = {0, 0};
  if (!kappa || !mu || !src || !q || !phi[0] || !phi[1] || !phib[0] || !phib[1]) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t p = 0; p < n; p++) {
    kappa[p] = (float)((p / 11 % 2 ? 1.0 : 1e-3) * (0.2 + coh_hash_uniform(1, p)));
    mu[p] = (float)(0.3 * coh_hash_uniform(2, p));
    src[p] = (float)coh_hash_uniform(3, p);
  }
  for (size_t b = 0; b < nb; b++)
    q[b] = (float)(3.0 * coh_hash_uniform(4, b));
  for (int half = 0; half < 2; half++) { /* float coefficients, then halves */
    for (int k = 0; k < 2; k++) {
      coh_polygrid_solve_report rep;
      coh_polygrid_plan *plan = NULL;
      coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
      o.max_sweeps = 20;
      o.tol = 0.0;
      memset(phi[k], 0, n * sizeof(float));
      memset(phib[k], 0, nb * sizeof(float));
      const coh_polygrid_plan_options po = {1, COH_POLYGRID_CONSERVATIVE, 2.6, half};
      COH_TRY(st, coh_polygrid_plan_create_with(k ? reference : device, &g, &po, kappa, mu, src,
                                                &plan));
      st = coh_polygrid_plan_solve(plan, q, &o, phi[k], phib[k], &rep);
      coh_polygrid_plan_destroy(&plan);
      if (st != COH_SUCCESS) goto cleanup;
      seconds[k] = rep.seconds;
    }
    double worst = 0.0, scale = 0.0;
    for (size_t p = 0; p < n; p++) {
      worst = fmax(worst, fabs((double)phi[0][p] - phi[1][p]));
      scale = fmax(scale, fabs((double)phi[1][p]));
    }
    for (size_t b = 0; b < nb; b++) {
      worst = fmax(worst, fabs((double)phib[0][b] - phib[1][b]));
      scale = fmax(scale, fabs((double)phib[1][b]));
    }
    coh_check_result r;
    memset(&r, 0, sizeof r);
    snprintf(r.op, sizeof r.op, half ? "polygrid.relax_half" : "polygrid.relax");
    snprintf(r.case_name, sizeof r.case_name, "L of 3 cubes R7, 20 sweeps");
    snprintf(r.metric, sizeof r.metric, "|phi-phi_ref|_inf / (eps |phi_ref|_inf)");
    r.error = worst / (FLT_EPSILON * fmax(scale, FLT_MIN));
    r.tolerance = 64.0;
    r.passed = r.error <= r.tolerance;
    r.device_seconds = seconds[0];
    r.reference_seconds = seconds[1];
    if (!r.passed) (*failures)++;
    if (sink) sink(&r, user);
  }
cleanup:
  free(kappa);
  free(mu);
  free(src);
  free(q);
  for (int k = 0; k < 2; k++) {
    free(phi[k]);
    free(phib[k]);
  }
  coh_polygrid_free(&g);
  return st;
}
