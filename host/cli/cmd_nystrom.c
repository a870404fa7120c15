/* coh nystrom: kernel Nyström light transport (include/coh/nystrom.h, docs/nystrom.md).
 *   estimate     the kernel gamma, e_r, e_s, g from sampled columns and rows (and a g sweep)
 *   reconstruct  T (or a block of it) streamed to .npy, optionally out of core, error vs a truth
 *   relight      B = T L for light vectors (npy) or light images (EXR/PNG) without forming T
 *   sample       sampled columns/rows (and the full matrix) from a synthetic generator
 *   adaptive     the adaptive sampling of Fig. 5.2 on a synthetic generator
 *   experiment   error against sample count and gamma (Fig. 5.4-5.6), table, JSON, plots
 *   demo         a synthetic slab from a few dozen samples, relit by a moving spot */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "cli/cmd_nystrom.h"

/* ---- estimate ------------------------------------------------------------------------------- */

static int verb_estimate(int argc, char **argv) {
  nys_cli_inputs in;
  memset(&in, 0, sizeof in);
  nys_cli_plan_args pa;
  memset(&pa, 0, sizeof pa);
  const char *sweep = NULL, *range = NULL;
  int json = 0;
  cli_option o[20];
  int k = 0;
  nys_cli_input_options(o, &k, &in);
  o[k++] = (cli_option){"bins", "N", &pa.bins, NULL, "histogram bins of e_s (default 1000)"};
  o[k++] = (cli_option){"x-floor", "X", &pa.x_floor, NULL, "floor on x in 1/f'(x) (1e-3)"};
  o[k++] = (cli_option){"gamma-range", "LO:HI", &range, NULL, "search interval (1e-3:1e3)"};
  o[k++] = (cli_option){"sweep", "N", &sweep, NULL, "also print g(gamma) at N log-spaced gammas"};
  o[k++] = (cli_option){"json", NULL, NULL, &json, "print JSON"};
  o[k] = (cli_option){0};
  const cli_command cmd = {
      "nystrom estimate",
      "--columns C.npy --col-index CI.npy (--rows R.npy --row-index RI.npy "
      "| --reciprocal) [--json]",
      "Estimate the light transport kernel f(x) = x^gamma from the sampled block A = T[I, J] "
      "(thesis eq. 5.7-5.9): golden-section search of g = e_r e_s over log(gamma).",
      "A is taken from the columns, C[I, :]. Entries are clamped at 0 and normalised by the "
      "block's largest entry.",
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_status st = COH_SUCCESS;
  coh_nystrom_options opt;
  float *a = NULL;
  int nsweep = 0;
  COH_TRY(st, nys_cli_plan_options(&pa, &opt));
  if (sweep) COH_TRY(st, nys_cli_int("sweep", sweep, 2, 10000, &nsweep));
  if (range) {
    char *end;
    opt.estimate.gamma_min = strtod(range, &end);
    opt.estimate.gamma_max = *end == ':' ? strtod(end + 1, &end) : -1;
    if (*end || !(opt.estimate.gamma_min > 0 && opt.estimate.gamma_max >= opt.estimate.gamma_min)) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--gamma-range '%s': expected LO:HI, 0 < LO <= HI",
                    range);
      goto cleanup;
    }
  }
  COH_TRY(st, nys_cli_inputs_load(&in, 0));
  const coh_nystrom_samples *s = &in.s;
  const int r = in.reciprocal ? s->c : s->r;
  const int *ri = in.reciprocal ? s->col_index : s->row_index;
  const size_t row_floats = (size_t)s->c * (size_t)s->channels;
  a = malloc(sizeof(float) * (size_t)r * row_floats);
  if (!a) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
    goto cleanup;
  }
  for (int i = 0; i < r; i++) {
    if (ri[i] < 0 || ri[i] >= s->m) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "row index %d (entry %d) outside [0, %d)", ri[i], i, s->m);
      goto cleanup;
    }
    memcpy(a + (size_t)i * row_floats, s->columns + (size_t)ri[i] * row_floats,
           row_floats * sizeof(float));
  }
  if (json) printf("{\"r\": %d, \"c\": %d, \"channels\": [", r, s->c);
  for (int ch = 0; ch < s->channels; ch++) {
    coh_nystrom_kernel_fit fit;
    COH_TRY(st, coh_nystrom_estimate_kernel(a, r, s->c, s->channels, ch, &opt.estimate, &fit));
    if (json)
      printf("%s{\"gamma\": %.9g, \"rank_factor\": %.9g, \"slope_factor\": %.9g, \"g\": %.9g, "
             "\"rank95\": %d, \"evaluations\": %d",
             ch ? ", " : "", fit.gamma, fit.rank_factor, fit.slope_factor, fit.objective,
             fit.rank95, fit.evaluations);
    else
      printf("channel %d: gamma %.6g  e_r %.6g  e_s %.6g  g %.6g  rank95 %d  (%d SVDs of %dx%d)\n",
             ch, fit.gamma, fit.rank_factor, fit.slope_factor, fit.objective, fit.rank95,
             fit.evaluations, r, s->c);
    if (nsweep) {
      if (json) printf(", \"sweep\": [");
      for (int i = 0; i < nsweep; i++) {
        double lg = log(opt.estimate.gamma_min) +
                    (log(opt.estimate.gamma_max) - log(opt.estimate.gamma_min)) * i / (nsweep - 1);
        double er, es;
        COH_TRY(st, coh_nystrom_objective(a, r, s->c, s->channels, ch, exp(lg), &opt.estimate, &er,
                                          &es));
        if (json) { /* e_s overflows to inf for large gamma on data with zeros: null */
          printf("%s[%.9g, %.9g, ", i ? ", " : "", exp(lg), er);
          printf(isfinite(es) ? "%.9g, " : "null, ", es);
          printf(isfinite(er * es) ? "%.9g]" : "null]", er * es);
        } else
          printf("  gamma %-12.6g e_r %-10.5g e_s %-12.5g g %.6g\n", exp(lg), er, es, er * es);
      }
      if (json) printf("]");
    }
    if (json) printf("}");
  }
  if (json) printf("]}\n");
