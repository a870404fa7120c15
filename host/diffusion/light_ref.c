/* cpu-ref twins of kernels/diffusion_light.cl, in double. */
#include <stddef.h>

#include "core/error.h"
#include "diffusion/light_internal.h"

coh_status coh_diffusion_rhs_light_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *light = coh_ref_ptr(args[0]);
  float *b = coh_ref_ptr(args[1]);
  const int nx = args[2].v.i32, ny = args[3].v.i32, nz = args[4].v.i32, k = args[5].v.i32;
  const double hx = args[6].v.f32, hy = args[7].v.f32, scale = args[8].v.f32;
  if (k < 0 || k >= nz) return COH_SUCCESS;
  for (int j = 0; j < ny; j++)
    for (int i = 0; i < nx; i++) {
      const double ex = hx * ((i == 0 || i == nx - 1) ? 0.5 : 1.0);
      const double ey = hy * ((j == 0 || j == ny - 1) ? 0.5 : 1.0);
      const size_t m = (size_t)i + (size_t)nx * (size_t)j;
      const size_t p = m + (size_t)nx * (size_t)ny * (size_t)k;
      b[p] = (float)((double)b[p] + ex * ey * (double)light[m] * scale);
    }
  return COH_SUCCESS;
}

coh_status coh_diffusion_face_outputs_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *phi = coh_ref_ptr(args[0]), *light = coh_ref_ptr(args[1]);
  float *radiance = coh_ref_ptr(args[2]), *exitance = coh_ref_ptr(args[3]);
  const int count = args[4].v.i32;
  const double rp = args[5].v.f32, rl = args[6].v.f32, ep = args[7].v.f32, el = args[8].v.f32;
  for (int m = 0; m < count; m++) {
    radiance[m] = (float)(rp * phi[m] - rl * light[m]);
    exitance[m] = (float)(ep * phi[m] - el * light[m]);
  }
  return COH_SUCCESS;
}
