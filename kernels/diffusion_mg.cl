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

/* The finest 7-point rows of 8 nodes: the links g0..g5 (-x, +x, -y, +y, -z, +z), sum g x_q and
 * the diagonal sum g + e. */
#define COH_MG_ROW7                                                                                \
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;     \
  const int p = pad + i0 + sy * j + sz * k;                                                        \
  __global const float *lx = L, *ly = L + plane, *lz = L + 2 * plane, *ex = L + 3 * plane;         \
  const float8 g0 = COH_MG_LD(lx, p - 1), g1 = COH_MG_LD(lx, p), g2 = COH_MG_LD(ly, p - sy),       \
               g3 = COH_MG_LD(ly, p), g4 = COH_MG_LD(lz, p - sz), g5 = COH_MG_LD(lz, p);           \
  const float8 off = g0 * COH_MG_LD(x, p - 1) + g1 * COH_MG_LD(x, p + 1) +                         \
                     g2 * COH_MG_LD(x, p - sy) + g3 * COH_MG_LD(x, p + sy) +                       \
                     g4 * COH_MG_LD(x, p - sz) + g5 * COH_MG_LD(x, p + sz);                        \
  const float8 diag = ((g0 + g1) + (g2 + g3)) + ((g4 + g5) + COH_MG_LD(ex, p));

/* One colour of red-black Gauss-Seidel on the finest level, for nodes with (i+j+k) % 2 ==
 * colour: x_p = (b_p + sum_q g_pq x_q) / (sum_q g_pq + e_p). The other colour's lanes are
 * written back unchanged (no work item updates them in this pass). */
__kernel void coh_mg_smooth7(__global const float *L, __global const float *b, __global float *x,
                             int nx, int ny, int nz, int colour) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  COH_MG_ROW7
  const float8 v = (COH_MG_LD(b, p) + off) / diag;
  const int8 mine = ((COH_MG_LANES + (i0 + j + k)) & 1) == colour;
  coh_mg_store_row(x, p, i0, nx, select(COH_MG_LD(x, p), v, mine));
}

/* apply 0: out = r - A x; apply 1: out = A x (r not read). out may be r itself. */
__kernel void coh_mg_residual7f(__global const float *L, __global const float *r,
                                __global const float *x, __global float *out, int nx, int ny,
                                int nz, int apply) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  COH_MG_ROW7
  const float8 ax = diag * COH_MG_LD(x, p) - off;
  coh_mg_store_row(out, p, i0, nx, apply ? ax : COH_MG_LD(r, p) - ax);
}

/* coarse = P^T fine for an x-coarsened level, 8 coarse x nodes per work item: the fine row from
 * 2 I0 - 1 is loaded as one float16 and split into the left (2I-1), centre (2I) and right (2I+1)
 * neighbours of each coarse node (weights from coh_mg_w1, which also handles the odd last node:
 * its fine node is 2I - 1). Range: (ceil(mx / 8), my, mz), rounded up. */
__kernel void coh_mg_restrict_x2(__global const float *fine, __global float *coarse, int nx, int ny,
                                 int nz, int mx, int my, int mz, int cx, int cy, int cz) {
  const int I0 = 8 * (int)get_global_id(0), J = (int)get_global_id(1), K = (int)get_global_id(2);
  if (I0 >= mx || J >= my) return;
  (void)cx;
  const int fy = coh_mg_fine_of(J, ny, cy), fz = coh_mg_fine_of(K, nz, cz);
  const int sy = nx, sz = nx * ny;
  float wl[8], wc[8], wr[8];
  for (int l = 0; l < 8; l++) {
    const int I = I0 + l;
    wl[l] = coh_mg_w1(2 * I - 1, I, nx, mx, 1);
    wc[l] = coh_mg_w1(2 * I, I, nx, mx, 1);
    wr[l] = coh_mg_w1(2 * I + 1, I, nx, mx, 1);
  }
  const float8 WL = vload8(0, wl), WC = vload8(0, wc), WR = vload8(0, wr);
  float8 sum = (float8)(0.0f);
  for (int c = -1; c <= 1; c++) {
    const float wz = coh_mg_w1(fz + c, K, nz, mz, cz);
    for (int b = -1; b <= 1; b++) {
      const float w = wz * coh_mg_w1(fy + b, J, ny, my, cy);
      const int row = COH_MG_PAD(nx, ny) + 2 * I0 - 1 + sy * (fy + b) + sz * (fz + c);
      const float16 v = vload16(0, fine + row);
      const float8 right = (float8)(v.s2, v.s4, v.s6, v.s8, v.sa, v.sc, v.se, fine[row + 16]);
      sum += w * ((WL * v.even + WC * v.odd) + WR * right);
    }
  }
  coh_mg_store_row(coarse, COH_MG_PAD(mx, my) + I0 + mx * (J + my * K), I0, mx, sum);
}

