/* The multigrid plan: validation, kernel build, the level hierarchy (which axes to coarsen), the
 * black-box interpolation weights, the Galerkin coarse operators and the coarsest level's dense
 * inverse. Solving is in solve.c. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "diffusion/multigrid_internal.h"

coh_status coh_mg_plan_buffer(coh_diffusion_plan *plan, size_t bytes, coh_buffer **out) {
  coh_status st = coh_buffer_create(plan->ctx, bytes, out);
  if (st == COH_SUCCESS) plan->device_bytes += bytes;
  return st;
}

static size_t level_nodes(const coh_mg_dims *l) {
  return (size_t)l->n[0] * (size_t)l->n[1] * (size_t)l->n[2];
}

/* Halve every axis that still has 3 or more nodes and whose mean spacing is within 1.5x of the
 * finest such axis: isotropic grids coarsen fully, a thin or finely spaced axis (hz = 0.1 hx)
 * is coarsened alone until it catches up (semi-coarsening), and an axis down to 2 nodes stays. */
static void build_levels(coh_diffusion_plan *plan) {
  coh_mg_dims *lv = plan->level;
  lv[0].n[0] = plan->grid.nx;
  lv[0].n[1] = plan->grid.ny;
  lv[0].n[2] = plan->grid.nz;
  lv[0].coarsen[0] = lv[0].coarsen[1] = lv[0].coarsen[2] = 0;
  plan->spacing[0][0] = plan->grid.hx;
  plan->spacing[0][1] = plan->grid.hy;
  plan->spacing[0][2] = plan->grid.hz;
  plan->levels = 1;
  while (plan->levels < COH_MG_MAX_LEVELS &&
         level_nodes(&lv[plan->levels - 1]) > COH_MG_COARSEST_NODES) {
    const int l = plan->levels;
    const coh_mg_dims *prev = &lv[l - 1];
    double hmin = INFINITY;
    for (int a = 0; a < 3; a++)
      if (prev->n[a] >= 3 && plan->spacing[l - 1][a] < hmin) hmin = plan->spacing[l - 1][a];
    if (!isfinite(hmin)) break; /* every axis is down to 2 nodes */
    for (int a = 0; a < 3; a++) {
      const double h = plan->spacing[l - 1][a];
      const int c = prev->n[a] >= 3 && h <= 1.5 * hmin * (1.0 + 1e-9);
      lv[l].coarsen[a] = c;
      lv[l].n[a] = c ? coh_mg_coarse_count(prev->n[a]) : prev->n[a];
      plan->spacing[l][a] = c ? h * (prev->n[a] - 1) / (lv[l].n[a] - 1) : h;
    }
    plan->levels++;
  }
}

/* Compiles every kernel the plan uses by running each op once on a 3x3x3 grid (work-group
 * shapes are fixed, so these are the binaries the solves reuse). */
