/* Jacobi relaxation on a packed polygrid (include/coh/polygrid.h, docs/polygrid.md): cells in
 * R-slice blocks (node b R^3 + z R^2 + y R + x), neighbours inside a block at offsets 1, R, R^2,
 * across a cube face through the block's 6-entry table, boundary nodes of a surface face at the
 * block's base + u + R v. The link weights are precomputed (host/polygrid/coefficients.c): node
 * n holds those of its +x, +y, +z links (a -x link's weight is its neighbour's +x entry), a
 * boundary node that of its one link; diagonal = sum of the weights + mu V. The same kernels
 * relax both forms (conservative phi, thesis phi' = kappa phi). Twins in host/polygrid/relax_ref.c.
 */
#pragma OPENCL FP_CONTRACT OFF

/* Both storages: float (LOAD_FLOAT) and 16-bit halves read by vload_half (no cl_khr_fp16 needed;
 * the host scales a level's weights and diagonals into (0, 1] first). */
#define LOAD_FLOAT(p, i) ((p)[i])
#define LOAD_HALF(p, i) vload_half((i), (p))

#define COH_PG_RELAX_INTERIOR(NAME, T, LOAD)                                                       \
  __kernel void NAME(__global const T *weight, __global const T *diagonal,                         \
                     __global const float *source, __global const float *phi_in,                   \
                     __global const float *phi_b, __global float *phi_out,                         \
                     __global const int *neighbour, __global const int *boundary_base,             \
                     __global const uchar *fixed, __global const T *boundary_weight, int R,        \
                     int nodes, int has_source) {                                                  \
    const int n = (int)get_global_id(0);                                                           \
    if (n >= nodes) return;                                                                        \
    if (fixed[n]) { /* the adaptive scheme: kept at its initial value */                           \
      phi_out[n] = phi_in[n];                                                                      \
      return;                                                                                      \
    }                                                                                              \
    const int R3 = R * R * R, b = n / R3, l = n % R3;                                              \
    const int loc[3] = {l % R, (l / R) % R, l / (R * R)};                                          \
    const int stride[3] = {1, R, R * R};                                                           \
    float sum = has_source ? source[n] : 0.0f;                                                     \
    for (int d = 0; d < 6; d++) {                                                                  \
      const int a = d / 2, up = d % 2, c = loc[a];                                                 \
      if (up ? c < R - 1 : c > 0) {                                                                \
        const int q = up ? n + stride[a] : n - stride[a];                                          \
        sum += LOAD(weight, 3 * (up ? n : q) + a) * phi_in[q];                                     \
        continue;                                                                                  \
      }                                                                                            \
      const int nb = neighbour[6 * b + d];                                                         \
      if (nb >= 0) {                                                                               \
        const int q = nb * R3 + l + (up ? -(R - 1) : (R - 1)) * stride[a];                         \
        sum += LOAD(weight, 3 * (up ? n : q) + a) * phi_in[q];                                     \
      } else {                                                                                     \
        const int i = boundary_base[6 * b + d] + loc[a == 0 ? 1 : 0] + R * loc[a == 2 ? 1 : 2];    \
        sum += LOAD(boundary_weight, i) * phi_b[i];                                                \
      }                                                                                            \
    }                                                                                              \
    phi_out[n] = sum / LOAD(diagonal, n);                                                          \
  }

/* The Robin condition at every boundary node: phi_b = alpha phi_cell + beta q, written
 * phi_cell - (1 - alpha) phi_cell + beta q with 1 - alpha stored (alpha is near 1). */
#define COH_PG_RELAX_BOUNDARY(NAME, T, LOAD)                                                       \
  __kernel void NAME(__global const T *one_minus_alpha, __global const T *beta,                    \
                     __global const float *phi, __global const float *q, __global const int *cell, \
                     __global float *phi_b, int count) {                                           \
    const int i = (int)get_global_id(0);                                                           \
    if (i >= count) return;                                                                        \
    const float p = phi[cell[i]];                                                                  \
    phi_b[i] = p - LOAD(one_minus_alpha, i) * p + LOAD(beta, i) * q[i];                            \
  }

COH_PG_RELAX_INTERIOR(coh_polygrid_relax_interior, float, LOAD_FLOAT)
COH_PG_RELAX_INTERIOR(coh_polygrid_relax_interior_half, half, LOAD_HALF)
COH_PG_RELAX_BOUNDARY(coh_polygrid_relax_boundary, float, LOAD_FLOAT)
COH_PG_RELAX_BOUNDARY(coh_polygrid_relax_boundary_half, half, LOAD_HALF)