/* fine = P coarse (mode 0) or fine += P coarse (mode 1) for an x-coarsened level, 16 fine x
 * nodes (from 9 coarse ones) per work item: even fine nodes are coarse nodes, odd ones average
 * their two parents (weights from coh_mg_w1). Range: (ceil(nx / 16), ny, nz), rounded up. */
__kernel void coh_mg_prolong_x2(__global const float *coarse, __global float *fine, int nx, int ny,
                                int nz, int mx, int my, int mz, int cx, int cy, int cz, int mode) {
  const int g = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  const int I0 = 8 * g, i0 = 16 * g;
  if (i0 >= nx || j >= ny) return;
  (void)nz;
  (void)mz;
  (void)cx;
  int yl, yh, zl, zh;
  float wyl, wyh, wzl, wzh;
  coh_mg_parents(j, ny, cy, &yl, &yh, &wyl, &wyh);
  coh_mg_parents(k, nz, cz, &zl, &zh, &wzl, &wzh);
  const int base = COH_MG_PAD(mx, my) + I0, sy = mx, sz = mx * my;
  const int r0 = base + sy * yl + sz * zl, r1 = base + sy * yh + sz * zl;
  const int r2 = base + sy * yl + sz * zh, r3 = base + sy * yh + sz * zh;
  const float w0 = wyl * wzl, w1 = wyh * wzl, w2 = wyl * wzh, w3 = wyh * wzh;
  const float8 c =
      ((w0 * vload8(0, coarse + r0) + w1 * vload8(0, coarse + r1)) + w2 * vload8(0, coarse + r2)) +
      w3 * vload8(0, coarse + r3);
  const float c8 =
      ((w0 * coarse[r0 + 8] + w1 * coarse[r1 + 8]) + w2 * coarse[r2 + 8]) + w3 * coarse[r3 + 8];
  const float8 cn = (float8)(c.s1, c.s2, c.s3, c.s4, c.s5, c.s6, c.s7, c8);
  float we[8], wa[8], wb[8];
  for (int l = 0; l < 8; l++) {
    const int I = I0 + l;
    we[l] = coh_mg_w1(2 * I, I, nx, mx, 1);
    wa[l] = coh_mg_w1(2 * I + 1, I, nx, mx, 1);
    wb[l] = coh_mg_w1(2 * I + 1, I + 1, nx, mx, 1);
  }
  const float8 even = vload8(0, we) * c, odd = vload8(0, wa) * c + vload8(0, wb) * cn;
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

/* coarse = P^T fine (full weighting, unscaled: the Galerkin restriction). Range: coarse dims. */
__kernel void coh_mg_restrict(__global const float *fine, __global float *coarse, int nx, int ny,
                              int nz, int mx, int my, int mz, int cx, int cy, int cz) {
  const int I = (int)get_global_id(0), J = (int)get_global_id(1), K = (int)get_global_id(2);
  if (I >= mx) return;
  const int fx = coh_mg_fine_of(I, nx, cx), fy = coh_mg_fine_of(J, ny, cy),
            fz = coh_mg_fine_of(K, nz, cz);
  const int sy = nx, sz = nx * ny;
  const int base = COH_MG_PAD(nx, ny) + fx + sy * fy + sz * fz;
  float wx[3], wy[3], wz[3];
  for (int a = 0; a < 3; a++) {
    wx[a] = coh_mg_w1(fx + a - 1, I, nx, mx, cx);
    wy[a] = coh_mg_w1(fy + a - 1, J, ny, my, cy);
    wz[a] = coh_mg_w1(fz + a - 1, K, nz, mz, cz);
  }
  float sum = 0.0f;
  for (int c = 0; c < 3; c++) {
    float plane_sum = 0.0f;
    for (int b = 0; b < 3; b++) {
      const int row = base + (b - 1) * sy + (c - 1) * sz;
      plane_sum += wy[b] * (wx[0] * fine[row - 1] + wx[1] * fine[row] + wx[2] * fine[row + 1]);
    }
    sum += wz[c] * plane_sum;
  }
  coarse[COH_MG_PAD(mx, my) + I + mx * (J + my * K)] = sum;
}

/* fine = P coarse (mode 0) or fine += P coarse (mode 1): trilinear interpolation from up to 8
 * coarse parents. Range: fine dims. */
__kernel void coh_mg_prolong(__global const float *coarse, __global float *fine, int nx, int ny,
                             int nz, int mx, int my, int mz, int cx, int cy, int cz, int mode) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i >= nx) return;
  (void)nz;
  (void)mz;
  int xl, xh, yl, yh, zl, zh;
  float wxl, wxh, wyl, wyh, wzl, wzh;
  coh_mg_parents(i, nx, cx, &xl, &xh, &wxl, &wxh);
  coh_mg_parents(j, ny, cy, &yl, &yh, &wyl, &wyh);
  coh_mg_parents(k, nz, cz, &zl, &zh, &wzl, &wzh);
  const int base = COH_MG_PAD(mx, my), sy = mx, sz = mx * my;
  const int ll = base + sy * yl + sz * zl, hl = base + sy * yh + sz * zl;
  const int lh = base + sy * yl + sz * zh, hh = base + sy * yh + sz * zh;
  const float low = wyl * (wxl * coarse[ll + xl] + wxh * coarse[ll + xh]) +
                    wyh * (wxl * coarse[hl + xl] + wxh * coarse[hl + xh]);
  const float high = wyl * (wxl * coarse[lh + xl] + wxh * coarse[lh + xh]) +
                     wyh * (wxl * coarse[hh + xl] + wxh * coarse[hh + xh]);
  const float v = wzl * low + wzh * high;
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
  COH_MG_TERM27(COH_MG_LD(A, 12 * plane + p + (-1 - sy - sz)), -1 - sy - sz)                       \
  COH_MG_TERM27(COH_MG_LD(A, 11 * plane + p + (-sy - sz)), -sy - sz)                               \
  COH_MG_TERM27(COH_MG_LD(A, 10 * plane + p + (1 - sy - sz)), 1 - sy - sz)                         \
  COH_MG_TERM27(COH_MG_LD(A, 9 * plane + p + (-1 - sz)), -1 - sz)                                  \
  COH_MG_TERM27(COH_MG_LD(A, 8 * plane + p + (-sz)), -sz)                                          \
  COH_MG_TERM27(COH_MG_LD(A, 7 * plane + p + (1 - sz)), 1 - sz)                                    \
  COH_MG_TERM27(COH_MG_LD(A, 6 * plane + p + (-1 + sy - sz)), -1 + sy - sz)                        \
  COH_MG_TERM27(COH_MG_LD(A, 5 * plane + p + (sy - sz)), sy - sz)                                  \
  COH_MG_TERM27(COH_MG_LD(A, 4 * plane + p + (1 + sy - sz)), 1 + sy - sz)                          \
  COH_MG_TERM27(COH_MG_LD(A, 3 * plane + p + (-1 - sy)), -1 - sy)                                  \
  COH_MG_TERM27(COH_MG_LD(A, 2 * plane + p + (-sy)), -sy)                                          \
  COH_MG_TERM27(COH_MG_LD(A, 1 * plane + p + (1 - sy)), 1 - sy)                                    \
  COH_MG_TERM27(COH_MG_LD(A, 0 * plane + p + (-1)), -1)                                            \
  COH_MG_TERM27(COH_MG_LD(A, 0 * plane + p), 1)                                                    \
  COH_MG_TERM27(COH_MG_LD(A, 1 * plane + p), -1 + sy)                                              \
  COH_MG_TERM27(COH_MG_LD(A, 2 * plane + p), sy)                                                   \
  COH_MG_TERM27(COH_MG_LD(A, 3 * plane + p), 1 + sy)                                               \
  COH_MG_TERM27(COH_MG_LD(A, 4 * plane + p), -1 - sy + sz)                                         \
  COH_MG_TERM27(COH_MG_LD(A, 5 * plane + p), -sy + sz)                                             \
  COH_MG_TERM27(COH_MG_LD(A, 6 * plane + p), 1 - sy + sz)                                          \
  COH_MG_TERM27(COH_MG_LD(A, 7 * plane + p), -1 + sz)                                              \
  COH_MG_TERM27(COH_MG_LD(A, 8 * plane + p), sz)                                                   \
  COH_MG_TERM27(COH_MG_LD(A, 9 * plane + p), 1 + sz)                                               \
  COH_MG_TERM27(COH_MG_LD(A, 10 * plane + p), -1 + sy + sz)                                        \
  COH_MG_TERM27(COH_MG_LD(A, 11 * plane + p), sy + sz)                                             \
  COH_MG_TERM27(COH_MG_LD(A, 12 * plane + p), 1 + sy + sz)                                         \
  const float8 rowsum = COH_MG_LD(A, 13 * plane + p);

