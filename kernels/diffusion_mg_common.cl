/* Shared by the multigrid kernels (included, not a program of its own): the padded layout, the
 * stencil layouts and the 1D interpolation weights of the coarsening.
 *
 * The finest level's stencil K is 2 planes: kappa_p and the diagonal excess
 * e_p = (boundary area)/(2C) + mu_p V_p, so that (A x)_p = sum_q g_pq (x_p - x_q) + e_p x_p with
 * the link weights g_pq = (a_pq / h) harmonic(kappa_p, kappa_q) computed where they are used
 * (include/coh/diffusion.h; 8 bytes per node instead of 16 for stored links). The setup's
 * interpolation weights and Galerkin product read the links as 4 planes (op mg_links: g to +x,
 * +y, +z, 0 where there is none, and e), a temporary.
 *
 * Coarse stencils (27-point, symmetric) are 14 planes: planes 0..12 hold the entries a(p, p+D)
 * for the 13 "upper" offsets D as bfloat16 (ushort: the upper half of the float, rounded to
 * nearest even; 2^-9 relative), plane 13 the row sum s_p = sum_q a(p, q) as float, at float index
 * COH_MG_ROWSUM_AT(plane) of the same buffer (30 bytes per node instead of 56). With
 * t = (dx+1) + 3 (dy+1) + 9 (dz+1), upper offsets are t > 13 (plane t - 14); a lower offset
 * (t < 13) is read at the neighbour p+D from plane 12 - t, since a(p, p+D) = a(p+D, p). The
 * diagonal is a(p, p) = s_p - sum_{q != p} a(p, q) of the stored (rounded) entries: storing the
 * row sum keeps the small absorption and boundary terms exact where the diagonal nearly cancels
 * the off-diagonals, and the rounding changes the operator by a symmetric zero-row-sum term of
 * relative size 2^-9, which leaves the near-null space (constants) exact.
 *
 * Every level's arrays are padded: a volume of n = nx*ny*nz values is stored at offset
 * COH_MG_PAD(nx, ny) = 2 (nx ny + nx + 1) + 16 of a buffer of n + 2 COH_MG_PAD values, the pads
 * zero. Stencil reads at offsets up to 2 nodes in each axis (and the 16-node vectors of
 * mg_smooth7, up to 15 nodes past a row, one plane away) then stay in bounds, and a neighbour
 * outside the grid is
 * either a pad or a wrapped node whose coefficient toward this node is stored as 0, so the
 * kernels need no boundary branches (which keeps them vectorizable on CPU devices). Stencils
 * store one padded plane after another.
 *
 * Coarsening along an axis of n fine nodes keeps the even nodes and the last one: coarse node I
 * sits on fine node f(I) = min(2I, n-1); a fine node that is odd and not the last is
 * interpolated. An axis that is not coarsened keeps every node.
 *
 * Interpolation is operator-dependent (black-box, Dendy 1982; tools/gen_mg_rap.py): column I
 * of P is stored as 27 padded planes of the coarse level, W_I[t] = P(f(I) + a, I) with * t = (ax+1)
 * + 3 (ay+1) + 9 (az+1), in 8-bit fixed point: w = k 2^-7 (k = 128 is 1). Weights of nodes
 * outside the grid and in the pads are zero. */
#ifndef COH_DIFFUSION_MG_COMMON_CL
#define COH_DIFFUSION_MG_COMMON_CL

#define COH_MG_PAD(nx, ny) (2 * ((nx) * (ny) + (nx) + 1) + 16)

/* The fine node a coarse index sits on. */
static int coh_mg_fine_of(int I, int n, int coarsen) { return coarsen ? min(2 * I, n - 1) : I; }

/* The one or two coarse parents of fine index i and its offsets from their fine nodes (hi == lo
 * and offset 0 when the fine node is a coarse node or the axis is not coarsened). */
static void coh_mg_parents(int i, int n, int coarsen, int *lo, int *hi, int *a_lo, int *a_hi) {
  if (!coarsen) {
    *lo = *hi = i;
    *a_lo = *a_hi = 0;
  } else if ((i & 1) == 0 || i == n - 1) {
    *lo = *hi = (i + 1) / 2;
    *a_lo = *a_hi = 0;
  } else {
    *lo = i / 2;
    *hi = *lo + 1;
    *a_lo = 1;
    *a_hi = -1;
  }
}

