/* bench_inverse: the cost of the adjoint gradient against forward solves, and the experiment of
 * thesis §6.3.5 (Fig. 6.3): the BSSRDF error E of volumes recovered from n x n separately lit
 * regions, n = 1..N, back- and front-lit, with the time of each run and a PNG plot.
 *
 * Each run of the table is `coh inverse --synthetic ... --json` (this build's program), with a
 * checkpoint per run and its JSON kept under the results folder: an interrupted benchmark resumes
 * the run it was in and skips the finished ones. --quick: a small grid and n <= 3, minutes.
 *
 * usage: bench_inverse [--quick] [--device D] [--grid NXxNYxNZ] [--spacing H] [--n-max N]
 *                      [--max-iter N] [--setups back,front] [--out DIR] */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli_plot.h"
#include "coh/coh.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int die(const char *what) {
  fprintf(stderr, "bench_inverse: %s: %s\n", what, coh_last_error());
  return 3;
}

/* ---- 1. the gradient against M forward solves (library calls) ------------------------------ */

typedef struct cost {
  double forward_cold, forward_warm, gradient, gradient_warm, gradient_recompute;
  size_t bytes_store, bytes_recompute, fields_store;
} cost;

static double timed(coh_inverse_problem *p, const double *x, double *grad, coh_status *st) {
  double f = 0.0, t0 = now();
  if (*st == COH_SUCCESS) *st = coh_inverse_objective(p, x, &f, grad);
  return now() - t0;
}

static coh_status gradient_cost(coh_ctx *ctx, const coh_grid *g, double C, cost *c) {
  const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
  const int lights = 4, M = lights * lights;
  float *sa = malloc(n * sizeof *sa), *ss = malloc(n * sizeof *ss);
  float *kappa = malloc(n * sizeof *kappa), *mu = malloc(n * sizeof *mu);
  float *light = malloc((size_t)M * nf * sizeof *light), *rad = malloc((size_t)M * nf * 4);
  double *x = malloc(2 * n * sizeof *x), *grad = malloc(2 * n * sizeof *grad);
  coh_inverse_problem *p = NULL, *q = NULL;
  coh_status st =
      sa && ss && kappa && mu && light && rad && x && grad ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  if (st == COH_SUCCESS) {
    coh_inverse_synthetic_volume(g, sa, ss);
    coh_inverse_parameters(n, sa, ss, x);
    coh_inverse_material(n, x, kappa, mu);
    st = coh_inverse_region_lights(g, lights, light);
  }
  if (st == COH_SUCCESS)
    st = coh_inverse_render(ctx, g, C, 1.0, COH_DIFFUSION_BACK, kappa, mu, M, light, rad);
  const coh_inverse_data d = {*g, C, COH_DIFFUSION_BACK, M, light, rad, NULL};
  coh_inverse_options o = coh_inverse_defaults();
  if (st == COH_SUCCESS) st = coh_inverse_problem_create(ctx, &d, &o, &p);
  o.store_fields = 0;
  if (st == COH_SUCCESS) st = coh_inverse_problem_create(ctx, &d, &o, &q);
  /* Kernel builds are not solve time (the diffusion benchmark reports them apart): one gradient
   * on a throwaway problem compiles every kernel first. */
  if (st == COH_SUCCESS) {
    coh_inverse_problem *warmup = NULL;
    st = coh_inverse_problem_create(ctx, &d, &o, &warmup);
    (void)timed(warmup, x, grad, &st);
    coh_inverse_problem_destroy(&warmup);
  }
  for (size_t k = 0; k < 2 * n && st == COH_SUCCESS; k++) /* a point off the truth */
    x[k] += 0.2 * sin(0.37 * (double)k);
  c->forward_cold = timed(p, x, NULL, &st);
  for (size_t k = 0; k < 2 * n; k++)
    x[k] -= 0.01; /* a line-search step: warm from the first point's fields */
  c->forward_warm = timed(p, x, NULL, &st);
  c->gradient = timed(p, x, grad, &st); /* at the best point: reuses its fields */
  for (size_t k = 0; k < 2 * n; k++)
    x[k] -= 0.01;
  (void)timed(p, x, NULL, &st);
  c->gradient_warm = timed(p, x, grad, &st); /* the adjoint solves warm too */
  c->gradient_recompute = timed(q, x, grad, &st);
  coh_inverse_stats s;
  coh_inverse_get_stats(p, &s);
  c->bytes_store = s.device_bytes;
  c->fields_store = s.field_bytes;
  coh_inverse_get_stats(q, &s);
  c->bytes_recompute = s.device_bytes;
  coh_inverse_problem_destroy(&p);
  coh_inverse_problem_destroy(&q);
  free(sa);
  free(ss);
  free(kappa);
  free(mu);
  free(light);
  free(rad);
  free(x);
  free(grad);
  return st;
}

