/* Jacobi relaxation on the polygrid (include/coh/polygrid.h): the ops polygrid.relax_interior and
 * polygrid.relax_boundary, and the driver that uploads the packed data, ping-pongs and checks the
 * change every few sweeps. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/polygrid_internal.h"

#define B COH_ARG_BUFFER
#define I COH_ARG_I32
#define F COH_ARG_F32

static const coh_arg_kind interior_sig[] = {B, B, B, B, B, B, B, B, B, I, I, F};
static const coh_op interior_op = {.name = "polygrid.relax_interior",
                                   .program = "polygrid_relax.cl",
                                   .kernel = "coh_polygrid_relax_interior",
                                   .arg_count = sizeof interior_sig / sizeof interior_sig[0],
                                   .signature = interior_sig,
                                   .reference = coh_polygrid_relax_interior_ref,
                                   .needs_fp64 = 0};
static const coh_arg_kind boundary_sig[] = {B, B, B, B, B, I, F, F};
static const coh_op boundary_op = {.name = "polygrid.relax_boundary",
                                   .program = "polygrid_relax.cl",
                                   .kernel = "coh_polygrid_relax_boundary",
                                   .arg_count = sizeof boundary_sig / sizeof boundary_sig[0],
                                   .signature = boundary_sig,
                                   .reference = coh_polygrid_relax_boundary_ref,
                                   .needs_fp64 = 0};

static size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

#define CHECK_EVERY 16 /* sweeps between convergence checks (a read of phi) */

/* The Fig. 6.13 error: relative L2 of the boundary radiance (eq. 8.9, F_t = 1) of phi_b against
 * that of the reference boundary values (the same light q). */
static double radiance_error(const float *phi_b, const float *reference, const float *q, size_t nb,
                             double C) {
  coh_diffusion_light_coefficients k;
  if (coh_diffusion_light_scales(C, &k) != COH_SUCCESS) return INFINITY;
  double num = 0.0, den = 0.0;
  for (size_t b = 0; b < nb; b++) {
    const double l = coh_polygrid_radiance_at(&k, 1.0, phi_b[b], q[b]);
    const double l0 = coh_polygrid_radiance_at(&k, 1.0, reference[b], q[b]);
    num += (l - l0) * (l - l0);
    den += l0 * l0;
  }
  return den > 0.0 ? sqrt(num / den) : sqrt(num);
}

