/* coh nystrom experiment and demo: the validation of thesis 5.4.1 on synthetic transport, and a
 * relit slab.
 *   experiment: for each sample count and repeat (random rows and columns), the eq. 5.10 error of
 *     plain and kernel Nyström, the truncated SVD at the same rank (full-matrix error; a lower
 * bound for plain Nyström only), g(gamma) and the error against gamma at one sample count, and the
 *     adaptive sample count; a table, JSON and two PNG plots.
 *   demo: a synthetic slab reconstructed from a few dozen reciprocal samples, relit by a spot
 *     moving over the light grid, beside the truth. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli_plot.h"
#include "cli/cmd_nystrom.h"

/* ---- experiment ----------------------------------------------------------------------------- */

typedef struct stats2 {
  double mean, sd;
} stats2;

static stats2 summarise(const double *v, int n) {
  stats2 s = {0, 0};
  for (int i = 0; i < n; i++)
    s.mean += v[i] / n;
  for (int i = 0; i < n; i++)
    s.sd += (v[i] - s.mean) * (v[i] - s.mean) / (n > 1 ? n - 1 : 1);
  s.sd = sqrt(s.sd);
  return s;
}

/* Full-matrix truncated-SVD error at each rank, channels pooled: sqrt(tail / total). */
static coh_status tsvd_errors(const float *t, int m, int n, int nch, double *tail_at,
                              int max_rank) {
  const int k = m < n ? m : n;
  float *a = malloc(sizeof(float) * (size_t)m * (size_t)n);
  double *s = malloc(sizeof(double) * (size_t)k), *tail = calloc((size_t)k + 1, sizeof(double));
  coh_status st = COH_SUCCESS;
  double total = 0.0;
  if (!a || !s || !tail) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for the truncated SVD");
    goto cleanup;
  }
  for (int ch = 0; ch < nch && st == COH_SUCCESS; ch++) {
    for (size_t e = 0; e < (size_t)m * (size_t)n; e++)
      a[e] = t[e * (size_t)nch + (size_t)ch];
    st = coh_nystrom_singular_values(a, m, n, (size_t)n, s);
    double acc = 0.0;
    for (int i = k - 1; i >= 0 && st == COH_SUCCESS; i--) {
      tail[i] += acc; /* sum of sigma^2 beyond rank i */
      acc += s[i] * s[i];
    }
    total += acc;
  }
  for (int r = 0; r <= max_rank && st == COH_SUCCESS; r++)
    tail_at[r] = r < k ? sqrt(tail[r] / total) : 0.0;
cleanup:
  free(a);
  free(s);
  free(tail);
  return st;
}

/* Reconstructs the whole T with the given kernel and returns the eq. 5.10 error. */
static double trial_rcond = 0.0; /* --rcond: 0 chooses by held-out rows */
static coh_nystrom_gamma_rule trial_rule = COH_NYSTROM_GAMMA_HELDOUT; /* --gamma objective */

static coh_status trial(coh_ctx *ctx, const nys_cli_sampled *smp, coh_nystrom_kernel kernel,
                        double gamma, const float *truth, float *work, double *err,
                        coh_nystrom_plan_info *info) {
  coh_nystrom_options o;
  coh_nystrom_options_default(&o);
  o.rcond = trial_rcond;
  o.gamma_rule = trial_rule;
  o.kernel = kernel;
  o.gamma[0] = o.gamma[1] = o.gamma[2] = gamma;
  coh_nystrom_samples s = nys_cli_samples_of(smp, 0);
  coh_nystrom_plan *plan = NULL;
  coh_status st = coh_nystrom_plan_create(ctx, &s, &o, &plan);
  if (st == COH_SUCCESS) st = coh_nystrom_reconstruct_block(plan, 0, s.m, 0, s.n, work, NULL);
  if (st == COH_SUCCESS) {
    *err = coh_nystrom_unsampled_error(truth, work, s.m, s.n, s.channels, s.row_index, s.r,
                                       s.col_index, s.c);
    if (info) *info = *coh_nystrom_plan_get_info(plan);
  }
  coh_nystrom_plan_destroy(&plan);
  return st;
}