static coh_status build_kernels(coh_diffusion_plan *plan) {
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = plan->ctx;
  const coh_diffusion_precision wide = plan->wide;
  const coh_mg_dims three = {{3, 3, 3}, {0, 0, 0}}, two = {{2, 2, 2}, {1, 1, 1}},
                    flat = {{3, 3, 2}, {0, 0, 1}};
  const size_t len = coh_mg_padded(&three), planes = len * COH_MG_STENCIL_PLANES;
  const size_t wplanes = coh_mg_weight_bytes(coh_mg_padded(&three)) / sizeof(float);
  coh_buffer *f[4] = {NULL, NULL, NULL, NULL}, *d = NULL, *s[2] = {NULL, NULL}, *part = NULL,
             *w = NULL;
  float *zero = coh_calloc(wplanes > planes ? wplanes : planes, sizeof *zero, "zeros");
  double dot = 0.0;
  if (!zero) return COH_ERROR_OUT_OF_MEMORY;
  for (int i = 0; i < 4; i++) {
    COH_TRY(st, coh_buffer_create(ctx, len * sizeof(float), &f[i]));
    COH_TRY(st, coh_buffer_write(ctx, f[i], 0, len * sizeof(float), zero));
  }
  for (int i = 0; i < 2; i++) {
    COH_TRY(st, coh_buffer_create(ctx, planes * sizeof(float), &s[i]));
    COH_TRY(st, coh_buffer_write(ctx, s[i], 0, planes * sizeof(float), zero));
  }
  COH_TRY(st, coh_buffer_create(ctx, wplanes * sizeof(float), &w));
  COH_TRY(st, coh_buffer_write(ctx, w, 0, wplanes * sizeof(float), zero));
  COH_TRY(st, coh_buffer_create(ctx, len * sizeof(double), &d));
  COH_TRY(st, coh_buffer_write(ctx, d, 0, len * sizeof(float), zero));
  COH_TRY(st, coh_buffer_write(ctx, d, len * sizeof(float), len * sizeof(float), zero));
  COH_TRY(st, coh_buffer_create(ctx, COH_MG_DOT_ITEMS * sizeof(double), &part));
  const coh_diffusion_params p = {
      .nx = 3, .ny = 3, .nz = 3, .hx = 1, .hy = 1, .hz = 1, .inv_2c = 1};
  COH_TRY(st, coh_mg_excess(ctx, wide, &p, s[1]));
  COH_TRY(st, coh_mg_links(ctx, &p, s[1], s[0]));
  COH_TRY(st, coh_mg_smooth7(ctx, &p, s[1], f[0], f[1], 0, 1));
  COH_TRY(st, coh_mg_residual7f(ctx, &p, s[1], f[0], f[1], f[2], 0, 1));
  COH_TRY(st, coh_mg_residual7w(ctx, wide, &p, s[1], f[0], d, f[2], 1));
  /* Set-up ops: `two` takes the x-vectorised kernels, `flat` (not coarsened on x) the generic
   * ones. */
  COH_TRY(st, coh_mg_interp(ctx, &three, &two, s[0], w, 1));
  COH_TRY(st, coh_mg_interp(ctx, &three, &flat, s[0], w, 1));
  COH_TRY(st, coh_mg_interp(ctx, &three, &two, s[1], w, 0));
  COH_TRY(st, coh_mg_interp(ctx, &three, &flat, s[1], w, 0));
  COH_TRY(st, coh_mg_restrict(ctx, &three, &two, w, f[0], f[1], 1));
  COH_TRY(st, coh_mg_prolong(ctx, &three, &two, w, f[1], f[0], 0, 1));
  COH_TRY(st, coh_mg_smooth27rb(ctx, &three, s[1], f[0], f[1], f[2], 0, 1));
  COH_TRY(st, coh_mg_residual27(ctx, &three, s[1], f[0], f[1], f[2], 0, 1));
  COH_TRY(st, coh_mg_rap7(ctx, &three, &two, s[0], w, f[3], s[1]));
  COH_TRY(st, coh_mg_rap7(ctx, &three, &flat, s[0], w, f[3], s[1]));
  COH_TRY(st, coh_mg_rap27(ctx, &three, &two, s[0], w, f[3], s[1]));
  COH_TRY(st, coh_mg_rap27(ctx, &three, &flat, s[0], w, f[3], s[1]));
  COH_TRY(st, coh_mg_residual27(ctx, &three, s[1], f[0], f[1], f[2], 1, 1));
  COH_TRY(st, coh_mg_fill(ctx, len, f[0]));
  COH_TRY(st, coh_mg_xpby(ctx, len, f[0], f[3], f[1], 1)); /* f[3] is zero: beta, alpha 0 */
  COH_TRY(st, coh_mg_axpy_w(ctx, wide, len, f[3], f[0], d, 1));
  COH_TRY(st, coh_mg_coarsest(ctx, wide, &two, d, f[0], f[1], 1));
  COH_TRY(st, coh_mg_dot(ctx, wide, len, f[0], f[1], part, &dot, 1));
  COH_TRY(st, coh_mg_pack(ctx, wide, &two, f[2], 0, f[3], 0, 0, 0, 1.0f));
  COH_TRY(st, coh_mg_pack(ctx, wide, &two, f[2], 0, d, 0, 1, 0, 1.0f));
  COH_TRY(st, coh_mg_unpack(ctx, wide, &two, d, 0, f[2], 0, 1.0f));
  COH_TRY(st, coh_ctx_finish(ctx));
cleanup:
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&f[i]);
  coh_buffer_destroy(&s[0]);
  coh_buffer_destroy(&s[1]);
  coh_buffer_destroy(&d);
  coh_buffer_destroy(&part);
  coh_buffer_destroy(&w);
  free(zero);
  return st;
}

