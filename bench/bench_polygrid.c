/* bench_polygrid: the experiment of thesis Fig. 6.13 (§6.4.3) on a genus-2 polycube, with the
 * frame-coherence and memory numbers of issue 5.
 *
 * The model: a slab of 5 x 4 x 2 cubes of 1 mm with two 1 x 1 x 2 holes (at cube columns (1, 1)
 * and (3, 2)): 36 cubes, genus 2, R = 12 cells per cube at the finest level (three levels: 12,
 * 6, 3). sigma_a 0.1 per mm, sigma_s' = 1 + 0.4 sin(1.3 x) cos(0.9 y) + 0.2 sin(2 z) per mm
 * (smooth, heterogeneous), a directional light from -x and above (the polycube's own shadow).
 *
 * 1. The reference L0: the flat solve converged to a change per sweep below 1e-9 (its radiance).
 * 2. Error (sum (L - L0)^2 / sum L0^2) against node updates for the flat, hierarchical and
 *    adaptive schemes, each run to a sequence of error targets. The flat runs are one Jacobi
 *    iteration continued from target to target (a stationary iteration: continuing from phi is
 *    the uninterrupted run), the others are one cold solve per target; for those the coarse
 *    levels stop at coarse_tol, tried at several values, the best per target reported.
 *    The adaptive depths are fixed before measuring (--depths changes them): 0.3 mm below the
 *    surface at the finest level, nothing fixed at the middle one (chosen from a --quick depth
 *    sweep during development: fixing middle-level nodes made that level need more sweeps);
 *    --depth-sweep adds a table of other choices at the headline target and at 1e-4.
 * 3. Frames: the light turns by 2 degrees per frame; each frame solved to the headline error
 *    against that frame's own converged solution, cold and warm (the previous frame's result,
 *    on one plan, so the coarse levels keep theirs), flat and hierarchical.
 * 4. Memory: the plan's device bytes per node (hierarchy included).
 *
 * usage: bench_polygrid [--quick] [--device D] [--json FILE] [--plot FILE.png] [--depths A,B]
 *                       [--depth-sweep] [--frames N] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli_plot.h"
#include "coh/coh.h"
#include "coh/polygrid.h"

#define MAX_TARGETS 8
#define MAX_TOLS 3
#define MAX_FRAMES 8
#define HEADLINE 0.005

static const double SIGMA_A = 0.1;

typedef struct point {
  int reached;
  double error, updates, seconds, coarse_tol;
  int sweeps[3]; /* coarsest first */
} point;

typedef struct frame {
  point cold[2], warm[2]; /* flat, hierarchical */
  double ref_seconds;
  int ref_sweeps;
} frame;

typedef struct bench {
  coh_ctx *ctx;
  coh_polycube pc;
  coh_polygrid g;
  double C;
  int R, levels;
  float *kappa, *mu;
  coh_polygrid_plan *plan;
} bench;

static int fail(const char *what) {
  fprintf(stderr, "bench_polygrid: %s: %s\n", what, coh_last_error());
  return 3;
}

/* The genus-2 slab: 5 x 4 x 2 cubes less two 1 x 1 x 2 holes; returns the cube count. */
static int slab(int *ijk) {
  int n = 0;
  for (int k = 0; k < 2; k++)
    for (int j = 0; j < 4; j++)
      for (int i = 0; i < 5; i++)
        if (!((i == 1 && j == 1) || (i == 3 && j == 2))) {
          ijk[3 * n] = i;
          ijk[3 * n + 1] = j;
          ijk[3 * n + 2] = k;
          n++;
        }
  return n;
}

static void light(const bench *b, double degrees, float *q) {
  const double a = degrees * M_PI / 180.0;
  const double dir[3] = {cos(a), 0.25, -sin(a)}; /* travelling towards +x, -z: lit from -x, +z */
  coh_polygrid_directional_light(&b->g, &b->pc, b->C, dir, 1.0, q);
}

