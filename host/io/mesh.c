/* Mesh input through Assimp's C API, position welding and the topology check.
 *
 * Assimp hands back a scene of meshes hung from a node tree; we flatten it into one indexed
 * triangle list (node transforms applied, each instance of a mesh emitted once per node that
 * uses it), then weld vertices by exact position: JoinIdenticalVertices only merges vertices whose
 * every attribute matches, and STL (one vertex per corner) or files with per-face normals would
 * otherwise come out as a soup of disconnected triangles. */
#include "coh/mesh.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <errno.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "mesh_off.h"
#include "mesh_counts.h"
#include "mesh_pinch.h"

/* SortByPType splits point and line primitives into their own meshes, which we skip. The import
 * runs Validate alone; the other steps are applied to that scene only once no face is without
 * indices: Triangulate's ai_assert aborts the process on one in the Debian build of Assimp 5.2.4
 * (seen with a truncated OFF file, and with PLY headers that Assimp parses otherwise than they
 * read: fuzz_mesh), and Validate lets some through. */
#define MESH_IMPORT_FLAGS aiProcess_ValidateDataStructure
#define MESH_POST_FLAGS                                                                            \
  (aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType)

/* The first face without indices, as "mesh M face F"; 0 when there is none. */
static int empty_face(const struct aiScene *scene, char *where, size_t size) {
  for (unsigned m = 0; m < scene->mNumMeshes; m++) {
    const struct aiMesh *mesh = scene->mMeshes[m];
    for (unsigned f = 0; mesh && f < mesh->mNumFaces; f++)
      if (mesh->mFaces[f].mNumIndices == 0 || !mesh->mFaces[f].mIndices) {
        snprintf(where, size, "mesh %u face %u", m, f);
        return 1;
      }
  }
  return 0;
}

/* Indices are stored as unsigned; keep one value spare. */
#define MESH_MAX_VERTICES ((size_t)UINT_MAX - 1)

/* ---- reading ------------------------------------------------------------------------------- */

typedef struct xform {
  double m[3][4]; /* affine rows: x' = m[0][0]x + m[0][1]y + m[0][2]z + m[0][3] */
} xform;

/* The merged, not yet welded triangle list, filled by walking the node tree. */
typedef struct raw_mesh {
  size_t vertex_count, triangle_count;
  float *positions;
  float *colors; /* NULL when no mesh in the scene has colours */
  unsigned *triangles;
} raw_mesh;

static xform xform_identity(void) {
  xform t = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}};
  return t;
}

/* parent * child, with Assimp's row-major aiMatrix4x4 as the child (bottom row assumed 0 0 0 1,
 * as it is for node transforms). */
static xform xform_compose(const xform *parent, const struct aiMatrix4x4 *c) {
  const double cm[3][4] = {
      {c->a1, c->a2, c->a3, c->a4}, {c->b1, c->b2, c->b3, c->b4}, {c->c1, c->c2, c->c3, c->c4}};
  xform r;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 4; j++) {
      double s = j == 3 ? parent->m[i][3] : 0.0;
      for (int k = 0; k < 3; k++)
        s += parent->m[i][k] * cm[k][j];
      r.m[i][j] = s;
    }
  }
  return r;
}

