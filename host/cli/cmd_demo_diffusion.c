/* coh demo, diffusion part: a heterogeneous marble-like slab under a spot light, solved with the
 * multigrid plan; writes phi slices (PNG), the front-face radiance (PNG and EXR) and the
 * convergence table. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "core/hash.h"

/* Smooth value noise on a lattice of the given cell size (trilinear between hashed corners). */
static double value_noise(double x, double y, double z, double cell, uint32_t seed) {
  const double u = x / cell, v = y / cell, w = z / cell;
  const int i = (int)floor(u), j = (int)floor(v), k = (int)floor(w);
  const double fu = u - i, fv = v - j, fw = w - k;
  double sum = 0.0;
  for (int c = 0; c < 8; c++) {
    const int di = c & 1, dj = (c >> 1) & 1, dk = c >> 2;
    const uint32_t h = coh_hash32((uint32_t)(i + di) * 73856093u ^ (uint32_t)(j + dj) * 19349663u ^
                                  (uint32_t)(k + dk) * 83492791u ^ seed);
    const double val = (double)(h >> 8) / 16777216.0;
    sum += val * (di ? fu : 1 - fu) * (dj ? fv : 1 - fv) * (dk ? fw : 1 - fw);
  }
  return sum;
}

/* Marble: sigma_s' high in thin veins (|sin| of a turbulent phase), lower in the matrix; sigma_a
 * per channel warmer in the veins. */
static void marble(const coh_grid *g, float *kappa, float *mu) {
  const size_t n = coh_grid_nodes(g);
  const double sa_matrix[3] = {0.004, 0.006, 0.012}, sa_vein[3] = {0.02, 0.05, 0.09};
  size_t p = 0;
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++, p++) {
        const double x = i * g->hx, y = j * g->hy, z = k * g->hz;
        const double turb = value_noise(x, y, z, 2.0, 1) + 0.5 * value_noise(x, y, z, 1.0, 2) +
                            0.25 * value_noise(x, y, z, 0.5, 3);
        const double vein = pow(fabs(sin(0.9 * x + 0.4 * y + 4.0 * turb)), 8.0);
        const double ss = 2.0 + 18.0 * vein;
        for (int c = 0; c < 3; c++) {
          const double sa = sa_matrix[c] + (sa_vein[c] - sa_matrix[c]) * vein;
          kappa[c * n + p] = (float)(1.0 / (3.0 * (sa + ss)));
          mu[c * n + p] = (float)sa;
        }
      }
}

/* An RGB image of a z-slice (or the face maps when `maps`), tone-mapped by the max per image. */
static int write_rgb(const char *path, const float *planar, size_t stride, int nx, int ny,
                     int raw) {
  coh_image img;
  int st = coh_image_alloc(&img, nx, ny, 3);
  if (st != COH_SUCCESS) return st;
  double peak = 0.0;
  for (int c = 0; c < 3; c++)
    for (size_t q = 0; q < (size_t)nx * ny; q++)
      peak = fmax(peak, planar[c * stride + q]);
  for (size_t q = 0; q < (size_t)nx * ny; q++)
    for (int c = 0; c < 3; c++) {
      const double v = fmax(0.0, planar[c * stride + q]);
      img.pixels[q * 3 + c] = (float)(raw || peak <= 0.0 ? v : v / peak);
    }
  st = raw ? coh_exr_write(path, &img, COH_EXR_FLOAT) : coh_image_write(path, &img, 0);
  coh_image_free(&img);
  return st;
}

