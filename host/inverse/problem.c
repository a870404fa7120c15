/* The inverse problem's objective and its adjoint gradient (include/coh/inverse.h).
 *
 * Fields: with store_fields, the M forward fields of the lowest objective evaluated so far are
 * kept ("best") next to a second set for the evaluation in progress ("trial"); every forward
 * solve starts warm from the best set, and a gradient asked at exactly the best point (which is
 * where the optimiser asks it: at the point its line search accepted) reuses them, so it costs M
 * adjoint solves. The adjoint fields are kept too, as warm starts for the next gradient. Without
 * store_fields one forward and one adjoint field serve every measurement, cold-started. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "diffusion/light_internal.h"
#include "inverse/inverse_internal.h"

coh_inverse_options coh_inverse_defaults(void) {
  coh_inverse_options o;
  memset(&o, 0, sizeof o);
  o.lambda = 1e-5;
  o.tol = 1e-6;
  o.ft = 1.0;
  o.store_fields = 1;
  return o;
}

size_t coh_inverse_parameter_count(const coh_inverse_problem *p) { return p ? 2 * p->n : 0; }
double coh_inverse_last_misfit(const coh_inverse_problem *p) { return p ? p->last_misfit : 0.0; }

void coh_inverse_get_stats(const coh_inverse_problem *p, coh_inverse_stats *s) {
  if (!p || !s) return;
  *s = p->stats;
  coh_diffusion_plan_info info;
  if (coh_diffusion_plan_get_info(p->plan, &info) == COH_SUCCESS)
    /* the plan, the fields, the right-hand sides (2 M with stored fields, else 2), kappa and the
     * two gradient sums */
    s->device_bytes = info.device_bytes + s->field_bytes +
                      2 * (size_t)(p->opt.store_fields ? p->M : 1) * p->n * sizeof(float) +
                      p->n * (sizeof(float) + 2 * sizeof(double));
}

void coh_inverse_parameters(size_t n, const float *sigma_a, const float *sigma_s, double *x) {
  for (size_t p = 0; p < n; p++) {
    x[p] = log((double)sigma_a[p]);
    x[n + p] = log((double)sigma_s[p]);
  }
}

void coh_inverse_material(size_t n, const double *x, float *kappa, float *mu) {
  for (size_t p = 0; p < n; p++) {
    const double sa = exp(x[p]), ss = exp(x[n + p]);
    kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
    mu[p] = (float)sa;
  }
}

static void free_set(coh_buffer ***set, int count) {
  if (!*set) return;
  for (int m = 0; m < count; m++)
    coh_buffer_destroy(&(*set)[m]);
  free(*set);
  *set = NULL;
}

void coh_inverse_problem_destroy(coh_inverse_problem **pp) {
  if (!pp || !*pp) return;
  coh_inverse_problem *p = *pp;
  const int sets = p->opt.store_fields ? p->M : 1;
  free_set(&p->best, sets);
  free_set(&p->trial, sets);
  free_set(&p->adj, sets);
  if (p->opt.store_fields) {
    free_set(&p->rhs_m, p->M);
    free_set(&p->adj_rhs_m, p->M);
  }
  coh_buffer_destroy(&p->rhs);
  coh_buffer_destroy(&p->adj_rhs);
  coh_buffer_destroy(&p->kappa_buf);
  coh_buffer_destroy(&p->gk);
  coh_buffer_destroy(&p->gm);
  coh_diffusion_plan_destroy(&p->plan);
  free(p->measured);
  free(p->weight);
  free(p->front_light);
  free(p->lit_rhs);
  free(p->kappa);
  free(p->mu);
  free(p->adj_face);
  free(p->face);
  free(p->grad_k);
  free(p->grad_m);
  free(p->x_best);
  free(p);
  *pp = NULL;
}

