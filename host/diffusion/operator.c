/* The diffusion operator y = A x (include/coh/diffusion.h): grid helpers, the boundary constant,
 * the op descriptor and its host entry points. The stencil itself lives in
 * kernels/diffusion_operator.cl and its twin in operator_ref.c. */
#include <float.h>
#include <math.h>
#include <stdint.h>

#include "coh/diffusion.h"
#include "core/alloc.h"
#include "core/error.h"
#include "diffusion/operator_internal.h"
#include "runtime/op.h"

static const coh_arg_kind apply_signature[] = {
    COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER, /* kappa, mu, x, y */
    COH_ARG_I32,    COH_ARG_I32,    COH_ARG_I32,                    /* nx, ny, nz */
    COH_ARG_I32,    COH_ARG_I32,    COH_ARG_I32,                    /* k_base, k_begin, k_end */
    COH_ARG_F32,    COH_ARG_F32,    COH_ARG_F32,    COH_ARG_F32,    /* hx, hy, hz, inv_2c */
};

static const coh_op apply_op = {
    .name = "diffusion.apply",
    .program = "diffusion_operator.cl",
    .kernel = "coh_diffusion_apply",
    .arg_count = sizeof apply_signature / sizeof apply_signature[0],
    .signature = apply_signature,
    .reference = coh_diffusion_apply_ref,
    .needs_fp64 = 0,
};

size_t coh_grid_nodes(const coh_grid *grid) {
  if (!grid || grid->nx < 1 || grid->ny < 1 || grid->nz < 1) return 0;
  /* Overflow gives 0 without touching the last-error text (this is a query). */
  const size_t nx = (size_t)grid->nx, ny = (size_t)grid->ny, nz = (size_t)grid->nz;
  if (ny > SIZE_MAX / nx || nz > SIZE_MAX / (nx * ny)) return 0;
  return nx * ny * nz;
}

/* A spacing must survive the conversion to the kernel's float (no 0, no infinity). */
static coh_status check_spacing(const char *field, double h) {
  if (!(isfinite(h) && h > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "grid.%s = %g: spacing must be finite and > 0",
                    field, h);
  if (h > FLT_MAX || h < FLT_MIN)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "grid.%s = %g: spacing outside the float range [%g, %g] the device uses", field,
                    h, (double)FLT_MIN, (double)FLT_MAX);
  return COH_SUCCESS;
}

coh_status coh_grid_validate(const coh_grid *grid) {
  if (!grid) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "grid is NULL");
  const int n[3] = {grid->nx, grid->ny, grid->nz};
  const char *name[3] = {"nx", "ny", "nz"};
  for (int a = 0; a < 3; a++)
    if (n[a] < 2)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "grid.%s = %d: every dimension needs at least 2 nodes", name[a], n[a]);
  coh_status st;
  if ((st = check_spacing("hx", grid->hx)) != COH_SUCCESS ||
      (st = check_spacing("hy", grid->hy)) != COH_SUCCESS ||
      (st = check_spacing("hz", grid->hz)) != COH_SUCCESS)
    return st;
  size_t nodes = coh_grid_nodes(grid), bytes;
  if (nodes == 0 || !coh_mul_size(nodes, sizeof(float), &bytes))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "grid %dx%dx%d: node count overflows size_t",
                    grid->nx, grid->ny, grid->nz);
  return COH_SUCCESS;
}

/* Polynomial fit (Groenhuis et al. 1983, Egan & Hilgeman), valid for eta >= 1; NaN outside it
 * or for an unknown formula, so that a C derived from it is refused downstream. */
double coh_fresnel_diffuse_reflectance(double eta, coh_fdr_formula formula) {
  if (!(isfinite(eta) && eta >= 1.0)) return NAN;
  switch (formula) {
  case COH_FDR_GROENHUIS: return -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
  }
  return NAN;
}

/* C = (1 + F_dr) / (1 - F_dr); NaN where F_dr is not in [0, 1) (the fit leaves it for large
 * eta), since C would then be infinite or negative. */
double coh_boundary_constant(double eta, coh_fdr_formula formula) {
  double fdr = coh_fresnel_diffuse_reflectance(eta, formula);
  if (!(fdr >= 0.0 && fdr < 1.0)) return NAN;
  return (1.0 + fdr) / (1.0 - fdr);
}

