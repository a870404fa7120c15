/* Multigrid kernels in float32: the correction cycles (docs/diffusion-solver.md). Layouts (padded
 * volumes, the finest level's link planes, coarse 27-point planes) in diffusion_mg_common.cl.
 * Every kernel has a cpu-ref twin in host/diffusion/multigrid_ref.c. Work items past the grid
 * return. */
#include "diffusion_mg_common.cl"

/* The finest-level and coarse-level stencil kernels work on 8 consecutive x nodes per work item
 * with explicit float8 vectors (CPU compilers vectorize those directly; stride-free loads).
 * A vector may run past the end of its row: those lanes read pads or the next row (finite values,
 * never used) and are not stored. Range: (ceil(nx / 8), ny, nz), rounded up. */
#define COH_MG_LANES ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
#define COH_MG_LD(a, o) vload8(0, (a) + (o))
#define COH_MG_BLD(a, o) coh_mg_bload8((a) + (o))

#define COH_MG_ROW7                                                                                \
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;     \
  const int p = pad + i0 + sy * j + sz * k;                                                        \
  COH_MG_LINKS7                                                                                    \
  const float8 diag = ((g0 + g1) + (g2 + g3)) + ((g4 + g5) + COH_MG_LD(K, plane + p));
/* sum_q g_pq x_q of the row (after COH_MG_ROW7). */
#define COH_MG_OFF7(x)                                                                             \
  (g0 * COH_MG_LD(x, p - 1) + g1 * COH_MG_LD(x, p + 1) + g2 * COH_MG_LD(x, p - sy) +               \
   g3 * COH_MG_LD(x, p + sy) + g4 * COH_MG_LD(x, p - sz) + g5 * COH_MG_LD(x, p + sz))

/* The 4 link planes of the finest level from K (the form the setup's interpolation weights,
 * Galerkin product and dense coarsest solve read, and coh_diffusion_plan_get_stencil exports): g
 * to +x, +y, +z (coh_mg_link1; 0 on the last node of the axis) and the excess copied. This is the
 * plan's matrix; the stencil kernels compute the same floats where they use them. Range: (nx, ny,
 * nz), rounded up. */
__kernel void coh_mg_links(__global const float *K, __global float *L, int nx, int ny, int nz,
                           float hx, float hy, float hz) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i >= nx) return;
  const int sy = nx, sz = nx * ny, pad = COH_MG_PAD(nx, ny), plane = sz * nz + 2 * pad;
  const int p = pad + i + sy * j + sz * k;
  const float wi = coh_mg_halfw(i, nx), wj = coh_mg_halfw(j, ny), wk = coh_mg_halfw(k, nz);
  const float kp = K[p];
  L[p] = i < nx - 1 ? coh_mg_link1(hy * hz / hx * (wj * wk), kp, K[p + 1]) : 0.0f;
  L[plane + p] = j < ny - 1 ? coh_mg_link1(hx * hz / hy * (wi * wk), kp, K[p + sy]) : 0.0f;
  L[2 * plane + p] = k < nz - 1 ? coh_mg_link1(hx * hy / hz * (wi * wj), kp, K[p + sz]) : 0.0f;
  L[3 * plane + p] = K[plane + p];
}

/* The 8 nodes of a 16-node vector v that a colour updates: the even ones (i0 + 2m) when odd is
 * 0. */
#define COH_MG_PICK(v) (odd ? (v).odd : (v).even)

/* The values left and right of those 8 nodes (odd as in COH_MG_PICK): from the vector v at the
 * row segment's start and the one value before it (before) or after it (after). */
static float8 coh_mg_left16(float16 v, float before, int odd) {
  return odd ? v.even : (float8)(before, v.s1, v.s3, v.s5, v.s7, v.s9, v.sb, v.sd);
}
static float8 coh_mg_right16(float16 v, float after, int odd) {
  return odd ? (float8)(v.s2, v.s4, v.s6, v.s8, v.sa, v.sc, v.se, after) : v.odd;
}

