/* Polygrids in object volumes (thesis §6.4.1; docs/polygrid.md). This first part builds the
 * polycube that approximates an object: from a closed mesh by voxelisation at a chosen cube size,
 * keeping the mesh's topology (a genus-2 mesh gives a polycube with two holes), or from an
 * explicit list of cubes. The regular grids inside the cubes, their packing and the relaxation
 * come next (issue 5). */
#ifndef COH_POLYGRID_H
#define COH_POLYGRID_H

#include <stddef.h>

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

#ifdef __cplusplus
}
#endif
#endif
