/* cpu-ref twins of kernels/polygrid_relax.cl (double inside, the same formulas). */
#include <stddef.h>

#include "core/error.h"
#include "polygrid/polygrid_internal.h"

static double harmonic(double a, double b) {
  const double s = a + b;
  return s > 0.0 ? 2.0 * a * b / s : 0.0;
}

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *kappa = coh_ref_ptr(args[0]), *mu = coh_ref_ptr(args[1]);
  const float *source = coh_ref_ptr(args[2]), *phi_in = coh_ref_ptr(args[3]);
  const float *phi_b = coh_ref_ptr(args[4]);
  float *phi_out = coh_ref_ptr(args[5]);
  const int *neighbour = coh_ref_ptr(args[6]), *base = coh_ref_ptr(args[7]);
  const unsigned char *fixed = coh_ref_ptr(args[8]);
  const int R = args[9].v.i32, nodes = args[10].v.i32;
  const double h = args[11].v.f32, h3 = h * h * h;
  const int R3 = R * R * R, stride[3] = {1, R, R * R};
  for (int n = 0; n < nodes; n++) {
    if (fixed[n]) {
      phi_out[n] = phi_in[n];
      continue;
    }
    const int b = n / R3, l = n % R3, loc[3] = {l % R, (l / R) % R, l / (R * R)};
    const double kp = kappa[n];
    double sum = source[n] * h3, den = mu[n] * h3;
    for (int d = 0; d < 6; d++) {
      const int a = d / 2, up = d % 2, c = loc[a];
      int q = -1;
      if (up ? c < R - 1 : c > 0) {
        q = up ? n + stride[a] : n - stride[a];
      } else if (neighbour[6 * b + d] >= 0) {
        q = neighbour[6 * b + d] * R3 + l + (up ? -(R - 1) : (R - 1)) * stride[a];
      } else {
        const int u = loc[a == 0 ? 1 : 0], v = loc[a == 2 ? 1 : 2];
        const double g = 2.0 * h * kp;
        sum += g * phi_b[base[6 * b + d] + u + R * v];
        den += g;
      }
      if (q >= 0) {
        const double g = h * harmonic(kp, kappa[q]);
        sum += g * phi_in[q];
        den += g;
      }
    }
    phi_out[n] = (float)(den > 0.0 ? sum / den : 0.0);
  }
  return COH_SUCCESS;
}

coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *kappa = coh_ref_ptr(args[0]), *phi = coh_ref_ptr(args[1]);
  const float *q = coh_ref_ptr(args[2]);
  const int *cell = coh_ref_ptr(args[3]);
  float *phi_b = coh_ref_ptr(args[4]);
  const int count = args[5].v.i32;
  const double h = args[6].v.f32, C = args[7].v.f32;
  for (int i = 0; i < count; i++) {
    const double k4 = 4.0 * C * kappa[cell[i]];
    phi_b[i] = (float)((k4 * phi[cell[i]] + h * q[i]) / (k4 + h));
  }
  return COH_SUCCESS;
}
