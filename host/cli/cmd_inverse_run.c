/* coh inverse: the acquisition of every channel, the BSSRDF error of synthetic runs, the outputs
 * and the report. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/cmd_inverse.h"
#include "core/error.h" /* COH_TRY only: the CLI links the public library */

typedef struct tracker {
  coh_ctx *ctx;
  const inverse_args *a;
  const inverse_experiment *e;
  coh_inverse_bssrdf *reference; /* synthetic: the true R_d, rendered once per channel */
  float *kappa, *mu;             /* scratch for E along the run */
  double track_seconds;          /* spent on E along the run (excluded from the reported times) */
  double e_initial, e_half_seconds;
  int e_half_iteration;
  cli_text history; /* JSON rows [stage, iteration, seconds, f, E or null] */
  int rows;
} tracker;

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void on_progress(void *user, const coh_inverse_progress *p) {
  tracker *t = user;
  const double seconds = p->seconds - t->track_seconds;
  double E = NAN;
  if (t->e->synthetic && t->e->track_e && p->stage == 1 && p->iteration % t->e->track_e == 0) {
    const double t0 = now();
    if (t->e_initial <= 0.0) { /* the homogeneous fit's E, once */
      const size_t n = coh_grid_nodes(&t->e->grid);
      for (size_t q = 0; q < n; q++) {
        t->mu[q] = (float)p->sigma_a_homogeneous;
        t->kappa[q] = (float)(1.0 / (3.0 * (p->sigma_a_homogeneous + p->sigma_s_homogeneous)));
      }
      if (coh_inverse_bssrdf_compare(t->reference, t->kappa, t->mu, &t->e_initial) != COH_SUCCESS)
        t->e_initial = 0.0;
    }
    coh_inverse_material(coh_grid_nodes(&t->e->grid), p->x, t->kappa, t->mu);
    if (coh_inverse_bssrdf_compare(t->reference, t->kappa, t->mu, &E) != COH_SUCCESS) E = NAN;
    t->track_seconds += now() - t0;
    if (t->e_half_seconds < 0.0 && t->e_initial > 0.0 && E < 0.5 * t->e_initial) {
      t->e_half_seconds = seconds;
      t->e_half_iteration = p->iteration;
    }
  }
  if (t->history.stream) {
    fprintf(t->history.stream, "%s[%d, %d, %.3f, %.6e, ", t->rows++ ? ", " : "", p->stage,
            p->iteration, seconds, p->f);
    if (isfinite(E))
      fprintf(t->history.stream, "%.6e]", E);
    else
      fprintf(t->history.stream, "null]");
  }
  FILE *log = t->a->log ? t->a->log : stderr;
  if (!t->a->quiet) {
    fprintf(log, "  %s %3d: f %.4e (misfit %.4e)  %.1f s", p->stage ? "iteration" : "homog.   ",
            p->iteration, p->f, p->misfit, seconds);
    if (isfinite(E)) fprintf(log, "  E %.4e", E);
    fputc('\n', log);
    fflush(log);
  }
}

/* A strip of front-layer (k = 0) slices, one row per quantity: sigma_s' and sigma_a of truth,
 * homogeneous fit and recovery (synthetic), each row scaled to the truth's range. */
