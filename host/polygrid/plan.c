/* The polygrid plan (include/coh/polygrid.h): the hierarchy's grids, material and coefficients,
 * uploaded once; the solves (host/polygrid/solve.c) only move phi and q. */
#include <stdlib.h>
#include <string.h>

#include <math.h>
#include <stdint.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/half.h"
#include "polygrid/plan_internal.h"

static void free_level(coh_polygrid_level *L, int owned) {
  if (owned) coh_polygrid_free(&L->grid);
  coh_polygrid_coefficients_free(&L->coef);
  free(L->kappa);
  free(L->mu);
  free(L->source);
  free(L->phi);
  free(L->phi_b);
  free(L->q);
  free(L->previous);
  free(L->previous_b);
  free(L->parent);
  free(L->parent_b);
  coh_buffer **b[] = {&L->weight, &L->diagonal, &L->source_v,  &L->boundary_weight, &L->alpha,
                      &L->beta,   &L->cell,     &L->neighbour, &L->boundary_base,   &L->fixed};
  for (size_t k = 0; k < sizeof b / sizeof b[0]; k++)
    coh_buffer_destroy(b[k]);
  memset(L, 0, sizeof *L);
}

void coh_polygrid_plan_destroy(coh_polygrid_plan **plan) {
  if (!plan || !*plan) return;
  coh_polygrid_plan *p = *plan;
  for (int l = 0; l < p->levels; l++)
    free_level(&p->level[l], l > 0);
  coh_buffer_destroy(&p->phi[0]);
  coh_buffer_destroy(&p->phi[1]);
  coh_buffer_destroy(&p->phi_b);
  coh_buffer_destroy(&p->q);
  free(p);
  *plan = NULL;
}

static coh_status buffer(coh_polygrid_plan *p, size_t bytes, const void *data, coh_buffer **out) {
  bytes = bytes ? bytes : 4;
  coh_status st = coh_buffer_create(p->ctx, bytes, out);
  if (st == COH_SUCCESS && data) st = coh_buffer_write(p->ctx, *out, 0, bytes, data);
  if (st == COH_SUCCESS) p->device_bytes += bytes;
  return st;
}

/* The coarse material: means of the 8 children. */
static void restrict_material(const coh_polygrid_level *f, coh_polygrid_level *c) {
  memset(c->kappa, 0, c->grid.nodes * sizeof(float));
  memset(c->mu, 0, c->grid.nodes * sizeof(float));
  if (c->source) memset(c->source, 0, c->grid.nodes * sizeof(float));
  for (size_t n = 0; n < f->grid.nodes; n++) {
    const size_t p = f->parent[n];
    c->kappa[p] += f->kappa[n] / 8.0f;
    c->mu[p] += f->mu[n] / 8.0f;
    if (c->source) c->source[p] += f->source[n] / 8.0f;
  }
}

/* (Re)computes and uploads level l's coefficients from its material. */
static coh_status upload_coefficients(coh_polygrid_plan *p, int l) {
  coh_polygrid_level *L = &p->level[l];
  coh_polygrid_coefficients_free(&L->coef);
  coh_status st = coh_polygrid_coefficients_compute(&L->grid, p->form, p->C, L->kappa, L->mu,
                                                    L->source, &L->coef);
  if (st != COH_SUCCESS) return st;
  if (L->coef.degenerate)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "polygrid: %zu links of level %d (R %d) are shorter than 1e-6 h: their "
                    "weights would not be finite; refit or use a smaller cube size",
                    L->coef.degenerate, l, L->grid.res);
  const size_t n = L->grid.nodes, nb = L->grid.boundary;
  const struct {
    coh_buffer *buf;
    const float *data;
    size_t count;
    int scaled; /* by 1 / the largest diagonal when stored as halves */
  } up[] = {
      {L->weight, L->coef.weight, 3 * n, 1}, {L->diagonal, L->coef.diagonal, n, 1},
      {L->source_v, L->coef.source, n, 1},   {L->boundary_weight, L->coef.boundary_weight, nb, 1},
      {L->alpha, L->coef.alpha, nb, 0},      {L->beta, L->coef.beta, nb, 0}};
  double dmax = 0.0;
  for (size_t k = 0; k < n; k++)
    dmax = fmax(dmax, L->coef.diagonal[k]);
  /* the largest diagonal to 2^14: the halves' normal range then reaches 4e-9 of it */
  const double s = p->half && dmax > 0.0 ? 16384.0 / dmax : 1.0;
  uint16_t *halves =
      p->half ? coh_malloc(3 * (n > nb ? n : nb) * sizeof *halves + 2, "halves") : NULL;
  float *scaled = p->half && L->coef.source ? coh_malloc(n * sizeof *scaled, "sources") : NULL;
  if (p->half && (!halves || (L->coef.source && !scaled))) {
    free(halves);
    free(scaled);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t k = 0; k < sizeof up / sizeof up[0]; k++) {
    if (!up[k].buf || !up[k].data || !up[k].count) continue;
    if (!p->half) {
      COH_TRY(st, coh_buffer_write(p->ctx, up[k].buf, 0, up[k].count * sizeof(float), up[k].data));
    } else if (up[k].buf == L->source_v) { /* sources stay float, scaled with the diagonals */
      for (size_t e = 0; e < n; e++)
        scaled[e] = (float)(up[k].data[e] * s);
      COH_TRY(st, coh_buffer_write(p->ctx, up[k].buf, 0, n * sizeof(float), scaled));
    } else {
      for (size_t e = 0; e < up[k].count; e++)
        halves[e] = coh_float_to_half((float)(up[k].data[e] * (up[k].scaled ? s : 1.0)));
      COH_TRY(st, coh_buffer_write(p->ctx, up[k].buf, 0, up[k].count * sizeof *halves, halves));
    }
  }
  if (nb) COH_TRY(st, coh_buffer_write(p->ctx, L->cell, 0, nb * sizeof(int), L->coef.cell));