static coh_status check_data(const coh_inverse_data *d) {
  coh_status st = coh_grid_validate(&d->grid);
  if (st != COH_SUCCESS) return st;
  if (d->count < 1 || !d->light || !d->radiance)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse: %s",
                    d->count < 1 ? "no measurements" : "light or radiance is NULL");
  if (d->lit_face != COH_DIFFUSION_FRONT && d->lit_face != COH_DIFFUSION_BACK)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse: lit face %d", (int)d->lit_face);
  const size_t nf = (size_t)d->grid.nx * d->grid.ny;
  double valid = 0.0;
  for (int m = 0; m < d->count; m++)
    for (size_t q = 0; q < nf; q++) {
      const size_t at = (size_t)m * nf + q;
      const float L = d->light[at], R = d->radiance[at], w = d->mask ? d->mask[at] : 1.0f;
      const char *bad = !(isfinite(L) && L >= 0.0f) ? "light"
                        : !isfinite(R)              ? "radiance"
                        : !(w >= 0.0f && w <= 1.0f) ? "mask"
                                                    : NULL;
      if (bad)
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "inverse: measurement %d: %s at pixel (%zu, %zu) is %g (light must be "
                        "finite and >= 0, radiance finite, mask in [0, 1])",
                        m, bad, q % (size_t)d->grid.nx, q / (size_t)d->grid.nx,
                        (double)(!strcmp(bad, "light")      ? L
                                 : !strcmp(bad, "radiance") ? R
                                                            : w));
      valid += w;
    }
  if (valid <= 0.0)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "inverse: no valid pixel in %d measurement%s (the masks are all zero)",
                    d->count, d->count == 1 ? "" : "s");
  return COH_SUCCESS;
}

static coh_status make_set(coh_inverse_problem *p, int count, coh_buffer ***out) {
  coh_status st = COH_SUCCESS;
  *out = coh_calloc((size_t)count, sizeof **out, "the field buffers");
  if (!*out) return COH_ERROR_OUT_OF_MEMORY;
  double *zero = coh_calloc(p->n, sizeof *zero, "zeros");
  if (!zero) return COH_ERROR_OUT_OF_MEMORY;
  for (int m = 0; m < count && st == COH_SUCCESS; m++) {
    st = coh_buffer_create(p->ctx, p->n * sizeof(double), &(*out)[m]);
    if (st == COH_SUCCESS) st = coh_buffer_write(p->ctx, (*out)[m], 0, p->n * sizeof(double), zero);
    if (st == COH_SUCCESS) p->stats.field_bytes += p->n * sizeof(double);
  }
  free(zero);
  return st;
}

static coh_status zero_volume(coh_inverse_problem *p, size_t elem, coh_buffer **out) {
  void *zero = coh_calloc(p->n, elem, "zeros");
  if (!zero) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_buffer_create(p->ctx, p->n * elem, out);
  if (st == COH_SUCCESS) st = coh_buffer_write(p->ctx, *out, 0, p->n * elem, zero);
  free(zero);
  return st;
}

