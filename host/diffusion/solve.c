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

/* PCG from zero (or a warm start) or from the full-multigrid start. */
static int is_pcg(coh_diffusion_solver s) {
  return s == COH_DIFFUSION_PCG || s == COH_DIFFUSION_FMG_PCG;
}

/* The interpolation weights of level l of the cycle's channel. */
#define W(l) (cc->ch->weights[l])

typedef struct cycle_ctx {
  coh_diffusion_plan *plan;
  coh_mg_channel *ch;
  int pre, post;
  int symmetric; /* post-smoothing in reverse colour order (PCG) */
  int m;         /* right-hand sides in this batch: every op runs on all m in one launch */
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
                                        reverse ? 1 - c : c, cc->m);
      if (st != COH_SUCCESS) return st;
    }
  return COH_SUCCESS;
}

/* Approximately solves A_l x_l = rhs_l (levels >= 1, float), from x_l = 0 when zero_guess. */
static coh_status coarse_cycle(const cycle_ctx *cc, int l, int zero_guess) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const int L = pl->levels - 1, m = cc->m;
  coh_status st = COH_SUCCESS;
  if (l == L)
    return coh_mg_coarsest(ctx, pl->wide, &pl->level[L], cc->ch->inverse, pl->rhs[L], pl->x[L], m);
  const int from_zero = zero_guess && cc->pre == 0;
  if (from_zero) {
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->rhs[l],
                                pl->rhs[l + 1], m));
  } else {
    if (zero_guess) COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[l]) * m, pl->x[l]));
    COH_TRY(st, smooth27_sweeps(cc, l, cc->pre, 0));
    COH_TRY(st, coh_mg_residual27(ctx, &pl->level[l], cc->ch->stencil[l], pl->rhs[l], pl->x[l],
                                  cc->scratch, 0, m));
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), cc->scratch,
                                pl->rhs[l + 1], m));
  }
  COH_TRY(st, coarse_cycle(cc, l + 1, 1));
  COH_TRY(st, coh_mg_prolong(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->x[l + 1],
                             pl->x[l], !from_zero, m));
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
      coh_status st = coh_mg_smooth7(pl->ctx, &pl->params, cc->ch->stencil[0], b, x,
                                     reverse ? 1 - c : c, cc->m);
      if (st != COH_SUCCESS) return st;
    }
  return COH_SUCCESS;
}

/* One V-cycle of iterative refinement: plan->r holds b - A phi (from coh_mg_residual7w); the
 * float correction e of A e = r goes into phi, scaled per right-hand side by plan->alpha (1, or 0
 * for those that have converged). Pre-smoothing is folded into phi before the coarse correction
 * (r <- r - A e in place), so no second residual buffer is needed. */
static coh_status fine_cycle(const cycle_ctx *cc) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  coh_status st = COH_SUCCESS;
  const coh_mg_dims *l0 = &pl->level[0];
  const size_t n = coh_mg_padded(l0);
  const int m = cc->m;
  if (pl->levels == 1) { /* the finest level is the coarsest: phi += A^-1 r */
    COH_TRY(st, coh_mg_coarsest(ctx, pl->wide, l0, cc->ch->inverse, pl->r, pl->e, m));
    return coh_mg_axpy_w(ctx, pl->wide, n, pl->alpha, pl->e, pl->phi, m);
  }
  if (cc->pre > 0) {
    COH_TRY(st, coh_mg_fill(ctx, n * m, pl->e));
    COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->pre, 0));
    COH_TRY(st, coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->r, pl->e, pl->r, 0, m));
    COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, pl->alpha, pl->e, pl->phi, m));
  }
  COH_TRY(st, coh_mg_restrict(ctx, l0, &pl->level[1], W(1), pl->r, pl->rhs[1], m));
  COH_TRY(st, coarse_cycle(cc, 1, 1));
  /* The coarse levels' scratch used the start of e: zero it, so that e's pads (added to phi's
   * below) are zero again; the prolongation writes every volume node. */
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[1]) * m, pl->e));
  COH_TRY(st, coh_mg_prolong(ctx, l0, &pl->level[1], W(1), pl->x[1], pl->e, 0, m));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->post, cc->symmetric));
  COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, pl->alpha, pl->e, pl->phi, m));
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
  const int m = cc->m;
  if (pl->levels == 1) return coh_mg_coarsest(ctx, pl->wide, l0, cc->ch->inverse, pl->r, pl->e, m);
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(l0) * m, pl->e));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->pre, 0));
  COH_TRY(st, coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->r, pl->e, pl->r, 0, m));
  COH_TRY(st, coh_mg_restrict(ctx, l0, &pl->level[1], W(1), pl->r, pl->rhs[1], m));
  COH_TRY(st, coarse_cycle(cc, 1, 1));
  /* The coarse levels' scratch used the start of r (level 1 is the largest): zero it, so that
   * r's pads are zero again for the dot products over whole buffers. */
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[1]) * m, pl->r));
  COH_TRY(st, coh_mg_residual7w(ctx, pl->wide, &pl->params, cc->ch->stencil[0], pl->b, pl->phi,
                                pl->r, m));
  COH_TRY(st, coh_mg_prolong(ctx, l0, &pl->level[1], W(1), pl->x[1], pl->e, 1, m));
  COH_TRY(st, smooth7_sweeps(cc, pl->r, pl->e, cc->post, cc->symmetric));
