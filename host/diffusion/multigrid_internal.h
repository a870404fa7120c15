/* Internal: the multigrid ops (one coh_op each, kernels/diffusion_mg*.cl, twins in
 * multigrid_ref.c and multigrid_rap_ref.c) and the plan's layout, shared by plan.c, solve.c and
 * multigrid_check.c. Design: docs/diffusion-solver.md. */
#ifndef COH_DIFFUSION_MULTIGRID_INTERNAL_H
#define COH_DIFFUSION_MULTIGRID_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "coh/diffusion.h"
#include "diffusion/operator_internal.h"
#include "runtime/op.h"

#define COH_MG_MAX_LEVELS 24
/* Right-hand sides per launch at most (coh_diffusion_plan_options.batch). */
#define COH_MG_MAX_BATCH 64
/* Coarsening stops once a level has at most this many nodes; it is solved with a dense inverse
 * (n^2 doubles; the setup's Cholesky costs n^3/3). */
#define COH_MG_COARSEST_NODES 256
#define COH_MG_DOT_LOCAL 64      /* work-group size of the dot product */
#define COH_MG_DOT_ITEMS 256     /* its work items, one partial sum each */
#define COH_MG_STENCIL_PLANES 14 /* a coarse stencil: 13 upper entries and the row sum */
/* Coarse stencils store the 13 off-diagonal planes as bfloat16 (the upper half of a float,
 * rounded to nearest even) and the row sum as a float plane after them, at float index
 * coh_mg_rowsum_at(padded) (kernels/diffusion_mg_common.cl): 30 bytes per coarse node. */
typedef uint16_t coh_mg_entry;
#define COH_MG_STENCIL27_NODE_BYTES (13 * sizeof(coh_mg_entry) + sizeof(float))
static inline size_t coh_mg_rowsum_at(size_t padded) { return (13 * padded + 1) / 2; }
static inline size_t coh_mg_stencil27_bytes(size_t padded) {
  return (coh_mg_rowsum_at(padded) + padded) * sizeof(float);
}
/* A float rounded to bfloat16 (to nearest even; the values are finite) and back. */
static inline coh_mg_entry coh_mg_entry_of(float v) {
  uint32_t b;
  memcpy(&b, &v, sizeof b);
  return (coh_mg_entry)((b + 0x7FFFu + ((b >> 16) & 1u)) >> 16);
}
static inline float coh_mg_entry_value(coh_mg_entry e) {
  const uint32_t b = (uint32_t)e << 16;
  float v;
  memcpy(&v, &b, sizeof v);
  return v;
}
/* Plane m (0..12: upper entries; 13: the row sum) of a coarse stencil S (a host copy of its
 * buffer, padded planes of `padded` values) at padded index p. */
static inline double coh_mg_a27(const void *S, size_t padded, int m, size_t p) {
  if (m < 13) return coh_mg_entry_value(((const coh_mg_entry *)S)[(size_t)m * padded + p]);
  return ((const float *)S)[coh_mg_rowsum_at(padded) + p];
}
static inline void coh_mg_a27_set(void *S, size_t padded, int m, size_t p, double v) {
  if (m < 13)
    ((coh_mg_entry *)S)[(size_t)m * padded + p] = coh_mg_entry_of((float)v);
  else
    ((float *)S)[coh_mg_rowsum_at(padded) + p] = (float)v;
}
#define COH_MG_WEIGHT_PLANES 27
/* Interpolation weights are 8-bit fixed point, w = k / COH_MG_WEIGHT_ONE
 * (kernels/diffusion_mg_common.cl). */
#define COH_MG_WEIGHT_ONE 128
typedef uint8_t coh_mg_weight;
/* Bytes of a level's weight planes (a multiple of 4, so that mg_fill can zero them). */
static inline size_t coh_mg_weight_bytes(size_t padded) {
  return (COH_MG_WEIGHT_PLANES * padded * sizeof(coh_mg_weight) + 3) / 4 * 4;
}
/* A weight stored from w (round half to even, clamped to [0, 255]: the kernels'
 * convert_uchar_sat_rte). */
coh_mg_weight coh_mg_weight_of(double w);

typedef struct coh_mg_dims {
  int n[3];       /* node counts */
  int coarsen[3]; /* the axes halved to make this level from the next finer one */
} coh_mg_dims;

