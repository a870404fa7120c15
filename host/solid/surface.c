/* Outputs on demand (§7.5): planar cuts and mesh surfaces, each the set of voxels it touches,
 * synthesised lazily from the same infinite volume as full volumes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

static int finite3(const double v[3]) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

/* In-plane axes: a = the axis after the normal's dominant one (x -> y -> z -> x), u = a made
 * orthogonal to n, v = n x u. Axis-aligned cuts thus show each exemplar's own orientation. */
static void plane_axes(const double n[3], double u[3], double v[3]) {
  int k = 0;
  for (int i = 1; i < 3; i++)
    if (fabs(n[i]) > fabs(n[k])) k = i;
  double a[3] = {0, 0, 0};
  a[(k + 1) % 3] = 1.0;
  double an = a[0] * n[0] + a[1] * n[1] + a[2] * n[2], len = 0.0;
  for (int i = 0; i < 3; i++) {
    u[i] = a[i] - an * n[i];
    len += u[i] * u[i];
  }
  len = sqrt(len);
  for (int i = 0; i < 3; i++)
    u[i] /= len;
  v[0] = n[1] * u[2] - n[2] * u[1];
  v[1] = n[2] * u[0] - n[0] * u[2];
  v[2] = n[0] * u[1] - n[1] * u[0];
}