static coh_status picture(const char *path, const coh_grid *g, const float *const *kappa,
                          const float *const *mu, int columns) {
  const int s = g->ny < 120 ? 120 / g->ny + 1 : 1; /* nearest-neighbour magnification */
  const int gap = 4, cw = s * g->nx, chh = s * g->ny;
  const int w = columns * (cw + gap) - gap, h = 2 * (chh + gap) - gap;
  coh_image img;
  coh_status st = coh_image_alloc(&img, w, h, 3);
  if (st != COH_SUCCESS) return st;
  for (size_t q = 0; q < (size_t)w * h * 3; q++)
    img.pixels[q] = 1.0f;
  const size_t nf = (size_t)g->nx * g->ny;
  for (int row = 0; row < 2; row++) {
    double lo = INFINITY, hi = -INFINITY;
    for (size_t q = 0; q < nf; q++) { /* the first column's range */
      const double sa = mu[0][q], ss = 1.0 / (3.0 * kappa[0][q]) - sa, v = row ? sa : ss;
      lo = fmin(lo, v);
      hi = fmax(hi, v);
    }
    if (!(hi > lo)) hi = lo + 1.0;
    for (int c = 0; c < columns; c++)
      for (int y = 0; y < chh; y++)
        for (int x = 0; x < cw; x++) {
          const size_t q = (size_t)(x / s) + (size_t)g->nx * (size_t)(y / s);
          const double sa = mu[c][q], ss = 1.0 / (3.0 * kappa[c][q]) - sa;
          const double v = fmin(fmax(((row ? sa : ss) - lo) / (hi - lo), 0.0), 1.0);
          float *px =
              img.pixels + 3 * ((size_t)(row * (chh + gap) + y) * w + (size_t)(c * (cw + gap) + x));
          px[0] = (float)v; /* a warm ramp: black, red, yellow, white */
          px[1] = (float)fmin(fmax(2.0 * v - 0.5, 0.0), 1.0);
          px[2] = (float)fmin(fmax(3.0 * v - 2.0, 0.0), 1.0);
        }
  }
  st = coh_image_write(path, &img, 0);
  coh_image_free(&img);
  return st;
}

static coh_status write_volume(const char *path, const coh_grid *g, int channels,
                               const float *planar) {
  const size_t n = coh_grid_nodes(g);
  coh_array arr;
  const size_t shape[4] = {(size_t)g->nz, (size_t)g->ny, (size_t)g->nx, (size_t)channels};
  coh_status st = coh_array_alloc(&arr, COH_DTYPE_F32, channels > 1 ? 4 : 3, shape);
  if (st != COH_SUCCESS) return st;
  float *out = arr.data;
  for (size_t p = 0; p < n; p++)
    for (int c = 0; c < channels; c++)
      out[p * channels + c] = planar[(size_t)c * n + p];
  st = coh_npy_write(path, &arr);
  coh_array_free(&arr);
  return st;
}

static void json_report(FILE *out, const coh_inverse_report *r, const tracker *t, double e_final,
                        const inverse_experiment *e, const char *device) {
  const coh_inverse_stats *s = &r->stats;
  fprintf(out,
          "{\"device\": \"%s\", \"grid\": [%d, %d, %d], \"spacing\": [%g, %g, %g], \"C\": %.8g, "
          "\"setup\": \"%s\", \"measurements\": %d, \"lambda\": %g, \"store_fields\": %s, "
          "\"iterations\": %d, \"homogeneous_iterations\": %d, \"stop\": \"%s\", "
          "\"resumed\": %s, \"objective_initial\": %.6e, \"objective_homogeneous\": %.6e, "
          "\"objective_final\": %.6e, \"misfit_final\": %.6e, "
          "\"sigma_a_homogeneous\": %.6g, \"sigma_s_homogeneous\": %.6g, ",
          device, e->grid.nx, e->grid.ny, e->grid.nz, e->grid.hx, e->grid.hy, e->grid.hz, e->C,
          e->ms.lit_face == COH_DIFFUSION_BACK ? "back" : "front", e->ms.count, e->options.lambda,
          e->options.store_fields ? "true" : "false", r->iterations, r->homogeneous_iterations,
          coh_ncg_stop_name((coh_ncg_stop)r->stop), r->resumed ? "true" : "false",
          r->objective_initial, r->objective_homogeneous, r->objective_final, r->misfit_final,
          r->sigma_a_homogeneous, r->sigma_s_homogeneous);
  if (e->synthetic) {
    fprintf(out, "\"lights\": %d, \"noise\": %g, \"E_initial\": %.6e, \"E_final\": %.6e, ",
            e->lights, e->noise, t->e_initial, e_final);
    if (t->e_half_seconds >= 0.0)
      fprintf(out, "\"E_half_seconds\": %.3f, \"E_half_iteration\": %d, ", t->e_half_seconds,
              t->e_half_iteration);
  }
  fprintf(out,
          "\"seconds\": %.3f, \"gradient_seconds\": %.3f, \"adjoint_solve_seconds\": %.3f, "
          "\"forward_solve_seconds\": %.3f, \"evaluations\": %ld, \"gradients\": %ld, "
          "\"forward_solves\": %ld, \"adjoint_solves\": %ld, \"cycles\": %ld, "
          "\"reused_fields\": %ld, \"device_bytes\": %zu, \"field_bytes\": %zu",
          r->seconds - t->track_seconds, s->gradient_seconds, s->adjoint_seconds,
          s->forward_seconds, s->evaluations, s->gradients, s->forward_solves, s->adjoint_solves,
          s->cycles, s->reused_fields, s->device_bytes, s->field_bytes);
}

