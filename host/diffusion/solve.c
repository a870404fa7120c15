/* Solving with a plan: V-cycles, the full-multigrid start and MG-preconditioned CG
 * (docs/diffusion-solver.md). The finest level's phi lives in double (or float-float, on devices
 * without fp64) on the device and every residual is computed there in that precision
 * (coh_mg_residual7w): the cycles only supply float corrections, so the iteration converges to the
 * wide solution of A phi = b (mixed-precision iterative refinement). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "diffusion/multigrid_internal.h"

/* The interpolation weights of level l of the cycle's channel. */
#define W(l) (cc->ch->weights[l])

typedef struct cycle_ctx {
  coh_diffusion_plan *plan;
  coh_mg_channel *ch;
  int pre, post;
  int symmetric; /* post-smoothing in reverse colour order (PCG) */
  /* Scratch for the coarse levels (a residual, the smoother's ping-pong): a finest-level float
   * buffer that is free while they run, e for the V-cycles (it is overwritten by the coarse
   * correction afterwards), r for PCG (recomputed after the coarse correction). */
  coh_buffer *scratch;
} cycle_ctx;

/* Red-black sweeps on coarse level l (hybrid Gauss-Seidel, ping-ponging between x_l and scratch so
 * that it stays deterministic). Colour order red, black; `reverse` gives black, red (the adjoint:
 * PCG needs the post-smoother to mirror the pre-smoother). */
static coh_status smooth27_sweeps(const cycle_ctx *cc, int l, int sweeps, int reverse) {
  coh_diffusion_plan *pl = cc->plan;
  for (int s = 0; s < sweeps; s++)
    for (int c = 0; c < 2; c++) {
      coh_status st = coh_mg_smooth27rb(pl->ctx, &pl->level[l], cc->ch->stencil[l], pl->rhs[l],
                                        c ? cc->scratch : pl->x[l], c ? pl->x[l] : cc->scratch,
                                        reverse ? 1 - c : c);
      if (st != COH_SUCCESS) return st;
    }
  return COH_SUCCESS;
}

/* Approximately solves A_l x_l = rhs_l (levels >= 1, float), from x_l = 0 when zero_guess. */
static coh_status coarse_cycle(const cycle_ctx *cc, int l, int zero_guess) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const int L = pl->levels - 1;
  coh_status st = COH_SUCCESS;
  if (l == L)
    return coh_mg_coarsest(ctx, pl->wide, &pl->level[L], cc->ch->inverse, pl->rhs[L], pl->x[L]);
  const int from_zero = zero_guess && cc->pre == 0;
  if (from_zero) {
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->rhs[l],
                                pl->rhs[l + 1]));
  } else {
    if (zero_guess) COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[l]), pl->x[l]));
    COH_TRY(st, smooth27_sweeps(cc, l, cc->pre, 0));
    COH_TRY(st, coh_mg_residual27(ctx, &pl->level[l], cc->ch->stencil[l], pl->rhs[l], pl->x[l],
                                  cc->scratch, 0));
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), cc->scratch,
                                pl->rhs[l + 1]));
  }
  COH_TRY(st, coarse_cycle(cc, l + 1, 1));
  COH_TRY(st, coh_mg_prolong(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->x[l + 1],
                             pl->x[l], !from_zero));
  COH_TRY(st, smooth27_sweeps(cc, l, cc->post, cc->symmetric));
cleanup:
  return st;
}

/* Red-black sweeps on the finest level's float correction x for A x = b. */
static coh_status smooth7_sweeps(const cycle_ctx *cc, coh_buffer *b, coh_buffer *x, int sweeps,
                                 int reverse) {
  coh_diffusion_plan *pl = cc->plan;
  for (int s = 0; s < sweeps; s++)
    for (int c = 0; c < 2; c++) {
      coh_status st =
          coh_mg_smooth7(pl->ctx, &pl->params, cc->ch->stencil[0], b, x, reverse ? 1 - c : c);
      if (st != COH_SUCCESS) return st;
    }
  return COH_SUCCESS;
}

