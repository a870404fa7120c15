/* The defaults are the best measured (issue 25 item 8), checked on generated transports whose truth
 * is known (cpu-ref; no device needed):
 *  1. the default gamma rule (held-out) and the CLI's default pattern (cvt) against the thesis'
 *     rules (eq. 5.9, random samples) on the same samples: the default must not be worse;
 *  2. the adaptive driver's default stop estimate (safety x held-out error) against the true
 *     eq. 5.10 error at every step, on matrices that were NOT used to calibrate the safety factor
 *     (the tuning set is listed in docs/nystrom.md, "Defaults"; COH_TUNE=1 prints it here too). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/context.h"
#include "coh/nystrom.h"

typedef struct truth_matrix {
  coh_nystrom_synthetic *gen;
  const coh_nystrom_synthetic_info *gi;
  float *truth, *work;
} truth_matrix;

static int truth_open(const char *spec, truth_matrix *t) {
  memset(t, 0, sizeof *t);
  CHECK_OK(coh_nystrom_synthetic_create(spec, &t->gen));
  if (!t->gen) return 0;
  t->gi = coh_nystrom_synthetic_get_info(t->gen);
  const size_t count = (size_t)t->gi->m * (size_t)t->gi->n * (size_t)t->gi->channels;
  t->truth = malloc(sizeof(float) * count);
  t->work = malloc(sizeof(float) * count);
  if (!t->truth || !t->work ||
      coh_nystrom_synthetic_block(t->gen, 0, t->gi->m, 0, t->gi->n, t->truth) != COH_SUCCESS) {
    CHECK(0, "the truth of %s", spec);
    return 0;
  }
  return 1;
}

static void truth_close(truth_matrix *t) {
  coh_nystrom_synthetic_destroy(&t->gen);
  free(t->truth);
  free(t->work);
}

/* Reconstructs from the given samples (the first c columns and rows of the lists) and returns the
 * eq. 5.10 error; *cv gets the plan's held-out estimate (largest channel). */
static double error_of(coh_ctx *ctx, truth_matrix *t, const int *ci, const int *ri, int c,
                       coh_nystrom_gamma_rule rule, double *cv) {
  const coh_nystrom_synthetic_info *gi = t->gi;
  const size_t nch = (size_t)gi->channels;
  float *cols = malloc(sizeof(float) * (size_t)gi->m * (size_t)c * nch);
  float *rows = malloc(sizeof(float) * (size_t)c * (size_t)gi->n * nch);
  double err = INFINITY;
  coh_nystrom_plan *plan = NULL;
  if (cols && rows && coh_nystrom_synthetic_columns(t->gen, ci, c, cols) == COH_SUCCESS &&
      coh_nystrom_synthetic_rows(t->gen, ri, c, rows) == COH_SUCCESS) {
    coh_nystrom_samples s = {gi->m, gi->n, gi->channels, c, ci, cols, NULL, NULL, c, ri, rows};
    coh_nystrom_options o;
    coh_nystrom_options_default(&o);
    o.gamma_rule = rule;
    if (coh_nystrom_plan_create(ctx, &s, &o, &plan) == COH_SUCCESS &&
        coh_nystrom_reconstruct_block(plan, 0, gi->m, 0, gi->n, t->work, NULL) == COH_SUCCESS) {
      err =
          coh_nystrom_unsampled_error(t->truth, t->work, gi->m, gi->n, gi->channels, ri, c, ci, c);
      const coh_nystrom_plan_info *in = coh_nystrom_plan_get_info(plan);
      if (cv) {
        *cv = 0.0;
        for (int ch = 0; ch < in->channels; ch++)
          *cv = fmax(*cv, in->cv_error[ch]);
      }
    }
  }
  CHECK(isfinite(err), "a reconstruction from %d samples", c);
  coh_nystrom_plan_destroy(&plan);
  free(cols);
  free(rows);
  return err;
}

static double pattern_error(coh_ctx *ctx, truth_matrix *t, coh_nystrom_pattern pattern,
                            coh_nystrom_gamma_rule rule, uint32_t seed, int c) {
  int *ci = malloc(sizeof(int) * (size_t)c), *ri = malloc(sizeof(int) * (size_t)c);
  double err = INFINITY;
  if (ci && ri &&
      coh_nystrom_pick_samples(t->gi->pixel_w, t->gi->pixel_h, t->gi->light_w, t->gi->light_h,
                               pattern, seed, c, ci, c, ri) == COH_SUCCESS)
    err = error_of(ctx, t, ci, ri, c, rule, NULL);
  free(ci);
  free(ri);
  return err;
}

/* 1. Defaults against the thesis' rules, 2 sample sets per transport, 40 samples. */
static void test_gamma_and_pattern(coh_ctx *ctx) {
  const char *specs[] = {
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.0435",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.087",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.05,sigma_s=2,spacing=0.06,texture=0.3,hetero=0.4",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.0435,mnoise=0.02"};
  coh_nystrom_options o;
  coh_nystrom_options_default(&o);
  CHECK(o.gamma_rule == COH_NYSTROM_GAMMA_HELDOUT, "the default gamma rule is the held-out one");
  for (size_t k = 0; k < sizeof specs / sizeof specs[0]; k++) {
    truth_matrix t;
    if (!truth_open(specs[k], &t)) {
      truth_close(&t);
      continue;
    }
    double def = 0, thesis_gamma = 0, thesis_pattern = 0;
    for (uint32_t seed = 1; seed <= 2; seed++) {
      def += pattern_error(ctx, &t, COH_NYSTROM_PATTERN_CVT, COH_NYSTROM_GAMMA_HELDOUT, seed, 40);
      thesis_gamma +=
          pattern_error(ctx, &t, COH_NYSTROM_PATTERN_CVT, COH_NYSTROM_GAMMA_OBJECTIVE, seed, 40);
      thesis_pattern +=
          pattern_error(ctx, &t, COH_NYSTROM_PATTERN_RANDOM, COH_NYSTROM_GAMMA_HELDOUT, seed, 40);
    }
    printf("%s, 40 samples: default (cvt, held-out) %.3f%%, eq. 5.9 gamma %.3f%%, random samples "
           "%.3f%%\n",
           specs[k], 50 * def, 50 * thesis_gamma, 50 * thesis_pattern);
    /* 2% slack: with noise the held-out curve is flat and either rule may win by rounding. */
    CHECK(def <= 1.02 * thesis_gamma, "%s: the held-out gamma no worse than eq. 5.9's", specs[k]);
    CHECK(def <= thesis_pattern, "%s: cvt samples no worse than random ones", specs[k]);
    truth_close(&t);
  }
}