cleanup:
  return st;
}

/* The full-multigrid start from phi = 0: b restricted to every level, the coarsest solved
 * exactly, then on each finer level the interpolated coarse solution improved by one V-cycle;
 * phi = P x_1 (plan->alpha holds ones). */
static coh_status fmg_start(const cycle_ctx *cc) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const int L = pl->levels - 1, m = cc->m;
  coh_status st = COH_SUCCESS;
  if (L == 0) return COH_SUCCESS; /* one level: the first cycle is the exact solve */
  COH_TRY(st, coh_mg_restrict(ctx, &pl->level[0], &pl->level[1], W(1), pl->b, pl->rhs[1], m));
  for (int l = 1; l < L; l++)
    COH_TRY(st, coh_mg_restrict(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->rhs[l],
                                pl->rhs[l + 1], m));
  COH_TRY(st,
          coh_mg_coarsest(ctx, pl->wide, &pl->level[L], cc->ch->inverse, pl->rhs[L], pl->x[L], m));
  for (int l = L - 1; l >= 1; l--) {
    COH_TRY(st, coh_mg_prolong(ctx, &pl->level[l], &pl->level[l + 1], W(l + 1), pl->x[l + 1],
                               pl->x[l], 0, m));
    COH_TRY(st, coarse_cycle(cc, l, 0));
  }
  COH_TRY(st, coh_mg_fill(ctx, coh_mg_padded(&pl->level[1]) * m, cc->scratch)); /* as fine_cycle */
  COH_TRY(st, coh_mg_prolong(ctx, &pl->level[0], &pl->level[1], W(1), pl->x[1], pl->e, 0, m));
  COH_TRY(st,
          coh_mg_axpy_w(ctx, pl->wide, coh_mg_padded(&pl->level[0]), pl->alpha, pl->e, pl->phi, m));
cleanup:
  return st;
}

/* r = b - A phi in the wide precision and each right-hand side's relative norm (0 where b is 0). */
static coh_status true_residual(const cycle_ctx *cc, const double *bnorm, const int *active,
                                double *rel) {
  coh_diffusion_plan *pl = cc->plan;
  const coh_mg_dims *l0 = &pl->level[0];
  double rr[COH_MG_MAX_BATCH];
  coh_status st = coh_mg_residual7w(pl->ctx, pl->wide, &pl->params, cc->ch->stencil[0], pl->b,
                                    pl->phi, pl->r, cc->m);
  if (st == COH_SUCCESS)
    st = coh_mg_dot(pl->ctx, pl->wide, coh_mg_padded(l0), pl->r, pl->r, pl->partials, rr, cc->m);
  if (st != COH_SUCCESS) return st;
  for (int i = 0; i < cc->m; i++) {
    rel[i] = bnorm[i] > 0.0 ? sqrt(rr[i]) / bnorm[i] : 0.0;
    if (active[i] && !isfinite(rel[i]))
      return coh_fail(COH_ERROR_INTERNAL,
                      "diffusion solve: the residual of right-hand side %d of the batch is %g "
                      "(diverged)",
                      i, rel[i]);
  }
  return COH_SUCCESS;
}