cleanup:
  free(a);
  nys_cli_inputs_free(&in);
  return st == COH_SUCCESS ? 0 : cli_report("nystrom estimate", st);
}

/* ---- sample --------------------------------------------------------------------------------- */

/* The samples as EXR images and a manifest (the folder format of coh_nystrom_folder_open). */
static coh_status write_folder(const char *dir, const coh_nystrom_synthetic_info *gi,
                               const nys_cli_sampled *smp, int reciprocal) {
  const size_t nch = (size_t)gi->channels;
  float *img = malloc(sizeof(float) * (size_t)(gi->m > gi->n ? gi->m : gi->n) * nch);
  if (!img) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
  cli_text text;
  cli_text_open(&text);
  fprintf(text.stream, "{\"pixels\": [%d, %d], \"lights\": [%d, %d],\n \"columns\": [", gi->pixel_w,
          gi->pixel_h, gi->light_w, gi->light_h);
  coh_status st = COH_SUCCESS;
  char path[4096];
  for (int j = 0; j < smp->c && st == COH_SUCCESS; j++) {
    for (size_t i = 0; i < (size_t)gi->m; i++)
      for (size_t ch = 0; ch < nch; ch++)
        img[i * nch + ch] = smp->cols[(i * (size_t)smp->c + (size_t)j) * nch + ch];
    snprintf(path, sizeof path, "%s/col_%06d.exr", dir, smp->ci[j]);
    st = nys_cli_write_image(path, img, gi->pixel_w, gi->pixel_h, (int)nch, nch, 0.0);
    fprintf(text.stream, "%s\n  {\"index\": %d, \"image\": \"col_%06d.exr\"}", j ? "," : "",
            smp->ci[j], smp->ci[j]);
  }
  fprintf(text.stream, "]");
  if (!reciprocal) {
    fprintf(text.stream, ",\n \"rows\": [");
    for (int i = 0; i < smp->r && st == COH_SUCCESS; i++) {
      snprintf(path, sizeof path, "%s/row_%06d.exr", dir, smp->ri[i]);
      st = nys_cli_write_image(path, smp->rows + (size_t)i * (size_t)gi->n * nch, gi->light_w,
                               gi->light_h, (int)nch, nch, 0.0);
      fprintf(text.stream, "%s\n  {\"index\": %d, \"image\": \"row_%06d.exr\"}", i ? "," : "",
              smp->ri[i], smp->ri[i]);
    }
    fprintf(text.stream, "]");
  }
  fprintf(text.stream, "}\n");
  snprintf(path, sizeof path, "%s/manifest.json", dir);
  if (st == COH_SUCCESS)
    st = (coh_status)cli_text_save(&text, path);
  else {
    fclose(text.stream);
    free(text.data);
  }
  free(img);
  return st;
}