/* One colour of red-black Gauss-Seidel on the finest level, for nodes with (i+j+k) % 2 ==
 * colour: x_p = (b_p + sum_q g_pq x_q) / (sum_q g_pq + e_p), 16 consecutive x nodes per work item,
 * of which the colour's 8 (i0 is even: the even or the odd ones) are computed as one float8: their
 * -x and +x links from the 16 kappas and one more on each side, -y, +y, -z, +z from the picked
 * lanes of the neighbouring rows; the other colour's nodes are written back unchanged (no work
 * item updates them in this pass). Each node's arithmetic is that of COH_MG_LINKS7 (the same
 * floats in the same order as mg_links and the residuals). Range: (ceil(nx / 16), ny, nz),
 * rounded up; the 16-node loads may run 15 nodes past a row (the pads of COH_MG_PAD cover it). */
__kernel void coh_mg_smooth7(__global const float *K, __global const float *b, __global float *x,
                             int nx, int ny, int nz, float hx, float hy, float hz, int colour,
                             int m) {
  const int i0 = 16 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;
  const int p = pad + i0 + sy * j + sz * k, odd = (j + k + colour) & 1;
  const int8 i8 = (int8)(0, 2, 4, 6, 8, 10, 12, 14) + (i0 + odd); /* the colour's nodes */
  const float8 wi = select((float8)(1.0f), (float8)(0.5f), (i8 == 0) | (i8 == nx - 1));
  const float wj = coh_mg_halfw(j, ny), wk = coh_mg_halfw(k, nz);
  const float8 fx = (float8)(hy * hz / hx * (wj * wk)), fy = hx * hz / hy * (wi * wk),
               fz = hx * hy / hz * (wi * wj), zero = (float8)(0.0f);
  const float16 k16 = vload16(0, K + p);
  const float8 kp = COH_MG_PICK(k16);
  /* the kappas left and right of the colour's nodes */
  const float8 kl = coh_mg_left16(k16, K[p - 1], odd), kr = coh_mg_right16(k16, K[p + 16], odd);
  const float8 g0 = select(zero, coh_mg_link8(fx, kl, kp), i8 > 0);
  const float8 g1 = select(zero, coh_mg_link8(fx, kp, kr), i8 < nx - 1);
  const float8 g2 = j > 0 ? coh_mg_link8(fy, COH_MG_PICK(vload16(0, K + p - sy)), kp) : zero;
  const float8 g3 = j < ny - 1 ? coh_mg_link8(fy, kp, COH_MG_PICK(vload16(0, K + p + sy))) : zero;
  const float8 g4 = k > 0 ? coh_mg_link8(fz, COH_MG_PICK(vload16(0, K + p - sz)), kp) : zero;
  const float8 g5 = k < nz - 1 ? coh_mg_link8(fz, kp, COH_MG_PICK(vload16(0, K + p + sz))) : zero;
  const float8 diag =
      ((g0 + g1) + (g2 + g3)) + ((g4 + g5) + COH_MG_PICK(vload16(0, K + plane + p)));
  /* The links serve every right-hand side of the batch (their vectors one plane apart). */
  for (int rhs = 0; rhs < m; rhs++, b += plane, x += plane) {
    /* The x neighbours along x come from the row's own vector and one value on each side, not
     * from vectors at p - 1 and p + 1: a load at p - 1 overlaps the previous work item's store in
     * part, which CPUs cannot forward (a stall per vector). */
    const float16 xv = vload16(0, x + p);
    const float8 xl = coh_mg_left16(xv, x[p - 1], odd), xr = coh_mg_right16(xv, x[p + 16], odd);
    const float8 off = xl * g0 + xr * g1 + COH_MG_PICK(vload16(0, x + p - sy)) * g2 +
                       COH_MG_PICK(vload16(0, x + p + sy)) * g3 +
                       COH_MG_PICK(vload16(0, x + p - sz)) * g4 +
                       COH_MG_PICK(vload16(0, x + p + sz)) * g5;
    const float8 v = (COH_MG_PICK(vload16(0, b + p)) + off) / diag;
    float16 out = xv;
    if (odd)
      out.odd = v;
    else
      out.even = v;
    coh_mg_store_row(x, p, i0, nx, out.lo);
    coh_mg_store_row(x, p + 8, i0 + 8, nx, out.hi);
  }
}

