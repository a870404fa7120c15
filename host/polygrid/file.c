/* The polygrid file (docs/polygrid.md "File"), little-endian:
 *   "COHPGRD1" | int32 R, cubes, fitted, 0 | float64 cube_size, origin[3] |
 *   uint64 mesh vertices V, triangles T | int32 cube i, j, k (3 per cube, scanline order) |
 *   fitted: float32 positions (3 per node), boundary positions, boundary normals (3 per boundary
 *   node) | float32 mesh positions (3 V) | uint32 triangles (3 T).
 * The block tables and node counts are rebuilt from the cubes, so they cannot disagree. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "io/atomic_file.h"
#include "io/read_file.h"
#include "polygrid/polygrid_internal.h"

static const char MAGIC[8] = {'C', 'O', 'H', 'P', 'G', 'R', 'D', '1'};

coh_status coh_polygrid_save(const char *path, const coh_polygrid *g, const coh_mesh *mesh) {
  if (!path || !g || !g->cube_ijk)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid save: NULL argument");
  coh_atomic_file f;
  coh_status st = coh_atomic_open(&f, path);
  if (st != COH_SUCCESS) return st;
  const int32_t head[4] = {g->res, (int32_t)g->cubes, g->position != NULL, 0};
  const double geo[4] = {g->cube_size, g->origin[0], g->origin[1], g->origin[2]};
  const uint64_t counts[2] = {mesh ? mesh->vertex_count : 0, mesh ? mesh->triangle_count : 0};
  fwrite(MAGIC, 1, sizeof MAGIC, f.fp);
  fwrite(head, sizeof head, 1, f.fp);
  fwrite(geo, sizeof geo, 1, f.fp);
  fwrite(counts, sizeof counts, 1, f.fp);
  for (size_t k = 0; k < 3 * g->cubes; k++) {
    const int32_t v = g->cube_ijk[k];
    fwrite(&v, sizeof v, 1, f.fp);
  }
  if (g->position) {
    fwrite(g->position, sizeof(float), 3 * g->nodes, f.fp);
    fwrite(g->boundary_position, sizeof(float), 3 * g->boundary, f.fp);
    fwrite(g->boundary_normal, sizeof(float), 3 * g->boundary, f.fp);
  }
  if (mesh) {
    fwrite(mesh->positions, sizeof(float), 3 * mesh->vertex_count, f.fp);
    fwrite(mesh->triangles, sizeof(unsigned), 3 * mesh->triangle_count, f.fp);
  }
  return coh_atomic_commit(&f);
}

/* A bounded reader over the file's bytes. */
typedef struct cursor {
  const char *data;
  size_t size, at;
  const char *path;
} cursor;

static coh_status take(cursor *c, void *out, size_t bytes, const char *field) {
  if (c->size - c->at < bytes)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s: truncated polygrid file (at %s, byte %zu of %zu)",
                    c->path, field, c->at, c->size);
  memcpy(out, c->data + c->at, bytes);
  c->at += bytes;
  return COH_SUCCESS;
}

/* A count from the header against the bytes left: checked before allocating for it, so that a
 * corrupt count is a bad file rather than an attempt at gigabytes. */
static coh_status need(const cursor *c, uint64_t count, size_t each, const char *field) {
  if (count > (c->size - c->at) / each)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "%s: the header claims %llu %s (%zu bytes each) but %zu bytes are left",
                    c->path, (unsigned long long)count, field, each, c->size - c->at);
  return COH_SUCCESS;
}

