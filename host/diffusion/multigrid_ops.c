/* The multigrid ops: one static coh_op per kernel of kernels/diffusion_mg*.cl (twins in
 * multigrid_ref.c, multigrid_rap_ref.c), and their enqueue wrappers. The wrappers trust their
 * callers (plan.c, solve.c, the self-check) for buffer sizes; the op table checks the argument
 * kinds. Bytes moved are what the byte model of docs/diffusion-solver.md counts: each array read
 * or written once per kernel, neighbours from cache. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "core/alloc.h"
#include "core/error.h"
#include "diffusion/multigrid_internal.h"

/* Work-group shapes. Scalar 3D kernels: 64 consecutive x nodes, one row; vector kernels (8 or 16
 * x nodes per work item): 16 x 4 work items. PoCL's cost per work group is high, so groups stay
 * large. Global sizes are rounded up; work items past the grid return. */
#define LOCAL_X 64
#define LOCAL_VX 16
#define LOCAL_VY 4
#define LOCAL_1D 256

#define B COH_ARG_BUFFER
#define I COH_ARG_I32
#define F COH_ARG_F32
#define D COH_ARG_F64

#define OP(var, opname, file, fn, twin, fp64, ...)                                                 \
  static const coh_arg_kind var##_sig[] = {__VA_ARGS__};                                           \
  static const coh_op var = {.name = opname,                                                       \
                             .program = file,                                                      \
                             .kernel = fn,                                                         \
                             .arg_count = sizeof var##_sig / sizeof var##_sig[0],                  \
                             .signature = var##_sig,                                               \
                             .reference = twin,                                                    \
                             .needs_fp64 = fp64}

#define MG "diffusion_mg.cl"
#define FINE "diffusion_mg_fine.cl"
#define RAP "diffusion_mg_rap.cl"
#define FF "diffusion_mg_ff.cl"
OP(excess_op, "diffusion.mg_excess", FINE, "coh_mg_excess", coh_mg_excess_ref, 1, B, I, I, I, F, F,
   F, F);
OP(links_op, "diffusion.mg_links", MG, "coh_mg_links", coh_mg_links_ref, 0, B, B, I, I, I, F, F, F);
OP(smooth7_op, "diffusion.mg_smooth7", MG, "coh_mg_smooth7", coh_mg_smooth7_ref, 0, B, B, B, I, I,
   I, F, F, F, I, I);
OP(residual7f_op, "diffusion.mg_residual7f", MG, "coh_mg_residual7f", coh_mg_residual7f_ref, 0, B,
   B, B, B, I, I, I, F, F, F, I, I);
OP(residual7d_op, "diffusion.mg_residual7d", FINE, "coh_mg_residual7d", coh_mg_residual7d_ref, 1, B,
   B, B, B, I, I, I, F, F, F, I);
/* The set-up kernels: generic ones on a box of coarse nodes (the last 6 ints), and the
 * x-vectorised ones on the regular nodes (coh_mg_setup_launch). */
OP(interp7_op, "diffusion.mg_interp7", RAP, "coh_mg_interp7", coh_mg_interp7_ref, 0, B, B, I, I, I,
   I, I, I, I, I, I, I, I, I, I, I, I);
OP(interp27_op, "diffusion.mg_interp27", RAP, "coh_mg_interp27", coh_mg_interp27_ref, 0, B, B, I, I,
   I, I, I, I, I, I, I, I, I, I, I, I, I);
OP(interp7v_op, "diffusion.mg_interp7v", RAP, "coh_mg_interp7_v", coh_mg_interp7v_ref, 0, B, B, I,
   I, I, I, I, I, I, I, I);
OP(interp27v_op, "diffusion.mg_interp27v", RAP, "coh_mg_interp27_v", coh_mg_interp27v_ref, 0, B, B,
   I, I, I, I, I, I, I, I, I);
OP(restrict_x2_op, "diffusion.mg_restrict_x2", MG, "coh_mg_restrict_x2", coh_mg_restrict_ref, 0, B,
   B, B, I, I, I, I, I, I, I, I, I);