/* One V-cycle of iterative refinement: plan->r holds b - A phi (from coh_mg_residual7d); the
 * float correction e of A e = r goes into phi. Pre-smoothing is folded into phi before the coarse
 * correction (r <- r - A e in place), so no second residual buffer is needed. */
static coh_status fine_cycle(const cycle_ctx *cc) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  coh_status st = COH_SUCCESS;
  const coh_mg_dims *l0 = &pl->level[0];
  const size_t n = coh_mg_padded(l0);
  if (pl->levels == 1) { /* the finest level is the coarsest: phi += A^-1 r */
    COH_TRY(st, coh_mg_coarsest(ctx, pl->wide, l0, cc->ch->inverse, pl->r, pl->e));
    return coh_mg_axpy_w(ctx, pl->wide, n, 1.0, pl->e, pl->phi);
  }
  if (cc->pre > 0) {
    COH_TRY(st, coh_mg_fill(ctx, n, pl->e));
    COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->pre, 0));
    COH_TRY(st, coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->r, pl->e, pl->r, 0));
    COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, 1.0, pl->e, pl->phi));
  }
  COH_TRY(st, coh_mg_restrict(ctx, l0, &pl->level[1], W(1), pl->r, pl->rhs[1]));
  COH_TRY(st, coarse_cycle(cc, 1, 1));
  COH_TRY(st, coh_mg_prolong(ctx, l0, &pl->level[1], W(1), pl->x[1], pl->e, 0));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->post, cc->symmetric));
  COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, 1.0, pl->e, pl->phi));
cleanup:
  return st;
}

/* z = M r: the symmetric V-cycle in float from z = 0 (the PCG preconditioner; z is plan->e). The
 * fine residual r - A z of the pre-smoothing overwrites r, which then serves as the coarse levels'
 * scratch, and r = b - A phi is recomputed (bitwise, phi is unchanged) for the post-smoothing
 * and r.z: one residual pass more, one finest vector less (docs/diffusion-solver.md, Memory). */
static coh_status precondition(const cycle_ctx *cc) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  coh_status st = COH_SUCCESS;
  const coh_mg_dims *l0 = &pl->level[0];
  if (pl->levels == 1) return coh_mg_coarsest(ctx, pl->wide, l0, cc->ch->inverse, pl->r, pl->e);
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(l0), pl->e));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->pre, 0));
  COH_TRY(st, coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->r, pl->e, pl->r, 0));
  COH_TRY(st, coh_mg_restrict(ctx, l0, &pl->level[1], W(1), pl->r, pl->rhs[1]));
  COH_TRY(st, coarse_cycle(cc, 1, 1));
  /* The coarse levels' scratch used the start of r (level 1 is the largest): zero it, so that
   * r's pads are zero again for the dot products over whole buffers. */
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[1]), pl->r));
  COH_TRY(st,
          coh_mg_residual7w(ctx, pl->wide, &pl->params, cc->ch->stencil[0], pl->b, pl->phi, pl->r));
  COH_TRY(st, coh_mg_prolong(ctx, l0, &pl->level[1], W(1), pl->x[1], pl->e, 1));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->post, cc->symmetric));
cleanup:
  return st;
}

/* The full-multigrid start from phi = 0: b restricted to every level, the coarsest solved
 * exactly, then on each finer level the interpolated coarse solution improved by one V-cycle;
 * phi = P x_1. */
static coh_status fmg_start(const cycle_ctx *cc) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const int L = pl->levels - 1;
  coh_status st = COH_SUCCESS;
  if (L == 0) return COH_SUCCESS; /* one level: the first cycle is the exact solve */
  COH_TRY(st, coh_mg_restrict(ctx, &pl->level[0], &pl->level[1], W(1), pl->b, pl->rhs[1]));
  for (int l = 1; l < L; l++)
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->rhs[l],
                                pl->rhs[l + 1]));
  COH_TRY(st, coh_mg_coarsest(ctx, pl->wide, &pl->level[L], cc->ch->inverse, pl->rhs[L], pl->x[L]));
  for (int l = L - 1; l >= 1; l--) {
    COH_TRY(st, coh_mg_prolong(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->x[l + 1],
                               pl->x[l], 0));
    COH_TRY(st, coarse_cycle(cc, l, 0));
  }
  COH_TRY(st, coh_mg_prolong(ctx, &pl->level[0], &pl->level[1], W(1), pl->x[1], pl->e, 0));
  COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, coh_mg_padded(&pl->level[0]), 1.0, pl->e, pl->phi));