cleanup:
  free(halves);
  free(scaled);
  return st;
}

static coh_status create_level(coh_polygrid_plan *p, int l) {
  coh_polygrid_level *L = &p->level[l];
  const size_t n = L->grid.nodes, nb = L->grid.boundary ? L->grid.boundary : 1;
  L->phi = coh_calloc(n, sizeof(float), "level phi");
  L->phi_b = coh_calloc(nb, sizeof(float), "level phi_b");
  L->q = coh_calloc(nb, sizeof(float), "level q");
  L->previous = coh_calloc(n, sizeof(float), "level phi");
  L->previous_b = coh_calloc(nb, sizeof(float), "level phi_b");
  if (!L->kappa) L->kappa = coh_malloc(n * sizeof(float), "level kappa");
  if (!L->mu) L->mu = coh_malloc(n * sizeof(float), "level mu");
  if (p->has_source && !L->source) L->source = coh_malloc(n * sizeof(float), "level source");
  if (!L->phi || !L->phi_b || !L->q || !L->previous || !L->previous_b || !L->kappa || !L->mu ||
      (p->has_source && !L->source))
    return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  const size_t c = p->half ? sizeof(uint16_t) : sizeof(float); /* a coefficient's bytes */
  COH_TRY(st, buffer(p, 3 * n * c, NULL, &L->weight));
  COH_TRY(st, buffer(p, n * c, NULL, &L->diagonal));
  if (p->has_source) COH_TRY(st, buffer(p, n * sizeof(float), NULL, &L->source_v));
  COH_TRY(st, buffer(p, nb * c, NULL, &L->boundary_weight));
  COH_TRY(st, buffer(p, nb * c, NULL, &L->alpha));
  COH_TRY(st, buffer(p, nb * c, NULL, &L->beta));
  COH_TRY(st, buffer(p, nb * sizeof(int), NULL, &L->cell));
  COH_TRY(st, buffer(p, n, NULL, &L->fixed));
  COH_TRY(st, buffer(p, 6 * L->grid.cubes * sizeof(int), L->grid.neighbour, &L->neighbour));
  COH_TRY(st, buffer(p, 6 * L->grid.cubes * sizeof(int), L->grid.boundary_base, &L->boundary_base));
cleanup:
  return st;
}

static coh_status set_parents(coh_polygrid_level *f, const coh_polygrid_level *c) {
  f->parent = coh_malloc(f->grid.nodes * sizeof(size_t), "parents");
  f->parent_b = coh_malloc((f->grid.boundary ? f->grid.boundary : 1) * sizeof(size_t), "parents");
  if (!f->parent || !f->parent_b) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t n = 0; n < f->grid.nodes; n++)
    f->parent[n] = coh_polygrid_parent_node(&f->grid, n);
  const size_t R = (size_t)f->grid.res;
  for (size_t b = 0; b < f->grid.cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int fb = f->grid.boundary_base[6 * b + (size_t)d];
      if (fb < 0) continue;
      const size_t cb = (size_t)c->grid.boundary_base[6 * b + (size_t)d];
      for (size_t e = 0; e < R * R; e++)
        f->parent_b[(size_t)fb + e] = cb + coh_polygrid_face_parent(R, e);
    }
  return COH_SUCCESS;
}