OP(prolong_x2_op, "diffusion.mg_prolong_x2", MG, "coh_mg_prolong_x2", coh_mg_prolong_ref, 0, B, B,
   B, I, I, I, I, I, I, I, I, I, I);
OP(restrict_op, "diffusion.mg_restrict", MG, "coh_mg_restrict", coh_mg_restrict_ref, 0, B, B, B, I,
   I, I, I, I, I, I, I, I);
OP(prolong_op, "diffusion.mg_prolong", MG, "coh_mg_prolong", coh_mg_prolong_ref, 0, B, B, B, I, I,
   I, I, I, I, I, I, I, I);
OP(smooth27rb_op, "diffusion.mg_smooth27rb", MG, "coh_mg_smooth27rb", coh_mg_smooth27rb_ref, 0, B,
   B, B, B, I, I, I, I);
OP(residual27_op, "diffusion.mg_residual27", MG, "coh_mg_residual27", coh_mg_residual27_ref, 0, B,
   B, B, B, I, I, I, I);
OP(rap7_op, "diffusion.mg_rap7", RAP, "coh_mg_rap7", coh_mg_rap7_ref, 0, B, B, B, B, I, I, I, I, I,
   I, I, I, I, I, I, I, I, I, I);
OP(rap27_op, "diffusion.mg_rap27", RAP, "coh_mg_rap27", coh_mg_rap27_ref, 0, B, B, B, B, I, I, I, I,
   I, I, I, I, I, I, I, I, I, I, I);
OP(rap7v_op, "diffusion.mg_rap7v", RAP, "coh_mg_rap7_v", coh_mg_rap7v_ref, 0, B, B, B, B, I, I, I,
   I, I, I, I, I, I);
OP(rap27v_op, "diffusion.mg_rap27v", RAP, "coh_mg_rap27_v", coh_mg_rap27v_ref, 0, B, B, B, B, I, I,
   I, I, I, I, I, I, I);
OP(coarsest_op, "diffusion.mg_coarsest", FINE, "coh_mg_coarsest", coh_mg_coarsest_ref, 1, B, B, B,
   I, I);
OP(fill_op, "diffusion.mg_fill", MG, "coh_mg_fill", coh_mg_fill_ref, 0, B, I);
OP(maxabs_op, "diffusion.mg_maxabs", MG, "coh_mg_maxabs", coh_mg_maxabs_ref, 0, B, B, I);
OP(xpby_op, "diffusion.mg_xpby", MG, "coh_mg_xpby", coh_mg_xpby_ref, 0, B, B, B, I, I);
OP(axpy_d_op, "diffusion.mg_axpy_d", FINE, "coh_mg_axpy_d", coh_mg_axpy_d_ref, 1, B, B, B, I, I);
OP(dot_op, "diffusion.mg_dot", FINE, "coh_mg_dot", coh_mg_dot_ref, 1, B, B, B, I);
OP(pack_f_op, "diffusion.mg_pack_f", MG, "coh_mg_pack_f", coh_mg_pack_f_ref, 0, B, B, I, I, I, I,
   F);
OP(pack_d_op, "diffusion.mg_pack_d", FINE, "coh_mg_pack_d", coh_mg_pack_d_ref, 1, B, B, I, I, I, I,
   I);
OP(unpack_d_op, "diffusion.mg_unpack_d", FINE, "coh_mg_unpack_d", coh_mg_unpack_d_ref, 1, B, B, I,
   I, I, I);
/* Their float-float twins (devices without fp64). */
OP(excess_f_op, "diffusion.mg_excess_f", FF, "coh_mg_excess_f", coh_mg_excess_f_ref, 0, B, I, I, I,
   F, F, F, F);
OP(residual7ff_op, "diffusion.mg_residual7ff", FF, "coh_mg_residual7ff", coh_mg_residual7ff_ref, 0,
   B, B, B, B, I, I, I, F, F, F, I);