/* The padded layout (kernels/diffusion_mg_common.cl, COH_MG_PAD): a level's volume starts at
 * offset coh_mg_pad() of a buffer of coh_mg_padded() values whose pads are zero. */
static inline int coh_mg_pad_of(int nx, int ny) { return 2 * (nx * ny + nx + 1) + 16; }
static inline int coh_mg_pad(const coh_mg_dims *l) { return coh_mg_pad_of(l->n[0], l->n[1]); }
static inline size_t coh_mg_nodes(const coh_mg_dims *l) {
  return (size_t)l->n[0] * (size_t)l->n[1] * (size_t)l->n[2];
}
static inline size_t coh_mg_padded(const coh_mg_dims *l) {
  return coh_mg_nodes(l) + 2 * (size_t)coh_mg_pad(l);
}

/* ---- ops: enqueue on the context's back end (OpenCL or cpu-ref) ----
 * Ops with a last argument m run on a batch of m right-hand sides in one launch: their vectors
 * (b, x, r, ...) hold m padded volumes of the level one after another (a wide one m volumes of 8
 * bytes per value), their stencils and weights are shared. */

/* The wide precision of the finest level (docs/diffusion-solver.md, "Mixed precision"): with
 * COH_DIFFUSION_DOUBLE the iterate phi is a padded double volume, with COH_DIFFUSION_FLOAT_FLOAT
 * two padded float planes hi, lo (phi = hi + lo; lo at float offset coh_mg_padded), the same
 * bytes. The ops below that take `wide` run the double kernels (kernels/diffusion_mg_fine.cl) or
 * their float-float twins (kernels/diffusion_mg_ff.cl). */
/* Bytes of an entry of the coarsest level's dense inverse: double, or float in float-float. */
static inline size_t coh_mg_inverse_entry_bytes(coh_diffusion_precision wide) {
  return wide == COH_DIFFUSION_FLOAT_FLOAT ? sizeof(float) : sizeof(double);
}

/* The finest level's stencil K (2 padded planes, kernels/diffusion_mg_common.cl): plane 1 holds
 * mu on entry and the diagonal excess on return; d gives the float spacing and 1/(2C). */
coh_status coh_mg_excess(coh_ctx *ctx, coh_diffusion_precision wide, const coh_diffusion_params *d,
                         coh_buffer *K);
/* The finest level's 4 padded link planes (+x, +y, +z links and the excess: the plan's matrix)
 * from K, for the setup and coh_diffusion_plan_get_stencil. */
coh_status coh_mg_links(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K, coh_buffer *L);
/* One colour (0 or 1) of red-black Gauss-Seidel on the finest level (float; links from K). */
coh_status coh_mg_smooth7(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K, coh_buffer *b,
                          coh_buffer *x, int colour, int m);
/* Finest level, float: out = r - A x (apply = 0; out may be r) or out = A x (apply = 1). */
coh_status coh_mg_residual7f(coh_ctx *ctx, const coh_diffusion_params *d, coh_buffer *K,
                             coh_buffer *r, coh_buffer *x, coh_buffer *out, int apply, int m);
/* Finest level, x wide: r = b - A x computed in the wide precision, stored as float. */
coh_status coh_mg_residual7w(coh_ctx *ctx, coh_diffusion_precision wide,
                             const coh_diffusion_params *d, coh_buffer *K, coh_buffer *b,
                             coh_buffer *x, coh_buffer *r, int m);
/* The black-box interpolation weights W of coarse level `coarse` (27 padded planes of it,
 * COH_MG_WEIGHT_PLANES; kernels/diffusion_mg_common.cl) from the stencil A of `fine` (the link
 * planes when fine is the finest level, seven = 1). */
coh_status coh_mg_interp(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                         coh_buffer *A, coh_buffer *W, int seven);
/* coarse = P^T fine, coarse being the level made from fine with coarse->coarsen and W its
 * interpolation weights. */
coh_status coh_mg_restrict(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                           coh_buffer *W, coh_buffer *fine_v, coh_buffer *coarse_v, int m);
/* fine = P coarse (add = 0) or fine += P coarse. */
coh_status coh_mg_prolong(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                          coh_buffer *W, coh_buffer *coarse_v, coh_buffer *fine_v, int add, int m);
/* One colour (0 or 1) of red-black hybrid Gauss-Seidel on a 27-point level: y = x with the
 * colour's nodes updated from x. */
