/* Pinched vertices: welding coincident vertices (host/io/mesh.c) joins surfaces that only touch
 * there, leaving a vertex whose triangles form several fans — still closed edge by edge, but not
 * a manifold, and with one vertex less in V - E + F than the surface has. Counted for the
 * topology check and split (each fan its own vertex, moved into its fan) for polygrids. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "mesh_pinch.h"

/* Triangles around each vertex (degenerate ones left out), as offsets into one list. */
typedef struct incidence {
  size_t *start; /* vertex_count + 1 */
  unsigned *triangle;
} incidence;

static void incidence_free(incidence *in) {
  free(in->start);
  free(in->triangle);
}

static int degenerate(const unsigned *t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

static coh_status incidence_build(const coh_mesh *m, incidence *in) {
  in->start = coh_calloc(m->vertex_count + 1, sizeof *in->start, "vertex incidence");
  in->triangle = coh_calloc(3 * m->triangle_count + 1, sizeof *in->triangle, "vertex incidence");
  if (!in->start || !in->triangle) {
    incidence_free(in);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t t = 0; t < m->triangle_count; t++)
    for (int e = 0; e < 3 && !degenerate(m->triangles + 3 * t); e++)
      in->start[m->triangles[3 * t + e] + 1]++;
  for (size_t v = 0; v < m->vertex_count; v++)
    in->start[v + 1] += in->start[v];
  size_t *fill = coh_calloc(m->vertex_count + 1, sizeof *fill, "vertex incidence");
  if (!fill) {
    incidence_free(in);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  memcpy(fill, in->start, m->vertex_count * sizeof *fill);
  for (size_t t = 0; t < m->triangle_count; t++)
    for (int e = 0; e < 3 && !degenerate(m->triangles + 3 * t); e++)
      in->triangle[fill[m->triangles[3 * t + e]]++] = (unsigned)t;
  free(fill);
  return COH_SUCCESS;
}

typedef struct spoke {
  unsigned other; /* the vertex at the far end of an edge from the centre */
  unsigned slot;  /* the triangle's place in the centre's incidence list */
} spoke;

static int spoke_cmp(const void *a, const void *b) {
  const spoke *x = a, *y = b;
  if (x->other != y->other) return x->other < y->other ? -1 : 1;
  return (x->slot > y->slot) - (x->slot < y->slot);
}

static unsigned root(unsigned *parent, unsigned x) {
  while (parent[x] != x)
    x = parent[x] = parent[parent[x]];
  return x;
}

/* fan[s] for each of vertex v's d triangles: 0 .. fans - 1, numbered by first slot; returns the
 * number of fans. spokes and parent hold 2 d and d entries. */
static unsigned vertex_fans(const coh_mesh *m, const incidence *in, unsigned v, spoke *spokes,
                            unsigned *parent, unsigned *fan) {
  const size_t s0 = in->start[v], d = in->start[v + 1] - s0;
  size_t n = 0;
  for (size_t s = 0; s < d; s++) {
    const unsigned *t = m->triangles + 3 * (size_t)in->triangle[s0 + s];
    parent[s] = (unsigned)s;
    for (int e = 0; e < 3; e++)
      if (t[e] != v) spokes[n++] = (spoke){t[e], (unsigned)s};
  }
  qsort(spokes, n, sizeof *spokes, spoke_cmp);
  for (size_t i = 1; i < n; i++)
    if (spokes[i].other == spokes[i - 1].other) {
      const unsigned a = root(parent, spokes[i].slot), b = root(parent, spokes[i - 1].slot);
      if (a != b) parent[a > b ? a : b] = a < b ? a : b;
    }
  unsigned fans = 0;
  for (size_t s = 0; s < d; s++)
    if (root(parent, (unsigned)s) == s) fan[s] = fans++;
  for (size_t s = 0; s < d; s++)
    fan[s] = fan[root(parent, (unsigned)s)];
  return fans;
}

/* Scratch for the largest vertex degree. */
typedef struct fan_scratch {
  spoke *spokes;
  unsigned *parent, *fan;
} fan_scratch;

static coh_status scratch_alloc(const coh_mesh *m, const incidence *in, fan_scratch *s) {
  size_t most = 1;
  for (size_t v = 0; v < m->vertex_count; v++)
    if (in->start[v + 1] - in->start[v] > most) most = in->start[v + 1] - in->start[v];
  s->spokes = coh_calloc(2 * most, sizeof *s->spokes, "vertex fans");
  s->parent = coh_calloc(most, sizeof *s->parent, "vertex fans");
  s->fan = coh_calloc(most, sizeof *s->fan, "vertex fans");
  return s->spokes && s->parent && s->fan ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
}

static void scratch_free(fan_scratch *s) {
  free(s->spokes);
  free(s->parent);
  free(s->fan);
}

coh_status coh_mesh_count_pinches(const coh_mesh *m, size_t *count, unsigned *first) {
  *count = 0;
  *first = 0;
  incidence in = {0};
  fan_scratch s = {0};
  coh_status st = incidence_build(m, &in);
  if (st == COH_SUCCESS) st = scratch_alloc(m, &in, &s);
  for (size_t v = 0; v < m->vertex_count && st == COH_SUCCESS; v++)
    if (in.start[v + 1] > in.start[v] &&
        vertex_fans(m, &in, (unsigned)v, s.spokes, s.parent, s.fan) > 1) {
      if (!*count) *first = (unsigned)v;
      ++*count;
    }
  scratch_free(&s);
  incidence_free(&in);
  return st;
}

/* Where vertex v's copy for fan `which` goes: a quarter of the way from v to the mean of the
 * fan's other corners, so that surfaces meeting only at v part without folding. */
static void fan_position(const coh_mesh *m, const incidence *in, unsigned v, const unsigned *fan,
                         unsigned which, float out[3]) {
  double mean[3] = {0, 0, 0};
  size_t n = 0;
  for (size_t s = in->start[v]; s < in->start[v + 1]; s++) {
    if (fan[s - in->start[v]] != which) continue;
    const unsigned *t = m->triangles + 3 * (size_t)in->triangle[s];
    for (int e = 0; e < 3; e++)
      if (t[e] != v) {
        for (int a = 0; a < 3; a++)
          mean[a] += m->positions[3 * (size_t)t[e] + a];
        n++;
      }
  }
  for (int a = 0; a < 3; a++) {
    const double at = m->positions[3 * (size_t)v + a];
    out[a] = (float)(n ? at + 0.25 * (mean[a] / (double)n - at) : at);
  }
}

static double distance(const float *a, const float *b) {
  const double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return sqrt(x * x + y * y + z * z);
}

coh_status coh_mesh_split_pinches(coh_mesh *m, coh_mesh_pinch_report *report) {
  if (!m || !report) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "split pinches: NULL argument");
  memset(report, 0, sizeof *report);
  size_t pinched = 0;
  unsigned first = 0;
  coh_status st = coh_mesh_count_pinches(m, &pinched, &first);
  if (st != COH_SUCCESS || !pinched) return st;
  incidence in = {0};
  fan_scratch s = {0};
  if ((st = incidence_build(m, &in)) == COH_SUCCESS) st = scratch_alloc(m, &in, &s);
  size_t copies = 0; /* count the fans beyond the first */
  for (size_t v = 0; v < m->vertex_count && st == COH_SUCCESS; v++)
    if (in.start[v + 1] > in.start[v])
      copies += vertex_fans(m, &in, (unsigned)v, s.spokes, s.parent, s.fan) - 1;
  const size_t old = m->vertex_count, total = old + copies;
  if (st == COH_SUCCESS && total > 0xfffffffeu)
    st = coh_fail(COH_ERROR_UNSUPPORTED, "split pinches: %zu vertices", total);
  float *positions = NULL, *colors = NULL;
  if (st == COH_SUCCESS) {
    positions = realloc(m->positions, 3 * total * sizeof *positions);
    if (positions) m->positions = positions;
    colors = m->colors ? realloc(m->colors, 3 * total * sizeof *colors) : NULL;
    if (colors) m->colors = colors;
    if (!positions || (m->colors && !colors))
      st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "split pinches: %zu vertices", total);
  }
  size_t next = old;
  float *moved = st == COH_SUCCESS
                     ? coh_calloc(3 * (in.start[old] + 1), sizeof *moved, "split positions")
                     : NULL;
  if (st == COH_SUCCESS && !moved) st = COH_ERROR_OUT_OF_MEMORY;
  for (size_t v = 0; v < old && st == COH_SUCCESS; v++) {
    if (in.start[v + 1] == in.start[v]) continue;
    const unsigned fans = vertex_fans(m, &in, (unsigned)v, s.spokes, s.parent, s.fan);
    if (fans < 2) continue;
    const float *at = m->positions + 3 * v;
    if (!report->split_vertices) {
      report->first = (unsigned)v;
      memcpy(report->first_position, at, 3 * sizeof *at);
    }
    report->split_vertices++;
    for (unsigned f = 0; f < fans; f++) { /* every target from the unmoved vertex */
      fan_position(m, &in, (unsigned)v, s.fan, f, moved + 3 * f);
      const double d = distance(moved + 3 * f, at);
      if (d > report->largest_move) report->largest_move = d;
    }
    for (unsigned f = 1; f < fans; f++) { /* fan f > 0 gets a copy, fan 0 keeps v */
      const size_t c = next++;
      memcpy(m->positions + 3 * c, moved + 3 * f, 3 * sizeof *moved);
      if (m->colors) memcpy(m->colors + 3 * c, m->colors + 3 * v, 3 * sizeof *m->colors);
      for (size_t t = in.start[v]; t < in.start[v + 1]; t++)
        if (s.fan[t - in.start[v]] == f) {
          unsigned *tri = m->triangles + 3 * (size_t)in.triangle[t];
          for (int e = 0; e < 3; e++)
            if (tri[e] == v) tri[e] = (unsigned)c;
        }
    }
    memcpy(m->positions + 3 * v, moved, 3 * sizeof *moved);
  }
  free(moved);
  if (st == COH_SUCCESS) {
    m->vertex_count = next;
    report->added_vertices = next - old;
  }
  scratch_free(&s);
  incidence_free(&in);
  return st;
}
