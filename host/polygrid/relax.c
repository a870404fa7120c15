/* Jacobi relaxation of one polygrid level on the device (host/polygrid/plan_internal.h): the ops
 * polygrid.relax_interior and polygrid.relax_boundary, ping-pong buffers, a check of the change
 * (or of the radiance error against a reference) every 16 sweeps. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/plan_internal.h"

#define B COH_ARG_BUFFER
#define I COH_ARG_I32

static const coh_arg_kind interior_sig[] = {B, B, B, B, B, B, B, B, B, B, I, I, I};
static const coh_op interior_op = {.name = "polygrid.relax_interior",
                                   .program = "polygrid_relax.cl",
                                   .kernel = "coh_polygrid_relax_interior",
                                   .arg_count = sizeof interior_sig / sizeof interior_sig[0],
                                   .signature = interior_sig,
                                   .reference = coh_polygrid_relax_interior_ref,
                                   .needs_fp64 = 0};
static const coh_arg_kind boundary_sig[] = {B, B, B, B, B, B, I};
static const coh_op boundary_op = {.name = "polygrid.relax_boundary",
                                   .program = "polygrid_relax.cl",
                                   .kernel = "coh_polygrid_relax_boundary",
                                   .arg_count = sizeof boundary_sig / sizeof boundary_sig[0],
                                   .signature = boundary_sig,
                                   .reference = coh_polygrid_relax_boundary_ref,
                                   .needs_fp64 = 0};

/* The same with the coefficients stored as halves (the plan's half_precision). */
static const coh_op interior_half_op = {.name = "polygrid.relax_interior_half",
                                        .program = "polygrid_relax.cl",
                                        .kernel = "coh_polygrid_relax_interior_half",
                                        .arg_count = sizeof interior_sig / sizeof interior_sig[0],
                                        .signature = interior_sig,
                                        .reference = coh_polygrid_relax_interior_half_ref,
                                        .needs_fp64 = 0};
static const coh_op boundary_half_op = {.name = "polygrid.relax_boundary_half",
                                        .program = "polygrid_relax.cl",
                                        .kernel = "coh_polygrid_relax_boundary_half",
                                        .arg_count = sizeof boundary_sig / sizeof boundary_sig[0],
                                        .signature = boundary_sig,
                                        .reference = coh_polygrid_relax_boundary_half_ref,
                                        .needs_fp64 = 0};

static size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

/* Convergence checks (a read of phi) after 2, 4, 8 and 16 sweeps, then every 16: a warm start
   that needs only a few sweeps is not held to 16. */
#define CHECK_EVERY 16
static int is_check(int sweeps) {
  return sweeps % CHECK_EVERY == 0 || sweeps == 2 || sweeps == 4 || sweeps == 8;
}

double coh_polygrid_radiance_error(const float *phi_b, const float *q, const float *reference,
                                   size_t count, double C) {
  coh_diffusion_light_coefficients k;
  if (coh_diffusion_light_scales(C, &k) != COH_SUCCESS) return INFINITY;
  double num = 0.0, den = 0.0;
  for (size_t b = 0; b < count; b++) {
    const double l = coh_polygrid_radiance_at(&k, 1.0, phi_b[b], q[b]), l0 = reference[b];
    num += (l - l0) * (l - l0);
    den += l0 * l0;
  }
  return den > 0.0 ? num / den : num;
}

/* phi' = kappa phi on the way to the device, phi = phi' / kappa on the way back. */
static void scale(const coh_polygrid_level *L, float *phi, float *phi_b, int to_device) {
  const float *s = L->coef.scale;
  if (!s) return;
  for (size_t p = 0; p < L->grid.nodes; p++)
    phi[p] = to_device ? phi[p] * s[p] : phi[p] / s[p];
  for (size_t i = 0; i < L->grid.boundary; i++) {
    const float k = s[L->coef.cell[i]];
    phi_b[i] = to_device ? phi_b[i] * k : phi_b[i] / k;
  }
}

/* The loop leaves only at a check, so the host copy is then current. */
static coh_status read_back(coh_polygrid_plan *plan, coh_polygrid_level *L, coh_buffer *phi) {
  coh_status st = coh_buffer_read(plan->ctx, phi, 0, L->grid.nodes * sizeof(float), L->phi);
  if (st == COH_SUCCESS && L->grid.boundary)
    st = coh_buffer_read(plan->ctx, plan->phi_b, 0, L->grid.boundary * sizeof(float), L->phi_b);
  if (st == COH_SUCCESS) scale(L, L->phi, L->phi_b, 0);
  return st;
}