coh_status coh_solid_cut(coh_solid_plan *plan, const double point[3], const double normal[3],
                         int res, coh_image *out, coh_solid_stats *stats) {
  if (!plan || !point || !normal || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cut: NULL argument");
  memset(out, 0, sizeof *out);
  if (res < 1 || res > 8192)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cut: resolution %d (1 to 8192)", res);
  double len = sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
  if (!finite3(point) || !finite3(normal) || !(len > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid cut: the point and normal must be finite and the normal non-zero");
  const double n[3] = {normal[0] / len, normal[1] / len, normal[2] / len};
  double u[3], v[3];
  plane_axes(n, u, v);
  coh_status st = COH_SUCCESS;
  const size_t count = (size_t)res * (size_t)res;
  int32_t *xyz = coh_malloc(count * 3 * sizeof(int32_t), "cut voxels");
  float *rgb = NULL;
  if (!xyz) return COH_ERROR_OUT_OF_MEMORY;
  for (int j = 0; j < res; j++)
    for (int i = 0; i < res; i++) {
      const double a = i + 0.5 - 0.5 * res, b = j + 0.5 - 0.5 * res;
      for (int k = 0; k < 3; k++) {
        double p = floor(point[k] + a * u[k] + b * v[k]);
        if (!(p > -(double)COH_SOLID_COORD_LIMIT && p < (double)COH_SOLID_COORD_LIMIT)) {
          st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                        "solid cut: the plane leaves the supported coordinates (|x| < 2^26)");
          goto cleanup;
        }
        xyz[3 * ((size_t)j * (size_t)res + (size_t)i) + (size_t)k] = (int32_t)p;
      }
    }
  const int cc = plan->cands->color_channels;
  COH_TRY(st, (coh_status)coh_image_alloc(out, res, res, cc));
  rgb = out->pixels;
  COH_TRY(st, coh_solid_synthesize_voxels(plan, xyz, count, NULL, rgb, stats));
cleanup:
  free(xyz);
  if (st != COH_SUCCESS) coh_image_free(out);
  return st;
}

/* ---- meshes ------------------------------------------------------------------------------ */

/* Triangle / unit-voxel overlap by the separating axis theorem (Akenine-Moeller 2001), the box
 * slightly enlarged so that touching counts. */
static int axis_separates(const double ax[3], const double v0[3], const double v1[3],
                          const double v2[3], double h) {
  double p0 = ax[0] * v0[0] + ax[1] * v0[1] + ax[2] * v0[2];
  double p1 = ax[0] * v1[0] + ax[1] * v1[1] + ax[2] * v1[2];
  double p2 = ax[0] * v2[0] + ax[1] * v2[1] + ax[2] * v2[2];
  double lo = fmin(p0, fmin(p1, p2)), hi = fmax(p0, fmax(p1, p2));
  double r = h * (fabs(ax[0]) + fabs(ax[1]) + fabs(ax[2]));
  return lo > r || hi < -r;
}

static int overlaps(const float *tri[3], const int32_t vox[3]) {
  const double h = 0.5 + 1e-9;
  double v[3][3];
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      v[i][k] = (double)tri[i][k] - (vox[k] + 0.5);
  const double e[3][3] = {{v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]},
                          {v[2][0] - v[1][0], v[2][1] - v[1][1], v[2][2] - v[1][2]},
                          {v[0][0] - v[2][0], v[0][1] - v[2][1], v[0][2] - v[2][2]}};
  for (int k = 0; k < 3; k++) { /* box face normals */
    double ax[3] = {0, 0, 0};
    ax[k] = 1.0;
    if (axis_separates(ax, v[0], v[1], v[2], h)) return 0;
  }
  const double nrm[3] = {e[0][1] * e[1][2] - e[0][2] * e[1][1],
                         e[0][2] * e[1][0] - e[0][0] * e[1][2],
                         e[0][0] * e[1][1] - e[0][1] * e[1][0]};
  if (axis_separates(nrm, v[0], v[1], v[2], h)) return 0;
  for (int k = 0; k < 3; k++) /* edge x axis */
    for (int i = 0; i < 3; i++) {
      double ax[3] = {0, 0, 0}, unit[3] = {0, 0, 0};
      unit[k] = 1.0;
      ax[0] = unit[1] * e[i][2] - unit[2] * e[i][1];
      ax[1] = unit[2] * e[i][0] - unit[0] * e[i][2];
      ax[2] = unit[0] * e[i][1] - unit[1] * e[i][0];
      if (ax[0] == 0 && ax[1] == 0 && ax[2] == 0) continue;
      if (axis_separates(ax, v[0], v[1], v[2], h)) return 0;
    }
  return 1;
}

typedef struct edge_mid {
  uint64_t key;
  unsigned vertex;
} edge_mid;

static int by_key(const void *a, const void *b) {
  uint64_t x = ((const edge_mid *)a)->key, y = ((const edge_mid *)b)->key;
  return x < y ? -1 : x > y;
}

static uint64_t edge_key(unsigned a, unsigned b) {
  return a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
}

/* One round of 1-to-4 midpoint subdivision (shared edges get one midpoint). */
static coh_status subdivide(coh_mesh *m) {
  coh_status st = COH_SUCCESS;
  const size_t nt = m->triangle_count;
  edge_mid *edges = coh_malloc(nt * 3 * sizeof *edges, "subdivision edges");
  float *pos = NULL;
  unsigned *tri = NULL;
  if (!edges) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t t = 0; t < nt; t++)
    for (int k = 0; k < 3; k++)
      edges[3 * t + (size_t)k].key =
          edge_key(m->triangles[3 * t + (size_t)k], m->triangles[3 * t + (size_t)(k + 1) % 3]);
  qsort(edges, nt * 3, sizeof *edges, by_key);
  size_t unique = 0;
  for (size_t i = 0; i < nt * 3; i++)
    if (i == 0 || edges[i].key != edges[unique - 1].key) edges[unique++] = edges[i];
  const size_t nv = m->vertex_count + unique;
  if (nv > UINT32_MAX) {
    free(edges);
    return coh_fail(COH_ERROR_UNSUPPORTED, "solid mesh: subdivision exceeds 2^32 vertices");
  }
  pos = coh_malloc(nv * 3 * sizeof(float), "subdivided vertices");
  tri = coh_malloc(nt * 12 * sizeof(unsigned), "subdivided triangles");
  if (!pos || !tri) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  memcpy(pos, m->positions, m->vertex_count * 3 * sizeof(float));
  for (size_t i = 0; i < unique; i++) {
    unsigned a = (unsigned)(edges[i].key >> 32), b = (unsigned)(edges[i].key & 0xffffffffu);
    edges[i].vertex = (unsigned)(m->vertex_count + i);
    for (int k = 0; k < 3; k++)
      pos[3 * edges[i].vertex + (unsigned)k] = 0.5f * (m->positions[3 * (size_t)a + (size_t)k] +
                                                       m->positions[3 * (size_t)b + (size_t)k]);
  }
  for (size_t t = 0; t < nt; t++) {
    unsigned c[3], mid[3];
    for (int k = 0; k < 3; k++)
      c[k] = m->triangles[3 * t + (size_t)k];
    for (int k = 0; k < 3; k++) {
      edge_mid probe = {edge_key(c[k], c[(k + 1) % 3]), 0};
      edge_mid *hit = bsearch(&probe, edges, unique, sizeof *edges, by_key);
      mid[k] = hit->vertex;
    }
    const unsigned quad[4][3] = {{c[0], mid[0], mid[2]},
                                 {mid[0], c[1], mid[1]},
                                 {mid[2], mid[1], c[2]},
                                 {mid[0], mid[1], mid[2]}};
    memcpy(tri + 12 * t, quad, sizeof quad);
  }
  free(m->positions);
  free(m->triangles);
  m->positions = pos;
  m->triangles = tri;
  m->vertex_count = nv;
  m->triangle_count = nt * 4;
  pos = NULL;
  tri = NULL;
cleanup:
  free(edges);
  free(pos);
  free(tri);
  return st;
}

