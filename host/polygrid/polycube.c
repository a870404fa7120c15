/* Polycubes (include/coh/polygrid.h): voxelisation of a closed mesh, explicit cube lists, the
 * topology of the boundary surface, and that surface as a triangle mesh. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "coh/polygrid.h"
#include "core/alloc.h"
#include "core/error.h"
#include "polycube_internal.h"

static void vertex_squares(int pa[12], int pb[12]);
static int squares_touch(const int pa[12], const int pb[12], int s, int t);
static int surface_groups(unsigned m, const int pa[12], const int pb[12]);

void coh_polycube_free(coh_polycube *p) {
  if (!p) return;
  free(p->occupied);
  memset(p, 0, sizeof *p);
}

static coh_status alloc_lattice(coh_polycube *p, int nx, int ny, int nz) {
  if ((double)nx * ny * nz > 1 << 26)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polycube: %d x %d x %d cubes is more than 2^26: use a larger cube size", nx,
                    ny, nz);
  p->nx = nx;
  p->ny = ny;
  p->nz = nz;
  p->occupied = coh_calloc((size_t)nx * ny * nz, 1, "the polycube lattice");
  return p->occupied ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
}

coh_status coh_polycube_from_list(const int *ijk, size_t count, double cube_size,
                                  const double origin[3], coh_polycube *out) {
  if (!out || (!ijk && count) || !origin)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube: NULL argument");
  memset(out, 0, sizeof *out);
  if (count == 0 || !(cube_size > 0.0 && isfinite(cube_size)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube: %zu cubes of size %g", count, cube_size);
  int hi[3] = {0, 0, 0};
  for (size_t c = 0; c < count; c++)
    for (int a = 0; a < 3; a++) {
      const int v = ijk[3 * c + a];
      if (v < 0 || v > 4095)
        return coh_fail(COH_ERROR_BAD_INPUT, "polycube: cube %zu has coordinate %d (need 0..4095)",
                        c, v);
      if (v + 1 > hi[a]) hi[a] = v + 1;
    }
  coh_status st = alloc_lattice(out, hi[0], hi[1], hi[2]);
  if (st != COH_SUCCESS) return st;
  out->cube_size = cube_size;
  memcpy(out->origin, origin, sizeof out->origin);
  for (size_t c = 0; c < count; c++) {
    unsigned char *o = &out->occupied[polycube_at(out, ijk[3 * c], ijk[3 * c + 1], ijk[3 * c + 2])];
    if (*o) {
      coh_polycube_free(out);
      return coh_fail(COH_ERROR_BAD_INPUT, "polycube: cube (%d, %d, %d) is listed twice",
                      ijk[3 * c], ijk[3 * c + 1], ijk[3 * c + 2]);
    }
    *o = 1;
    out->cubes++;
  }
  return COH_SUCCESS;
}

/* ---- voxelisation ----------------------------------------------------------------------------
 * For each axis a, rays along +a through every column of cube centres (offset by tiny irrational
 * fractions so they miss edges and vertices); each triangle adds its crossing coordinate to the
 * columns inside its projected bounding box. A centre is inside when an odd number of crossings
 * lie beyond it; the three axes vote. */

typedef struct column {
  double *t;
  int count, cap;
} column;

static int push(column *c, double t) {
  if (c->count == c->cap) {
    int cap = c->cap ? 2 * c->cap : 8;
    double *grown = realloc(c->t, (size_t)cap * sizeof *grown);
    if (!grown) return 0;
    c->t = grown;
    c->cap = cap;
  }
  c->t[c->count++] = t;
  return 1;
}

