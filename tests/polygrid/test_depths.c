/* The adaptive depths chosen by coh_polygrid_choose_depths (docs/polygrid.md "Choosing the
 * depths"), checked against its rule with floors computed here through the solve API: the
 * chosen candidate's floor is below the target, every candidate fixing more nodes has a floor at
 * or above it (equal counts: the tie rule), the fixed counts agree with the solve's active
 * counts; a smaller target never fixes more; bad inputs fail with a message. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/diffusion.h"
#include "coh/polygrid.h"

static const double SA = 0.1, C = 2.6, TOL = 1e-7;
/* floors here and in the report converge from different starts: they may differ this much */
static const double AGREE = 0.03;

typedef struct model {
  coh_polycube pc;
  coh_polygrid g;
  float *kappa, *mu, *q, *L0, *phi, *phib, *L;
  coh_polygrid_plan *plan;
} model;

/* 3 x 2 x 2 cubes of 2 mm (4 mm thick: over two diffusion lengths), R 8, three levels; sigma_s'
 * varying along x and z; light on the faces that see -x. */
static void model_create(coh_ctx *ctx, model *m) {
  memset(m, 0, sizeof *m);
  int ijk[3 * 12], n = 0;
  for (int k = 0; k < 2; k++)
    for (int j = 0; j < 2; j++)
      for (int i = 0; i < 3; i++) {
        ijk[3 * n] = i;
        ijk[3 * n + 1] = j;
        ijk[3 * n + 2] = k;
        n++;
      }
  const double origin[3] = {0, 0, 0};
  CHECK_OK(coh_polycube_from_list(ijk, (size_t)n, 2.0, origin, &m->pc));
  CHECK_OK(coh_polygrid_from_polycube(&m->pc, 8, &m->g));
  const size_t N = m->g.nodes, NB = m->g.boundary;
  m->kappa = malloc(N * 4);
  m->mu = malloc(N * 4);
  m->phi = calloc(N, 4);
  m->q = malloc(NB * 4);
  m->L0 = malloc(NB * 4);
  m->L = malloc(NB * 4);
  m->phib = calloc(NB, 4);
  for (size_t p = 0; p < N; p++) {
    double x[3];
    coh_polygrid_node_position(&m->g, p, x);
    m->kappa[p] = (float)(1.0 / (3.0 * (SA + 1.0 + 0.4 * sin(1.3 * x[0]) * cos(0.9 * x[2]))));
    m->mu[p] = (float)SA;
  }
  for (size_t b = 0; b < NB; b++) {
    double x[3];
    coh_polygrid_boundary_position(&m->g, b, x, NULL);
    m->q[b] = x[0] < 1e-9 ? 3.0f : 0.0f;
  }
  CHECK_OK(coh_polygrid_plan_create(ctx, &m->g, 3, COH_POLYGRID_CONSERVATIVE, C, m->kappa, m->mu,
                                    NULL, &m->plan));
  /* the reference: the flat solve converged */
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.max_sweeps = 400000;
  o.tol = 1e-10;
  if (m->plan) CHECK_OK(coh_polygrid_plan_solve(m->plan, m->q, &o, m->phi, m->phib, NULL));
  coh_polygrid_radiance(&m->g, C, 1.0, m->phib, m->q, m->L0);
}

static void model_free(model *m) {
  coh_polygrid_plan_destroy(&m->plan);
  free(m->kappa);
  free(m->mu);
  free(m->q);
  free(m->L0);
  free(m->L);
  free(m->phi);
  free(m->phib);
  coh_polygrid_free(&m->g);
  coh_polycube_free(&m->pc);
}

/* The floor of depths through the public solve: adaptive, every level converged, the error
 * against L0 computed here; the fixed nodes per level (finest first) from the solve's report. */