/* 2. The adaptive stop estimate against the true error, step by step. The samples of step s are
 * the first s batches of the final ones (the draws follow one fixed order), so each step's plan is
 * rebuilt from a prefix and its error measured. Returns the largest true/estimate (under) and
 * estimate/true (over) ratios over the steps, and the error and sample count at the stop. */
static void adaptive_against_truth(coh_ctx *ctx, const char *spec, double *under, double *over,
                                   double *stop_error, int *stop_c) {
  truth_matrix t;
  coh_nystrom_adaptive_result res;
  memset(&res, 0, sizeof res);
  *under = *over = 0.0;
  *stop_error = INFINITY;
  *stop_c = 0;
  if (!truth_open(spec, &t)) goto done;
  coh_nystrom_adaptive_options ao;
  coh_nystrom_adaptive_defaults(&ao);
  ao.pattern = COH_NYSTROM_PATTERN_CVT;
  ao.max_samples = 120;
  ao.pixel_w = t.gi->pixel_w;
  ao.pixel_h = t.gi->pixel_h;
  ao.light_w = t.gi->light_w;
  ao.light_h = t.gi->light_h;
  CHECK_OK(coh_nystrom_adaptive_run(t.gi->m, t.gi->n, t.gi->channels, coh_nystrom_synthetic_fetch,
                                    t.gen, &ao, &res));
  for (int s = 0; s < res.steps; s++) {
    const coh_nystrom_adaptive_step *h = &res.history[s];
    double cv = NAN;
    const double err =
        error_of(ctx, &t, res.col_index, res.row_index, h->c, COH_NYSTROM_GAMMA_HELDOUT, &cv);
    CHECK(fabs(cv * ao.safety - h->estimate) <= 1e-9 * h->estimate,
          "%s step %d: the driver's estimate is the plan's", spec, s + 1);
    *under = fmax(*under, err / h->estimate);
    *over = fmax(*over, h->estimate / err);
    printf("  %s c %3d: true %.3f%%, estimated %.3f%% (ratio %.2f)\n", spec, h->c, 100 * err,
           100 * h->estimate, err / h->estimate);
    if (s == res.steps - 1) {
      *stop_error = err;
      *stop_c = h->c;
    }
  }
  CHECK(res.converged, "%s: the held-out rule stops before 120 samples", spec);
done:
  coh_nystrom_adaptive_free(&res);
  truth_close(&t);
}

static void test_adaptive_stop(coh_ctx *ctx) {
  /* The safety factor COH_NYSTROM_STOP_SAFETY was calibrated on these (docs/nystrom.md,
   * "Defaults"). */
  const char *tuning[] = {
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.087",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.0435",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.01,sigma_s=1,spacing=0.1435",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.1,sigma_s=1,spacing=0.0435,texture=0.4,"
      "hetero=0.5"};
  /* Checked on these, which it never saw. */
  const char *report[] = {
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.05,sigma_s=1,spacing=0.12",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.2,sigma_s=2,spacing=0.05,texture=0.3,hetero=0.3",
      "dipole:pixels=32x32,lights=16x16,sigma_a=0.02,sigma_s=1.5,spacing=0.07,mnoise=0.01,seed=5"};
  const char *tune = getenv("COH_TUNE");
  const size_t nt = tune && *tune ? sizeof tuning / sizeof tuning[0] : 0;
  for (size_t k = 0; k < nt + sizeof report / sizeof report[0]; k++) {
    const int checked = k >= nt;
    const char *spec = checked ? report[k - nt] : tuning[k];
    double under, over, stop_error;
    int stop_c;
    adaptive_against_truth(ctx, spec, &under, &over, &stop_error, &stop_c);
    printf("%s %s: stop at %d, true %.3f%%; true/estimate up to %.2f, estimate/true up to %.2f\n",
           checked ? "report" : "tuning", spec, stop_c, 100 * stop_error, under, over);
    if (!checked) continue;
    /* The stated factor: at every step the estimate is at least 0.8x the true error (at most
     * 1.25x optimistic) and at most 4x it (on the tuning set: 1.02-2.25x); so where the driver
     * stops the error is below 1.25 epsilon. */
    CHECK(under <= 1.25 && over <= 4.0,
          "%s: estimate within [0.8, 4] x the true error (true/estimate %.2f, estimate/true %.2f)",
          spec, under, over);
    CHECK(stop_error <= 1.25 * 0.05, "%s: stopped at %.3f%% error", spec, 100 * stop_error);
  }
}

int main(void) {
  coh_ctx *ctx = NULL;
  CHECK_OK(coh_ctx_create(&ctx, "cpu-ref"));
  if (ctx) {
    test_gamma_and_pattern(ctx);
    test_adaptive_stop(ctx);
  }
  coh_ctx_destroy(&ctx);
  return check_finish("nystrom_defaults");
}