/* Votes of axis a into votes[] (one per cube). */
static coh_status cast_axis(const coh_mesh *m, coh_polycube *p, int a, unsigned char *votes) {
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  const int n[3] = {p->nx, p->ny, p->nz};
  const double h = p->cube_size;
  const double jitter_b = 1.4142135623730951e-4 * h, jitter_c = 1.7320508075688772e-4 * h;
  const size_t columns = (size_t)n[b] * n[c];
  column *col = coh_calloc(columns, sizeof *col, "ray columns");
  if (!col) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  for (size_t t = 0; t < m->triangle_count && st == COH_SUCCESS; t++) {
    const float *v[3];
    for (int e = 0; e < 3; e++)
      v[e] = m->positions + 3 * (size_t)m->triangles[3 * t + e];
    double lo_b = INFINITY, hi_b = -INFINITY, lo_c = INFINITY, hi_c = -INFINITY;
    for (int e = 0; e < 3; e++) {
      lo_b = fmin(lo_b, v[e][b]);
      hi_b = fmax(hi_b, v[e][b]);
      lo_c = fmin(lo_c, v[e][c]);
      hi_c = fmax(hi_c, v[e][c]);
    }
    const int jb0 = (int)fmax(0.0, floor((lo_b - p->origin[b]) / h - 0.5));
    const int jb1 = (int)fmin(n[b] - 1.0, ceil((hi_b - p->origin[b]) / h - 0.5));
    const int jc0 = (int)fmax(0.0, floor((lo_c - p->origin[c]) / h - 0.5));
    const int jc1 = (int)fmin(n[c] - 1.0, ceil((hi_c - p->origin[c]) / h - 0.5));
    for (int jc = jc0; jc <= jc1 && st == COH_SUCCESS; jc++)
      for (int jb = jb0; jb <= jb1; jb++) {
        const double qb = p->origin[b] + (jb + 0.5) * h + jitter_b;
        const double qc = p->origin[c] + (jc + 0.5) * h + jitter_c;
        /* barycentric coordinates of (qb, qc) in the projected triangle */
        const double x0 = v[0][b], y0 = v[0][c], x1 = v[1][b], y1 = v[1][c], x2 = v[2][b],
                     y2 = v[2][c];
        const double det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
        if (det == 0.0) continue; /* edge-on: the ray misses it */
        const double l1 = ((qb - x0) * (y2 - y0) - (x2 - x0) * (qc - y0)) / det;
        const double l2 = ((x1 - x0) * (qc - y0) - (qb - x0) * (y1 - y0)) / det;
        if (l1 < 0.0 || l2 < 0.0 || l1 + l2 > 1.0) continue;
        const double ta = v[0][a] + l1 * (v[1][a] - v[0][a]) + l2 * (v[2][a] - v[0][a]);
        if (!push(&col[(size_t)jb + (size_t)n[b] * jc], ta)) {
          st = COH_ERROR_OUT_OF_MEMORY;
          break;
        }
      }
  }
  for (size_t q = 0; q < columns && st == COH_SUCCESS; q++) {
    const int jb = (int)(q % (size_t)n[b]), jc = (int)(q / (size_t)n[b]);
    for (int i = 0; i < n[a]; i++) {
      const double centre = p->origin[a] + (i + 0.5) * h;
      int beyond = 0;
      for (int e = 0; e < col[q].count; e++)
        beyond += col[q].t[e] > centre;
      int ijk[3];
      ijk[a] = i;
      ijk[b] = jb;
      ijk[c] = jc;
      votes[polycube_at(p, ijk[0], ijk[1], ijk[2])] += (unsigned char)(beyond & 1);
    }
  }
  for (size_t q = 0; q < columns; q++)
    free(col[q].t);
  free(col);
  return st;
}

/* Voxelisation leaves cubes that meet only along an edge or at a corner where the surface is
 * thin; each such contact gets the empty cube around it with the most occupied face neighbours
 * (lowest index on ties), until none is left (a few passes at most; bounded). */
static int face_neighbours(const coh_polycube *p, int i, int j, int k) {
  return polycube_occ(p, i - 1, j, k) + polycube_occ(p, i + 1, j, k) +
         polycube_occ(p, i, j - 1, k) + polycube_occ(p, i, j + 1, k) +
         polycube_occ(p, i, j, k - 1) + polycube_occ(p, i, j, k + 1);
}

/* Among the 8 cubes around lattice vertex (x, y, z) — or, with axis >= 0, the 4 around the edge
 * along that axis starting there — fills the empty one with the most occupied neighbours. */