static double xform_det(const xform *t) {
  const double(*m)[4] = t->m;
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

static size_t mesh_triangle_faces(const struct aiMesh *m) {
  if (!(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) return 0;
  size_t n = 0;
  for (unsigned f = 0; f < m->mNumFaces; f++)
    n += m->mFaces[f].mNumIndices == 3;
  return n;
}

/* First pass: how many vertices and triangles the flattened scene has, and whether any mesh
 * carries colours. Meshes without triangles contribute nothing. */
static coh_status count_node(const struct aiScene *scene, const struct aiNode *node,
                             const char *path, raw_mesh *raw, int *has_colors) {
  for (unsigned i = 0; i < node->mNumMeshes; i++) {
    if (node->mMeshes[i] >= scene->mNumMeshes) {
      return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': a node references a missing mesh", path);
    }
    const struct aiMesh *m = scene->mMeshes[node->mMeshes[i]];
    size_t tris = mesh_triangle_faces(m);
    if (tris == 0) continue;
    raw->vertex_count += m->mNumVertices;
    raw->triangle_count += tris;
    if (m->mColors[0]) *has_colors = 1;
    if (raw->vertex_count > MESH_MAX_VERTICES || raw->triangle_count > SIZE_MAX / 3) {
      return coh_fail(COH_ERROR_UNSUPPORTED, "mesh '%s' has too many vertices or triangles", path);
    }
  }
  for (unsigned i = 0; i < node->mNumChildren; i++) {
    coh_status st = count_node(scene, node->mChildren[i], path, raw, has_colors);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}

static coh_status append_mesh(const struct aiMesh *m, const xform *t, double unit_mm,
                              const char *path, raw_mesh *raw) {
  size_t base = raw->vertex_count;
  for (unsigned v = 0; v < m->mNumVertices; v++) {
    const double p[3] = {m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z};
    float *dst = raw->positions + 3 * (base + v);
    for (int i = 0; i < 3; i++) {
      const double q =
          (t->m[i][0] * p[0] + t->m[i][1] * p[1] + t->m[i][2] * p[2] + t->m[i][3]) * unit_mm;
      /* Before the cast: a double past float's range does not convert (undefined behaviour). */
      if (!(fabs(q) <= FLT_MAX))
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "mesh '%s': vertex %u of its mesh %s has coordinate %g, not a finite float "
                        "(in mm)",
                        path, v, m->mName.length ? m->mName.data : "(unnamed)", q);
      dst[i] = (float)q;
    }
    if (raw->colors) {
      float *c = raw->colors + 3 * (base + v);
      if (m->mColors[0]) {
        const struct aiColor4D *src = &m->mColors[0][v];
        c[0] = fminf(fmaxf(src->r, 0.0f), 1.0f); /* fmaxf also maps NaN to 0 */
        c[1] = fminf(fmaxf(src->g, 0.0f), 1.0f);
        c[2] = fminf(fmaxf(src->b, 0.0f), 1.0f);
      } else {
        c[0] = c[1] = c[2] = 1.0f; /* uncoloured parts of a coloured scene: white */
      }
    }
  }
  /* A mirroring transform turns counter-clockwise into clockwise; swap to keep faces outward. */
  int flip = xform_det(t) < 0.0;
  for (unsigned f = 0; f < m->mNumFaces; f++) {
    const struct aiFace *face = &m->mFaces[f];
    if (face->mNumIndices != 3) continue;
    unsigned *dst = raw->triangles + 3 * raw->triangle_count;
    for (int k = 0; k < 3; k++) {
      unsigned idx = face->mIndices[k];
      if (idx >= m->mNumVertices) {
        return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s' has a face with an out-of-range index",
                        path);
      }
      dst[flip && k ? 3 - k : k] = (unsigned)(base + idx);
    }
    raw->triangle_count++;
  }
  raw->vertex_count += m->mNumVertices;
  return COH_SUCCESS;
}

/* Second pass: fill the arrays sized by count_node. */
static coh_status fill_node(const struct aiScene *scene, const struct aiNode *node,
                            const xform *parent, double unit_mm, const char *path, raw_mesh *raw) {
  xform t = xform_compose(parent, &node->mTransformation);
  for (unsigned i = 0; i < node->mNumMeshes; i++) {
    const struct aiMesh *m = scene->mMeshes[node->mMeshes[i]];
    if (mesh_triangle_faces(m) == 0) continue;
    coh_status st = append_mesh(m, &t, unit_mm, path, raw);
    if (st != COH_SUCCESS) return st;
  }
  for (unsigned i = 0; i < node->mNumChildren; i++) {
    coh_status st = fill_node(scene, node->mChildren[i], &t, unit_mm, path, raw);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}

static coh_status flatten_scene(const struct aiScene *scene, double unit_mm, const char *path,
                                raw_mesh *raw) {
  coh_status st = COH_SUCCESS;
  int has_colors = 0;
  memset(raw, 0, sizeof *raw);
  if (!scene->mRootNode) {
    return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s': the scene has no nodes", path);
  }
  COH_TRY(st, count_node(scene, scene->mRootNode, path, raw, &has_colors));
  if (raw->triangle_count == 0) {
    return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s' has no triangles", path);
  }
  size_t nv = raw->vertex_count, nt = raw->triangle_count;
  raw->positions = coh_calloc(nv, 3 * sizeof(float), "mesh positions");
  raw->colors = has_colors ? coh_calloc(nv, 3 * sizeof(float), "mesh colours") : NULL;
  raw->triangles = coh_calloc(nt, 3 * sizeof(unsigned), "mesh triangles");
  if (!raw->positions || (has_colors && !raw->colors) || !raw->triangles) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  raw->vertex_count = raw->triangle_count = 0;
  const xform id = xform_identity();
  COH_TRY(st, fill_node(scene, scene->mRootNode, &id, unit_mm, path, raw));
cleanup:
  return st;
}

typedef struct weld_key {
  float p[3];
  unsigned index;
} weld_key;

static int same_position(const float *a, const float *b) {
  return a[0] == b[0] && a[1] == b[1] && a[2] == b[2]; /* -0 == +0: welded together */
}

static int weld_key_cmp(const void *a, const void *b) {
  const weld_key *x = a, *y = b;
  for (int i = 0; i < 3; i++) {
    if (x->p[i] != y->p[i]) return x->p[i] < y->p[i] ? -1 : 1;
  }
  return (x->index > y->index) - (x->index < y->index); /* lowest index leads its group */
}

/* remap[v] = the lowest-numbered vertex with v's position. Sorting keeps this O(n log n). */
static coh_status weld_groups(const raw_mesh *raw, unsigned *remap) {
  size_t n = raw->vertex_count;
  weld_key *keys = coh_calloc(n, sizeof *keys, "vertex welding keys");
  if (!keys) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t v = 0; v < n; v++) {
    memcpy(keys[v].p, raw->positions + 3 * v, sizeof keys[v].p);
    keys[v].index = (unsigned)v;
  }
  qsort(keys, n, sizeof *keys, weld_key_cmp);
  size_t lead = 0;
  for (size_t i = 0; i < n; i++) {
    if (!same_position(keys[lead].p, keys[i].p)) lead = i;
    remap[keys[i].index] = keys[lead].index;
  }
  free(keys);
  return COH_SUCCESS;
}

/* Welds vertices with equal positions (all finite here), drops vertices no triangle uses and
 * numbers the survivors in order of first use. A welded group keeps its first vertex's colour. */
static coh_status weld(raw_mesh *raw, coh_mesh *out) {
  coh_status st = COH_SUCCESS;
  size_t n = raw->vertex_count, nt = raw->triangle_count;
  unsigned *remap = coh_calloc(n, sizeof *remap, "vertex welding map");
  unsigned *number = coh_calloc(n, sizeof *number, "vertex numbering");
  if (!remap || !number) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, weld_groups(raw, remap));
  for (size_t v = 0; v < n; v++)
    number[v] = UINT_MAX; /* not used (yet) */
  size_t used = 0;
  for (size_t i = 0; i < 3 * nt; i++) {
    unsigned rep = remap[raw->triangles[i]];
    if (number[rep] == UINT_MAX) number[rep] = (unsigned)used++;
    raw->triangles[i] = number[rep];
  }
  out->positions = coh_calloc(used, 3 * sizeof(float), "mesh positions");
  out->colors = raw->colors ? coh_calloc(used, 3 * sizeof(float), "mesh colours") : NULL;
  if (!out->positions || (raw->colors && !out->colors)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t v = 0; v < n; v++) {
    if (number[v] == UINT_MAX) continue;
    memcpy(out->positions + 3 * (size_t)number[v], raw->positions + 3 * v, 3 * sizeof(float));
    if (raw->colors) {
      memcpy(out->colors + 3 * (size_t)number[v], raw->colors + 3 * v, 3 * sizeof(float));
    }
  }
  out->vertex_count = used;
  out->triangle_count = nt;
  out->triangles = raw->triangles; /* renumbered in place */
  raw->triangles = NULL;
cleanup:
  free(remap);
  free(number);
  return st;
}

