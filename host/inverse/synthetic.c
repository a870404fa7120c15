/* Synthetic experiments (§6.3.5): the built-in volume, n x n region lights, forward rendering of
 * measurements, and the BSSRDF error E between two volumes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "inverse/inverse_internal.h"

static double blob(double u, double v, double cu, double cv, double r) {
  return exp(-((u - cu) * (u - cu) + (v - cv) * (v - cv)) / (2.0 * r * r));
}

/* Two smooth inclusions seen from the front — a strongly scattering one and an absorbing one —
 * and scattering that grows with depth; sigma_s' in [1, 3], sigma_a in [0.01, 0.05] per mm. */
void coh_inverse_synthetic_volume(const coh_grid *g, float *sigma_a, float *sigma_s) {
  size_t p = 0;
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++, p++) {
        const double u = (double)i / (g->nx - 1), v = (double)j / (g->ny - 1),
                     w = (double)k / (g->nz - 1);
        sigma_s[p] = (float)(1.0 + 1.5 * blob(u, v, 0.3, 0.35, 0.12) + 0.5 * w);
        sigma_a[p] = (float)(0.01 + 0.04 * blob(u, v, 0.7, 0.65, 0.15));
      }
}

coh_status coh_inverse_region_lights(const coh_grid *g, int n, float *light) {
  if (!g || !light || n < 1 || n > g->nx || n > g->ny)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "inverse: %d x %d lit regions need 1 <= n <= the face's %d x %d nodes", n, n,
                    g ? g->nx : 0, g ? g->ny : 0);
  const size_t nf = (size_t)g->nx * g->ny;
  memset(light, 0, (size_t)n * n * nf * sizeof *light);
  for (int j = 0; j < g->ny; j++)
    for (int i = 0; i < g->nx; i++) {
      const int a = (int)((long)i * n / g->nx), b = (int)((long)j * n / g->ny);
      light[(size_t)(a + n * b) * nf + (size_t)i + (size_t)g->nx * j] = 1.0f;
    }
  return COH_SUCCESS;
}

/* Front-face radiance of `count` light maps (each nf floats) on a plan. */
static coh_status render_plan(coh_ctx *ctx, coh_diffusion_plan *plan, const coh_grid *g, double C,
                              double ft, coh_diffusion_face lit, int count, const float *light,
                              float *radiance) {
  const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
  float *b = coh_malloc(n * sizeof *b, "a right-hand side");
  float *phi = coh_malloc(n * sizeof *phi, "a field");
  coh_status st = (b && phi) ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  coh_diffusion_solve_options so = coh_diffusion_solve_defaults();
  so.tol = 1e-8;
  for (int m = 0; m < count && st == COH_SUCCESS; m++) {
    const float *Li = light + (size_t)m * nf;
    memset(b, 0, n * sizeof *b);
    st = coh_diffusion_rhs_light(ctx, g, C, lit, Li, b);
    if (st == COH_SUCCESS) st = coh_diffusion_plan_solve(plan, 1, b, phi, &so, NULL);
    if (st == COH_SUCCESS)
      st = coh_diffusion_face_outputs(ctx, g, C, ft, COH_DIFFUSION_FRONT, phi,
                                      lit == COH_DIFFUSION_FRONT ? Li : NULL,
                                      radiance + (size_t)m * nf, NULL);
  }
  free(b);
  free(phi);
  return st;
}