static coh_status check_material(const coh_grid *grid, int channels, const float *kappa,
                                 const float *mu) {
  const size_t n = coh_grid_nodes(grid);
  for (int c = 0; c < channels; c++)
    for (size_t p = 0; p < n; p++) {
      const float k = kappa[c * n + p], m = mu[c * n + p];
      const int ok_k = isfinite(k) && k > 0.0f, ok_m = isfinite(m) && m >= 0.0f;
      if (ok_k && ok_m) continue;
      const int i = (int)(p % (size_t)grid->nx), j = (int)(p / (size_t)grid->nx % (size_t)grid->ny),
                kk = (int)(p / ((size_t)grid->nx * (size_t)grid->ny));
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "diffusion plan: %s of channel %d at node (%d,%d,%d) is %g: must be finite "
                      "and %s",
                      ok_k ? "mu" : "kappa", c, i, j, kk, (double)(ok_k ? m : k),
                      ok_k ? ">= 0" : "> 0");
    }
  return COH_SUCCESS;
}

/* A zeroed float buffer of `count` values (pads must be zero). */
static coh_status zeroed(coh_diffusion_plan *plan, size_t count, coh_buffer **out) {
  coh_status st = coh_mg_plan_buffer(plan, count * sizeof(float), out);
  if (st == COH_SUCCESS) st = coh_mg_fill(plan->ctx, count, *out);
  return st;
}

/* Channel c's stencil buffers, zeroed (their pads stay zero for every material). */
static coh_status allocate_channel(coh_diffusion_plan *plan, int c) {
  coh_status st = COH_SUCCESS;
  coh_mg_channel *ch = &plan->channel[c];
  COH_TRY(st, zeroed(plan, 2 * coh_mg_padded(&plan->level[0]), &ch->stencil[0]));
  for (int l = 1; l < plan->levels; l++) {
    COH_TRY(st, zeroed(plan, coh_mg_stencil27_bytes(coh_mg_padded(&plan->level[l])) / sizeof(float),
                       &ch->stencil[l]));
    COH_TRY(st, zeroed(plan, coh_mg_weight_bytes(coh_mg_padded(&plan->level[l])) / sizeof(float),
                       &ch->weights[l]));
  }
cleanup:
  return st;
}

/* Level l's padded volume of ones (zero pads), for P 1. */
static coh_status upload_ones(coh_diffusion_plan *plan, int l, coh_buffer *out) {
  const coh_mg_dims *lv = &plan->level[l];
  const size_t pad = (size_t)coh_mg_pad(lv), n = coh_mg_nodes(lv), len = coh_mg_padded(lv);
  float *ones = coh_calloc(len, sizeof *ones, "a volume of ones");
  if (!ones) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t q = pad; q < pad + n; q++)
    ones[q] = 1.0f;
  coh_status st = coh_buffer_write(plan->ctx, out, 0, len * sizeof *ones, ones);
  free(ones);
  return st;
}

/* The finest level's 4 link planes from channel c's K (zeroed first: mg_links writes only the
 * volume), a temporary of the caller's. */
static coh_status make_links(const coh_diffusion_plan *plan, int c, coh_buffer **L) {
  const size_t count = 4 * coh_mg_padded(&plan->level[0]);
  coh_status st = coh_buffer_create(plan->ctx, count * sizeof(float), L);
  if (st == COH_SUCCESS) st = coh_mg_fill(plan->ctx, count, *L);
  if (st == COH_SUCCESS)
    st = coh_mg_links(plan->ctx, &plan->params, plan->channel[c].stencil[0], *L);
  return st;
}

/* Channel c's hierarchy: the finest stencil K (kappa and mu written into its planes, mu turned
 * into the excess), its link planes as a temporary for the level after it, then level by level
 * the black-box interpolation weights, U = A (P 1) on the finer level (the row sums of P^T A P:
 * the stored weights are rounded, so P 1 is not exactly 1) and the Galerkin product, the coarsest
 * inverse. Re-run on every material update. Scratch: x_l (ones), e (P 1) and r (U), zeroed again
 * at the end (the solves need their pads zero). */
