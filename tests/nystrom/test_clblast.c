/* The CLBlast GEMM route on the OpenCL device named by $COH_DEVICE, against the host-BLAS route
 * (reconstruction, a selection and relighting). CLBlast compiles its GEMM kernel on first use
 * (7-9 s on PoCL), so the sizes stay small: every call takes CLBlast's direct GEMM. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/context.h"
#include "coh/nystrom.h"

int main(void) {
  coh_ctx *ctx = NULL;
  if (coh_ctx_create(&ctx, NULL) != COH_SUCCESS)
    return check_skip("nystrom_clblast", coh_last_error());
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) {
    coh_ctx_destroy(&ctx);
    return check_skip("nystrom_clblast", "CLBlast needs an OpenCL device");
  }
  coh_nystrom_synthetic *g = NULL;
  CHECK_OK(coh_nystrom_synthetic_create(
      "dipole:pixels=12x10,lights=10x9,sigma_a=0.1,sigma_s=1,spacing=0.1,sigma_a=0.1/0.2/0.3", &g));
  const int m = 120, n = 90, c = 15, r = 14, q = 2;
  int ci[15], ri[14];
  for (int j = 0; j < c; j++)
    ci[j] = (j * 37 + 5) % n;
  for (int i = 0; i < r; i++)
    ri[i] = (i * 53 + 2) % m;
  float *cols = malloc(sizeof(float) * m * c * 3), *rows = malloc(sizeof(float) * r * n * 3);
  CHECK_OK(coh_nystrom_synthetic_columns(g, ci, c, cols));
  CHECK_OK(coh_nystrom_synthetic_rows(g, ri, r, rows));
  coh_nystrom_samples s = {m, n, 3, c, ci, cols, NULL, NULL, r, ri, rows};
  float *out[2], *relit[2], *sel[2];
  float *lights = malloc(sizeof(float) * n * q * 3);
  for (int e = 0; e < n * q * 3; e++)
    lights[e] = (float)((e * 7919) % 101) / 100.0f;
  const int srows[3] = {119, 0, 64}, scols[2] = {3, 89};
  const char *route_name[2] = {NULL, NULL};
  double gemm_s[2] = {0, 0};
  for (int route = 0; route < 2; route++) {
    coh_nystrom_options o;
    coh_nystrom_options_default(&o);
    o.gemm = route ? COH_NYSTROM_GEMM_CLBLAST : COH_NYSTROM_GEMM_HOST_BLAS;
    o.block_rows = 50;
    out[route] = calloc((size_t)m * n * 3, sizeof(float));
    relit[route] = calloc((size_t)m * q * 3, sizeof(float));
    sel[route] = calloc(3 * 2 * 3, sizeof(float));
    coh_nystrom_plan *plan = NULL;
    CHECK_OK(coh_nystrom_plan_create(ctx, &s, &o, &plan));
    if (!plan) continue;
    route_name[route] = coh_nystrom_plan_get_info(plan)->gemm_route;
    coh_nystrom_stats st;
    CHECK_OK(coh_nystrom_reconstruct_block(plan, 0, m, 0, n, out[route], &st));
    gemm_s[route] = st.gemm_seconds;
    CHECK_OK(coh_nystrom_relight(plan, lights, q, 0, relit[route], NULL));
    CHECK_OK(coh_nystrom_reconstruct_selection(plan, srows, 3, scols, 2, sel[route], NULL));
    coh_nystrom_plan_destroy(&plan);
  }
  CHECK(route_name[0] && !strcmp(route_name[0], "host-blas"), "route 0: %s", route_name[0]);
  CHECK(route_name[1] && !strcmp(route_name[1], "clblast"), "route 1: %s", route_name[1]);
  double d = coh_nystrom_relative_error(out[0], out[1], (size_t)m * n * 3);
  double dl = coh_nystrom_relative_error(relit[0], relit[1], (size_t)m * q * 3);
  double ds = coh_nystrom_relative_error(sel[0], sel[1], 18);
  printf("  CLBlast vs host BLAS: reconstruction %.2e, relight %.2e, selection %.2e (gemm %.3f s, "
         "first CLBlast use included, vs %.3f s)\n",
         d, dl, ds, gemm_s[1], gemm_s[0]);
  /* float32 GEMMs summed in other orders: 2.3e-5 measured with the default (held-out) gamma. */
  CHECK(d < 1e-4 && dl < 1e-4 && ds < 1e-4, "routes differ: %g %g %g", d, dl, ds);
  float *truth = malloc(sizeof(float) * m * n * 3);
  CHECK_OK(coh_nystrom_synthetic_block(g, 0, m, 0, n, truth));
  double e = coh_nystrom_relative_error(truth, out[1], (size_t)m * n * 3);
  CHECK(e < 0.2, "CLBlast route's reconstruction is %g from the truth", e);
  free(truth);
  for (int route = 0; route < 2; route++) {
    free(out[route]);
    free(relit[route]);
    free(sel[route]);
  }
  free(cols);
  free(rows);
  free(lights);
  coh_nystrom_synthetic_destroy(&g);
  coh_ctx_destroy(&ctx);
  return check_finish("nystrom_clblast");
}