/* The plain sample count reaching error e (log-linear between measured counts); 0 if none. */
static double plain_count_for(const int *counts, const double *plain, int n, double e) {
  for (int i = 0; i < n; i++) {
    if (plain[i] > e) continue;
    if (i == 0) return counts[0];
    double a = log(plain[i - 1]), b = log(plain[i]), t = (log(e) - a) / (b - a);
    return counts[i - 1] + t * (counts[i] - counts[i - 1]);
  }
  return 0.0;
}

static coh_status parse_counts(const char *text, int limit, int *counts, int *n) {
  int a, b, step;
  char tail;
  if (sscanf(text, "%d:%d:%d%c", &a, &b, &step, &tail) == 3 && a >= 1 && b >= a && step >= 1) {
    *n = 0;
    for (int v = a; v <= b && *n < 64; v += step)
      counts[(*n)++] = v;
  } else {
    *n = 0;
    const char *p = text;
    while (*p && *n < 64) {
      char *end;
      long v = strtol(p, &end, 10);
      if (end == p || v < 1) break;
      counts[(*n)++] = (int)v;
      p = *end == ',' ? end + 1 : end;
      if (end == p && *p) break;
    }
    if (*p || *n == 0)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "--samples '%s': expected A:B:STEP or a comma list of counts", text);
  }
  for (int i = 0; i < *n; i++)
    if (counts[i] > limit)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--samples: %d is more than the %d available",
                      counts[i], limit);
  return COH_SUCCESS;
}