/* The finest level's links from K: factor * harmonic(a, b) = factor (2 (a b)) / (a + b), in float,
 * factor = (cross-section / spacing) of the link, 0 where a + b is 0 (lanes past a row). Every
 * kernel that uses the links (mg_links, mg_smooth7, mg_residual7f, mg_residual7d) and their
 * twins evaluate exactly these float operations (no sums after products: nothing to contract),
 * so all see bit for bit the same matrix; 2 (a b) is symmetric in a and b, so a link computed
 * from either end is the same float. */
static float coh_mg_link1(float factor, float a, float b) {
  const float s = a + b;
  return s > 0.0f ? factor * (2.0f * (a * b) / s) : 0.0f;
}
static float8 coh_mg_link8(float8 factor, float8 a, float8 b) {
  const float8 s = a + b;
  return select((float8)(0.0f), factor * (2.0f * (a * b) / s), s > 0.0f);
}
/* The half-cell weight of index i on an axis of n nodes. */
static float coh_mg_halfw(int i, int n) { return (i == 0 || i == n - 1) ? 0.5f : 1.0f; }

/* The links g0..g5 (-x, +x, -y, +y, -z, +z) of the 8 finest nodes from i0 in row (j, k) at padded
 * index p, 0 toward a missing neighbour; the +x links are the -x links shifted by a lane, and one
 * more. Needs K, nx, ny, nz, hx, hy, hz, i0, j, k, p, sy, sz. */
#define COH_MG_LINKS7                                                                              \
  const int8 i_ = (int8)(0, 1, 2, 3, 4, 5, 6, 7) + i0;                                             \
  const float8 wi = select((float8)(1.0f), (float8)(0.5f), (i_ == 0) | (i_ == nx - 1));            \
  const float wj = coh_mg_halfw(j, ny), wk = coh_mg_halfw(k, nz);                                  \
  const float8 fx = (float8)(hy * hz / hx * (wj * wk)), fy = hx * hz / hy * (wi * wk),             \
               fz = hx * hy / hz * (wi * wj), zero = (float8)(0.0f), kp = vload8(0, K + p);        \
  const float8 gx = coh_mg_link8(fx, vload8(0, K + p - 1), kp);                                    \
  const float gl = coh_mg_link1(fx.s0, kp.s7, K[p + 8]);                                           \
  const float8 g0 = select(zero, gx, i_ > 0);                                                      \
  const float8 g1 = select(zero, (float8)(gx.s1234, gx.s567, gl), i_ < nx - 1);                    \
  const float8 g2 = j > 0 ? coh_mg_link8(fy, vload8(0, K + p - sy), kp) : zero;                    \
  const float8 g3 = j < ny - 1 ? coh_mg_link8(fy, kp, vload8(0, K + p + sy)) : zero;               \
  const float8 g4 = k > 0 ? coh_mg_link8(fz, vload8(0, K + p - sz), kp) : zero;                    \
  const float8 g5 = k < nz - 1 ? coh_mg_link8(fz, kp, vload8(0, K + p + sz)) : zero;

/* Batched launches: the z range of a level's kernel covers nz * m nodes for m right-hand sides,
 * whose vectors follow one another in their buffers (one padded volume each); stencils and
 * weights are shared. Declares the z index k and the right-hand side rhs. */
#define COH_MG_BATCH(k, rhs, nz)                                                                   \
  const int k = (int)get_global_id(2) % (nz), rhs = (int)get_global_id(2) / (nz);

/* Stores the lanes of v that lie inside the row (i0 + lane < nx). */
static void coh_mg_store_row(__global float *y, int p, int i0, int nx, float8 v) {
  if (i0 + 8 <= nx) {
    vstore8(v, 0, y + p);
  } else {
    float t[8];
    vstore8(v, 0, t);
    for (int l = 0; l < nx - i0; l++)
      y[p + l] = t[l];
  }
}

/* Coarse stencil entries: bfloat16 loads and the rounding store, and the row-sum plane. */
#define COH_MG_ROWSUM_AT(plane) ((13 * (plane) + 1) / 2)
static float coh_mg_bload(__global const ushort *A, int i) { return as_float((uint)A[i] << 16); }
static float8 coh_mg_bload8(__global const ushort *A) {
  return as_float8(convert_uint8(vload8(0, A)) << 16);
}
static ushort coh_mg_bf16_of(float v) {
  const uint b = as_uint(v);
  return (ushort)((b + 0x7FFFu + ((b >> 16) & 1u)) >> 16);
}

