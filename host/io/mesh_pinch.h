/* Internal to the mesh module: the fans of triangles around each vertex (host/io/mesh_pinch.c). */
#ifndef COH_MESH_PINCH_H
#define COH_MESH_PINCH_H

#include "coh/mesh.h"

/* Counts the vertices of a closed mesh whose triangles form more than one fan (edge-connected
 * around the vertex); *first gets the lowest. */
coh_status coh_mesh_count_pinches(const coh_mesh *mesh, size_t *count, unsigned *first);

#endif