static void record(coh_diffusion_report *rep, double rel) {
  if (rep->history <= COH_DIFFUSION_MAX_HISTORY) rep->residuals[rep->history++] = rel;
  rep->residual = rel;
}

/* PCG's search direction p (A p goes into r, which is recomputed every iteration). */
static coh_status pcg_buffers(coh_diffusion_plan *pl) {
  const size_t count = coh_mg_padded(&pl->level[0]) * (size_t)pl->batch;
  coh_status st = COH_SUCCESS;
  if (!pl->p && (st = coh_mg_plan_buffer(pl, count * sizeof(float), &pl->p)) == COH_SUCCESS)
    st = coh_mg_fill(pl->ctx, count, pl->p);
  return st;
}

/* Uploads plan->alpha: `value` for the active right-hand sides, 0 for the others. */
static coh_status masked_alpha(const cycle_ctx *cc, const double *value, const int *active) {
  double a[COH_MG_MAX_BATCH];
  for (int i = 0; i < cc->m; i++)
    a[i] = active[i] ? value[i] : 0.0;
  return coh_mg_scalars(cc->plan->ctx, cc->plan->wide, a, cc->m, cc->plan->alpha);
}

/* Cycles on the batch (plan->b and the initial phi staged) until every right-hand side with b != 0
 * reaches tol or max_cycles pass; a right-hand side stops where it converges (its phi is frozen by
 * a zero step) and its report counts its own cycles. bnorm: ||b|| of each. */
static coh_status iterate(const cycle_ctx *cc, const coh_diffusion_solve_options *o,
                          const double *bnorm, coh_diffusion_report *rep) {
  coh_diffusion_plan *pl = cc->plan;
  coh_ctx *ctx = pl->ctx;
  const coh_mg_dims *l0 = &pl->level[0];
  const size_t n = coh_mg_padded(l0);
  const int m = cc->m;
  coh_status st = COH_SUCCESS;
  double rel[COH_MG_MAX_BATCH], rz_old[COH_MG_MAX_BATCH], ones[COH_MG_MAX_BATCH];
  int active[COH_MG_MAX_BATCH], any = 0, cycles = 0;
  for (int i = 0; i < m; i++) {
    ones[i] = 1.0;
    active[i] = bnorm[i] > 0.0;
    rz_old[i] = 1.0;
  }
  if ((o->solver == COH_DIFFUSION_FMG || o->solver == COH_DIFFUSION_FMG_PCG) && !o->warm_start) {
    COH_TRY(st, masked_alpha(cc, ones, active));
    COH_TRY(st, fmg_start(cc));
  }
  COH_TRY(st, true_residual(cc, bnorm, active, rel));
  for (int i = 0; i < m; i++) {
    record(&rep[i], rel[i]);
    active[i] = active[i] && rel[i] > o->tol;
    any |= active[i];
  }
  size_t bytes = 0;
  const double t0 = coh_now_seconds();
  coh_mg_meter_start(&bytes);
  while (any && cycles < o->max_cycles) {
    if (!is_pcg(o->solver)) {
      COH_TRY(st, masked_alpha(cc, ones, active));
      COH_TRY(st, fine_cycle(cc));
    } else {
      double rz[COH_MG_MAX_BATCH], pq[COH_MG_MAX_BATCH], beta[COH_MG_MAX_BATCH],
          alpha[COH_MG_MAX_BATCH];
      COH_TRY(st, precondition(cc));
      COH_TRY(st, coh_mg_dot(ctx, pl->wide, n, pl->r, pl->e, pl->partials, rz, m));
      /* p = z where a right-hand side starts (or has stopped: its p stays finite) */
      for (int i = 0; i < m; i++)
        beta[i] = active[i] && rep[i].cycles > 0 ? rz[i] / rz_old[i] : 0.0;
      COH_TRY(st, coh_mg_scalars_f(ctx, beta, m, pl->beta));
      COH_TRY(st, coh_mg_xpby(ctx, n, pl->e, pl->beta, pl->p, m));
      COH_TRY(st,
              coh_mg_residual7f(ctx, &pl->params, cc->ch->stencil[0], pl->p, pl->p, pl->r, 1, m));
      COH_TRY(st, coh_mg_dot(ctx, pl->wide, n, pl->p, pl->r, pl->partials, pq, m));
      for (int i = 0; i < m; i++) {
        if (active[i] && !(rz[i] > 0.0 && pq[i] > 0.0)) {
          st = coh_fail(COH_ERROR_INTERNAL,
                        "diffusion solve: PCG breakdown at iteration %d of right-hand side %d of "
                        "the batch (r.z = %g, p.Ap = %g)",
                        rep[i].cycles + 1, i, rz[i], pq[i]);
          goto cleanup;
        }
        alpha[i] = active[i] ? rz[i] / pq[i] : 0.0;
        if (active[i]) rz_old[i] = rz[i];
      }
      COH_TRY(st, masked_alpha(cc, alpha, active));
      COH_TRY(st, coh_mg_axpy_w(ctx, pl->wide, n, pl->alpha, pl->p, pl->phi, m));
    }
    COH_TRY(st, true_residual(cc, bnorm, active, rel));
    cycles++;
    any = 0;
    for (int i = 0; i < m; i++) {
      if (!active[i]) continue;
      rep[i].cycles++;
      record(&rep[i], rel[i]);
      active[i] = rel[i] > o->tol;
      any |= active[i];
    }
  }
  /* The batch's cycle time and traffic, shared evenly by its right-hand sides. */
  for (int i = 0; i < m; i++) {
    rep[i].cycle_seconds = (coh_now_seconds() - t0) / m;
    if (cycles) rep[i].bytes_per_cycle = (double)bytes / cycles / m;
  }
cleanup:
  coh_mg_meter_stop();
  return st;
}