coh_status coh_diffusion_params_make(const coh_grid *grid, double C, coh_diffusion_params *params) {
  coh_status st = coh_grid_validate(grid);
  if (st != COH_SUCCESS) return st;
  /* 1/(2C) must also be a normal float (C huge means no boundary coupling: pass 0 instead). */
  if (!(isfinite(C) && C > 0.0) || 0.5 / C > FLT_MAX)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "boundary constant C = %g: must be finite and > 0 (C = (1+F_dr)/(1-F_dr))", C);
  params->nx = grid->nx;
  params->ny = grid->ny;
  params->nz = grid->nz;
  params->k_base = 0;
  params->k_begin = 0;
  params->k_end = grid->nz;
  params->hx = (float)grid->hx;
  params->hy = (float)grid->hy;
  params->hz = (float)grid->hz;
  params->inv_2c = (float)(0.5 / C);
  return COH_SUCCESS;
}

static coh_status enqueue_params(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *kappa,
                                 coh_buffer *mu, coh_buffer *x, coh_buffer *y, cl_uint wait_count,
                                 const cl_event *wait_list, cl_event *event) {
  const coh_arg args[] = {
      COH_ARG_BUF(kappa),    COH_ARG_BUF(mu),          COH_ARG_BUF(x),
      COH_ARG_BUF(y),        COH_ARG_INT(d->nx),       COH_ARG_INT(d->ny),
      COH_ARG_INT(d->nz),    COH_ARG_INT(d->k_base),   COH_ARG_INT(d->k_begin),
      COH_ARG_INT(d->k_end), COH_ARG_FLOAT(d->hx),     COH_ARG_FLOAT(d->hy),
      COH_ARG_FLOAT(d->hz),  COH_ARG_FLOAT(d->inv_2c),
  };
  const size_t layers = (size_t)(d->k_end - d->k_begin);
  const coh_range range = {
      .dims = 3, .global = {(size_t)d->nx, (size_t)d->ny, layers}, .local = {0, 0, 0}};
  const size_t nodes = (size_t)d->nx * (size_t)d->ny * layers;
  /* kappa, mu, x read once and y written once per node when neighbours hit the cache. */
  return coh_op_enqueue(ctx, &apply_op, args, &range, nodes * 5 * sizeof(float), wait_count,
                        wait_list, event);
}

coh_status coh_diffusion_apply_enqueue(coh_ctx *ctx, const coh_grid *grid, double C,
                                       coh_buffer *kappa, coh_buffer *mu, coh_buffer *x,
                                       coh_buffer *y, cl_uint wait_count, const cl_event *wait_list,
                                       cl_event *event) {
  coh_diffusion_params d;
  coh_status st = coh_diffusion_params_make(grid, C, &d);
  if (st != COH_SUCCESS) return st;
  if (!ctx) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion.apply: ctx is NULL");
  const size_t bytes = coh_grid_nodes(grid) * sizeof(float);
  coh_buffer *const buf[4] = {kappa, mu, x, y};
  const char *name[4] = {"kappa", "mu", "x", "y"};
  for (int b = 0; b < 4; b++) {
    if (!buf[b])
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion.apply: buffer %s is NULL", name[b]);
    if (coh_buffer_size(buf[b]) < bytes)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "diffusion.apply: buffer %s holds %zu bytes, grid %dx%dx%d needs %zu",
                      name[b], coh_buffer_size(buf[b]), d.nx, d.ny, d.nz, bytes);
  }
  /* Every work item reads its neighbours' x: y written in place would race. */
  if (y == kappa || y == mu || y == x)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion.apply: y must not be the same buffer as kappa, mu or x");
  if (wait_count > 0 && !wait_list)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion.apply: wait_count %u with no wait_list",
                    (unsigned)wait_count);
  return enqueue_params(ctx, &d, kappa, mu, x, y, wait_count, wait_list, event);
}

/* COH_ERROR_BAD_INPUT naming the first node whose coefficient is NaN, infinite or negative. */
static coh_status check_coefficient(const char *name, const float *v, const coh_grid *grid) {
  size_t p = 0;
  for (int k = 0; k < grid->nz; k++)
    for (int j = 0; j < grid->ny; j++)
      for (int i = 0; i < grid->nx; i++, p++)
        if (!(isfinite(v[p]) && v[p] >= 0.0f))
          return coh_fail(COH_ERROR_BAD_INPUT,
                          "diffusion.apply: %s at node (%d,%d,%d) is %g: must be finite and >= 0",
                          name, i, j, k, (double)v[p]);
  return COH_SUCCESS;
}