static void raw_free(raw_mesh *raw) {
  free(raw->positions);
  free(raw->colors);
  free(raw->triangles);
  memset(raw, 0, sizeof *raw);
}

/* Checked before Assimp so that a missing file is an I/O error with errno's reason, and an empty
 * one gets a plain message instead of whatever the importer picked by extension says. */
static coh_status check_file(const char *path) {
  struct stat sb;
  if (stat(path, &sb) != 0) {
    return coh_fail(COH_ERROR_IO, "cannot open mesh '%s': %s", path, strerror(errno));
  }
  if (S_ISDIR(sb.st_mode)) return coh_fail(COH_ERROR_IO, "mesh '%s' is a folder", path);
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "cannot open mesh '%s': %s", path, strerror(errno));
  int c = fgetc(fp);
  int read_error = ferror(fp);
  coh_status st = COH_SUCCESS;
  if (!read_error && c != EOF) {
    rewind(fp);
    st = coh_mesh_check_counts(fp, path, (uint64_t)sb.st_size);
    read_error = ferror(fp);
  }
  fclose(fp);
  if (read_error) return coh_fail(COH_ERROR_IO, "cannot read mesh '%s'", path);
  if (c == EOF) return coh_fail(COH_ERROR_BAD_INPUT, "mesh '%s' is empty", path);
  return st;
}