/* The report fields that follow from the history. */
static void finish_report(coh_diffusion_report *rep, double tol) {
  rep->converged = rep->residual <= tol;
  if (rep->cycles > 0 && rep->residuals[0] > 0.0)
    rep->convergence_factor = pow(rep->residual / rep->residuals[0], 1.0 / rep->cycles);
}

coh_diffusion_solve_options coh_diffusion_solve_defaults(void) {
  coh_diffusion_solve_options o;
  memset(&o, 0, sizeof o);
  o.solver = COH_DIFFUSION_FMG_PCG;
  o.tol = 1e-6;
  o.max_cycles = 100;
  o.pre_smooth = -1;
  o.post_smooth = -1;
  o.warm_start = 0;
  return o;
}

static coh_status check_options(const coh_diffusion_solve_options *o, int *pre, int *post) {
  if (o->solver != COH_DIFFUSION_VCYCLE && o->solver != COH_DIFFUSION_FMG &&
      o->solver != COH_DIFFUSION_PCG && o->solver != COH_DIFFUSION_FMG_PCG)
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
  const int pcg = is_pcg(o->solver);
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

/* The host form's staging of the finest iterates of m right-hand sides: the volumes of `host` (m
 * padded doubles) to and from plan->phi, through `ff` (per right-hand side 2 padded floats: hi,
 * then lo) in a float-float plan. */
static coh_status phi_upload(coh_diffusion_plan *plan, const double *host, float *ff, int m) {
  const size_t padded = coh_mg_padded(&plan->level[0]), count = padded * (size_t)m;
  if (plan->wide != COH_DIFFUSION_FLOAT_FLOAT)
    return coh_buffer_write(plan->ctx, plan->phi, 0, count * sizeof *host, host);
  for (size_t i = 0; i < (size_t)m; i++)
    for (size_t q = 0; q < padded; q++) {
      const double v = host[i * padded + q];
      float *block = ff + 2 * i * padded;
      block[q] = (float)v;
      block[padded + q] = (float)(v - (double)block[q]);
    }
  return coh_buffer_write(plan->ctx, plan->phi, 0, 2 * count * sizeof *ff, ff);
}

static coh_status phi_download(coh_diffusion_plan *plan, double *host, float *ff, int m) {
  const size_t padded = coh_mg_padded(&plan->level[0]), count = padded * (size_t)m;
  if (plan->wide != COH_DIFFUSION_FLOAT_FLOAT)
    return coh_buffer_read(plan->ctx, plan->phi, 0, count * sizeof *host, host);
  coh_status st = coh_buffer_read(plan->ctx, plan->phi, 0, 2 * count * sizeof *ff, ff);
  for (size_t i = 0; st == COH_SUCCESS && i < (size_t)m; i++)
    for (size_t q = 0; q < padded; q++)
      host[i * padded + q] = (double)ff[2 * i * padded + q] + (double)ff[(2 * i + 1) * padded + q];
  return st;
}

/* Right-hand sides first .. first + m - 1 of channel c (host form): checks and stages b and the
 * initial phi, iterates the batch, writes phi and the reports. */
static coh_status solve_batch(coh_diffusion_plan *plan, int c, int first, int m, const float *b,
                              float *phi, const coh_diffusion_solve_options *o, int pre, int post,
                              double *host, float *ff, float *bs, coh_diffusion_report *reports) {
  const size_t n = coh_grid_nodes(&plan->grid), pad = (size_t)coh_mg_pad(&plan->level[0]);
  const size_t padded = coh_mg_padded(&plan->level[0]);
  const double t0 = coh_now_seconds();
  double bnorm[COH_MG_MAX_BATCH], scale[COH_MG_MAX_BATCH];
  coh_status st = COH_SUCCESS;
  coh_diffusion_report *rep = coh_calloc((size_t)m, sizeof *rep, "the batch's reports");
  if (!rep) return COH_ERROR_OUT_OF_MEMORY;
  for (int i = 0; i < m; i++) {
    const size_t off = ((size_t)(first + i) * plan->channels + c) * n;
    double bb = 0.0, peak = 0.0;
    rep[i].pre_smooth = pre;
    rep[i].post_smooth = post;
    for (size_t q = 0; q < n; q++) {
      if (!isfinite(b[off + q])) {
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "diffusion solve: b of right-hand side %d, channel %d is %g at index %zu",
                      first + i, c, (double)b[off + q], q);
        goto cleanup;
      }
      peak = fmax(peak, fabs((double)b[off + q]));
    }
    /* The problem is linear: solve for b / 2^e with max |b| / 2^e in [1, 2) and scale phi back.
     * Powers of two scale every rounding exactly, and the iterates stay far from the float
     * range's ends (which a float-float plan's dot products would otherwise leave). */
    scale[i] = peak > 0.0 ? ldexp(1.0, -ilogb(peak)) : 1.0;
    for (size_t q = 0; q < n; q++) {
      bs[q] = (float)(b[off + q] * scale[i]);
      bb += (double)bs[q] * bs[q];
    }
    bnorm[i] = sqrt(bb);
    /* phi = 0 exactly where b is 0; the block's pads stay zero */
    for (size_t q = 0; q < padded; q++)
      host[i * padded + q] = 0.0;
    if (o->warm_start && bb > 0.0)
      for (size_t q = 0; q < n; q++)
        host[i * padded + pad + q] = (double)phi[off + q] * scale[i];
    COH_TRY(st, coh_buffer_write(plan->ctx, plan->b, (i * padded + pad) * sizeof(float),
                                 n * sizeof(float), bs));
  }
  const int pcg = is_pcg(o->solver);
  const cycle_ctx cc = {plan, &plan->channel[c], pre, post, pcg, m, pcg ? plan->r : plan->e};
  COH_TRY(st, phi_upload(plan, host, ff, m));
  COH_TRY(st, iterate(&cc, o, bnorm, rep));
  COH_TRY(st, phi_download(plan, host, ff, m));
  for (int i = 0; i < m; i++) {
    const size_t off = ((size_t)(first + i) * plan->channels + c) * n;
    for (size_t q = 0; q < n; q++)
      phi[off + q] = (float)(host[i * padded + pad + q] / scale[i]);
    finish_report(&rep[i], o->tol);
    rep[i].seconds = (coh_now_seconds() - t0) / m;
    if (reports) reports[(size_t)(first + i) * plan->channels + c] = rep[i];
  }
cleanup:
  free(rep);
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
  if (is_pcg(o.solver) && (st = pcg_buffers(plan)) != COH_SUCCESS) return st;
  const size_t padded = coh_mg_padded(&plan->level[0]) * (size_t)plan->batch;
  double *host = coh_calloc(padded, sizeof *host, "the solve's double staging array");
  float *ff = plan->wide == COH_DIFFUSION_FLOAT_FLOAT
                  ? coh_calloc(2 * padded, sizeof *ff, "the solve's float-float staging array")
                  : NULL;
  float *bs = coh_malloc(coh_grid_nodes(&plan->grid) * sizeof *bs, "the scaled right-hand side");
  if (!host || !bs || (plan->wide == COH_DIFFUSION_FLOAT_FLOAT && !ff)) {
    free(host);
    free(ff);
    free(bs);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  /* Channel by channel (each its own hierarchy), plan->batch right-hand sides per launch. */
  for (int c = 0; c < plan->channels && st == COH_SUCCESS; c++)
    for (int first = 0; first < count && st == COH_SUCCESS; first += plan->batch) {
      const int m = count - first < plan->batch ? count - first : plan->batch;
      st = solve_batch(plan, c, first, m, b, phi, &o, pre, post, host, ff, bs, reports);
    }
  free(host);
  free(ff);
  free(bs);
  return st;
}

/* Where the right-hand sides of a buffer-form batch live: i's b is volume volume[i] of b[i], its
 * phi the same volume of phi[i]. */
typedef struct buffer_batch {
  coh_buffer *b[COH_MG_MAX_BATCH], *phi[COH_MG_MAX_BATCH];
  int volume[COH_MG_MAX_BATCH];
} buffer_batch;

/* Right-hand sides first .. first + m - 1 of the buffer form (set: where they live): staged into
 * the plan's blocks on the device, iterated as one batch, copied back out. */
static coh_status buffers_batch(coh_diffusion_plan *plan, int channel, int first, int m,
                                const buffer_batch *set, const coh_diffusion_solve_options *o,
                                int pre, int post, coh_diffusion_report *reports) {
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = plan->ctx;
  const coh_mg_dims *l0 = &plan->level[0];
  const size_t n = coh_mg_nodes(l0), pad = (size_t)coh_mg_pad(l0), padded = coh_mg_padded(l0);
  const double t0 = coh_now_seconds();
  double bb[COH_MG_MAX_BATCH], bnorm[COH_MG_MAX_BATCH], peak[COH_MG_MAX_BATCH];
  float scale[COH_MG_MAX_BATCH];
  const int ff = plan->wide == COH_DIFFUSION_FLOAT_FLOAT;
  coh_diffusion_report *rep = coh_calloc((size_t)m, sizeof *rep, "the batch's reports");
  if (!rep) return COH_ERROR_OUT_OF_MEMORY;
  for (int i = 0; i < m; i++) {
    rep[i].pre_smooth = pre;
    rep[i].post_smooth = post;
    scale[i] = 1.0f;
    COH_TRY(st,
            coh_mg_pack(ctx, plan->wide, l0, set->b[i], set->volume[i], plan->b, i, 0, 0, 1.0f));
  }
  if (ff) {
    /* Float-float has float's exponent range: b is rescaled by a power of two so that its max is
     * in [1, 2) (as the host form does), and phi back; exact. */
    COH_TRY(st, coh_mg_maxabs(ctx, padded, plan->b, plan->partials, peak, m));
    for (int i = 0; i < m; i++) {
      if (!isfinite(peak[i])) {
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "diffusion solve_buffers: b of right-hand side %d is not finite", first + i);
        goto cleanup;
      }
      if (peak[i] > 0.0) {
        const int e = ilogb(peak[i]);
        scale[i] = ldexpf(1.0f, e > 126 ? -126 : e < -126 ? 126 : -e);
      }
      if (scale[i] != 1.0f)
        COH_TRY(st, coh_mg_pack(ctx, plan->wide, l0, set->b[i], set->volume[i], plan->b, i, 0, 0,
                                scale[i]));
    }
  }
  for (int i = 0; i < m; i++) {
    if (o->phi_double) { /* the iterate as it is (the block's pads are zero) */
      if (o->warm_start)
        COH_TRY(st, coh_buffer_copy(ctx, set->phi[i], (size_t)set->volume[i] * n * sizeof(double),
                                    plan->phi, ((size_t)i * padded + pad) * sizeof(double),
                                    n * sizeof(double)));
      else
        COH_TRY(st, coh_mg_pack(ctx, plan->wide, l0, set->b[i], set->volume[i], plan->phi, i, 1, 1,
                                1.0f));
    } else {
      COH_TRY(st, coh_mg_pack(ctx, plan->wide, l0, set->phi[i], set->volume[i], plan->phi, i, 1,
                              !o->warm_start, scale[i]));
    }
  }
  COH_TRY(st, coh_mg_dot(ctx, plan->wide, padded, plan->b, plan->b, plan->partials, bb, m));
  for (int i = 0; i < m; i++) {
    if (!isfinite(bb[i])) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "diffusion solve_buffers: b of right-hand side %d is not finite", first + i);
      goto cleanup;
    }
    bnorm[i] = sqrt(bb[i]);
    if (bb[i] == 0.0) /* phi = 0 exactly */
      COH_TRY(st, coh_mg_pack(ctx, plan->wide, l0, set->b[i], set->volume[i], plan->phi, i, 1, 1,
                              1.0f));
  }
  const int pcg = is_pcg(o->solver);
  const cycle_ctx cc = {plan, &plan->channel[channel], pre, post, pcg, m, pcg ? plan->r : plan->e};
  COH_TRY(st, iterate(&cc, o, bnorm, rep));
  for (int i = 0; i < m; i++) {
    if (o->phi_double)
      COH_TRY(st, coh_buffer_copy(ctx, plan->phi, ((size_t)i * padded + pad) * sizeof(double),
                                  set->phi[i], (size_t)set->volume[i] * n * sizeof(double),
                                  n * sizeof(double)));
    else
      COH_TRY(st, coh_mg_unpack(ctx, plan->wide, l0, plan->phi, i, set->phi[i], set->volume[i],
                                1.0f / scale[i]));
  }
  COH_TRY(st, coh_ctx_finish(ctx));
  for (int i = 0; i < m; i++) {
    finish_report(&rep[i], o->tol);
    rep[i].seconds = (coh_now_seconds() - t0) / m;
    if (reports) reports[first + i] = rep[i];
  }
