/* Polygrids in object volumes (thesis §6.4.1; docs/polygrid.md). This first part builds the
 * polycube that approximates an object: from a closed mesh by voxelisation at a chosen cube size,
 * keeping the mesh's topology (a genus-2 mesh gives a polycube with two holes), or from an
 * explicit list of cubes. The regular grids inside the cubes, their packing and the relaxation
 * come next (issue 5). */
#ifndef COH_POLYGRID_H
#define COH_POLYGRID_H

#include <stddef.h>

#include "coh/context.h"
#include "coh/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Cubes on a lattice: cube (i, j, k) spans origin + cube_size * [i, i+1] x [j, j+1] x [k, k+1]
 * (mesh units); occupied[i + nx (j + ny k)] is 1 for a cube of the polycube. */
typedef struct coh_polycube {
  int nx, ny, nz;
  double origin[3];
  double cube_size;
  unsigned char *occupied;
  size_t cubes;       /* occupied cubes */
  size_t added_cubes; /* from_mesh: cubes added to mend edge or corner contacts (in cubes) */
} coh_polycube;

/* The topology of the polycube's boundary surface (the union of its closed cubes). */
typedef struct coh_polycube_topology {
  size_t faces, edges, vertices; /* boundary squares, their edges and corners */
  size_t non_manifold_edges;     /* edges of four boundary squares (cubes meeting at an edge) */
  size_t non_manifold_vertices;  /* corners where the surface is not a disc (cubes touching at a
                                    corner or pinched) */
  size_t components;             /* connected pieces of solid (face-adjacent cubes) */
  long euler_characteristic;     /* V - E + F of the boundary surface */
  long genus;                    /* sum of genera: components - chi / 2 (when manifold) */
} coh_polycube_topology;

/* Voxelises a closed mesh (coh_mesh_require_closed) with cubes of cube_size: a cube belongs to
 * the polycube when its centre is inside the mesh (ray parity along the three axes, majority of
 * the three). Cubes that meet only along an edge or at a corner (thin parts) are mended by adding
 * the empty cube there with the most occupied neighbours (counted in added_cubes). Then checks
 * the topology: the polycube's boundary must be a manifold surface with
 * the mesh's Euler characteristic per component, else COH_ERROR_BAD_INPUT saying what differs and
 * that a smaller cube size is needed. */
COH_API coh_status coh_polycube_from_mesh(const coh_mesh *mesh, double cube_size,
                                          coh_polycube *out);
/* From count cubes (3 ints each: i, j, k >= 0), duplicates refused. */
COH_API coh_status coh_polycube_from_list(const int *ijk, size_t count, double cube_size,
                                          const double origin[3], coh_polycube *out);
COH_API coh_status coh_polycube_topology_check(const coh_polycube *polycube,
                                               coh_polycube_topology *out);
/* The boundary surface as a closed triangle mesh (two triangles per boundary square, outward
 * counter-clockwise), for PLY output and pictures. */
COH_API coh_status coh_polycube_surface(const coh_polycube *polycube, coh_mesh *out);
COH_API void coh_polycube_free(coh_polycube *polycube);

/* ---- The polygrid of a polycube (axis-aligned: before the mapping to the object surface) ----
 *
 * Every cube holds R x R x R cells of edge h = cube_size / R; a node at each cell centre
 * ("interior nodes"), and a boundary node at the centre of every cell face on the polycube's
 * surface, linked to exactly one interior node: its cell, at d = h/2 along the inward normal.
 * Packing (Fig. 6.7): cubes in scanline order, each an R-slice block of R x R, so node
 * b R^3 + z R^2 + y R + x; neighbours inside a block are at offsets 1, R, R^2, across a cube face
 * through a 6-entry table per cube (no per-node connectivity); the boundary nodes of a cube face
 * without a neighbour are R x R consecutive entries at a per-cube-face base. */
typedef struct coh_polygrid {
  int res;          /* R */
  double h;         /* cell edge */
  double origin[3]; /* of the polycube lattice */
  double cube_size;
  size_t cubes;       /* blocks */
  int *cube_ijk;      /* 3 per block */
  int *neighbour;     /* 6 per block (-x, +x, -y, +y, -z, +z): a block, or -1 (surface) */
  int *boundary_base; /* 6 per block: the first boundary node of that face, or -1 */
  size_t nodes;       /* cubes * R^3 */
  size_t boundary;    /* boundary nodes */
} coh_polygrid;

COH_API coh_status coh_polygrid_from_polycube(const coh_polycube *polycube, int res,
                                              coh_polygrid *out);
COH_API void coh_polygrid_free(coh_polygrid *grid);
/* Cell centre of node n and the position of boundary node b (3 doubles each). */
COH_API void coh_polygrid_node_position(const coh_polygrid *grid, size_t n, double *xyz);
COH_API void coh_polygrid_boundary_position(const coh_polygrid *grid, size_t b, double *xyz,
                                            size_t *node);

