/* Kernel estimation (eq. 5.7-5.9) against closed forms, the synthetic dipole against the total
 * diffuse reflectance of Jensen et al. 2001, and properties that need no reference. No device. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/diffusion.h"
#include "coh/nystrom.h"

/* A block-diagonal non-negative matrix: block b is p_b x q_b with every entry a_b, rows and
 * columns then permuted. Its singular values are a_b sqrt(p_b q_b) (and zeros), exactly. */
#define BLOCKS 3
static const int bp[BLOCKS] = {5, 3, 4}, bq[BLOCKS] = {2, 6, 3};
static const double ba[BLOCKS] = {1.0, 0.3, 0.05};
#define BR 12 /* sum of bp */
#define BC 11 /* sum of bq */

static void block_matrix(float *a) {
  static const int rperm[BR] = {7, 2, 11, 0, 5, 9, 3, 10, 1, 6, 8, 4};
  static const int cperm[BC] = {4, 9, 0, 6, 2, 10, 7, 1, 5, 3, 8};
  memset(a, 0, sizeof(float) * BR * BC);
  int r0 = 0, c0 = 0;
  for (int b = 0; b < BLOCKS; b++) {
    for (int i = 0; i < bp[b]; i++)
      for (int j = 0; j < bq[b]; j++)
        a[rperm[r0 + i] * BC + cperm[c0 + j]] = (float)ba[b];
    r0 += bp[b];
    c0 += bq[b];
  }
}

static double closed_rank_factor(double gamma) {
  double sum = 0.0, top = 0.0;
  for (int b = 0; b < BLOCKS; b++) {
    double s = pow((double)(float)ba[b], gamma) * sqrt((double)bp[b] * bq[b]);
    sum += s;
    if (s > top) top = s;
  }
  return sum / top;
}

/* e_s by the documented rule, value by value: x = a / max a, the bin centre of x among `bins`
 * equal bins, floored, then 1/f'(x) = x^(1-gamma) / gamma averaged over all entries. */
static double closed_slope_factor(double gamma, int bins, double floor_x) {
  double sum = 0.0;
  int count = 0, zeros = BR * BC;
  for (int b = 0; b < BLOCKS; b++) {
    double x = (double)(float)ba[b] / (double)(float)ba[0]; /* as stored */
    int bin = (int)(x * bins);
    if (bin >= bins) bin = bins - 1;
    double centre = fmax((bin + 0.5) / bins, floor_x);
    sum += bp[b] * bq[b] * pow(centre, 1.0 - gamma) / gamma;
    count += bp[b] * bq[b];
    zeros -= bp[b] * bq[b];
  }
  sum += zeros * pow(fmax(0.5 / bins, floor_x), 1.0 - gamma) / gamma;
  count += zeros;
  return sum / count;
}