/* Assimp keeps the last import error in one process-wide string (aiGetErrorString), so two threads
 * importing at once could read each other's message, or a string being replaced. The import and
 * the copy of its error text are serialised by this lock; the scene itself belongs to the caller
 * and is processed outside it. Mesh imports therefore run one at a time. */
static pthread_mutex_t assimp_lock = PTHREAD_MUTEX_INITIALIZER;

/* Imports under assimp_lock; on failure copies Assimp's error text into why. */
static const struct aiScene *import_scene(const char *path, char *why, size_t why_size) {
  why[0] = '\0';
  pthread_mutex_lock(&assimp_lock);
  const struct aiScene *scene = aiImportFile(path, MESH_IMPORT_FLAGS);
  char where[64];
  if (scene && empty_face(scene, where, sizeof where)) {
    aiReleaseImport(scene);
    scene = NULL;
    snprintf(why, why_size, "%s has no vertex indices", where);
  } else if (scene) {
    scene = aiApplyPostProcessing(scene, MESH_POST_FLAGS); /* on failure NULL, scene released */
  }
  if (!scene && !why[0]) {
    const char *text = aiGetErrorString();
    snprintf(why, why_size, "%s", text && *text ? text : "unknown error");
  }
  pthread_mutex_unlock(&assimp_lock);
  return scene;
}

coh_status coh_mesh_read(const char *path, double unit_mm, coh_mesh *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!path || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_mesh_read: NULL argument");
  if (!isfinite(unit_mm) || unit_mm <= 0.0) {
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "mesh '%s': unit_mm must be positive, not %g", path,
                    unit_mm);
  }
  coh_status st = COH_SUCCESS;
  raw_mesh raw = {0};
  const struct aiScene *scene = NULL;
  COH_TRY(st, check_file(path));
  COH_TRY(st, coh_mesh_off_check_indices(path));
  char why[1024];
  scene = import_scene(path, why, sizeof why);
  if (!scene) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "Assimp cannot read mesh '%s': %s", path, why);
    goto cleanup;
  }
  COH_TRY(st, flatten_scene(scene, unit_mm, path, &raw));
  COH_TRY(st, weld(&raw, out));
cleanup:
  if (scene) aiReleaseImport(scene);
  raw_free(&raw);
  if (st != COH_SUCCESS) coh_mesh_free(out);
  return st;
}

void coh_mesh_free(coh_mesh *mesh) {
  if (!mesh) return;
  free(mesh->positions);
  free(mesh->colors);
  free(mesh->triangles);
  memset(mesh, 0, sizeof *mesh);
}

/* ---- topology ------------------------------------------------------------------------------ */

/* One directed edge of a triangle, keyed by its undirected vertex pair. */
typedef struct edge_rec {
  uint64_t key; /* (min << 32) | max */
  unsigned triangle;
  unsigned forward; /* 1 when the triangle walks it from min to max */
} edge_rec;

static int edge_rec_cmp(const void *a, const void *b) {
  const edge_rec *x = a, *y = b;
  if (x->key != y->key) return x->key < y->key ? -1 : 1;
  return (x->triangle > y->triangle) - (x->triangle < y->triangle);
}

static unsigned uf_find(unsigned *parent, unsigned x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]]; /* path halving keeps the trees flat */
    x = parent[x];
  }
  return x;
}

static void uf_union(unsigned *parent, unsigned a, unsigned b) {
  a = uf_find(parent, a);
  b = uf_find(parent, b);
  if (a != b) parent[a < b ? b : a] = a < b ? a : b;
}

static int is_degenerate(const unsigned *t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

static coh_status validate_mesh(const coh_mesh *mesh) {
  if (mesh->vertex_count > MESH_MAX_VERTICES || mesh->triangle_count > MESH_MAX_VERTICES) {
    return coh_fail(COH_ERROR_UNSUPPORTED, "mesh has too many vertices or triangles");
  }
  if ((mesh->triangle_count && !mesh->triangles) || (mesh->vertex_count && !mesh->positions)) {
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "mesh arrays are NULL");
  }
  for (size_t i = 0; i < 3 * mesh->triangle_count; i++) {
    if (mesh->triangles[i] >= mesh->vertex_count) {
      return coh_fail(COH_ERROR_BAD_INPUT, "mesh triangle %zu uses vertex %u of %zu", i / 3,
                      mesh->triangles[i], mesh->vertex_count);
    }
  }
  return COH_SUCCESS;
}

