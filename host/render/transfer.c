/* Per-vertex values from scattered samples with normals: k nearest agreeing samples through a
 * uniform grid (cells sorted by a counting sort), searched in growing shells of cells until no
 * unseen cell can hold a nearer sample, then an inverse-distance-weighted mean.
 *
 * A grid rather than FLANN: the normal test filters candidates, so "the k nearest that agree"
 * is not "the k nearest" and a kd-tree would have to be asked again with a larger k. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "render/render_internal.h"
#include "core/vec3.h"

#define MAX_K 64
#define MAX_CHANNELS 16
#define SAMPLES_PER_CELL 4.0

typedef struct grid {
  double lo[3], h, diag; /* diag: of the samples' bounding box */
  int64_t n[3];
  size_t *start; /* cells + 1 */
  size_t *order; /* sample indices by cell */
} grid;

typedef struct best {
  double d2;
  size_t i;
} best;

static int64_t cell_coord(const grid *g, double x, int axis) {
  double c = floor((x - g->lo[axis]) / g->h);
  if (!(c >= 0.0)) return 0; /* also NaN */
  if (c >= (double)g->n[axis]) return g->n[axis] - 1;
  return (int64_t)c;
}

static size_t cell_index(const grid *g, const int64_t *c) {
  return ((size_t)c[2] * (size_t)g->n[1] + (size_t)c[1]) * (size_t)g->n[0] + (size_t)c[0];
}

/* Cell size from the samples' bounding-box surface area (the samples lie on a surface), so that
 * an occupied cell holds a few samples; total cells kept within a few per sample. */