static void test_closed_forms(void) {
  float a[BR * BC];
  block_matrix(a);
  double sigma[BC];
  CHECK_OK(coh_nystrom_singular_values(a, BR, BC, BC, sigma));
  for (int b = 0; b < BLOCKS; b++)
    CHECK(fabs(sigma[b] - ba[b] * sqrt((double)bp[b] * bq[b])) < 1e-6, "sigma_%d = %g", b,
          sigma[b]);
  CHECK(sigma[BLOCKS] < 1e-6, "sigma beyond the rank: %g", sigma[BLOCKS]);

  coh_nystrom_estimate_options o;
  coh_nystrom_estimate_defaults(&o);
  const double gammas[] = {0.01, 0.25, 1.0, 2.0, 7.5};
  for (size_t g = 0; g < sizeof gammas / sizeof gammas[0]; g++) {
    double er = 0, es = 0;
    CHECK_OK(coh_nystrom_objective(a, BR, BC, 1, 0, gammas[g], &o, &er, &es));
    double er_want = closed_rank_factor(gammas[g]);
    double es_want = closed_slope_factor(gammas[g], o.bins, o.x_floor);
    CHECK(fabs(er - er_want) < 1e-6 * er_want, "e_r(%g) = %.9g, closed form %.9g", gammas[g], er,
          er_want);
    CHECK(fabs(es - es_want) < 1e-9 * es_want, "e_s(%g) = %.12g, closed form %.12g", gammas[g], es,
          es_want);
    /* e_r lies in [1, rank]. */
    CHECK(er >= 1.0 - 1e-12 && er <= BLOCKS + 1e-9, "e_r(%g) = %g outside [1, 3]", gammas[g], er);
  }
  /* e_s = 1 at gamma = 1 for any data: 1/f' = 1. */
  double er, es;
  CHECK_OK(coh_nystrom_objective(a, BR, BC, 1, 0, 1.0, NULL, &er, &es));
  CHECK(fabs(es - 1.0) < 1e-12, "e_s(1) = %.15g", es);

  /* The minimiser of the closed-form g over a fine log grid; golden section must land on it. */
  double best_u = 0.0, best_g = INFINITY;
  for (int i = 0; i <= 60000; i++) {
    double u = log(1e-3) + (log(1e3) - log(1e-3)) * i / 60000.0;
    double g = closed_rank_factor(exp(u)) * closed_slope_factor(exp(u), o.bins, o.x_floor);
    if (g < best_g) {
      best_g = g;
      best_u = u;
    }
  }
  coh_nystrom_kernel_fit fit;
  CHECK_OK(coh_nystrom_estimate_kernel(a, BR, BC, 1, 0, &o, &fit));
  printf(
      "  block matrix: golden section gamma %.5f (g %.6f, %d SVDs), grid minimum %.5f (g %.6f)\n",
      fit.gamma, fit.objective, fit.evaluations, exp(best_u), best_g);
  CHECK(fabs(log(fit.gamma) - best_u) < 2e-3, "gamma %g, the closed form's minimum is at %g",
        fit.gamma, exp(best_u));
  CHECK(fit.objective <= best_g * (1.0 + 1e-6), "g %g above the grid minimum %g", fit.objective,
        best_g);
  CHECK(fit.evaluations < 60, "%d evaluations", fit.evaluations);

  /* Rank at 95% energy, by hand: sigma^2 = {10, 1.62, 0.03} -> 10/11.65 = 0.858 < 0.95 <= 0.997. */
  CHECK(fit.rank95 >= 1 && fit.rank95 <= BLOCKS, "rank95 %d", fit.rank95);
  const double sv[4] = {3.0, 1.0, 0.5, 0.1};
  CHECK(coh_nystrom_rank_at_energy(sv, 4, 0.95) == 2, "9+1 = 10 of 10.26 -> rank 2");
  CHECK(coh_nystrom_rank_at_energy(sv, 4, 0.99) == 3, "rank at 99%%");
  CHECK(coh_nystrom_rank_at_energy(sv, 4, 0.5) == 1, "rank at 50%%");
}

/* An exactly rank-k non-negative matrix: e_r <= k at gamma = 1; its p-th power has a larger
 * rank factor, and the estimate comes back between 1/p and 1 (the property). */
