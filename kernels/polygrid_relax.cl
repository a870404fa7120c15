/* Jacobi relaxation on a packed polygrid (include/coh/polygrid.h, docs/polygrid.md): cells in
 * R-slice blocks (node b R^3 + z R^2 + y R + x), neighbours inside a block at offsets 1, R, R^2,
 * across a cube face through the block's 6-entry table, boundary nodes of a surface face at the
 * block's base + u + R v. Conservative form: weights h kappa_pq (harmonic face kappa) between
 * cells, 2 h kappa_p to a boundary node. Twins in host/polygrid/relax_ref.c. */
#pragma OPENCL FP_CONTRACT OFF

static float coh_pg_harmonic(float a, float b) {
  const float s = a + b;
  return s > 0.0f ? 2.0f * a * b / s : 0.0f;
}

__kernel void coh_polygrid_relax_interior(__global const float *kappa, __global const float *mu,
                                          __global const float *source,
                                          __global const float *phi_in, __global const float *phi_b,
                                          __global float *phi_out, __global const int *neighbour,
                                          __global const int *boundary_base,
                                          __global const uchar *fixed, int R, int nodes, float h) {
  const int n = (int)get_global_id(0);
  if (n >= nodes) return;
  if (fixed[n]) { /* the adaptive scheme: kept at its initial value */
    phi_out[n] = phi_in[n];
    return;
  }
  const int R3 = R * R * R, b = n / R3, l = n % R3;
  const int loc[3] = {l % R, (l / R) % R, l / (R * R)};
  const int stride[3] = {1, R, R * R};
  const float kp = kappa[n];
  float sum = source[n] * (h * h * h), den = mu[n] * (h * h * h);
  for (int d = 0; d < 6; d++) {
    const int a = d / 2, up = d % 2, c = loc[a];
    int q = -1;
    if (up ? c < R - 1 : c > 0) {
      q = up ? n + stride[a] : n - stride[a];
    } else {
      const int nb = neighbour[6 * b + d];
      if (nb >= 0) {
        q = nb * R3 + l + (up ? -(R - 1) : (R - 1)) * stride[a];
      } else {
        const int u = loc[a == 0 ? 1 : 0], v = loc[a == 2 ? 1 : 2];
        const float g = 2.0f * h * kp;
        sum += g * phi_b[boundary_base[6 * b + d] + u + R * v];
        den += g;
      }
    }
    if (q >= 0) {
      const float g = h * coh_pg_harmonic(kp, kappa[q]);
      sum += g * phi_in[q];
      den += g;
    }
  }
  phi_out[n] = den > 0.0f ? sum / den : 0.0f;
}

/* phi_b = (4 C kappa_p phi_p + h q) / (4 C kappa_p + h) for every boundary node. */
__kernel void coh_polygrid_relax_boundary(__global const float *kappa, __global const float *phi,
                                          __global const float *q, __global const int *cell,
                                          __global float *phi_b, int count, float h, float C) {
  const int i = (int)get_global_id(0);
  if (i >= count) return;
  const int p = cell[i];
  const float k4 = 4.0f * C * kappa[p];
  phi_b[i] = (k4 * phi[p] + h * q[i]) / (k4 + h);
}