static void fill_best(coh_polycube *p, int x, int y, int z, int axis) {
  int best = -1, best_n = -1, bi = 0, bj = 0, bk = 0;
  for (int d = 0; d < 8; d++) {
    if (axis >= 0 && (d >> axis & 1)) continue; /* the edge's 4 cubes: its axis bit stays 1 */
    int c[3] = {x - 1 + (d & 1), y - 1 + ((d >> 1) & 1), z - 1 + ((d >> 2) & 1)};
    if (axis >= 0) c[axis] += 1;
    if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= p->nx || c[1] >= p->ny || c[2] >= p->nz)
      continue;
    if (polycube_occ(p, c[0], c[1], c[2])) continue;
    const int n = face_neighbours(p, c[0], c[1], c[2]);
    if (n > best_n) {
      best_n = n;
      best = d;
      bi = c[0];
      bj = c[1];
      bk = c[2];
    }
  }
  if (best >= 0) {
    p->occupied[polycube_at(p, bi, bj, bk)] = 1;
    p->cubes++;
    p->added_cubes++;
  }
}

static coh_status repair(coh_polycube *p) {
  int pa[12], pb[12];
  vertex_squares(pa, pb);
  for (int pass = 0; pass < 16; pass++) {
    size_t fixed = 0;
    for (int z = 0; z <= p->nz; z++)
      for (int y = 0; y <= p->ny; y++)
        for (int x = 0; x <= p->nx; x++) {
          const unsigned m = polycube_corner_mask(p, x, y, z);
          if (m == 0 || m == 0xff) continue;
          /* a diagonal pair around one of the three edges leaving the vertex along +axis */
          for (int a = 0; a < 3; a++) {
            const int b = (a + 1) % 3, c = (a + 2) % 3;
            int o[4];
            for (int q = 0; q < 4; q++) { /* the edge's cubes: bit a set, bits b, c from q */
              const int d = 1 << a | (q & 1) << b | (q >> 1) << c;
              o[q] = (int)(m >> d & 1);
            }
            if (o[0] == o[3] && o[1] == o[2] && o[0] != o[1]) {
              fill_best(p, x, y, z, a);
              fixed++;
            }
          }
          const int groups = surface_groups(m, pa, pb);
          if (groups > 1) {
            fill_best(p, x, y, z, -1);
            fixed++;
          }
        }
    if (!fixed) return COH_SUCCESS;
  }
  return COH_SUCCESS; /* what is left is reported by the topology check */
}

/* Cubes along one axis for an extent: exact when the cube size divides it (the float32 extent
 * of a mesh can exceed a multiple of the size by a rounding, which added a layer of cubes centred
 * on the faces: a closed cube of edge 0.1 failed at cube size 0.025). */
static double cubes_along(double extent, double cube_size) {
  const double q = extent / cube_size, nearest = nearbyint(q);
  const double n = nearest > 0.0 && fabs(q - nearest) <= 1e-5 * nearest ? nearest : ceil(q);
  return fmax(1.0, n);
}

/* Face-connected pieces of the cubes the polycube has beyond the centre-inside set (the
 * thickened parts); added[] flags them, seen[] is scratch. */
static size_t count_pieces(const coh_polycube *p, const unsigned char *added, int *queue) {
  const size_t total = (size_t)p->nx * p->ny * p->nz;
  unsigned char *seen = coh_calloc(total, 1, "marks");
  if (!seen) return 0;
  size_t pieces = 0;
  for (size_t s = 0; s < total; s++) {
    if (!added[s] || seen[s]) continue;
    pieces++;
    size_t head = 0, tail = 0;
    queue[tail++] = (int)s;
    seen[s] = 1;
    while (head < tail) {
      const size_t q = (size_t)queue[head++];
      const int c[3] = {(int)(q % (size_t)p->nx), (int)(q / (size_t)p->nx % (size_t)p->ny),
                        (int)(q / ((size_t)p->nx * p->ny))};
      for (int d = 0; d < 6; d++) {
        int n[3] = {c[0], c[1], c[2]};
        n[d / 2] += d % 2 ? 1 : -1;
        if (n[0] < 0 || n[1] < 0 || n[2] < 0 || n[0] >= p->nx || n[1] >= p->ny || n[2] >= p->nz)
          continue;
        const size_t r = polycube_at(p, n[0], n[1], n[2]);
        if (added[r] && !seen[r]) {
          seen[r] = 1;
          queue[tail++] = (int)r;
        }
      }
    }
  }
  free(seen);
  return pieces;
}