static void test_low_rank_behaviour(void) {
  coh_nystrom_synthetic *g = NULL;
  const int r = 60, c = 50;
  float *a = malloc(sizeof(float) * r * c);
  int rows[60], cols[50];
  for (int i = 0; i < r; i++)
    rows[i] = 7 * i + 3;
  for (int j = 0; j < c; j++)
    cols[j] = 5 * j + 1;
  const double ps[] = {1.0, 2.0, 4.0};
  double er_prev = 0.0;
  for (int t = 0; t < 3; t++) {
    char spec[128];
    snprintf(spec, sizeof spec, "lowrank:m=500,n=400,k=4,p=%g,seed=9", ps[t]);
    CHECK_OK(coh_nystrom_synthetic_create(spec, &g));
    if (!g) break;
    float *block = malloc(sizeof(float) * 500 * 400);
    CHECK_OK(coh_nystrom_synthetic_block(g, 0, 500, 0, 400, block));
    for (int i = 0; i < r; i++)
      for (int j = 0; j < c; j++)
        a[i * c + j] = block[rows[i] * 400 + cols[j]];
    free(block);
    double er, es;
    CHECK_OK(coh_nystrom_objective(a, r, c, 1, 0, 1.0, NULL, &er, &es));
    if (t == 0) CHECK(er <= 4.0 + 1e-6 && er >= 1.0, "rank-4 block: e_r = %g", er);
    if (t > 0)
      CHECK(er > er_prev, "p = %g: e_r(1) = %g not above p = %g's %g", ps[t], er, ps[t - 1],
            er_prev);
    er_prev = er;
    /* At gamma = 1/p the mapped block is rank 4 again. */
    double er_p;
    CHECK_OK(coh_nystrom_objective(a, r, c, 1, 0, 1.0 / ps[t], NULL, &er_p, &es));
    CHECK(er_p <= 4.0 + 1e-4, "p = %g: e_r(1/p) = %g > 4", ps[t], er_p);
    if (t > 0) {
      coh_nystrom_kernel_fit fit;
      CHECK_OK(coh_nystrom_estimate_kernel(a, r, c, 1, 0, NULL, &fit));
      printf("  (U V^T)^%g, k = 4: estimated gamma %.4f (e_r %.4f, e_s %.4f)\n", ps[t], fit.gamma,
             fit.rank_factor, fit.slope_factor);
      /* The search beats the two natural candidates, gamma = 1/p (exact rank) and 1 (plain).
       * Whether gamma lands in [1/p, 1] depends on the data: here (k = 4, noise free) it does for
       * p = 4 and not for p = 2 (0.46); test_reconstruct checks it where the sweep runs. */
      double g_inv = er_p * es, er1, es1;
      CHECK_OK(coh_nystrom_objective(a, r, c, 1, 0, 1.0, NULL, &er1, &es1));
      CHECK(fit.objective <= g_inv && fit.objective <= er1 * es1, "g %g above g(1/p) %g or g(1) %g",
            fit.objective, g_inv, er1 * es1);
      CHECK(fit.gamma > 0.1 && fit.gamma < 1.0, "gamma %g", fit.gamma);
    }
    coh_nystrom_synthetic_destroy(&g);
  }
  free(a);
}