cleanup:
  return st;
}

/* r = b - A phi in double and its relative norm. */
static coh_status true_residual(const cycle_ctx *cc, double bnorm, double *rel) {
  coh_diffusion_plan *pl = cc->plan;
  const coh_mg_dims *l0 = &pl->level[0];
  double rr = 0.0;
  coh_status st =
      coh_mg_residual7w(pl->ctx, pl->wide, &pl->params, cc->ch->stencil[0], pl->b, pl->phi, pl->r);
  if (st == COH_SUCCESS)
    st = coh_mg_dot(pl->ctx, pl->wide, coh_mg_padded(l0), pl->r, pl->r, pl->partials, &rr);
  if (st != COH_SUCCESS) return st;
  *rel = sqrt(rr) / bnorm;
  if (!isfinite(*rel))
    return coh_fail(COH_ERROR_INTERNAL, "diffusion solve: the residual is %g (diverged)", *rel);
  return COH_SUCCESS;
}

static void record(coh_diffusion_report *rep, double rel) {
  if (rep->history <= COH_DIFFUSION_MAX_HISTORY) rep->residuals[rep->history++] = rel;
  rep->residual = rel;
}

/* PCG's search direction p (A p goes into r, which is recomputed every iteration). */
static coh_status pcg_buffers(coh_diffusion_plan *pl) {
  const size_t count = coh_mg_padded(&pl->level[0]);
  coh_status st = COH_SUCCESS;
  if (!pl->p && (st = coh_mg_plan_buffer(pl, count * sizeof(float), &pl->p)) == COH_SUCCESS)
    st = coh_mg_fill(pl->ctx, count, pl->p);
  return st;
}

static coh_status iterate(const cycle_ctx *cc, const coh_diffusion_solve_options *o, double bnorm,
                          coh_diffusion_report *rep) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const coh_mg_dims *l0 = &pl->level[0];
  const size_t n = coh_mg_padded(l0);
  coh_status st = COH_SUCCESS;
  double rel = 0.0, rz_old = 0.0;
  if (o->solver == COH_DIFFUSION_FMG && !o->warm_start) COH_TRY(st, fmg_start(cc));
  COH_TRY(st, true_residual(cc, bnorm, &rel));
  record(rep, rel);
  size_t bytes = 0;
  const double t0 = coh_now_seconds();
  coh_mg_meter_start(&bytes);
  while (rel > o->tol && rep->cycles < o->max_cycles) {
    if (o->solver != COH_DIFFUSION_PCG) {
      COH_TRY(st, fine_cycle(cc));
    } else {
      double rz = 0.0, pq = 0.0;
      COH_TRY(st, precondition(cc));
      COH_TRY(st, coh_mg_dot(ctx, pl->wide, n, pl->r, pl->e, pl->partials, &rz));
      COH_TRY(st, coh_mg_xpby(ctx, n, pl->e, rep->cycles == 0 ? 0.0 : rz / rz_old, pl->p));
      COH_TRY(st, coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->p, pl->p, pl->r, 1));
      COH_TRY(st, coh_mg_dot(ctx, pl->wide, n, pl->p, pl->r, pl->partials, &pq));
      if (!(rz > 0.0 && pq > 0.0)) {
        st = coh_fail(COH_ERROR_INTERNAL,
                      "diffusion solve: PCG breakdown at iteration %d (r.z = %g, p.Ap = %g)",
                      rep->cycles + 1, rz, pq);
        goto cleanup;
      }
      COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, rz / pq, pl->p, pl->phi));
      rz_old = rz;
    }
    COH_TRY(st, true_residual(cc, bnorm, &rel));
    rep->cycles++;
    record(rep, rel);
  }
  rep->cycle_seconds = coh_now_seconds() - t0;
  if (rep->cycles) rep->bytes_per_cycle = (double)bytes / rep->cycles;
