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

/* The precomputed coefficients of one level (include/coh/polygrid.h gives the formulas). */
typedef struct coh_polygrid_coefficients {
  float *weight;          /* 3 per node: the +x, +y, +z links (0 where a boundary node is) */
  float *diagonal;        /* per node: sum of the six link weights + mu V (phi': mu / kappa V) */
  float *source;          /* per node: s V, or NULL without a source */
  float *boundary_weight; /* per boundary node: its link's weight */
  float *alpha, *beta;    /* per boundary node: phi_b = alpha phi_cell + beta q, alpha stored as
                             1 - alpha (it is near 1 when d << C kappa; halves keep 1 - alpha) */
  int *cell;              /* per boundary node: its interior node */
  float *scale;           /* per node: phi' = scale phi (kappa), NULL in the conservative form */
  size_t degenerate;      /* links shorter than 1e-6 h */
  double volume, area;    /* sums of the cells' volumes and of the boundary nodes' areas */
} coh_polygrid_coefficients;
coh_status coh_polygrid_coefficients_compute(const coh_polygrid *g, coh_polygrid_form form,
                                             double C, const float *kappa, const float *mu,
                                             const float *source, coh_polygrid_coefficients *out);
void coh_polygrid_coefficients_free(coh_polygrid_coefficients *c);

/* The next coarser grid (res / 2): the same cubes, positions as the means of the 8 (2 x 2)
 * children, normals renormalised. */
coh_status coh_polygrid_coarsen(const coh_polygrid *fine, coh_polygrid *coarse);
/* The parent in the coarser grid of fine node n. */
size_t coh_polygrid_parent_node(const coh_polygrid *fine, size_t n);
/* A face's entry u + R v has the parent u/2 + (R/2)(v/2) in the same face of the coarser grid. */
static inline size_t coh_polygrid_face_parent(size_t R, size_t e) {
  return e % R / 2 + R / 2 * (e / R / 2);
}

/* The Fig. 6.13 error sum (L - L0)^2 / sum L0^2 of the radiance of phi_b (under q) against L0. */
double coh_polygrid_radiance_error(const float *phi_b, const float *q, const float *reference,
                                   size_t count, double C);

/* The position of entry f of block b's surface face d (the fitted one once fitted), and its cell
 * (node may be NULL): what coh_polygrid_boundary_position finds by searching, for callers that
 * walk the faces. */
void coh_polygrid_face_point(const coh_polygrid *g, size_t b, int d, int f, double *xyz,
                             size_t *node);

/* The link of node n across face d: the interior node there (>= 0), or -1 - i for boundary
 * node i (same arithmetic as the kernel). */
static inline long coh_polygrid_link(const coh_polygrid *g, size_t n, int d) {
  const size_t R = (size_t)g->res, R3 = R * R * R, b = n / R3, l = n % R3;
  const size_t loc[3] = {l % R, l / R % R, l / (R * R)}, stride[3] = {1, R, R * R};
  const int a = d / 2, up = d % 2;
  if (up ? loc[a] < R - 1 : loc[a] > 0) return (long)(up ? n + stride[a] : n - stride[a]);
  const int nb = g->neighbour[6 * b + (size_t)d];
  if (nb >= 0)
    return (long)((size_t)nb * R3 + (up ? l - (R - 1) * stride[a] : l + (R - 1) * stride[a]));
  const size_t u = loc[a == 0 ? 1 : 0], v = loc[a == 2 ? 1 : 2];
  return -1 - (long)((size_t)g->boundary_base[6 * b + (size_t)d] + u + R * v);
}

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

/* The boundary node of entry f of block b's face d (its base + f), and the outward normal of
 * boundary node i (the fitted one once fitted, else the face's axis). */
void coh_polygrid_boundary_normal(const coh_polygrid *g, size_t b, int d, int f, double *normal);

/* The far end of node n's link d (link = coh_polygrid_link(g, n, d)): an interior node's or a
 * boundary node's position. */
void coh_polygrid_link_end(const coh_polygrid *g, size_t n, int d, long link, double *x);
/* The determinant of node p's local frame (the vectors from its -a to its +a link end). */
double coh_polygrid_frame_determinant(const coh_polygrid *g, size_t p);
/* A mask of the nodes with a non-positive frame determinant (freed by the caller). */
coh_status coh_polygrid_inverted_nodes(const coh_polygrid *g, unsigned char **out);

/* Depth of every node below the surface: h/2 plus h per cell step to the nearest cell with a
 * boundary node (breadth-first through the grid). */
coh_status coh_polygrid_depths(const coh_polygrid *g, double *depth);

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range);
coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range);
coh_status coh_polygrid_relax_interior_half_ref(const coh_arg *args, const coh_range *range);
coh_status coh_polygrid_relax_boundary_half_ref(const coh_arg *args, const coh_range *range);

#endif