/* The votes (0-3 axes saying inside) of every cube centre, the surface cover, the carving and
 * the mending; the report's counts against the centre-inside set. */
static coh_status voxelise(const coh_mesh *mesh, coh_polycube *p) {
  const size_t total = (size_t)p->nx * p->ny * p->nz;
  unsigned char *votes = coh_calloc(total, 1, "inside votes");
  int *queue = coh_malloc(total * sizeof *queue, "a queue");
  coh_status st = votes && queue ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  for (int a = 0; a < 3 && st == COH_SUCCESS; a++)
    st = cast_axis(mesh, p, a, votes);
  size_t inside = 0;
  for (size_t q = 0; q < total && st == COH_SUCCESS; q++) {
    p->occupied[q] = votes[q] >= 2;
    inside += p->occupied[q];
  }
  if (st == COH_SUCCESS) st = polycube_cover_surface(mesh, p);
  if (st == COH_SUCCESS) {
    polycube_carve(p, votes);
    p->cubes = 0;
    for (size_t q = 0; q < total; q++)
      p->cubes += p->occupied[q];
    const size_t before_mending = p->cubes;
    st = repair(p);
    p->mended_cubes = p->cubes - before_mending;
    for (size_t q = 0; q < total; q++) /* reuse votes[] as the flags of the added cubes */
      votes[q] = p->occupied[q] && votes[q] < 2;
    p->added_cubes = p->cubes - inside;
    p->thickened_parts = count_pieces(p, votes, queue);
  }
  free(votes);
  free(queue);
  return st;
}

/* Closed meshes that no cube size would voxelise right: self-intersecting (the inside votes
 * disagree with the surface) or wound inside out (every centre votes outside). */
static coh_status refuse_unfit(const coh_mesh *m) {
  int crossing = 0;
  size_t pair[2];
  coh_status st = coh_mesh_find_self_intersection(m, &crossing, pair);
  if (st != COH_SUCCESS) return st;
  if (crossing) {
    const float *v = m->positions + 3 * (size_t)m->triangles[3 * pair[0]];
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "polycube: the mesh intersects itself: triangles %zu (at vertex %u, (%g, %g, "
                    "%g)) and %zu cross; repair the mesh",
                    pair[0], m->triangles[3 * pair[0]], v[0], v[1], v[2], pair[1]);
  }
  double volume = 0.0;
  for (size_t t = 0; t < m->triangle_count; t++) {
    const float *a = m->positions + 3 * (size_t)m->triangles[3 * t],
                *b = m->positions + 3 * (size_t)m->triangles[3 * t + 1],
                *c = m->positions + 3 * (size_t)m->triangles[3 * t + 2];
    volume += (double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
              (double)a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
              (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0]);
  }
  if (volume < 0.0)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "polycube: the mesh is inside out (signed volume %g: its triangles wind "
                    "clockwise seen from outside); flip its faces",
                    volume / 6.0);
  return COH_SUCCESS;
}

coh_status coh_polycube_check_mesh(const coh_mesh *mesh) {
  if (!mesh) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube: NULL mesh");
  coh_status st = coh_mesh_require_closed(mesh, "polycube mesh");
  if (st != COH_SUCCESS) return st;
  coh_mesh_topology mt;
  if ((st = coh_mesh_topology_check(mesh, &mt)) != COH_SUCCESS) return st;
  if (mt.pinched_vertices)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "polycube: the mesh is pinched at vertex %u (%g, %g, %g), where %zu vertex(es) "
                    "join surfaces that meet only there: split them first "
                    "(coh_mesh_split_pinches)",
                    mt.first_pinch, mesh->positions[3 * (size_t)mt.first_pinch],
                    mesh->positions[3 * (size_t)mt.first_pinch + 1],
                    mesh->positions[3 * (size_t)mt.first_pinch + 2], mt.pinched_vertices);
  return refuse_unfit(mesh);
}

