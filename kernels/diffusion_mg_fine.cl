/* Multigrid kernels that need double precision: the finest level's diagonal excess (computed
 * once, in double, then rounded), the true residual of the double iterate phi (mixed-precision
 * iterative refinement, docs/diffusion-solver.md), double-accumulated dot products and the coarsest
 * level's dense solve. A program of its own so that the float kernels still build on a device
 * without fp64 (where the plan uses the float-float twins of diffusion_mg_ff.cl). Twins in
 * host/diffusion/multigrid_ref.c. */
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#include "diffusion_mg_common.cl"

static double coh_mg_half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

/* The finest stencil K (diffusion_mg_common.cl) is kappa and the excess. On entry plane 1 holds
 * mu; it becomes the excess e_p = (boundary face area) / (2C) + mu_p V_p, computed in double from
 * the float spacing and 1/(2C) the operator uses (include/coh/diffusion.h) and rounded once.
 * Range: (nx, ny, nz), rounded up. */
__kernel void coh_mg_excess(__global float *K, int nx, int ny, int nz, float hx, float hy, float hz,
                            float inv_2c) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i >= nx) return;
  const int pad = COH_MG_PAD(nx, ny), plane = nx * ny * nz + 2 * pad;
  const int p = pad + i + nx * (j + ny * k);
  const double ex = (double)hx * coh_mg_half(i, nx), ey = (double)hy * coh_mg_half(j, ny),
               ez = (double)hz * coh_mg_half(k, nz);
  double face = 0.0;
  face += (i == 0 ? ey * ez : 0.0) + (i == nx - 1 ? ey * ez : 0.0);
  face += (j == 0 ? ex * ez : 0.0) + (j == ny - 1 ? ex * ez : 0.0);
  face += (k == 0 ? ex * ey : 0.0) + (k == nz - 1 ? ex * ey : 0.0);
  K[plane + p] = (float)(face * (double)inv_2c + (double)K[plane + p] * (ex * ey * ez));
}

/* r = b - A x in double, in the flux form sum_q g_pq (x_p - x_q) + e_p x_p (no cancellation
 * between a large diagonal and the links), rounded to float for the correction cycles; 8
 * consecutive x nodes per work item as in diffusion_mg.cl, the float links from kappa as
 * coh_mg_links computes them (COH_MG_LINKS7), the sums in double. Range: (ceil(nx / 8), ny, nz),
 * rounded up. */
__kernel void coh_mg_residual7d(__global const float *K, __global const float *b,
                                __global const double *x, __global float *r, int nx, int ny, int nz,
                                float hx, float hy, float hz, int m) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;
  const int p = pad + i0 + sy * j + sz * k;
  COH_MG_LINKS7
  const double8 d0 = convert_double8(g0), d1 = convert_double8(g1), d2 = convert_double8(g2),
                d3 = convert_double8(g3), d4 = convert_double8(g4), d5 = convert_double8(g5);
  const double8 e = convert_double8(vload8(0, K + plane + p));
  /* The links serve every right-hand side of the batch (their vectors one plane apart). */
  for (int rhs = 0; rhs < m; rhs++, b += plane, x += plane, r += plane) {
    const double8 xp = vload8(0, x + p);
    const double8 flux = ((d0 * (xp - vload8(0, x + p - 1)) + d1 * (xp - vload8(0, x + p + 1))) +
                          (d2 * (xp - vload8(0, x + p - sy)) + d3 * (xp - vload8(0, x + p + sy)))) +
                         (d4 * (xp - vload8(0, x + p - sz)) + d5 * (xp - vload8(0, x + p + sz)));
    coh_mg_store_row(r, p, i0, nx,
                     convert_float8(convert_double8(vload8(0, b + p)) - (flux + e * xp)));
  }
}

/* x += alpha[rhs] p (x double, p float) over m vectors of n values (whole padded buffers), 8
 * values per work item. Range: (ceil(n / 8), m). */
__kernel void coh_mg_axpy_d(__global const float *p, __global double *x,
                            __global const double *alpha, int n, int m) {
  const int q = 8 * (int)get_global_id(0), rhs = (int)get_global_id(1);
  if (q >= n || rhs >= m) return;
  const double a = alpha[rhs];
  p += rhs * n;
  x += rhs * n;
  if (q + 8 <= n)
    vstore8(vload8(0, x + q) + a * convert_double8(vload8(0, p + q)), 0, x + q);
  else
    for (int l = q; l < n; l++)
      x[l] += a * (double)p[l];
}

/* Partial sums of x . y in double for each of m pairs of vectors of n floats (range (G, m)): work
 * item g of G sums a contiguous chunk of float8 vectors (explicit vectors: CPU compilers then need
 * not vectorize a reduction across work items), the first one also the tail past the last whole
 * vector; partial[rhs G + g] receives it. */
__kernel void coh_mg_dot(__global const float *x, __global const float *y, __global double *partial,
                         int n) {
  const int g = (int)get_global_id(0), G = (int)get_global_size(0), rhs = (int)get_global_id(1);
  x += rhs * n;
  y += rhs * n;
  partial += rhs * G;
  const int nv = n / 8, chunk = (nv + G - 1) / G, begin = min(nv, g * chunk),
            end = min(nv, begin + chunk);
  double8 acc = (double8)(0.0);
  for (int v = begin; v < end; v++)
    acc += convert_double8(vload8(v, x)) * convert_double8(vload8(v, y));
  double s = ((acc.s0 + acc.s1) + (acc.s2 + acc.s3)) + ((acc.s4 + acc.s5) + (acc.s6 + acc.s7));
  if (g == 0)
    for (int q = 8 * nv; q < n; q++)
      s += (double)x[q] * (double)y[q];
  partial[g] = s;
}

/* The coarsest level: x = A^-1 r with the inverse (double, n x n, row-major) from the plan's
 * setup; r and x are m padded volumes (offset pad). Range: (n, m). */
__kernel void coh_mg_coarsest(__global const double *inverse, __global const float *r,
                              __global float *x, int n, int pad) {
  const int row = (int)get_global_id(0), rhs = (int)get_global_id(1);
  if (row >= n) return;
  r += rhs * (n + 2 * pad);
  x += rhs * (n + 2 * pad);
  __global const double *a = inverse + (size_t)row * (size_t)n;
  double s = 0.0;
  for (int q = 0; q < n; q++)
    s += a[q] * (double)r[pad + q];
  x[pad + row] = (float)s;
}

/* The buffer form's layout (coh_mg_pack_f, the float half, is in diffusion_mg.cl): phi (the
 * caller's volume at in_at) into the padded double phi (its block at out_at; zero when `zero`),
 * and the double phi out to an unpadded float volume. Range: n. */
__kernel void coh_mg_pack_d(__global const float *in, __global double *out, int n, int pad,
                            int zero, int in_at, int out_at) {
  const int q = (int)get_global_id(0);
  if (q < n) out[out_at + pad + q] = zero ? 0.0 : (double)in[in_at + q];
}

__kernel void coh_mg_unpack_d(__global const double *in, __global float *out, int n, int pad,
                              int in_at, int out_at) {
  const int q = (int)get_global_id(0);
  if (q < n) out[out_at + q] = (float)in[in_at + pad + q];
}