static double floor_of(model *m, const double *depths, size_t *fixed) {
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = COH_POLYGRID_ADAPTIVE;
  o.depths = depths;
  o.max_sweeps = 400000;
  o.coarse_tol = TOL;
  o.tol = TOL;
  coh_polygrid_solve_report r;
  memset(&r, 0, sizeof r);
  CHECK_OK(coh_polygrid_plan_solve(m->plan, m->q, &o, m->phi, m->phib, &r));
  for (int l = 0; l < 2; l++) /* the report's levels run coarsest first */
    fixed[l] = r.nodes[2 - l] - r.active[2 - l];
  coh_polygrid_radiance(&m->g, C, 1.0, m->phib, m->q, m->L);
  double num = 0.0, den = 0.0;
  for (size_t b = 0; b < m->g.boundary; b++) {
    num += ((double)m->L[b] - m->L0[b]) * ((double)m->L[b] - m->L0[b]);
    den += (double)m->L0[b] * m->L0[b];
  }
  return num / den;
}

/* The tie rule: a before b when its depths are shallower (finest first; -1, nothing fixed, is the
 * deepest). */
static int shallower(const coh_polygrid_depth_candidate *a, const coh_polygrid_depth_candidate *b) {
  for (int l = 0; l < 2; l++) {
    const int ka = a->steps[l] < 0 ? 1 << 30 : a->steps[l];
    const int kb = b->steps[l] < 0 ? 1 << 30 : b->steps[l];
    if (ka != kb) return ka < kb;
  }
  return 0;
}

/* The candidate grid from the geometry alone: the slab is 4 mm (16 finest cells, 8 middle)
 * thick, so the deepest node is 7 finest / 3 middle cell steps below the surface and k runs to 6
 * / 2 (h = 0.25 / 0.5 mm); every pair (k0, k1), -1 for nothing fixed, exactly once, at index
 * i0 + 8 i1 (the finest option fastest, "none" last), depths h/2 + k h or 0. */
static void check_candidate_grid(const coh_polygrid_depth_report *rep) {
  static const int options[2] = {8, 4};
  static const double h[2] = {0.25, 0.5};
  int seen[8][4];
  memset(seen, 0, sizeof seen);
  for (size_t c = 0; c < rep->count && rep->count == 32; c++) {
    const coh_polygrid_depth_candidate *d = &rep->candidates[c];
    const int i[2] = {(int)(c % 8), (int)(c / 8)};
    for (int l = 0; l < 2; l++) {
      const int k = i[l] == options[l] - 1 ? -1 : i[l];
      const double depth = k < 0 ? 0.0 : 0.5 * h[l] + k * h[l];
      CHECK(d->steps[l] == k && fabs(d->depths[l] - depth) <= 1e-12,
            "candidate %zu level %d: k %d depth %.17g, expected k %d depth %g", c, l, d->steps[l],
            d->depths[l], k, depth);
      CHECK(d->converged, "candidate %zu did not converge", c);
    }
    if (d->steps[0] >= -1 && d->steps[0] < 7 && d->steps[1] >= -1 && d->steps[1] < 3)
      seen[d->steps[0] + 1][d->steps[1] + 1]++;
  }
  for (int a = 0; a < 8; a++)
    for (int b = 0; b < 4; b++)
      CHECK(seen[a][b] == 1, "steps %d / %d: %d candidates", a - 1, b - 1, seen[a][b]);
}