OP(axpy_ff_op, "diffusion.mg_axpy_ff", FF, "coh_mg_axpy_ff", coh_mg_axpy_ff_ref, 0, B, B, B, I, I);
OP(dot_ff_op, "diffusion.mg_dot_ff", FF, "coh_mg_dot_ff", coh_mg_dot_ff_ref, 0, B, B, B, I);
OP(coarsest_f_op, "diffusion.mg_coarsest_f", FF, "coh_mg_coarsest_f", coh_mg_coarsest_f_ref, 0, B,
   B, B, I, I);
OP(pack_ff_op, "diffusion.mg_pack_ff", FF, "coh_mg_pack_ff", coh_mg_pack_ff_ref, 0, B, B, I, I, I,
   I, I, I, F);
OP(unpack_ff_op, "diffusion.mg_unpack_ff", FF, "coh_mg_unpack_ff", coh_mg_unpack_ff_ref, 0, B, B, I,
   I, I, I, I, F);

#undef B
#undef I
#undef F
#undef D
#undef OP
#undef MG
#undef FINE
#undef RAP
#undef FF

/* The byte meter (coh_mg_meter_start): per thread, since a context is used by one at a time. */
static _Thread_local size_t *meter;

void coh_mg_meter_start(size_t *bytes) { meter = bytes; }
void coh_mg_meter_stop(void) { meter = NULL; }

/* Enqueues the op and adds its bytes to the meter. */
static coh_status enqueue(coh_ctx *ctx, const coh_op *op, const coh_arg *args,
                          const coh_range *range, size_t bytes) {
  coh_status st = coh_op_enqueue(ctx, op, args, range, bytes, 0, NULL, NULL);
  if (st == COH_SUCCESS && meter) *meter += bytes;
  return st;
}

/* The op of a kernel's double form or its float-float twin. */
#define FF_OR(wide, name) ((wide) == COH_DIFFUSION_FLOAT_FLOAT ? &name##_f_op : &name##_op)

static size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

static coh_range range3(int nx, int ny, int nz) {
  coh_range r = {.dims = 3,
                 .global = {round_up((size_t)nx, LOCAL_X), (size_t)ny, (size_t)nz},
                 .local = {LOCAL_X, 1, 1}};
  return r;
}

/* Vector kernels: `per` consecutive x nodes per work item. */
static coh_range rangev_local(int nx, int ny, int nz, int per, size_t lx, size_t ly) {
  coh_range r = {
      .dims = 3,
      .global = {round_up(((size_t)nx + per - 1) / per, lx), round_up((size_t)ny, ly), (size_t)nz},
      .local = {lx, ly, 1}};
  return r;
}
static coh_range rangev(int nx, int ny, int nz, int per) {
  return rangev_local(nx, ny, nz, per, LOCAL_VX, LOCAL_VY);
}

static coh_range range1(size_t n) {
  coh_range r = {.dims = 1, .global = {round_up(n, LOCAL_1D), 1, 1}, .local = {LOCAL_1D, 1, 1}};
  return r;
}

int coh_mg_coarse_count(int n) { return n % 2 ? (n + 1) / 2 : n / 2 + 1; }

#define DIMS(l) COH_ARG_INT((l)->n[0]), COH_ARG_INT((l)->n[1]), COH_ARG_INT((l)->n[2])
#define TRANSFER(f, c)                                                                             \
  DIMS(f), DIMS(c), COH_ARG_INT((c)->coarsen[0]), COH_ARG_INT((c)->coarsen[1]),                    \
      COH_ARG_INT((c)->coarsen[2])

#define FINEST(d)                                                                                  \
  COH_ARG_INT((d)->nx), COH_ARG_INT((d)->ny), COH_ARG_INT((d)->nz), COH_ARG_FLOAT((d)->hx),        \
      COH_ARG_FLOAT((d)->hy), COH_ARG_FLOAT((d)->hz)

static size_t finest_nodes(const coh_diffusion_params *d) {
  return (size_t)d->nx * (size_t)d->ny * (size_t)d->nz;
}

coh_status coh_mg_excess(coh_ctx *ctx, coh_diffusion_precision wide, const coh_diffusion_params *d,
                         coh_buffer *K) {
  const coh_arg args[] = {COH_ARG_BUF(K), FINEST(d), COH_ARG_FLOAT(d->inv_2c)};
  const coh_range range = range3(d->nx, d->ny, d->nz);
  return enqueue(ctx, FF_OR(wide, excess), args, &range, finest_nodes(d) * 8);
}

