/* Light entering the medium as a volume source under the lit face (coh_diffusion_rhs_inject), the
 * alternative to eq. 8.8's boundary source, and the clamp of negative outputs. A boundary flux
 * source makes eq. 8.9's radiance negative inside a spot (the -4 L_i/(1+F_dr) term outweighs phi
 * there: docs/diffusion-solver.md); a source below the face, as the dipole's and as the collided
 * light of a refracted beam, leaves the face unlit and its radiance (1+1/C) phi F_t/4pi >= 0.
 * Plain host loops: one pass over the lit columns. */
#include <math.h>

#include "coh/diffusion.h"
#include "core/error.h"

const char *coh_diffusion_injection_name(coh_diffusion_injection injection) {
  switch (injection) {
  case COH_DIFFUSION_INJECT_EXPONENTIAL: return "exponential";
  case COH_DIFFUSION_INJECT_BURIED: return "buried";
  case COH_DIFFUSION_INJECT_BOUNDARY: return "boundary";
  }
  return "unknown";
}

size_t coh_diffusion_clamp_negative(float *map, size_t count) {
  size_t clamped = 0;
  for (size_t q = 0; q < (map ? count : 0); q++)
    if (map[q] < 0.0f) {
      map[q] = 0.0f;
      clamped++;
    }
  return clamped;
}

static double half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

/* Node index of depth layer d (0 = the lit face) in column (i, j). */
static size_t column_node(const coh_grid *g, coh_diffusion_face face, int i, int j, int d) {
  const int k = face == COH_DIFFUSION_BACK ? g->nz - 1 - d : d;
  return (size_t)i + (size_t)g->nx * ((size_t)j + (size_t)g->ny * (size_t)k);
}

/* Adds the power `flux` (alpha' L_i a_f) of one lit column at depth 1/sigma_t' (buried) or as
 * sigma_t' flux exp(-sigma_t' d) over the depth, integrated exactly over each dual cell
 * [z_k - h/2, z_k + h/2] clipped to the slab (exponential); light past the back face is lost, as
 * the beam's would be. */
static void inject_column(const coh_grid *g, coh_diffusion_face face, int i, int j, double flux,
                          double sigma_t, coh_diffusion_injection injection, float *b) {
  const double h = g->hz, depth = (g->nz - 1) * h;
  if (injection == COH_DIFFUSION_INJECT_BURIED) {
    double u = fmin(1.0 / sigma_t, depth) / h;
    int d = (int)floor(u);
    if (d >= g->nz - 1) d = g->nz - 2;
    const double t = u - d;
    size_t p0 = column_node(g, face, i, j, d), p1 = column_node(g, face, i, j, d + 1);
    b[p0] = (float)((double)b[p0] + (1.0 - t) * flux);
    b[p1] = (float)((double)b[p1] + t * flux);
    return;
  }
  for (int d = 0; d < g->nz; d++) {
    const double z0 = fmax(0.0, (d - 0.5) * h), z1 = fmin(depth, (d + 0.5) * h);
    const double part = flux * (exp(-sigma_t * z0) - exp(-sigma_t * z1));
    const size_t p = column_node(g, face, i, j, d);
    b[p] = (float)((double)b[p] + part);
  }
}

coh_status coh_diffusion_rhs_inject(coh_ctx *ctx, const coh_grid *grid, double C,
                                    coh_diffusion_face face, coh_diffusion_injection injection,
                                    const float *kappa, const float *mu, const float *light,
                                    float *b) {
  if (injection == COH_DIFFUSION_INJECT_BOUNDARY)
    return coh_diffusion_rhs_light(ctx, grid, C, face, light, b);
  coh_status st = coh_grid_validate(grid);
  if (st != COH_SUCCESS) return st;
  if (injection != COH_DIFFUSION_INJECT_EXPONENTIAL && injection != COH_DIFFUSION_INJECT_BURIED)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion: unknown light injection %d",
                    (int)injection);
  if (face != COH_DIFFUSION_FRONT && face != COH_DIFFUSION_BACK)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion: face %d is neither front nor back",
                    (int)face);
  if (!kappa || !mu || !light || !b)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion rhs_inject: %s is NULL",
                    !kappa   ? "kappa"
                    : !mu    ? "mu"
                    : !light ? "light"
                             : "b");
  if (grid->nz < 2)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion rhs_inject: a volume source needs nz >= 2 (grid has %d)", grid->nz);
  for (int j = 0; j < grid->ny; j++)
    for (int i = 0; i < grid->nx; i++) {
      const float l = light[(size_t)i + (size_t)grid->nx * j];
      if (!(isfinite(l) && l >= 0.0f))
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "diffusion rhs_inject: L_i at pixel (x %d, y %d) is %g: must be finite and "
                        ">= 0",
                        i, j, (double)l);
      if (l == 0.0f) continue;
      const size_t p = column_node(grid, face, i, j, 0);
      const double k = kappa[p], a = mu[p];
      if (!(isfinite(k) && k > 0.0 && isfinite(a) && a >= 0.0 && 3.0 * k * a <= 1.0))
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "diffusion rhs_inject: kappa %g, mu %g at lit node (%d,%d): need kappa > "
                        "0 and 0 <= mu <= 1/(3 kappa)",
                        k, a, i, j);
      const double sigma_t = 1.0 / (3.0 * k), albedo = 1.0 - a / sigma_t;
      const double area = grid->hx * half(i, grid->nx) * grid->hy * half(j, grid->ny);
      inject_column(grid, face, i, j, albedo * l * area, sigma_t, injection, b);
    }
  return COH_SUCCESS;
}