static coh_polygrid_solve_options options(coh_polygrid_scheme scheme, const double *depths,
                                          int max_sweeps, double coarse_tol, const float *L0,
                                          double target, int warm) {
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = scheme;
  o.depths = depths;
  o.max_sweeps = max_sweeps;
  o.coarse_tol = coarse_tol;
  o.reference = L0;
  o.error_target = target;
  o.warm = warm;
  o.tol = 0.0;
  return o;
}

static void record(const coh_polygrid_solve_report *r, double target, double coarse_tol, point *p) {
  p->reached = r->error >= 0.0 && r->error <= target;
  p->error = r->error;
  p->updates = r->node_updates;
  p->seconds = r->seconds;
  p->coarse_tol = coarse_tol;
  memset(p->sweeps, 0, sizeof p->sweeps); /* coarsest first, the finest last */
  for (int l = 0; l < r->levels && l < 3; l++)
    p->sweeps[3 - r->levels + l] = r->sweeps[l];
}

/* The converged flat solution for light q (warm from phi/phib when warm) and its radiance. */
static coh_status reference(bench *b, const float *q, double tol, int warm, float *phi, float *phib,
                            float *L0, coh_polygrid_solve_report *r) {
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.max_sweeps = 400000;
  o.tol = tol;
  o.warm = warm;
  coh_status st = coh_polygrid_plan_solve(b->plan, q, &o, phi, phib, r);
  if (st == COH_SUCCESS) coh_polygrid_radiance(&b->g, b->C, 1.0, phib, q, L0);
  return st;
}

/* The best (fewest node updates) of the coarse tolerances that reach the target. */
static coh_status best_of(bench *b, coh_polygrid_scheme scheme, const double *depths,
                          const double *tols, int ntols, int cap, const float *q, const float *L0,
                          double target, float *phi, float *phib, point *best) {
  memset(best, 0, sizeof *best);
  best->updates = INFINITY;
  for (int t = 0; t < ntols; t++) {
    coh_polygrid_solve_options o = options(scheme, depths, cap, tols[t], L0, target, 0);
    coh_polygrid_solve_report r;
    coh_status st = coh_polygrid_plan_solve(b->plan, q, &o, phi, phib, &r);
    if (st != COH_SUCCESS) return st;
    point p;
    record(&r, target, tols[t], &p);
    const int better = p.reached ? !best->reached || p.updates < best->updates
                                 : !best->reached && p.error < best->error;
    if (t == 0 || better) *best = p;
  }
  return COH_SUCCESS;
}

static void print_point(const char *scheme, double target, const point *p) {
  if (!p->updates && !p->reached) return;
  printf("  %-12s %8.0e  %10.3e  %11.4g  %8.3f  %5d/%d/%d   %s", scheme, target, p->error,
         p->updates, p->seconds, p->sweeps[0], p->sweeps[1], p->sweeps[2],
         p->reached ? "" : "(not reached: the sweep cap) ");
  if (p->coarse_tol > 0.0) printf("coarse_tol %.0e", p->coarse_tol);
  printf("\n");
}

static void json_point(FILE *f, const point *p, double target, const char *end) {
  fprintf(f,
          "{\"target\": %.6g, \"reached\": %s, \"error\": %.6g, \"node_updates\": %.6g, "
          "\"seconds\": %.6g, \"coarse_tol\": %.3g, \"sweeps\": [%d, %d, %d]}%s",
          target, p->reached ? "true" : "false", p->error, p->updates, p->seconds, p->coarse_tol,
          p->sweeps[0], p->sweeps[1], p->sweeps[2], end);
}

static double ratio(const point *a, const point *b) {
  return a->reached && b->reached && b->updates > 0.0 ? a->updates / b->updates : NAN;
}