/* The rule at one target; returns the chosen candidate's fixed nodes (0 on failure). */
static size_t test_rule(model *m, double TARGET) {
  coh_polygrid_depth_options o = coh_polygrid_depth_defaults();
  o.error_target = TARGET;
  o.tol = TOL;
  double depths[2] = {-1, -1};
  coh_polygrid_depth_report rep;
  CHECK_OK(coh_polygrid_choose_depths(m->plan, m->q, m->L0, &o, depths, &rep));
  CHECK(rep.count == 8 * 4 && rep.levels == 3, "%zu candidates, %d levels", rep.count, rep.levels);
  check_candidate_grid(&rep);
  CHECK(rep.chosen >= 0 && (size_t)rep.chosen < rep.count, "chosen %ld", rep.chosen);
  if (rep.chosen < 0 || (size_t)rep.chosen >= rep.count) {
    coh_polygrid_depth_report_free(&rep);
    return 0;
  }
  const coh_polygrid_depth_candidate *c = &rep.candidates[rep.chosen];
  CHECK(depths[0] == c->depths[0] && depths[1] == c->depths[1], "depths %g %g", depths[0],
        depths[1]);
  size_t fixed[2];
  const double f = floor_of(m, depths, fixed);
  printf("  chosen: depths %.4g / %.4g mm (steps %d / %d), fixed %zu + %zu nodes, floor %.4g here, "
         "%.4g reported (target %g; %zu candidates, %.0f sweeps, %.2f s)\n",
         depths[0], depths[1], c->steps[0], c->steps[1], fixed[0], fixed[1], f, c->floor, TARGET,
         rep.count, rep.sweeps, rep.seconds);
  CHECK(f < TARGET, "the chosen depths' floor %g", f);
  CHECK(fixed[0] == c->fixed[0] && fixed[1] == c->fixed[1], "fixed %zu %zu, reported %zu %zu",
        fixed[0], fixed[1], c->fixed[0], c->fixed[1]);
  /* the solve at the chosen depths fixes something, and the choice is not the most-fixing
     candidate: the model exercises the rule (else this test would pass vacuously) */
  size_t most = 0, checked = 0;
  for (size_t k = 0; k < rep.count; k++)
    most = rep.candidates[k].fixed_total > most ? rep.candidates[k].fixed_total : most;
  CHECK(c->fixed_total > 0 && c->fixed_total < most, "chosen fixes %zu of at most %zu",
        c->fixed_total, most);
  for (size_t k = 0; k < rep.count; k++) {
    const coh_polygrid_depth_candidate *d = &rep.candidates[k];
    const int rival =
        d->fixed_total > c->fixed_total ||
        ((size_t)k != (size_t)rep.chosen && d->fixed_total == c->fixed_total && shallower(d, c));
    if (!rival) continue;
    checked++;
    size_t fx[2];
    const double fd = floor_of(m, d->depths, fx);
    printf("    rival %.4g / %.4g mm: fixed %zu + %zu, floor %.4g here, %.4g reported\n",
           d->depths[0], d->depths[1], fx[0], fx[1], fd, d->floor);
    CHECK(fx[0] == d->fixed[0] && fx[1] == d->fixed[1], "fixed %zu %zu, reported %zu %zu", fx[0],
          fx[1], d->fixed[0], d->fixed[1]);
    CHECK(fd >= TARGET * (1.0 - AGREE), "a candidate fixing more nodes has floor %g", fd);
    CHECK(fabs(fd - d->floor) <= AGREE * fd + 1e-7, "floor %g here, %g reported", fd, d->floor);
  }
  CHECK(checked > 0, "no candidate fixes more than the chosen one");
  /* the rule applied again to the same candidates gives the same choice */
  const long chosen = rep.chosen;
  double again[2];
  CHECK(coh_polygrid_depth_select(&rep, TARGET, again) == chosen && again[0] == depths[0] &&
            again[1] == depths[1],
        "select: %ld against %ld", rep.chosen, chosen);
  const size_t chosen_fixed = c->fixed_total;
  coh_polygrid_depth_report_free(&rep);
  return chosen_fixed;
}

/* coh_polygrid_depth_select on a hand-made report: the most fixed nodes among the converged
 * candidates with floor strictly below the target; equal counts to the shallower depths, the
 * finest level first, nothing fixed (-1) the deepest; NaN floors and unconverged candidates
 * never chosen. */