cleanup:
  free(rep);
  return st;
}

/* The checks both buffer forms share (what, for the messages: the function's name). */
static coh_status check_buffer_form(const coh_diffusion_plan *plan, int channel, int count,
                                    const coh_diffusion_solve_options *o, const char *what) {
  if (!plan) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion %s: plan is NULL", what);
  if (channel < 0 || channel >= plan->channels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion %s: channel %d of %d", what, channel,
                    plan->channels);
  if (count < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion %s: count = %d", what, count);
  if (o->phi_double && plan->wide != COH_DIFFUSION_DOUBLE)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "diffusion %s: phi_double needs a double-precision plan; this one is "
                    "float-float (device %s)",
                    what, coh_ctx_device(plan->ctx)->id);
  return COH_SUCCESS;
}

/* Solves the count right-hand sides, the plan's batch at a time: volume first + i of b and phi
 * (contiguous), or the volumes of b_list[i] and phi_list[i] (lists, when b_list is given). */
static coh_status solve_buffer_batches(coh_diffusion_plan *plan, int channel, int count,
                                       coh_buffer *b, coh_buffer *phi, coh_buffer *const *b_list,
                                       coh_buffer *const *phi_list,
                                       const coh_diffusion_solve_options *o,
                                       coh_diffusion_report *reports) {
  int pre = 0, post = 0;
  coh_status st = check_options(o, &pre, &post);
  if (st != COH_SUCCESS) return st;
  if (is_pcg(o->solver) && (st = pcg_buffers(plan)) != COH_SUCCESS) return st;
  for (int first = 0; first < count && st == COH_SUCCESS; first += plan->batch) {
    const int m = count - first < plan->batch ? count - first : plan->batch;
    buffer_batch set;
    for (int i = 0; i < m; i++) {
      set.b[i] = b_list ? b_list[first + i] : b;
      set.phi[i] = b_list ? phi_list[first + i] : phi;
      set.volume[i] = b_list ? 0 : first + i;
    }
    st = buffers_batch(plan, channel, first, m, &set, o, pre, post, reports);
  }
  return st;
}

