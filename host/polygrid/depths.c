/* The adaptive scheme's depths chosen by a stated rule (include/coh/polygrid.h,
 * coh_polygrid_choose_depths; docs/polygrid.md "Choosing the depths"): the thesis' "depths such
 * that the final error is less than 0.5%" evaluated over a fixed grid of candidates, the one
 * fixing the most nodes kept. Node-update counts are not looked at.
 *
 * Evaluation order (for speed; every candidate is still evaluated to convergence): the coarsest
 * level is solved once; each finer level runs through its options k = 0, 1, .., K, none, each
 * relaxed from the previous option's converged result (the nodes that option fixed still hold
 * the prolonged values, and the fixed point does not depend on the start), and for each option
 * the next finer level starts again from its prolongation. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/plan_internal.h"

#define MAX_CHOSEN (COH_POLYGRID_MAX_LEVELS - 1)
/* the public candidate's per-level arrays hold every level but the coarsest */
_Static_assert(sizeof(((coh_polygrid_depth_candidate *)0)->steps) / sizeof(int) == MAX_CHOSEN,
               "coh_polygrid_depth_candidate's arrays: COH_POLYGRID_MAX_LEVELS - 1 entries");

coh_polygrid_depth_options coh_polygrid_depth_defaults(void) {
  coh_polygrid_depth_options o;
  memset(&o, 0, sizeof o);
  o.error_target = 0.005;
  o.tol = 1e-6;
  o.max_sweeps = 200000;
  o.max_steps = 0;
  return o;
}

void coh_polygrid_depth_report_free(coh_polygrid_depth_report *r) {
  if (!r) return;
  free(r->candidates);
  r->candidates = NULL;
  r->count = 0;
}

/* A level's options: k = 0..K (the nodes more than k cell steps deep fixed), then none. */
typedef struct level_options {
  int count;           /* K + 2 */
  int *steps;          /* per node: cell steps below the surface */
  size_t *fixed;       /* per option */
  unsigned char *mask; /* scratch: the current option's mask */
} level_options;

typedef struct search {
  coh_polygrid_plan *plan;
  const float *reference;
  const coh_polygrid_depth_options *o;
  level_options opt[MAX_CHOSEN];
  int current[MAX_CHOSEN]; /* the option of every level on the current path */
  int live_ok[MAX_CHOSEN]; /* that level converged on the current path */
  coh_polygrid_depth_candidate *out;
  size_t next;
  double sweeps;
} search;

static coh_status level_setup(const coh_polygrid_level *L, int max_steps, level_options *lo) {
  const size_t n = L->grid.nodes;
  double *depth = coh_malloc(n * sizeof *depth, "depths");
  lo->steps = coh_malloc(n * sizeof *lo->steps, "depth steps");
  lo->mask = coh_malloc(n, "the fixed nodes");
  coh_status st = depth && lo->steps && lo->mask ? coh_polygrid_depths(&L->grid, depth)
                                                 : COH_ERROR_OUT_OF_MEMORY;
  int deepest = 0;
  for (size_t p = 0; st == COH_SUCCESS && p < n; p++) {
    /* a node no surface reaches (depth -1) is never fixed, as in coh_polygrid_fixed_mask */
    lo->steps[p] = depth[p] < 0.0 ? -1 : (int)lround((depth[p] - 0.5 * L->grid.h) / L->grid.h);
    if (lo->steps[p] > deepest) deepest = lo->steps[p];
  }
  free(depth);
  if (st != COH_SUCCESS) return st;
  int K = deepest - 1; /* k = deepest - 1 fixes the deepest nodes only; deeper k fix none */
  if (max_steps > 0 && K > max_steps) K = max_steps;
  if (K < -1) K = -1;
  lo->count = K + 2;
  lo->fixed = coh_calloc((size_t)lo->count, sizeof *lo->fixed, "fixed counts");
  if (!lo->fixed) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < n; p++)
    for (int k = 0; k <= K; k++)
      lo->fixed[k] += lo->steps[p] > k;
  return COH_SUCCESS;
}