/* ---- 2. the table: one `coh inverse` run per setup and n ----------------------------------- */

typedef struct run {
  const char *setup;
  int n, done;
  double E_initial, E_final, E_half_seconds, seconds, iterations;
  char stop[32];
} run;

static int number(const char *text, const char *key, double *out) {
  char pattern[64];
  snprintf(pattern, sizeof pattern, "\"%s\": ", key);
  const char *at = strstr(text, pattern);
  if (!at) return 0;
  *out = strtod(at + strlen(pattern), NULL);
  return 1;
}

static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *s = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (s && fread(s, 1, (size_t)n, f) == (size_t)n)
    s[n] = '\0';
  else {
    free(s);
    s = NULL;
  }
  fclose(f);
  return s;
}

static void parse_run(run *r, const char *json) {
  r->done = number(json, "E_final", &r->E_final);
  number(json, "E_initial", &r->E_initial);
  number(json, "seconds", &r->seconds);
  number(json, "iterations", &r->iterations);
  r->E_half_seconds = -1.0;
  number(json, "E_half_seconds", &r->E_half_seconds);
  const char *s = strstr(json, "\"stop\": \"");
  snprintf(r->stop, sizeof r->stop, "%.*s", s ? (int)strcspn(s + 9, "\"") : 1, s ? s + 9 : "?");
}

/* Runs (or resumes, or loads) one experiment; its JSON is kept as DIR/SETUP_nN.json. */
static int experiment(const char *coh, const char *dir, const char *grid, const char *spacing,
                      const char *device, int max_iter, int track, run *r) {
  char json_path[PATH_MAX + 64], ck[PATH_MAX + 64], cmd[6 * PATH_MAX];
  snprintf(json_path, sizeof json_path, "%s/%s_n%d.json", dir, r->setup, r->n);
  snprintf(ck, sizeof ck, "%s/%s_n%d.ck", dir, r->setup, r->n);
  char *kept = slurp(json_path);
  if (kept) {
    parse_run(r, kept);
    free(kept);
    if (r->done) return 0;
  }
  snprintf(cmd, sizeof cmd,
           "'%s' inverse --synthetic %s --spacing %s --lights %d --setup %s --max-iter %d "
           "--track-e %d --checkpoint '%s' --checkpoint-every 5 %s --json --quiet%s%s",
           coh, grid, spacing, r->n, r->setup, max_iter, track, ck,
           access(ck, R_OK) == 0 ? "--resume" : "", device ? " --device " : "",
           device ? device : "");
  fprintf(stderr, "  running %s n=%d%s ...\n", r->setup, r->n,
          access(ck, R_OK) == 0 ? " (resuming its checkpoint)" : "");
  FILE *pipe = popen(cmd, "r");
  if (!pipe) return fprintf(stderr, "bench_inverse: cannot run %s\n", coh), 3;
  size_t cap = 1 << 16, len = 0;
  char *out = malloc(cap);
  for (size_t got; out && (got = fread(out + len, 1, cap - len - 1, pipe)) > 0;) {
    len += got;
    if (len + 1 == cap) out = realloc(out, cap *= 2);
  }
  const int rc = pclose(pipe);
  if (!out || rc != 0) {
    free(out);
    fprintf(stderr, "bench_inverse: the run failed (exit %d): %s\n", rc, cmd);
    return 3;
  }
  out[len] = '\0';
  parse_run(r, out);
  char tmp[PATH_MAX + 80];
  snprintf(tmp, sizeof tmp, "%s.tmp", json_path);
  FILE *f = fopen(tmp, "wb");
  int written = f && fwrite(out, 1, len, f) == len;
  if (f && fclose(f) != 0) written = 0;
  if (!written || rename(tmp, json_path) != 0) remove(tmp); /* no half-written record */
  free(out);
  remove(ck); /* finished: its JSON is the record */
  return 0;
}