coh_status coh_polycube_from_mesh(const coh_mesh *mesh, double cube_size, coh_polycube *out) {
  if (!mesh || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube: NULL argument");
  memset(out, 0, sizeof *out);
  coh_status st = coh_polycube_check_mesh(mesh);
  return st == COH_SUCCESS ? polycube_from_checked_mesh(mesh, cube_size, out) : st;
}

coh_status polycube_from_checked_mesh(const coh_mesh *mesh, double cube_size, coh_polycube *out) {
  memset(out, 0, sizeof *out);
  if (!(cube_size > 0.0 && isfinite(cube_size)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube: cube size %g must be > 0", cube_size);
  coh_mesh_topology mt;
  coh_status st = coh_mesh_topology_check(mesh, &mt);
  if (st != COH_SUCCESS) return st;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t v = 0; v < mesh->vertex_count; v++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], mesh->positions[3 * v + a]);
      hi[a] = fmax(hi[a], mesh->positions[3 * v + a]);
    }
  int n[3];
  double cells = 1.0;
  for (int a = 0; a < 3; a++)
    cells *= cubes_along(hi[a] - lo[a], cube_size);
  if (!(cells <= (double)(1 << 26))) /* checked before the casts below (undefined past INT_MAX) */
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polycube: cubes of size %g over a mesh extent of %g x %g x %g make %g cubes, "
                    "more than 2^26: use a larger cube size",
                    cube_size, hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], cells);
  for (int a = 0; a < 3; a++) {
    n[a] = (int)cubes_along(hi[a] - lo[a], cube_size);
    out->origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * n[a] * cube_size; /* centred lattice */
  }
  out->cube_size = cube_size;
  if ((st = alloc_lattice(out, n[0], n[1], n[2])) != COH_SUCCESS) return st;
  if ((st = voxelise(mesh, out)) != COH_SUCCESS) {
    coh_polycube_free(out);
    return st;
  }
  coh_polycube_topology pt;
  st = coh_polycube_topology_check(out, &pt);
  if (st == COH_SUCCESS &&
      (pt.non_manifold_edges || pt.non_manifold_vertices ||
       pt.euler_characteristic != mt.euler_characteristic || pt.components != mt.components))
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polycube: cubes of size %g do not keep the mesh's topology (mesh: %zu "
                  "component(s), Euler characteristic %ld; polycube: %zu component(s), Euler "
                  "characteristic %ld, %zu non-manifold edge(s), %zu non-manifold corner(s)): "
                  "parts of the mesh closer than a cube merge; use a smaller cube size",
                  cube_size, mt.components, mt.euler_characteristic, pt.components,
                  pt.euler_characteristic, pt.non_manifold_edges, pt.non_manifold_vertices);
  if (st != COH_SUCCESS) {
    const size_t cubes = out->cubes;
    coh_polycube_free(out);
    out->cubes = cubes; /* what the rejected polycube had (polycube_internal.h) */
  }
  return st;
}

int polycube_corner_manifold(unsigned m) {
  if (m == 0 || m == 0xff) return 1;
  for (int a = 0; a < 3; a++) /* the two edges along axis a: its cubes with bit a 0, then 1 */
    for (int side = 0; side < 2; side++) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      int o[4];
      for (int q = 0; q < 4; q++)
        o[q] = (int)(m >> (side << a | (q & 1) << b | (q >> 1) << c) & 1);
      if (o[0] == o[3] && o[1] == o[2] && o[0] != o[1]) return 0;
    }
  int pa[12], pb[12];
  vertex_squares(pa, pb);
  return surface_groups(m, pa, pb) <= 1;
}

/* ---- topology of the boundary surface -------------------------------------------------------- */

unsigned polycube_corner_mask(const coh_polycube *p, int x, int y, int z) {
  unsigned m = 0;
  for (int d = 0; d < 8; d++)
    m |= (unsigned)polycube_occ(p, x - 1 + (d & 1), y - 1 + ((d >> 1) & 1), z - 1 + ((d >> 2) & 1))
         << d;
  return m;
}

/* The 12 squares at a vertex: square s separates cubes pa[s] and pb[s] (bits of corner_mask) that
 * differ along one axis; it is on the boundary when exactly one is occupied. Two squares touch
 * along a vertex edge when they share it; the disc test counts connected groups of boundary
 * squares around the vertex. */
static void vertex_squares(int pa[12], int pb[12]) {
  int s = 0;
  for (int axis = 0; axis < 3; axis++)
    for (int d = 0; d < 8; d++)
      if (!(d >> axis & 1)) {
        pa[s] = d;
        pb[s++] = d | 1 << axis;
      }
}