/* One colour of red-black Gauss-Seidel on a coarse level, nodes with (i+j+k) % 2 == colour; their
 * same-colour neighbours (the 12 edge offsets of a 27-point stencil) are taken from the previous
 * iterate, so it reads x and writes all of y (y = x elsewhere): a deterministic hybrid of
 * Gauss-Seidel and Jacobi over contiguous nodes. */
__kernel void coh_mg_smooth27rb(__global const float *A, __global const float *r,
                                __global const float *x, __global float *y, int nx, int ny, int nz,
                                int colour) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  COH_MG_ROW27
  const float8 v = (COH_MG_LD(r, p) - ax) / (rowsum - asum);
  const int8 mine = ((COH_MG_LANES + (i0 + j + k)) & 1) == colour;
  coh_mg_store_row(y, p, i0, nx, select(COH_MG_LD(x, p), v, mine));
}

/* out = r - A x on a coarse level, in the row-sum form s_p x_p + sum_q a(p,q) (x_q - x_p). */
__kernel void coh_mg_residual27(__global const float *A, __global const float *r,
                                __global const float *x, __global float *out, int nx, int ny,
                                int nz) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  COH_MG_ROW27
  const float8 xp = COH_MG_LD(x, p);
  coh_mg_store_row(out, p, i0, nx, COH_MG_LD(r, p) - (rowsum * xp + (ax - asum * xp)));
}

/* x = 0 over n floats (a whole padded buffer). Range: n. */
__kernel void coh_mg_fill(__global float *x, int n) {
  const int q = (int)get_global_id(0);
  if (q < n) x[q] = 0.0f;
}

/* p = z + beta p (p = z exactly when beta is 0, whatever p held). Range: n. */
__kernel void coh_mg_xpby(__global const float *z, __global float *p, float beta, int n) {
  const int q = (int)get_global_id(0);
  if (q >= n) return;
  p[q] = beta == 0.0f ? z[q] : z[q] + beta * p[q];
}
