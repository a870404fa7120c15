/* The polygrid hierarchy (§6.4.3): the same polycube at R, R/2, ... cells per cube; coarser
 * material as the mean of the 8 children (boundary q of the 2 x 2), coarse-to-fine solves with
 * injection (each child takes its parent's value). Level 0 below is the finest. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/polygrid_internal.h"

/* The parent (in the level with res / 2) of fine node n. */
static size_t parent_node(const coh_polygrid *f, size_t n) {
  const size_t R = (size_t)f->res, r = R / 2, b = n / (R * R * R), l = n % (R * R * R);
  const size_t x = l % R / 2, y = l / R % R / 2, z = l / (R * R) / 2;
  return b * r * r * r + x + r * (y + r * z);
}

typedef struct level {
  coh_polygrid g;
  float *kappa, *mu, *source, *q, *phi, *phib;
  size_t *up_node, *up_boundary; /* parents in the next coarser level */
} level;

static void free_level(level *l) {
  coh_polygrid_free(&l->g);
  free(l->kappa);
  free(l->mu);
  free(l->source);
  free(l->q);
  free(l->phi);
  free(l->phib);
  free(l->up_node);
  free(l->up_boundary);
  memset(l, 0, sizeof *l);
}

static coh_status alloc_level(level *l) {
  const size_t n = l->g.nodes, nb = l->g.boundary ? l->g.boundary : 1;
  l->kappa = coh_calloc(n, sizeof(float), "level kappa");
  l->mu = coh_calloc(n, sizeof(float), "level mu");
  l->source = coh_calloc(n, sizeof(float), "level source");
  l->q = coh_calloc(nb, sizeof(float), "level q");
  l->phi = coh_calloc(n, sizeof(float), "level phi");
  l->phib = coh_calloc(nb, sizeof(float), "level phi_b");
  return l->kappa && l->mu && l->source && l->q && l->phi && l->phib ? COH_SUCCESS
                                                                     : COH_ERROR_OUT_OF_MEMORY;
}

/* Coarse material and q as means of the children (counts: 8 per cell, 4 per face node). */
static coh_status restrict_level(level *f, level *c) {
  f->up_node = coh_malloc(f->g.nodes * sizeof(size_t), "parents");
  f->up_boundary = coh_malloc((f->g.boundary ? f->g.boundary : 1) * sizeof(size_t), "parents");
  if (!f->up_node || !f->up_boundary) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t n = 0; n < f->g.nodes; n++) {
    const size_t p = f->up_node[n] = parent_node(&f->g, n);
    c->kappa[p] += f->kappa[n] / 8.0f;
    c->mu[p] += f->mu[n] / 8.0f;
    c->source[p] += f->source[n] / 8.0f;
  }
  const size_t R = (size_t)f->g.res; /* face entry u + R v has the parent u/2 + (R/2)(v/2) */
  for (size_t b = 0; b < f->g.cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int fb = f->g.boundary_base[6 * b + d], cb = c->g.boundary_base[6 * b + d];
      if (fb < 0) continue;
      for (size_t e = 0; e < R * R; e++) {
        const size_t child = (size_t)fb + e;
        const size_t p = f->up_boundary[child] = (size_t)cb + e % R / 2 + R / 2 * (e / R / 2);
        c->q[p] += f->q[child] / 4.0f;
      }
    }
  return COH_SUCCESS;
}

coh_status coh_polygrid_solve_hierarchical(coh_ctx *ctx, const coh_polycube *pc, int res,
                                           int levels, double C, const float *kappa,
                                           const float *mu, const float *source, const float *q,
                                           int max_sweeps, double coarse_tol,
                                           const double *fix_below, const float *reference,
                                           double error_target, float *phi, float *phi_b,
                                           coh_polygrid_hierarchy_report *report) {
  if (!ctx || !pc || !kappa || !mu || !q || !phi || !phi_b)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid hierarchy: NULL argument");
  if (levels < 1 || levels > 8 || res % (1 << (levels - 1)) || res >> (levels - 1) < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid hierarchy: %d levels need R = %d divisible by 2^%d", levels, res,
                    levels - 1);
  level lv[8];
  memset(lv, 0, sizeof lv);
  coh_status st = COH_SUCCESS;
  coh_polygrid_hierarchy_report rep;
  memset(&rep, 0, sizeof rep);
  const double t0 = coh_now_seconds();
  for (int l = 0; l < levels; l++) {
    COH_TRY(st, coh_polygrid_from_polycube(pc, res >> l, &lv[l].g));
    COH_TRY(st, alloc_level(&lv[l]));
  }
  memcpy(lv[0].kappa, kappa, lv[0].g.nodes * sizeof(float));
  memcpy(lv[0].mu, mu, lv[0].g.nodes * sizeof(float));
  if (source) memcpy(lv[0].source, source, lv[0].g.nodes * sizeof(float));
  memcpy(lv[0].q, q, lv[0].g.boundary * sizeof(float));
  for (int l = 0; l + 1 < levels; l++)
    COH_TRY(st, restrict_level(&lv[l], &lv[l + 1]));
  rep.levels = levels;
  for (int l = levels - 1; l >= 0; l--) {
    level *L = &lv[l];
    if (l < levels - 1) { /* injection from the coarser level */
      for (size_t n = 0; n < L->g.nodes; n++)
        L->phi[n] = lv[l + 1].phi[L->up_node[n]];
      for (size_t b = 0; b < L->g.boundary; b++)
        L->phib[b] = lv[l + 1].phib[L->up_boundary[b]];
    }
    coh_polygrid_solve_report r;
    unsigned char *fixed = NULL;
    if (fix_below && l < levels - 1 && fix_below[l] > 0.0) {
      double *depth = coh_malloc(L->g.nodes * sizeof *depth, "depths");
      fixed = coh_calloc(L->g.nodes, 1, "the fixed nodes");
      st = depth && fixed ? coh_polygrid_depths(&L->g, depth) : COH_ERROR_OUT_OF_MEMORY;
      for (size_t p = 0; st == COH_SUCCESS && p < L->g.nodes; p++)
        fixed[p] = depth[p] > fix_below[l];
      free(depth);
      if (st != COH_SUCCESS) {
        free(fixed);
        goto cleanup;
      }
    }
    const int to_error = l == 0 && reference;
    st = coh_polygrid_relax_fixed(ctx, &L->g, C, L->kappa, L->mu, L->source, fixed, L->q,
                                  max_sweeps, to_error ? 0.0 : coarse_tol,
                                  to_error ? reference : NULL, error_target, L->phi, L->phib, &r);
    free(fixed);
    if (st != COH_SUCCESS) goto cleanup;
    const int k = levels - 1 - l; /* report coarsest first */
    rep.sweeps[k] = r.sweeps;
    rep.nodes[k] = L->g.nodes + L->g.boundary;
    rep.active[k] = r.active_nodes + L->g.boundary;
    rep.node_updates += (double)r.sweeps * (double)rep.active[k];
    if (l == 0) rep.error = r.error;
  }
  memcpy(phi, lv[0].phi, lv[0].g.nodes * sizeof(float));
  memcpy(phi_b, lv[0].phib, lv[0].g.boundary * sizeof(float));
  rep.seconds = coh_now_seconds() - t0;
  if (report) *report = rep;
cleanup:
  for (int l = 0; l < levels; l++)
    free_level(&lv[l]);
  return st;
}