/* Square s (perpendicular to axis(s), in the quadrant of pa[s]'s other two bits) contains the two
 * vertex edges along the other axes e, on the side bit_e(pa[s]); squares s and t share an edge
 * through the vertex when some axis e is neither's normal and their bits along e agree
 * (perpendicular squares: the third axis; coplanar ones: either in-plane axis). */
static int squares_touch(const int pa[12], const int pb[12], int s, int t) {
  const int ns = pa[s] ^ pb[s], nt = pa[t] ^ pb[t];
  for (int e = 0; e < 3; e++) {
    const int bit = 1 << e;
    if (bit == ns || bit == nt) continue;
    if ((pa[s] & bit) == (pa[t] & bit)) return 1;
  }
  return 0;
}

/* The connected groups of boundary squares around a vertex with cube mask m (1: a disc). */
static int surface_groups(unsigned m, const int pa[12], const int pb[12]) {
  int on[12], group[12], groups = 0;
  for (int s = 0; s < 12; s++) {
    on[s] = ((m >> pa[s]) & 1) != ((m >> pb[s]) & 1);
    group[s] = -1;
  }
  for (int s = 0; s < 12; s++) { /* flood fill over touching boundary squares */
    if (!on[s] || group[s] >= 0) continue;
    int stack[12], top = 0;
    stack[top++] = s;
    group[s] = groups;
    while (top) {
      const int u = stack[--top];
      for (int t = 0; t < 12; t++)
        if (on[t] && group[t] < 0 && squares_touch(pa, pb, u, t)) {
          group[t] = groups;
          stack[top++] = t;
        }
    }
    groups++;
  }
  return groups;
}

coh_status coh_polycube_topology_check(const coh_polycube *p, coh_polycube_topology *out) {
  if (!p || !out || !p->occupied)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube topology: NULL argument");
  memset(out, 0, sizeof *out);
  /* faces */
  for (int k = 0; k < p->nz; k++)
    for (int j = 0; j < p->ny; j++)
      for (int i = 0; i < p->nx; i++) {
        if (!polycube_occ(p, i, j, k)) continue;
        out->faces += !polycube_occ(p, i - 1, j, k) + !polycube_occ(p, i + 1, j, k) +
                      !polycube_occ(p, i, j - 1, k) + !polycube_occ(p, i, j + 1, k) +
                      !polycube_occ(p, i, j, k - 1) + !polycube_occ(p, i, j, k + 1);
      }
  /* edges: lattice edges along axis a at (x, y, z); the 4 cubes around them */
  for (int a = 0; a < 3; a++) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int n[3] = {p->nx, p->ny, p->nz};
    int len[3] = {n[0] + 1, n[1] + 1, n[2] + 1};
    len[a] = n[a];
    for (int z = 0; z < len[2]; z++)
      for (int y = 0; y < len[1]; y++)
        for (int x = 0; x < len[0]; x++) {
          int o[4], e[3] = {x, y, z};
          for (int q = 0; q < 4; q++) {
            int ijk[3] = {e[0], e[1], e[2]};
            ijk[b] -= 1 - (q & 1);
            ijk[c] -= 1 - (q >> 1);
            o[q] = polycube_occ(p, ijk[0], ijk[1], ijk[2]);
          }
          /* around the edge: 0 (0,0), 1 (1,0), 3 (1,1), 2 (0,1) */
          const int changes = (o[0] != o[1]) + (o[1] != o[3]) + (o[3] != o[2]) + (o[2] != o[0]);
          if (changes == 0) continue;
          out->edges++;
          if (changes == 4) out->non_manifold_edges++;
        }
  }
  /* vertices */
  int pa[12], pb[12];
  vertex_squares(pa, pb);
  for (int z = 0; z <= p->nz; z++)
    for (int y = 0; y <= p->ny; y++)
      for (int x = 0; x <= p->nx; x++) {
        const unsigned m = polycube_corner_mask(p, x, y, z);
        if (m == 0 || m == 0xff) continue;
        out->vertices++;
        const int groups = surface_groups(m, pa, pb);
        if (groups > 1) out->non_manifold_vertices++;
      }
  out->euler_characteristic = (long)out->vertices - (long)out->edges + (long)out->faces;
  /* solid components by face adjacency (breadth-first) */
  const size_t total = (size_t)p->nx * p->ny * p->nz;
  int *queue = coh_malloc(total * sizeof *queue, "a queue");
  unsigned char *seen = coh_calloc(total, 1, "marks");
  if (!queue || !seen) {
    free(queue);
    free(seen);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t s = 0; s < total; s++) {
    if (!p->occupied[s] || seen[s]) continue;
    out->components++;
    size_t head = 0, tail = 0;
    queue[tail++] = (int)s;
    seen[s] = 1;
    while (head < tail) {
      const size_t q = (size_t)queue[head++];
      const int i = (int)(q % (size_t)p->nx), j = (int)(q / (size_t)p->nx % (size_t)p->ny),
                k = (int)(q / ((size_t)p->nx * p->ny));
      const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                            {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
      for (int d = 0; d < 6; d++)
        if (polycube_occ(p, nb[d][0], nb[d][1], nb[d][2])) {
          const size_t r = polycube_at(p, nb[d][0], nb[d][1], nb[d][2]);
          if (!seen[r]) {
            seen[r] = 1;
            queue[tail++] = (int)r;
          }
        }
    }
  }
  free(queue);
  free(seen);
  out->genus = (long)out->components - out->euler_characteristic / 2;
  return COH_SUCCESS;
}