coh_status coh_inverse_problem_create(coh_ctx *ctx, const coh_inverse_data *d,
                                      const coh_inverse_options *options,
                                      coh_inverse_problem **out) {
  if (!ctx || !d || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse: NULL argument");
  *out = NULL;
  coh_status st = check_data(d);
  if (st != COH_SUCCESS) return st;
  const coh_inverse_options o = options ? *options : coh_inverse_defaults();
  if (!(o.lambda >= 0.0 && isfinite(o.lambda)) || !(o.tol > 0.0 && o.tol < 1.0) ||
      !(o.ft > 0.0 && isfinite(o.ft)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "inverse: lambda = %g (need >= 0), tol = %g (need 0 < tol < 1), ft = %g "
                    "(need > 0)",
                    o.lambda, o.tol, o.ft);
  coh_diffusion_light_coefficients k; /* the radiance of eq. 8.9, as the forward outputs */
  if ((st = coh_diffusion_light_scales(d->C, &k)) != COH_SUCCESS) return st;
  coh_inverse_problem *p = coh_calloc(1, sizeof *p, "an inverse problem");
  if (!p) return COH_ERROR_OUT_OF_MEMORY;
  p->ctx = ctx;
  p->grid = d->grid;
  p->n = coh_grid_nodes(&d->grid);
  p->nf = (size_t)d->grid.nx * d->grid.ny;
  p->C = d->C;
  p->lit = d->lit_face;
  p->M = d->count;
  p->opt = o;
  const size_t n = p->n, nf = p->nf, mf = (size_t)p->M * nf;
  p->rad_phi = o.ft * k.rad_phi;
  p->rad_light = o.ft * k.rad_light;
  p->measured = coh_malloc(mf * sizeof(float), "the measurements");
  p->weight = coh_malloc(mf * sizeof(float), "the masks");
  p->front_light = coh_calloc(mf, sizeof(float), "the front-face light");
  p->lit_rhs = coh_calloc(mf, sizeof(float), "the right-hand sides");
  p->kappa = coh_malloc(n * sizeof(float), "kappa");
  p->mu = coh_malloc(n * sizeof(float), "mu");
  p->adj_face = coh_calloc(nf, sizeof(float), "the adjoint right-hand side");
  p->face = coh_malloc(nf * sizeof(double), "a face of phi");
  p->grad_k = coh_malloc(n * sizeof(double), "the kappa gradient");
  p->grad_m = coh_malloc(n * sizeof(double), "the mu gradient");
  p->x_best = coh_malloc(2 * n * sizeof(double), "the best parameters");
  float *b = coh_calloc(n, sizeof *b, "a right-hand side");
  if (!p->measured || !p->weight || !p->front_light || !p->lit_rhs || !p->kappa || !p->mu ||
      !p->adj_face || !p->face || !p->grad_k || !p->grad_m || !p->x_best || !b) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  memcpy(p->measured, d->radiance, mf * sizeof(float));
  for (size_t q = 0; q < mf; q++)
    p->weight[q] = d->mask ? d->mask[q] : 1.0f;
  p->S = 0.0;
  for (size_t q = 0; q < mf; q++)
    p->S += (double)p->weight[q] * p->measured[q] * p->measured[q];
  if (!(p->S > 0.0)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "inverse: the measured radiance is zero on every valid pixel: nothing to fit");
    goto cleanup;
  }
  const size_t lit_at = p->lit == COH_DIFFUSION_BACK ? (size_t)(d->grid.nz - 1) * nf : 0;
  for (int m = 0; m < p->M; m++) {
    memset(b, 0, n * sizeof *b);
    COH_TRY(st, coh_diffusion_rhs_light(ctx, &d->grid, d->C, p->lit, d->light + (size_t)m * nf, b));
    memcpy(p->lit_rhs + (size_t)m * nf, b + lit_at, nf * sizeof *b);
    if (p->lit == COH_DIFFUSION_FRONT)
      memcpy(p->front_light + (size_t)m * nf, d->light + (size_t)m * nf, nf * sizeof(float));
  }
  /* A homogeneous placeholder material for the plan (every evaluation replaces it). */
  for (size_t q = 0; q < n; q++) {
    p->kappa[q] = 1.0f / 3.0f;
    p->mu[q] = 0.01f;
  }
  /* With stored fields the M forward (and M adjoint) solves of an evaluation are independent:
   * the plan batches up to 8 of them into the same launches. */
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  po.batch = o.store_fields ? (p->M < 8 ? p->M : 8) : 1;
  COH_TRY(st,
          coh_diffusion_plan_create_with(ctx, &d->grid, d->C, 1, p->kappa, p->mu, &po, &p->plan));
  const int sets = o.store_fields ? p->M : 1;
  COH_TRY(st, make_set(p, sets, &p->best));
  COH_TRY(st, make_set(p, sets, &p->trial));
  COH_TRY(st, make_set(p, sets, &p->adj));
  if (!o.store_fields) {
    COH_TRY(st, zero_volume(p, sizeof(float), &p->rhs));
    COH_TRY(st, zero_volume(p, sizeof(float), &p->adj_rhs));
  } else {
    p->rhs_m = coh_calloc((size_t)p->M, sizeof *p->rhs_m, "the right-hand sides");
    p->adj_rhs_m = coh_calloc((size_t)p->M, sizeof *p->adj_rhs_m, "the adjoint right-hand sides");
    if (!p->rhs_m || !p->adj_rhs_m) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (int m = 0; m < p->M; m++) {
      COH_TRY(st, zero_volume(p, sizeof(float), &p->rhs_m[m]));
      COH_TRY(st, zero_volume(p, sizeof(float), &p->adj_rhs_m[m]));
      COH_TRY(st, coh_buffer_write(ctx, p->rhs_m[m], lit_at * sizeof(float), nf * sizeof(float),
                                   p->lit_rhs + (size_t)m * nf));
    }
  }
  COH_TRY(st, zero_volume(p, sizeof(float), &p->kappa_buf));
  COH_TRY(st, zero_volume(p, sizeof(double), &p->gk));
  COH_TRY(st, zero_volume(p, sizeof(double), &p->gm));
  p->f_best = INFINITY;
  *out = p;
  p = NULL;
cleanup:
  free(b);
  if (st != COH_SUCCESS)
    coh_fail_context(st, "inverse problem %dx%dx%d, %d measurements", d->grid.nx, d->grid.ny,
                     d->grid.nz, d->count);
  coh_inverse_problem_destroy(&p);
  return st;
}

/* One solve on the plan; a solve that stalls far from tol is an error (the objective would be
 * noise). */
static coh_status solve(coh_inverse_problem *p, coh_buffer *b, coh_buffer *x, int warm,
                        const char *what, int m) {
  coh_diffusion_solve_options so = coh_diffusion_solve_defaults();
  so.tol = p->opt.tol;
  so.phi_double = 1;
  so.warm_start = warm;
  coh_diffusion_report rep;
  coh_status st = coh_diffusion_plan_solve_buffers(p->plan, 0, b, x, &so, &rep);
  if (st != COH_SUCCESS) return st;
  p->stats.cycles += rep.cycles;
  if (!rep.converged && rep.residual > 1e3 * p->opt.tol)
    return coh_fail(COH_ERROR_INTERNAL,
                    "inverse: the %s solve of measurement %d stalled at residual %g (tol %g)", what,
                    m, rep.residual, p->opt.tol);
  return COH_SUCCESS;
}

/* The M solves of right-hand sides rhs[m] into x[m] as batches (store mode); stalls as in
 * solve(). */
static coh_status solve_all(coh_inverse_problem *p, coh_buffer **rhs, coh_buffer **x, int warm,
                            const char *what) {
  coh_diffusion_solve_options so = coh_diffusion_solve_defaults();
  so.tol = p->opt.tol;
  so.phi_double = 1;
  so.warm_start = warm;
  coh_diffusion_report *rep = coh_calloc((size_t)p->M, sizeof *rep, "the solve reports");
  if (!rep) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_diffusion_plan_solve_buffer_list(p->plan, 0, p->M, rhs, x, &so, rep);
  for (int m = 0; m < p->M && st == COH_SUCCESS; m++) {
    p->stats.cycles += rep[m].cycles;
    if (!rep[m].converged && rep[m].residual > 1e3 * p->opt.tol)
      st = coh_fail(COH_ERROR_INTERNAL,
                    "inverse: the %s solve of measurement %d stalled at residual %g (tol %g)", what,
                    m, rep[m].residual, p->opt.tol);
  }
  free(rep);
  return st;
}

/* Forward solve of measurement m into field, cold (the recompute mode: one field for all). */
static coh_status solve_forward(coh_inverse_problem *p, int m, coh_buffer *field) {
  coh_status st = COH_SUCCESS;
  const size_t nf = p->nf;
  const size_t lit_at = p->lit == COH_DIFFUSION_BACK ? (size_t)(p->grid.nz - 1) * nf : 0;
  const double t0 = coh_now_seconds();
  COH_TRY(st, coh_buffer_write(p->ctx, p->rhs, lit_at * sizeof(float), nf * sizeof(float),
                               p->lit_rhs + (size_t)m * nf));
  COH_TRY(st, solve(p, p->rhs, field, 0, "forward", m));
  p->stats.forward_solves++;
  p->stats.forward_seconds += coh_now_seconds() - t0;
cleanup:
  return st;
}

/* Measurement m's misfit sum w (L^R - L)^2 from its field; with adjoint set, also the adjoint
 * right-hand side's front layer df/dphi into p->adj_face. */
static coh_status face_misfit(coh_inverse_problem *p, int m, coh_buffer *field, double *misfit,
                              int adjoint) {
  const size_t nf = p->nf;
  coh_status st = coh_buffer_read(p->ctx, field, 0, nf * sizeof(double), p->face);
  if (st != COH_SUCCESS) return st;
  const float *L = p->measured + (size_t)m * nf, *w = p->weight + (size_t)m * nf,
              *Li = p->front_light + (size_t)m * nf;
  double sum = 0.0;
  for (size_t q = 0; q < nf; q++) {
    const double r = p->rad_phi * p->face[q] - p->rad_light * Li[q] - L[q];
    sum += w[q] * r * r;
    if (adjoint) p->adj_face[q] = (float)(2.0 / p->S * w[q] * r * p->rad_phi);
  }
  *misfit = sum;
  return COH_SUCCESS;
}

static int material_ok(const coh_inverse_problem *p) {
  for (size_t q = 0; q < p->n; q++)
    if (!(isfinite(p->kappa[q]) && p->kappa[q] > 0.0f && isfinite(p->mu[q]) && p->mu[q] >= 0.0f))
      return 0;
  return 1;
}

/* Every forward solve at the current material; the fields go to the trial set (store) and
 * replace the best set when f is the lowest so far. *in_best says where they are now. */
static coh_status forward_all(coh_inverse_problem *p, const double *x, double reg, double *f,
                              int *in_best) {
  coh_status st = COH_SUCCESS;
  const int store = p->opt.store_fields;
  double misfit = 0.0;
  if (store) { /* all M at once, warm from the best set */
    const double t0 = coh_now_seconds();
    for (int m = 0; m < p->M && p->have_best && st == COH_SUCCESS; m++)
      st = coh_buffer_copy(p->ctx, p->best[m], 0, p->trial[m], 0, p->n * sizeof(double));
    if (st == COH_SUCCESS) st = solve_all(p, p->rhs_m, p->trial, p->have_best, "forward");
    p->stats.forward_solves += p->M;
    p->stats.forward_seconds += coh_now_seconds() - t0;
  }
  for (int m = 0; m < p->M && st == COH_SUCCESS; m++) {
    double e = 0.0;
    coh_buffer *field = store ? p->trial[m] : p->trial[0];
    if (!store) st = solve_forward(p, m, field);
    if (st == COH_SUCCESS) st = face_misfit(p, m, field, &e, 0);
    misfit += e;
  }
  if (st != COH_SUCCESS) return st;
  p->last_misfit = misfit / p->S;
  *f = p->last_misfit + reg;
  *in_best = 0;
  if (store && *f < p->f_best) {
    coh_buffer **t = p->best;
    p->best = p->trial;
    p->trial = t;
    memcpy(p->x_best, x, 2 * p->n * sizeof *x);
    p->f_best = *f;
    p->misfit_best = p->last_misfit;
    p->have_best = 1;
    *in_best = 1;
  }
  return COH_SUCCESS;
}

/* The adjoint pass over the fields of x (store: the set they are in; recompute: solved again per
 * measurement) into grad (2n, chain rule to x). */
static coh_status gradient(coh_inverse_problem *p, const double *x, int in_best, double *grad) {
  coh_status st = COH_SUCCESS;
  const size_t n = p->n, nf = p->nf;
  const int store = p->opt.store_fields;
  memset(p->grad_k, 0, n * sizeof *p->grad_k);
  COH_TRY(st, coh_buffer_write(p->ctx, p->gk, 0, n * sizeof(double), p->grad_k));
  COH_TRY(st, coh_buffer_write(p->ctx, p->gm, 0, n * sizeof(double), p->grad_k));
  COH_TRY(st, coh_buffer_write(p->ctx, p->kappa_buf, 0, n * sizeof(float), p->kappa));
  if (store) {
    /* the M adjoint right-hand sides, then their solves as batches (warm from each
     * measurement's last adjoint field, zero at first), then the gradient sums */
    coh_buffer **fields = in_best ? p->best : p->trial;
    for (int m = 0; m < p->M; m++) {
      double e;
      COH_TRY(st, face_misfit(p, m, fields[m], &e, 1));
      COH_TRY(st, coh_buffer_write(p->ctx, p->adj_rhs_m[m], 0, nf * sizeof(float), p->adj_face));
    }
    const double t0 = coh_now_seconds();
    COH_TRY(st, solve_all(p, p->adj_rhs_m, p->adj, 1, "adjoint"));
    p->stats.adjoint_solves += p->M;
    p->stats.adjoint_seconds += coh_now_seconds() - t0;
    for (int m = 0; m < p->M; m++)
      COH_TRY(st, coh_inverse_gradient_enqueue(p->ctx, &p->grid, p->kappa_buf, fields[m], p->adj[m],
                                               p->gk, p->gm));
  }
  for (int m = 0; m < p->M && !store; m++) {
    coh_buffer *field = p->trial[0], *psi = p->adj[0];
    double e;
    COH_TRY(st, solve_forward(p, m, field));
    COH_TRY(st, face_misfit(p, m, field, &e, 1));
    const double t0 = coh_now_seconds();
    COH_TRY(st, coh_buffer_write(p->ctx, p->adj_rhs, 0, nf * sizeof(float), p->adj_face));
    COH_TRY(st, solve(p, p->adj_rhs, psi, 0, "adjoint", m));
    p->stats.adjoint_solves++;
    p->stats.adjoint_seconds += coh_now_seconds() - t0;
    COH_TRY(st,
            coh_inverse_gradient_enqueue(p->ctx, &p->grid, p->kappa_buf, field, psi, p->gk, p->gm));
  }
  COH_TRY(st, coh_buffer_read(p->ctx, p->gk, 0, n * sizeof(double), p->grad_k));
  COH_TRY(st, coh_buffer_read(p->ctx, p->gm, 0, n * sizeof(double), p->grad_m));
  coh_inverse_regulariser(&p->grid, p->kappa, p->opt.lambda, p->grad_k);
  for (size_t q = 0; q < n; q++) {
    const double sa = exp(x[q]), ss = exp(x[n + q]), k = 1.0 / (3.0 * (sa + ss));
    grad[q] = p->grad_k[q] * (-3.0 * k * k * sa) + p->grad_m[q] * sa;
    grad[n + q] = p->grad_k[q] * (-3.0 * k * k * ss);
  }
cleanup:
  return st;
}

coh_status coh_inverse_objective(void *user, const double *x, double *f, double *grad) {
  coh_inverse_problem *p = user;
  if (!p || !x || !f) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse objective: NULL");
  coh_status st = COH_SUCCESS;
  const double t0 = coh_now_seconds();
  p->stats.evaluations++;
  coh_inverse_material(p->n, x, p->kappa, p->mu);
  if (!material_ok(p)) { /* exp overflowed: a step too far */
    if (grad)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "inverse objective: the gradient was asked where the material is not finite");
    *f = INFINITY;
    return COH_SUCCESS;
  }
  const double reg = coh_inverse_regulariser(&p->grid, p->kappa, p->opt.lambda, NULL);
  const int cached =
      grad && p->opt.store_fields && p->have_best && !memcmp(x, p->x_best, 2 * p->n * sizeof *x);
  int in_best = cached;
  if (cached) {
    *f = p->f_best;
    p->last_misfit = p->misfit_best;
    p->stats.reused_fields++;
  }
  /* cached implies grad: the plan needs this material for the adjoint solves either way */
  const double ts = coh_now_seconds();
  COH_TRY(st, coh_diffusion_plan_set_material(p->plan, p->kappa, p->mu));
  p->stats.forward_seconds += coh_now_seconds() - ts;
  if (!cached) COH_TRY(st, forward_all(p, x, reg, f, &in_best));
  if (grad) {
    COH_TRY(st, gradient(p, x, in_best, grad));
    p->stats.gradients++;
    p->stats.gradient_seconds += coh_now_seconds() - t0;
  }
cleanup:
  return st;
}

coh_status coh_inverse_objective_homogeneous(void *user, const double *x2, double *f,
                                             double *grad2) {
  coh_inverse_problem *p = user;
  if (!p || !x2 || !f) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse objective: NULL");
  const size_t n = p->n;
  double *x = coh_malloc(2 * n * sizeof *x, "homogeneous parameters");
  double *g = grad2 ? coh_malloc(2 * n * sizeof *g, "a gradient") : NULL;
  coh_status st = COH_ERROR_OUT_OF_MEMORY;
  if (x && (g || !grad2)) {
    for (size_t q = 0; q < n; q++) {
      x[q] = x2[0];
      x[n + q] = x2[1];
    }
    st = coh_inverse_objective(p, x, f, g);
    if (st == COH_SUCCESS && grad2) {
      grad2[0] = grad2[1] = 0.0;
      for (size_t q = 0; q < n; q++) {
        grad2[0] += g[q];
        grad2[1] += g[n + q];
      }
    }
  }
  free(x);
  free(g);
  return st;
}