static coh_status relax(coh_ctx *ctx, const coh_polygrid *g, double C, const float *kappa,
                        const float *mu, const float *source, const unsigned char *fixed,
                        const float *q, int max_sweeps, double tol, const float *reference,
                        double error_target, float *phi, float *phi_b,
                        coh_polygrid_solve_report *report) {
  if (!ctx || !g || !kappa || !mu || !q || !phi || !phi_b || max_sweeps < 0 || !(C > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid relax: bad argument");
  const size_t n = g->nodes, nb = g->boundary, R3 = (size_t)g->res * g->res * g->res;
  for (size_t p = 0; p < n; p++)
    if (!(kappa[p] > 0.0f && isfinite(kappa[p]) && mu[p] >= 0.0f && isfinite(mu[p])))
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "polygrid relax: node %zu has kappa %g, mu %g (need kappa > 0, mu >= 0)", p,
                      (double)kappa[p], (double)mu[p]);
  coh_status st = COH_SUCCESS;
  coh_buffer *bfix = NULL;
  coh_buffer *bk = NULL, *bm = NULL, *bs = NULL, *bp[2] = {NULL, NULL}, *bb = NULL, *bq = NULL,
             *bn = NULL, *bbase = NULL, *bcell = NULL;
  float *zeros = coh_calloc(n, sizeof *zeros, "zeros"), *prev = coh_malloc(n * sizeof *prev, "phi");
  int *cell = coh_malloc((nb ? nb : 1) * sizeof *cell, "the boundary cells");
  if (!zeros || !prev || !cell) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++)
      if (g->boundary_base[6 * b + d] >= 0)
        for (int f = 0; f < g->res * g->res; f++)
          cell[g->boundary_base[6 * b + d] + f] =
              (int)(b * R3 + coh_polygrid_face_cell(g->res, d, f));
  const double t0 = coh_now_seconds();
  COH_TRY(st, coh_buffer_create(ctx, n, &bfix));
  COH_TRY(st, coh_buffer_write(ctx, bfix, 0, n, fixed ? (const void *)fixed : (const void *)zeros));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bk));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bm));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bs));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bp[0]));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bp[1]));
  COH_TRY(st, coh_buffer_create(ctx, (nb ? nb : 1) * sizeof(float), &bb));
  COH_TRY(st, coh_buffer_create(ctx, (nb ? nb : 1) * sizeof(float), &bq));
  COH_TRY(st, coh_buffer_create(ctx, (nb ? nb : 1) * sizeof(int), &bcell));
  COH_TRY(st, coh_buffer_create(ctx, 6 * g->cubes * sizeof(int), &bn));
  COH_TRY(st, coh_buffer_create(ctx, 6 * g->cubes * sizeof(int), &bbase));
  COH_TRY(st, coh_buffer_write(ctx, bk, 0, n * sizeof(float), kappa));
  COH_TRY(st, coh_buffer_write(ctx, bm, 0, n * sizeof(float), mu));
  COH_TRY(st, coh_buffer_write(ctx, bs, 0, n * sizeof(float), source ? source : zeros));
  COH_TRY(st, coh_buffer_write(ctx, bp[0], 0, n * sizeof(float), phi));
  COH_TRY(st, coh_buffer_write(ctx, bb, 0, nb * sizeof(float), phi_b));
  COH_TRY(st, coh_buffer_write(ctx, bq, 0, nb * sizeof(float), q));
  COH_TRY(st, coh_buffer_write(ctx, bcell, 0, nb * sizeof(int), cell));
  COH_TRY(st, coh_buffer_write(ctx, bn, 0, 6 * g->cubes * sizeof(int), g->neighbour));
  COH_TRY(st, coh_buffer_write(ctx, bbase, 0, 6 * g->cubes * sizeof(int), g->boundary_base));
  memcpy(prev, phi, n * sizeof *prev);
  const coh_range ri = {.dims = 1, .global = {round_up(n, 64), 1, 1}, .local = {64, 1, 1}};
  const coh_range rb = {
      .dims = 1, .global = {round_up(nb ? nb : 1, 64), 1, 1}, .local = {64, 1, 1}};
  int sweeps = 0, cur = 0;
  double change = INFINITY, error = -1.0;
  if (reference && (error = radiance_error(phi_b, reference, q, nb, C)) <= error_target)
    max_sweeps = 0;
  while (sweeps < max_sweeps) {
    const coh_arg ai[] = {COH_ARG_BUF(bk),      COH_ARG_BUF(bm),    COH_ARG_BUF(bs),
                          COH_ARG_BUF(bp[cur]), COH_ARG_BUF(bb),    COH_ARG_BUF(bp[1 - cur]),
                          COH_ARG_BUF(bn),      COH_ARG_BUF(bbase), COH_ARG_BUF(bfix),
                          COH_ARG_INT(g->res),  COH_ARG_INT(n),     COH_ARG_FLOAT(g->h)};
    COH_TRY(st, coh_op_enqueue(ctx, &interior_op, ai, &ri, n * 40, 0, NULL, NULL));
    cur = 1 - cur;
    if (nb) {
      const coh_arg ab[] = {COH_ARG_BUF(bk),     COH_ARG_BUF(bp[cur]), COH_ARG_BUF(bq),
                            COH_ARG_BUF(bcell),  COH_ARG_BUF(bb),      COH_ARG_INT(nb),
                            COH_ARG_FLOAT(g->h), COH_ARG_FLOAT(C)};
      COH_TRY(st, coh_op_enqueue(ctx, &boundary_op, ab, &rb, nb * 24, 0, NULL, NULL));
    }
    sweeps++;
    if (sweeps % CHECK_EVERY == 0 || sweeps == max_sweeps) {
      COH_TRY(st, coh_buffer_read(ctx, bp[cur], 0, n * sizeof(float), phi));
      double dmax = 0.0, pmax = 0.0;
      for (size_t p = 0; p < n; p++) {
        dmax = fmax(dmax, fabs((double)phi[p] - prev[p]));
        pmax = fmax(pmax, fabs((double)phi[p]));
      }
      memcpy(prev, phi, n * sizeof *prev);
      /* the change over CHECK_EVERY sweeps, per sweep */
      change = pmax > 0.0
                   ? dmax / pmax / (sweeps % CHECK_EVERY ? sweeps % CHECK_EVERY : CHECK_EVERY)
                   : 0.0;
      if (reference) {
        COH_TRY(st, coh_buffer_read(ctx, bb, 0, nb * sizeof(float), phi_b));
        error = radiance_error(phi_b, reference, q, nb, C);
        if (error <= error_target) break;
      } else if (change < tol) {
        break;
      }
    }
  }
  COH_TRY(st, coh_buffer_read(ctx, bp[cur], 0, n * sizeof(float), phi));
  COH_TRY(st, coh_buffer_read(ctx, bb, 0, nb * sizeof(float), phi_b));
  if (report) {
    report->sweeps = sweeps;
    report->last_change = change;
    report->error = reference ? radiance_error(phi_b, reference, q, nb, C) : -1.0;
    report->active_nodes = n;
    for (size_t p = 0; fixed && p < n; p++)
      report->active_nodes -= fixed[p] != 0;
    report->seconds = coh_now_seconds() - t0;
  }