/* apply 0: out = r - A x; apply 1: out = A x (r not read). out may be r itself. */
__kernel void coh_mg_residual7f(__global const float *K, __global const float *r,
                                __global const float *x, __global float *out, int nx, int ny,
                                int nz, float hx, float hy, float hz, int apply, int m) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  COH_MG_ROW7
  for (int rhs = 0; rhs < m; rhs++, r += plane, x += plane, out += plane) {
    const float8 ax = diag * COH_MG_LD(x, p) - COH_MG_OFF7(x);
    coh_mg_store_row(out, p, i0, nx, apply ? ax : COH_MG_LD(r, p) - ax);
  }
}

/* coarse = P^T fine for an x-coarsened level, 8 coarse x nodes per work item: the fine row from
 * 2 I0 - 1 is loaded as one float16 and split into the left (2I-1), centre (2I) and right
 * (2I+1) neighbours of each coarse node, weighted by W_I[-1|0|+1, b, c] (float8 loads). The
 * last coarse node of an even axis sits on 2I - 1 (its only fine node with a weight).
 * Range: (ceil(mx / 8), my, mz), rounded up. */
__kernel void coh_mg_restrict_x2(__global const float *fine, __global const uchar *W,
                                 __global float *coarse, int nx, int ny, int nz, int mx, int my,
                                 int mz, int cx, int cy, int cz) {
  const int I0 = 8 * (int)get_global_id(0), J = (int)get_global_id(1);
  COH_MG_BATCH(K, rhs, mz)
  if (I0 >= mx || J >= my) return;
  (void)cx;
  fine += rhs * (nx * ny * nz + 2 * COH_MG_PAD(nx, ny));
  coarse += rhs * (mx * my * mz + 2 * COH_MG_PAD(mx, my));
  const int fy = coh_mg_fine_of(J, ny, cy), fz = coh_mg_fine_of(K, nz, cz);
  const int sy = nx, sz = nx * ny, planec = mx * my * mz + 2 * COH_MG_PAD(mx, my);
  const int q = COH_MG_PAD(mx, my) + I0 + mx * (J + my * K);
  const int8 last = (COH_MG_LANES + I0 == mx - 1) & (int8)((nx & 1) ? 0 : -1);
  float8 sum = (float8)(0.0f);
  for (int c = -1; c <= 1; c++)
    for (int b = -1; b <= 1; b++) {
      const int row = COH_MG_PAD(nx, ny) + 2 * I0 - 1 + sy * (fy + b) + sz * (fz + c);
      const float16 v = vload16(0, fine + row);
      const float8 right = (float8)(v.s2, v.s4, v.s6, v.s8, v.sa, v.sc, v.se, fine[row + 16]);
      const float8 centre = select(v.odd, v.even, last);
      __global const uchar *w = W + COH_MG_WT(0, b, c) * planec + q;
      sum += (coh_mg_wload8(w - planec) * v.even + coh_mg_wload8(w) * centre) +
             coh_mg_wload8(w + planec) * right;
    }
  coh_mg_store_row(coarse, q, I0, mx, sum);
}

/* fine = P coarse (mode 0) or fine += P coarse (mode 1) for an x-coarsened level, 16 fine x
 * nodes (from 9 coarse ones) per work item: even fine nodes are coarse nodes (W_I[0, ., .]), odd
 * ones take W_I[+1, ., .] from the left parent and W_{I+1}[-1, ., .] from the right, and the odd
 * last node of an even axis is the last coarse node's (W[0, ., .]). Range: (ceil(nx / 16), ny,
 * nz), rounded up. */
