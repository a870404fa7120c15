/* The float-float twins of diffusion_mg_fine.cl, for devices without fp64: the finest level's
 * iterate phi as an unevaluated sum hi + lo of two floats (two padded planes of one buffer, lo at
 * offset `plane`, about 44 significant bits), its true residual, the update phi += alpha p and the
 * dot products accumulated in float-float, and the float versions of the excess and the coarsest
 * solve (both feed only the float correction cycles). The arithmetic is the classic error-free
 * transformations (Knuth's two-sum, the fused multiply-add for the product's error; Dekker 1971,
 * Hida, Li and Bailey 2001); contraction is off so that the compiler keeps every rounding the
 * transformations count on. Twins in host/diffusion/multigrid_ref.c, in double (the excess: in
 * the same float operations). */
#pragma OPENCL FP_CONTRACT OFF
#include "diffusion_mg_common.cl"

typedef struct coh_ff8 {
  float8 hi, lo;
} coh_ff8;

/* s + e == a + b exactly (two-sum, no condition on the magnitudes). */
static coh_ff8 coh_ff8_two_sum(float8 a, float8 b) {
  coh_ff8 r;
  r.hi = a + b;
  const float8 v = r.hi - a;
  r.lo = (a - (r.hi - v)) + (b - v);
  return r;
}

/* The same when |a| >= |b| (or a is 0). */
static coh_ff8 coh_ff8_fast_two_sum(float8 a, float8 b) {
  coh_ff8 r;
  r.hi = a + b;
  r.lo = b - (r.hi - a);
  return r;
}

static coh_ff8 coh_ff8_add(coh_ff8 a, coh_ff8 b) {
  const coh_ff8 s = coh_ff8_two_sum(a.hi, b.hi);
  return coh_ff8_fast_two_sum(s.hi, s.lo + (a.lo + b.lo));
}

static coh_ff8 coh_ff8_neg(coh_ff8 a) {
  a.hi = -a.hi;
  a.lo = -a.lo;
  return a;
}

/* a * f for a float f: the product's rounding error from fma. */
static coh_ff8 coh_ff8_mul_f(coh_ff8 a, float8 f) {
  const float8 p = a.hi * f;
  return coh_ff8_fast_two_sum(p, fma(a.hi, f, -p) + a.lo * f);
}

static coh_ff8 coh_ff8_load(__global const float *x, int plane, int p) {
  coh_ff8 r;
  r.hi = vload8(0, x + p);
  r.lo = vload8(0, x + plane + p);
  return r;
}

/* The excess of coh_mg_excess in float (the double kernel rounds a double expression once; this
 * one rounds each operation, a few units in the last place apart; its twin does the same float
 * operations). Range: (nx, ny, nz). */
__kernel void coh_mg_excess_f(__global float *K, int nx, int ny, int nz, float hx, float hy,
                              float hz, float inv_2c) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i >= nx) return;
  const int pad = COH_MG_PAD(nx, ny), plane = nx * ny * nz + 2 * pad;
  const int p = pad + i + nx * (j + ny * k);
  const float ex = hx * coh_mg_halfw(i, nx), ey = hy * coh_mg_halfw(j, ny),
              ez = hz * coh_mg_halfw(k, nz);
  float face = 0.0f;
  face += (i == 0 ? ey * ez : 0.0f) + (i == nx - 1 ? ey * ez : 0.0f);
  face += (j == 0 ? ex * ez : 0.0f) + (j == ny - 1 ? ex * ez : 0.0f);
  face += (k == 0 ? ex * ey : 0.0f) + (k == nz - 1 ? ex * ey : 0.0f);
  const float vol = ex * ey * ez, a = face * inv_2c, b = K[plane + p] * vol;
  K[plane + p] = a + b;
}

/* r = b - A x with x = hi + lo (planes at x and x + plane), in the flux form of
 * coh_mg_residual7d: each difference x_p - x_q in float-float, times its float link, summed in
 * float-float, then rounded to float. Range: (ceil(nx / 8), ny, nz), rounded up. */
__kernel void coh_mg_residual7ff(__global const float *K, __global const float *b,
                                 __global const float *x, __global float *r, int nx, int ny, int nz,
                                 float hx, float hy, float hz, int m) {
  const int i0 = 8 * (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i0 >= nx || j >= ny) return;
  const int sy = nx, sz = nx * ny, n = sz * nz, pad = COH_MG_PAD(nx, ny), plane = n + 2 * pad;
  const int p = pad + i0 + sy * j + sz * k;
  COH_MG_LINKS7
  const int offset[6] = {-1, 1, -sy, sy, -sz, sz};
  const float8 g[6] = {g0, g1, g2, g3, g4, g5}, e = vload8(0, K + plane + p);
  /* The links serve every right-hand side of the batch (x: 2 planes each). */
  for (int rhs = 0; rhs < m; rhs++, b += plane, x += 2 * plane, r += plane) {
    const coh_ff8 xp = coh_ff8_load(x, plane, p);
    /* A x = e_p x_p + sum_q g_pq (x_p - x_q) */
    coh_ff8 ax = coh_ff8_mul_f(xp, e);
    for (int q = 0; q < 6; q++) {
      const coh_ff8 d = coh_ff8_add(xp, coh_ff8_neg(coh_ff8_load(x, plane, p + offset[q])));
      ax = coh_ff8_add(ax, coh_ff8_mul_f(d, g[q]));
    }
    coh_ff8 bb;
    bb.hi = vload8(0, b + p);
    bb.lo = (float8)(0.0f);
    const coh_ff8 res = coh_ff8_add(bb, coh_ff8_neg(ax));
    coh_mg_store_row(r, p, i0, nx, res.hi + res.lo);
  }
}