coh_status coh_mg_links(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K, coh_buffer *L) {
  const coh_arg args[] = {COH_ARG_BUF(K), COH_ARG_BUF(L), FINEST(d)};
  const coh_range range = range3(d->nx, d->ny, d->nz);
  return enqueue(ctx, &links_op, args, &range, finest_nodes(d) * 24);
}

coh_status coh_mg_smooth7(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K, coh_buffer *b,
                          coh_buffer *x, int colour, int m) {
  const coh_arg args[] = {COH_ARG_BUF(K), COH_ARG_BUF(b),      COH_ARG_BUF(x),
                          FINEST(d),      COH_ARG_INT(colour), COH_ARG_INT(m)};
  /* 16 x nodes per work item (8 of the colour), 8 x 8 work items; each does the batch */
  const coh_range range = rangev_local(d->nx, d->ny, d->nz, 16, 8, 8);
  /* kappa and the excess (once for the batch), b and x read, half of x written */
  return enqueue(ctx, &smooth7_op, args, &range, finest_nodes(d) * (8 + 10 * (size_t)m));
}

coh_status coh_mg_residual7f(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K,
                             coh_buffer *r, coh_buffer *x, coh_buffer *out, int apply, int m) {
  const coh_arg args[] = {COH_ARG_BUF(K), COH_ARG_BUF(r),     COH_ARG_BUF(x), COH_ARG_BUF(out),
                          FINEST(d),      COH_ARG_INT(apply), COH_ARG_INT(m)};
  const coh_range range = rangev(d->nx, d->ny, d->nz, 8);
  return enqueue(ctx, &residual7f_op, args, &range,
                 finest_nodes(d) * (8 + (apply ? 8 : 12) * (size_t)m));
}

coh_status coh_mg_residual7w(coh_ctx *ctx, coh_diffusion_precision wide,
                             const coh_diffusion_params *d, coh_buffer *K, coh_buffer *b,
                             coh_buffer *x, coh_buffer *r, int m) {
  const coh_arg args[] = {COH_ARG_BUF(K), COH_ARG_BUF(b), COH_ARG_BUF(x),
                          COH_ARG_BUF(r), FINEST(d),      COH_ARG_INT(m)};
  const coh_range range = rangev(d->nx, d->ny, d->nz, 8);
  /* K, b and r as floats, x as a double or two floats */
  return enqueue(ctx, wide == COH_DIFFUSION_FLOAT_FLOAT ? &residual7ff_op : &residual7d_op, args,
                 &range, finest_nodes(d) * (8 + 16 * (size_t)m));
}

/* Bytes of a coarse node's weights. */
#define WBYTES (sizeof(coh_mg_weight) * COH_MG_WEIGHT_PLANES)

/* Runs a set-up op pair on every coarse node of `coarse`: the x-vectorised op `vec` on the regular
 * nodes (those of a level coarsened along x but the last two x indices of an even fine axis; the
 * kernels take any y and z), the generic op `gen` on the box of x indices left over (every node of
 * a level not coarsened along x).
 * A box 1 or 2 nodes wide in x (the x box of an even axis) runs transposed (the kernels swap the
 * first two range dimensions): PoCL's cost per work group is high and it vectorises a work group
 * along x, so 64 x nodes to a group as in range3, but along y there.
 * args holds the vector op's arguments (count of them) and 6 free slots for the box; bytes (the
 * whole level's) are shared by node count. */