int cli_diffusion_demo(coh_ctx *ctx, const char *out_dir) {
  const coh_grid g = {96, 96, 21, 0.1, 0.1, 0.1}; /* 9.5 x 9.5 x 2 mm */
  const size_t n = coh_grid_nodes(&g), m = (size_t)g.nx * g.ny;
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  int st = COH_SUCCESS;
  coh_diffusion_plan *plan = NULL;
  coh_diffusion_report rep[3];
  float *kappa = malloc(3 * n * sizeof *kappa), *mu = malloc(3 * n * sizeof *mu),
        *b = calloc(3 * n, sizeof *b), *phi = calloc(3 * n, sizeof *phi),
        *light = calloc(m, sizeof *light), *rad = calloc(3 * m, sizeof *rad),
        *slice = calloc(3 * m, sizeof *slice);
  char path[4096];
  if (!kappa || !mu || !b || !phi || !light || !rad || !slice) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo: out of host memory");
    goto done;
  }
  printf("\n== diffusion: a marble-like slab %dx%dx%d (%.1f x %.1f x %.1f mm), RGB, spot light of "
         "radius 1.5 mm on the front\n",
         g.nx, g.ny, g.nz, (g.nx - 1) * g.hx, (g.ny - 1) * g.hy, (g.nz - 1) * g.hz);
  marble(&g, kappa, mu);
  if ((st = coh_diffusion_light_spot(&g, 4.0, 5.0, 1.5, light)) != COH_SUCCESS) goto done;
  /* The light enters as the collided beam below the face (the default injection, the closest to a
   * Monte Carlo reference: docs/diffusion-solver.md, "Light injection"), so the face itself is
   * unlit. */
  const coh_diffusion_injection inject = COH_DIFFUSION_INJECT_EXPONENTIAL;
  for (int c = 0; c < 3 && st == COH_SUCCESS; c++)
    st = coh_diffusion_rhs_inject(ctx, &g, C, COH_DIFFUSION_FRONT, inject, kappa + c * n,
                                  mu + c * n, light, b + c * n);
  if (st == COH_SUCCESS) st = coh_diffusion_plan_create(ctx, &g, C, 3, kappa, mu, &plan);
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  if (st == COH_SUCCESS) st = coh_diffusion_plan_solve(plan, 1, b, phi, &o, rep);
  coh_diffusion_plan_info info;
  if (st == COH_SUCCESS) st = coh_diffusion_plan_get_info(plan, &info);
  for (int c = 0; c < 3 && st == COH_SUCCESS; c++)
    st = coh_diffusion_face_outputs(ctx, &g, C, 1.0, COH_DIFFUSION_FRONT, phi + c * n, NULL,
                                    rad + c * m, NULL);
  if (st != COH_SUCCESS) goto done;
  const size_t clamped = coh_diffusion_clamp_negative(rad, 3 * m);
  printf("  plan: %d levels, build %.2f s, setup %.3f s, %.1f device bytes per unknown\n",
         info.levels, info.build_seconds, info.setup_seconds, info.bytes_per_unknown);
  printf("  convergence (PCG, V(%d,%d) preconditioner), ||b - A phi||/||b|| per iteration:\n",
         rep[0].pre_smooth, rep[0].post_smooth);
  printf("    iter %12s %12s %12s\n", "red", "green", "blue");
  for (int k = 0; k < rep[0].history || k < rep[1].history || k < rep[2].history; k++) {
    printf("    %4d", k);
    for (int c = 0; c < 3; c++)
      if (k < rep[c].history)
        printf(" %12.3e", rep[c].residuals[k]);
      else
        printf(" %12s", "");
    printf("\n");
  }
  for (int c = 0; c < 3; c++)
    printf("  %s: %d iterations, factor %.3f, %.3f s\n",
           c == 0   ? "red"
           : c == 1 ? "green"
                    : "blue",
           rep[c].cycles, rep[c].convergence_factor, rep[c].seconds);

  /* Outputs: the front-face radiance (PNG scaled by its max, EXR raw), phi at three depths. */
  snprintf(path, sizeof path, "%s/diffusion_radiance.png", out_dir);
  if ((st = write_rgb(path, rad, m, g.nx, g.ny, 0)) != COH_SUCCESS) goto done;
  printf("  %s: front-face radiance L_d (eq. 8.9, F_t = 1, light injected %s), scaled by its "
         "maximum; %zu negative values clamped\n",
         path, coh_diffusion_injection_name(inject), clamped);
  snprintf(path, sizeof path, "%s/diffusion_radiance.exr", out_dir);
  if ((st = write_rgb(path, rad, m, g.nx, g.ny, 1)) != COH_SUCCESS) goto done;
  printf("  %s: the same, raw values (1/(mm^2 sr) per unit L_i)\n", path);
  const int depths[3] = {0, g.nz / 2, g.nz - 1};
  for (int d = 0; d < 3; d++) {
    for (int c = 0; c < 3; c++)
      memcpy(slice + c * m, phi + c * n + (size_t)depths[d] * m, m * sizeof *slice);
    snprintf(path, sizeof path, "%s/diffusion_phi_z%02d.png", out_dir, depths[d]);
    if ((st = write_rgb(path, slice, m, g.nx, g.ny, 0)) != COH_SUCCESS) goto done;
    printf("  %s: fluence phi at depth %.1f mm, scaled by its maximum\n", path, depths[d] * g.hz);
  }
done:
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(light);
  free(rad);
  free(slice);
  return st;
}