coh_status coh_diffusion_plan_solve_buffers_many(coh_diffusion_plan *plan, int channel, int count,
                                                 coh_buffer *b, coh_buffer *phi,
                                                 const coh_diffusion_solve_options *options,
                                                 coh_diffusion_report *reports) {
  const coh_diffusion_solve_options o = options ? *options : coh_diffusion_solve_defaults();
  coh_status st = check_buffer_form(plan, channel, count, &o, "solve_buffers");
  if (st != COH_SUCCESS) return st;
  if (!b || !phi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve_buffers: %s is NULL",
                    !b ? "b" : "phi");
  const size_t n = coh_grid_nodes(&plan->grid);
  if ((size_t)count * n > (size_t)INT32_MAX)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "diffusion solve_buffers: %d volumes of %zu nodes are more than 2^31 values "
                    "(the kernels index with 32-bit ints)",
                    count, n);
  const size_t bytes = (size_t)count * n * sizeof(float);
  const size_t phi_bytes = (size_t)count * n * (o.phi_double ? sizeof(double) : sizeof(float));
  if (coh_buffer_size(b) < bytes || coh_buffer_size(phi) < phi_bytes)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve_buffers: b holds %zu bytes and phi %zu, %d volumes of the "
                    "grid need %zu and %zu",
                    coh_buffer_size(b), coh_buffer_size(phi), count, bytes, phi_bytes);
  if (b == phi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion solve_buffers: b and phi must be different buffers");
  return solve_buffer_batches(plan, channel, count, b, phi, NULL, NULL, &o, reports);
}

