/* Self-intersection: the first pair of triangles of a mesh that cross each other (one's edge
 * passes through the other's interior), found through a uniform grid of triangle boxes. Pairs
 * sharing an edge are skipped; pairs sharing a vertex are tested on the edges opposite it, the
 * only ones that can cross a non-coplanar neighbour. Coplanar overlaps are not looked for. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "coh/mesh.h"

static double orient(const float *a, const float *b, const float *c, const float *d) {
  const double ux = (double)b[0] - a[0], uy = (double)b[1] - a[1], uz = (double)b[2] - a[2];
  const double vx = (double)c[0] - a[0], vy = (double)c[1] - a[1], vz = (double)c[2] - a[2];
  const double wx = (double)d[0] - a[0], wy = (double)d[1] - a[1], wz = (double)d[2] - a[2];
  return ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx);
}

static int sign(double x) { return (x > 0) - (x < 0); }

/* Whether segment pq passes through the open triangle abc (strictly). */
static int segment_crosses(const float *p, const float *q, const float *a, const float *b,
                           const float *c) {
  const int sp = sign(orient(a, b, c, p)), sq = sign(orient(a, b, c, q));
  if (!sp || !sq || sp == sq) return 0;
  const int s1 = sign(orient(p, q, a, b)), s2 = sign(orient(p, q, b, c)),
            s3 = sign(orient(p, q, c, a));
  return s1 && s1 == s2 && s2 == s3;
}

static const float *corner(const coh_mesh *m, size_t t, int e) {
  return m->positions + 3 * (size_t)m->triangles[3 * t + e];
}

/* Whether triangle s's edges (all, or with a shared vertex only the one opposite it) cross t. */
static int edges_cross(const coh_mesh *m, size_t s, size_t t, int shared_corner) {
  for (int e = 0; e < 3; e++) {
    if (shared_corner >= 0 && (e == shared_corner || (e + 1) % 3 == shared_corner)) continue;
    if (segment_crosses(corner(m, s, e), corner(m, s, (e + 1) % 3), corner(m, t, 0),
                        corner(m, t, 1), corner(m, t, 2)))
      return 1;
  }
  return 0;
}

static int triangles_cross(const coh_mesh *m, size_t s, size_t t) {
  const unsigned *a = m->triangles + 3 * s, *b = m->triangles + 3 * t;
  int shared = 0, cs = -1, ct = -1;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      if (a[i] == b[j]) {
        shared++;
        cs = i;
        ct = j;
      }
  if (shared >= 2) return 0;
  return edges_cross(m, s, t, shared ? cs : -1) || edges_cross(m, t, s, shared ? ct : -1);
}

typedef struct grid {
  double lo[3], cell;
  int n[3];
  size_t *start;
  unsigned *items;
} grid;

static void cell_range(const grid *g, const coh_mesh *m, size_t t, int lo[3], int hi[3]) {
  for (int a = 0; a < 3; a++) {
    const double x0 = corner(m, t, 0)[a], x1 = corner(m, t, 1)[a], x2 = corner(m, t, 2)[a];
    lo[a] = (int)fmax(0.0, floor((fmin(x0, fmin(x1, x2)) - g->lo[a]) / g->cell));
    hi[a] = (int)fmin(g->n[a] - 1.0, floor((fmax(x0, fmax(x1, x2)) - g->lo[a]) / g->cell));
  }
}

/* Two passes over the triangles' cells: counts, then the lists. */
static coh_status grid_build(const coh_mesh *m, grid *g) {
  double hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int a = 0; a < 3; a++)
    g->lo[a] = INFINITY;
  for (size_t v = 0; v < m->vertex_count; v++)
    for (int a = 0; a < 3; a++) {
      g->lo[a] = fmin(g->lo[a], m->positions[3 * v + a]);
      hi[a] = fmax(hi[a], m->positions[3 * v + a]);
    }
  const double extent = fmax(hi[0] - g->lo[0], fmax(hi[1] - g->lo[1], hi[2] - g->lo[2]));
  const double per_axis = fmax(1.0, ceil(cbrt((double)m->triangle_count)));
  g->cell = extent > 0 ? extent / per_axis : 1.0;
  size_t cells = 1;
  for (int a = 0; a < 3; a++) {
    g->n[a] = (int)fmin(per_axis, fmax(1.0, ceil((hi[a] - g->lo[a]) / g->cell)));
    cells *= (size_t)g->n[a];
  }
  g->start = coh_calloc(cells + 1, sizeof *g->start, "intersection grid");
  if (!g->start) return COH_ERROR_OUT_OF_MEMORY;
  for (int pass = 0; pass < 2; pass++) {
    if (pass) {
      for (size_t c = 0; c < cells; c++)
        g->start[c + 1] += g->start[c];
      g->items = coh_calloc(g->start[cells] + 1, sizeof *g->items, "intersection grid");
      if (!g->items) return COH_ERROR_OUT_OF_MEMORY;
    }
    size_t *fill = pass ? coh_calloc(cells, sizeof *fill, "intersection grid") : NULL;
    if (pass && !fill) return COH_ERROR_OUT_OF_MEMORY;
    for (size_t t = 0; t < m->triangle_count; t++) {
      int lo[3], up[3];
      cell_range(g, m, t, lo, up);
      for (int k = lo[2]; k <= up[2]; k++)
        for (int j = lo[1]; j <= up[1]; j++)
          for (int i = lo[0]; i <= up[0]; i++) {
            const size_t c = (size_t)i + (size_t)g->n[0] * ((size_t)j + (size_t)g->n[1] * k);
            if (pass)
              g->items[g->start[c] + fill[c]++] = (unsigned)t;
            else
              g->start[c + 1]++;
          }
    }
    free(fill);
  }
  return COH_SUCCESS;
}

coh_status coh_mesh_find_self_intersection(const coh_mesh *m, int *found, size_t pair[2]) {
  if (!m || !found || !pair)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "self-intersection: NULL argument");
  *found = 0;
  pair[0] = pair[1] = 0;
  if (!m->triangle_count) return COH_SUCCESS;
  grid g = {0};
  coh_status st = grid_build(m, &g);
  const size_t cells = (size_t)g.n[0] * g.n[1] * g.n[2];
  for (size_t c = 0; c < cells && st == COH_SUCCESS && !*found; c++)
    for (size_t x = g.start[c]; x < g.start[c + 1] && !*found; x++)
      for (size_t y = x + 1; y < g.start[c + 1]; y++) {
        const size_t s = g.items[x], t = g.items[y];
        if (triangles_cross(m, s, t)) {
          *found = 1;
          pair[0] = s < t ? s : t;
          pair[1] = s < t ? t : s;
          break;
        }
      }
  free(g.start);
  free(g.items);
  return st;
}
