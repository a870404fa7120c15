/* cpu-ref twins of kernels/polygrid_relax.cl (double inside, the same formulas). */
#include <stddef.h>

#include "core/error.h"
#include "polygrid/polygrid_internal.h"

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *weight = coh_ref_ptr(args[0]), *diagonal = coh_ref_ptr(args[1]);
  const float *source = coh_ref_ptr(args[2]), *phi_in = coh_ref_ptr(args[3]);
  const float *phi_b = coh_ref_ptr(args[4]);
  float *phi_out = coh_ref_ptr(args[5]);
  const int *neighbour = coh_ref_ptr(args[6]), *base = coh_ref_ptr(args[7]);
  const unsigned char *fixed = coh_ref_ptr(args[8]);
  const float *boundary_weight = coh_ref_ptr(args[9]);
  const int R = args[10].v.i32, nodes = args[11].v.i32, has_source = args[12].v.i32;
  const int R3 = R * R * R, stride[3] = {1, R, R * R};
  for (int n = 0; n < nodes; n++) {
    if (fixed[n]) {
      phi_out[n] = phi_in[n];
      continue;
    }
    const int b = n / R3, l = n % R3, loc[3] = {l % R, (l / R) % R, l / (R * R)};
    double sum = has_source ? source[n] : 0.0;
    for (int d = 0; d < 6; d++) {
      const int a = d / 2, up = d % 2, c = loc[a];
      int q = -1;
      if (up ? c < R - 1 : c > 0)
        q = up ? n + stride[a] : n - stride[a];
      else if (neighbour[6 * b + d] >= 0)
        q = neighbour[6 * b + d] * R3 + l + (up ? -(R - 1) : (R - 1)) * stride[a];
      if (q >= 0) {
        sum += (double)weight[3 * (up ? n : q) + a] * phi_in[q];
      } else {
        const int i = base[6 * b + d] + loc[a == 0 ? 1 : 0] + R * loc[a == 2 ? 1 : 2];
        sum += (double)boundary_weight[i] * phi_b[i];
      }
    }
    phi_out[n] = (float)(sum / diagonal[n]);
  }
  return COH_SUCCESS;
}

coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *alpha = coh_ref_ptr(args[0]), *beta = coh_ref_ptr(args[1]);
  const float *phi = coh_ref_ptr(args[2]), *q = coh_ref_ptr(args[3]);
  const int *cell = coh_ref_ptr(args[4]);
  float *phi_b = coh_ref_ptr(args[5]);
  const int count = args[6].v.i32;
  for (int i = 0; i < count; i++)
    phi_b[i] = (float)((double)alpha[i] * phi[cell[i]] + (double)beta[i] * q[i]);
  return COH_SUCCESS;
}