int nys_cmd_experiment(int argc, char **argv) {
  const char *spec = NULL, *samples = NULL, *repeats = NULL, *sweep_at = NULL, *sweep_n = NULL,
             *json_path = NULL, *dir = NULL, *device = NULL, *seed = NULL, *gamma_s = NULL,
             *pattern_s = NULL, *rcond_s = NULL;
  int no_tsvd = 0;
  const cli_option o[] = {
      {"synthetic", "SPEC", &spec, NULL, "the generator (see coh nystrom sample --help)"},
      {"samples", "A:B:STEP|LIST", &samples, NULL, "sample counts r = c (default 10:100:10)"},
      {"repeats", "N", &repeats, NULL, "random sample sets per count (default 16)"},
      {"sweep-samples", "S", &sweep_at, NULL, "sample count of the gamma sweep (default: largest)"},
      {"sweep", "N", &sweep_n, NULL, "gammas in the sweep, log-spaced over [0.01, 1] (default 25)"},
      {"seed", "S", &seed, NULL, "first random seed (default 1)"},
      {"pattern", "cvt|random|colocated|spread", &pattern_s, NULL,
       "where rows and columns are sampled (default cvt; random: the thesis' validation)"},
      {"gamma", "heldout|objective|G", &gamma_s, NULL,
       "the kernel's gamma: the held-out rule (default), eq. 5.9 (objective), or fixed"},
      {"rcond", "V", &rcond_s, NULL, "fixed truncation for both methods (default: held-out rows)"},
      {"no-tsvd", NULL, NULL, &no_tsvd, "skip the SVD of T (large matrices)"},
      {"json", "FILE", &json_path, NULL, "write the results as JSON"},
      {"out-dir", "DIR", &dir, NULL, "write errors_vs_samples.png and gamma_sweep.png there"},
      {"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"},
      {0}};
  const cli_command cmd = {
      "nystrom experiment",
      "--synthetic SPEC [options]",
      "Thesis Fig. 5.4-5.6 on a synthetic matrix: error (eq. 5.10) against sample count for "
      "plain and kernel Nystrom with the truncated SVD at the same rank beside them, g(gamma) and "
      "the error against gamma, and the adaptive sample count.",
      "Plots (no text): errors_vs_samples.png, mean error against samples on a log axis, red "
      "plain, blue kernel, green truncated SVD, orange line the adaptive count; gamma_sweep.png, "
      "against log gamma, black g(gamma), blue error, orange line the estimated gamma.",
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  rc = 0;
  coh_status st = COH_SUCCESS;
  coh_nystrom_synthetic *gen = NULL;
  coh_ctx *ctx = NULL;
  float *truth = NULL, *work = NULL;
  double *tail = NULL, *ep = NULL, *ek = NULL, *gm = NULL, *rk = NULL, *sg = NULL, *se = NULL,
         *sw = NULL;
  nys_cli_sampled smp;
  memset(&smp, 0, sizeof smp);
  coh_nystrom_adaptive_result ad;
  memset(&ad, 0, sizeof ad);
  cli_text text = {0};
  cli_plot pl;
  memset(&pl, 0, sizeof pl);
  coh_output_dir *staged = NULL; /* both plots or neither */
  int counts[64], ncounts = 0, reps = 16, nsweep = 25, sd = 1, at = 0;
  if (!spec) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--synthetic SPEC is required");
    goto cleanup;
  }
  COH_TRY(st, coh_nystrom_synthetic_create(spec, &gen));
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  const int m = gi->m, n = gi->n, nch = gi->channels, lim = m < n ? m : n;
  if ((double)m * n * nch > (double)(1 << 26)) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "the experiment holds the full matrix: %d x %d x %d is over 2^26 entries", m, n,
                  nch);
    goto cleanup;
  }
  COH_TRY(st, parse_counts(samples ? samples : "10:100:10", lim, counts, &ncounts));
  if (repeats) COH_TRY(st, nys_cli_int("repeats", repeats, 1, 1000, &reps));
  if (sweep_n) COH_TRY(st, nys_cli_int("sweep", sweep_n, 2, 1000, &nsweep));
  if (seed) COH_TRY(st, nys_cli_int("seed", seed, 0, 1 << 30, &sd));
  coh_nystrom_pattern pattern = COH_NYSTROM_PATTERN_CVT;
  COH_TRY(st, nys_cli_pattern_parse(pattern_s, &pattern));
  trial_rcond = 0.0;
  if (rcond_s) COH_TRY(st, nys_cli_double("rcond", rcond_s, 1e-15, 0.99, &trial_rcond));
  double fixed_gamma = 0.0;
  if (!nys_cli_gamma_rule(gamma_s, &trial_rule))
    COH_TRY(st, nys_cli_double("gamma", gamma_s, 1e-4, 1e4, &fixed_gamma));
  at = counts[ncounts - 1];
  if (sweep_at) COH_TRY(st, nys_cli_int("sweep-samples", sweep_at, 1, lim, &at));
  const size_t count = (size_t)m * (size_t)n * (size_t)nch;
  truth = malloc(sizeof(float) * count);
  work = malloc(sizeof(float) * count);
  tail = calloc((size_t)lim + 1, sizeof(double));
  ep = malloc(sizeof(double) * (size_t)ncounts * (size_t)reps);
  ek = malloc(sizeof(double) * (size_t)ncounts * (size_t)reps);
  gm = malloc(sizeof(double) * (size_t)ncounts * (size_t)reps);
  rk = malloc(sizeof(double) * (size_t)ncounts * (size_t)reps);
  sg = malloc(sizeof(double) * (size_t)nsweep);
  se = malloc(sizeof(double) * (size_t)nsweep);
  sw = malloc(sizeof(double) * (size_t)nsweep);
  if (!truth || !work || !tail || !ep || !ek || !gm || !rk || !sg || !se || !sw) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for a %d x %d experiment", m, n);
    goto cleanup;
  }
  COH_TRY(st, coh_nystrom_synthetic_block(gen, 0, m, 0, n, truth));
  if (!no_tsvd) COH_TRY(st, tsvd_errors(truth, m, n, nch, tail, lim));
  if ((rc = cli_open_context("nystrom experiment", device, 0, &ctx))) goto done;

  printf("%s: T %d x %d x %d, %d repeats, %s samples, device %s, kernel gamma %s\n", spec, m, n,
         nch, reps, coh_nystrom_pattern_name(pattern), coh_ctx_device(ctx)->id,
         gamma_s ? gamma_s : "heldout");
  printf("%8s %22s %22s %12s %10s %12s\n", "samples", "plain (mean +- sd)", "kernel (mean +- sd)",
         "TSVD@rank", "gamma", "rank95 f(A)");
  for (int i = 0; i < ncounts; i++) {
    for (int rep = 0; rep < reps; rep++) {
      const size_t x = (size_t)i * (size_t)reps + (size_t)rep;
      COH_TRY(st, nys_cli_sample_pattern(gen, counts[i], counts[i], 0, pattern,
                                         (unsigned)(sd + 1000 * rep), &smp));
      coh_nystrom_plan_info info;
      COH_TRY(st, trial(ctx, &smp, COH_NYSTROM_KERNEL_IDENTITY, 0, truth, work, &ep[x], NULL));
      COH_TRY(st,
              trial(ctx, &smp, COH_NYSTROM_KERNEL_POWER, fixed_gamma, truth, work, &ek[x], &info));
      gm[x] = info.gamma[0];
      rk[x] = info.rank95[0];
      nys_cli_sampled_free(&smp);
    }
    stats2 p = summarise(ep + (size_t)i * reps, reps), k = summarise(ek + (size_t)i * reps, reps);
    stats2 g = summarise(gm + (size_t)i * reps, reps), q = summarise(rk + (size_t)i * reps, reps);
    printf("%8d %10.4f%% +- %6.4f%% %10.4f%% +- %6.4f%% %11.4f%% %10.4f %12.1f\n", counts[i],
           100 * p.mean, 100 * p.sd, 100 * k.mean, 100 * k.sd,
           no_tsvd ? NAN : 100 * tail[counts[i]], g.mean, q.mean);
  }
  /* Sample saving at equal error: plain samples reaching kernel's mean error at each count. */
  double pmean[64], kmean[64], save[64];
  for (int i = 0; i < ncounts; i++) {
    pmean[i] = summarise(ep + (size_t)i * reps, reps).mean;
    kmean[i] = summarise(ek + (size_t)i * reps, reps).mean;
  }
  printf("sample saving at equal error (plain samples for kernel's error / kernel samples):");
  for (int i = 0; i < ncounts; i++) {
    double pc = plain_count_for(counts, pmean, ncounts, kmean[i]);
    save[i] = pc > 0 ? pc / counts[i] : NAN;
    if (pc > 0)
      printf(" %d:%.2f", counts[i], save[i]);
    else
      printf(" %d:>%.2f", counts[i], (double)counts[ncounts - 1] / counts[i]);
  }
  printf("\n");

  /* g(gamma) and the error against gamma at one sample count (the first sample set). */
  COH_TRY(st, nys_cli_sample_pattern(gen, at, at, 0, pattern, (unsigned)sd, &smp));
  coh_nystrom_plan_info est;
  double est_err;
  COH_TRY(st, trial(ctx, &smp, COH_NYSTROM_KERNEL_POWER, 0, truth, work, &est_err, &est));
  /* Fig. 5.4's reference line: rank95 of f(T) itself at that gamma (channel 0). */
  int rank_ft = -1;
  if (!no_tsvd) {
    const int kk = m < n ? m : n;
    double *sv = malloc(sizeof(double) * (size_t)kk);
    if (!sv) {
      st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
      goto cleanup;
    }
    for (size_t e = 0; e < (size_t)m * (size_t)n; e++) {
      const double v = truth[e * (size_t)nch] / est.scale[0];
      work[e] = (float)(v > 0 ? pow(v, est.gamma[0]) : 0.0);
    }
    st = coh_nystrom_singular_values(work, m, n, (size_t)n, sv);
    if (st == COH_SUCCESS) rank_ft = coh_nystrom_rank_at_energy(sv, kk, 0.95);
    free(sv);
    if (st != COH_SUCCESS) goto cleanup;
  }
  printf("gamma sweep at %d samples (estimated gamma %.4f%s: error %.4f%%, eq. 5.9's gamma %.4f, "
         "rank95 of f(T) %d):\n",
         at, est.gamma[0], trial_rule == COH_NYSTROM_GAMMA_HELDOUT ? " by held-out rows" : "",
         100 * est_err, est.objective_gamma[0], rank_ft);
  for (int j = 0; j < nsweep; j++) {
    sw[j] = 0.01 * pow(100.0, (double)j / (nsweep - 1));
    coh_nystrom_plan_info info;
    COH_TRY(st, trial(ctx, &smp, COH_NYSTROM_KERNEL_POWER, sw[j], truth, work, &se[j], &info));
    sg[j] = info.objective[0];
    printf("  gamma %8.4f  g %10.5f  error %9.4f%%\n", sw[j], sg[j], 100 * se[j]);
  }
  nys_cli_sampled_free(&smp);

  /* The adaptive scheme's sample count. */
  coh_nystrom_adaptive_options ao;
  coh_nystrom_adaptive_defaults(&ao);
  ao.seed = (uint32_t)sd;
  ao.pattern = pattern;
  ao.pixel_w = gi->pixel_w;
  ao.pixel_h = gi->pixel_h;
  ao.light_w = gi->light_w;
  ao.light_h = gi->light_h;
  COH_TRY(st, coh_nystrom_adaptive_run(m, n, nch, coh_nystrom_synthetic_fetch, gen, &ao, &ad));
  double ad_err = NAN;
  {
    coh_nystrom_samples s = coh_nystrom_adaptive_samples(&ad);
    coh_nystrom_plan *plan = NULL;
    coh_nystrom_options po;
    coh_nystrom_options_default(&po);
    po.gamma_rule = trial_rule;
    st = coh_nystrom_plan_create(ctx, &s, &po, &plan);
    if (st == COH_SUCCESS) st = coh_nystrom_reconstruct_block(plan, 0, m, 0, n, work, NULL);
    if (st == COH_SUCCESS)
      ad_err =
          coh_nystrom_unsampled_error(truth, work, m, n, nch, s.row_index, s.r, s.col_index, s.c);
    coh_nystrom_plan_destroy(&plan);
    if (st != COH_SUCCESS) goto cleanup;
  }
  const double ad_estimate = ad.steps ? ad.history[ad.steps - 1].estimate : NAN;
  printf("adaptive sampling (batch 10, held-out stop, epsilon 0.05): %s at %d samples, error "
         "%.4f%% (estimated %.4f%%)\n",
         ad.converged ? "converged" : "stopped", ad.c, 100 * ad_err, 100 * ad_estimate);

  if (json_path) {
    cli_text_open(&text);
    FILE *f = text.stream;
    fprintf(f, "{\"spec\": ");
    cli_json_string(f, spec);
    fprintf(f, ", \"m\": %d, \"n\": %d, \"channels\": %d, \"repeats\": %d, \"device\": ", m, n, nch,
            reps);
    cli_json_string(f, coh_ctx_device(ctx)->id);
    fprintf(f, ",\n \"samples\": [");
    for (int i = 0; i < ncounts; i++) {
      stats2 p = summarise(ep + (size_t)i * reps, reps), k = summarise(ek + (size_t)i * reps, reps);
      fprintf(f,
              "%s\n  {\"count\": %d, \"plain_mean\": %.9g, \"plain_sd\": %.9g, "
              "\"kernel_mean\": %.9g, \"kernel_sd\": %.9g, \"gamma_mean\": %.9g, "
              "\"rank95_mean\": %.6g",
              i ? "," : "", counts[i], p.mean, p.sd, k.mean, k.sd,
              summarise(gm + (size_t)i * reps, reps).mean,
              summarise(rk + (size_t)i * reps, reps).mean);
      if (!no_tsvd) fprintf(f, ", \"tsvd\": %.9g", tail[counts[i]]);
      fprintf(f, isfinite(save[i]) ? ", \"saving\": %.6g}" : ", \"saving\": null}", save[i]);
    }
    fprintf(f,
            "],\n \"sweep\": {\"samples\": %d, \"estimated_gamma\": %.9g, \"estimated_error\": "
            "%.9g, \"rank95_f_T\": %d, \"points\": [",
            at, est.gamma[0], est_err, rank_ft);
    for (int j = 0; j < nsweep; j++)
      fprintf(f, "%s[%.9g, %.9g, %.9g]", j ? ", " : "", sw[j], sg[j], se[j]);
    fprintf(f, "]},\n \"adaptive\": {\"samples\": %d, \"converged\": %s, \"error\": %.9g", ad.c,
            ad.converged ? "true" : "false", ad_err);
    nys_cli_json_doubles(f, "estimate", &ad_estimate, 1);
    fprintf(f, "}");
    fprintf(f, ",\n \"plots\": {\"errors_vs_samples.png\": \"red plain, blue kernel, green "
               "truncated SVD, orange adaptive count\", \"gamma_sweep.png\": \"black g(gamma), "
               "blue error, orange estimated gamma\"}}\n");
    st = (coh_status)cli_text_save(&text, json_path);
    if (st != COH_SUCCESS) goto cleanup;
  }
  if (dir) {
    char path[4096];
    COH_TRY(st, coh_output_dir_open(dir, &staged));
    const char *into = coh_output_dir_path(staged);
    double xs[64], ts[64], lo = INFINITY, hi = 0;
    for (int i = 0; i < ncounts; i++) {
      xs[i] = counts[i];
      ts[i] = no_tsvd ? NAN : tail[counts[i]];
      double v[3] = {pmean[i], kmean[i], ts[i]};
      for (int q = 0; q < 3; q++)
        if (v[q] > 0) {
          lo = fmin(lo, v[q]);
          hi = fmax(hi, v[q]);
        }
    }
    if (!(hi > 0)) lo = hi = 1;
    COH_TRY(st, cli_plot_open(&pl, counts[0], fmax(counts[ncounts - 1], ad.c), 0, lo, hi));
    cli_plot_series(&pl, xs, pmean, ncounts, CLI_RED);
    cli_plot_series(&pl, xs, kmean, ncounts, CLI_BLUE);
    if (!no_tsvd) cli_plot_series(&pl, xs, ts, ncounts, CLI_GREEN);
    cli_plot_vertical(&pl, ad.c, CLI_ORANGE);
    snprintf(path, sizeof path, "%s/errors_vs_samples.png", into);
    st = coh_image_write(path, &pl.img, 0);
    coh_image_free(&pl.img);
    if (st != COH_SUCCESS) goto cleanup;
    lo = INFINITY;
    hi = 0;
    for (int j = 0; j < nsweep; j++)
      for (int q = 0; q < 2; q++) {
        double v = q ? se[j] : sg[j];
        if (v > 0) {
          lo = fmin(lo, v);
          hi = fmax(hi, v);
        }
      }
    COH_TRY(st, cli_plot_open(&pl, sw[0], sw[nsweep - 1], 1, lo, hi));
    cli_plot_series(&pl, sw, sg, nsweep, CLI_BLACK);
    cli_plot_series(&pl, sw, se, nsweep, CLI_BLUE);
    if (est.gamma[0] >= sw[0] && est.gamma[0] <= sw[nsweep - 1])
      cli_plot_vertical(&pl, est.gamma[0], CLI_ORANGE);
    snprintf(path, sizeof path, "%s/gamma_sweep.png", into);
    COH_TRY(st, coh_image_write(path, &pl.img, 0));
    COH_TRY(st, coh_output_dir_commit(&staged));
  }