static int verb_sample(int argc, char **argv) {
  const char *spec = NULL, *ncols = NULL, *nrows = NULL, *seed = NULL, *dir = NULL, *format = NULL,
             *pattern_s = NULL;
  int reciprocal = 0, truth = 0, force = 0;
  const cli_option o[] = {
      {"synthetic", "SPEC", &spec, NULL, "generator, e.g. dipole:pixels=64x64,lights=32x32"},
      {"columns", "N", &ncols, NULL, "sampled columns (default 50)"},
      {"rows", "N", &nrows, NULL, "sampled rows (default: as many as columns)"},
      {"reciprocal", NULL, NULL, &reciprocal, "rows at the column indices (no rows written)"},
      {"seed", "S", &seed, NULL, "random index order (default 1)"},
      {"pattern", "cvt|random|colocated|spread", &pattern_s, NULL,
       "cvt (default): spread lights relaxed into a centroidal Voronoi tessellation, rows "
       "colocated; random: independent random rows and columns (the thesis' validation); "
       "colocated: rows at the pixels nearest the sampled lights; spread: farthest-point lights"},
      {"truth", NULL, NULL, &truth, "also write the full matrix truth.npy"},
      {"force", NULL, NULL, &force, "write a truth larger than 4 GiB"},
      {"out-dir", "DIR", &dir, NULL, "folder for the .npy files (created)"},
      {"format", "npy|exr", &format, NULL,
       "exr: one EXR image per sample and manifest.json instead of columns/rows .npy"},
      {0}};
  const cli_command cmd = {
      "nystrom sample",
      "--synthetic SPEC --out-dir DIR [--columns N] [--rows N] [--truth]",
      "Sample columns and rows of a synthetic light transport matrix into DIR: columns.npy, "
      "col_index.npy, rows.npy, row_index.npy (and truth.npy), for reconstruct and relight.",
      "SPEC kinds (include/coh/nystrom.h): dipole:pixels=WxH,lights=WxH,spacing=MM,sigma_a=A[/A/A],"
      "sigma_s=S[/S/S],eta=E,texture=C,hetero=H,noise=N,mnoise=M,seed=S and "
      "lowrank:m=M,n=N,k=K,p=P,sym=0|1,noise=N,mnoise=M,seed=S.",
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_status st = COH_SUCCESS;
  coh_nystrom_synthetic *gen = NULL;
  nys_cli_sampled smp;
  memset(&smp, 0, sizeof smp);
  float *t = NULL;
  int c = 50, r = -1, sd = 1;
  char path[4096];
  coh_output_dir *staged = NULL; /* all the files or none */
  const char *into = NULL;
  if (!spec || !dir) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--synthetic and --out-dir are required");
    goto cleanup;
  }
  COH_TRY(st, coh_nystrom_synthetic_create(spec, &gen));
  const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
  if (ncols) COH_TRY(st, nys_cli_int("columns", ncols, 1, gi->n, &c));
  if (nrows) COH_TRY(st, nys_cli_int("rows", nrows, 1, gi->m, &r));
  if (seed) COH_TRY(st, nys_cli_int("seed", seed, 0, 2147483647, &sd));
  if (r < 0) r = c < gi->m ? c : gi->m;
  const double truth_bytes = 4.0 * gi->m * (double)gi->n * gi->channels;
  if (truth && truth_bytes > NYS_CLI_FORCE_BYTES && !force) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "truth.npy would take %.2f GiB; pass --force",
                  truth_bytes / 1073741824.0);
    goto cleanup;
  }
  const int exr = format && !strcmp(format, "exr");
  if (format && !exr && strcmp(format, "npy") != 0) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--format '%s': npy or exr", format);
    goto cleanup;
  }
  coh_nystrom_pattern pattern = COH_NYSTROM_PATTERN_CVT;
  COH_TRY(st, nys_cli_pattern_parse(pattern_s, &pattern));
  COH_TRY(st, nys_cli_sample_pattern(gen, c, r, reciprocal, pattern, (unsigned)sd, &smp));
  COH_TRY(st, coh_output_dir_open(dir, &staged));
  into = coh_output_dir_path(staged);
  if (exr) {
    COH_TRY(st, write_folder(into, gi, &smp, reciprocal));
    goto truth_part;
  }
  snprintf(path, sizeof path, "%s/columns.npy", into);
  COH_TRY(st, nys_cli_write_f32(path, smp.cols, (size_t)gi->m, (size_t)c, (size_t)gi->channels));
  snprintf(path, sizeof path, "%s/col_index.npy", into);
  COH_TRY(st, nys_cli_write_i32(path, smp.ci, (size_t)c));
  if (!reciprocal) {
    snprintf(path, sizeof path, "%s/rows.npy", into);
    COH_TRY(st, nys_cli_write_f32(path, smp.rows, (size_t)r, (size_t)gi->n, (size_t)gi->channels));
    snprintf(path, sizeof path, "%s/row_index.npy", into);
    COH_TRY(st, nys_cli_write_i32(path, smp.ri, (size_t)r));
  }