cleanup:
  coh_mg_meter_stop();
  return st;
}

coh_diffusion_solve_options coh_diffusion_solve_defaults(void) {
  coh_diffusion_solve_options o;
  memset(&o, 0, sizeof o);
  o.solver = COH_DIFFUSION_PCG;
  o.tol = 1e-6;
  o.max_cycles = 100;
  o.pre_smooth = -1;
  o.post_smooth = -1;
  o.warm_start = 0;
  return o;
}

static coh_status check_options(const coh_diffusion_solve_options *o, int *pre, int *post) {
  if (o->solver != COH_DIFFUSION_VCYCLE && o->solver != COH_DIFFUSION_FMG &&
      o->solver != COH_DIFFUSION_PCG)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve: unknown solver %d",
                    (int)o->solver);
  if (!(o->tol >= 0.0 && o->tol < 1.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve: tol = %g: must be in [0, 1)",
                    o->tol);
  if (o->max_cycles < 1 || o->max_cycles > COH_DIFFUSION_MAX_HISTORY)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve: max_cycles = %d: must be 1..%d",
                    o->max_cycles, COH_DIFFUSION_MAX_HISTORY);
  /* Defaults (docs/diffusion-solver.md has the measurements): V(1,2) for the stationary cycles,
   * V(2,2) for PCG (a symmetric preconditioner). */
  const int pcg = o->solver == COH_DIFFUSION_PCG;
  *pre = o->pre_smooth >= 0 ? o->pre_smooth : pcg ? 2 : 1;
  *post = o->post_smooth >= 0 ? o->post_smooth : 2;
  if (*pre > 16 || *post > 16 || *pre + *post == 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve: %d pre- and %d post-smoothing sweeps: need 0..16 each and at "
                    "least one in all",
                    *pre, *post);
  if (pcg && *pre != *post)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve: PCG needs a symmetric V-cycle (pre = post), got %d and %d",
                    *pre, *post);
  return COH_SUCCESS;
}

/* The host form's staging of the finest iterate: the volume part of `host` (padded doubles) to and
 * from plan->phi, through `ff` (2 padded floats: hi, then lo) in a float-float plan. */
static coh_status phi_upload(coh_diffusion_plan *plan, const double *host, float *ff) {
  const size_t padded = coh_mg_padded(&plan->level[0]);
  if (plan->wide != COH_DIFFUSION_FLOAT_FLOAT)
    return coh_buffer_write(plan->ctx, plan->phi, 0, padded * sizeof *host, host);
  for (size_t q = 0; q < padded; q++) {
    ff[q] = (float)host[q];
    ff[padded + q] = (float)(host[q] - (double)ff[q]);
  }
  return coh_buffer_write(plan->ctx, plan->phi, 0, 2 * padded * sizeof *ff, ff);
}

static coh_status phi_download(coh_diffusion_plan *plan, double *host, float *ff) {
  const size_t n = coh_mg_nodes(&plan->level[0]), pad = (size_t)coh_mg_pad(&plan->level[0]),
               padded = coh_mg_padded(&plan->level[0]);
  if (plan->wide != COH_DIFFUSION_FLOAT_FLOAT)
    return coh_buffer_read(plan->ctx, plan->phi, pad * sizeof *host, n * sizeof *host, host + pad);
  coh_status st = coh_buffer_read(plan->ctx, plan->phi, 0, 2 * padded * sizeof *ff, ff);
  for (size_t q = pad; st == COH_SUCCESS && q < pad + n; q++)
    host[q] = (double)ff[q] + (double)ff[padded + q];
  return st;
}