static void plot_table(const run *runs, int count, const char *path) {
  double lo = INFINITY, hi = 0.0;
  for (int i = 0; i < count; i++)
    if (runs[i].done) {
      lo = fmin(lo, fmin(runs[i].E_final, runs[i].E_initial));
      hi = fmax(hi, fmax(runs[i].E_final, runs[i].E_initial));
    }
  int nmax = 1;
  for (int i = 0; i < count; i++)
    nmax = runs[i].n > nmax ? runs[i].n : nmax;
  cli_plot p;
  if (!(hi > 0.0) || cli_plot_open(&p, 1, nmax, 0, lo, hi) != COH_SUCCESS) return;
  const char *setups[2] = {"back", "front"};
  const float *col[2] = {CLI_BLUE, CLI_RED};
  for (int s = 0; s < 2; s++) {
    double xs[64], ef[64], ei[64];
    int k = 0;
    for (int i = 0; i < count && k < 64; i++)
      if (runs[i].done && !strcmp(runs[i].setup, setups[s])) {
        xs[k] = runs[i].n;
        ef[k] = runs[i].E_final;
        ei[k++] = runs[i].E_initial;
      }
    cli_plot_series(&p, xs, ef, k, col[s]);
    cli_plot_points(&p, xs, ef, k, col[s]);
    cli_plot_points(&p, xs, ei, k, CLI_GREY);
  }
  if (cli_plot_save(&p, path) == COH_SUCCESS) printf("plot: %s\n", path);
}

