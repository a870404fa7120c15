/* bench_polygrid: the experiment of thesis Fig. 6.13 (§6.4.3) on a genus-2 polycube, with the
 * frame-coherence and memory numbers of issue 5.
 *
 * The model: a slab of 5 x 4 x 2 cubes with two 1 x 1 x 2 holes (at cube columns (1, 1) and
 * (3, 2)): 36 cubes, genus 2, R = 12 cells per cube at the finest level (three levels: 12, 6,
 * 3). sigma_a 0.1 per mm, sigma_s' = 1 + 0.4 sin(1.3 x) cos(0.9 y) + 0.2 sin(2 z) per mm
 * (smooth, heterogeneous), a directional light from -x and above (the polycube's own shadow).
 * Two optical sizes by default (--cube-mm 3,1): cubes of 3 mm (the headline and the Fig. 6.13
 * analogue: the slab 6 mm thick, 3.4 diffusion lengths 1/sigma_tr = 1.7 mm, a translucent object
 * several diffusion lengths thick as the thesis' objects are) and of 1 mm (2 mm, about one
 * diffusion length: the thin model's row, kept).
 *
 * Per model:
 * 1. The reference L0: the flat solve converged to a change per sweep below 1e-9 (its radiance).
 * 2. The adaptive depths, chosen from L0 before any node-update measurement by
 *    coh_polygrid_choose_depths (the thesis' "final error below 0.5%" rule as a procedure: of the
 *    candidates h/2 + k h per level or nothing fixed, the most fixed nodes whose converged
 *    adaptive error is below the headline error 0.005); its candidate table is printed.
 *    --depths A,B gives them by hand instead (labelled so).
 * 3. Error (sum (L - L0)^2 / sum L0^2) against node updates for the flat, hierarchical and
 *    adaptive schemes, each run to a sequence of error targets. The flat runs are one Jacobi
 *    iteration continued from target to target (a stationary iteration: continuing from phi is
 *    the uninterrupted run), the others are one cold solve per target; for those the coarse
 *    levels stop at coarse_tol, tried at several values, the best per target reported.
 *    --depth-sweep adds a table of other depth choices (scaled by the cube size).
 * The headline model (the first) also gets:
 * 4. Frames: the light turns by 2 degrees per frame; each frame solved to the headline error
 *    against that frame's own converged solution, cold and warm (the previous frame's result,
 *    on one plan, so the coarse levels keep theirs), flat and hierarchical.
 * 5. Memory: the plan's device bytes per node (hierarchy included).
 *
 * --plot FILE.png: the headline model's curves; the other models' at FILE_Smm.png.
 * usage: bench_polygrid [--quick] [--device D] [--json FILE] [--plot FILE.png] [--depths A,B]
 *                       [--depth-sweep] [--frames N] [--cube-mm S[,S..]] */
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
#define MAX_MODELS 4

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