__kernel void coh_mg_prolong_x2(__global const float *coarse, __global const uchar *W,
                                __global float *fine, int nx, int ny, int nz, int mx, int my,
                                int mz, int cx, int cy, int cz, int mode) {
  const int g = (int)get_global_id(0), j = (int)get_global_id(1);
  COH_MG_BATCH(k, rhs, nz)
  const int I0 = 8 * g, i0 = 16 * g;
  if (i0 >= nx || j >= ny) return;
  (void)cx;
  fine += rhs * (nx * ny * nz + 2 * COH_MG_PAD(nx, ny));
  coarse += rhs * (mx * my * mz + 2 * COH_MG_PAD(mx, my));
  int yl, yh, zl, zh, ayl, ayh, azl, azh;
  coh_mg_parents(j, ny, cy, &yl, &yh, &ayl, &ayh);
  coh_mg_parents(k, nz, cz, &zl, &zh, &azl, &azh);
  const int base = COH_MG_PAD(mx, my) + I0, sy = mx, sz = mx * my;
  const int planec = mx * my * mz + 2 * COH_MG_PAD(mx, my);
  const int8 last = (i0 + 2 * COH_MG_LANES + 1) == nx - 1;
  float8 even = (float8)(0.0f), odd = (float8)(0.0f);
  for (int c = 0; c < 2; c++)
    for (int b = 0; b < 2; b++) {
      if ((c && zh == zl) || (b && yh == yl)) continue;
      const int r = base + sy * (b ? yh : yl) + sz * (c ? zh : zl);
      const int ay = b ? ayh : ayl, az = c ? azh : azl;
      __global const uchar *w = W + COH_MG_WT(0, ay, az) * planec + r;
      const float8 cv = vload8(0, coarse + r), cn = vload8(0, coarse + r + 1);
      even += coh_mg_wload8(w) * cv;
      odd += select(coh_mg_wload8(w + planec) * cv + coh_mg_wload8(w - planec + 1) * cn,
                    coh_mg_wload8(w + 1) * cn, last);
    }
  float16 v = (float16)(even.s0, odd.s0, even.s1, odd.s1, even.s2, odd.s2, even.s3, odd.s3, even.s4,
                        odd.s4, even.s5, odd.s5, even.s6, odd.s6, even.s7, odd.s7);
  const int p = COH_MG_PAD(nx, ny) + i0 + nx * (j + ny * k);
  if (i0 + 16 <= nx) {
    if (mode) v += vload16(0, fine + p);
    vstore16(v, 0, fine + p);
  } else {
    float t[16];
    vstore16(v, 0, t);
    for (int l = 0; l < nx - i0; l++)
      fine[p + l] = mode ? fine[p + l] + t[l] : t[l];
  }
}

/* coarse = P^T fine with the black-box weights W of the coarse level (27 planes,
 * diffusion_mg_common.cl): coarse_I = sum_a W_I[a] fine[f(I) + a]; the nodes outside the grid
 * (pads or wrapped nodes, finite) have zero weight. Range: coarse dims. */
__kernel void coh_mg_restrict(__global const float *fine, __global const uchar *W,
                              __global float *coarse, int nx, int ny, int nz, int mx, int my,
                              int mz, int cx, int cy, int cz) {
  const int I = (int)get_global_id(0), J = (int)get_global_id(1);
  COH_MG_BATCH(K, rhs, mz)
  if (I >= mx) return;
  fine += rhs * (nx * ny * nz + 2 * COH_MG_PAD(nx, ny));
  coarse += rhs * (mx * my * mz + 2 * COH_MG_PAD(mx, my));
  const int sy = nx, sz = nx * ny;
  const int planec = mx * my * mz + 2 * COH_MG_PAD(mx, my);
  const int q = COH_MG_PAD(mx, my) + I + mx * (J + my * K);
  const int base = COH_MG_PAD(nx, ny) + coh_mg_fine_of(I, nx, cx) + sy * coh_mg_fine_of(J, ny, cy) +
                   sz * coh_mg_fine_of(K, nz, cz);
  float sum = 0.0f;
  for (int c = -1; c <= 1; c++) {
    float plane_sum = 0.0f;
    for (int b = -1; b <= 1; b++) {
      const int row = base + b * sy + c * sz, t = COH_MG_WT(0, b, c) * planec + q;
      plane_sum += (coh_mg_wload(W, t - planec) * fine[row - 1] + coh_mg_wload(W, t) * fine[row]) +
                   coh_mg_wload(W, t + planec) * fine[row + 1];
    }
    sum += plane_sum;
  }
  coarse[q] = sum;
}

