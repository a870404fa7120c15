/* Black-box interpolation weights of the multigrid plan (Dendy 1982; docs/diffusion-solver.md):
 * one work item per coarse node I computes column I of P, W_I[a] = P(v(I) + a, I) for the 27
 * offsets a (layout in diffusion_mg_common.cl), from the fine level's stencil. Twins in
 * host/diffusion/multigrid_interp_ref.c.
 *
 * A fine node i = v(I) + a is interpolated along its odd axes O (those where the axis state is
 * 2). Its value is the average of its neighbours i + s, s nonzero only on O, weighted by the
 * stencil collapsed over the other axes, c(s) = -sum_{t : t_O = s_O} a(i, i + t):
 *   P(i, I) = sum_s c(s) P(i + s, I) / sum_s c(s).
 * Edge points (|O| = 1) so follow the 1D couplings summed over the cross-section, face points
 * (|O| = 2) the 2D 9-point stencil summed along the normal, cell points the whole stencil. The
 * neighbours i + s have fewer odd axes, so the columns are filled by |O| = 0, 1, 2, 3; a
 * neighbour outside the 3x3x3 support of column I has P = 0 there. The denominators leave out
 * the diagonal excess, so every row of P sums to 1 and the coarse row sums P^T (fine row sums)
 * stay those of P^T A P. */
#include "diffusion_mg_common.cl"

/* c(t) = -a(i, i + t) for one offset t != 0 at fine padded index p: the finest level's link
 * planes (seven) or a 27-point level's planes. */
static float coh_mg_coupling(__global const float *A, int seven, int p, int tx, int ty, int tz,
                             int sy, int sz, int plane) {
  if (seven) {
    if ((tx != 0) + (ty != 0) + (tz != 0) != 1) return 0.0f;
    if (tx) return tx > 0 ? A[p] : A[p - 1];
    if (ty) return ty > 0 ? A[plane + p] : A[plane + p - sy];
    return tz > 0 ? A[2 * plane + p] : A[2 * plane + p - sz];
  }
  const int t = (tx + 1) + 3 * (ty + 1) + 9 * (tz + 1);
  return -(t > 13 ? A[(t - 14) * plane + p] : A[(12 - t) * plane + p + tx + sy * ty + sz * tz]);
}

static void coh_mg_interp(__global const float *A, __global float *W, int nx, int ny, int nz,
                          int mx, int my, int mz, int cx, int cy, int cz, int seven) {
  const int I = (int)get_global_id(0), J = (int)get_global_id(1), K = (int)get_global_id(2);
  if (I >= mx) return;
  const int sy = nx, sz = nx * ny, plane = nx * ny * nz + 2 * COH_MG_PAD(nx, ny);
  const int base = COH_MG_PAD(nx, ny) + coh_mg_virtual(I, cx) + sy * coh_mg_virtual(J, cy) +
                   sz * coh_mg_virtual(K, cz);
  int state[3][3];
  for (int a = 0; a < 3; a++) {
    state[0][a] = coh_mg_axis_state(I, a - 1, nx, cx);
    state[1][a] = coh_mg_axis_state(J, a - 1, ny, cy);
    state[2][a] = coh_mg_axis_state(K, a - 1, nz, cz);
  }
  float w[27];
  for (int m = 0; m < 27; m++)
    w[m] = 0.0f;
  for (int odd = 0; odd <= 3; odd++)
    for (int m = 0; m < 27; m++) {
      const int a[3] = {m % 3 - 1, (m / 3) % 3 - 1, m / 9 - 1};
      const int s0 = state[0][a[0] + 1], s1 = state[1][a[1] + 1], s2 = state[2][a[2] + 1];
      if (s0 == 0 || s1 == 0 || s2 == 0 || (s0 == 2) + (s1 == 2) + (s2 == 2) != odd) continue;
      if (odd == 0) {
        w[m] = 1.0f;
        continue;
      }
      const int in[3] = {s0 == 2, s1 == 2, s2 == 2};
      const int p = base + a[0] + sy * a[1] + sz * a[2];
      float num = 0.0f, den = 0.0f;
      for (int u = 0; u < 27; u++) {
        const int s[3] = {u % 3 - 1, (u / 3) % 3 - 1, u / 9 - 1};
        if (u == 13 || (!in[0] && s[0]) || (!in[1] && s[1]) || (!in[2] && s[2])) continue;
        float c = 0.0f;
        if (seven) { /* only the links along one axis couple */
          if ((s[0] != 0) + (s[1] != 0) + (s[2] != 0) != 1) continue;
          c = coh_mg_coupling(A, 1, p, s[0], s[1], s[2], sy, sz, plane);
        } else
          for (int tz = in[2] ? s[2] : -1; tz <= (in[2] ? s[2] : 1); tz++)
            for (int ty = in[1] ? s[1] : -1; ty <= (in[1] ? s[1] : 1); ty++)
              for (int tx = in[0] ? s[0] : -1; tx <= (in[0] ? s[0] : 1); tx++)
                c += coh_mg_coupling(A, seven, p, tx, ty, tz, sy, sz, plane);
        den += c;
        const int b[3] = {a[0] + s[0], a[1] + s[1], a[2] + s[2]};
        if (abs(b[0]) <= 1 && abs(b[1]) <= 1 && abs(b[2]) <= 1)
          num += c * w[COH_MG_WT(b[0], b[1], b[2])];
      }
      w[m] = num / den;
    }
  const int planec = mx * my * mz + 2 * COH_MG_PAD(mx, my);
  const int q = COH_MG_PAD(mx, my) + I + mx * (J + my * K);
  for (int m = 0; m < 27; m++)
    W[m * planec + q] = w[m];
}

/* From the finest level's four link planes. Range: coarse dims. */
__kernel void coh_mg_interp7(__global const float *L, __global float *W, int nx, int ny, int nz,
                             int mx, int my, int mz, int cx, int cy, int cz) {
  coh_mg_interp(L, W, nx, ny, nz, mx, my, mz, cx, cy, cz, 1);
}

/* From a 27-point level's 14 planes. Range: coarse dims. */
__kernel void coh_mg_interp27(__global const float *A, __global float *W, int nx, int ny, int nz,
                              int mx, int my, int mz, int cx, int cy, int cz) {
  coh_mg_interp(A, W, nx, ny, nz, mx, my, mz, cx, cy, cz, 0);
}