static void print_candidates(const coh_polygrid_depth_report *r, int R) {
  printf("adaptive depths chosen before measuring (%zu candidates, %.0f sweeps, %.1f s): the most "
         "fixed nodes with floor < %.3g\n  depth R %d (mm)  depth R %d (mm)  fixed R %d  fixed R "
         "%d     floor  finest sweeps\n",
         r->count, r->sweeps, r->seconds, r->error_target, R, R / 2, R, R / 2);
  for (size_t c = 0; c < r->count; c++) {
    const coh_polygrid_depth_candidate *k = &r->candidates[c];
    printf("  %14.4g  %14.4g  %8zu  %8zu  %9.3e  %6d%s%s\n", k->depths[0], k->depths[1],
           k->fixed[0], k->fixed[1], k->floor, k->sweeps, k->converged ? "" : " (not converged)",
           (long)c == r->chosen ? "  <- chosen" : "");
  }
  printf("\n");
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

/* One model: the slab at cube_mm, its plan, the reference, the depths, the curves. */
typedef struct model {
  double cube_mm;
  int ncubes;
  long genus;
  size_t N, NB;
  int manual; /* depths from --depths, not chosen */
  double depths[2];
  coh_polygrid_depth_report drep;
  int ref_sweeps;
  double ref_seconds, ref_change;
  point curves[3][MAX_TARGETS];
  point per_target[MAX_TARGETS]; /* adaptive with the depths the rule gives for each target */
  double per_target_depths[MAX_TARGETS][2];
  int flat_sweeps[MAX_TARGETS];
  double r_fh, r_ha; /* at the headline */
  coh_polygrid_plan_info info;
  float *q, *L0, *phi, *phib, *ref_phi, *ref_phib;
} model;

typedef struct config {
  int quick, depth_sweep, nt, ntols;
  const double *targets, *tols;
  double ref_tol;
  const double *manual_depths; /* --depths, or NULL: chosen */
} config;

static const char *NAMES[3] = {"flat", "hierarchical", "adaptive"};

static int headline_index(const config *c) {
  for (int t = 0; t < c->nt; t++)
    if (c->targets[t] == HEADLINE) return t;
  return 0;
}

static int model_open(bench *b, double cube_mm, model *m) {
  memset(m, 0, sizeof *m);
  m->cube_mm = cube_mm;
  int ijk[3 * 40];
  m->ncubes = slab(ijk);
  const double origin[3] = {0, 0, 0};
  coh_polycube_topology topo;
  if (coh_polycube_from_list(ijk, (size_t)m->ncubes, cube_mm, origin, &b->pc) != COH_SUCCESS ||
      coh_polycube_topology_check(&b->pc, &topo) != COH_SUCCESS ||
      coh_polygrid_from_polycube(&b->pc, b->R, &b->g) != COH_SUCCESS)
    return fail("the model");
  m->genus = topo.genus;
  const size_t N = m->N = b->g.nodes, NB = m->NB = b->g.boundary;
  b->kappa = malloc(N * sizeof *b->kappa);
  b->mu = malloc(N * sizeof *b->mu);
  m->q = malloc(NB * sizeof *m->q);
  m->L0 = malloc(NB * sizeof *m->L0);
  m->phi = calloc(N, sizeof *m->phi);
  m->phib = calloc(NB, sizeof *m->phib);
  m->ref_phi = calloc(N, sizeof *m->ref_phi);
  m->ref_phib = calloc(NB, sizeof *m->ref_phib);
  if (!b->kappa || !b->mu || !m->q || !m->L0 || !m->phi || !m->phib || !m->ref_phi || !m->ref_phib)
    return fprintf(stderr, "bench_polygrid: out of memory\n"), 3;
  for (size_t p = 0; p < N; p++) {
    double x[3];
    coh_polygrid_node_position(&b->g, p, x);
    const double ss = 1.0 + 0.4 * sin(1.3 * x[0]) * cos(0.9 * x[1]) + 0.2 * sin(2.0 * x[2]);
    b->kappa[p] = (float)(1.0 / (3.0 * (SIGMA_A + ss)));
    b->mu[p] = (float)SIGMA_A;
  }
  if (coh_polygrid_plan_create(b->ctx, &b->g, b->levels, COH_POLYGRID_CONSERVATIVE, b->C, b->kappa,
                               b->mu, NULL, &b->plan) != COH_SUCCESS ||
      coh_polygrid_plan_get_info(b->plan, &m->info) != COH_SUCCESS)
    return fail("plan");
  return 0;
}

/* The bench's per-model state (grid, material, plan). */
static void model_release(bench *b) {
  coh_polygrid_plan_destroy(&b->plan);
  coh_polygrid_free(&b->g);
  coh_polycube_free(&b->pc);
  free(b->kappa);
  free(b->mu);
  b->kappa = b->mu = NULL;
}

static void model_free(model *m) {
  free(m->q);
  free(m->L0);
  free(m->phi);
  free(m->phib);
  free(m->ref_phi);
  free(m->ref_phib);
  coh_polygrid_depth_report_free(&m->drep);
}

/* The reference, the depths (chosen from it before any node-update measurement), the curves. */
static int measure(bench *b, const config *c, model *m) {
  const size_t N = m->N, NB = m->NB;
  printf("model: slab 5 x 4 x 2 cubes of %g mm less two 1 x 1 x 2 holes: %d cubes, genus %ld, %g "
         "mm thick (%.1f diffusion lengths of 1/sigma_tr = 1.7 mm); R = %d (levels %d/%d/%d "
         "cells per cube), %zu + %zu nodes at the finest level\n",
         m->cube_mm, m->ncubes, m->genus, 2.0 * m->cube_mm,
         2.0 * m->cube_mm * sqrt(3.0 * SIGMA_A * (SIGMA_A + 1.0)), b->R, b->R, b->R / 2, b->R / 4,
         N, NB);
  /* kernel builds first (one short solve of every level) */
  light(b, 30.0, m->q);
  coh_polygrid_solve_options warmup = options(COH_POLYGRID_HIERARCHICAL, NULL, 16, 1.0, NULL, 0, 0);
  if (coh_polygrid_plan_solve(b->plan, m->q, &warmup, m->phi, m->phib, NULL) != COH_SUCCESS)
    return fail("warm-up");
  coh_polygrid_solve_report rr;
  if (reference(b, m->q, c->ref_tol, 0, m->ref_phi, m->ref_phib, m->L0, &rr) != COH_SUCCESS)
    return fail("reference");
  m->ref_sweeps = rr.sweeps[0];
  m->ref_seconds = rr.seconds;
  m->ref_change = rr.last_change;
  printf("reference: flat, change per sweep %.2g (asked %.0e) after %d sweeps, %.1f s\n",
         rr.last_change, c->ref_tol, rr.sweeps[0], rr.seconds);
  if (c->manual_depths) {
    m->manual = 1;
    memcpy(m->depths, c->manual_depths, sizeof m->depths);
    printf("adaptive depths given (--depths, not chosen by the rule): %.4g mm at R %d, %.4g mm "
           "at R %d\n\n",
           m->depths[0], b->R, m->depths[1], b->R / 2);
  } else {
    coh_polygrid_depth_options dopt = coh_polygrid_depth_defaults();
    dopt.error_target = HEADLINE;
    if (coh_polygrid_choose_depths(b->plan, m->q, m->L0, &dopt, m->depths, &m->drep) != COH_SUCCESS)
      return fail("choose depths");
    print_candidates(&m->drep, b->R);
  }

  /* ---- error against node updates ---- */
  memset(m->phi, 0, N * sizeof *m->phi);
  memset(m->phib, 0, NB * sizeof *m->phib);
  double acc_updates = 0.0, acc_seconds = 0.0;
  for (int t = 0; t < c->nt; t++) { /* one flat iteration, continued target to target */
    coh_polygrid_solve_options o =
        options(COH_POLYGRID_FLAT, NULL, 400000, 0.0, m->L0, c->targets[t], t > 0);
    coh_polygrid_solve_report r;
    if (coh_polygrid_plan_solve(b->plan, m->q, &o, m->phi, m->phib, &r) != COH_SUCCESS)
      return fail("flat");
    acc_updates += r.node_updates;
    acc_seconds += r.seconds;
    r.node_updates = acc_updates;
    r.seconds = acc_seconds;
    r.sweeps[0] += t ? m->curves[0][t - 1].sweeps[2] : 0;
    record(&r, c->targets[t], 0.0, &m->curves[0][t]);
    m->flat_sweeps[t] = m->curves[0][t].sweeps[2];
  }
  for (int s = 1; s < 3; s++)
    for (int t = 0; t < c->nt; t++) {
      /* a finest level needing more sweeps than flat Jacobi is not reaching the target */
      const int cap = m->flat_sweeps[t] + 16;
      if (best_of(b, s == 1 ? COH_POLYGRID_HIERARCHICAL : COH_POLYGRID_ADAPTIVE, m->depths, c->tols,
                  c->ntols, cap, m->q, m->L0, c->targets[t], m->phi, m->phib,
                  &m->curves[s][t]) != COH_SUCCESS)
        return fail("hierarchy");
    }
  /* a second adaptive row: the rule applied to the same candidates for each target (chosen
     from the floors alone, before these runs), not only for the headline 0.005 */
  for (int t = 0; t < c->nt && !m->manual; t++) {
    double *d = m->per_target_depths[t];
    if (coh_polygrid_depth_select(&m->drep, c->targets[t], d) < 0) continue;
    if (best_of(b, COH_POLYGRID_ADAPTIVE, d, c->tols, c->ntols, m->flat_sweeps[t] + 16, m->q, m->L0,
                c->targets[t], m->phi, m->phib, &m->per_target[t]) != COH_SUCCESS)
      return fail("adaptive per target");
  }
  if (!m->manual) coh_polygrid_depth_select(&m->drep, HEADLINE, NULL);
  printf("error (sum (L - L0)^2 / sum L0^2) against node updates (Fig. 6.13), %g mm cubes; "
         "hierarchical and adaptive: the best coarse_tol of",
         m->cube_mm);
  for (int t = 0; t < c->ntols; t++)
    printf(" %.0e", c->tols[t]);
  printf("; adaptive depths %.4g / %.4g mm (%s)\n", m->depths[0], m->depths[1],
         m->manual ? "given" : "chosen above");
  printf("  scheme         target       error  node updates  seconds  sweeps (coarse..fine)\n");
  for (int s = 0; s < 3; s++)
    for (int t = 0; t < c->nt; t++)
      print_point(NAMES[s], c->targets[t], &m->curves[s][t]);
  for (int t = 0; t < c->nt && !m->manual; t++)
    print_point("adaptive*", c->targets[t], &m->per_target[t]);
  if (!m->manual)
    printf("  (adaptive*: the depths the rule chooses for that target from the same candidates; "
           "adaptive: those for %.3g at every target)\n",
           HEADLINE);
  const int head = headline_index(c);
  m->r_fh = ratio(&m->curves[0][head], &m->curves[1][head]);
  m->r_ha = ratio(&m->curves[1][head], &m->curves[2][head]);
  printf("\nat error %.3g (%g mm cubes): flat / hierarchical node updates %.2fx (target >= 4x), "
         "hierarchical / adaptive %.2fx (target >= 1.5x; thesis 2x)\n",
         HEADLINE, m->cube_mm, m->r_fh, m->r_ha);
  printf("  hierarchical / adaptive at the other targets:");
  for (int t = 0; t < c->nt; t++) {
    const double r = ratio(&m->curves[1][t], &m->curves[2][t]);
    if (isfinite(r))
      printf(" %.0e %.2fx;", c->targets[t], r);
    else
      printf(" %.0e -;", c->targets[t]);
  }
  printf("\n  hierarchical / adaptive* (depths per target):");
  for (int t = 0; t < c->nt && !m->manual; t++) {
    const double r = ratio(&m->curves[1][t], &m->per_target[t]);
    if (isfinite(r))
      printf(" %.0e %.2fx (%.4g/%.4g mm);", c->targets[t], r, m->per_target_depths[t][0],
             m->per_target_depths[t][1]);
    else
      printf(" %.0e -;", c->targets[t]);
  }
  printf("\n  seconds: flat / hierarchical %.2fx, hierarchical / adaptive %.2fx\n\n",
         m->curves[0][head].seconds / m->curves[1][head].seconds,
         m->curves[1][head].seconds / m->curves[2][head].seconds);

  /* ---- other adaptive depths (not the headline) ---- */
  const double sweep_depths[][2] = {{0.2, 0.4}, {0.3, 0.5}, {0.4, 0.6}, {0.55, 0.75},
                                    {0.7, 0.9}, {0.2, 0.0}, {0.4, 0.0}, {0.0, 0.4}};
  const int nd = (int)(sizeof sweep_depths / sizeof sweep_depths[0]);
  int tight = c->nt - 1; /* the sweep's second target: 1e-4 (1e-3 with --quick) */
  for (int t = 0; t < c->nt; t++)
    if (c->targets[t] == (c->quick ? 1e-3 : 1e-4)) tight = t;
  if (c->depth_sweep) {
    printf("other adaptive depths (mm x cube size; not the headline, which uses %.4g/%.4g mm), "
           "best coarse_tol:\n  depths (mm)   target      error  node updates  hier / adaptive\n",
           m->depths[0], m->depths[1]);
    for (int d = 0; d < nd; d++)
      for (int k = 0; k < 2; k++) {
        const int t = k ? tight : head;
        const double dd[2] = {sweep_depths[d][0] * m->cube_mm, sweep_depths[d][1] * m->cube_mm};
        point p;
        if (best_of(b, COH_POLYGRID_ADAPTIVE, dd, c->tols, c->ntols, m->flat_sweeps[t] + 16, m->q,
                    m->L0, c->targets[t], m->phi, m->phib, &p) != COH_SUCCESS)
          return fail("depth sweep");
        printf("  %4.2f/%4.2f   %7.0e  %9.3e  %11.4g  ", dd[0], dd[1], c->targets[t], p.error,
               p.updates);
        if (p.reached)
          printf("%6.2fx  sweeps %d/%d/%d\n", ratio(&m->curves[1][t], &p), p.sweeps[0], p.sweeps[1],
                 p.sweeps[2]);
        else
          printf("     -   (not reached in %d finest sweeps)\n", p.sweeps[2]);
      }
    printf("\n");
  }
  return 0;
}

/* Frames: the light turned by 2 degrees per frame, cold against warm, flat and hierarchical. */
static int run_frames(bench *b, const model *m, double coarse_tol, double ref_tol, int frames,
                      frame *fr, double sum[2][2]) {
  const size_t N = m->N, NB = m->NB;
  float *wphi[2] = {calloc(N, sizeof(float)), calloc(N, sizeof(float))};
  float *wphib[2] = {calloc(NB, sizeof(float)), calloc(NB, sizeof(float))};
  coh_polygrid_plan *hplan = NULL; /* the warm hierarchy's own plan: its coarse levels persist */
  int rc = 0;
  if (!wphi[0] || !wphi[1] || !wphib[0] || !wphib[1]) {
    rc = (fprintf(stderr, "bench_polygrid: out of memory\n"), 3);
    goto done;
  }
  if (coh_polygrid_plan_create(b->ctx, &b->g, b->levels, COH_POLYGRID_CONSERVATIVE, b->C, b->kappa,
                               b->mu, NULL, &hplan) != COH_SUCCESS) {
    rc = fail("plan");
    goto done;
  }
  for (int f = 0; f <= frames && !rc; f++) {
    coh_polygrid_solve_report rr;
    light(b, 30.0 + 2.0 * f, m->q);
    if (reference(b, m->q, ref_tol, f > 0, m->ref_phi, m->ref_phib, m->L0, &rr) != COH_SUCCESS) {
      rc = fail("frame reference");
      break;
    }
    fr[f].ref_seconds = rr.seconds;
    fr[f].ref_sweeps = rr.sweeps[0];
    for (int s = 0; s < 2 && !rc; s++) {
      const coh_polygrid_scheme scheme = s ? COH_POLYGRID_HIERARCHICAL : COH_POLYGRID_FLAT;
      coh_polygrid_solve_options o = options(scheme, NULL, 400000, coarse_tol, m->L0, HEADLINE, 0);
      coh_polygrid_solve_report r;
      if (coh_polygrid_plan_solve(b->plan, m->q, &o, m->phi, m->phib, &r) != COH_SUCCESS) {
        rc = fail("cold frame");
        break;
      }
      record(&r, HEADLINE, s ? coarse_tol : 0.0, &fr[f].cold[s]);
      o.warm = f > 0; /* frame 0: a cold start for the chain */
      if (coh_polygrid_plan_solve(s ? hplan : b->plan, m->q, &o, wphi[s], wphib[s], &r) !=
          COH_SUCCESS) {
        rc = fail("warm frame");
        break;
      }
      record(&r, HEADLINE, s ? coarse_tol : 0.0, &fr[f].warm[s]);
    }
  }
  if (rc) goto done;
  printf("frames (%g mm cubes): light turned by 2 deg per frame, each to error %.3g against its "
         "own converged solution (hierarchical coarse_tol %.0e)\n"
         "  frame  angle   flat cold   flat warm  ratio  (s cold / warm)     hier cold   hier warm "
         " ratio  (s cold / warm)\n",
         m->cube_mm, HEADLINE, coarse_tol);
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
done:
  coh_polygrid_plan_destroy(&hplan);
  for (int s = 0; s < 2; s++) {
    free(wphi[s]);
    free(wphib[s]);
  }
  return rc;
}

static double finite_or(double v) { return isfinite(v) ? v : -1.0; }

static void json_model(FILE *f, const config *c, const model *m, const char *end) {
  fprintf(f,
          "    {\"cube_mm\": %.6g, \"thickness_mm\": %.6g, \"cubes\": %d, \"genus\": %ld, "
          "\"nodes\": %zu, \"boundary_nodes\": %zu,\n     \"reference_sweeps\": %d, "
          "\"reference_change\": %.3g,\n     \"adaptive_depths\": [%.6g, %.6g], "
          "\"adaptive_depths_rule\": \"%s\",\n",
          m->cube_mm, 2.0 * m->cube_mm, m->ncubes, m->genus, m->N, m->NB, m->ref_sweeps,
          m->ref_change, m->depths[0], m->depths[1],
          m->manual ? "given (--depths)" : "most fixed nodes with floor < headline error");
  const coh_polygrid_depth_report *r = &m->drep;
  fprintf(f,
          "     \"depth_choice\": {\"error_target\": %.6g, \"chosen\": %ld, \"sweeps\": %.0f, "
          "\"seconds\": %.4g, \"candidates\": [",
          r->error_target, r->chosen, r->sweeps, r->seconds);
  for (size_t k = 0; k < r->count; k++) {
    const coh_polygrid_depth_candidate *d = &r->candidates[k];
    fprintf(f,
            "%s\n       {\"depths\": [%.6g, %.6g], \"steps\": [%d, %d], \"fixed\": [%zu, %zu], "
            "\"floor\": %.6g, \"converged\": %s}",
            k ? "," : "", d->depths[0], d->depths[1], d->steps[0], d->steps[1], d->fixed[0],
            d->fixed[1], d->floor, d->converged ? "true" : "false");
  }
  fprintf(f, "]},\n     \"curves\": {\n");
  for (int s = 0; s < 3; s++) {
    fprintf(f, "      \"%s\": [\n", NAMES[s]);
    for (int t = 0; t < c->nt; t++) {
      fprintf(f, "        ");
      json_point(f, &m->curves[s][t], c->targets[t], t + 1 < c->nt ? ",\n" : "\n");
    }
    fprintf(f, "      ]%s\n", s < 2 ? "," : "");
  }
  fprintf(f,
          "     },\n     \"flat_over_hierarchical\": %.6g, \"hierarchical_over_adaptive\": %.6g, "
          "\"hierarchical_over_adaptive_by_target\": [",
          finite_or(m->r_fh), finite_or(m->r_ha));
  for (int t = 0; t < c->nt; t++)
    fprintf(f, "%s%.6g", t ? ", " : "", finite_or(ratio(&m->curves[1][t], &m->curves[2][t])));
  fprintf(f, "],\n     \"adaptive_per_target\": [");
  for (int t = 0; t < c->nt; t++) {
    fprintf(f, "%s\n       {\"depths\": [%.6g, %.6g], \"hierarchical_over_adaptive\": %.6g, ",
            t ? "," : "", m->per_target_depths[t][0], m->per_target_depths[t][1],
            finite_or(ratio(&m->curves[1][t], &m->per_target[t])));
    fprintf(f, "\"point\": ");
    json_point(f, &m->per_target[t], c->targets[t], "}");
  }
  fprintf(f, "],\n     \"device_bytes\": %zu, \"bytes_per_node\": %.6g}%s\n", m->info.device_bytes,
          m->info.bytes_per_node, end);
}

static int write_json(const char *json_path, const bench *b, const config *c, const model *models,
                      int nmodels, const frame *fr, int frames, double sum[2][2]) {
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.tmp", json_path);
  FILE *f = fopen(tmp, "w");
  if (!f) return fprintf(stderr, "bench_polygrid: cannot write %s\n", tmp), 3;
  const model *m0 = &models[0];
  fprintf(f,
          "{\n  \"device\": \"%s\",\n  \"quick\": %s,\n  \"res\": %d,\n  \"levels\": %d,\n"
          "  \"reference_tol\": %.3g,\n  \"headline_error\": %.3g,\n"
          "  \"headline_model\": \"the first of models (cube_mm %g)\",\n"
          "  \"flat_over_hierarchical\": %.6g,\n  \"hierarchical_over_adaptive\": %.6g,\n"
          "  \"models\": [\n",
          coh_ctx_device(b->ctx)->id, c->quick ? "true" : "false", b->R, b->levels, c->ref_tol,
          HEADLINE, m0->cube_mm, finite_or(m0->r_fh), finite_or(m0->r_ha));
  for (int k = 0; k < nmodels; k++)
    json_model(f, c, &models[k], k + 1 < nmodels ? "," : "");
  fprintf(f, "  ],\n  \"frames\": [\n");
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
          finite_or(sum[0][0] / sum[0][1]), finite_or(sum[1][0] / sum[1][1]), m0->info.device_bytes,
          m0->info.bytes_per_node);
  if (fclose(f) != 0 || rename(tmp, json_path) != 0) {
    remove(tmp);
    return fprintf(stderr, "bench_polygrid: cannot write %s\n", json_path), 3;
  }
  printf("json: %s\n", json_path);
  return 0;
}

