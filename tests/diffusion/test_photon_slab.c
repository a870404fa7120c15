/* The diffusion solver's radial exitance under a normal pencil beam against an independent
 * reference: a small seeded Monte Carlo photon tracer of the same homogeneous slab (isotropic
 * scattering, so sigma_s' = sigma_s; index-matched boundary, so C = 1 and an escaping photon is
 * gone). Each light injection of coh_diffusion_rhs_inject is compared in annuli near the beam
 * (r < 1 transport mean free path) and far from it (up to 6 of them, 3 diffusion lengths); the
 * default must be the one closest to the tracer in both, and within the tolerance below. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "coh/context.h"
#include "coh/diffusion.h"

#define SIGMA_S 1.0 /* 1/mm */
#define SIGMA_A 0.1
#define SLAB 6.0 /* mm: thickness, and half the width of the grid */
#define H 0.125  /* mm */
#define PHOTONS 1000000
#define BINS 6
/* annulus edges in transport mean free paths (1/sigma_t' = 0.909 mm) */
static const double edges_mfp[BINS + 1] = {0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 6.0};

static uint64_t rng_state;
static double uniform01(void) { /* splitmix64: seeded, deterministic */
  uint64_t z = (rng_state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return ((double)(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Exitance density per unit incident flux (1/mm^2) in each annulus, and the total reflectance.
 * Weights carry the survival (implicit capture, albedo per interaction) with Russian roulette. */
static void trace(double *density, double *total) {
  const double sigma_t = SIGMA_S + SIGMA_A, albedo = SIGMA_S / sigma_t, mfp = 1.0 / sigma_t;
  double flux[BINS] = {0};
  *total = 0.0;
  rng_state = 20261223u;
  for (long p = 0; p < PHOTONS; p++) {
    double x = 0, y = 0, z = 0, ux = 0, uy = 0, uz = 1, w = 1;
    for (;;) {
      const double s = -log(uniform01()) / sigma_t;
      const double nz = z + s * uz;
      if (nz < 0.0) { /* escapes through the lit face: where it crosses z = 0 */
        const double t = -z / uz, r = hypot(x + t * ux, y + t * uy);
        *total += w;
        for (int b = 0; b < BINS; b++)
          if (r >= edges_mfp[b] * mfp && r < edges_mfp[b + 1] * mfp) flux[b] += w;
        break;
      }
      if (nz > SLAB) break; /* out of the back face */
      x += s * ux;
      y += s * uy;
      z = nz;
      w *= albedo;
      if (w < 1e-3) {
        if (uniform01() > 0.1) break;
        w *= 10.0;
      }
      uz = 2.0 * uniform01() - 1.0; /* isotropic */
      const double phi = 2.0 * M_PI * uniform01(), st = sqrt(fmax(0.0, 1.0 - uz * uz));
      ux = st * cos(phi);
      uy = st * sin(phi);
    }
  }
  for (int b = 0; b < BINS; b++) {
    const double r0 = edges_mfp[b] * mfp, r1 = edges_mfp[b + 1] * mfp;
    density[b] = flux[b] / PHOTONS / (M_PI * (r1 * r1 - r0 * r0));
  }
  *total /= PHOTONS;
}

/* The slab on the grid: 2 SLAB x 2 SLAB x SLAB mm, the beam at the centre of the front face. */
typedef struct slab_problem {
  coh_grid g;
  float *kappa, *mu, *light;
  int ci, cj;
  coh_diffusion_plan *plan;
} slab_problem;

static int slab_open(coh_ctx *ctx, slab_problem *s) {
  const int n_side = (int)lround(2 * SLAB / H) + 1, nz = (int)lround(SLAB / H) + 1;
  const coh_grid g = {n_side, n_side, nz, H, H, H};
  s->g = g;
  const size_t n = coh_grid_nodes(&g), m = (size_t)g.nx * g.ny;
  s->kappa = malloc(n * sizeof *s->kappa);
  s->mu = malloc(n * sizeof *s->mu);
  s->light = calloc(m, sizeof *s->light);
  s->plan = NULL;
  if (!s->kappa || !s->mu || !s->light) return 0;
  for (size_t p = 0; p < n; p++) {
    s->kappa[p] = (float)(1.0 / (3.0 * (SIGMA_A + SIGMA_S)));
    s->mu[p] = (float)SIGMA_A;
  }
  CHECK_OK(coh_diffusion_light_point(&s->g, SLAB, SLAB, s->light, &s->ci, &s->cj));
  CHECK_OK(coh_diffusion_plan_create(ctx, &s->g, 1.0, 1, s->kappa, s->mu, &s->plan));
  return s->plan != NULL;
}

static void slab_close(slab_problem *s) {
  coh_diffusion_plan_destroy(&s->plan);
  free(s->kappa);
  free(s->mu);
  free(s->light);
}

/* The engine's exitance J per unit incident flux, averaged over the face nodes in each annulus,
 * and its integral over the face; the radiance at the beam's node and the largest next to it. */
static void engine(coh_ctx *ctx, const slab_problem *s, coh_diffusion_injection injection,
                   double *density, double *total, double *centre_radiance, double *ring_radiance) {
  const coh_grid g = s->g;
  const size_t n = coh_grid_nodes(&g), m = (size_t)g.nx * g.ny;
  const double C = 1.0; /* index matched: F_dr = 0 */
  float *b = calloc(n, sizeof *b), *phi = calloc(n, sizeof *phi);
  float *rad = calloc(m, sizeof *rad), *ex = calloc(m, sizeof *ex);
  const float *light = s->light;
  const int ci = s->ci, cj = s->cj;
  for (int b2 = 0; b2 < BINS; b2++)
    density[b2] = NAN;
  *total = NAN;
  if (!b || !phi || !rad || !ex) goto done;
  CHECK_OK(coh_diffusion_rhs_inject(ctx, &g, C, COH_DIFFUSION_FRONT, injection, s->kappa, s->mu,
                                    light, b));
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  coh_diffusion_report rep;
  CHECK_OK(coh_diffusion_plan_solve(s->plan, 1, b, phi, &o, &rep));
  CHECK_OK(coh_diffusion_face_outputs(ctx, &g, C, 1.0, COH_DIFFUSION_FRONT, phi,
                                      injection == COH_DIFFUSION_INJECT_BOUNDARY ? light : NULL,
                                      rad, ex));
  const double mfp = 1.0 / (SIGMA_A + SIGMA_S);
  double sum[BINS] = {0}, cnt[BINS] = {0}, ring = -INFINITY;
  *total = 0.0;
  for (int j = 0; j < g.ny; j++)
    for (int i = 0; i < g.nx; i++) {
      const size_t q = (size_t)i + (size_t)g.nx * j;
      const double r = hypot((i - ci) * H, (j - cj) * H);
      const double area =
          H * H * (i == 0 || i == g.nx - 1 ? 0.5 : 1) * (j == 0 || j == g.ny - 1 ? 0.5 : 1);
      *total += ex[q] * area;
      for (int b2 = 0; b2 < BINS; b2++)
        if (r >= edges_mfp[b2] * mfp && r < edges_mfp[b2 + 1] * mfp) {
          sum[b2] += ex[q];
          cnt[b2] += 1;
        }
      if (r > 0 && r <= 1.5 * H) ring = fmax(ring, rad[q]);
    }
  for (int b2 = 0; b2 < BINS; b2++)
    density[b2] = cnt[b2] > 0 ? sum[b2] / cnt[b2] : NAN;
  *centre_radiance = rad[(size_t)ci + (size_t)g.nx * cj];
  *ring_radiance = ring;
done:
  free(b);
  free(phi);
  free(rad);
  free(ex);
}

int main(void) {
  coh_ctx *ctx = NULL;
  CHECK_OK(coh_ctx_create(&ctx, "cpu-ref"));
  slab_problem slab;
  if (!ctx || !slab_open(ctx, &slab)) {
    slab_close(&slab);
    coh_ctx_destroy(&ctx);
    return check_finish("diffusion_photon_slab");
  }
  double mc[BINS], mc_total;
  trace(mc, &mc_total);
  printf("Monte Carlo, %d photons: total reflectance %.4f; exitance density per annulus (mfp):\n",
         PHOTONS, mc_total);
  for (int b = 0; b < BINS; b++)
    printf("  [%.2f, %.2f)  %.5g\n", edges_mfp[b], edges_mfp[b + 1], mc[b]);
  const coh_diffusion_injection modes[3] = {
      COH_DIFFUSION_INJECT_EXPONENTIAL, COH_DIFFUSION_INJECT_BURIED, COH_DIFFUSION_INJECT_BOUNDARY};
  double near_err[3], far_err[3];
  for (int k = 0; k < 3; k++) {
    double d[BINS], total = NAN, centre = NAN, ring = NAN;
    engine(ctx, &slab, modes[k], d, &total, &centre, &ring);
    near_err[k] = far_err[k] = 0.0;
    printf("%s: total %.4f (MC %.4f); centre radiance %.4g, first ring %.4g; ratio to MC:",
           coh_diffusion_injection_name(modes[k]), total, mc_total, centre, ring);
    for (int b = 0; b < BINS; b++) {
      const double e = fabs(log(d[b] / mc[b])); /* NaN (a negative density) counts as worst */
      printf(" %.3f", d[b] / mc[b]);
      if (edges_mfp[b + 1] <= 1.0)
        near_err[k] = isnan(e) || e > near_err[k] ? (isnan(e) ? INFINITY : e) : near_err[k];
      else
        far_err[k] = isnan(e) || e > far_err[k] ? (isnan(e) ? INFINITY : e) : far_err[k];
    }
    printf("; worst |log ratio| near %.3f, far %.3f\n", near_err[k], far_err[k]);
    if (k == 0) {
      CHECK(centre >= 0.0 && centre >= ring,
            "default injection: radiance non-negative and brightest at the beam (%g, ring %g)",
            centre, ring);
      /* Tolerances. Near the beam (r < 1 mfp) diffusion misses the light scattered only a few
       * times (it is not diffuse yet): measured 0.56x MC in the inner quarter mfp, so a factor of
       * 2 (|log| <= 0.7). Far (1-6 mfp) what is left is the diffusion boundary condition's own
       * error for a matched boundary (C = 1), 3-25% measured, and MC noise (about 1% in the
       * outer annulus): 35% (|log| <= 0.3). The total reflectance: measured 1.5% off, 5%. */
      CHECK(near_err[0] <= 0.7, "default injection near the beam: |log ratio| %.3f", near_err[0]);
      CHECK(far_err[0] <= 0.3, "default injection far from the beam: |log ratio| %.3f", far_err[0]);
      CHECK(fabs(total / mc_total - 1.0) <= 0.05, "default injection: total %.4f against MC %.4f",
            total, mc_total);
    }
  }
  for (int k = 1; k < 3; k++) {
    CHECK(near_err[0] <= near_err[k], "default (%s) closer to MC near the beam than %s",
          coh_diffusion_injection_name(modes[0]), coh_diffusion_injection_name(modes[k]));
    CHECK(far_err[0] <= far_err[k], "default (%s) closer to MC far from the beam than %s",
          coh_diffusion_injection_name(modes[0]), coh_diffusion_injection_name(modes[k]));
  }
  slab_close(&slab);
  coh_ctx_destroy(&ctx);
  return check_finish("diffusion_photon_slab");
}