static coh_status setup_launch(coh_ctx *ctx, const coh_op *vec, const coh_op *gen, coh_arg *args,
                               int count, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                               size_t bytes) {
  coh_status st = COH_SUCCESS;
  const int *m = coarse->n;
  const int r[3] = {coh_mg_regular_count(fine->n[0], m[0], coarse->coarsen[0]), m[1], m[2]};
  const double nodes = (double)m[0] * m[1] * m[2];
  if (r[0] > 0) {
    const coh_range range = rangev(r[0], r[1], r[2], 16);
    COH_TRY(st, enqueue(ctx, vec, args, &range,
                        (size_t)((double)bytes * ((double)r[0] * r[1] * r[2] / nodes))));
  }
  /* The box x >= rx (every node of a level not coarsened along x). */
  const int o[6] = {r[0], 0, 0, m[0], m[1], m[2]}, ex = o[3] - o[0], ey = m[1], ez = m[2];
  if (ex > 0) {
    for (int i = 0; i < 6; i++)
      args[count + i] = COH_ARG_INT(o[i]);
    const coh_range range = ex <= 2 ? range3(ey, ex, ez) : range3(ex, ey, ez);
    COH_TRY(st, enqueue(ctx, gen, args, &range,
                        (size_t)((double)bytes * ((double)ex * ey * ez / nodes))));
  }
cleanup:
  return st;
}

#define BOX_SLOTS                                                                                  \
  COH_ARG_INT(0), COH_ARG_INT(0), COH_ARG_INT(0), COH_ARG_INT(0), COH_ARG_INT(0), COH_ARG_INT(0)

coh_status coh_mg_interp(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                         coh_buffer *A, coh_buffer *W, int seven) {
  coh_arg args[] = {COH_ARG_BUF(A), COH_ARG_BUF(W), TRANSFER(fine, coarse), BOX_SLOTS};
  return setup_launch(ctx, seven ? &interp7v_op : &interp27v_op, seven ? &interp7_op : &interp27_op,
                      args, 11, fine, coarse,
                      coh_mg_nodes(fine) * (seven ? 16 : COH_MG_STENCIL27_NODE_BYTES) +
                          coh_mg_nodes(coarse) * WBYTES);
}

/* The transfers read the coarse level's weight planes. */
coh_status coh_mg_restrict(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                           coh_buffer *W, coh_buffer *fine_v, coh_buffer *coarse_v, int m) {
  const coh_arg args[] = {COH_ARG_BUF(fine_v), COH_ARG_BUF(W), COH_ARG_BUF(coarse_v),
                          TRANSFER(fine, coarse)};
  const int x2 = coarse->coarsen[0];
  const coh_range range = x2 ? rangev(coarse->n[0], coarse->n[1], coarse->n[2] * m, 8)
                             : range3(coarse->n[0], coarse->n[1], coarse->n[2] * m);
  return enqueue(ctx, x2 ? &restrict_x2_op : &restrict_op, args, &range,
                 (size_t)m * (4 * coh_mg_nodes(fine) + 4 * coh_mg_nodes(coarse)) +
                     WBYTES * coh_mg_nodes(coarse));
}

coh_status coh_mg_prolong(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                          coh_buffer *W, coh_buffer *coarse_v, coh_buffer *fine_v, int add, int m) {
  const coh_arg args[] = {COH_ARG_BUF(coarse_v), COH_ARG_BUF(W), COH_ARG_BUF(fine_v),
                          TRANSFER(fine, coarse), COH_ARG_INT(add)};
  const int x2 = coarse->coarsen[0];
  const coh_range range = x2 ? rangev(fine->n[0], fine->n[1], fine->n[2] * m, 16)
                             : range3(fine->n[0], fine->n[1], fine->n[2] * m);
  return enqueue(ctx, x2 ? &prolong_x2_op : &prolong_op, args, &range,
                 (size_t)m * (coh_mg_nodes(fine) * 4 * (add ? 2 : 1) + 4 * coh_mg_nodes(coarse)) +
                     WBYTES * coh_mg_nodes(coarse));
}

coh_status coh_mg_smooth27rb(coh_ctx *ctx, const coh_mg_dims *l, coh_buffer *A, coh_buffer *r,
                             coh_buffer *x, coh_buffer *y, int colour, int m) {
  const coh_arg args[] = {COH_ARG_BUF(A), COH_ARG_BUF(r), COH_ARG_BUF(x),
                          COH_ARG_BUF(y), DIMS(l),        COH_ARG_INT(colour)};
  const coh_range range = rangev(l->n[0], l->n[1], l->n[2] * m, 8);
  return enqueue(ctx, &smooth27rb_op, args, &range,
                 coh_mg_nodes(l) * (COH_MG_STENCIL27_NODE_BYTES + 12 * (size_t)m));
}