coh_status coh_polygrid_plan_set_material(coh_polygrid_plan *p, const float *kappa, const float *mu,
                                          const float *source) {
  if (!p || !kappa || !mu)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan: NULL material");
  if (!source != !p->has_source)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid plan: the plan was made %s a source; give %s",
                    p->has_source ? "with" : "without", p->has_source ? "one" : "none");
  coh_polygrid_level *L0 = &p->level[0];
  const size_t n = L0->grid.nodes;
  memcpy(L0->kappa, kappa, n * sizeof(float));
  memcpy(L0->mu, mu, n * sizeof(float));
  if (source) memcpy(L0->source, source, n * sizeof(float));
  coh_status st = COH_SUCCESS;
  for (int l = 0; l < p->levels; l++) {
    if (l > 0) restrict_material(&p->level[l - 1], &p->level[l]);
    COH_TRY(st, upload_coefficients(p, l));
  }
cleanup:
  return st;
}

coh_status coh_polygrid_plan_create_with(coh_ctx *ctx, const coh_polygrid *grid,
                                         const coh_polygrid_plan_options *o, const float *kappa,
                                         const float *mu, const float *source,
                                         coh_polygrid_plan **out) {
  if (!o) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan: NULL options");
  const int levels = o->levels;
  const coh_polygrid_form form = o->form;
  const double C = o->C;
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan: NULL output");
  *out = NULL;
  if (!ctx || !grid || !kappa || !mu)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan: NULL argument");
  if (levels < 1 || levels > COH_POLYGRID_MAX_LEVELS || grid->res % (1 << (levels - 1)) ||
      (levels > 1 && grid->res >> (levels - 1) < 2))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid plan: %d levels need R = %d divisible by 2^%d with at least 2 "
                    "cells per cube left",
                    levels, grid->res, levels - 1);
  if (!(C > 0.0)) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan: C = %g", C);
  coh_polygrid_plan *p = coh_calloc(1, sizeof *p, "a polygrid plan");
  if (!p) return COH_ERROR_OUT_OF_MEMORY;
  p->ctx = ctx;
  p->levels = levels;
  p->form = form;
  p->C = C;
  p->has_source = source != NULL;
  p->half = o->half_precision != 0;
  coh_status st = COH_SUCCESS;
  p->level[0].grid = *grid;
  for (int l = 1; l < levels; l++)
    COH_TRY(st, coh_polygrid_coarsen(&p->level[l - 1].grid, &p->level[l].grid));
  for (int l = 0; l < levels; l++)
    COH_TRY(st, create_level(p, l));
  for (int l = 0; l + 1 < levels; l++)
    COH_TRY(st, set_parents(&p->level[l], &p->level[l + 1]));
  const size_t n = grid->nodes, nb = grid->boundary;
  COH_TRY(st, buffer(p, n * sizeof(float), NULL, &p->phi[0]));
  COH_TRY(st, buffer(p, n * sizeof(float), NULL, &p->phi[1]));
  COH_TRY(st, buffer(p, nb * sizeof(float), NULL, &p->phi_b));
  COH_TRY(st, buffer(p, nb * sizeof(float), NULL, &p->q));
  COH_TRY(st, coh_polygrid_plan_set_material(p, kappa, mu, source));
  *out = p;
  return COH_SUCCESS;
cleanup:
  coh_polygrid_plan_destroy(&p);
  return st;
}

coh_status coh_polygrid_plan_create(coh_ctx *ctx, const coh_polygrid *grid, int levels,
                                    coh_polygrid_form form, double C, const float *kappa,
                                    const float *mu, const float *source, coh_polygrid_plan **out) {
  const coh_polygrid_plan_options o = {levels, form, C, 0};
  return coh_polygrid_plan_create_with(ctx, grid, &o, kappa, mu, source, out);
}

coh_status coh_polygrid_plan_get_info(const coh_polygrid_plan *p, coh_polygrid_plan_info *info) {
  if (!p || !info) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid plan info: NULL");
  memset(info, 0, sizeof *info);
  info->levels = p->levels;
  for (int l = 0; l < p->levels; l++) {
    info->nodes[l] = p->level[l].grid.nodes;
    info->boundary[l] = p->level[l].grid.boundary;
  }
  info->device_bytes = p->device_bytes;
  info->volume = p->level[0].coef.volume;
  info->surface_area = p->level[0].coef.area;
  info->bytes_per_node = (double)p->device_bytes / (double)(info->nodes[0] + info->boundary[0]);
  return COH_SUCCESS;
}