static int option_steps(const level_options *lo, int i) { return i == lo->count - 1 ? -1 : i; }

/* Relaxes level l with option i from its current phi; records whether it converged. */
static coh_status relax(search *s, int l, int i) {
  const level_options *lo = &s->opt[l];
  const int k = option_steps(lo, i);
  const coh_polygrid_level *L = &s->plan->level[l];
  for (size_t p = 0; p < L->grid.nodes; p++)
    lo->mask[p] = k >= 0 && lo->steps[p] > k;
  coh_polygrid_solve_report r;
  memset(&r, 0, sizeof r);
  coh_status st =
      coh_polygrid_relax_level(s->plan, l, lo->mask, s->o->max_sweeps, s->o->tol, NULL, 0.0, &r);
  if (st != COH_SUCCESS) return st;
  s->current[l] = i;
  s->live_ok[l] = r.sweeps[0] < s->o->max_sweeps || r.last_change < s->o->tol;
  s->sweeps += r.sweeps[0];
  if (l == 0) {
    coh_polygrid_depth_candidate *c = &s->out[s->next++];
    memset(c, 0, sizeof *c);
    c->converged = 1;
    for (int m = 0; m < s->plan->levels - 1; m++) {
      const level_options *om = &s->opt[m];
      const int km = option_steps(om, s->current[m]);
      const double h = s->plan->level[m].grid.h;
      c->steps[m] = km;
      c->depths[m] = km < 0 ? 0.0 : 0.5 * h + km * h;
      c->fixed[m] = km < 0 ? 0 : om->fixed[km];
      c->fixed_total += c->fixed[m];
      c->converged &= s->live_ok[m];
    }
    c->sweeps = r.sweeps[0];
    const coh_polygrid_level *F = &s->plan->level[0];
    c->floor =
        coh_polygrid_radiance_error(F->phi_b, F->q, s->reference, F->grid.boundary, s->plan->C);
  }
  return COH_SUCCESS;
}