coh_status coh_mg_residual27(coh_ctx *ctx, const coh_mg_dims *l, coh_buffer *A, coh_buffer *r,
                             coh_buffer *x, coh_buffer *out, int apply, int m) {
  const coh_arg args[] = {COH_ARG_BUF(A),   COH_ARG_BUF(r), COH_ARG_BUF(x),
                          COH_ARG_BUF(out), DIMS(l),        COH_ARG_INT(apply)};
  const coh_range range = rangev(l->n[0], l->n[1], l->n[2] * m, 8);
  return enqueue(ctx, &residual27_op, args, &range,
                 coh_mg_nodes(l) * (COH_MG_STENCIL27_NODE_BYTES + 12 * (size_t)m));
}

coh_status coh_mg_rap7(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                       coh_buffer *L, coh_buffer *W, coh_buffer *U, coh_buffer *Ac) {
  coh_arg args[] = {COH_ARG_BUF(L),  COH_ARG_BUF(W),         COH_ARG_BUF(U),
                    COH_ARG_BUF(Ac), TRANSFER(fine, coarse), BOX_SLOTS};
  return setup_launch(ctx, &rap7v_op, &rap7_op, args, 13, fine, coarse,
                      coh_mg_nodes(fine) * 20 +
                          coh_mg_nodes(coarse) * (COH_MG_STENCIL27_NODE_BYTES + WBYTES));
}

coh_status coh_mg_rap27(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                        coh_buffer *Af, coh_buffer *W, coh_buffer *U, coh_buffer *Ac) {
  coh_arg args[] = {COH_ARG_BUF(Af), COH_ARG_BUF(W),         COH_ARG_BUF(U),
                    COH_ARG_BUF(Ac), TRANSFER(fine, coarse), BOX_SLOTS};
  return setup_launch(ctx, &rap27v_op, &rap27_op, args, 13, fine, coarse,
                      coh_mg_nodes(fine) * (COH_MG_STENCIL27_NODE_BYTES + 4) +
                          coh_mg_nodes(coarse) * (COH_MG_STENCIL27_NODE_BYTES + WBYTES));
}

coh_status coh_mg_coarsest(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                           coh_buffer *inverse, coh_buffer *r, coh_buffer *x, int m) {
  const int n = (int)coh_mg_nodes(l);
  const coh_arg args[] = {COH_ARG_BUF(inverse), COH_ARG_BUF(r), COH_ARG_BUF(x), COH_ARG_INT(n),
                          COH_ARG_INT(coh_mg_pad(l))};
  coh_range range = range1((size_t)n);
  range.dims = 2;
  range.global[1] = (size_t)m;
  const size_t entry = coh_mg_inverse_entry_bytes(wide);
  return enqueue(ctx, FF_OR(wide, coarsest), args, &range,
                 (size_t)n * (size_t)n * entry + (size_t)n * 8 * (size_t)m);
}

/* The vector ops' range: 8 values per work item, (ceil(count / 8), m). */
static coh_range range_vec(size_t count, int m) {
  coh_range r = {.dims = 2,
                 .global = {round_up((count + 7) / 8, LOCAL_X), (size_t)m, 1},
                 .local = {LOCAL_X, 1, 1}};
  return r;
}

coh_status coh_mg_fill(coh_ctx *ctx, size_t count, coh_buffer *x) {
  const coh_arg args[] = {COH_ARG_BUF(x), COH_ARG_INT((int)count)};
  const coh_range range = range1((count + 7) / 8);
  return enqueue(ctx, &fill_op, args, &range, count * 4);
}

coh_status coh_mg_xpby(coh_ctx *ctx, size_t count, coh_buffer *z, coh_buffer *beta, coh_buffer *p,
                       int m) {
  const coh_arg args[] = {COH_ARG_BUF(z), COH_ARG_BUF(p), COH_ARG_BUF(beta),
                          COH_ARG_INT((int)count), COH_ARG_INT(m)};
  const coh_range range = range_vec(count, m);
  return enqueue(ctx, &xpby_op, args, &range, count * 12 * (size_t)m);
}

