/* Triangle meshes: read through Assimp (OBJ, OFF, PLY, STL, glTF, ...) into one indexed type with
 * duplicate vertices welded; written as PLY (binary little-endian, optional per-vertex colours)
 * or STL (binary). Writes are atomic (temporary + rename). */
#ifndef COH_MESH_H
#define COH_MESH_H

#include <stddef.h>

#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_mesh {
  size_t vertex_count;
  size_t triangle_count;
  float *positions;    /* 3 per vertex */
  float *colors;       /* 3 per vertex in [0,1], or NULL */
  unsigned *triangles; /* 3 vertex indices per triangle, counter-clockwise seen from outside */
} coh_mesh;

typedef struct coh_mesh_topology {
  size_t edge_count;           /* undirected edges */
  size_t boundary_edges;       /* edges used by exactly one triangle */
  size_t non_manifold_edges;   /* edges used by three or more triangles */
  size_t inconsistent_edges;   /* edges whose two triangles traverse it in the same direction */
  size_t degenerate_triangles; /* triangles with a repeated vertex index */
  size_t components;           /* connected components (by shared edges) */
  long euler_characteristic;   /* V - E + F */
  int closed;                  /* no boundary, no non-manifold, no inconsistent edges */
  unsigned first_bad_edge[2];  /* the lowest such edge's vertices (when one of the three counts) */
  size_t pinched_vertices;     /* closed meshes: vertices whose triangles form several fans */
  unsigned first_pinch;        /* the lowest pinched vertex (when pinched_vertices) */
} coh_mesh_topology;

/* What coh_mesh_split_pinches did: a vertex whose triangles form k > 1 fans (surfaces that meet
 * only there, as welding coincident vertices makes) becomes k vertices, each moved a quarter of
 * the way towards the centre of its own fan's ring so that the surfaces part. */
typedef struct coh_mesh_pinch_report {
  size_t split_vertices; /* pinched vertices split */
  size_t added_vertices; /* copies made */
  unsigned first;        /* the first split vertex (when split_vertices) */
  float first_position[3];
  double largest_move; /* mesh units */
} coh_mesh_pinch_report;

/* Scales positions by unit_mm (mesh units to millimetres; 1 keeps them). Empty meshes, files
 * Assimp cannot parse and meshes without triangles are COH_ERROR_BAD_INPUT naming the file. */
COH_API coh_status coh_mesh_read(const char *path, double unit_mm, coh_mesh *out);
COH_API coh_status coh_mesh_topology_check(const coh_mesh *mesh, coh_mesh_topology *out);
/* COH_ERROR_BAD_INPUT with the counts in the message when the mesh is not closed and manifold. */
COH_API coh_status coh_mesh_require_closed(const coh_mesh *mesh, const char *what);
/* Splits the pinched vertices of a closed mesh (see coh_mesh_pinch_report); a mesh without them
 * is left as it is. */
COH_API coh_status coh_mesh_split_pinches(coh_mesh *mesh, coh_mesh_pinch_report *report);
/* The first pair of triangles that cross each other (an edge of one through the other's
 * interior; *found 0 when there is none). Coplanar overlaps are not looked for. */
COH_API coh_status coh_mesh_find_self_intersection(const coh_mesh *mesh, int *found,
                                                   size_t pair[2]);
COH_API coh_status coh_mesh_write_ply(const char *path, const coh_mesh *mesh);
COH_API coh_status coh_mesh_write_stl(const char *path, const coh_mesh *mesh);
COH_API void coh_mesh_free(coh_mesh *mesh);

#ifdef __cplusplus
}
#endif
#endif