/* Every option of level l (and below it, of the finer levels) from level l + 1's solution. */
static coh_status walk(search *s, int l) {
  coh_polygrid_prolong(s->plan, l, 0);
  for (int i = 0; i < s->opt[l].count; i++) {
    coh_status st = relax(s, l, i);
    if (st == COH_SUCCESS && l > 0) st = walk(s, l - 1);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}

/* More fixed nodes first; equal counts: shallower depths, the finest level compared first. */
static int better(const coh_polygrid_depth_candidate *a, const coh_polygrid_depth_candidate *b,
                  int n) {
  if (a->fixed_total != b->fixed_total) return a->fixed_total > b->fixed_total;
  for (int m = 0; m < n; m++) {
    const long ka = a->steps[m] < 0 ? 1L << 30 : a->steps[m];
    const long kb = b->steps[m] < 0 ? 1L << 30 : b->steps[m];
    if (ka != kb) return ka < kb;
  }
  return 0;
}

long coh_polygrid_depth_select(coh_polygrid_depth_report *r, double error_target, double *depths) {
  if (!r) return -1;
  long chosen = -1;
  const int n = r->levels - 1;
  for (size_t c = 0; c < r->count; c++) {
    const coh_polygrid_depth_candidate *k = &r->candidates[c];
    if (k->converged && k->floor < error_target &&
        (chosen < 0 || better(k, &r->candidates[chosen], n)))
      chosen = (long)c;
  }
  for (int l = 0; depths && l < n; l++)
    depths[l] = chosen >= 0 ? r->candidates[chosen].depths[l] : 0.0;
  r->chosen = chosen;
  r->error_target = error_target;
  return chosen;
}

coh_status coh_polygrid_choose_depths(coh_polygrid_plan *plan, const float *q,
                                      const float *reference, const coh_polygrid_depth_options *opt,
                                      double *depths, coh_polygrid_depth_report *report) {
  if (report) memset(report, 0, sizeof *report);
  if (!plan || !q || !depths || !report)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid choose depths: NULL argument");
  if (!reference)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid choose depths: needs the reference radiance L0 (the converged "
                    "flat solution)");
  const coh_polygrid_depth_options o = opt ? *opt : coh_polygrid_depth_defaults();
  if (!(o.error_target > 0.0) || !isfinite(o.error_target) || !(o.tol > 0.0) || o.max_sweeps < 1 ||
      o.max_steps < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid choose depths: error target %g (> 0), tol %g (> 0), max sweeps %d "
                    "(>= 1), max steps %d (>= 0)",
                    o.error_target, o.tol, o.max_sweeps, o.max_steps);
  if (plan->levels < 2)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid choose depths: the plan has 1 level; the adaptive scheme needs a "
                    "hierarchy (levels >= 2)");
  coh_polygrid_level *F = &plan->level[0];
  for (size_t i = 0; i < F->grid.boundary; i++)
    if (!(q[i] >= 0.0f) || !isfinite(q[i]) || !isfinite(reference[i]))
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "polygrid choose depths: boundary node %zu has light q = %g, reference %g", i,
                      (double)q[i], (double)reference[i]);
  const double t0 = coh_now_seconds();
  const int top = plan->levels - 1;
  search s;
  memset(&s, 0, sizeof s);
  s.plan = plan;
  s.reference = reference;
  s.o = &o;
  coh_status st = COH_SUCCESS;
  size_t count = 1;
  for (int l = 0; l < top; l++) {
    COH_TRY(st, level_setup(&plan->level[l], o.max_steps, &s.opt[l]));
    if (!coh_mul_size(count, (size_t)s.opt[l].count, &count)) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid choose depths: the candidates (every level's options combined) "
                    "overflow a count; limit max_steps");
      goto cleanup;
    }
  }
  s.out = coh_calloc(count, sizeof *s.out, "the depth candidates");
  if (!s.out) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  /* the coarsest level once, from zero, converged */
  memcpy(F->q, q, F->grid.boundary * sizeof(float));
  coh_polygrid_restrict_light(plan, top);
  coh_polygrid_level *T = &plan->level[top];
  memset(T->phi, 0, T->grid.nodes * sizeof(float));
  memset(T->phi_b, 0, T->grid.boundary * sizeof(float));
  coh_polygrid_solve_report r;
  COH_TRY(st, coh_polygrid_relax_level(plan, top, NULL, o.max_sweeps, o.tol, NULL, 0.0, &r));
  const int top_ok = r.sweeps[0] < o.max_sweeps || r.last_change < o.tol;
  s.sweeps += r.sweeps[0];
  COH_TRY(st, walk(&s, top - 1));
  for (size_t c = 0; c < s.next; c++)
    s.out[c].converged &= top_ok;
  report->levels = plan->levels;
  report->count = s.next;
  report->candidates = s.out;
  report->sweeps = s.sweeps;
  s.out = NULL;
  const long chosen = coh_polygrid_depth_select(report, o.error_target, depths);
  report->seconds = coh_now_seconds() - t0;
  if (chosen < 0) {
    double best = INFINITY;
    for (size_t c = 0; c < report->count; c++)
      best = fmin(best, report->candidates[c].floor);
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid choose depths: no candidate reaches error %g (the lowest floor is %g): "
                  "is the reference this light's converged solution?",
                  o.error_target, best);
  }
cleanup:
  for (int l = 0; l < plan->levels; l++)
    plan->level[l].solved = 0; /* the levels hold candidates' results, not a solve's */
  for (int l = 0; l < MAX_CHOSEN; l++) {
    free(s.opt[l].steps);
    free(s.opt[l].fixed);
    free(s.opt[l].mask);
  }
  free(s.out);
  return st;
}