/* Relaxation of the conservative form div(kappa grad phi) - mu phi + s = 0 with the engine's Robin
 * condition phi + 2 C kappa dphi/dn = q (q = 4 L_i / (1 - F_dr)) on the polygrid: link weights
 * h kappa_pq (harmonic face kappa) between cells, 2 h kappa_p to a boundary node, whose value is
 *   phi_b = (4 C kappa_p phi_p + h q_b) / (4 C kappa_p + h)
 * (the thesis' boundary update with d = h/2). Jacobi sweeps with ping-pong buffers, interior
 * nodes then boundary nodes (two ops, OpenCL and cpu-ref). kappa, mu, source: per node (source
 * per unit volume, may be NULL); q: per boundary node. phi (nodes) and phi_b (boundary) are the
 * initial guess and the result. Stops after max_sweeps or when the largest change of a sweep is
 * below tol times the largest |phi|. */
typedef struct coh_polygrid_solve_report {
  int sweeps;
  double last_change; /* max |change| / max |phi| of the last sweep */
  double error; /* with a reference: the relative L2 error of the boundary radiance, else -1 */
  size_t active_nodes; /* interior nodes updated by each sweep (the adaptive scheme fixes some) */
  double seconds;
} coh_polygrid_solve_report;
COH_API coh_status coh_polygrid_relax(coh_ctx *ctx, const coh_polygrid *grid, double C,
                                      const float *kappa, const float *mu, const float *source,
                                      const float *q, int max_sweeps, double tol, float *phi,
                                      float *phi_b, coh_polygrid_solve_report *report);
/* The same, stopping instead as soon as the error of Fig. 6.13 — the relative L2 difference of
 * the boundary radiance (eq. 8.9, F_t = 1) from that of `reference`, a converged phi_b (boundary
 * floats) under the same light — is <= error_target (checked every 16 sweeps), or after
 * max_sweeps. */
COH_API coh_status coh_polygrid_relax_to(coh_ctx *ctx, const coh_polygrid *grid, double C,
                                         const float *kappa, const float *mu, const float *source,
                                         const float *q, int max_sweeps, const float *reference,
                                         double error_target, float *phi, float *phi_b,
                                         coh_polygrid_solve_report *report);

/* Incident light of a directional light travelling along `direction` (normalised inside) with
 * transmitted irradiance E on a face facing it: q_b = 4 E cos(theta) / (1 - F_dr) at boundary
 * nodes whose outward normal n has cos(theta) = -n . direction > 0 and whose ray towards the
 * light leaves the polycube's lattice without entering a cube (the shadow test, against the
 * polycube itself); 0 elsewhere. */
COH_API void coh_polygrid_directional_light(const coh_polygrid *grid, const coh_polycube *polycube,
                                            double C, const double direction[3], double irradiance,
                                            float *q);

/* Outgoing radiance at the boundary nodes, eq. 8.9 of the engine's convention with F_t = ft:
 * L = ft [(1 + 1/C) phi_b - 4 L_i / (1 + F_dr)] / (4 pi), L_i = q (1 - F_dr) / 4. */
COH_API void coh_polygrid_radiance(const coh_polygrid *grid, double C, double ft,
                                   const float *phi_b, const float *q, float *radiance);

/* ---- Hierarchy (§6.4.3): the same polycube with R, R/2, R/4, ... cells per cube ----
 * Coarser material: the mean of the 8 children (boundary q: of the 2 x 2 children); a level's
 * solution initialises the next finer one by injection (each child takes its parent's value). */
typedef struct coh_polygrid_hierarchy_report {
  int levels;
  int sweeps[8];       /* per level, coarsest first */
  size_t nodes[8];     /* interior + boundary nodes per level, coarsest first */
  size_t active[8];    /* of which updated by each sweep (active interior + boundary) */
  double node_updates; /* sum over levels of sweeps x nodes */
  double error;        /* the finest level's radiance error against the reference */
  double seconds;
} coh_polygrid_hierarchy_report;
/* levels >= 1 (R must be divisible by 2^(levels-1)); coarse levels relax until their change per
 * sweep is below coarse_tol (at most max_sweeps), the finest until its error against reference
 * is <= error_target (without a reference: like the coarse levels). The adaptive scheme:
 * fix_below (NULL: off) gives per level, finest first, a depth below the surface past which that
 * level's nodes keep the value injected from the coarser level (<= 0: none fixed; the coarsest
 * level is always relaxed whole). Depth: h/2 plus h per cell step to the nearest surface cell.
 * kappa, mu, source (may be NULL) per finest node, q per finest boundary node. */
COH_API coh_status coh_polygrid_solve_hierarchical(
    coh_ctx *ctx, const coh_polycube *polycube, int res, int levels, double C, const float *kappa,
    const float *mu, const float *source, const float *q, int max_sweeps, double coarse_tol,
    const double *fix_below, const float *reference, double error_target, float *phi, float *phi_b,
    coh_polygrid_hierarchy_report *report);

#ifdef __cplusplus
}
#endif
#endif