static coh_status setup_channel(coh_diffusion_plan *plan, int c, const float *kappa,
                                const float *mu) {
  coh_status st = COH_SUCCESS;
  coh_mg_channel *ch = &plan->channel[c];
  coh_buffer *links = NULL;
  const coh_mg_dims *l0 = &plan->level[0];
  const size_t n = coh_grid_nodes(&plan->grid), pad = (size_t)coh_mg_pad(l0),
               plane = coh_mg_padded(l0);
  COH_TRY(st, coh_buffer_write(plan->ctx, ch->stencil[0], pad * sizeof(float), n * sizeof(float),
                               kappa));
  COH_TRY(st, coh_buffer_write(plan->ctx, ch->stencil[0], (plane + pad) * sizeof(float),
                               n * sizeof(float), mu));
  COH_TRY(st, coh_mg_excess(plan->ctx, plan->wide, &plan->params, ch->stencil[0]));
  COH_TRY(st, make_links(plan, c, &links));
  for (int l = 1; l < plan->levels; l++) {
    const coh_mg_dims *fine = &plan->level[l - 1], *coarse = &plan->level[l];
    COH_TRY(st, coh_mg_interp(plan->ctx, fine, coarse, l == 1 ? links : ch->stencil[l - 1],
                              ch->weights[l], l == 1));
    COH_TRY(st, upload_ones(plan, l, plan->x[l]));
    COH_TRY(st, coh_mg_prolong(plan->ctx, fine, coarse, ch->weights[l], plan->x[l], plan->e, 0, 1));
    if (l == 1) {
      COH_TRY(st, coh_mg_residual7f(plan->ctx, &plan->params, ch->stencil[0], plan->e, plan->e,
                                    plan->r, 1, 1));
      COH_TRY(st,
              coh_mg_rap7(plan->ctx, fine, coarse, links, ch->weights[1], plan->r, ch->stencil[1]));
    } else {
      COH_TRY(st, coh_mg_residual27(plan->ctx, fine, ch->stencil[l - 1], plan->e, plan->e, plan->r,
                                    1, 1));
      COH_TRY(st, coh_mg_rap27(plan->ctx, fine, coarse, ch->stencil[l - 1], ch->weights[l], plan->r,
                               ch->stencil[l]));
    }
    COH_TRY(st, coh_mg_fill(plan->ctx, coh_mg_padded(coarse), plan->x[l]));
  }
  COH_TRY(st, coh_mg_fill(plan->ctx, coh_mg_padded(l0), plan->e));
  COH_TRY(st, coh_mg_fill(plan->ctx, coh_mg_padded(l0), plan->r));
  COH_TRY(st, coh_mg_coarsest_inverse(plan, c, links));
cleanup:
  coh_buffer_destroy(&links);
  return st;
}

/* The work buffers, each for plan->batch right-hand sides. */
static coh_status allocate_work(coh_diffusion_plan *plan) {
  coh_status st = COH_SUCCESS;
  const size_t B = (size_t)plan->batch, n0 = coh_mg_padded(&plan->level[0]) * B;
  /* phi's pads must be zero: the buffer form of the solve writes only its volume (a double is
   * two zero floats). */
  COH_TRY(st, zeroed(plan, 2 * n0, &plan->phi));
  COH_TRY(st, zeroed(plan, n0, &plan->b));
  COH_TRY(st, zeroed(plan, n0, &plan->r));
  COH_TRY(st, zeroed(plan, n0, &plan->e));
  for (int l = 1; l < plan->levels; l++) {
    COH_TRY(st, zeroed(plan, coh_mg_padded(&plan->level[l]) * B, &plan->x[l]));
    COH_TRY(st, zeroed(plan, coh_mg_padded(&plan->level[l]) * B, &plan->rhs[l]));
  }
  COH_TRY(st, coh_mg_plan_buffer(plan, COH_MG_DOT_ITEMS * B * sizeof(double), &plan->partials));
  COH_TRY(st, coh_mg_plan_buffer(plan, B * sizeof(double), &plan->alpha));
  COH_TRY(st, coh_mg_plan_buffer(plan, B * sizeof(float), &plan->beta));
cleanup:
  return st;
}