static void test_channels_and_bad_input(void) {
  /* Channel 1 of an interleaved RGB block is the block of that channel alone. */
  float rgb[BR * BC * 3], one[BR * BC];
  block_matrix(one);
  for (int e = 0; e < BR * BC; e++) {
    rgb[3 * e] = 1.0f;
    rgb[3 * e + 1] = one[e];
    rgb[3 * e + 2] = (float)(e % 7);
  }
  coh_nystrom_kernel_fit f1, f3;
  CHECK_OK(coh_nystrom_estimate_kernel(one, BR, BC, 1, 0, NULL, &f1));
  CHECK_OK(coh_nystrom_estimate_kernel(rgb, BR, BC, 3, 1, NULL, &f3));
  CHECK(f1.gamma == f3.gamma && f1.objective == f3.objective, "channel 1: %g vs %g", f3.gamma,
        f1.gamma);

  double er, es;
  float z[6] = {0, 0, 0, 0, 0, 0};
  CHECK_FAILS_WITH(coh_nystrom_objective(z, 2, 3, 1, 0, 1.0, NULL, &er, &es), COH_ERROR_BAD_INPUT);
  float nanb[4] = {1, NAN, 0.5f, 0.2f};
  CHECK_FAILS_WITH(coh_nystrom_objective(nanb, 2, 2, 1, 0, 1.0, NULL, &er, &es),
                   COH_ERROR_BAD_INPUT);
  /* Negative entries count as 0 (clamped), they are not refused here. */
  float neg[4] = {1, -0.5f, 0.5f, 0.2f}, clamped[4] = {1, 0, 0.5f, 0.2f};
  double er2, es2;
  CHECK_OK(coh_nystrom_objective(neg, 2, 2, 1, 0, 0.3, NULL, &er, &es));
  CHECK_OK(coh_nystrom_objective(clamped, 2, 2, 1, 0, 0.3, NULL, &er2, &es2));
  CHECK(er == er2 && es == es2, "negative entries are not treated as 0");
  coh_nystrom_estimate_options bad;
  coh_nystrom_estimate_defaults(&bad);
  bad.bins = -3;
  CHECK_FAILS_WITH(coh_nystrom_objective(one, BR, BC, 1, 0, 1.0, &bad, &er, &es),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_nystrom_estimate_defaults(&bad);
  bad.gamma_min = 5.0;
  bad.gamma_max = 1.0;
  coh_nystrom_kernel_fit fit;
  CHECK_FAILS_WITH(coh_nystrom_estimate_kernel(one, BR, BC, 1, 0, &bad, &fit),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_nystrom_estimate_kernel(one, BR, BC, 3, 3, NULL, &fit),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_nystrom_objective(one, BR, BC, 1, 0, -1.0, NULL, &er, &es),
                   COH_ERROR_INVALID_ARGUMENT);
}

/* The dipole's integral over the plane is the total diffuse reflectance (Jensen et al. 2001,
 * eq. 5 there): R = a'/2 (1 + exp(-4/3 A sqrt(3 (1 - a')))) exp(-sqrt(3 (1 - a'))). The centre
 * row of a fine symmetric grid, times the cell area, integrates it (midpoint rule). */
static void test_dipole_total_reflectance(void) {
  const double sa = 0.5, ss = 1.0, h = 0.025;
  char spec[192];
  snprintf(spec, sizeof spec,
           "dipole:pixels=401x401,lights=401x401,spacing=%g,sigma_a=%g,sigma_s=%g,texture=0", h, sa,
           ss);
  coh_nystrom_synthetic *g = NULL;
  CHECK_OK(coh_nystrom_synthetic_create(spec, &g));
  if (!g) return;
  const coh_nystrom_synthetic_info *in = coh_nystrom_synthetic_get_info(g);
  CHECK(in->symmetric && in->m == 401 * 401 && in->channels == 1, "grid info");
  const int centre = 200 * 401 + 200;
  float *row = malloc(sizeof(float) * (size_t)in->n);
  CHECK_OK(coh_nystrom_synthetic_rows(g, &centre, 1, row));
  double sum = 0.0;
  for (int j = 0; j < in->n; j++)
    sum += row[j] * h * h;
  const double alpha = ss / (sa + ss),
               fdr = coh_fresnel_diffuse_reflectance(1.3, COH_FDR_GROENHUIS);
  const double A = (1 + fdr) / (1 - fdr), s3 = sqrt(3.0 * (1.0 - alpha));
  const double total = 0.5 * alpha * (1.0 + exp(-4.0 / 3.0 * A * s3)) * exp(-s3);
  printf("  dipole: integral over a 10x10 mm square %.5f, total diffuse reflectance %.5f\n", sum,
         total);
  CHECK(fabs(sum - total) < 0.01 * total, "integral %g vs %g", sum, total);
  /* Reciprocity and decay with distance along the row. */
  int col = 200 * 401 + 230;
  float tij, tji;
  CHECK_OK(coh_nystrom_synthetic_block(g, centre, 1, col, 1, &tij));
  CHECK_OK(coh_nystrom_synthetic_block(g, col, 1, centre, 1, &tji));
  CHECK(tij == tji, "T[c, j] = %g, T[j, c] = %g", tij, tji);
  for (int j = 201; j < 400; j++)
    CHECK(row[200 * 401 + j] < row[200 * 401 + j - 1], "R_d does not decay at %d", j);
  free(row);
  coh_nystrom_synthetic_destroy(&g);

  const char *bad[] = {"dipole:pixels=0x4",  "dipole:sigma_a=-1", "tent:m=3",
                       "lowrank:p=0",        "dipole:bogus=1",    "lowrank:m=4,n=5,sym=1",
                       "dipole:texture=1.5", "dipole:sigma_a=1/2"};
  for (size_t b = 0; b < sizeof bad / sizeof bad[0]; b++)
    CHECK_FAILS_WITH(coh_nystrom_synthetic_create(bad[b], &g), COH_ERROR_INVALID_ARGUMENT);
  CHECK(g == NULL, "a failed create leaves a generator");
}

int main(void) {
  test_closed_forms();
  test_low_rank_behaviour();
  test_channels_and_bad_input();
  test_dipole_total_reflectance();
  return check_finish("nystrom_estimate");
}