cleanup:
  if (st != COH_SUCCESS) rc = cli_report("nystrom experiment", st);
done:
  if (text.stream) { /* failed before saving */
    fclose(text.stream);
    free(text.data);
  }
  coh_output_dir_abort(&staged);
  coh_image_free(&pl.img);
  nys_cli_sampled_free(&smp);
  coh_nystrom_adaptive_free(&ad);
  free(truth);
  free(work);
  free(tail);
  free(ep);
  free(ek);
  free(gm);
  free(rk);
  free(sg);
  free(se);
  free(sw);
  coh_ctx_destroy(&ctx);
  coh_nystrom_synthetic_destroy(&gen);
  return rc;
}

/* ---- demo ----------------------------------------------------------------------------------- */

/* The demo's work on an open context: outputs under dir, a report on stdout. */
static coh_status nystrom_demo(coh_ctx *ctx, const char *dir, int frames, int ns, int size) {
  coh_status st = COH_SUCCESS;
  char spec[256];
  coh_nystrom_synthetic *gen = NULL;
  coh_nystrom_plan *plan = NULL;
  nys_cli_sampled smp;
  memset(&smp, 0, sizeof smp);
  float *lights = NULL, *relit = NULL, *truth = NULL, *row = NULL, *panel = NULL;
  /* 1/40 of the diffusion length 1/sigma_tr = 1.74 mm between points, whatever the size. */
  snprintf(spec, sizeof spec,
           "dipole:pixels=%dx%d,lights=%dx%d,sigma_a=0.1,sigma_s=1.0,spacing=%.6g,texture=0.4,"
           "hetero=0.3,seed=7",
           size, size, size, size, 0.0435 * 64.0 / size);
  COH_TRY(st, coh_nystrom_synthetic_create(spec, &gen));
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  const int m = gi->m, n = gi->n, w = gi->pixel_w, h = gi->pixel_h;
  /* Reciprocal samples spread over the surface (farthest-point lights). */
  COH_TRY(st, nys_cli_sample_pattern(gen, ns, 0, 1, COH_NYSTROM_PATTERN_SPREAD, 3u, &smp));
  coh_nystrom_samples s = nys_cli_samples_of(&smp, 1);
  COH_TRY(st, coh_nystrom_plan_create(ctx, &s, NULL, &plan));
  const coh_nystrom_plan_info *info = coh_nystrom_plan_get_info(plan);
  /* Spots: a Gaussian of 3 light spacings on a circle over the light grid. */
  lights = calloc((size_t)n * (size_t)frames, sizeof(float));
  relit = malloc(sizeof(float) * (size_t)m * (size_t)frames);
  truth = calloc((size_t)m * (size_t)frames, sizeof(float));
  row = malloc(sizeof(float) * (size_t)n);
  panel = malloc(sizeof(float) * (size_t)m * 3);
  if (!lights || !relit || !truth || !row || !panel) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
    goto cleanup;
  }
  for (int f = 0; f < frames; f++) {
    const double ang = 6.283185307 * f / frames;
    const double cx = 0.5 * (gi->light_w - 1) * (1 + 0.55 * cos(ang));
    const double cy = 0.5 * (gi->light_h - 1) * (1 + 0.55 * sin(ang));
    for (int j = 0; j < n; j++) {
      double dx = j % gi->light_w - cx, dy = j / gi->light_w - cy;
      lights[(size_t)j * frames + f] = (float)exp(-(dx * dx + dy * dy) / 18.0);
    }
  }
  coh_nystrom_stats stats;
  COH_TRY(st, coh_nystrom_relight(plan, lights, frames, 0, relit, &stats));
  for (int i = 0; i < m; i++) { /* the truth, a row of T at a time */
    COH_TRY(st, coh_nystrom_synthetic_block(gen, i, 1, 0, n, row));
    for (int f = 0; f < frames; f++) {
      double acc = 0;
      for (int j = 0; j < n; j++)
        acc += (double)row[j] * lights[(size_t)j * frames + f];
      truth[(size_t)i * frames + f] = (float)acc;
    }
  }
  COH_TRY(st, nys_cli_make_dir(dir));
  double top = 0;
  for (size_t e = 0; e < (size_t)m * frames; e++)
    top = fmax(top, truth[e]);
  const double exposure = log2(0.9 / top);
  printf("nystrom demo: %s\n  %d reciprocal samples (spread) of %d, gamma %.4f, rank kept %d, "
         "relit %d frames in %.3f s on %s\n",
         spec, ns, n, info->gamma[0], info->rank_kept[0], frames, stats.seconds,
         coh_ctx_device(ctx)->id);
  double num = 0, den = 0;
  for (int f = 0; f < frames; f++) {
    double fn = 0, fd = 0;
    for (int i = 0; i < m; i++) {
      const double t = truth[(size_t)i * frames + f], r = relit[(size_t)i * frames + f];
      fn += (t - r) * (t - r);
      fd += t * t;
      panel[3 * (size_t)i] = (float)r;
      panel[3 * (size_t)i + 1] = (float)t;
      panel[3 * (size_t)i + 2] = (float)(10 * fabs(t - r));
    }
    num += fn;
    den += fd;
    /* Three panels side by side: reconstruction, truth, 10x difference. */
    coh_image img;
    COH_TRY(st, coh_image_alloc(&img, 3 * w + 8, h, 1));
    for (size_t e = 0; e < (size_t)img.width * (size_t)img.height; e++)
      img.pixels[e] = 1.0f;
    const float scale = (float)pow(2.0, exposure);
    for (int y = 0; y < h; y++)
      for (int x = 0; x < w; x++)
        for (int p = 0; p < 3; p++)
          img.pixels[(size_t)y * (size_t)img.width + (size_t)(p * (w + 4) + x)] =
              scale * panel[3 * ((size_t)y * (size_t)w + (size_t)x) + (size_t)p];
    char path[4096];
    snprintf(path, sizeof path, "%s/relit_%02d.png", dir, f);
    st = coh_image_write(path, &img, 0);
    coh_image_free(&img);
    if (st != COH_SUCCESS) goto cleanup;
    printf("  frame %d: relative error %.3f%%  -> %s\n", f, 100 * sqrt(fn / fd), path);
  }
  printf("  all frames: relative error %.3f%% (reconstruction | truth | 10x difference)\n",
         100 * sqrt(num / den));