coh_diffusion_plan_options coh_diffusion_plan_defaults(void) {
  coh_diffusion_plan_options o;
  memset(&o, 0, sizeof o);
  o.precision = COH_DIFFUSION_PRECISION_AUTO;
  o.batch = 1;
  return o;
}

coh_status coh_diffusion_plan_create(coh_ctx *ctx, const coh_grid *grid, double C, int channels,
                                     const float *kappa, const float *mu,
                                     coh_diffusion_plan **out) {
  return coh_diffusion_plan_create_with(ctx, grid, C, channels, kappa, mu, NULL, out);
}

/* The precision a plan on ctx runs in, from the option. */
static coh_status resolve_precision(coh_ctx *ctx, coh_diffusion_precision asked,
                                    coh_diffusion_precision *out) {
  const coh_device_info *dev = coh_ctx_device(ctx);
  switch (asked) {
  case COH_DIFFUSION_PRECISION_AUTO:
    *out = dev->fp64 ? COH_DIFFUSION_DOUBLE : COH_DIFFUSION_FLOAT_FLOAT;
    return COH_SUCCESS;
  case COH_DIFFUSION_DOUBLE:
    if (!dev->fp64)
      return coh_fail(COH_ERROR_UNSUPPORTED,
                      "diffusion plan: device %s (%s) has no double precision (cl_khr_fp64); "
                      "use precision float-float (the default picks it on such devices)",
                      dev->id, dev->name);
    *out = asked;
    return COH_SUCCESS;
  case COH_DIFFUSION_FLOAT_FLOAT: *out = asked; return COH_SUCCESS;
  }
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan: unknown precision %d", (int)asked);
}

coh_status coh_diffusion_plan_create_with(coh_ctx *ctx, const coh_grid *grid, double C,
                                          int channels, const float *kappa, const float *mu,
                                          const coh_diffusion_plan_options *options,
                                          coh_diffusion_plan **out) {
  coh_status st = COH_SUCCESS;
  const coh_diffusion_plan_options opt = options ? *options : coh_diffusion_plan_defaults();
  coh_diffusion_precision wide = COH_DIFFUSION_DOUBLE;
  coh_diffusion_plan *plan = NULL;
  if (out) *out = NULL;
  if (!ctx || !out || !kappa || !mu)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan: %s is NULL",
                    !ctx     ? "ctx"
                    : !out   ? "plan"
                    : !kappa ? "kappa"
                             : "mu");
  if (channels != 1 && channels != 3)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion plan: channels = %d: must be 1 or 3 (RGB)", channels);
  coh_diffusion_params params;
  memset(&params, 0, sizeof params);
  COH_TRY(st, coh_diffusion_params_make(grid, C, &params));
  COH_TRY(st, resolve_precision(ctx, opt.precision, &wide));
  if (opt.batch < 1 || opt.batch > COH_MG_MAX_BATCH)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan: batch = %d: must be 1..%d",
                    opt.batch, COH_MG_MAX_BATCH);
  {
    /* phi: 2 padded floats per node and right-hand side, the largest index any kernel forms */
    const size_t padded = coh_grid_nodes(grid) + 2 * (size_t)coh_mg_pad_of(grid->nx, grid->ny);
    if (2 * padded * (size_t)opt.batch > (size_t)INT32_MAX)
      return coh_fail(COH_ERROR_UNSUPPORTED,
                      "diffusion plan: grid %dx%dx%d with a batch of %d needs more than 2^31 "
                      "values per buffer (the kernels index with 32-bit ints)",
                      grid->nx, grid->ny, grid->nz, opt.batch);
  }
  COH_TRY(st, check_material(grid, channels, kappa, mu));

  plan = coh_calloc(1, sizeof *plan, "a diffusion plan");
  if (!plan) return COH_ERROR_OUT_OF_MEMORY;
  plan->ctx = ctx;
  plan->grid = *grid;
  plan->C = C;
  plan->params = params;
  plan->wide = wide;
  plan->batch = opt.batch;
  plan->channels = channels;
  build_levels(plan);

  double t0 = coh_now_seconds();
  COH_TRY(st, build_kernels(plan));
  double t1 = coh_now_seconds();
  plan->build_seconds = t1 - t0;
  COH_TRY(st, allocate_work(plan));
  const size_t n = coh_grid_nodes(grid);
  for (int c = 0; c < channels; c++) {
    COH_TRY(st, allocate_channel(plan, c));
    COH_TRY(st, setup_channel(plan, c, kappa + c * n, mu + c * n));
  }
  COH_TRY(st, coh_ctx_finish(ctx));
  plan->setup_seconds = coh_now_seconds() - t1;
  *out = plan;
  plan = NULL;