/* Slabs of z-layers whose buffers (owned layers plus a halo layer on each side that has a
 * neighbour) fit under the device's largest allocation; one slab when the grid fits. */
static coh_status plan_slabs(const coh_ctx *ctx, const coh_diffusion_params *d, int *owned) {
  const size_t layer_bytes = (size_t)d->nx * (size_t)d->ny * sizeof(float);
  const uint64_t limit = coh_ctx_device(ctx)->max_alloc_bytes;
  const uint64_t fit = limit / layer_bytes;
  if ((uint64_t)d->nz <= fit) {
    *owned = d->nz;
    return COH_SUCCESS;
  }
  if (fit < 3)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                    "diffusion.apply: a slab of 3 layers of %dx%d floats (%zu bytes) exceeds the "
                    "device's largest allocation (%llu bytes on %s)",
                    d->nx, d->ny, 3 * layer_bytes, (unsigned long long)limit,
                    coh_ctx_device(ctx)->name);
  *owned = (int)(fit - 2);
  return COH_SUCCESS;
}

coh_status coh_diffusion_apply(coh_ctx *ctx, const coh_grid *grid, double C, const float *kappa,
                               const float *mu, const float *x, float *y) {
  coh_status st = COH_SUCCESS;
  coh_buffer *bk = NULL, *bm = NULL, *bx = NULL, *by = NULL;
  coh_diffusion_params d;
  COH_TRY(st, coh_diffusion_params_make(grid, C, &d));
  if (!ctx || !kappa || !mu || !x || !y) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion.apply: %s is NULL",
                  !ctx     ? "ctx"
                  : !kappa ? "kappa"
                  : !mu    ? "mu"
                  : !x     ? "x"
                           : "y");
    goto cleanup;
  }
  COH_TRY(st, check_coefficient("kappa", kappa, grid));
  COH_TRY(st, check_coefficient("mu", mu, grid));

  int owned = 0;
  COH_TRY(st, plan_slabs(ctx, &d, &owned));
  const int halo = owned < d.nz ? 2 : 0;
  const size_t layer = (size_t)d.nx * (size_t)d.ny, layer_bytes = layer * sizeof(float);
  const size_t bytes = (size_t)(owned + halo) * layer_bytes;
  COH_TRY(st, coh_buffer_create(ctx, bytes, &bk));
  COH_TRY(st, coh_buffer_create(ctx, bytes, &bm));
  COH_TRY(st, coh_buffer_create(ctx, bytes, &bx));
  COH_TRY(st, coh_buffer_create(ctx, bytes, &by));
  for (int k0 = 0; k0 < d.nz; k0 += owned) {
    coh_diffusion_params slab = d;
    slab.k_begin = k0;
    slab.k_end = k0 + owned < d.nz ? k0 + owned : d.nz;
    slab.k_base = k0 > 0 ? k0 - 1 : 0;
    const int top = slab.k_end < d.nz ? slab.k_end + 1 : d.nz; /* one past the halo */
    const size_t in_offset = (size_t)slab.k_base * layer,
                 in_bytes = (size_t)(top - slab.k_base) * layer_bytes;
    COH_TRY(st, coh_buffer_write(ctx, bk, 0, in_bytes, kappa + in_offset));
    COH_TRY(st, coh_buffer_write(ctx, bm, 0, in_bytes, mu + in_offset));
    COH_TRY(st, coh_buffer_write(ctx, bx, 0, in_bytes, x + in_offset));
    COH_TRY(st, enqueue_params(ctx, &slab, bk, bm, bx, by, 0, NULL, NULL));
    /* Blocking, ordered after the kernel. */
    COH_TRY(st, coh_buffer_read(ctx, by, (size_t)(slab.k_begin - slab.k_base) * layer_bytes,
                                (size_t)(slab.k_end - slab.k_begin) * layer_bytes,
                                y + (size_t)slab.k_begin * layer));
  }
cleanup:
  coh_buffer_destroy(&by);
  coh_buffer_destroy(&bx);
  coh_buffer_destroy(&bm);
  coh_buffer_destroy(&bk);
  return st;
}