coh_status inverse_run(coh_ctx *ctx, const inverse_args *a, inverse_experiment *e) {
  const coh_grid *g = &e->grid;
  const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
  const int channels = e->ms.channels;
  const size_t per = (size_t)e->ms.count * nf;
  coh_status st = COH_SUCCESS;
  float *kappa = calloc((size_t)channels * n, sizeof *kappa);
  float *mu = calloc((size_t)channels * n, sizeof *mu);
  float *hk = malloc(n * sizeof *hk), *hm = malloc(n * sizeof *hm);
  double *x = malloc(2 * n * sizeof *x);
  tracker t = {.ctx = ctx,
               .a = a,
               .e = e,
               .reference = NULL,
               .kappa = malloc(n * sizeof(float)),
               .mu = malloc(n * sizeof(float)),
               .e_half_seconds = -1.0,
               .e_half_iteration = -1};
  cli_text out;
  cli_text_open(&out);
  if (!kappa || !mu || !hk || !hm || !x || !t.kappa || !t.mu || !out.stream) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "coh inverse: out of memory");
    goto cleanup;
  }
  FILE *log = a->log ? a->log : stderr;
  if (!a->quiet)
    fprintf(log, "coh inverse: %dx%dx%d grid, %d measurement%s (%s-lit), %d channel%s on %s\n",
            g->nx, g->ny, g->nz, e->ms.count, e->ms.count == 1 ? "" : "s",
            e->ms.lit_face == COH_DIFFUSION_BACK ? "back" : "front", channels,
            channels == 1 ? "" : "s", coh_ctx_device(ctx)->id);
  fprintf(out.stream, "%s", channels > 1 ? "{\"channels\": [" : "");
  for (int c = 0; c < channels && st == COH_SUCCESS; c++) {
    const coh_inverse_data d = {*g,
                                e->C,
                                e->ms.lit_face,
                                e->ms.count,
                                e->ms.light + (size_t)c * per,
                                e->ms.radiance + (size_t)c * per,
                                e->ms.mask};
    coh_inverse_problem *p = NULL;
    coh_inverse_bssrdf_destroy(&t.reference);
    if (e->synthetic)
      COH_TRY(st, coh_inverse_bssrdf_create(ctx, g, e->C, e->truth_kappa, e->truth_mu, e->e_sources,
                                            &t.reference));
    COH_TRY(st, coh_inverse_problem_create(ctx, &d, &e->options, &p));
    char ckpt[4096];
    coh_inverse_acquire_options ao = e->acquire;
    if (ao.checkpoint && channels > 1) {
      snprintf(ckpt, sizeof ckpt, "%s.c%d", ao.checkpoint, c);
      ao.checkpoint = ckpt;
    }
    ao.progress = on_progress;
    ao.user = &t;
    t.track_seconds = 0.0;
    t.e_half_seconds = -1.0;
    t.e_initial = 0.0;
    t.rows = 0;
    cli_text_open(&t.history);
    coh_inverse_report rep;
    st = coh_inverse_acquire(p, &ao, x, &rep);
    coh_inverse_problem_destroy(&p);
    if (st != COH_SUCCESS) break; /* the cleanup closes the history */
    coh_inverse_material(n, x, kappa + (size_t)c * n, mu + (size_t)c * n);
    double e_final = 0.0;
    if (e->synthetic) {
      for (size_t q = 0; q < n; q++) {
        hm[q] = (float)rep.sigma_a_homogeneous;
        hk[q] = (float)(1.0 / (3.0 * (rep.sigma_a_homogeneous + rep.sigma_s_homogeneous)));
      }
      if (t.e_initial <= 0.0) /* not tracked along the run */
        COH_TRY(st, coh_inverse_bssrdf_compare(t.reference, hk, hm, &t.e_initial));
      COH_TRY(st, coh_inverse_bssrdf_compare(t.reference, kappa + (size_t)c * n, mu + (size_t)c * n,
                                             &e_final));
    }
    if (!a->quiet)
      fprintf(log,
              "channel %d: %s after %d iterations (homogeneous fit: sigma_a %.4g, sigma_s' %.4g "
              "/mm in %d): f %.4e -> %.4e -> %.4e, %.1f s%s",
              c, coh_ncg_stop_name((coh_ncg_stop)rep.stop), rep.iterations, rep.sigma_a_homogeneous,
              rep.sigma_s_homogeneous, rep.homogeneous_iterations, rep.objective_initial,
              rep.objective_homogeneous, rep.objective_final, rep.seconds - t.track_seconds,
              e->synthetic ? "" : "\n");
    if (!a->quiet && e->synthetic)
      fprintf(log, ", E %.4e -> %.4e (%.3f of the homogeneous fit's)\n", t.e_initial, e_final,
              t.e_initial > 0 ? e_final / t.e_initial : 0.0);
    fflush(t.history.stream);
    fprintf(out.stream, "%s", c ? ", " : "");
    json_report(out.stream, &rep, &t, e_final, e, coh_ctx_device(ctx)->id);
    fprintf(out.stream, ", \"history\": [%s]}", t.history.data ? t.history.data : "");
    fclose(t.history.stream);
    free(t.history.data);
    t.history.stream = NULL;
    t.history.data = NULL;
  }
  if (st != COH_SUCCESS) goto cleanup;
  fprintf(out.stream, "%s\n", channels > 1 ? "]}" : "");
  COH_TRY(st, coh_output_set_begin()); /* every output or none */
  if (a->out_kappa) COH_TRY(st, write_volume(a->out_kappa, g, channels, kappa));
  if (a->out_mu) COH_TRY(st, write_volume(a->out_mu, g, channels, mu));
  if (a->out_picture) {
    const float *ks[3] = {e->synthetic ? e->truth_kappa : kappa, hk, kappa};
    const float *ms[3] = {e->synthetic ? e->truth_mu : mu, hm, mu};
    COH_TRY(st, picture(a->out_picture, g, ks, ms, e->synthetic ? 3 : 1));
  }
  COH_TRY(st, coh_output_set_finish(st));
  if (a->json) {
    fflush(out.stream);
    fputs(out.data, stdout);
  }
cleanup:
  st = coh_output_set_finish(st); /* after a failure: removes what the set holds */
  coh_inverse_bssrdf_destroy(&t.reference);
  if (t.history.stream) fclose(t.history.stream);
  free(t.history.data);
  if (out.stream) fclose(out.stream);
  free(out.data);
  free(kappa);
  free(mu);
  free(hk);
  free(hm);
  free(x);
  free(t.kappa);
  free(t.mu);
  return st;
}