coh_status coh_polygrid_relax_level(coh_polygrid_plan *plan, int l, const unsigned char *fixed,
                                    int max_sweeps, double tol, const float *reference,
                                    double error_target, coh_polygrid_solve_report *report) {
  coh_polygrid_level *L = &plan->level[l];
  const coh_polygrid *g = &L->grid;
  const size_t n = g->nodes, nb = g->boundary;
  coh_ctx *ctx = plan->ctx;
  coh_status st = COH_SUCCESS;
  float *prev = coh_malloc(n * sizeof *prev, "phi");
  unsigned char *zeros = fixed ? NULL : coh_calloc(n, 1, "the fixed mask");
  if (!prev || (!fixed && !zeros)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  const double t0 = coh_now_seconds();
  memcpy(prev, L->phi, n * sizeof *prev);
  scale(L, L->phi, L->phi_b, 1);
  COH_TRY(st, coh_buffer_write(ctx, L->fixed, 0, n, fixed ? fixed : zeros));
  COH_TRY(st, coh_buffer_write(ctx, plan->phi[0], 0, n * sizeof(float), L->phi));
  if (nb) {
    COH_TRY(st, coh_buffer_write(ctx, plan->phi_b, 0, nb * sizeof(float), L->phi_b));
    COH_TRY(st, coh_buffer_write(ctx, plan->q, 0, nb * sizeof(float), L->q));
  }
  scale(L, L->phi, L->phi_b, 0);
  const coh_range ri = {.dims = 1, .global = {round_up(n, 64), 1, 1}, .local = {64, 1, 1}};
  const coh_range rb = {
      .dims = 1, .global = {round_up(nb ? nb : 1, 64), 1, 1}, .local = {64, 1, 1}};
  int sweeps = 0, cur = 0, checked = 0;
  double change = INFINITY, error = -1.0;
  if (reference &&
      (error = coh_polygrid_radiance_error(L->phi_b, L->q, reference, nb, plan->C)) <= error_target)
    max_sweeps = 0;
  coh_buffer *source = plan->has_source ? L->source_v : L->diagonal;
  while (sweeps < max_sweeps) {
    const coh_arg ai[] = {COH_ARG_BUF(L->weight),       COH_ARG_BUF(L->diagonal),
                          COH_ARG_BUF(source),          COH_ARG_BUF(plan->phi[cur]),
                          COH_ARG_BUF(plan->phi_b),     COH_ARG_BUF(plan->phi[1 - cur]),
                          COH_ARG_BUF(L->neighbour),    COH_ARG_BUF(L->boundary_base),
                          COH_ARG_BUF(L->fixed),        COH_ARG_BUF(L->boundary_weight),
                          COH_ARG_INT(g->res),          COH_ARG_INT(n),
                          COH_ARG_INT(plan->has_source)};
    COH_TRY(st, coh_op_enqueue(ctx, plan->half ? &interior_half_op : &interior_op, ai, &ri, n * 45,
                               0, NULL, NULL));
    cur = 1 - cur;
    if (nb) {
      const coh_arg ab[] = {
          COH_ARG_BUF(L->alpha), COH_ARG_BUF(L->beta), COH_ARG_BUF(plan->phi[cur]),
          COH_ARG_BUF(plan->q),  COH_ARG_BUF(L->cell), COH_ARG_BUF(plan->phi_b),
          COH_ARG_INT(nb)};
      COH_TRY(st, coh_op_enqueue(ctx, plan->half ? &boundary_half_op : &boundary_op, ab, &rb,
                                 nb * 24, 0, NULL, NULL));
    }
    sweeps++;
    if (is_check(sweeps) || sweeps == max_sweeps) {
      COH_TRY(st, read_back(plan, L, plan->phi[cur]));
      double dmax = 0.0, pmax = 0.0;
      for (size_t p = 0; p < n; p++) {
        dmax = fmax(dmax, fabs((double)L->phi[p] - prev[p]));
        pmax = fmax(pmax, fabs((double)L->phi[p]));
      }
      memcpy(prev, L->phi, n * sizeof *prev);
      const int since = sweeps - checked;
      checked = sweeps;
      change = pmax > 0.0 ? dmax / pmax / since : 0.0; /* per sweep */
      if (reference) {
        error = coh_polygrid_radiance_error(L->phi_b, L->q, reference, nb, plan->C);
        if (error <= error_target) break;
      } else if (change < tol) {
        break;
      }
    }
  }
  if (report) {
    report->sweeps[0] = sweeps;
    report->last_change = change;
    report->error =
        reference ? coh_polygrid_radiance_error(L->phi_b, L->q, reference, nb, plan->C) : -1.0;
    report->active[0] = n + nb;
    for (size_t p = 0; fixed && p < n; p++)
      report->active[0] -= fixed[p] != 0;
    report->seconds = coh_now_seconds() - t0;
  }
cleanup:
  free(prev);
  free(zeros);
  return st;
}