truth_part:
  if (truth) {
    /* Row blocks through the streaming writer: the truth is never held whole. */
    coh_nystrom_npy_writer *w = NULL;
    snprintf(path, sizeof path, "%s/truth.npy", into);
    COH_TRY(st, coh_nystrom_npy_create(path, gi->m, gi->n, gi->channels, &w));
    const int rows_per = (int)fmax(1.0, (4 << 20) / (4.0 * gi->n * gi->channels));
    t = malloc(sizeof(float) * (size_t)rows_per * (size_t)gi->n * (size_t)gi->channels);
    if (!t) {
      coh_nystrom_npy_abort(&w);
      st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
      goto cleanup;
    }
    for (int i0 = 0; i0 < gi->m && st == COH_SUCCESS; i0 += rows_per) {
      const int count = gi->m - i0 < rows_per ? gi->m - i0 : rows_per;
      st = coh_nystrom_synthetic_block(gen, i0, count, 0, gi->n, t);
      if (st == COH_SUCCESS) st = coh_nystrom_npy_write_rows(w, i0, count, t);
    }
    if (st == COH_SUCCESS)
      st = coh_nystrom_npy_commit(&w);
    else
      coh_nystrom_npy_abort(&w);
    if (st != COH_SUCCESS) goto cleanup;
  }
  COH_TRY(st, coh_output_dir_finish(&staged, st));
  printf("%s: T is %d x %d (%d channel%s; pixels %dx%d, lights %dx%d%s), %d columns, %d rows%s "
         "-> %s\n",
         spec, gi->m, gi->n, gi->channels, gi->channels > 1 ? "s" : "", gi->pixel_w, gi->pixel_h,
         gi->light_w, gi->light_h, gi->symmetric ? ", symmetric" : "", c, reciprocal ? c : r,
         reciprocal ? " (reciprocal)" : "", dir);