/* ---- the boundary surface as triangles ------------------------------------------------------- */

coh_status coh_polycube_surface(const coh_polycube *p, coh_mesh *out) {
  if (!p || !out || !p->occupied)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polycube surface: NULL argument");
  memset(out, 0, sizeof *out);
  const size_t lattice = (size_t)(p->nx + 1) * (p->ny + 1) * (p->nz + 1);
  int64_t *index = coh_malloc(lattice * sizeof *index, "the vertex map");
  coh_polycube_topology t;
  coh_status st = coh_polycube_topology_check(p, &t);
  if (!index || st != COH_SUCCESS) {
    free(index);
    return st != COH_SUCCESS ? st : COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t q = 0; q < lattice; q++)
    index[q] = -1;
  out->positions = coh_malloc(4 * t.faces * 3 * sizeof(float), "surface vertices");
  out->triangles = coh_malloc(2 * t.faces * 3 * sizeof(unsigned), "surface triangles");
  if (!out->positions || !out->triangles) {
    free(index);
    coh_mesh_free(out);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (int k = 0; k < p->nz; k++)
    for (int j = 0; j < p->ny; j++)
      for (int i = 0; i < p->nx; i++) {
        if (!polycube_occ(p, i, j, k)) continue;
        for (int a = 0; a < 3; a++)
          for (int side = 0; side < 2; side++) {
            int nb[3] = {i, j, k};
            nb[a] += side ? 1 : -1;
            if (polycube_occ(p, nb[0], nb[1], nb[2])) continue;
            /* the square's corners, counter-clockwise seen from outside */
            const int b = (a + 1) % 3, c = (a + 2) % 3;
            const int du[4] = {0, 1, 1, 0}, dv[4] = {0, 0, 1, 1};
            unsigned corner[4];
            for (int q = 0; q < 4; q++) {
              int v[3] = {i, j, k};
              v[a] += side;
              v[b] += side ? du[q] : dv[q];
              v[c] += side ? dv[q] : du[q];
              const size_t key =
                  (size_t)v[0] + (size_t)(p->nx + 1) * ((size_t)v[1] + (size_t)(p->ny + 1) * v[2]);
              if (index[key] < 0) {
                index[key] = (int64_t)out->vertex_count;
                for (int e = 0; e < 3; e++)
                  out->positions[3 * out->vertex_count + e] =
                      (float)(p->origin[e] + p->cube_size * v[e]);
                out->vertex_count++;
              }
              corner[q] = (unsigned)index[key];
            }
            unsigned *tri = out->triangles + 3 * out->triangle_count;
            tri[0] = corner[0];
            tri[1] = corner[1];
            tri[2] = corner[2];
            tri[3] = corner[0];
            tri[4] = corner[2];
            tri[5] = corner[3];
            out->triangle_count += 2;
          }
      }
  free(index);
  return COH_SUCCESS;
}