coh_status coh_diffusion_plan_solve(coh_diffusion_plan *plan, int count, const float *b, float *phi,
                                    const coh_diffusion_solve_options *options,
                                    coh_diffusion_report *reports) {
  if (!plan || !b || !phi || count < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve: %s",
                    !plan  ? "plan is NULL"
                    : !b   ? "b is NULL"
                    : !phi ? "phi is NULL"
                           : "count < 0");
  const coh_diffusion_solve_options o = options ? *options : coh_diffusion_solve_defaults();
  if (o.phi_double)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve: phi_double is for coh_diffusion_plan_solve_buffers; the "
                    "host form's phi is float");
  int pre = 0, post = 0;
  coh_status st = check_options(&o, &pre, &post);
  if (st != COH_SUCCESS) return st;
  if (o.solver == COH_DIFFUSION_PCG && (st = pcg_buffers(plan)) != COH_SUCCESS) return st;
  const size_t n = coh_grid_nodes(&plan->grid), pad = (size_t)coh_mg_pad(&plan->level[0]);
  const size_t padded = coh_mg_padded(&plan->level[0]);
  double *host = coh_calloc(padded, sizeof *host, "the solve's double staging array");
  float *ff = plan->wide == COH_DIFFUSION_FLOAT_FLOAT
                  ? coh_calloc(2 * padded, sizeof *ff, "the solve's float-float staging array")
                  : NULL;
  if (!host || (plan->wide == COH_DIFFUSION_FLOAT_FLOAT && !ff)) {
    free(host);
    free(ff);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (int rhs = 0; rhs < count && st == COH_SUCCESS; rhs++)
    for (int c = 0; c < plan->channels && st == COH_SUCCESS; c++) {
      const size_t off = ((size_t)rhs * plan->channels + c) * n;
      coh_diffusion_report rep;
      memset(&rep, 0, sizeof rep);
      rep.pre_smooth = pre;
      rep.post_smooth = post;
      const double t0 = coh_now_seconds();
      double bb = 0.0;
      for (size_t q = 0; q < n; q++) {
        if (!isfinite(b[off + q])) {
          st = coh_fail(COH_ERROR_BAD_INPUT,
                        "diffusion solve: b of right-hand side %d, channel %d is %g at index %zu",
                        rhs, c, (double)b[off + q], q);
          break;
        }
        bb += (double)b[off + q] * b[off + q];
        host[pad + q] = o.warm_start ? (double)phi[off + q] : 0.0;
      }
      if (st != COH_SUCCESS) break;
      if (bb == 0.0) { /* phi = 0 exactly */
        memset(phi + off, 0, n * sizeof *phi);
        rep.converged = 1;
        rep.history = 1;
      } else {
        const int pcg = o.solver == COH_DIFFUSION_PCG;
        const cycle_ctx cc = {plan, &plan->channel[c], pre, post, pcg, pcg ? plan->r : plan->e};
        st = coh_buffer_write(plan->ctx, plan->b, pad * sizeof(float), n * sizeof(float), b + off);
        if (st == COH_SUCCESS) st = phi_upload(plan, host, ff);
        if (st == COH_SUCCESS) st = iterate(&cc, &o, sqrt(bb), &rep);
        if (st == COH_SUCCESS) st = phi_download(plan, host, ff);
        if (st != COH_SUCCESS) break;
        for (size_t q = 0; q < n; q++)
          phi[off + q] = (float)host[pad + q];
        rep.converged = rep.residual <= o.tol;
        if (rep.cycles > 0 && rep.residuals[0] > 0.0)
          rep.convergence_factor = pow(rep.residual / rep.residuals[0], 1.0 / rep.cycles);
      }
      rep.seconds = coh_now_seconds() - t0;
      if (reports) reports[(size_t)rhs * plan->channels + c] = rep;
    }
  free(host);
  free(ff);
  return st;
}