coh_status coh_mg_smooth27rb(coh_ctx *ctx, const coh_mg_dims *l, coh_buffer *A, coh_buffer *r,
                             coh_buffer *x, coh_buffer *y, int colour, int m);
/* out = r - A x (apply = 0) or out = A x (apply = 1) on a 27-point level. */
coh_status coh_mg_residual27(coh_ctx *ctx, const coh_mg_dims *l, coh_buffer *A, coh_buffer *r,
                             coh_buffer *x, coh_buffer *out, int apply, int m);
/* Galerkin coarse operator of the level after the finest (from its link planes and the coarse
 * level's weights W; U = A (P 1) on the fine level, for the row sums) ... */
coh_status coh_mg_rap7(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                       coh_buffer *L, coh_buffer *W, coh_buffer *U, coh_buffer *Ac);
/* ... and of a level after a 27-point one. */
coh_status coh_mg_rap27(coh_ctx *ctx, const coh_mg_dims *fine, const coh_mg_dims *coarse,
                        coh_buffer *Af, coh_buffer *W, coh_buffer *U, coh_buffer *Ac);
/* x = inverse r on the coarsest level l (inverse: n*n doubles, or floats in float-float; n its
 * node count). */
coh_status coh_mg_coarsest(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                           coh_buffer *inverse, coh_buffer *r, coh_buffer *x, int m);
/* Whole-buffer vector ops over `count` values per right-hand side (padded lengths: the pads stay
 * zero); fill zeroes `count` values. */
coh_status coh_mg_fill(coh_ctx *ctx, size_t count, coh_buffer *x);
/* p = z + beta[rhs] p (p = z where beta is 0); beta holds m floats. */
coh_status coh_mg_xpby(coh_ctx *ctx, size_t count, coh_buffer *z, coh_buffer *beta, coh_buffer *p,
                       int m);
/* x (wide) += alpha[rhs] p (float); alpha holds m wide scalars (coh_mg_scalars). */
coh_status coh_mg_axpy_w(coh_ctx *ctx, coh_diffusion_precision wide, size_t count,
                         coh_buffer *alpha, coh_buffer *p, coh_buffer *x, int m);
/* result[rhs] = max |x| over `count` floats of each of m vectors (blocking); partials as for
 * coh_mg_dot. */
coh_status coh_mg_maxabs(coh_ctx *ctx, size_t count, coh_buffer *x, coh_buffer *partials,
                         double *result, int m);
/* Uploads m <= COH_MG_MAX_BATCH scalars: wide (doubles, or float pairs hi, lo) for axpy_w, or
 * floats (scalars_f) for xpby. */
coh_status coh_mg_scalars(coh_ctx *ctx, coh_diffusion_precision wide, const double *v, int m,
                          coh_buffer *out);
coh_status coh_mg_scalars_f(coh_ctx *ctx, const double *v, int m, coh_buffer *out);
/* result[rhs] = x . y, accumulated in the wide precision (blocking: reads the partial sums
 * back); partials holds m COH_MG_DOT_ITEMS doubles. */
coh_status coh_mg_dot(coh_ctx *ctx, coh_diffusion_precision wide, size_t count, coh_buffer *x,
                      coh_buffer *y, coh_buffer *partials, double *result, int m);

/* Volume `volume` of a caller's unpadded float volumes into block `block` of level l's padded
 * layout (float, or wide with to_wide; zero writes zeros instead of the input), times `scale` (a
 * power of two; float and float-float only, a double block takes 1), and a padded wide block back
 * out into a volume, times `scale` (float-float only). */
coh_status coh_mg_pack(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                       coh_buffer *in, int volume, coh_buffer *out, int block, int to_wide,
                       int zero, float scale);
coh_status coh_mg_unpack(coh_ctx *ctx, coh_diffusion_precision wide, const coh_mg_dims *l,
                         coh_buffer *in, int block, coh_buffer *out, int volume, float scale);

/* The byte meter: while started, every op above adds the bytes of its byte model (each array
 * read or written once, neighbours from cache; docs/diffusion-solver.md) to *bytes. */
void coh_mg_meter_start(size_t *bytes);
void coh_mg_meter_stop(void);