/* Scalar float-float helpers for the vector ops below. */
static float2 coh_ff_two_sum(float a, float b) {
  const float s = a + b, v = s - a;
  return (float2)(s, (a - (s - v)) + (b - v));
}
static float2 coh_ff_add(float2 a, float2 b) {
  const float2 s = coh_ff_two_sum(a.x, b.x);
  const float hi = s.x + (s.y + (a.y + b.y));
  return (float2)(hi, (s.y + (a.y + b.y)) - (hi - s.x));
}
static float2 coh_ff_mul_f(float2 a, float f) {
  const float p = a.x * f, e = fma(a.x, f, -p) + a.y * f, hi = p + e;
  return (float2)(hi, e - (hi - p));
}

/* x += alpha p over m vectors of n values (whole padded buffers), vector rhs of x as hi (x + 2 n
 * rhs) and lo (n further), alpha[rhs] = alpha[2 rhs] + alpha[2 rhs + 1]. Range: m n. */
__kernel void coh_mg_axpy_ff(__global const float *p, __global float *x,
                             __global const float *alpha, int n, int m) {
  const int q = (int)get_global_id(0);
  if (q >= n * m) return;
  const int rhs = q / n, at = q + rhs * n;
  const float2 a = (float2)(alpha[2 * rhs], alpha[2 * rhs + 1]);
  const float2 v = coh_ff_add((float2)(x[at], x[at + n]), coh_ff_mul_f(a, p[q]));
  x[at] = v.x;
  x[at + n] = v.y;
}

/* Partial sums of x . y in float-float, in the partition of coh_mg_dot (range (G, m); work item g
 * sums a chunk of whole 8-vectors, the first one also the tail); partial[2 (rhs G + g)] and the
 * float after it receive hi and lo. */
__kernel void coh_mg_dot_ff(__global const float *x, __global const float *y,
                            __global float *partial, int n) {
  const int g = (int)get_global_id(0), G = (int)get_global_size(0), rhs = (int)get_global_id(1);
  x += rhs * n;
  y += rhs * n;
  partial += 2 * rhs * G;
  const int nv = n / 8, chunk = (nv + G - 1) / G, begin = min(nv, g * chunk),
            end = min(nv, begin + chunk);
  coh_ff8 acc;
  acc.hi = acc.lo = (float8)(0.0f);
  for (int v = begin; v < end; v++) {
    const float8 a = vload8(v, x), c = vload8(v, y), prod = a * c;
    coh_ff8 t;
    t.hi = prod;
    t.lo = fma(a, c, -prod);
    acc = coh_ff8_add(acc, t);
  }
  float2 s = (float2)(0.0f);
  for (int l = 0; l < 8; l++) {
    float2 lane = (float2)(((float *)&acc.hi)[l], ((float *)&acc.lo)[l]);
    s = coh_ff_add(s, lane);
  }
  if (g == 0)
    for (int q = 8 * nv; q < n; q++) {
      const float prod = x[q] * y[q];
      s = coh_ff_add(s, (float2)(prod, fma(x[q], y[q], -prod)));
    }
  partial[2 * g] = s.x;
  partial[2 * g + 1] = s.y;
}

/* The coarsest level: x = A^-1 r with the inverse in float (n x n, row-major), the sum in
 * float-float; r and x are m padded volumes. Range: (n, m). */
__kernel void coh_mg_coarsest_f(__global const float *inverse, __global const float *r,
                                __global float *x, int n, int pad) {
  const int row = (int)get_global_id(0), rhs = (int)get_global_id(1);
  if (row >= n) return;
  r += rhs * (n + 2 * pad);
  x += rhs * (n + 2 * pad);
  __global const float *a = inverse + (size_t)row * (size_t)n;
  float2 s = (float2)(0.0f);
  for (int q = 0; q < n; q++) {
    const float prod = a[q] * r[pad + q];
    s = coh_ff_add(s, (float2)(prod, fma(a[q], r[pad + q], -prod)));
  }
  x[pad + row] = s.x + s.y;
}

/* The buffer form's layout: a caller's float volume (at in_at) times `scale` (a power of two)
 * into the float-float phi (its block at out_at; lo = 0; both 0 when `zero`), and phi rounded
 * to float, times `scale`, back out. Range: n. */
__kernel void coh_mg_pack_ff(__global const float *in, __global float *out, int n, int pad,
                             int zero, int plane, int in_at, int out_at, float scale) {
  const int q = (int)get_global_id(0);
  if (q >= n) return;
  out[out_at + pad + q] = zero ? 0.0f : in[in_at + q] * scale;
  out[out_at + plane + pad + q] = 0.0f;
}

__kernel void coh_mg_unpack_ff(__global const float *in, __global float *out, int n, int pad,
                               int plane, int in_at, int out_at, float scale) {
  const int q = (int)get_global_id(0);
  if (q < n) out[out_at + q] = (in[in_at + pad + q] + in[in_at + plane + pad + q]) * scale;
}