cleanup:
  if (st != COH_SUCCESS)
    coh_fail_context(st, "diffusion plan %dx%dx%d", grid->nx, grid->ny, grid->nz);
  coh_diffusion_plan_destroy(&plan);
  return st;
}

coh_status coh_diffusion_plan_set_material(coh_diffusion_plan *plan, const float *kappa,
                                           const float *mu) {
  if (!plan || !kappa || !mu)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan material: NULL argument");
  coh_status st = check_material(&plan->grid, plan->channels, kappa, mu);
  const double t0 = coh_now_seconds();
  const size_t n = coh_grid_nodes(&plan->grid);
  for (int c = 0; c < plan->channels && st == COH_SUCCESS; c++)
    st = setup_channel(plan, c, kappa + c * n, mu + c * n);
  if (st == COH_SUCCESS) st = coh_ctx_finish(plan->ctx);
  if (st == COH_SUCCESS) plan->setup_seconds = coh_now_seconds() - t0;
  return st;
}

void coh_diffusion_plan_destroy(coh_diffusion_plan **pplan) {
  if (!pplan || !*pplan) return;
  coh_diffusion_plan *plan = *pplan;
  for (int c = 0; c < 3; c++) {
    coh_mg_channel *ch = &plan->channel[c];
    coh_buffer_destroy(&ch->inverse);
    for (int l = 0; l < COH_MG_MAX_LEVELS; l++) {
      coh_buffer_destroy(&ch->stencil[l]);
      coh_buffer_destroy(&ch->weights[l]);
    }
  }
  coh_buffer *const work[] = {plan->phi, plan->b,        plan->r,     plan->e,
                              plan->p,   plan->partials, plan->alpha, plan->beta};
  for (size_t i = 0; i < sizeof work / sizeof work[0]; i++) {
    coh_buffer *b = work[i];
    coh_buffer_destroy(&b);
  }
  for (int l = 0; l < COH_MG_MAX_LEVELS; l++) {
    coh_buffer_destroy(&plan->x[l]);
    coh_buffer_destroy(&plan->rhs[l]);
  }
  free(plan);
  *pplan = NULL;
}

coh_status coh_diffusion_plan_get_info(const coh_diffusion_plan *plan,
                                       coh_diffusion_plan_info *info) {
  if (!plan || !info)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan info: NULL argument");
  memset(info, 0, sizeof *info);
  info->levels = plan->levels;
  for (int l = 0; l < plan->levels; l++)
    for (int a = 0; a < 3; a++) {
      info->dims[l][a] = plan->level[l].n[a];
      info->coarsened[l][a] = plan->level[l].coarsen[a];
    }
  info->setup_seconds = plan->setup_seconds;
  info->build_seconds = plan->build_seconds;
  info->device_bytes = plan->device_bytes;
  info->bytes_per_unknown =
      (double)plan->device_bytes / ((double)coh_grid_nodes(&plan->grid) * plan->channels);
  info->precision = plan->wide;
  info->batch = plan->batch;
  return COH_SUCCESS;
}

coh_status coh_diffusion_plan_get_stencil(const coh_diffusion_plan *plan, int channel, float *out) {
  if (!plan || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan stencil: NULL argument");
  if (channel < 0 || channel >= plan->channels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion plan stencil: channel %d of %d", channel,
                    plan->channels);
  const coh_mg_dims *l0 = &plan->level[0];
  const size_t n = coh_mg_nodes(l0), pad = (size_t)coh_mg_pad(l0), len = coh_mg_padded(l0);
  coh_buffer *links = NULL;
  coh_status st = make_links(plan, channel, &links);
  for (int m = 0; m < 4 && st == COH_SUCCESS; m++)
    st = coh_buffer_read(plan->ctx, links, ((size_t)m * len + pad) * sizeof(float),
                         n * sizeof(float), out + m * n);
  coh_buffer_destroy(&links);
  return st;
}