/* Coarse node count along an axis of n fine nodes (the even nodes and the last). */
int coh_mg_coarse_count(int n);

/* ---- cpu-ref twins (same arguments as the ops' kernels) ---- */
coh_status coh_mg_excess_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_links_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_smooth7_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_residual7f_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_residual7d_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_interp7_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_interp27_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_interp7v_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_interp27v_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_restrict_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_prolong_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_smooth27rb_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_residual27_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_fill_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_maxabs_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_xpby_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_axpy_d_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_dot_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_coarsest_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_rap7_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_rap27_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_rap7v_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_rap27v_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_pack_f_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_pack_d_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_unpack_d_ref(const coh_arg *args, const coh_range *range);
/* The float-float ops' twins: in double, except the float excess (its float operations). */
coh_status coh_mg_excess_f_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_residual7ff_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_axpy_ff_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_dot_ff_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_coarsest_f_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_pack_ff_ref(const coh_arg *args, const coh_range *range);
coh_status coh_mg_unpack_ff_ref(const coh_arg *args, const coh_range *range);

/* The kernels' axis helpers (kernels/diffusion_mg_common.cl, tools/gen_mg_rap.py), for the
 * twins. */
/* The fine node of coarse index I; what fine node f(I) + a is to I along one axis (0 another
 * node's or outside, 1 the coarse node itself, 2 interpolated); a fine node's parents. */
int coh_mg_fine_of_ref(int I, int n, int coarsen);
/* The leading coarse x indices that the x-vectorised set-up kernels take (kernels'
 * coh_mg_regular; they take every y and z): all of an odd coarsened axis, all but the last two
 * of an even one, none of an axis not coarsened. */
int coh_mg_regular_count(int n, int m, int coarsen);
int coh_mg_axis_state_ref(int I, int a, int n, int coarsen);
void coh_mg_parents_ref(int i, int n, int coarsen, int *lo, int *hi, int *a_lo, int *a_hi);

/* ---- the plan ---- */

typedef struct coh_mg_channel {
  coh_buffer *stencil[COH_MG_MAX_LEVELS]; /* level 0: K (kappa, excess); 1..L: 27-point */
  coh_buffer *weights[COH_MG_MAX_LEVELS]; /* levels 1..L: P from the level above, 27 planes */
  coh_buffer *inverse; /* the coarsest level's A^-1, double (float in float-float) */
} coh_mg_channel;

struct coh_diffusion_plan {
  coh_ctx *ctx;
  coh_grid grid;
  double C;
  coh_diffusion_params params;  /* finest level */
  coh_diffusion_precision wide; /* of phi and its residual: DOUBLE or FLOAT_FLOAT */
  int channels;
  int levels; /* level 0 is the finest; levels - 1 the coarsest */
  coh_mg_dims level[COH_MG_MAX_LEVELS];
  double spacing[COH_MG_MAX_LEVELS][3]; /* mean spacing, for the coarsening decision */
  coh_mg_channel channel[3];
  /* Work buffers, shared by the channels (solved one after another). */
  coh_buffer *phi;   /* finest, wide (double, or two float planes) */
  coh_buffer *b, *r; /* finest, float */
  coh_buffer *e;     /* finest: the float correction (V-cycles) or PCG's z */
  coh_buffer *p;     /* PCG's search direction, created on first use */
  coh_buffer *x[COH_MG_MAX_LEVELS], *rhs[COH_MG_MAX_LEVELS]; /* levels >= 1, float */
  coh_buffer *partials;                                      /* dot products */
  coh_buffer *alpha, *beta; /* per right-hand side scalars of axpy_w and xpby */
  int batch;                /* right-hand sides per launch: the work buffers hold this many */
  double setup_seconds, build_seconds;
  size_t device_bytes;
};

/* plan_coarsest.c: the dense inverse of the coarsest level of channel c, from its stencil on the
 * device (the link planes `links` when the finest level is the coarsest), uploaded as
 * channel->inverse. */
coh_status coh_mg_coarsest_inverse(coh_diffusion_plan *plan, int c, coh_buffer *links);

/* Adds a buffer's size to the plan's device bytes (after a successful create). */
coh_status coh_mg_plan_buffer(coh_diffusion_plan *plan, size_t bytes, coh_buffer **out);

#endif