cleanup:
  coh_output_dir_abort(&staged);
  free(t);
  nys_cli_sampled_free(&smp);
  coh_nystrom_synthetic_destroy(&gen);
  return st == COH_SUCCESS ? 0 : cli_report("nystrom sample", st);
}

/* ---- adaptive ------------------------------------------------------------------------------- */

typedef struct sampler_shape {
  int m, n, channels, symmetric;
} sampler_shape;

static int verb_adaptive(int argc, char **argv) {
  const char *spec = NULL, *batch = NULL, *eps = NULL, *maxs = NULL, *seed = NULL, *dir = NULL,
             *folder = NULL, *pattern_s = NULL, *stop_s = NULL, *safety = NULL;
  int reciprocal = 0, json = 0;
  const cli_option o[] = {
      {"synthetic", "SPEC", &spec, NULL, "the sampler: a synthetic generator (see sample)"},
      {"folder", "DIR", &folder, NULL, "or: the images a manifest lists (they are the candidates)"},
      {"batch", "N", &batch, NULL, "columns and rows per step (default 10)"},
      {"epsilon", "E", &eps, NULL,
       "stop when the estimated error (heldout) or e_r / min(r, c) (rank) < E (default 0.05)"},
      {"stop", "heldout|rank", &stop_s, NULL,
       "heldout (default): the safety x the plan's held-out error; rank: the thesis' e_r rule"},
      {"safety", "F", &safety, NULL, "factor on the held-out estimate (default 0.6, calibrated)"},
      {"max-samples", "N", &maxs, NULL, "give up at N columns (default 300)"},
      {"reciprocal", NULL, NULL, &reciprocal, "rows at the column indices"},
      {"seed", "S", &seed, NULL, "random index order (default 1)"},
      {"pattern", "cvt|random|colocated|spread", &pattern_s, NULL,
       "draw order with --synthetic (as sample --pattern; default cvt; --folder: random)"},
      {"out-dir", "DIR", &dir, NULL, "write the gathered samples there (as sample does)"},
      {"json", NULL, NULL, &json, "print JSON"},
      {0}};
  const cli_command cmd = {"nystrom adaptive",
                           "--synthetic SPEC [options]",
                           "The adaptive sampling of thesis Fig. 5.2: batches of columns and rows "
                           "until the estimated error is below --epsilon (by default the held-out "
                           "error; --stop rank: the thesis' rank factor against the sample count).",
                           NULL,
                           o,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_status st = COH_SUCCESS;
  coh_nystrom_synthetic *gen = NULL;
  coh_nystrom_folder *fold = NULL;
  coh_nystrom_adaptive_result res;
  memset(&res, 0, sizeof res);
  coh_nystrom_adaptive_options ao;
  coh_nystrom_adaptive_defaults(&ao);
  int sd = 1;
  char path[4096];
  coh_output_dir *staged = NULL; /* all the files or none */
  if (!spec == !folder) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "give one sampler: --synthetic SPEC or --folder DIR");
    goto cleanup;
  }
  /* The sampler's shape: a generator, or a folder whose listed images are the candidates. */
  sampler_shape shape;
  coh_nystrom_fetch_fn fetch;
  void *user;
  if (spec) {
    COH_TRY(st, coh_nystrom_synthetic_create(spec, &gen));
    const coh_nystrom_synthetic_info *gi = coh_nystrom_synthetic_get_info(gen);
    shape.m = gi->m;
    shape.n = gi->n;
    shape.channels = gi->channels;
    shape.symmetric = gi->symmetric;
    fetch = coh_nystrom_synthetic_fetch;
    user = gen;
    ao.pixel_w = gi->pixel_w;
    ao.pixel_h = gi->pixel_h;
    ao.light_w = gi->light_w;
    ao.light_h = gi->light_h;
  } else {
    COH_TRY(st, coh_nystrom_folder_open(folder, &fold));
    const coh_nystrom_folder_info *fi = coh_nystrom_folder_get_info(fold);
    shape.m = fi->m;
    shape.n = fi->n;
    shape.channels = fi->channels;
    shape.symmetric = fi->m == fi->n;
    ao.col_candidates = fi->col_index;
    ao.col_candidate_count = fi->c;
    ao.row_candidates = fi->row_index;
    ao.row_candidate_count = fi->r;
    if (!fi->row_index) reciprocal = 1;
    fetch = coh_nystrom_folder_fetch;
    user = fold;
  }
  if (batch) COH_TRY(st, nys_cli_int("batch", batch, 1, shape.n, &ao.batch));
  if (eps) COH_TRY(st, nys_cli_double("epsilon", eps, 1e-9, 1, &ao.epsilon));
  if (maxs) COH_TRY(st, nys_cli_int("max-samples", maxs, 1, shape.n, &ao.max_samples));
  if (seed) COH_TRY(st, nys_cli_int("seed", seed, 0, 2147483647, &sd));
  ao.seed = (uint32_t)sd;
  ao.reciprocal = reciprocal;
  COH_TRY(st, nys_cli_pattern_parse(pattern_s, &ao.pattern));
  if (folder && !pattern_s) ao.pattern = COH_NYSTROM_PATTERN_RANDOM; /* the folder's candidates */
  if (safety) COH_TRY(st, nys_cli_double("safety", safety, 1e-3, 1e3, &ao.safety));
  if (stop_s && !strcmp(stop_s, "rank"))
    ao.stop = COH_NYSTROM_STOP_RANK_FACTOR;
  else if (stop_s && strcmp(stop_s, "heldout") != 0) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--stop '%s': heldout or rank", stop_s);
    goto cleanup;
  }
  if (reciprocal && !shape.symmetric) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--reciprocal needs pixels == lights");
    goto cleanup;
  }
  COH_TRY(st, coh_nystrom_adaptive_run(shape.m, shape.n, shape.channels, fetch, user, &ao, &res));
  const sampler_shape *gi = &shape;
  if (json)
    printf("{\"converged\": %s, \"exhausted\": %s, \"samples\": %d, \"stop\": \"%s\", "
           "\"epsilon\": %.9g, \"safety\": %.9g, \"pattern\": \"%s\", \"steps\": [",
           res.converged ? "true" : "false", res.exhausted ? "true" : "false", res.c,
           ao.stop == COH_NYSTROM_STOP_HELDOUT ? "heldout" : "rank", ao.epsilon, ao.safety,
           coh_nystrom_pattern_name(ao.pattern));
  for (int s = 0; s < res.steps; s++) {
    const coh_nystrom_adaptive_step *h = &res.history[s];
    if (json) {
      printf("%s{\"r\": %d, \"c\": %d, \"ratio\": %.9g", s ? ", " : "", h->r, h->c, h->ratio);
      nys_cli_json_doubles(stdout, "cv_error", &h->cv_error, 1);
      nys_cli_json_doubles(stdout, "estimate", &h->estimate, 1);
      nys_cli_json_doubles(stdout, "gamma", h->gamma, gi->channels);
      nys_cli_json_doubles(stdout, "rank_factor", h->rank_factor, gi->channels);
      nys_cli_json_ints(stdout, "rank95", h->rank95, gi->channels);
      printf("}");
    } else {
      printf("step %2d: r %3d c %3d  gamma %.4g  e_r %.4g  rank95 %d  e_r/min(r,c) %.4f  "
             "estimated error %.4g\n",
             s + 1, h->r, h->c, h->gamma[0], h->rank_factor[0], h->rank95[0], h->ratio,
             h->estimate);
    }
  }
  if (json)
    printf("]}\n");
  else
    printf("%s after %d samples (epsilon %g)\n",
           res.converged   ? "converged"
           : res.exhausted ? "candidates exhausted"
                           : "gave up",
           res.c, ao.epsilon);
  if (dir) {
    COH_TRY(st, coh_output_dir_open(dir, &staged));
    const char *into = coh_output_dir_path(staged);
    snprintf(path, sizeof path, "%s/columns.npy", into);
    COH_TRY(st, nys_cli_write_f32(path, res.columns, (size_t)gi->m, (size_t)res.c,
                                  (size_t)gi->channels));
    snprintf(path, sizeof path, "%s/col_index.npy", into);
    COH_TRY(st, nys_cli_write_i32(path, res.col_index, (size_t)res.c));
    if (res.rows) {
      snprintf(path, sizeof path, "%s/rows.npy", into);
      COH_TRY(st, nys_cli_write_f32(path, res.rows, (size_t)res.r, (size_t)gi->n,
                                    (size_t)gi->channels));
      snprintf(path, sizeof path, "%s/row_index.npy", into);
      COH_TRY(st, nys_cli_write_i32(path, res.row_index, (size_t)res.r));
    }
    COH_TRY(st, coh_output_dir_finish(&staged, st));
  }
