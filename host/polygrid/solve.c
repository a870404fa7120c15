/* Solves with a polygrid plan (include/coh/polygrid.h): flat, hierarchical (coarse to fine with
 * injection, §6.4.3) and adaptive (nodes below per-level depths fixed after the prolongation),
 * cold or warm: from the previous frame's solution, on the coarse levels their own results of
 * the plan's last solve (else the fine solution restricted), with corrections prolonged. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/plan_internal.h"

coh_polygrid_solve_options coh_polygrid_solve_defaults(void) {
  coh_polygrid_solve_options o;
  memset(&o, 0, sizeof o);
  o.scheme = COH_POLYGRID_FLAT;
  o.max_sweeps = 200000;
  o.coarse_tol = 1e-6;
  o.tol = 1e-7;
  o.error_target = 0.005;
  return o;
}

/* Means of the children: the fine level's values restricted to the coarse one. */
static void restrict_values(const coh_polygrid_level *f, const float *phi, const float *phi_b,
                            coh_polygrid_level *c, float *cphi, float *cphi_b) {
  memset(cphi, 0, c->grid.nodes * sizeof(float));
  memset(cphi_b, 0, c->grid.boundary * sizeof(float));
  for (size_t n = 0; n < f->grid.nodes; n++)
    cphi[f->parent[n]] += phi[n] / 8.0f;
  for (size_t i = 0; i < f->grid.boundary; i++)
    cphi_b[f->parent_b[i]] += phi_b[i] / 4.0f;
}

coh_status coh_polygrid_fixed_mask(const coh_polygrid_level *L, double depth_limit,
                                   unsigned char **out) {
  *out = NULL;
  double *depth = coh_malloc(L->grid.nodes * sizeof *depth, "depths");
  unsigned char *fixed = coh_calloc(L->grid.nodes, 1, "the fixed nodes");
  coh_status st = depth && fixed ? coh_polygrid_depths(&L->grid, depth) : COH_ERROR_OUT_OF_MEMORY;
  /* a node at the limit stays live: depths are sums of h, so h/2 + k h may differ by rounding */
  const double limit = depth_limit + 1e-6 * L->grid.h;
  for (size_t p = 0; st == COH_SUCCESS && p < L->grid.nodes; p++)
    fixed[p] = depth[p] > limit;
  free(depth);
  if (st != COH_SUCCESS) {
    free(fixed);
    return st;
  }
  *out = fixed;
  return COH_SUCCESS;
}

void coh_polygrid_restrict_light(coh_polygrid_plan *p, int top) {
  for (int l = 0; l < top; l++) {
    coh_polygrid_level *f = &p->level[l], *c = &p->level[l + 1];
    memset(c->q, 0, c->grid.boundary * sizeof(float));
    for (size_t i = 0; i < f->grid.boundary; i++)
      c->q[f->parent_b[i]] += f->q[i] / 4.0f;
  }
}

void coh_polygrid_prolong(coh_polygrid_plan *p, int l, int warm) {
  coh_polygrid_level *L = &p->level[l];
  const coh_polygrid_level *c = &p->level[l + 1];
  for (size_t k = 0; k < L->grid.nodes; k++) {
    const size_t up = L->parent[k];
    L->phi[k] = warm ? L->previous[k] + (c->phi[up] - c->previous[up]) : c->phi[up];
  }
  for (size_t i = 0; i < L->grid.boundary; i++) {
    const size_t up = L->parent_b[i];
    L->phi_b[i] = warm ? L->previous_b[i] + (c->phi_b[up] - c->previous_b[up]) : c->phi_b[up];
  }
}

