/* Internal: a uniform grid of a mesh's triangles for the polygrid's geometric queries — the
 * closest surface point (projection of boundary nodes) and ray hits (projection along the
 * polycube's normals, shadow tests). */
#ifndef COH_POLYGRID_MESH_INDEX_H
#define COH_POLYGRID_MESH_INDEX_H

#include <stddef.h>

#include "coh/mesh.h"
#include "coh/status.h"

typedef struct coh_mesh_index {
  const coh_mesh *mesh;
  double lo[3], cell;
  int n[3];
  size_t *start; /* per cell, into items (n0 n1 n2 + 1 entries) */
  unsigned *items;
  float *vertex_normal; /* 3 per vertex: area-weighted, unit, outward */
  int inside_out;       /* the triangles wind clockwise seen from outside (normals flipped) */
} coh_mesh_index;

coh_status coh_mesh_index_build(const coh_mesh *mesh, coh_mesh_index *out);
void coh_mesh_index_free(coh_mesh_index *index);

/* The closest point on the surface to x, its interpolated (vertex-normal) unit normal, and the
 * squared distance. */
double coh_mesh_index_closest(const coh_mesh_index *index, const double *x, double *point,
                              double *normal);
/* The nearest hit of the ray origin + t dir, 0 < t <= t_max (dir unit), or -1; normal (may be
 * NULL): the interpolated normal there. */
double coh_mesh_index_ray(const coh_mesh_index *index, const double *origin, const double *dir,
                          double t_max, double *normal);

#endif