cleanup:
  coh_output_dir_abort(&staged);
  coh_nystrom_adaptive_free(&res);
  coh_nystrom_synthetic_destroy(&gen);
  coh_nystrom_folder_close(&fold);
  return st == COH_SUCCESS ? 0 : cli_report("nystrom adaptive", st);
}

/* ---- dispatch ------------------------------------------------------------------------------- */

typedef struct verb {
  const char *name;
  int (*run)(int argc, char **argv);
  const char *summary;
} verb;

static const verb verbs[] = {
    {"estimate", verb_estimate, "the kernel gamma, e_r, e_s and g from the sampled block"},
    {"reconstruct", nys_cmd_reconstruct, "T (or a block) streamed to .npy; out of core; errors"},
    {"relight", nys_cmd_relight, "b = T l for light vectors or light images, T never formed"},
    {"sample", verb_sample, "columns and rows (and the truth) of a synthetic generator"},
    {"adaptive", verb_adaptive, "adaptive sampling (Fig. 5.2) on a synthetic generator"},
    {"experiment", nys_cmd_experiment, "error vs samples and vs gamma (Fig. 5.4-5.6), plots"},
    {"demo", nys_cmd_demo, "a synthetic slab from a few dozen samples, relit by a moving spot"},
};

static void usage(FILE *f) {
  fprintf(f, "usage: coh nystrom VERB [options]\n\n"
             "Kernel Nystrom reconstruction of light transport matrices from sampled columns and "
             "rows (thesis ch.5).\n\nverbs:\n");
  for (size_t i = 0; i < sizeof verbs / sizeof verbs[0]; i++)
    fprintf(f, "  %-12s %s\n", verbs[i].name, verbs[i].summary);
  fprintf(f, "  %-12s %s\n", "--help", "show this help and exit");
  fprintf(f, "\n'coh nystrom VERB --help' describes a verb's options. Exit codes: 0 success, 2 bad "
             "usage or input, 3 device or runtime failure.\n");
}

int cmd_nystrom(int argc, char **argv) {
  if (argc < 1) {
    usage(stderr);
    return 2;
  }
  if (!strcmp(argv[0], "--help") || !strcmp(argv[0], "-h") || !strcmp(argv[0], "help")) {
    usage(stdout);
    return 0;
  }
  for (size_t i = 0; i < sizeof verbs / sizeof verbs[0]; i++)
    if (!strcmp(argv[0], verbs[i].name)) return verbs[i].run(argc - 1, argv + 1);
  fprintf(stderr, "coh nystrom: unknown verb '%s' (coh nystrom --help lists them)\n", argv[0]);
  return 2;
}