coh_status coh_diffusion_plan_solve_buffer_list(coh_diffusion_plan *plan, int channel, int count,
                                                coh_buffer *const *b, coh_buffer *const *phi,
                                                const coh_diffusion_solve_options *options,
                                                coh_diffusion_report *reports) {
  const coh_diffusion_solve_options o = options ? *options : coh_diffusion_solve_defaults();
  coh_status st = check_buffer_form(plan, channel, count, &o, "solve_buffer_list");
  if (st != COH_SUCCESS) return st;
  if (count > 0 && (!b || !phi))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion solve_buffer_list: b or phi is NULL");
  const size_t n = coh_grid_nodes(&plan->grid), bytes = n * sizeof(float);
  const size_t phi_bytes = n * (o.phi_double ? sizeof(double) : sizeof(float));
  for (int i = 0; i < count; i++) {
    if (!b[i] || !phi[i] || coh_buffer_size(b[i]) < bytes || coh_buffer_size(phi[i]) < phi_bytes)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "diffusion solve_buffer_list: right-hand side %d: b and phi must hold %zu "
                      "and %zu bytes",
                      i, bytes, phi_bytes);
    for (int j = 0; j < count; j++)
      if (phi[i] == b[j] || (j != i && phi[i] == phi[j]))
        return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                        "diffusion solve_buffer_list: phi of right-hand side %d is also %s of "
                        "right-hand side %d",
                        i, phi[i] == b[j] ? "b" : "phi", j);
  }
  return solve_buffer_batches(plan, channel, count, NULL, NULL, b, phi, &o, reports);
}

coh_status coh_diffusion_plan_solve_buffers(coh_diffusion_plan *plan, int channel, coh_buffer *b,
                                            coh_buffer *phi,
                                            const coh_diffusion_solve_options *options,
                                            coh_diffusion_report *report) {
  return coh_diffusion_plan_solve_buffers_many(plan, channel, 1, b, phi, options, report);
}