static void plot(const char *path, const point curves[3][MAX_TARGETS], int nt) {
  double lo = INFINITY, hi = 0.0, x0 = INFINITY, x1 = 0.0;
  for (int s = 0; s < 3; s++)
    for (int t = 0; t < nt; t++)
      if (curves[s][t].error > 0.0 && curves[s][t].updates > 0.0) {
        lo = fmin(lo, curves[s][t].error);
        hi = fmax(hi, curves[s][t].error);
        x0 = fmin(x0, curves[s][t].updates);
        x1 = fmax(x1, curves[s][t].updates);
      }
  cli_plot p;
  if (!(hi > 0.0) || cli_plot_open(&p, x0 / 1.5, x1 * 1.5, 1, lo, hi) != COH_SUCCESS) {
    fprintf(stderr, "bench_polygrid: no plot: %s\n", coh_last_error());
    return;
  }
  const float *col[3] = {CLI_BLUE, CLI_RED, CLI_GREEN};
  for (int s = 0; s < 3; s++) {
    double x[MAX_TARGETS], y[MAX_TARGETS];
    int k = 0;
    for (int t = 0; t < nt; t++)
      if (curves[s][t].reached) {
        x[k] = curves[s][t].updates;
        y[k++] = curves[s][t].error;
      }
    cli_plot_series(&p, x, y, k, col[s]);
    cli_plot_points(&p, x, y, k, col[s]);
  }
  if (cli_plot_save(&p, path) == COH_SUCCESS)
    printf("plot: %s (x: node updates, log; y: error, log; flat blue, hierarchical red, adaptive "
           "green)\n",
           path);
  else
    fprintf(stderr, "bench_polygrid: plot %s: %s\n", path, coh_last_error());
}