coh_status coh_inverse_render(coh_ctx *ctx, const coh_grid *g, double C, double ft,
                              coh_diffusion_face lit, const float *kappa, const float *mu,
                              int count, const float *light, float *radiance) {
  if (!ctx || !g || !kappa || !mu || !light || !radiance || count < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse render: NULL argument or no lights");
  coh_diffusion_plan *plan = NULL;
  coh_status st = coh_diffusion_plan_create(ctx, g, C, 1, kappa, mu, &plan);
  if (st == COH_SUCCESS) st = render_plan(ctx, plan, g, C, ft, lit, count, light, radiance);
  coh_diffusion_plan_destroy(&plan);
  return st;
}

struct coh_inverse_bssrdf {
  coh_ctx *ctx;
  coh_grid grid;
  double C;
  int count;    /* sources */
  float *light; /* count point-light maps */
  float *rd;    /* count front-face maps of the true R_d */
  float *re;    /* scratch: the compared volume's R_d, same layout */
  int *at;      /* each source's node */
  /* Made once for the truth; each compare only replaces the material (--track-e compares on
   * every tracked iteration, and a plan's kernels and hierarchy cost more than its update). */
  coh_diffusion_plan *plan;
};

void coh_inverse_bssrdf_destroy(coh_inverse_bssrdf **pr) {
  if (!pr || !*pr) return;
  free((*pr)->light);
  free((*pr)->rd);
  free((*pr)->re);
  free((*pr)->at);
  coh_diffusion_plan_destroy(&(*pr)->plan);
  free(*pr);
  *pr = NULL;
}

coh_status coh_inverse_bssrdf_create(coh_ctx *ctx, const coh_grid *g, double C,
                                     const float *kappa_true, const float *mu_true, int sources,
                                     coh_inverse_bssrdf **out) {
  if (!ctx || !g || !kappa_true || !mu_true || !out || sources < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse E: NULL argument or no sources");
  *out = NULL;
  const size_t nf = (size_t)g->nx * g->ny;
  /* A regular lattice of about `sources` nodes (step s along both axes), or every node. */
  int step = 1;
  while ((size_t)((g->nx + step - 1) / step) * (size_t)((g->ny + step - 1) / step) >
         (size_t)sources)
    step++;
  const int ni = (g->nx + step - 1) / step, nj = (g->ny + step - 1) / step;
  coh_inverse_bssrdf *r = coh_calloc(1, sizeof *r, "the BSSRDF reference");
  if (!r) return COH_ERROR_OUT_OF_MEMORY;
  r->ctx = ctx;
  r->grid = *g;
  r->C = C;
  r->count = ni * nj;
  r->light = coh_calloc((size_t)r->count * nf, sizeof *r->light, "point lights");
  r->rd = coh_malloc((size_t)r->count * nf * sizeof *r->rd, "the true R_d");
  r->re = coh_malloc((size_t)r->count * nf * sizeof *r->re, "the estimated R_d");
  r->at = coh_malloc((size_t)r->count * sizeof *r->at, "the source nodes");
  coh_status st = (r->light && r->rd && r->re && r->at) ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  for (int s = 0; s < r->count && st == COH_SUCCESS; s++) {
    /* centred lattice: offsets step/2 from the first node */
    const int i = (s % ni) * step + (step - 1) / 2, j = (s / ni) * step + (step - 1) / 2;
    int li = 0, lj = 0;
    st = coh_diffusion_light_point(g, (i < g->nx ? i : g->nx - 1) * g->hx,
                                   (j < g->ny ? j : g->ny - 1) * g->hy, r->light + (size_t)s * nf,
                                   &li, &lj);
    r->at[s] = li + g->nx * lj;
  }
  if (st == COH_SUCCESS)
    st = coh_diffusion_plan_create(ctx, g, C, 1, kappa_true, mu_true, &r->plan);
  if (st == COH_SUCCESS)
    st = render_plan(ctx, r->plan, g, C, 1.0, COH_DIFFUSION_FRONT, r->count, r->light, r->rd);
  if (st != COH_SUCCESS) {
    coh_inverse_bssrdf_destroy(&r);
    return st;
  }
  *out = r;
  return COH_SUCCESS;
}

coh_status coh_inverse_bssrdf_compare(coh_inverse_bssrdf *r, const float *kappa, const float *mu,
                                      double *error) {
  if (!r || !kappa || !mu || !error)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse E: NULL argument");
  const size_t nf = (size_t)r->grid.nx * r->grid.ny;
  const float *re = r->re;
  coh_status st = coh_diffusion_plan_set_material(r->plan, kappa, mu);
  if (st == COH_SUCCESS)
    st = render_plan(r->ctx, r->plan, &r->grid, r->C, 1.0, COH_DIFFUSION_FRONT, r->count, r->light,
                     r->re);
  if (st == COH_SUCCESS) {
    double num = 0.0, den = 0.0;
    for (int s = 0; s < r->count; s++)
      for (size_t q = 0; q < nf; q++) {
        if ((int)q == r->at[s]) continue; /* x_i != x_j */
        const double t = r->rd[(size_t)s * nf + q], e = re[(size_t)s * nf + q];
        num += (e - t) * (e - t);
        den += t * t;
      }
    *error = den > 0.0 ? num / den : 0.0;
  }
  return st;
}

coh_status coh_inverse_bssrdf_error(coh_ctx *ctx, const coh_grid *g, double C,
                                    const float *kappa_true, const float *mu_true,
                                    const float *kappa, const float *mu, int sources,
                                    double *error) {
  if (!kappa || !mu || !error)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse E: NULL argument");
  coh_inverse_bssrdf *r = NULL;
  coh_status st = coh_inverse_bssrdf_create(ctx, g, C, kappa_true, mu_true, sources, &r);
  if (st == COH_SUCCESS) st = coh_inverse_bssrdf_compare(r, kappa, mu, error);
  coh_inverse_bssrdf_destroy(&r);
  return st;
}