cleanup:
  free(lights);
  free(relit);
  free(truth);
  free(row);
  free(panel);
  nys_cli_sampled_free(&smp);
  coh_nystrom_plan_destroy(&plan);
  coh_nystrom_synthetic_destroy(&gen);
  return st;
}

int cli_nystrom_demo(coh_ctx *ctx, const char *out_dir) {
  char dir[4096];
  snprintf(dir, sizeof dir, "%s/nystrom", out_dir);
  printf("\n== kernel Nystrom: a translucent slab's transport from 40 samples, relit\n");
  return nystrom_demo(ctx, dir, 8, 40, 64);
}

int nys_cmd_demo(int argc, char **argv) {
  const char *dir = "results/nystrom", *device = NULL, *frames_s = NULL, *samples_s = NULL,
             *size_s = NULL;
  const cli_option o[] = {{"out", "DIR", &dir, NULL, "output folder (default results/nystrom)"},
                          {"frames", "N", &frames_s, NULL, "spot positions (default 8)"},
                          {"samples", "N", &samples_s, NULL, "reciprocal samples (default 40)"},
                          {"size", "N", &size_s, NULL, "N x N surface points (default 64)"},
                          {"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"},
                          {0}};
  const cli_command cmd = {
      "nystrom demo",
      "[--out DIR] [--frames N] [--samples N] [--size N]",
      "A textured, heterogeneous synthetic slab (dipole transport between NxN surface points) "
      "reconstructed from a few dozen reciprocal samples spread over the surface and relit by a "
      "spot moving over it; each frame is written as reconstruction | truth | 10x difference.",
      NULL,
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = NULL;
  int frames = 8, ns = 40, size = 64;
  if (frames_s) COH_TRY(st, nys_cli_int("frames", frames_s, 1, 1000, &frames));
  if (size_s) COH_TRY(st, nys_cli_int("size", size_s, 8, 256, &size));
  if (samples_s) COH_TRY(st, nys_cli_int("samples", samples_s, 2, size * size, &ns));
  if ((rc = cli_open_context("nystrom demo", device, 0, &ctx))) return rc;
  st = nystrom_demo(ctx, dir, frames, ns, size);
cleanup:
  coh_ctx_destroy(&ctx);
  return st == COH_SUCCESS ? 0 : cli_report("nystrom demo", st);
}