static coh_status grid_build(grid *g, const float *pos, size_t count) {
  double hi[3];
  for (int a = 0; a < 3; a++) {
    g->lo[a] = INFINITY;
    hi[a] = -INFINITY;
  }
  for (size_t s = 0; s < count; s++)
    for (int a = 0; a < 3; a++) {
      g->lo[a] = fmin(g->lo[a], pos[3 * s + (size_t)a]);
      hi[a] = fmax(hi[a], pos[3 * s + (size_t)a]);
    }
  double e[3] = {hi[0] - g->lo[0], hi[1] - g->lo[1], hi[2] - g->lo[2]};
  g->diag = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  double area = 2.0 * (e[0] * e[1] + e[1] * e[2] + e[2] * e[0]);
  double longest = fmax(e[0], fmax(e[1], e[2]));
  g->h = area > 0.0 ? sqrt(area * SAMPLES_PER_CELL / (double)count)
                    : longest * SAMPLES_PER_CELL / (double)count;
  if (!(g->h > 0.0)) g->h = 1.0; /* all samples at one point */
  const double max_cells = 4.0 * (double)count + 64.0;
  for (;;) {
    double cells = 1.0;
    for (int a = 0; a < 3; a++)
      cells *= floor(e[a] / g->h) + 1.0;
    if (cells <= max_cells) break;
    g->h *= 1.26; /* about 2^(1/3): halves the cell count */
  }
  size_t cells = 1;
  for (int a = 0; a < 3; a++) {
    g->n[a] = (int64_t)floor(e[a] / g->h) + 1;
    cells *= (size_t)g->n[a];
  }
  g->start = coh_calloc(cells + 1, sizeof(size_t), "render: sample grid");
  g->order = coh_malloc(count * sizeof(size_t), "render: sample grid order");
  size_t *cell_of = coh_malloc(count * sizeof(size_t), "render: sample cells");
  if (!g->start || !g->order || !cell_of) {
    free(cell_of);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t s = 0; s < count; s++) {
    int64_t c[3];
    for (int a = 0; a < 3; a++)
      c[a] = cell_coord(g, pos[3 * s + (size_t)a], a);
    cell_of[s] = cell_index(g, c);
    g->start[cell_of[s] + 1]++;
  }
  for (size_t c = 0; c < cells; c++)
    g->start[c + 1] += g->start[c];
  size_t *fill = coh_malloc(cells * sizeof(size_t), "render: sample grid fill");
  if (!fill) {
    free(cell_of);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  memcpy(fill, g->start, cells * sizeof(size_t));
  for (size_t s = 0; s < count; s++)
    g->order[fill[cell_of[s]]++] = s;
  free(fill);
  free(cell_of);
  return COH_SUCCESS;
}

/* Keeps the k smallest by (distance, index) in ascending order; returns the new count. */
static int keep_best(best *b, int n, int k, double d2, size_t i) {
  if (n == k && (d2 > b[n - 1].d2 || (d2 == b[n - 1].d2 && i > b[n - 1].i))) return n;
  int j = n < k ? n++ : n - 1;
  while (j > 0 && (b[j - 1].d2 > d2 || (b[j - 1].d2 == d2 && b[j - 1].i > i))) {
    b[j] = b[j - 1];
    j--;
  }
  b[j].d2 = d2;
  b[j].i = i;
  return n;
}

typedef struct query {
  const float *pos, *nrm;
  double p[3], n[3];
  int use_normal, k;
} query;

static int scan_cell(const grid *g, const query *q, const int64_t *c, best *b, int n) {
  size_t ci = cell_index(g, c);
  for (size_t o = g->start[ci]; o < g->start[ci + 1]; o++) {
    size_t s = g->order[o];
    const float *sp = q->pos + 3 * s, *sn = q->nrm + 3 * s;
    if (q->use_normal && q->n[0] * sn[0] + q->n[1] * sn[1] + q->n[2] * sn[2] <= 0.0) continue;
    double d[3] = {sp[0] - q->p[0], sp[1] - q->p[1], sp[2] - q->p[2]};
    n = keep_best(b, n, q->k, d[0] * d[0] + d[1] * d[1] + d[2] * d[2], s);
  }
  return n;
}

/* Shells of Chebyshev radius r around the query's (clamped) cell. After shell r, every unseen
 * sample is at least r*h away, so the search stops once the k-th best is that close. */
static int search(const grid *g, const query *q, best *b) {
  int64_t c0[3];
  for (int a = 0; a < 3; a++)
    c0[a] = cell_coord(g, q->p[a], a);
  int64_t rmax = g->n[0] > g->n[1] ? g->n[0] : g->n[1];
  rmax = rmax > g->n[2] ? rmax : g->n[2];
  int n = 0;
  for (int64_t r = 0; r <= rmax; r++) {
    int64_t c[3];
    for (int64_t dz = -r; dz <= r; dz++) {
      c[2] = c0[2] + dz;
      if (c[2] < 0 || c[2] >= g->n[2]) continue;
      for (int64_t dy = -r; dy <= r; dy++) {
        c[1] = c0[1] + dy;
        if (c[1] < 0 || c[1] >= g->n[1]) continue;
        const int face = dz == -r || dz == r || dy == -r || dy == r;
        for (int64_t dx = -r; dx <= r; dx += face || r == 0 ? 1 : 2 * r) {
          c[0] = c0[0] + dx;
          if (c[0] < 0 || c[0] >= g->n[0]) continue;
          n = scan_cell(g, q, c, b, n);
        }
      }
    }
    const double reach = (double)r * g->h;
    if (n == q->k && b[n - 1].d2 <= reach * reach) break;
  }
  return n;
}

/* The mesh is checked (render_check_mesh). */
static void vertex_normals(const coh_mesh *mesh, double *vn) {
  for (size_t t = 0; t < mesh->triangle_count; t++) {
    const unsigned *tri = mesh->triangles + 3 * t;
    const float *a = mesh->positions + 3 * (size_t)tri[0],
                *b = mesh->positions + 3 * (size_t)tri[1],
                *c = mesh->positions + 3 * (size_t)tri[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    /* The cross product's length is twice the area: area-weighted by construction. */
    double n[3];
    vec3_cross(u, v, n);
    for (int k = 0; k < 3; k++)
      for (int i = 0; i < 3; i++)
        vn[3 * (size_t)tri[k] + (size_t)i] += n[i];
  }
}

static coh_status check_samples(size_t count, const float *pos, const float *nrm, const float *val,
                                int channels) {
  for (size_t s = 0; s < count; s++) {
    for (int a = 0; a < 3; a++)
      if (!isfinite(pos[3 * s + (size_t)a]) || !isfinite(nrm[3 * s + (size_t)a]))
        return coh_fail(COH_ERROR_BAD_INPUT,
                        "render: sample %zu has a non-finite position or normal", s);
    for (int c = 0; c < channels; c++)
      if (!isfinite(val[(size_t)channels * s + (size_t)c]))
        return coh_fail(COH_ERROR_BAD_INPUT, "render: sample %zu has a non-finite value", s);
  }
  return COH_SUCCESS;
}

coh_status coh_render_vertex_colors_from_points(const coh_mesh *mesh, size_t sample_count,
                                                const float *positions, const float *normals,
                                                const float *values, int channels, int k,
                                                float *vertex_values) {
  if (!mesh || !positions || !normals || !values || !vertex_values)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: vertex colours: NULL argument");
  if (k < 1 || k > MAX_K)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: vertex colours: k %d outside 1..%d", k,
                    MAX_K);
  if (channels < 1 || channels > MAX_CHANNELS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: vertex colours: %d channels outside 1..%d",
                    channels, MAX_CHANNELS);
  if (sample_count == 0)
    return coh_fail(COH_ERROR_BAD_INPUT, "render: vertex colours: no samples to take values from");
  if (sample_count > SIZE_MAX / 64)
    return coh_fail(COH_ERROR_UNSUPPORTED, "render: vertex colours: too many samples");
  coh_status st = COH_SUCCESS;
  grid g;
  memset(&g, 0, sizeof g);
  double *vn = NULL;
  COH_TRY(st, render_check_mesh(mesh, "render: vertex colours"));
  COH_TRY(st, check_samples(sample_count, positions, normals, values, channels));
  vn = coh_calloc(3 * mesh->vertex_count + 1, sizeof(double), "render: vertex normals");
  if (!vn) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  vertex_normals(mesh, vn);
  COH_TRY(st, grid_build(&g, positions, sample_count));
  /* All samples at one point: any positive eps keeps the weights finite. */
  const double eps = g.diag > 0.0 ? 1e-6 * g.diag : 1e-30;
  const double eps2 = eps * eps;
  const int kk = (size_t)k < sample_count ? k : (int)sample_count;
  best b[MAX_K];
  for (size_t v = 0; v < mesh->vertex_count; v++) {
    query q = {positions, normals, {0}, {0}, 1, kk};
    for (int a = 0; a < 3; a++) {
      q.p[a] = mesh->positions[3 * v + (size_t)a];
      q.n[a] = vn[3 * v + (size_t)a];
    }
    q.use_normal = q.n[0] != 0.0 || q.n[1] != 0.0 || q.n[2] != 0.0;
    int n = search(&g, &q, b);
    if (n == 0) { /* no sample faces this way: fall back on the nearest regardless */
      q.use_normal = 0;
      n = search(&g, &q, b);
    }
    double acc[MAX_CHANNELS] = {0}, wsum = 0.0;
    for (int j = 0; j < n; j++) {
      double w = 1.0 / (b[j].d2 + eps2);
      wsum += w;
      for (int c = 0; c < channels; c++)
        acc[c] += w * values[(size_t)channels * b[j].i + (size_t)c];
    }
    for (int c = 0; c < channels; c++)
      vertex_values[(size_t)channels * v + (size_t)c] = (float)(acc[c] / wsum);
  }
cleanup:
  free(vn);
  free(g.start);
  free(g.order);
  return st;
}