int main(int argc, char **argv) {
  int quick = 0, depth_sweep = 0, frames = -1;
  double cube_mm = 1.0; /* the model's scale against the diffusion length (1/sigma_tr 1.7 mm) */
  const char *device = NULL, *json_path = NULL, *plot_path = NULL, *depth_arg = NULL;
  for (int i = 1; i < argc; i++) {
    const int more = i + 1 < argc;
    if (!strcmp(argv[i], "--quick"))
      quick = 1;
    else if (!strcmp(argv[i], "--device") && more)
      device = argv[++i];
    else if (!strcmp(argv[i], "--json") && more)
      json_path = argv[++i];
    else if (!strcmp(argv[i], "--plot") && more)
      plot_path = argv[++i];
    else if (!strcmp(argv[i], "--depths") && more)
      depth_arg = argv[++i];
    else if (!strcmp(argv[i], "--depth-sweep"))
      depth_sweep = 1;
    else if (!strcmp(argv[i], "--frames") && more)
      frames = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--cube-mm") && more)
      cube_mm = atof(argv[++i]);
    else {
      printf("usage: bench_polygrid [--quick] [--device D] [--json FILE] [--plot FILE.png] "
             "[--depths A,B] [--depth-sweep] [--frames N] [--cube-mm S]\n");
      return strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  bench b;
  memset(&b, 0, sizeof b);
  b.R = quick ? 8 : 12;
  b.levels = 3;
  b.C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  if (frames < 0) frames = quick ? 2 : 5;
  if (frames > MAX_FRAMES - 1) return fprintf(stderr, "bench_polygrid: --frames <= 7\n"), 2;
  /* the adaptive depths (mm below the surface, finest level first), fixed before measuring */
  double depths[2] = {0.3, 0.0}; /* the finest level only: fixing the middle one costs sweeps */
  if (depth_arg && sscanf(depth_arg, "%lf,%lf", &depths[0], &depths[1]) != 2)
    return fprintf(stderr, "bench_polygrid: --depths A,B (mm, finest level first)\n"), 2;
  const double targets_full[] = {1e-1, 3e-2, 1e-2, 5e-3, 1e-3, 1e-4, 1e-5};
  const double targets_quick[] = {1e-1, 1e-2, 5e-3, 1e-3};
  const double *targets = quick ? targets_quick : targets_full;
  const int nt = quick ? 4 : 7;
  const double tols_full[] = {1e-3, 1e-4, 1e-5}, tols_quick[] = {1e-4};
  const double *tols = quick ? tols_quick : tols_full;
  const int ntols = quick ? 1 : 3;
  const double ref_tol = quick ? 1e-8 : 1e-9;

  int ijk[3 * 40];
  const int ncubes = slab(ijk);
  const double origin[3] = {0, 0, 0};
  coh_polycube_topology topo;
  if (!(cube_mm > 0.0 && cube_mm <= 100.0))
    return fprintf(stderr, "bench_polygrid: --cube-mm S: 0 < S <= 100\n"), 2;
  if (coh_polycube_from_list(ijk, (size_t)ncubes, cube_mm, origin, &b.pc) != COH_SUCCESS ||
      coh_polycube_topology_check(&b.pc, &topo) != COH_SUCCESS ||
      coh_polygrid_from_polycube(&b.pc, b.R, &b.g) != COH_SUCCESS)
    return fail("the model");
  const size_t N = b.g.nodes, NB = b.g.boundary;
  b.kappa = malloc(N * sizeof *b.kappa);
  b.mu = malloc(N * sizeof *b.mu);
  float *q = malloc(NB * sizeof *q), *L0 = malloc(NB * sizeof *L0);
  float *phi = calloc(N, sizeof *phi), *phib = calloc(NB, sizeof *phib);
  float *ref_phi = calloc(N, sizeof *ref_phi), *ref_phib = calloc(NB, sizeof *ref_phib);
  float *wphi[2] = {calloc(N, sizeof(float)), calloc(N, sizeof(float))};
  float *wphib[2] = {calloc(NB, sizeof(float)), calloc(NB, sizeof(float))};
  if (!b.kappa || !b.mu || !q || !L0 || !phi || !phib || !ref_phi || !ref_phib || !wphi[0] ||
      !wphi[1] || !wphib[0] || !wphib[1])
    return fprintf(stderr, "bench_polygrid: out of memory\n"), 3;
  for (size_t p = 0; p < N; p++) {
    double x[3];
    coh_polygrid_node_position(&b.g, p, x);
    const double ss = 1.0 + 0.4 * sin(1.3 * x[0]) * cos(0.9 * x[1]) + 0.2 * sin(2.0 * x[2]);
    b.kappa[p] = (float)(1.0 / (3.0 * (SIGMA_A + ss)));
    b.mu[p] = (float)SIGMA_A;
  }
  if (coh_ctx_create(&b.ctx, device) != COH_SUCCESS) return fail("device");
  if (coh_polygrid_plan_create(b.ctx, &b.g, b.levels, COH_POLYGRID_CONSERVATIVE, b.C, b.kappa, b.mu,
                               NULL, &b.plan) != COH_SUCCESS)
    return fail("plan");
  coh_polygrid_plan_info info;
  if (coh_polygrid_plan_get_info(b.plan, &info) != COH_SUCCESS) return fail("plan info");
  printf("bench_polygrid on %s (%s)%s\n", coh_ctx_device(b.ctx)->id, coh_ctx_device(b.ctx)->name,
         quick ? ", --quick" : "");
  printf("model: slab 5 x 4 x 2 cubes of %g mm less two 1 x 1 x 2 holes: %d cubes, genus %ld; R = "
         "%d (levels %d/%d/%d cells per cube), %zu + %zu nodes at the finest level\n",
         cube_mm, ncubes, topo.genus, b.R, b.R, b.R / 2, b.R / 4, N, NB);
  printf("material: sigma_a %.2f, sigma_s' 1 + 0.4 sin(1.3x) cos(0.9y) + 0.2 sin(2z) per mm; "
         "C = %.4f; light travelling (cos a, 0.25, -sin a), a = 30 deg\n",
         SIGMA_A, b.C);
  printf("adaptive depths (fixed before measuring): %.3g mm at R %d, %.3g mm at R %d\n", depths[0],
         b.R, depths[1], b.R / 2);
  printf("timings: a shared 2-core machine (noisy), kernel builds excluded\n\n");

  /* kernel builds first (one short solve of every level) */
  light(&b, 30.0, q);
  coh_polygrid_solve_options warmup = options(COH_POLYGRID_HIERARCHICAL, NULL, 16, 1.0, NULL, 0, 0);
  if (coh_polygrid_plan_solve(b.plan, q, &warmup, phi, phib, NULL) != COH_SUCCESS)
    return fail("warm-up");

  coh_polygrid_solve_report rr;
  if (reference(&b, q, ref_tol, 0, ref_phi, ref_phib, L0, &rr) != COH_SUCCESS)
    return fail("reference");
  printf("reference: flat, change per sweep %.2g (asked %.0e) after %d sweeps, %.1f s\n\n",
         rr.last_change, ref_tol, rr.sweeps[0], rr.seconds);

  /* ---- error against node updates ---- */
  point curves[3][MAX_TARGETS];
  memset(curves, 0, sizeof curves);
  int flat_sweeps[MAX_TARGETS];
  memset(phi, 0, N * sizeof *phi);
  memset(phib, 0, NB * sizeof *phib);
  double acc_updates = 0.0, acc_seconds = 0.0;
  for (int t = 0; t < nt; t++) { /* one flat iteration, continued target to target */
    coh_polygrid_solve_options o =
        options(COH_POLYGRID_FLAT, NULL, 400000, 0.0, L0, targets[t], t > 0);
    coh_polygrid_solve_report r;
    if (coh_polygrid_plan_solve(b.plan, q, &o, phi, phib, &r) != COH_SUCCESS) return fail("flat");
    acc_updates += r.node_updates;
    acc_seconds += r.seconds;
    r.node_updates = acc_updates;
    r.seconds = acc_seconds;
    r.sweeps[0] += t ? curves[0][t - 1].sweeps[2] : 0;
    record(&r, targets[t], 0.0, &curves[0][t]);
    flat_sweeps[t] = curves[0][t].sweeps[2];
  }
  for (int s = 1; s < 3; s++)
    for (int t = 0; t < nt; t++) {
      /* a finest level needing more sweeps than flat Jacobi is not reaching the target */
      const int cap = flat_sweeps[t] + 16;
      if (best_of(&b, s == 1 ? COH_POLYGRID_HIERARCHICAL : COH_POLYGRID_ADAPTIVE, depths, tols,
                  ntols, cap, q, L0, targets[t], phi, phib, &curves[s][t]) != COH_SUCCESS)
        return fail("hierarchy");
    }
  printf("error (sum (L - L0)^2 / sum L0^2) against node updates (Fig. 6.13); hierarchical and "
         "adaptive: the best coarse_tol of");
  for (int t = 0; t < ntols; t++)
    printf(" %.0e", tols[t]);
  printf("\n  scheme         target       error  node updates  seconds  sweeps (coarse..fine)\n");
  const char *names[3] = {"flat", "hierarchical", "adaptive"};
  for (int s = 0; s < 3; s++)
    for (int t = 0; t < nt; t++)
      print_point(names[s], targets[t], &curves[s][t]);
  int head = 0;
  for (int t = 0; t < nt; t++)
    if (targets[t] == HEADLINE) head = t;
  const double r_fh = ratio(&curves[0][head], &curves[1][head]);
  const double r_ha = ratio(&curves[1][head], &curves[2][head]);
  printf("\nat error %.3g: flat / hierarchical node updates %.2fx (target >= 4x), hierarchical / "
         "adaptive %.2fx (target >= 1.5x; thesis 2x)\n",
         HEADLINE, r_fh, r_ha);
  printf("  seconds: flat / hierarchical %.2fx, hierarchical / adaptive %.2fx\n\n",
         curves[0][head].seconds / curves[1][head].seconds,
         curves[1][head].seconds / curves[2][head].seconds);

  /* ---- other adaptive depths (not the headline) ---- */
  const double sweep_depths[][2] = {{0.2, 0.4}, {0.3, 0.5}, {0.4, 0.6}, {0.55, 0.75},
                                    {0.7, 0.9}, {0.2, 0.0}, {0.4, 0.0}, {0.0, 0.4}};
  const int nd = (int)(sizeof sweep_depths / sizeof sweep_depths[0]);
  int tight = nt - 1; /* the sweep's second target: 1e-4 (1e-3 with --quick) */
  for (int t = 0; t < nt; t++)
    if (targets[t] == (quick ? 1e-3 : 1e-4)) tight = t;
  if (depth_sweep) {
    printf("other adaptive depths (not the headline, which uses %.3g/%.3g mm), best coarse_tol:\n"
           "  depths (mm)   target      error  node updates  hier / adaptive\n",
           depths[0], depths[1]);
    for (int d = 0; d < nd; d++)
      for (int k = 0; k < 2; k++) {
        const int t = k ? tight : head;
        point p;
        if (best_of(&b, COH_POLYGRID_ADAPTIVE, sweep_depths[d], tols, ntols, flat_sweeps[t] + 16, q,
                    L0, targets[t], phi, phib, &p) != COH_SUCCESS)
          return fail("depth sweep");
        printf("  %4.2f/%4.2f   %7.0e  %9.3e  %11.4g  ", sweep_depths[d][0], sweep_depths[d][1],
               targets[t], p.error, p.updates);
        if (p.reached)
          printf("%6.2fx  sweeps %d/%d/%d\n", ratio(&curves[1][t], &p), p.sweeps[0], p.sweeps[1],
                 p.sweeps[2]);
        else
          printf("     -   (not reached in %d finest sweeps)\n", p.sweeps[2]);
      }
    printf("\n");
  }

  /* ---- frames: the light turned by 2 degrees per frame ---- */
  frame fr[MAX_FRAMES];
  memset(fr, 0, sizeof fr);
  coh_polygrid_plan *hplan = NULL; /* the warm hierarchy's own plan: its coarse levels persist */
  if (coh_polygrid_plan_create(b.ctx, &b.g, b.levels, COH_POLYGRID_CONSERVATIVE, b.C, b.kappa, b.mu,
                               NULL, &hplan) != COH_SUCCESS)
    return fail("plan");
  const double coarse_tol = curves[1][head].coarse_tol; /* the best at the headline */
  for (int f = 0; f <= frames; f++) {
    light(&b, 30.0 + 2.0 * f, q);
    if (reference(&b, q, ref_tol, f > 0, ref_phi, ref_phib, L0, &rr) != COH_SUCCESS)
      return fail("frame reference");
    fr[f].ref_seconds = rr.seconds;
    fr[f].ref_sweeps = rr.sweeps[0];
    for (int s = 0; s < 2; s++) {
      const coh_polygrid_scheme scheme = s ? COH_POLYGRID_HIERARCHICAL : COH_POLYGRID_FLAT;
      coh_polygrid_solve_options o = options(scheme, NULL, 400000, coarse_tol, L0, HEADLINE, 0);
      coh_polygrid_solve_report r;
      if (coh_polygrid_plan_solve(b.plan, q, &o, phi, phib, &r) != COH_SUCCESS)
        return fail("cold frame");
      record(&r, HEADLINE, s ? coarse_tol : 0.0, &fr[f].cold[s]);
      o.warm = f > 0; /* frame 0: a cold start for the chain */
      if (coh_polygrid_plan_solve(s ? hplan : b.plan, q, &o, wphi[s], wphib[s], &r) != COH_SUCCESS)
        return fail("warm frame");
      record(&r, HEADLINE, s ? coarse_tol : 0.0, &fr[f].warm[s]);
    }
  }
  printf("frames: light turned by 2 deg per frame, each to error %.3g against its own converged "
         "solution (hierarchical coarse_tol %.0e)\n"
         "  frame  angle   flat cold   flat warm  ratio  (s cold / warm)     hier cold   hier warm "
         " ratio  (s cold / warm)\n",
         HEADLINE, coarse_tol);
  double sum[2][2] = {{0, 0}, {0, 0}};
  for (int f = 1; f <= frames; f++) {
    printf("  %5d  %5.0f", f, 30.0 + 2.0 * f);
    for (int s = 0; s < 2; s++) {
      printf("  %10.4g  %10.4g  %5.2fx  (%.3f / %.3f)%s", fr[f].cold[s].updates,
             fr[f].warm[s].updates, fr[f].cold[s].updates / fr[f].warm[s].updates,
             fr[f].cold[s].seconds, fr[f].warm[s].seconds,
             fr[f].cold[s].reached && fr[f].warm[s].reached ? "" : " (not reached)");
      sum[s][0] += fr[f].cold[s].updates;
      sum[s][1] += fr[f].warm[s].updates;
    }
    const point *c = &fr[f].cold[1], *w = &fr[f].warm[1];
    printf("  sweeps %d/%d/%d cold, %d/%d/%d warm\n", c->sweeps[0], c->sweeps[1], c->sweeps[2],
           w->sweeps[0], w->sweeps[1], w->sweeps[2]);
  }
  printf("  warm start: %.2fx fewer node updates per frame flat, %.2fx hierarchical (target: at "
         "least 2x)\n\n",
         sum[0][0] / sum[0][1], sum[1][0] / sum[1][1]);
  printf("memory: %zu device bytes for %zu + %zu finest nodes, 3 levels: %.1f bytes per node "
         "(target <= 64)\n",
         info.device_bytes, info.nodes[0], info.boundary[0], info.bytes_per_node);

  if (plot_path) plot(plot_path, curves, nt);
  if (json_path) {
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", json_path);
    FILE *f = fopen(tmp, "w");
    if (!f) return fprintf(stderr, "bench_polygrid: cannot write %s\n", tmp), 3;
    fprintf(
        f,
        "{\n  \"device\": \"%s\",\n  \"quick\": %s,\n  \"cubes\": %d,\n  \"genus\": %ld,\n"
        "  \"res\": %d,\n  \"levels\": %d,\n  \"nodes\": %zu,\n  \"boundary_nodes\": %zu,\n"
        "  \"cube_mm\": %.6g,\n  \"adaptive_depths\": [%.6g, %.6g],\n  \"reference_tol\": %.3g,\n"
        "  \"curves\": {\n",
        coh_ctx_device(b.ctx)->id, quick ? "true" : "false", ncubes, topo.genus, b.R, b.levels, N,
        NB, cube_mm, depths[0], depths[1], ref_tol);
    for (int s = 0; s < 3; s++) {
      fprintf(f, "    \"%s\": [\n", names[s]);
      for (int t = 0; t < nt; t++) {
        fprintf(f, "      ");
        json_point(f, &curves[s][t], targets[t], t + 1 < nt ? ",\n" : "\n");
      }
      fprintf(f, "    ]%s\n", s < 2 ? "," : "");
    }
    fprintf(f,
            "  },\n  \"headline_error\": %.3g,\n  \"flat_over_hierarchical\": %.6g,\n"
            "  \"hierarchical_over_adaptive\": %.6g,\n  \"frames\": [\n",
            HEADLINE, isfinite(r_fh) ? r_fh : -1.0, isfinite(r_ha) ? r_ha : -1.0);
    for (int fi = 1; fi <= frames; fi++) {
      fprintf(f, "    {\"angle\": %.1f, ", 30.0 + 2.0 * fi);
      const char *keys[2] = {"flat", "hierarchical"};
      for (int s = 0; s < 2; s++) {
        fprintf(f, "\"%s_cold\": ", keys[s]);
        json_point(f, &fr[fi].cold[s], HEADLINE, ", ");
        fprintf(f, "\"%s_warm\": ", keys[s]);
        json_point(f, &fr[fi].warm[s], HEADLINE, s ? "" : ", ");
      }
      fprintf(f, "}%s\n", fi < frames ? "," : "");
    }
    fprintf(f,
            "  ],\n  \"warm_ratio_flat\": %.6g,\n  \"warm_ratio_hierarchical\": %.6g,\n"
            "  \"device_bytes\": %zu,\n  \"bytes_per_node\": %.6g\n}\n",
            sum[0][0] / sum[0][1], sum[1][0] / sum[1][1], info.device_bytes, info.bytes_per_node);
    if (fclose(f) != 0 || rename(tmp, json_path) != 0) {
      remove(tmp);
      return fprintf(stderr, "bench_polygrid: cannot write %s\n", json_path), 3;
    }
    printf("json: %s\n", json_path);
  }
  coh_polygrid_plan_destroy(&hplan);
  coh_polygrid_plan_destroy(&b.plan);
  coh_ctx_destroy(&b.ctx);
  coh_polygrid_free(&b.g);
  coh_polycube_free(&b.pc);
  free(b.kappa);
  free(b.mu);
  free(q);
  free(L0);
  free(phi);
  free(phib);
  free(ref_phi);
  free(ref_phib);
  for (int s = 0; s < 2; s++) {
    free(wphi[s]);
    free(wphib[s]);
  }
  return 0;
}
