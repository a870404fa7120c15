/* Internal to the polycube (host/polygrid/polycube*.c): the lattice helpers shared by the
 * voxelisation, the topology-keeping carving and the topology check. */
#ifndef COH_POLYCUBE_INTERNAL_H
#define COH_POLYCUBE_INTERNAL_H

#include "coh/polygrid.h"

static inline size_t polycube_at(const coh_polycube *p, int i, int j, int k) {
  return (size_t)i + (size_t)p->nx * ((size_t)j + (size_t)p->ny * (size_t)k);
}

/* 1 for an occupied cube, 0 outside the lattice or empty. */
static inline int polycube_occ(const coh_polycube *p, int i, int j, int k) {
  if (i < 0 || j < 0 || k < 0 || i >= p->nx || j >= p->ny || k >= p->nz) return 0;
  return p->occupied[polycube_at(p, i, j, k)];
}

/* Occupancy of the 8 cubes around lattice vertex (x, y, z): bit dx + 2 dy + 4 dz for the cube
 * (x - 1 + dx, y - 1 + dy, z - 1 + dz). */
unsigned polycube_corner_mask(const coh_polycube *p, int x, int y, int z);
/* Whether the boundary squares around a vertex with corner mask m form one disc (or none), and
 * no edge through the vertex has its four cubes in a diagonal pattern. */
int polycube_corner_manifold(unsigned m);

/* coh_polycube_from_mesh without coh_polycube_check_mesh (the caller has run it). When the
 * topology check fails, out is freed but out->cubes keeps the rejected polycube's count. */
coh_status polycube_from_checked_mesh(const coh_mesh *mesh, double cube_size, coh_polycube *out);

/* Adds every cube that the mesh's triangles touch (closed triangle-box overlap). */
coh_status polycube_cover_surface(const coh_mesh *mesh, coh_polycube *p);
/* Removes occupied cubes not in keep[] (one flag per lattice cube) while each removal keeps the
 * polycube's homotopy type and its boundary a manifold; returns the cubes removed. */
size_t polycube_carve(coh_polycube *p, const unsigned char *keep);

#endif