coh_status coh_diffusion_plan_solve_buffers(coh_diffusion_plan *plan, int channel, coh_buffer *b,
                                            coh_buffer *phi,
                                            const coh_diffusion_solve_options *options,
                                            coh_diffusion_report *report) {
  if (!plan || !b || !phi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve_buffers: %s is NULL",
                    !plan ? "plan"
                    : !b  ? "b"
                          : "phi");
  if (channel < 0 || channel >= plan->channels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve_buffers: channel %d of %d",
                    channel, plan->channels);
  const coh_diffusion_solve_options o = options ? *options : coh_diffusion_solve_defaults();
  if (o.phi_double && plan->wide != COH_DIFFUSION_DOUBLE)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "diffusion solve_buffers: phi_double needs a double-precision plan; this one "
                    "is float-float (device %s)",
                    coh_ctx_device(plan->ctx)->id);
  const size_t n = coh_grid_nodes(&plan->grid), bytes = n * sizeof(float);
  const size_t phi_bytes = n * (o.phi_double ? sizeof(double) : sizeof(float));
  if (coh_buffer_size(b) < bytes || coh_buffer_size(phi) < phi_bytes)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve_buffers: b holds %zu bytes and phi %zu, the grid needs %zu "
                    "and %zu",
                    coh_buffer_size(b), coh_buffer_size(phi), bytes, phi_bytes);
  if (b == phi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve_buffers: b and phi must be different buffers");
  int pre = 0, post = 0;
  coh_status st = check_options(&o, &pre, &post);
  if (st != COH_SUCCESS) return st;
  if (o.solver == COH_DIFFUSION_PCG && (st = pcg_buffers(plan)) != COH_SUCCESS) return st;
  coh_diffusion_report rep;
  memset(&rep, 0, sizeof rep);
  rep.pre_smooth = pre;
  rep.post_smooth = post;
  const double t0 = coh_now_seconds();
  const coh_mg_dims *l0 = &plan->level[0];
  double bb = 0.0;
  const size_t phi_at = (size_t)coh_mg_pad(l0) * sizeof(double); /* the volume in plan->phi */
  COH_TRY(st, coh_mg_pack(plan->ctx, plan->wide, l0, b, plan->b, 0, 0));
  if (o.phi_double) { /* zero the pads (and all), then the iterate as it is */
    COH_TRY(st, coh_mg_pack(plan->ctx, plan->wide, l0, b, plan->phi, 1, 1));
    if (o.warm_start) COH_TRY(st, coh_buffer_copy(plan->ctx, phi, 0, plan->phi, phi_at, phi_bytes));
  } else {
    COH_TRY(st, coh_mg_pack(plan->ctx, plan->wide, l0, phi, plan->phi, 1, !o.warm_start));
  }
  COH_TRY(st, coh_mg_dot(plan->ctx, plan->wide, coh_mg_padded(l0), plan->b, plan->b, plan->partials,
                         &bb));
  if (!isfinite(bb)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "diffusion solve_buffers: b is not finite");
    goto cleanup;
  }
  if (bb > 0.0) {
    const int pcg = o.solver == COH_DIFFUSION_PCG;
    const cycle_ctx cc = {plan, &plan->channel[channel], pre, post, pcg, pcg ? plan->r : plan->e};
    COH_TRY(st, iterate(&cc, &o, sqrt(bb), &rep));
    rep.converged = rep.residual <= o.tol;
    if (rep.cycles > 0 && rep.residuals[0] > 0.0)
      rep.convergence_factor = pow(rep.residual / rep.residuals[0], 1.0 / rep.cycles);
  } else { /* phi = 0 exactly */
    COH_TRY(st, coh_mg_pack(plan->ctx, plan->wide, l0, b, plan->phi, 1, 1));
    rep.converged = 1;
    rep.history = 1;
  }
  if (o.phi_double)
    COH_TRY(st, coh_buffer_copy(plan->ctx, plan->phi, phi_at, phi, 0, phi_bytes));
  else
    COH_TRY(st, coh_mg_unpack(plan->ctx, plan->wide, l0, plan->phi, phi));
  COH_TRY(st, coh_ctx_finish(plan->ctx));
  rep.seconds = coh_now_seconds() - t0;
  if (report) *report = rep;
cleanup:
  return st;
}