/* Tallies runs of equal keys in the sorted edge list and unites the triangles of each run. */
static void count_edges(const edge_rec *e, size_t n, unsigned *parent, coh_mesh_topology *out) {
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    while (j < n && e[j].key == e[i].key) {
      uf_union(parent, e[i].triangle, e[j].triangle);
      j++;
    }
    size_t uses = j - i;
    const int bad = uses == 1 || uses >= 3 || (uses == 2 && e[i].forward == e[i + 1].forward);
    if (bad && !out->boundary_edges && !out->non_manifold_edges && !out->inconsistent_edges) {
      out->first_bad_edge[0] = (unsigned)(e[i].key >> 32);
      out->first_bad_edge[1] = (unsigned)(e[i].key & 0xffffffffu);
    }
    out->edge_count++;
    if (uses == 1) out->boundary_edges++;
    if (uses >= 3) out->non_manifold_edges++;
    if (uses == 2 && e[i].forward == e[i + 1].forward) out->inconsistent_edges++;
    i = j;
  }
}

/* Degenerate triangles (a repeated index) are counted and then left out of everything else,
 * including F in the Euler characteristic: a triangle collapsed by welding is a sliver whose
 * neighbours still close up around it, and V - E + F stays right without it. */
coh_status coh_mesh_topology_check(const coh_mesh *mesh, coh_mesh_topology *out) {
  if (out) memset(out, 0, sizeof *out);
  if (!mesh || !out) {
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_mesh_topology_check: NULL argument");
  }
  coh_status st = COH_SUCCESS;
  edge_rec *edges = NULL;
  unsigned *parent = NULL;
  COH_TRY(st, validate_mesh(mesh));
  size_t nt = mesh->triangle_count;
  edges = coh_calloc(3 * nt, sizeof *edges, "mesh edges");
  parent = coh_calloc(nt, sizeof *parent, "mesh components");
  if (!edges || !parent) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  size_t ne = 0, faces = 0;
  for (size_t t = 0; t < nt; t++) {
    const unsigned *tri = mesh->triangles + 3 * t;
    parent[t] = (unsigned)t;
    if (is_degenerate(tri)) {
      out->degenerate_triangles++;
      continue;
    }
    faces++;
    for (int k = 0; k < 3; k++) {
      unsigned a = tri[k], b = tri[(k + 1) % 3];
      unsigned lo = a < b ? a : b, hi = a < b ? b : a;
      edges[ne++] = (edge_rec){((uint64_t)lo << 32) | hi, (unsigned)t, a < b};
    }
  }
  qsort(edges, ne, sizeof *edges, edge_rec_cmp);
  count_edges(edges, ne, parent, out);
  for (size_t t = 0; t < nt; t++) {
    out->components += !is_degenerate(mesh->triangles + 3 * t) && uf_find(parent, (unsigned)t) == t;
  }
  out->euler_characteristic = (long)mesh->vertex_count - (long)out->edge_count + (long)faces;
  /* An empty (or all-degenerate) mesh encloses nothing; do not call it closed. */
  out->closed = faces > 0 && out->boundary_edges == 0 && out->non_manifold_edges == 0 &&
                out->inconsistent_edges == 0;
  if (out->closed)
    COH_TRY(st, coh_mesh_count_pinches(mesh, &out->pinched_vertices, &out->first_pinch));
cleanup:
  free(edges);
  free(parent);
  return st;
}

coh_status coh_mesh_require_closed(const coh_mesh *mesh, const char *what) {
  coh_mesh_topology topo;
  coh_status st = coh_mesh_topology_check(mesh, &topo);
  char name[512];
  if (what) {
    snprintf(name, sizeof name, "mesh '%s'", what);
  } else {
    snprintf(name, sizeof name, "mesh");
  }
  if (st != COH_SUCCESS) return coh_fail_context(st, "%s", name);
  if (topo.closed) return COH_SUCCESS;
  if (mesh->triangle_count == topo.degenerate_triangles) {
    return coh_fail(COH_ERROR_BAD_INPUT, "%s is not closed: it has no non-degenerate triangles",
                    name);
  }
  const unsigned a = topo.first_bad_edge[0], b = topo.first_bad_edge[1];
  const float *pa = mesh->positions + 3 * (size_t)a, *pb = mesh->positions + 3 * (size_t)b;
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "%s is not closed: %zu boundary edges, %zu non-manifold edges, %zu "
                  "inconsistently oriented edges; the first, vertices %u-%u, runs from (%g, %g, "
                  "%g) to (%g, %g, %g)",
                  name, topo.boundary_edges, topo.non_manifold_edges, topo.inconsistent_edges, a, b,
                  pa[0], pa[1], pa[2], pb[0], pb[1], pb[2]);
}