static void test_select(void) {
  coh_polygrid_depth_candidate c[7];
  memset(c, 0, sizeof c);
  static const struct {
    size_t fixed;
    double floor;
    int converged, k0, k1;
  } spec[7] = {
      {100, 0.004, 1, 1, 0},  /* 0: ties with 5, deeper at the finest level */
      {200, 0.005, 1, 0, 0},  /* 1: floor at the target: not below it */
      {300, 0.001, 0, 0, 0},  /* 2: not converged */
      {400, NAN, 1, 0, 0},    /* 3: no floor */
      {100, 0.002, 1, 0, -1}, /* 4: ties with 5, nothing fixed at the middle level */
      {100, 0.003, 1, 0, 1},  /* 5: the choice at 0.005 */
      {50, 0.0, 1, 2, 2},     /* 6: the only one below 0.001 */
  };
  for (int i = 0; i < 7; i++) {
    c[i].fixed_total = spec[i].fixed;
    c[i].floor = spec[i].floor;
    c[i].converged = spec[i].converged;
    c[i].steps[0] = spec[i].k0;
    c[i].steps[1] = spec[i].k1;
    c[i].depths[0] = 10.0 + i;
    c[i].depths[1] = 20.0 + i;
  }
  coh_polygrid_depth_report r;
  memset(&r, 0, sizeof r);
  r.levels = 3;
  r.count = 7;
  r.candidates = c;
  static const struct {
    double target;
    long chosen;
  } want[] = {{0.005, 5}, {0.0051, 1}, {0.001, 6}, {0.0, -1}, {NAN, -1}};
  for (size_t t = 0; t < sizeof want / sizeof want[0]; t++) {
    double d[2] = {-1.0, -1.0};
    const long got = coh_polygrid_depth_select(&r, want[t].target, d);
    const double d0 = want[t].chosen < 0 ? 0.0 : 10.0 + (double)want[t].chosen;
    const double d1 = want[t].chosen < 0 ? 0.0 : 20.0 + (double)want[t].chosen;
    CHECK(got == want[t].chosen && r.chosen == got && d[0] == d0 && d[1] == d1,
          "select at %g: %ld (depths %g %g), expected %ld", want[t].target, got, d[0], d[1],
          want[t].chosen);
  }
  CHECK(coh_polygrid_depth_select(NULL, 0.005, NULL) == -1, "select without a report");
}

static void test_bad_inputs(coh_ctx *ctx, model *m) {
  double depths[2];
  coh_polygrid_depth_report rep;
  CHECK_FAILS_WITH(coh_polygrid_choose_depths(m->plan, m->q, NULL, NULL, depths, &rep),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_polygrid_depth_options o = coh_polygrid_depth_defaults();
  o.error_target = 0.0;
  CHECK_FAILS_WITH(coh_polygrid_choose_depths(m->plan, m->q, m->L0, &o, depths, &rep),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_polygrid_plan *flat = NULL;
  CHECK_OK(coh_polygrid_plan_create(ctx, &m->g, 1, COH_POLYGRID_CONSERVATIVE, C, m->kappa, m->mu,
                                    NULL, &flat));
  if (flat)
    CHECK_FAILS_WITH(coh_polygrid_choose_depths(flat, m->q, m->L0, NULL, depths, &rep),
                     COH_ERROR_INVALID_ARGUMENT);
  coh_polygrid_plan_destroy(&flat);
  /* a reference of another problem (twice the radiance): no candidate's floor is below 0.005;
     the report still lists them */
  float *twice = malloc(m->g.boundary * 4);
  for (size_t b = 0; b < m->g.boundary; b++)
    twice[b] = 2.0f * m->L0[b];
  o = coh_polygrid_depth_defaults();
  o.max_steps = 1;
  CHECK_FAILS_WITH(coh_polygrid_choose_depths(m->plan, m->q, twice, &o, depths, &rep),
                   COH_ERROR_BAD_INPUT);
  CHECK(rep.count == 3 * 3 && rep.chosen == -1 && depths[0] == 0.0 && depths[1] == 0.0,
        "%zu candidates, chosen %ld", rep.count, rep.chosen);
  coh_polygrid_depth_report_free(&rep);
  free(twice);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_polygrid_depths", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_polygrid_depths");
  printf("device: %s\n", coh_ctx_device(ctx)->id);
  test_select();
  model m;
  model_create(ctx, &m);
  if (m.plan) {
    /* at 0.005 and 0.001: a smaller target shrinks the eligible set, so it never fixes more */
    const size_t loose = test_rule(&m, 0.005), tight = test_rule(&m, 0.001);
    CHECK(tight > 0 && tight <= loose, "fixed %zu at 0.001, %zu at 0.005", tight, loose);
    test_bad_inputs(ctx, &m);
  }
  model_free(&m);
  coh_ctx_destroy(&ctx);
  return check_finish("test_polygrid_depths");
}