/* fine = P coarse (mode 0) or fine += P coarse (mode 1): each fine node from its up to 8 coarse
 * parents with their weights toward it. Range: fine dims. */
__kernel void coh_mg_prolong(__global const float *coarse, __global const uchar *W,
                             __global float *fine, int nx, int ny, int nz, int mx, int my, int mz,
                             int cx, int cy, int cz, int mode) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1);
  COH_MG_BATCH(k, rhs, nz)
  if (i >= nx) return;
  fine += rhs * (nx * ny * nz + 2 * COH_MG_PAD(nx, ny));
  coarse += rhs * (mx * my * mz + 2 * COH_MG_PAD(mx, my));
  int xl, xh, yl, yh, zl, zh, axl, axh, ayl, ayh, azl, azh;
  coh_mg_parents(i, nx, cx, &xl, &xh, &axl, &axh);
  coh_mg_parents(j, ny, cy, &yl, &yh, &ayl, &ayh);
  coh_mg_parents(k, nz, cz, &zl, &zh, &azl, &azh);
  const int base = COH_MG_PAD(mx, my), sy = mx, sz = mx * my;
  const int planec = mx * my * mz + 2 * base;
  /* Duplicate parents (hi == lo) are counted once: their second weight is taken as 0. */
  const float dx = xh != xl, dy = yh != yl, dz = zh != zl;
  float v = 0.0f;
  for (int c = 0; c < 2; c++) {
    const int Z = c ? zh : zl, az = c ? azh : azl;
    const float fz = c ? dz : 1.0f;
    for (int b = 0; b < 2; b++) {
      const int Y = b ? yh : yl, ay = b ? ayh : ayl;
      const float fyz = fz * (b ? dy : 1.0f);
      const int ql = base + xl + sy * Y + sz * Z, qh = base + xh + sy * Y + sz * Z;
      const float lo = coh_mg_wload(W, COH_MG_WT(axl, ay, az) * planec + ql) * coarse[ql];
      const float hi = coh_mg_wload(W, COH_MG_WT(axh, ay, az) * planec + qh) * coarse[qh];
      v += fyz * (lo + dx * hi);
    }
  }
  const int p = COH_MG_PAD(nx, ny) + i + nx * (j + ny * k);
  fine[p] = mode ? fine[p] + v : v;
}

/* Sums over the 26 neighbours of a(p,q) and a(p,q) x_q for 8 nodes of a coarse 27-point level,
 * unrolled (a loop here keeps CPU compilers from vectorizing). */
#define COH_MG_TERM27(coef, off)                                                                   \
  {                                                                                                \
    const float8 a_ = (coef);                                                                      \
    asum += a_;                                                                                    \
    ax += a_ * COH_MG_LD(x, p + (off));                                                            \
  }