/* The smallest collapsed coupling the interpolation weights use (tools/gen_mg_rap.py). */
#define COH_MG_MIN_COUPLING 1e-30f

/* Weight plane of offset (ax, ay, az) in {-1, 0, 1}^3. */
#define COH_MG_WT(ax, ay, az) (((ax) + 1) + 3 * ((ay) + 1) + 9 * ((az) + 1))

/* The weights' fixed point: w = k COH_MG_WSCALE, stored as k = rte(w / COH_MG_WSCALE). */
#define COH_MG_WSCALE 0x1p-7f
#define COH_MG_WONE 128
static float coh_mg_wload(__global const uchar *W, int i) {
  return convert_float(W[i]) * COH_MG_WSCALE;
}
static float8 coh_mg_wload8(__global const uchar *W) {
  return convert_float8(vload8(0, W)) * COH_MG_WSCALE;
}

/* W_J[b] at the coarse padded index q of J, 0 when b lies outside {-1, 0, 1}^3 (the Galerkin
 * kernels pass an out-of-range b for a J outside the coarse grid). */
static float coh_mg_wget(__global const uchar *W, int planec, int q, int bx, int by, int bz) {
  return (abs(bx) <= 1 && abs(by) <= 1 && abs(bz) <= 1)
             ? coh_mg_wload(W, COH_MG_WT(bx, by, bz) * planec + q)
             : 0.0f;
}

/* The x-vectorised set-up kernels (tools/gen_mg_rap.py): 16 consecutive coarse x nodes per work
 * item. coh_mg_regular is the count of leading coarse x indices whose fine node and whose
 * neighbours' fine nodes are exactly 2 I: all of an odd axis, all but the last two of an even one
 * (its last coarse node sits on the odd fine node n - 1); 0 for an axis not coarsened (the generic
 * kernels do those levels). */
#define COH_MG_LANES16 ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
static int coh_mg_regular(int n, int m, int coarsen) { return coarsen ? ((n & 1) ? m : m - 2) : 0; }
/* Fine values at p, p + 2, ..., p + 30 (the fine nodes of 16 coarse nodes). */
static float16 coh_mg_even16(__global const float *p) {
  const float16 a = vload16(0, p), b = vload16(0, p + 16);
  return (float16)(a.even, b.even);
}
static float16 coh_mg_beven16(__global const ushort *p) {
  const ushort16 a = vload16(0, p), b = vload16(0, p + 16);
  return as_float16(convert_uint16((ushort16)(a.even, b.even)) << 16);
}
static float16 coh_mg_wload16(__global const uchar *W) {
  return convert_float16(vload16(0, W)) * COH_MG_WSCALE;
}
/* W_J[b] of 16 x-consecutive J from the coarse padded index q, 0 when b lies outside
 * {-1, 0, 1}^3 (by and bz are the same for all lanes: a uniform branch). */
static float16 coh_mg_wget16(__global const uchar *W, int planec, int q, int bx, int by, int bz) {
  return (abs(bx) <= 1 && abs(by) <= 1 && abs(bz) <= 1)
             ? coh_mg_wload16(W + COH_MG_WT(bx, by, bz) * planec + q)
             : (float16)(0.0f);
}
/* Stores of the lanes of a regular row (I0 + lane < end). */
static void coh_mg_wstore16(__global uchar *p, int I0, int end, uchar16 v) {
  if (I0 + 16 <= end) {
    vstore16(v, 0, p);
  } else {
    uchar t[16];
    vstore16(v, 0, t);
    for (int l = 0; l < end - I0; l++)
      p[l] = t[l];
  }
}
static void coh_mg_bstore16(__global ushort *p, int I0, int end, float16 v) {
  const uint16 b = as_uint16(v);
  const ushort16 h = convert_ushort16((b + 0x7FFFu + ((b >> 16) & 1u)) >> 16);
  if (I0 + 16 <= end) {
    vstore16(h, 0, p);
  } else {
    ushort t[16];
    vstore16(h, 0, t);
    for (int l = 0; l < end - I0; l++)
      p[l] = t[l];
  }
}
static void coh_mg_fstore16(__global float *p, int I0, int end, float16 v) {
  if (I0 + 16 <= end) {
    vstore16(v, 0, p);
  } else {
    float t[16];
    vstore16(v, 0, t);
    for (int l = 0; l < end - I0; l++)
      p[l] = t[l];
  }
}

#endif
