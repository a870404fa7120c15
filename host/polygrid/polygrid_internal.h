/* Internal: the polygrid relaxation ops (kernels/polygrid_relax.cl, twins in relax_ref.c) and
 * the packing arithmetic they share. */
#ifndef COH_POLYGRID_INTERNAL_H
#define COH_POLYGRID_INTERNAL_H

#include "coh/polygrid.h"
#include "diffusion/light_internal.h"
#include "runtime/op.h"

/* The local cell (within its block) of entry f = u + R v of face d (axis d/2, side d%2); u, v run
 * along the other two axes in increasing order. Same arithmetic as the kernel. */
static inline size_t coh_polygrid_face_cell(int R, int d, int f) {
  const int a = d / 2, u = f % R, v = f / R, side = d % 2 ? R - 1 : 0;
  int loc[3];
  loc[a] = side;
  loc[a == 0 ? 1 : 0] = u;
  loc[a == 2 ? 1 : 2] = v;
  return (size_t)loc[0] + (size_t)R * ((size_t)loc[1] + (size_t)R * (size_t)loc[2]);
}

/* The radiance at a boundary node from its phi_b and q (L_i = q (1 - F_dr) / 4): the engine's
 * eq. 8.9 with the coefficients of the regular-grid outputs. */
static inline double coh_polygrid_radiance_at(const coh_diffusion_light_coefficients *k, double ft,
                                              double phi_b, double q) {
  return ft * (k->rad_phi * phi_b - k->rad_light * q * (1.0 - k->fdr) / 4.0);
}

/* Relaxation with nodes held at their initial value (fixed[n] != 0; NULL: none) and, with a
 * reference, the error stop of coh_polygrid_relax_to. */
coh_status coh_polygrid_relax_fixed(coh_ctx *ctx, const coh_polygrid *g, double C,
                                    const float *kappa, const float *mu, const float *source,
                                    const unsigned char *fixed, const float *q, int max_sweeps,
                                    double tol, const float *reference, double error_target,
                                    float *phi, float *phi_b, coh_polygrid_solve_report *report);

/* The position of entry f of block b's surface face d, and its cell (node may be NULL): what
 * coh_polygrid_boundary_position finds by searching, for callers that walk the faces. */
void coh_polygrid_face_point(const coh_polygrid *g, size_t b, int d, int f, double *xyz,
                             size_t *node);

/* The node across face d of node n, or -1 where a boundary node is (same arithmetic as the
 * kernel). */
static inline long coh_polygrid_neighbour(const coh_polygrid *g, size_t n, int d) {
  const size_t R = (size_t)g->res, R3 = R * R * R, b = n / R3, l = n % R3;
  const size_t loc[3] = {l % R, l / R % R, l / (R * R)}, stride[3] = {1, R, R * R};
  const int a = d / 2, up = d % 2;
  if (up ? loc[a] < R - 1 : loc[a] > 0) return (long)(up ? n + stride[a] : n - stride[a]);
  const int nb = g->neighbour[6 * b + (size_t)d];
  if (nb < 0) return -1;
  return (long)((size_t)nb * R3 + (up ? l - (R - 1) * stride[a] : l + (R - 1) * stride[a]));
}

/* Depth of every node below the surface: h/2 plus h per cell step to the nearest cell with a
 * boundary node (breadth-first through the grid). */
coh_status coh_polygrid_depths(const coh_polygrid *g, double *depth);

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range);
coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range);

#endif
