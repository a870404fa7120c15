/* cpu-ref twins of kernels/polygrid_relax.cl (double inside, the same formulas). */
#include <stddef.h>

#include <stdint.h>

#include "core/error.h"
#include "core/half.h"
#include "polygrid/polygrid_internal.h"

/* A coefficient of either storage (the kernels' LOAD_FLOAT / LOAD_HALF). */
static double load(const void *p, size_t i, int half) {
  return half ? coh_half_to_float(((const uint16_t *)p)[i]) : ((const float *)p)[i];
}

static coh_status relax_interior(const coh_arg *args, int half) {
  const void *weight = coh_ref_ptr(args[0]), *diagonal = coh_ref_ptr(args[1]);
  const float *source = coh_ref_ptr(args[2]), *phi_in = coh_ref_ptr(args[3]);
  const float *phi_b = coh_ref_ptr(args[4]);
  float *phi_out = coh_ref_ptr(args[5]);
  const int *neighbour = coh_ref_ptr(args[6]), *base = coh_ref_ptr(args[7]);
  const unsigned char *fixed = coh_ref_ptr(args[8]);
  const void *boundary_weight = coh_ref_ptr(args[9]);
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
        sum += load(weight, (size_t)(3 * (up ? n : q) + a), half) * phi_in[q];
      } else {
        const int i = base[6 * b + d] + loc[a == 0 ? 1 : 0] + R * loc[a == 2 ? 1 : 2];
        sum += load(boundary_weight, (size_t)i, half) * phi_b[i];
      }
    }
    phi_out[n] = (float)(sum / load(diagonal, (size_t)n, half));
  }
  return COH_SUCCESS;
}

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return relax_interior(args, 0);
}

coh_status coh_polygrid_relax_interior_half_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return relax_interior(args, 1);
}

static coh_status relax_boundary(const coh_arg *args, int half) {
  const void *alpha = coh_ref_ptr(args[0]), *beta = coh_ref_ptr(args[1]); /* 1 - alpha */
  const float *phi = coh_ref_ptr(args[2]), *q = coh_ref_ptr(args[3]);
  const int *cell = coh_ref_ptr(args[4]);
  float *phi_b = coh_ref_ptr(args[5]);
  const int count = args[6].v.i32;
  for (int i = 0; i < count; i++)
    phi_b[i] = (float)(phi[cell[i]] - load(alpha, (size_t)i, half) * phi[cell[i]] +
                       load(beta, (size_t)i, half) * q[i]);
  return COH_SUCCESS;
}

coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return relax_boundary(args, 0);
}

coh_status coh_polygrid_relax_boundary_half_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return relax_boundary(args, 1);
}