int main(int argc, char **argv) {
  int quick = 0, n_max = -1, max_iter = -1;
  const char *device = NULL, *grid = NULL, *spacing = NULL, *setups = "back,front",
             *out = "results/bench_inverse";
  for (int i = 1; i < argc; i++) {
    const int more = i + 1 < argc;
    if (!strcmp(argv[i], "--quick"))
      quick = 1;
    else if (!strcmp(argv[i], "--device") && more)
      device = argv[++i];
    else if (!strcmp(argv[i], "--grid") && more)
      grid = argv[++i];
    else if (!strcmp(argv[i], "--spacing") && more)
      spacing = argv[++i];
    else if (!strcmp(argv[i], "--n-max") && more)
      n_max = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--max-iter") && more)
      max_iter = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--setups") && more)
      setups = argv[++i];
    else if (!strcmp(argv[i], "--out") && more)
      out = argv[++i];
    else {
      printf("usage: bench_inverse [--quick] [--device D] [--grid NXxNYxNZ] [--spacing H] "
             "[--n-max N] [--max-iter N] [--setups back,front] [--out DIR]\n");
      return strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  if (!grid) grid = quick ? "24x24x6" : "72x72x10";
  if (!spacing) spacing = quick ? "0.5" : "0.25";
  if (n_max < 1) n_max = quick ? 3 : 8;
  if (max_iter < 0) max_iter = quick ? 40 : 200;
  int dims[3];
  if (sscanf(grid, "%dx%dx%d", &dims[0], &dims[1], &dims[2]) != 3 || n_max > 8)
    return fprintf(stderr, "bench_inverse: --grid NXxNYxNZ and --n-max <= 8\n"), 2;
  const double h = atof(spacing);
  const coh_grid g = {dims[0], dims[1], dims[2], h, h, h};

  coh_ctx *ctx = NULL;
  if (coh_ctx_create(&ctx, device) != COH_SUCCESS) return die("device");
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  printf("bench_inverse on %s (%s), grid %s, h = %s mm\n\n", coh_ctx_device(ctx)->id,
         coh_ctx_device(ctx)->name, grid, spacing);
  cost c;
  if (gradient_cost(ctx, &g, C, &c) != COH_SUCCESS) return die("gradient cost");
  coh_ctx_destroy(&ctx);
  printf("gradient cost, 16 back-lit measurements (M forward solves = one objective value):\n"
         "  M forward solves, cold %.3f s, warm (line search) %.3f s\n"
         "  gradient reusing the stored fields: %.3f s = %.2fx cold, %.2fx warm forward "
         "(adjoint warm: %.3f s = %.2fx warm)\n"
         "  gradient recomputing the fields:    %.3f s = %.2fx cold forward\n"
         "  device memory: %.1f MB storing fields (%.1f MB of them), %.1f MB recomputing\n\n",
         c.forward_cold, c.forward_warm, c.gradient, c.gradient / c.forward_cold,
         c.gradient / c.forward_warm, c.gradient_warm, c.gradient_warm / c.forward_warm,
         c.gradient_recompute, c.gradient_recompute / c.forward_cold, c.bytes_store / 1e6,
         c.fields_store / 1e6, c.bytes_recompute / 1e6);

  /* this build's coh: ../host/coh from this program */
  char self[PATH_MAX], coh[PATH_MAX + 16], dir[PATH_MAX];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) return fprintf(stderr, "bench_inverse: cannot find myself\n"), 3;
  self[len] = '\0';
  *strrchr(self, '/') = '\0';
  snprintf(coh, sizeof coh, "%s/../host/coh", self);
  snprintf(dir, sizeof dir, "%s/%s", out, grid);
  mkdir("results", 0777);
  mkdir(out, 0777);
  mkdir(dir, 0777);
  run runs[16];
  int count = 0;
  for (int s = 0; s < 2; s++) {
    const char *setup = s ? "front" : "back";
    if (!strstr(setups, setup)) continue;
    for (int n = s ? 2 : 1; n <= n_max; n++) { /* front-lit n = 1 leaves no valid pixel */
      run *r = &runs[count++];
      memset(r, 0, sizeof *r);
      r->setup = setup;
      r->n = n;
      if (experiment(coh, dir, grid, spacing, device, max_iter, quick ? 1 : 5, r)) return 3;
    }
  }
  printf(
      "E of the recovered volume (E_initial: the homogeneous fit), %s, max %d iterations:\n"
      "  setup  n  images   E_initial    E_final   ratio  iterations  seconds  E<E0/2 at   stop\n",
      grid, max_iter);
  for (int i = 0; i < count; i++) {
    const run *r = &runs[i];
    char half[32] = "-";
    if (r->E_half_seconds >= 0) snprintf(half, sizeof half, "%.1f s", r->E_half_seconds);
    printf("  %-5s %2d  %6d  %10.4e %10.4e  %6.3f  %10.0f  %7.1f  %9s   %s\n", r->setup, r->n,
           r->n * r->n, r->E_initial, r->E_final, r->E_final / r->E_initial, r->iterations,
           r->seconds, half, r->stop);
  }
  char plot_path[PATH_MAX + 16];
  snprintf(plot_path, sizeof plot_path, "%s/E_vs_n.png", dir);
  plot_table(runs, count, plot_path);
  printf("(plot: E_final against n, back-lit blue, front-lit red; grey: E of the homogeneous "
         "fit)\nper-run JSON and checkpoints: %s\n",
         dir);
  return 0;
}