#define COH_MG_ROW27                                                                               \
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;     \
  const int p = pad + i0 + sy * j + sz * k;                                                        \
  float8 asum = (float8)(0.0f), ax = (float8)(0.0f);                                               \
  COH_MG_TERM27(COH_MG_BLD(A, 12 * plane + p + (-1 - sy - sz)), -1 - sy - sz)                      \
  COH_MG_TERM27(COH_MG_BLD(A, 11 * plane + p + (-sy - sz)), -sy - sz)                              \
  COH_MG_TERM27(COH_MG_BLD(A, 10 * plane + p + (1 - sy - sz)), 1 - sy - sz)                        \
  COH_MG_TERM27(COH_MG_BLD(A, 9 * plane + p + (-1 - sz)), -1 - sz)                                 \
  COH_MG_TERM27(COH_MG_BLD(A, 8 * plane + p + (-sz)), -sz)                                         \
  COH_MG_TERM27(COH_MG_BLD(A, 7 * plane + p + (1 - sz)), 1 - sz)                                   \
  COH_MG_TERM27(COH_MG_BLD(A, 6 * plane + p + (-1 + sy - sz)), -1 + sy - sz)                       \
  COH_MG_TERM27(COH_MG_BLD(A, 5 * plane + p + (sy - sz)), sy - sz)                                 \
  COH_MG_TERM27(COH_MG_BLD(A, 4 * plane + p + (1 + sy - sz)), 1 + sy - sz)                         \
  COH_MG_TERM27(COH_MG_BLD(A, 3 * plane + p + (-1 - sy)), -1 - sy)                                 \
  COH_MG_TERM27(COH_MG_BLD(A, 2 * plane + p + (-sy)), -sy)                                         \
  COH_MG_TERM27(COH_MG_BLD(A, 1 * plane + p + (1 - sy)), 1 - sy)                                   \
  COH_MG_TERM27(COH_MG_BLD(A, 0 * plane + p + (-1)), -1)                                           \
  COH_MG_TERM27(COH_MG_BLD(A, 0 * plane + p), 1)                                                   \
  COH_MG_TERM27(COH_MG_BLD(A, 1 * plane + p), -1 + sy)                                             \
  COH_MG_TERM27(COH_MG_BLD(A, 2 * plane + p), sy)                                                  \
  COH_MG_TERM27(COH_MG_BLD(A, 3 * plane + p), 1 + sy)                                              \
  COH_MG_TERM27(COH_MG_BLD(A, 4 * plane + p), -1 - sy + sz)                                        \
  COH_MG_TERM27(COH_MG_BLD(A, 5 * plane + p), -sy + sz)                                            \
  COH_MG_TERM27(COH_MG_BLD(A, 6 * plane + p), 1 - sy + sz)                                         \
  COH_MG_TERM27(COH_MG_BLD(A, 7 * plane + p), -1 + sz)                                             \
  COH_MG_TERM27(COH_MG_BLD(A, 8 * plane + p), sz)                                                  \
  COH_MG_TERM27(COH_MG_BLD(A, 9 * plane + p), 1 + sz)                                              \
  COH_MG_TERM27(COH_MG_BLD(A, 10 * plane + p), -1 + sy + sz)                                       \
  COH_MG_TERM27(COH_MG_BLD(A, 11 * plane + p), sy + sz)                                            \
  COH_MG_TERM27(COH_MG_BLD(A, 12 * plane + p), 1 + sy + sz)                                        \
  const float8 rowsum = COH_MG_LD((__global const float *)A + COH_MG_ROWSUM_AT(plane), p);

/* One colour of red-black Gauss-Seidel on a coarse level, nodes with (i+j+k) % 2 == colour; their
 * same-colour neighbours (the 12 edge offsets of a 27-point stencil) are taken from the previous
 * iterate, so it reads x and writes all of y (y = x elsewhere): a deterministic hybrid of
 * Gauss-Seidel and Jacobi over contiguous nodes. */
__kernel void coh_mg_smooth27rb(__global const ushort *A, __global const float *r,
                                __global const float *x, __global float *y, int nx, int ny, int nz,
                                int colour) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1);
  COH_MG_BATCH(k, rhs, nz)
  if (i0 >= nx || j >= ny) return;
  const int vol = nx * ny * nz + 2 * COH_MG_PAD(nx, ny);
  r += rhs * vol;
  x += rhs * vol;
  y += rhs * vol;
  COH_MG_ROW27
  const float8 v = (COH_MG_LD(r, p) - ax) / (rowsum - asum);
  const int8 mine = ((COH_MG_LANES + (i0 + j + k)) & 1) == colour;
  coh_mg_store_row(y, p, i0, nx, select(COH_MG_LD(x, p), v, mine));
}

