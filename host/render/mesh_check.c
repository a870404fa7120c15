/* The mesh check the rasteriser and the colour transfer share. */
#include <math.h>

#include "core/error.h"
#include "render/render_internal.h"

coh_status render_check_mesh(const coh_mesh *mesh, const char *what) {
  if (!mesh->positions && mesh->vertex_count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: mesh without positions", what);
  if (!mesh->triangles && mesh->triangle_count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s: mesh without triangles", what);
  for (size_t t = 0; t < 3 * mesh->triangle_count; t++)
    if (mesh->triangles[t] >= mesh->vertex_count)
      return coh_fail(COH_ERROR_BAD_INPUT, "%s: triangle %zu uses vertex %u of %zu", what, t / 3,
                      mesh->triangles[t], mesh->vertex_count);
  for (size_t i = 0; i < 3 * mesh->vertex_count; i++)
    if (!isfinite(mesh->positions[i]))
      return coh_fail(COH_ERROR_BAD_INPUT, "%s: vertex %zu has a non-finite position", what, i / 3);
  return COH_SUCCESS;
}