typedef struct vox_key {
  int32_t v[3];
} vox_key;

static int by_vox(const void *a, const void *b) {
  const int32_t *x = ((const vox_key *)a)->v, *y = ((const vox_key *)b)->v;
  for (int i = 2; i >= 0; i--)
    if (x[i] != y[i]) return x[i] < y[i] ? -1 : 1;
  return 0;
}

coh_status coh_solid_color_mesh(coh_solid_plan *plan, const coh_mesh *mesh, double scale,
                                double max_edge, coh_mesh *out, coh_solid_stats *stats) {
  if (!plan || !mesh || !out)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid mesh: NULL argument");
  memset(out, 0, sizeof *out);
  if (!(isfinite(scale) && scale > 0.0) || !(isfinite(max_edge) && max_edge >= 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid mesh: scale %g must be > 0 and max_edge %g >= 0", scale, max_edge);
  if (!mesh->vertex_count || !mesh->triangle_count || !mesh->positions || !mesh->triangles)
    return coh_fail(COH_ERROR_BAD_INPUT, "solid mesh: the mesh is empty");
  coh_status st = COH_SUCCESS;
  coh_mesh m = {0};
  vox_key *vox = NULL;
  float *rgb = NULL;
  size_t nvox = 0, cap = 0;
  m.vertex_count = mesh->vertex_count;
  m.triangle_count = mesh->triangle_count;
  m.positions = coh_malloc(m.vertex_count * 3 * sizeof(float), "scaled mesh");
  m.triangles = coh_malloc(m.triangle_count * 3 * sizeof(unsigned), "scaled mesh");
  if (!m.positions || !m.triangles) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < m.vertex_count * 3; i++) {
    double p = (double)mesh->positions[i] * scale;
    if (!(p > -(double)COH_SOLID_COORD_LIMIT + 2 && p < (double)COH_SOLID_COORD_LIMIT - 2)) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "solid mesh: vertex %zu scaled by %g leaves the supported coordinates", i / 3,
                    scale);
      goto cleanup;
    }
    m.positions[i] = (float)p;
  }
  memcpy(m.triangles, mesh->triangles, m.triangle_count * 3 * sizeof(unsigned));
  for (size_t i = 0; i < m.triangle_count * 3; i++)
    if (m.triangles[i] >= m.vertex_count) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "solid mesh: triangle %zu uses vertex %u of %zu", i / 3,
                    m.triangles[i], m.vertex_count);
      goto cleanup;
    }
  while (max_edge > 0.0) {
    double longest = 0.0;
    for (size_t t = 0; t < m.triangle_count; t++)
      for (int k = 0; k < 3; k++) {
        const float *a = m.positions + 3 * (size_t)m.triangles[3 * t + (size_t)k];
        const float *b = m.positions + 3 * (size_t)m.triangles[3 * t + (size_t)(k + 1) % 3];
        double d =
            sqrt((double)(a[0] - b[0]) * (a[0] - b[0]) + (double)(a[1] - b[1]) * (a[1] - b[1]) +
                 (double)(a[2] - b[2]) * (a[2] - b[2]));
        if (d > longest) longest = d;
      }
    if (longest <= max_edge || m.triangle_count * 4 > 4000000) break;
    COH_TRY(st, subdivide(&m));
  }
  /* The voxels the triangles touch. */
  for (size_t t = 0; t < m.triangle_count; t++) {
    const float *tri[3];
    int32_t lo[3], hi[3];
    for (int k = 0; k < 3; k++)
      tri[k] = m.positions + 3 * (size_t)m.triangles[3 * t + (size_t)k];
    for (int a = 0; a < 3; a++) {
      lo[a] = (int32_t)floor(fmin(tri[0][a], fmin(tri[1][a], tri[2][a])));
      hi[a] = (int32_t)floor(fmax(tri[0][a], fmax(tri[1][a], tri[2][a])));
    }
    for (int32_t z = lo[2]; z <= hi[2]; z++)
      for (int32_t y = lo[1]; y <= hi[1]; y++)
        for (int32_t x = lo[0]; x <= hi[0]; x++) {
          const int32_t v[3] = {x, y, z};
          if (!overlaps(tri, v)) continue;
          if (nvox == cap) {
            size_t nc = cap ? 2 * cap : 4096;
            vox_key *nv = realloc(vox, nc * sizeof *nv);
            if (!nv) {
              st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "solid mesh: surface voxel list");
              goto cleanup;
            }
            vox = nv;
            cap = nc;
          }
          memcpy(vox[nvox++].v, v, sizeof v);
        }
  }
  qsort(vox, nvox, sizeof *vox, by_vox);
  size_t unique = 0;
  for (size_t i = 0; i < nvox; i++)
    if (i == 0 || by_vox(&vox[i], &vox[unique - 1]) != 0) vox[unique++] = vox[i];
  const int cc = plan->cands->color_channels;
  rgb = coh_malloc(unique * (size_t)cc * sizeof(float), "surface colours");
  if (!rgb) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, coh_solid_synthesize_voxels(plan, (const int32_t *)vox, unique, NULL, rgb, stats));
  m.colors = coh_malloc(m.vertex_count * 3 * sizeof(float), "vertex colours");
  if (!m.colors) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < m.vertex_count; i++) {
    vox_key k;
    for (int a = 0; a < 3; a++)
      k.v[a] = (int32_t)floor(m.positions[3 * i + (size_t)a]);
    const vox_key *hit = bsearch(&k, vox, unique, sizeof *vox, by_vox);
    for (int a = 0; a < 3; a++)
      m.colors[3 * i + (size_t)a] =
          hit ? rgb[(size_t)(hit - vox) * (size_t)cc + (size_t)(cc == 3 ? a : 0)] : 0.0f;
    for (int a = 0; a < 3; a++) /* back to the mesh's units */
      m.positions[3 * i + (size_t)a] = (float)((double)m.positions[3 * i + (size_t)a] / scale);
  }
  *out = m;
  memset(&m, 0, sizeof m);
cleanup:
  free(vox);
  free(rgb);
  coh_mesh_free(&m);
  return st;
}