coh_status coh_polygrid_plan_solve(coh_polygrid_plan *p, const float *q,
                                   const coh_polygrid_solve_options *opt, float *phi, float *phi_b,
                                   coh_polygrid_solve_report *report) {
  if (!p || !q || !phi || !phi_b)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid solve: NULL argument");
  const coh_polygrid_solve_options o = opt ? *opt : coh_polygrid_solve_defaults();
  if (o.scheme < COH_POLYGRID_FLAT || o.scheme > COH_POLYGRID_ADAPTIVE || o.max_sweeps < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid solve: scheme %d, %d sweeps",
                    (int)o.scheme, o.max_sweeps);
  if (o.scheme == COH_POLYGRID_ADAPTIVE && !o.depths)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid solve: the adaptive scheme needs depths");
  const size_t nb0 = p->level[0].grid.boundary;
  for (size_t i = 0; i < nb0; i++)
    if (!(q[i] >= 0.0f) || !isfinite(q[i]))
      return coh_fail(COH_ERROR_BAD_INPUT, "polygrid solve: boundary node %zu has light q = %g", i,
                      (double)q[i]);
  const double t0 = coh_now_seconds();
  const int top = o.scheme == COH_POLYGRID_FLAT ? 0 : p->levels - 1;
  coh_polygrid_solve_report rep;
  memset(&rep, 0, sizeof rep);
  rep.levels = top + 1;
  rep.error = rep.relative_l2 = -1.0;
  coh_status st = COH_SUCCESS;
  for (int l = 0; l < p->levels; l++)
    if (l > top) p->level[l].solved = 0; /* not this solve's: stale for the next warm one */
  /* the light on every level (means of the 2 x 2 children), the previous solution likewise */
  coh_polygrid_level *L0 = &p->level[0];
  memcpy(L0->q, q, nb0 * sizeof(float));
  if (o.warm) {
    memcpy(L0->previous, phi, L0->grid.nodes * sizeof(float));
    memcpy(L0->previous_b, phi_b, nb0 * sizeof(float));
  }
  coh_polygrid_restrict_light(p, top);
  for (int l = 0; o.warm && l < top; l++) {
    coh_polygrid_level *f = &p->level[l], *c = &p->level[l + 1];
    if (c->solved) {
      memcpy(c->previous, c->phi, c->grid.nodes * sizeof(float));
      memcpy(c->previous_b, c->phi_b, c->grid.boundary * sizeof(float));
    } else {
      restrict_values(f, f->previous, f->previous_b, c, c->previous, c->previous_b);
    }
  }
  for (int l = top; l >= 0; l--) {
    coh_polygrid_level *L = &p->level[l];
    const size_t n = L->grid.nodes, nb = L->grid.boundary;
    const double tp = coh_now_seconds();
    if (l == top) { /* the coarsest level: from zero or from the previous solution */
      if (o.warm) {
        memcpy(L->phi, L->previous, n * sizeof(float));
        memcpy(L->phi_b, L->previous_b, nb * sizeof(float));
      } else {
        memset(L->phi, 0, n * sizeof(float));
        memset(L->phi_b, 0, nb * sizeof(float));
      }
    } else { /* injection of the coarser solution (warm: of its correction) */
      coh_polygrid_prolong(p, l, o.warm);
      rep.prolonged += (double)(n + nb);
    }
    rep.prolong_seconds += coh_now_seconds() - tp;
    unsigned char *fixed = NULL;
    if (o.scheme == COH_POLYGRID_ADAPTIVE && l < top && o.depths[l] > 0.0)
      COH_TRY(st, coh_polygrid_fixed_mask(L, o.depths[l], &fixed));
    const int finest = l == 0;
    coh_polygrid_solve_report r;
    memset(&r, 0, sizeof r);
    st = coh_polygrid_relax_level(p, l, fixed, o.max_sweeps, finest ? o.tol : o.coarse_tol,
                                  finest ? o.reference : NULL, o.error_target, &r);
    free(fixed);
    if (st != COH_SUCCESS) goto cleanup;
    L->solved = 1;
    const int k = top - l; /* report coarsest first */
    rep.sweeps[k] = r.sweeps[0];
    rep.nodes[k] = n + nb;
    rep.active[k] = r.active[0];
    rep.node_updates += (double)r.sweeps[0] * (double)r.active[0];
    if (finest) {
      rep.error = r.error;
      rep.relative_l2 = r.error >= 0.0 ? sqrt(r.error) : -1.0;
      rep.last_change = r.last_change;
    }
  }
  memcpy(phi, L0->phi, L0->grid.nodes * sizeof(float));
  memcpy(phi_b, L0->phi_b, nb0 * sizeof(float));
  rep.seconds = coh_now_seconds() - t0;
  if (report) *report = rep;
cleanup:
  return st;
}
