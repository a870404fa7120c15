/* Internal: the face indices of an ASCII OFF file, checked before Assimp reads it. */
#ifndef COH_IO_MESH_OFF_H
#define COH_IO_MESH_OFF_H

#include "coh/status.h"

/* Assimp's OFF reader clamps a face index that is negative or past the vertex count to a valid
 * one, so a damaged file would come back as a mesh with wrong geometry. When path is an ASCII OFF
 * file, every face index is checked against the header's vertex count (COH_ERROR_BAD_INPUT naming
 * the face, the index and the count). Anything else (another format, binary OFF, a file that
 * ends early) is left to Assimp, which reports it in its own words. */
coh_status coh_mesh_off_check_indices(const char *path);

#endif