/* out = r - A x (apply 0) or out = A x (apply 1; r not read) on a coarse level, in the row-sum
 * form s_p x_p + sum_q a(p,q) (x_q - x_p). */
__kernel void coh_mg_residual27(__global const ushort *A, __global const float *r,
                                __global const float *x, __global float *out, int nx, int ny,
                                int nz, int apply) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1);
  COH_MG_BATCH(k, rhs, nz)
  if (i0 >= nx || j >= ny) return;
  const int vol = nx * ny * nz + 2 * COH_MG_PAD(nx, ny);
  r += rhs * vol;
  x += rhs * vol;
  out += rhs * vol;
  COH_MG_ROW27
  const float8 xp = COH_MG_LD(x, p);
  const float8 axp = rowsum * xp + (ax - asum * xp);
  coh_mg_store_row(out, p, i0, nx, apply ? axp : COH_MG_LD(r, p) - axp);
}

/* The vector ops take 8 consecutive values per work item (explicit float8: PoCL's implicit
 * vectorisation of one value per work item ran them at a fifth of the triad bandwidth), the last
 * work item of a vector the tail. */

/* x = 0 over n floats (a whole padded buffer). Range: ceil(n / 8). */
__kernel void coh_mg_fill(__global float *x, int n) {
  const size_t g = get_global_id(0);
  if (g >= ((size_t)n + 7) / 8) return; /* (8 g could pass INT_MAX in the rounded range) */
  const int q = 8 * (int)g;
  if (q + 8 <= n)
    vstore8((float8)(0.0f), 0, x + q);
  else
    for (int l = q; l < n; l++)
      x[l] = 0.0f;
}

/* p = z + beta p (p = z exactly when beta is 0, whatever p held) over m vectors of n floats, with
 * beta[rhs] for vector rhs. Range: (ceil(n / 8), m). */
__kernel void coh_mg_xpby(__global const float *z, __global float *p, __global const float *beta,
                          int n, int m) {
  const int q = 8 * (int)get_global_id(0), rhs = (int)get_global_id(1);
  if (q >= n || rhs >= m) return;
  const float b = beta[rhs];
  z += rhs * n;
  p += rhs * n;
  if (q + 8 <= n) {
    const float8 zv = vload8(0, z + q);
    vstore8(b == 0.0f ? zv : zv + b * vload8(0, p + q), 0, p + q);
  } else {
    for (int l = q; l < n; l++)
      p[l] = b == 0.0f ? z[l] : z[l] + b * p[l];
  }
}

/* The finest level's layout from a caller's unpadded float volume (the buffer form of the
 * solve): b (the volume at in + in_at) times `scale` (a power of two: exact) into the padded
 * float b (the block at out + out_at). Range: n. */
__kernel void coh_mg_pack_f(__global const float *in, __global float *out, int n, int pad,
                            int in_at, int out_at, float scale) {
  const int q = (int)get_global_id(0);
  if (q < n) out[out_at + pad + q] = in[in_at + q] * scale;
}

/* Partial maxima of |x| for each of m vectors of n floats (range (G, m), the partition of
 * coh_mg_dot): partial[rhs G + g]. */
__kernel void coh_mg_maxabs(__global const float *x, __global float *partial, int n) {
  const int g = (int)get_global_id(0), G = (int)get_global_size(0), rhs = (int)get_global_id(1);
  const int chunk = (n + G - 1) / G, begin = min(n, g * chunk), end = min(n, begin + chunk);
  x += rhs * n;
  float v = 0.0f;
  for (int q = begin; q < end; q++)
    v = fmax(v, fabs(x[q]));
  partial[rhs * G + g] = v;
}
