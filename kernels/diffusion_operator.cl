/* y = A x for the 7-point variable-coefficient diffusion operator (include/coh/diffusion.h):
 * vertex-centred finite volumes on dual cells, harmonic-mean face kappa, Robin term a_f/(2C).
 *
 *   y_p = sum_axes (a_axis / h_axis) sum_{q on axis} kappa_pq (x_p - x_q)
 *         + (sum of boundary face areas) inv_2c x_p + mu_p V_p x_p
 *
 * One work item per node; the global size may be rounded up past the grid. float32, contraction
 * off so that every device rounds the same operations as the cpu-ref twin's error model. */
#pragma OPENCL FP_CONTRACT OFF

/* 2 a b / (a + b); 0 when both are 0 (no flux between two non-diffusing nodes). */
static float coh_harmonic(float a, float b) {
  float s = a + b;
  return s > 0.0f ? 2.0f * a * b / s : 0.0f;
}

__kernel void coh_diffusion_apply(__global const float *kappa, __global const float *mu,
                                  __global const float *x, __global float *y, int nx, int ny,
                                  int nz, int k_base, int k_begin, int k_end, float hx, float hy,
                                  float hz, float inv_2c) {
  const int i = (int)get_global_id(0);
  const int j = (int)get_global_id(1);
  /* Slabs: the buffers hold layers k_base.. of the grid (with one halo layer on each side that
   * has a neighbour slab); this launch computes layers k_begin..k_end-1. k is global: the
   * boundary and the dual-cell weights are those of the whole grid. */
  const int k = k_begin + (int)get_global_id(2);
  if (i >= nx || j >= ny || k >= k_end) return;

  const size_t sx = 1, sy = (size_t)nx, sz = (size_t)nx * (size_t)ny;
  const size_t p = (size_t)i + sy * (size_t)j + sz * (size_t)(k - k_base);

  /* Dual-cell extents: half a spacing on the first and last node of an axis. */
  const float wx = (i == 0 || i == nx - 1) ? 0.5f : 1.0f;
  const float wy = (j == 0 || j == ny - 1) ? 0.5f : 1.0f;
  const float wz = (k == 0 || k == nz - 1) ? 0.5f : 1.0f;
  const float ex = hx * wx, ey = hy * wy, ez = hz * wz;
  const float ax = ey * ez, ay = ex * ez, az = ex * ey; /* cross-sections normal to each axis */

  const float kp = kappa[p];
  const float xp = x[p];

  float fx = 0.0f, fy = 0.0f, fz = 0.0f; /* sum of kappa_pq (x_p - x_q) per axis */
  float face = 0.0f;                     /* dual-cell area on the domain boundary */
  if (i > 0)
    fx += coh_harmonic(kp, kappa[p - sx]) * (xp - x[p - sx]);
  else
    face += ax;
  if (i < nx - 1)
    fx += coh_harmonic(kp, kappa[p + sx]) * (xp - x[p + sx]);
  else
    face += ax;
  if (j > 0)
    fy += coh_harmonic(kp, kappa[p - sy]) * (xp - x[p - sy]);
  else
    face += ay;
  if (j < ny - 1)
    fy += coh_harmonic(kp, kappa[p + sy]) * (xp - x[p + sy]);
  else
    face += ay;
  if (k > 0)
    fz += coh_harmonic(kp, kappa[p - sz]) * (xp - x[p - sz]);
  else
    face += az;
  if (k < nz - 1)
    fz += coh_harmonic(kp, kappa[p + sz]) * (xp - x[p + sz]);
  else
    face += az;

  const float diffusion = (ax / hx) * fx + (ay / hy) * fy + (az / hz) * fz;
  const float diag = face * inv_2c + mu[p] * (ex * ey * ez);
  y[p] = diffusion + diag * xp;
}
