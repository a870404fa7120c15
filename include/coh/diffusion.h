/* Regular-grid diffusion (thesis eq. 6.2 / 8.7 with the Robin boundary of eq. 8.8).
 *
 * Grid: vertex-centred. Node (i,j,k) sits at (i*hx, j*hy, k*hz), i = 0..nx-1, and carries the
 * material (kappa, mu), as the thesis samples material on grid nodes. Arrays are x-fastest:
 * index = i + nx*(j + ny*k); k = 0 is the front (lit) face z = 0. Lengths in mm, kappa in mm,
 * mu in 1/mm. Every dimension needs at least 2 nodes; spacing may be anisotropic.
 *
 * Discretisation: finite volumes on the dual cells (half cells on faces, quarter cells on edges,
 * eighth cells on corners), which keeps the matrix symmetric positive definite:
 *   (A phi)_p = sum_{q in N(p)} g_pq (phi_p - phi_q) + (sum_{faces f of p} a_f / (2C)) phi_p
 *               + mu_p V_p phi_p
 *   g_pq  = kappa_pq a_pq / h_axis,   kappa_pq = 2 kappa_p kappa_q / (kappa_p + kappa_q)
 *           (harmonic mean: the flux through a jump is continuous; 0 when both are 0)
 *   a_pq  = the dual-cell cross-section normal to the link, e.g. for an x-link
 *           hy*w(j,ny) * hz*w(k,nz), with w = 1/2 on the first and last node of an axis, else 1
 *   V_p   = hx w(i,nx) * hy w(j,ny) * hz w(k,nz)
 *   a_f   = the area of the dual cell's face on the domain boundary (1, 2 or 3 faces for face,
 *           edge and corner nodes).
 * The Robin condition phi + 2 C kappa dphi/dn = q, with q = 4 L_i / (1 - F_dr), enters as the
 * outward flux kappa dphi/dn = (q - phi) / (2C) through each boundary face: the a_f/(2C) term
 * above, and a_f q_f / (2C) on the right-hand side, b_p = sum_f a_f q_f / (2C) + s_p V_p.
 * A phi = b is the discrete form of -div(kappa grad phi) + mu phi = s integrated over dual cells
 * (rows scaled by cell volume); a peer solver given this matrix and b sees the same system. */
#ifndef COH_DIFFUSION_H
#define COH_DIFFUSION_H

#include "coh/context.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_grid {
  int nx, ny, nz;    /* node counts, each >= 2 */
  double hx, hy, hz; /* node spacing in mm, > 0 */
} coh_grid;

COH_API size_t coh_grid_nodes(const coh_grid *grid);
/* COH_ERROR_INVALID_ARGUMENT naming the offending field. */
COH_API coh_status coh_grid_validate(const coh_grid *grid);

/* Fresnel diffuse reflectance F_dr and the boundary constant C = (1 + F_dr) / (1 - F_dr). */
typedef enum coh_fdr_formula {
  COH_FDR_GROENHUIS, /* Groenhuis et al. 1983 / Egan polynomial: -1.440/eta^2 + 0.710/eta + 0.668
                        + 0.0636 eta; C(1.3) = 2.60 */
} coh_fdr_formula;
COH_API double coh_fresnel_diffuse_reflectance(double eta, coh_fdr_formula formula);
COH_API double coh_boundary_constant(double eta, coh_fdr_formula formula);

/* y = A x (float32 on the device; the cpu-ref twin computes in double). Host convenience form:
 * arrays of coh_grid_nodes(grid) floats; kappa >= 0, mu >= 0, C > 0 (NaN or negative coefficients
 * are refused with COH_ERROR_BAD_INPUT naming the first bad node). */
COH_API coh_status coh_diffusion_apply(coh_ctx *ctx, const coh_grid *grid, double C,
                                       const float *kappa, const float *mu, const float *x,
                                       float *y);

/* Enqueue form over buffers (coh_buffer_wrap() makes a caller's cl_mem one): no validation of the
 * coefficient values (they are on the device), no blocking. */
COH_API coh_status coh_diffusion_apply_enqueue(coh_ctx *ctx, const coh_grid *grid, double C,
                                               coh_buffer *kappa, coh_buffer *mu, coh_buffer *x,
                                               coh_buffer *y, cl_uint wait_count,
                                               const cl_event *wait_list, cl_event *event);

#ifdef __cplusplus
}
#endif
#endif