cleanup:
  coh_buffer_destroy(&bfix);
  coh_buffer_destroy(&bk);
  coh_buffer_destroy(&bm);
  coh_buffer_destroy(&bs);
  coh_buffer_destroy(&bp[0]);
  coh_buffer_destroy(&bp[1]);
  coh_buffer_destroy(&bb);
  coh_buffer_destroy(&bq);
  coh_buffer_destroy(&bcell);
  coh_buffer_destroy(&bn);
  coh_buffer_destroy(&bbase);
  free(zeros);
  free(prev);
  free(cell);
  return st;
}

coh_status coh_polygrid_relax(coh_ctx *ctx, const coh_polygrid *g, double C, const float *kappa,
                              const float *mu, const float *source, const float *q, int max_sweeps,
                              double tol, float *phi, float *phi_b,
                              coh_polygrid_solve_report *report) {
  return relax(ctx, g, C, kappa, mu, source, NULL, q, max_sweeps, tol, NULL, 0.0, phi, phi_b,
               report);
}

coh_status coh_polygrid_relax_to(coh_ctx *ctx, const coh_polygrid *g, double C, const float *kappa,
                                 const float *mu, const float *source, const float *q,
                                 int max_sweeps, const float *reference, double error_target,
                                 float *phi, float *phi_b, coh_polygrid_solve_report *report) {
  if (!reference)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid relax_to: no reference solution");
  return relax(ctx, g, C, kappa, mu, source, NULL, q, max_sweeps, 0.0, reference, error_target, phi,
               phi_b, report);
}

coh_status coh_polygrid_relax_fixed(coh_ctx *ctx, const coh_polygrid *g, double C,
                                    const float *kappa, const float *mu, const float *source,
                                    const unsigned char *fixed, const float *q, int max_sweeps,
                                    double tol, const float *reference, double error_target,
                                    float *phi, float *phi_b, coh_polygrid_solve_report *report) {
  return relax(ctx, g, C, kappa, mu, source, fixed, q, max_sweeps, tol, reference, error_target,
               phi, phi_b, report);
}