coh_status coh_polygrid_load(const char *path, coh_polygrid *g, coh_mesh *mesh) {
  if (!path || !g) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid load: NULL argument");
  memset(g, 0, sizeof *g);
  if (mesh) memset(mesh, 0, sizeof *mesh);
  char *data = NULL;
  size_t size = 0;
  coh_status st = coh_read_file(path, 1L << 40, "polygrid file", &data, &size);
  if (st != COH_SUCCESS) return st;
  cursor c = {data, size, 0, path};
  char magic[8] = {0};
  int32_t head[4] = {0, 0, 0, 0};
  double geo[4] = {0, 0, 0, 0};
  uint64_t counts[2] = {0, 0};
  int *ijk = NULL;
  coh_polycube pc;
  memset(&pc, 0, sizeof pc);
  COH_TRY(st, take(&c, magic, sizeof magic, "the magic"));
  if (memcmp(magic, MAGIC, sizeof magic)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: not a polygrid file (no COHPGRD1 magic)", path);
    goto cleanup;
  }
  COH_TRY(st, take(&c, head, sizeof head, "the header"));
  COH_TRY(st, take(&c, geo, sizeof geo, "the header"));
  COH_TRY(st, take(&c, counts, sizeof counts, "the header"));
  if (head[0] < 2 || head[0] > 256 || head[1] < 1 || (head[2] != 0 && head[2] != 1) ||
      !(geo[0] > 0.0) || counts[0] > (1u << 31) || counts[1] > (1u << 31)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "%s: bad polygrid header (R %d, %d cubes, fitted %d, cube size %g)", path,
                  head[0], head[1], head[2], geo[0]);
    goto cleanup;
  }
  COH_TRY(st, need(&c, (uint64_t)head[1], 3 * sizeof(int32_t), "cubes"));
  ijk = coh_malloc(3 * (size_t)head[1] * sizeof *ijk, "cube coordinates");
  if (!ijk) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t k = 0; k < 3 * (size_t)head[1]; k++) {
    int32_t v = 0;
    COH_TRY(st, take(&c, &v, sizeof v, "the cubes"));
    ijk[k] = v;
  }
  const double origin[3] = {geo[1], geo[2], geo[3]};
  st = coh_polycube_from_list(ijk, (size_t)head[1], geo[0], origin, &pc);
  if (st != COH_SUCCESS) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: bad cube list: %s", path, coh_last_error());
    goto cleanup;
  }
  COH_TRY(st, coh_polygrid_from_polycube(&pc, head[0], g));
  for (size_t k = 0; k < 3 * g->cubes; k++)
    if (g->cube_ijk[k] != ijk[k]) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s: the cubes are not in scanline order", path);
      goto cleanup;
    }
  if (head[2]) {
    COH_TRY(st, need(&c, (uint64_t)g->nodes + 2 * (uint64_t)g->boundary, 3 * sizeof(float),
                     "node and boundary positions"));
    g->position = coh_malloc(3 * g->nodes * sizeof(float), "positions");
    g->boundary_position = coh_malloc(3 * (g->boundary + 1) * sizeof(float), "positions");
    g->boundary_normal = coh_malloc(3 * (g->boundary + 1) * sizeof(float), "normals");
    if (!g->position || !g->boundary_position || !g->boundary_normal) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    COH_TRY(st, take(&c, g->position, 3 * g->nodes * sizeof(float), "the node positions"));
    COH_TRY(st, take(&c, g->boundary_position, 3 * g->boundary * sizeof(float),
                     "the boundary positions"));
    COH_TRY(st,
            take(&c, g->boundary_normal, 3 * g->boundary * sizeof(float), "the boundary normals"));
  }
  if (mesh && counts[1]) {
    COH_TRY(st, need(&c, counts[0] + counts[1], 3 * sizeof(float), "mesh vertices and triangles"));
    mesh->vertex_count = (size_t)counts[0];
    mesh->triangle_count = (size_t)counts[1];
    mesh->positions = coh_malloc(3 * (mesh->vertex_count + 1) * sizeof(float), "mesh vertices");
    mesh->triangles = coh_malloc(3 * mesh->triangle_count * sizeof(unsigned), "mesh triangles");
    if (!mesh->positions || !mesh->triangles) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    COH_TRY(st, take(&c, mesh->positions, 3 * mesh->vertex_count * sizeof(float), "the mesh"));
    COH_TRY(st, take(&c, mesh->triangles, 3 * mesh->triangle_count * sizeof(unsigned), "the mesh"));
    for (size_t k = 0; k < 3 * mesh->triangle_count; k++)
      if (mesh->triangles[k] >= mesh->vertex_count) {
        st = coh_fail(COH_ERROR_BAD_INPUT, "%s: mesh triangle %zu names vertex %u of %zu", path,
                      k / 3, mesh->triangles[k], mesh->vertex_count);
        goto cleanup;
      }
  } else if (!mesh) {
    c.at = c.size; /* the mesh is not wanted */
  }
  if (c.at != c.size) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: %zu bytes after the polygrid's data", path,
                  c.size - c.at);
    goto cleanup;
  }
  for (size_t k = 0; head[2] && k < 3 * g->nodes; k++)
    if (!isfinite(g->position[k])) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s: node %zu has a non-finite position", path, k / 3);
      goto cleanup;
    }
cleanup:
  if (st != COH_SUCCESS) {
    coh_polygrid_free(g);
    if (mesh) coh_mesh_free(mesh);
  }
  coh_polycube_free(&pc);
  free(ijk);
  free(data);
  return st;
}