int main(int argc, char **argv) {
  int quick = 0, depth_sweep = 0, frames = -1;
  /* the models' scales against the diffusion length (1/sigma_tr 1.7 mm): the headline first */
  double cube_mm[MAX_MODELS] = {3.0, 1.0}; /* the thick model first: the headline */
  int nmodels = 2;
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
    else if (!strcmp(argv[i], "--cube-mm") && more) {
      const char *v = argv[++i];
      for (nmodels = 0; nmodels < MAX_MODELS && *v;) {
        char *end = NULL;
        cube_mm[nmodels] = strtod(v, &end);
        if (end == v) break;
        nmodels++;
        v = *end == ',' ? end + 1 : end;
        if (!*end) break;
      }
      if (nmodels == 0 || *v) nmodels = -1;
    } else {
      printf("usage: bench_polygrid [--quick] [--device D] [--json FILE] [--plot FILE.png] "
             "[--depths A,B] [--depth-sweep] [--frames N] [--cube-mm S[,S..]]\n");
      return strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  for (int k = 0; k < nmodels; k++)
    if (!(cube_mm[k] > 0.0 && cube_mm[k] <= 100.0)) nmodels = -1;
  if (nmodels < 1)
    return fprintf(stderr, "bench_polygrid: --cube-mm S[,S..]: up to %d sizes, 0 < S <= 100\n",
                   MAX_MODELS),
           2;
  bench b;
  memset(&b, 0, sizeof b);
  b.R = quick ? 8 : 12;
  b.levels = 3;
  b.C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  if (frames < 0) frames = quick ? 2 : 5;
  if (frames > MAX_FRAMES - 1) return fprintf(stderr, "bench_polygrid: --frames <= 7\n"), 2;
  double manual[2] = {0.0, 0.0};
  if (depth_arg && sscanf(depth_arg, "%lf,%lf", &manual[0], &manual[1]) != 2)
    return fprintf(stderr, "bench_polygrid: --depths A,B (mm, finest level first)\n"), 2;
  const double targets_full[] = {1e-1, 3e-2, 1e-2, 5e-3, 1e-3, 1e-4, 1e-5};
  const double targets_quick[] = {1e-1, 1e-2, 5e-3, 1e-3};
  const double tols_full[] = {1e-3, 1e-4, 1e-5}, tols_quick[] = {1e-4};
  config c;
  memset(&c, 0, sizeof c);
  c.quick = quick;
  c.depth_sweep = depth_sweep;
  c.targets = quick ? targets_quick : targets_full;
  c.nt = quick ? 4 : 7;
  c.tols = quick ? tols_quick : tols_full;
  c.ntols = quick ? 1 : 3;
  c.ref_tol = quick ? 1e-8 : 1e-9;
  c.manual_depths = depth_arg ? manual : NULL;

  if (coh_ctx_create(&b.ctx, device) != COH_SUCCESS) return fail("device");
  printf("bench_polygrid on %s (%s)%s\n", coh_ctx_device(b.ctx)->id, coh_ctx_device(b.ctx)->name,
         quick ? ", --quick" : "");
  printf("material: sigma_a %.2f, sigma_s' 1 + 0.4 sin(1.3x) cos(0.9y) + 0.2 sin(2z) per mm; "
         "C = %.4f; light travelling (cos a, 0.25, -sin a), a = 30 deg\n",
         SIGMA_A, b.C);
  printf("adaptive depths: %s\n",
         depth_arg ? "given by --depths"
                   : "chosen per model by coh_polygrid_choose_depths from the reference, before "
                     "any node-update measurement: of the candidates h/2 + k h per level (or "
                     "nothing fixed), the most fixed nodes whose converged error (floor) is "
                     "below the headline error");
  printf("timings: a shared 2-core machine (noisy), kernel builds excluded\n\n");

  model models[MAX_MODELS];
  memset(models, 0, sizeof models);
  frame fr[MAX_FRAMES];
  memset(fr, 0, sizeof fr);
  double sum[2][2] = {{0, 0}, {0, 0}};
  int rc = 0;
  for (int k = 0; k < nmodels && !rc; k++) {
    rc = model_open(&b, cube_mm[k], &models[k]);
    if (!rc) rc = measure(&b, &c, &models[k]);
    if (!rc && plot_path) { /* the headline model's at FILE.png, the others' at FILE_Smm.png */
      char path[4096];
      const size_t len = strlen(plot_path);
      const int png = len > 4 && !strcmp(plot_path + len - 4, ".png");
      if (k == 0)
        snprintf(path, sizeof path, "%s", plot_path);
      else
        snprintf(path, sizeof path, "%.*s_%gmm.png", (int)(png ? len - 4 : len), plot_path,
                 cube_mm[k]);
      plot(path, models[k].curves, c.nt);
    }
    if (!rc && k == 0) { /* frames and memory: the headline model */
      rc = run_frames(&b, &models[0], models[0].curves[1][headline_index(&c)].coarse_tol, c.ref_tol,
                      frames, fr, sum);
      printf("memory: %zu device bytes for %zu + %zu finest nodes, 3 levels: %.1f bytes per node "
             "(target <= 64)\n\n",
             models[0].info.device_bytes, models[0].info.nodes[0], models[0].info.boundary[0],
             models[0].info.bytes_per_node);
    }
    model_release(&b);
  }
  if (!rc) {
    printf("summary, hierarchical / adaptive node updates at error %.3g (target >= 1.5x):",
           HEADLINE);
    for (int k = 0; k < nmodels; k++)
      printf(" %g mm cubes (%g mm thick) %.2fx with depths %.4g/%.4g mm;", models[k].cube_mm,
             2.0 * models[k].cube_mm, models[k].r_ha, models[k].depths[0], models[k].depths[1]);
    printf("\n");
  }
  if (!rc && json_path) rc = write_json(json_path, &b, &c, models, nmodels, fr, frames, sum);
  for (int k = 0; k < nmodels; k++)
    model_free(&models[k]);
  coh_ctx_destroy(&b.ctx);
  return rc;
}
