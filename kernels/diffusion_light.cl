/* The boundary source and the face outputs of the diffusion solve (include/coh/diffusion.h,
 * docs/diffusion-solver.md), in the engine's convention (thesis eq. 8.8-8.10):
 *   phi + 2 C kappa dphi/dn = q = 4 L_i / (1 - F_dr) on a lit face, so the dual-cell face of
 *   area a_f adds a_f q / (2C) = a_f L_i * 2 / ((1 - F_dr) C) to the right-hand side;
 *   L_d = (F_t / 4 pi) [(1 + 1/C) phi - 4 L_i / (1 + F_dr)]            (outgoing radiance)
 *   J   = (1 - F_dr) J+ = phi / (2C) - L_i / C                         (escaping flux)
 * Twins in host/diffusion/light_ref.c. */

/* b += a_f L_i scale on the face layer k = face_k (scale = 2 / ((1 - F_dr) C)); light is an
 * (ny, nx) map. Range: (nx, ny). */
__kernel void coh_diffusion_rhs_light(__global const float *light, __global float *b, int nx,
                                      int ny, int nz, int face_k, float hx, float hy, float scale) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1);
  if (i >= nx || j >= ny || face_k < 0 || face_k >= nz) return;
  const float ex = hx * ((i == 0 || i == nx - 1) ? 0.5f : 1.0f);
  const float ey = hy * ((j == 0 || j == ny - 1) ? 0.5f : 1.0f);
  const size_t m = (size_t)i + (size_t)nx * (size_t)j;
  const size_t p = m + (size_t)nx * (size_t)ny * (size_t)face_k;
  b[p] += (ex * ey) * light[m] * scale;
}

/* Pointwise on (ny, nx) maps of the face layer: radiance = rad_phi phi - rad_light L_i,
 * exitance = exit_phi phi - exit_light L_i. Range: nx * ny. */
__kernel void coh_diffusion_face_outputs(__global const float *phi, __global const float *light,
                                         __global float *radiance, __global float *exitance,
                                         int count, float rad_phi, float rad_light, float exit_phi,
                                         float exit_light) {
  const int m = (int)get_global_id(0);
  if (m >= count) return;
  const float f = phi[m], l = light[m];
  radiance[m] = rad_phi * f - rad_light * l;
  exitance[m] = exit_phi * f - exit_light * l;
}