coh_status coh_mg_axpy_w(coh_ctx *ctx, coh_diffusion_precision wide, size_t count,
                         coh_buffer *alpha, coh_buffer *p, coh_buffer *x, int m) {
  /* the float-float one stays one value per work item (its arithmetic, not memory, bounds it) */
  const coh_range range =
      wide == COH_DIFFUSION_FLOAT_FLOAT ? range1(count * (size_t)m) : range_vec(count, m);
  const coh_arg args[] = {COH_ARG_BUF(p), COH_ARG_BUF(x), COH_ARG_BUF(alpha),
                          COH_ARG_INT((int)count), COH_ARG_INT(m)};
  return enqueue(ctx, wide == COH_DIFFUSION_FLOAT_FLOAT ? &axpy_ff_op : &axpy_d_op, args, &range,
                 count * 20 * (size_t)m);
}

coh_status coh_mg_scalars(coh_ctx *ctx, coh_diffusion_precision wide, const double *v, int m,
                          coh_buffer *out) {
  if (wide == COH_DIFFUSION_FLOAT_FLOAT) { /* hi + lo pairs */
    float f[2 * COH_MG_MAX_BATCH];
    for (int r = 0; r < m; r++) {
      f[2 * r] = (float)v[r];
      f[2 * r + 1] = (float)(v[r] - (double)f[2 * r]);
    }
    return coh_buffer_write(ctx, out, 0, 2 * (size_t)m * sizeof *f, f);
  }
  return coh_buffer_write(ctx, out, 0, (size_t)m * sizeof *v, v);
}

coh_status coh_mg_scalars_f(coh_ctx *ctx, const double *v, int m, coh_buffer *out) {
  float f[COH_MG_MAX_BATCH];
  for (int r = 0; r < m; r++)
    f[r] = (float)v[r];
  return coh_buffer_write(ctx, out, 0, (size_t)m * sizeof *f, f);
}

/* The first `bytes` of a partial-sums buffer on the host (NULL and *st set on failure). */
static void *read_partials(coh_ctx *ctx, coh_buffer *partials, size_t bytes, coh_status *st) {
  void *part = coh_malloc(bytes, "partial sums");
  *st = part ? coh_buffer_read(ctx, partials, 0, bytes, part) : COH_ERROR_OUT_OF_MEMORY;
  return part;
}

coh_status coh_mg_dot(coh_ctx *ctx, coh_diffusion_precision wide, size_t count, coh_buffer *x,
                      coh_buffer *y, coh_buffer *partials, double *result, int m) {
  const coh_arg args[] = {COH_ARG_BUF(x), COH_ARG_BUF(y), COH_ARG_BUF(partials),
                          COH_ARG_INT((int)count)};
  const coh_range range = {
      .dims = 2, .global = {COH_MG_DOT_ITEMS, (size_t)m, 1}, .local = {COH_MG_DOT_LOCAL, 1, 1}};
  const int ff = wide == COH_DIFFUSION_FLOAT_FLOAT;
  coh_status st =
      enqueue(ctx, ff ? &dot_ff_op : &dot_op, args, &range, count * (x == y ? 4 : 8) * (size_t)m);
  if (st != COH_SUCCESS) return st;
  /* COH_MG_DOT_ITEMS doubles per right-hand side, or as many pairs of floats */
  double *part = read_partials(ctx, partials, (size_t)m * COH_MG_DOT_ITEMS * sizeof *part, &st);
  const float *pf = (const float *)part;
  for (int r = 0; st == COH_SUCCESS && r < m; r++) {
    double s = 0.0;
    for (int g = r * COH_MG_DOT_ITEMS; g < (r + 1) * COH_MG_DOT_ITEMS; g++)
      s += ff ? (double)pf[2 * g] + (double)pf[2 * g + 1] : part[g];
    result[r] = s;
  }
  free(part);
  return st;
}

