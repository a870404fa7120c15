/* Sampling patterns (coh_nystrom_pick_samples): each pattern's definition checked by brute force
 * (distinct indices in range, rows at the nearest free pixel, every spread light the farthest grid
 * point from those before it), the seed's role, bad arguments, and the reason the patterns exist:
 * on local transport at 1/20 of the diffusion length, spread samples reconstruct with a fraction
 * of random samples' error (cpu-ref; no device needed). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/context.h"
#include "coh/nystrom.h"

static int distinct_in_range(const int *v, int k, int limit) {
  for (int a = 0; a < k; a++) {
    if (v[a] < 0 || v[a] >= limit) return 0;
    for (int b = 0; b < a; b++)
      if (v[a] == v[b]) return 0;
  }
  return 1;
}

/* Position of grid point q in units of the grid's extent. */
static void pos(int q, int w, int h, double *x, double *y) {
  *x = w > 1 ? (double)(q % w) / (w - 1) : 0.5;
  *y = h > 1 ? (double)(q / w) / (h - 1) : 0.5;
}

static double dist2(int a, int aw, int ah, int b, int bw, int bh) {
  double ax, ay, bx, by;
  pos(a, aw, ah, &ax, &ay);
  pos(b, bw, bh, &bx, &by);
  return (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
}

static double min_pair_distance(const int *v, int k, int w, int h) {
  double best = INFINITY;
  for (int a = 0; a < k; a++)
    for (int b = 0; b < a; b++)
      best = fmin(best, dist2(v[a], w, h, v[b], w, h));
  return sqrt(best);
}

static void test_definitions(void) {
  enum { PW = 40, PH = 30, LW = 17, LH = 13, C = 45, R = 60 };
  int ci[C], ri[R], ci2[C], ri2[R];
  /* random: distinct, in range, fixed by the seed, different for another seed */
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 5, C, ci, R, ri));
  CHECK(distinct_in_range(ci, C, LW * LH) && distinct_in_range(ri, R, PW * PH),
        "random: indices distinct and in range");
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 5, C, ci2, R, ri2));
  CHECK(!memcmp(ci, ci2, sizeof ci) && !memcmp(ri, ri2, sizeof ri), "random: the seed fixes it");
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 6, C, ci2, R, ri2));
  CHECK(memcmp(ci, ci2, sizeof ci) != 0, "random: another seed, other columns");

  /* colocated: the first C rows are, in order, the free pixel nearest each light (brute force);
   * the rest distinct and random */
  CHECK_OK(
      coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 5, C, ci2, 0, NULL));
  CHECK_OK(
      coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_COLOCATED, 5, C, ci, R, ri));
  CHECK(!memcmp(ci, ci2, sizeof ci), "colocated: the columns of the random pattern, same seed");
  CHECK(distinct_in_range(ri, R, PW * PH), "colocated: rows distinct and in range");
  int nearest_ok = 1;
  for (int s = 0; s < C; s++) {
    double best = INFINITY;
    for (int q = 0; q < PW * PH; q++) {
      int taken = 0;
      for (int t = 0; t < s; t++)
        taken |= ri[t] == q;
      if (!taken) best = fmin(best, dist2(q, PW, PH, ci[s], LW, LH));
    }
    if (dist2(ri[s], PW, PH, ci[s], LW, LH) > best * (1 + 1e-12) + 1e-15) nearest_ok = 0;
  }
  CHECK(nearest_ok, "colocated: row s is the free pixel nearest light s");
  /* equal grids: the rows are the columns (reciprocal sampling's indices) */
  int ce[C], re[C];
  CHECK_OK(
      coh_nystrom_pick_samples(LW, LH, LW, LH, COH_NYSTROM_PATTERN_COLOCATED, 9, C, ce, C, re));
  CHECK(!memcmp(ce, re, sizeof ce), "colocated on equal grids: I = J");

  /* spread: every light is a farthest grid point from the lights before it */
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_SPREAD, 5, C, ci, R, ri));
  CHECK(distinct_in_range(ci, C, LW * LH) && distinct_in_range(ri, R, PW * PH),
        "spread: indices distinct and in range");
  int farthest_ok = 1;
  for (int s = 1; s < C; s++) {
    double got = INFINITY, best = 0.0;
    for (int t = 0; t < s; t++)
      got = fmin(got, dist2(ci[s], LW, LH, ci[t], LW, LH));
    for (int q = 0; q < LW * LH; q++) {
      double d = INFINITY;
      for (int t = 0; t < s; t++)
        d = fmin(d, dist2(q, LW, LH, ci[t], LW, LH));
      best = fmax(best, d);
    }
    if (got < best * (1 - 1e-12)) farthest_ok = 0;
  }
  CHECK(farthest_ok, "spread: each light is a farthest point from the earlier ones");
  CHECK_OK(
      coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 5, C, ci2, 0, NULL));
  const double gap_spread = min_pair_distance(ci, C, LW, LH);
  const double gap_random = min_pair_distance(ci2, C, LW, LH);
  CHECK(gap_spread > 1.5 * gap_random, "spread: nearest pair %.3f vs random %.3f", gap_spread,
        gap_random);
  /* a 1 x 1 light grid and every light of a grid */
  int one = -1, all[LW * LH];
  CHECK_OK(coh_nystrom_pick_samples(3, 3, 1, 1, COH_NYSTROM_PATTERN_SPREAD, 1, 1, &one, 1, ri));
  CHECK(one == 0 && ri[0] == 4, "1x1 light grid: light 0, row the centre pixel (got %d, %d)", one,
        ri[0]);
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_SPREAD, 2, LW * LH, all, 0,
                                    NULL));
  CHECK(distinct_in_range(all, LW * LH, LW * LH), "spread over every light: a permutation");

  /* bad arguments */
  CHECK_FAILS_WITH(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_SPREAD, 1,
                                            LW * LH + 1, all, 0, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(
      coh_nystrom_pick_samples(2, 2, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 1, 3, ci, 5, ri),
      COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(
      coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_RANDOM, 1, 3, ci, 3, NULL),
      COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(
      coh_nystrom_pick_samples(PW, PH, 0, LH, COH_NYSTROM_PATTERN_RANDOM, 1, 3, ci, 0, NULL),
      COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(
      coh_nystrom_pick_samples(PW, PH, LW, LH, (coh_nystrom_pattern)7, 1, 3, ci, 0, NULL),
      COH_ERROR_INVALID_ARGUMENT);
}

/* Mean squared distance from every grid point to its nearest sample (the CVT energy). */
static double coverage_energy(const int *v, int k, int w, int h) {
  double sum = 0.0;
  for (int q = 0; q < w * h; q++) {
    double d = INFINITY;
    for (int t = 0; t < k; t++)
      d = fmin(d, dist2(q, w, h, v[t], w, h));
    sum += d;
  }
  return sum / (w * h);
}

/* cvt: distinct, fixed by the seed, colocated rows, in farthest-point order among themselves,
 * each light near the centroid of its Voronoi cell, and a lower coverage energy than spread. */
static void test_cvt(void) {
  enum { PW = 40, PH = 30, LW = 17, LH = 13, C = 45, R = 50 };
  int ci[C], ri[R], ci2[C], ri2[R];
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_CVT, 5, C, ci, R, ri));
  CHECK(distinct_in_range(ci, C, LW * LH) && distinct_in_range(ri, R, PW * PH),
        "cvt: indices distinct and in range");
  CHECK_OK(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_CVT, 5, C, ci2, R, ri2));
  CHECK(!memcmp(ci, ci2, sizeof ci) && !memcmp(ri, ri2, sizeof ri), "cvt: the seed fixes it");
  int nearest_ok = 1;
  for (int s = 0; s < C; s++) {
    double best = INFINITY;
    for (int q = 0; q < PW * PH; q++) {
      int taken = 0;
      for (int t = 0; t < s; t++)
        taken |= ri[t] == q;
      if (!taken) best = fmin(best, dist2(q, PW, PH, ci[s], LW, LH));
    }
    if (dist2(ri[s], PW, PH, ci[s], LW, LH) > best * (1 + 1e-12) + 1e-15) nearest_ok = 0;
  }
  CHECK(nearest_ok, "cvt: row s is the free pixel nearest light s");
  int order_ok = 1;
  for (int s = 1; s < C; s++) {
    double got = INFINITY, best = 0.0;
    for (int t = 0; t < s; t++)
      got = fmin(got, dist2(ci[s], LW, LH, ci[t], LW, LH));
    for (int u = s; u < C; u++) {
      double d = INFINITY;
      for (int t = 0; t < s; t++)
        d = fmin(d, dist2(ci[u], LW, LH, ci[t], LW, LH));
      best = fmax(best, d);
    }
    if (got < best * (1 - 1e-12)) order_ok = 0;
  }
  CHECK(order_ok, "cvt: each light is the farthest of the later ones from the earlier ones");
  /* Lloyd's fixed point, up to the snap to the grid: the centroid of each light's cell (grid
   * points nearest to it) lies within one grid spacing of it along each axis. */
  double off = 0.0;
  for (int s = 0; s < C; s++) {
    double sx = 0, sy = 0, x0, y0;
    int cnt = 0;
    for (int q = 0; q < LW * LH; q++) {
      int near = 0;
      for (int t = 1; t < C; t++)
        if (dist2(q, LW, LH, ci[t], LW, LH) < dist2(q, LW, LH, ci[near], LW, LH)) near = t;
      if (near != s) continue;
      double x, y;
      pos(q, LW, LH, &x, &y);
      sx += x;
      sy += y;
      cnt++;
    }
    pos(ci[s], LW, LH, &x0, &y0);
    if (cnt) off = fmax(off, fmax(fabs(sx / cnt - x0) * (LW - 1), fabs(sy / cnt - y0) * (LH - 1)));
  }
  printf("cvt: largest centroid offset %.3f grid spacings\n", off);
  CHECK(off <= 1.0, "cvt: every light within a grid spacing of its cell's centroid (%.3f)", off);
  for (uint32_t seed = 1; seed <= 3; seed++) {
    int sp[C];
    CHECK_OK(
        coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_SPREAD, seed, C, sp, 0, NULL));
    CHECK_OK(
        coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_CVT, seed, C, ci, 0, NULL));
    const double es = coverage_energy(sp, C, LW, LH), ec = coverage_energy(ci, C, LW, LH);
    CHECK(ec < es, "cvt (seed %u): coverage energy %.5f below spread's %.5f", seed, ec, es);
  }
  /* every light of the grid, one light, bad sizes */
  int all[LW * LH], one = -1;
  CHECK_OK(
      coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_CVT, 2, LW * LH, all, 0, NULL));
  CHECK(distinct_in_range(all, LW * LH, LW * LH), "cvt over every light: a permutation");
  CHECK_OK(coh_nystrom_pick_samples(3, 3, 1, 1, COH_NYSTROM_PATTERN_CVT, 1, 1, &one, 1, ri));
  CHECK(one == 0 && ri[0] == 4, "cvt, 1x1 light grid: light 0, row the centre pixel");
  CHECK_FAILS_WITH(coh_nystrom_pick_samples(PW, PH, LW, LH, COH_NYSTROM_PATTERN_CVT, 1, LW * LH + 1,
                                            all, 0, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
}

/* The eq. 5.10 error of a reconstruction from c columns and rows placed by the pattern. */
static double pattern_error_with(coh_ctx *ctx, const coh_nystrom_synthetic *gen, const float *truth,
                                 coh_nystrom_pattern pattern, coh_nystrom_kernel kernel,
                                 double gamma, coh_nystrom_gamma_rule rule, uint32_t seed, int c) {
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  int *ci = malloc(sizeof(int) * (size_t)c), *ri = malloc(sizeof(int) * (size_t)c);
  float *cols = malloc(sizeof(float) * (size_t)gi->m * (size_t)c);
  float *rows = malloc(sizeof(float) * (size_t)c * (size_t)gi->n);
  float *out = malloc(sizeof(float) * (size_t)gi->m * (size_t)gi->n);
  double err = INFINITY;
  coh_nystrom_plan *plan = NULL;
  if (ci && ri && cols && rows && out &&
      coh_nystrom_pick_samples(gi->pixel_w, gi->pixel_h, gi->light_w, gi->light_h, pattern, seed, c,
                               ci, c, ri) == COH_SUCCESS &&
      coh_nystrom_synthetic_columns(gen, ci, c, cols) == COH_SUCCESS &&
      coh_nystrom_synthetic_rows(gen, ri, c, rows) == COH_SUCCESS) {
    coh_nystrom_samples s = {gi->m, gi->n, 1, c, ci, cols, NULL, NULL, c, ri, rows};
    coh_nystrom_options o;
    coh_nystrom_options_default(&o);
    o.kernel = kernel;
    o.gamma[0] = gamma;
    o.gamma_rule = rule;
    if (coh_nystrom_plan_create(ctx, &s, &o, &plan) == COH_SUCCESS &&
        coh_nystrom_reconstruct_block(plan, 0, gi->m, 0, gi->n, out, NULL) == COH_SUCCESS)
      err = coh_nystrom_unsampled_error(truth, out, gi->m, gi->n, 1, ri, c, ci, c);
  }
  coh_nystrom_plan_destroy(&plan);
  free(ci);
  free(ri);
  free(cols);
  free(rows);
  free(out);
  return err;
}

static double pattern_error(coh_ctx *ctx, const coh_nystrom_synthetic *gen, const float *truth,
                            coh_nystrom_pattern pattern, coh_nystrom_kernel kernel, uint32_t seed,
                            int c) {
  return pattern_error_with(ctx, gen, truth, pattern, kernel, 0.0, COH_NYSTROM_GAMMA_OBJECTIVE,
                            seed, c);
}

static void test_reconstruction_gain(void) {
  coh_ctx *ctx = NULL;
  coh_nystrom_synthetic *gen = NULL;
  CHECK_OK(coh_ctx_create(&ctx, "cpu-ref"));
  /* Pixel spacing 1/20 of the diffusion length (1/sigma_tr = 1.74 mm): the patch spans 1.6 of
   * them, the transport is local. */
  CHECK_OK(coh_nystrom_synthetic_create(
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.087", &gen));
  if (!ctx || !gen) goto cleanup;
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  float *truth = malloc(sizeof(float) * (size_t)gi->m * (size_t)gi->n);
  if (!truth || coh_nystrom_synthetic_block(gen, 0, gi->m, 0, gi->n, truth) != COH_SUCCESS) {
    CHECK(0, "the truth");
    free(truth);
    goto cleanup;
  }
  double rnd = 0, spr = 0, spr_plain = 0, worst_spr = 0, cvt = 0;
  const int sets = 4;
  for (uint32_t seed = 1; seed <= (uint32_t)sets; seed++) {
    const double er = pattern_error(ctx, gen, truth, COH_NYSTROM_PATTERN_RANDOM,
                                    COH_NYSTROM_KERNEL_POWER, seed, 30);
    const double es = pattern_error(ctx, gen, truth, COH_NYSTROM_PATTERN_SPREAD,
                                    COH_NYSTROM_KERNEL_POWER, seed, 30);
    const double ep = pattern_error(ctx, gen, truth, COH_NYSTROM_PATTERN_SPREAD,
                                    COH_NYSTROM_KERNEL_IDENTITY, seed, 30);
    cvt += pattern_error(ctx, gen, truth, COH_NYSTROM_PATTERN_CVT, COH_NYSTROM_KERNEL_POWER, seed,
                         30) /
           sets;
    rnd += er / sets;
    spr += es / sets;
    spr_plain += ep / sets;
    worst_spr = fmax(worst_spr, es);
  }
  printf("30 samples, 1/20 diffusion length: kernel error random %.3f%%, spread %.3f%% "
         "(worst %.3f%%), plain spread %.3f%%, cvt %.3f%%\n",
         100 * rnd, 100 * spr, 100 * worst_spr, 100 * spr_plain, 100 * cvt);
  /* Measured: random 8.6%, spread 2.1% (kernel), plain spread 4.4%. */
  CHECK(isfinite(rnd) && spr < 0.5 * rnd, "spread samples halve the error of random ones");
  CHECK(worst_spr < 0.5 * rnd, "every spread sample set beats half the random mean");
  CHECK(spr < 0.75 * spr_plain, "the kernel stays below plain Nystrom on spread samples");
  CHECK(cvt < spr, "cvt samples below spread ones");

  /* The held-out gamma rule against a sweep of fixed gammas on one spread set: eq. 5.9's gamma
   * (0.27 here) sits well above the error's minimum on dipole transport; the held-out rule should
   * land within 10% of the sweep's best error (it picks from a grid, so it can be a little off). */
  double best = INFINITY, best_gamma = 0;
  for (int q = 0; q <= 12; q++) {
    const double gamma = pow(10.0, -2.0 + q / 6.0);
    const double e =
        pattern_error_with(ctx, gen, truth, COH_NYSTROM_PATTERN_SPREAD, COH_NYSTROM_KERNEL_POWER,
                           gamma, COH_NYSTROM_GAMMA_OBJECTIVE, 1, 30);
    if (e < best) {
      best = e;
      best_gamma = gamma;
    }
  }
  const double objective =
      pattern_error(ctx, gen, truth, COH_NYSTROM_PATTERN_SPREAD, COH_NYSTROM_KERNEL_POWER, 1, 30);
  const double held =
      pattern_error_with(ctx, gen, truth, COH_NYSTROM_PATTERN_SPREAD, COH_NYSTROM_KERNEL_POWER, 0.0,
                         COH_NYSTROM_GAMMA_HELDOUT, 1, 30);
  printf("gamma on spread samples: sweep best %.3f%% at %.3f, eq. 5.9 %.3f%%, held-out %.3f%%\n",
         100 * best, best_gamma, 100 * objective, 100 * held);
  CHECK(held <= 1.1 * best, "held-out rule within 1.1x of the sweep's best");
  CHECK(held < objective, "held-out rule below eq. 5.9's error here");
  free(truth);
cleanup:
  coh_nystrom_synthetic_destroy(&gen);
  coh_ctx_destroy(&ctx);
}

/* The adaptive driver drawing in a pattern's order: its samples are the pattern's prefix. */
static void test_adaptive_order(void) {
  coh_nystrom_synthetic *gen = NULL;
  CHECK_OK(coh_nystrom_synthetic_create(
      "dipole:pixels=24x20,lights=12x10,sigma_a=0.1,sigma_s=1,spacing=0.1", &gen));
  if (!gen) return;
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  coh_nystrom_adaptive_options o;
  coh_nystrom_adaptive_defaults(&o);
  o.pattern = COH_NYSTROM_PATTERN_SPREAD;
  o.seed = 4;
  o.batch = 7;
  o.max_samples = 35;
  o.pixel_w = gi->pixel_w;
  o.pixel_h = gi->pixel_h;
  o.light_w = gi->light_w;
  o.light_h = gi->light_h;
  coh_nystrom_adaptive_result res;
  CHECK_OK(coh_nystrom_adaptive_run(gi->m, gi->n, 1, coh_nystrom_synthetic_fetch, gen, &o, &res));
  int ci[35], ri[35];
  CHECK_OK(coh_nystrom_pick_samples(gi->pixel_w, gi->pixel_h, gi->light_w, gi->light_h,
                                    COH_NYSTROM_PATTERN_SPREAD, 4, 35, ci, 35, ri));
  CHECK(res.c >= 7 && res.c == res.r && res.c <= 35 &&
            !memcmp(res.col_index, ci, sizeof(int) * (size_t)res.c) &&
            !memcmp(res.row_index, ri, sizeof(int) * (size_t)res.r),
        "adaptive in spread order: the samples are the pattern's first %d", res.c);
  coh_nystrom_adaptive_free(&res);
  o.pixel_w = gi->pixel_w + 1; /* grids that do not match m */
  CHECK_FAILS_WITH(
      coh_nystrom_adaptive_run(gi->m, gi->n, 1, coh_nystrom_synthetic_fetch, gen, &o, &res),
      COH_ERROR_INVALID_ARGUMENT);
  o.pixel_w = gi->pixel_w;
  const int cand[3] = {0, 5, 9};
  o.col_candidates = cand; /* a pattern orders the whole grid, not a candidate list */
  o.col_candidate_count = 3;
  CHECK_FAILS_WITH(
      coh_nystrom_adaptive_run(gi->m, gi->n, 1, coh_nystrom_synthetic_fetch, gen, &o, &res),
      COH_ERROR_INVALID_ARGUMENT);
  coh_nystrom_synthetic_destroy(&gen);
}

int main(void) {
  test_definitions();
  test_cvt();
  test_adaptive_order();
  test_reconstruction_gain();
  return check_finish("nystrom_sampling");
}