coh_status coh_mg_maxabs(coh_ctx *ctx, size_t count, coh_buffer *x, coh_buffer *partials,
                         double *result, int m) {
  const coh_arg args[] = {COH_ARG_BUF(x), COH_ARG_BUF(partials), COH_ARG_INT((int)count)};
  const coh_range range = {
      .dims = 2, .global = {COH_MG_DOT_ITEMS, (size_t)m, 1}, .local = {COH_MG_DOT_LOCAL, 1, 1}};
  coh_status st = enqueue(ctx, &maxabs_op, args, &range, count * 4 * (size_t)m);
  if (st != COH_SUCCESS) return st;
  float *part = read_partials(ctx, partials, (size_t)m * COH_MG_DOT_ITEMS * sizeof *part, &st);
  for (int r = 0; st == COH_SUCCESS && r < m; r++) {
    double v = 0.0;
    for (int g = r * COH_MG_DOT_ITEMS; g < (r + 1) * COH_MG_DOT_ITEMS; g++)
      v = fmax(v, (double)part[g]);
    result[r] = v;
  }
  free(part);
  return st;
}

coh_status coh_mg_pack(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                       coh_buffer *in, int volume, coh_buffer *out, int block, int to_wide,
                       int zero, float scale) {
  const int n = (int)coh_mg_nodes(l), padded = (int)coh_mg_padded(l), in_at = volume * n;
  const coh_range range = range1((size_t)n);
  if (!to_wide) {
    const coh_arg args[] = {COH_ARG_BUF(in),     COH_ARG_BUF(out),
                            COH_ARG_INT(n),      COH_ARG_INT(coh_mg_pad(l)),
                            COH_ARG_INT(in_at),  COH_ARG_INT(block * padded),
                            COH_ARG_FLOAT(scale)};
    return enqueue(ctx, &pack_f_op, args, &range, (size_t)n * 8);
  }
  if (wide == COH_DIFFUSION_FLOAT_FLOAT) {
    const coh_arg args[] = {COH_ARG_BUF(in),     COH_ARG_BUF(out),
                            COH_ARG_INT(n),      COH_ARG_INT(coh_mg_pad(l)),
                            COH_ARG_INT(zero),   COH_ARG_INT(padded),
                            COH_ARG_INT(in_at),  COH_ARG_INT(2 * block * padded),
                            COH_ARG_FLOAT(scale)};
    return enqueue(ctx, &pack_ff_op, args, &range, (size_t)n * (zero ? 8 : 12));
  }
  /* double plans keep b unscaled (their residuals have the double range) */
  const coh_arg args[] = {COH_ARG_BUF(in),
                          COH_ARG_BUF(out),
                          COH_ARG_INT(n),
                          COH_ARG_INT(coh_mg_pad(l)),
                          COH_ARG_INT(zero),
                          COH_ARG_INT(in_at),
                          COH_ARG_INT(block * padded)};
  return enqueue(ctx, &pack_d_op, args, &range, (size_t)n * (zero ? 8 : 12));
}

coh_status coh_mg_unpack(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                         coh_buffer *in, int block, coh_buffer *out, int volume, float scale) {
  const int n = (int)coh_mg_nodes(l), padded = (int)coh_mg_padded(l), out_at = volume * n;
  const coh_range range = range1((size_t)n);
  if (wide == COH_DIFFUSION_FLOAT_FLOAT) {
    const coh_arg args[] = {COH_ARG_BUF(in),     COH_ARG_BUF(out),
                            COH_ARG_INT(n),      COH_ARG_INT(coh_mg_pad(l)),
                            COH_ARG_INT(padded), COH_ARG_INT(2 * block * padded),
                            COH_ARG_INT(out_at), COH_ARG_FLOAT(scale)};
    return enqueue(ctx, &unpack_ff_op, args, &range, (size_t)n * 12);
  }
  const coh_arg args[] = {COH_ARG_BUF(in),
                          COH_ARG_BUF(out),
                          COH_ARG_INT(n),
                          COH_ARG_INT(coh_mg_pad(l)),
                          COH_ARG_INT(block * padded),
                          COH_ARG_INT(out_at)};
  return enqueue(ctx, &unpack_d_op, args, &range, (size_t)n * 12);
}
