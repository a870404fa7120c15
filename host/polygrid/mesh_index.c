/* A uniform grid of triangles (host/polygrid/mesh_index.h): each triangle listed in the cells its
 * bounding box touches; closest points by rings of cells, rays by a 3D DDA. */
#include "polygrid/mesh_index.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/vec3.h"

void coh_mesh_index_free(coh_mesh_index *x) {
  if (!x) return;
  free(x->start);
  free(x->items);
  free(x->vertex_normal);
  memset(x, 0, sizeof *x);
}

static void vertex(const coh_mesh *m, unsigned v, double *p) {
  for (int a = 0; a < 3; a++)
    p[a] = m->positions[3 * (size_t)v + (size_t)a];
}

static void sub(const double *a, const double *b, double *o) {
  for (int k = 0; k < 3; k++)
    o[k] = a[k] - b[k];
}

static void cell_range(const coh_mesh_index *x, const double *lo, const double *hi, int *c0,
                       int *c1) {
  for (int a = 0; a < 3; a++) {
    c0[a] = (int)floor((lo[a] - x->lo[a]) / x->cell);
    c1[a] = (int)floor((hi[a] - x->lo[a]) / x->cell);
    c0[a] = c0[a] < 0 ? 0 : c0[a] >= x->n[a] ? x->n[a] - 1 : c0[a];
    c1[a] = c1[a] < 0 ? 0 : c1[a] >= x->n[a] ? x->n[a] - 1 : c1[a];
  }
}

coh_status coh_mesh_index_build(const coh_mesh *m, coh_mesh_index *x) {
  memset(x, 0, sizeof *x);
  if (!m || !m->triangle_count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "mesh index: an empty mesh");
  x->mesh = m;
  double lo[3] = {DBL_MAX, DBL_MAX, DBL_MAX}, hi[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
  for (size_t v = 0; v < m->vertex_count; v++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], m->positions[3 * v + (size_t)a]);
      hi[a] = fmax(hi[a], m->positions[3 * v + (size_t)a]);
    }
  /* about two triangles per occupied cell: the cell edge from the mean triangle size */
  double area = 0.0;
  for (size_t t = 0; t < m->triangle_count; t++) {
    double p[3][3], e1[3], e2[3], c[3];
    for (int k = 0; k < 3; k++)
      vertex(m, m->triangles[3 * t + (size_t)k], p[k]);
    sub(p[1], p[0], e1);
    sub(p[2], p[0], e2);
    vec3_cross(e1, e2, c);
    area += 0.5 * sqrt(vec3_dot(c, c));
  }
  const double extent = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
  x->cell = fmax(2.0 * sqrt(area / (double)m->triangle_count), extent / 256.0);
  if (!(x->cell > 0.0)) x->cell = 1.0;
  size_t cells = 1;
  for (int a = 0; a < 3; a++) {
    x->lo[a] = lo[a] - 1e-6 * (extent + 1.0);
    x->n[a] = (int)floor((hi[a] - x->lo[a]) / x->cell) + 1;
    cells *= (size_t)x->n[a];
  }
  x->start = coh_calloc(cells + 1, sizeof *x->start, "the mesh index");
  x->vertex_normal = coh_calloc(3 * m->vertex_count, sizeof(float), "vertex normals");
  if (!x->start || !x->vertex_normal) {
    coh_mesh_index_free(x);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  double *vn = coh_calloc(3 * m->vertex_count, sizeof *vn, "vertex normals");
  if (!vn) {
    coh_mesh_index_free(x);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (int pass = 0; pass < 2; pass++) { /* count, then fill */
    for (size_t t = 0; t < m->triangle_count; t++) {
      double p[3][3], tlo[3], thi[3];
      int c0[3], c1[3];
      for (int k = 0; k < 3; k++)
        vertex(m, m->triangles[3 * t + (size_t)k], p[k]);
      for (int a = 0; a < 3; a++) {
        tlo[a] = fmin(p[0][a], fmin(p[1][a], p[2][a]));
        thi[a] = fmax(p[0][a], fmax(p[1][a], p[2][a]));
      }
      cell_range(x, tlo, thi, c0, c1);
      for (int k = c0[2]; k <= c1[2]; k++)
        for (int j = c0[1]; j <= c1[1]; j++)
          for (int i = c0[0]; i <= c1[0]; i++) {
            const size_t c = (size_t)i + (size_t)x->n[0] * ((size_t)j + (size_t)x->n[1] * k);
            if (pass == 0)
              x->start[c + 1]++;
            else
              x->items[x->start[c]++] = (unsigned)t;
          }
      if (pass == 0) { /* area-weighted normals: the cross product's length is twice the area */
        double e1[3], e2[3], nrm[3];
        sub(p[1], p[0], e1);
        sub(p[2], p[0], e2);
        vec3_cross(e1, e2, nrm);
        for (int k = 0; k < 3; k++)
          for (int a = 0; a < 3; a++)
            vn[3 * (size_t)m->triangles[3 * t + (size_t)k] + (size_t)a] += nrm[a];
      }
    }
    if (pass == 0) {
      for (size_t c = 0; c < cells; c++)
        x->start[c + 1] += x->start[c];
      x->items =
          coh_malloc((x->start[cells] ? x->start[cells] : 1) * sizeof *x->items, "the mesh index");
      if (!x->items) {
        free(vn);
        coh_mesh_index_free(x);
        return COH_ERROR_OUT_OF_MEMORY;
      }
    }
  }
  for (size_t c = cells; c > 0; c--) /* the fill advanced every start by its count */
    x->start[c] = x->start[c - 1];
  x->start[0] = 0;
  /* a closed mesh wound inside out (negative signed volume) gets its normals turned outward */
  double volume = 0.0;
  for (size_t t = 0; t < m->triangle_count; t++) {
    double p[3][3], c[3];
    for (int k = 0; k < 3; k++)
      vertex(m, m->triangles[3 * t + (size_t)k], p[k]);
    vec3_cross(p[1], p[2], c);
    volume += vec3_dot(p[0], c) / 6.0;
  }
  x->inside_out = volume < 0.0;
  for (size_t v = 0; v < m->vertex_count; v++) {
    const double len = (x->inside_out ? -1.0 : 1.0) * sqrt(vec3_dot(vn + 3 * v, vn + 3 * v));
    for (int a = 0; a < 3; a++)
      x->vertex_normal[3 * v + (size_t)a] = len > 0.0 ? (float)(vn[3 * v + (size_t)a] / len) : 0.0f;
  }
  free(vn);
  return COH_SUCCESS;
}

/* The normal at barycentric (u, v, w) of triangle t from the vertex normals. */
static void interpolated_normal(const coh_mesh_index *x, size_t t, double u, double v, double w,
                                double *normal) {
  const unsigned *tri = x->mesh->triangles + 3 * t;
  for (int a = 0; a < 3; a++)
    normal[a] = u * x->vertex_normal[3 * (size_t)tri[0] + (size_t)a] +
                v * x->vertex_normal[3 * (size_t)tri[1] + (size_t)a] +
                w * x->vertex_normal[3 * (size_t)tri[2] + (size_t)a];
  const double len = sqrt(vec3_dot(normal, normal));
  for (int a = 0; len > 0.0 && a < 3; a++)
    normal[a] /= len;
}

/* The closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5), with
 * its barycentric weights of a, b, c. */
static void closest_on_triangle(const double *p, const double *a, const double *b, const double *c,
                                double *out, double *bary) {
  double ab[3], ac[3], ap[3], bp[3], cp[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(p, a, ap);
  const double d1 = vec3_dot(ab, ap), d2 = vec3_dot(ac, ap);
  double u = 1, v = 0, w = 0;
  sub(p, b, bp);
  sub(p, c, cp);
  const double d3 = vec3_dot(ab, bp), d4 = vec3_dot(ac, bp), d5 = vec3_dot(ab, cp),
               d6 = vec3_dot(ac, cp);
  const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  if (d1 <= 0 && d2 <= 0) {
    u = 1, v = 0, w = 0;
  } else if (d3 >= 0 && d4 <= d3) {
    u = 0, v = 1, w = 0;
  } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    v = d1 / (d1 - d3), u = 1 - v, w = 0;
  } else if (d6 >= 0 && d5 <= d6) {
    u = 0, v = 0, w = 1;
  } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    w = d2 / (d2 - d6), u = 1 - w, v = 0;
  } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    w = (d4 - d3) / ((d4 - d3) + (d5 - d6)), v = 1 - w, u = 0;
  } else {
    const double den = 1.0 / (va + vb + vc);
    v = vb * den, w = vc * den, u = 1 - v - w;
  }
  for (int k = 0; k < 3; k++)
    out[k] = u * a[k] + v * b[k] + w * c[k];
  bary[0] = u, bary[1] = v, bary[2] = w;
}

double coh_mesh_index_closest(const coh_mesh_index *x, const double *p, double *point,
                              double *normal) {
  const coh_mesh *m = x->mesh;
  int c[3];
  for (int a = 0; a < 3; a++) {
    c[a] = (int)floor((p[a] - x->lo[a]) / x->cell);
    c[a] = c[a] < 0 ? 0 : c[a] >= x->n[a] ? x->n[a] - 1 : c[a];
  }
  double best = DBL_MAX, bary[3] = {1, 0, 0};
  size_t best_t = 0;
  const int rings = x->n[0] + x->n[1] + x->n[2];
  for (int r = 0; r <= rings; r++) {
    /* the cells at Chebyshev distance r; stop once no nearer point can lie further out */
    for (int k = c[2] - r; k <= c[2] + r; k++)
      for (int j = c[1] - r; j <= c[1] + r; j++)
        for (int i = c[0] - r; i <= c[0] + r; i++) {
          if (abs(i - c[0]) != r && abs(j - c[1]) != r && abs(k - c[2]) != r) continue;
          if (i < 0 || j < 0 || k < 0 || i >= x->n[0] || j >= x->n[1] || k >= x->n[2]) continue;
          const size_t cell = (size_t)i + (size_t)x->n[0] * ((size_t)j + (size_t)x->n[1] * k);
          for (size_t e = x->start[cell]; e < x->start[cell + 1]; e++) {
            const size_t t = x->items[e];
            double v[3][3], q[3], b[3], d[3];
            for (int s = 0; s < 3; s++)
              vertex(m, m->triangles[3 * t + (size_t)s], v[s]);
            closest_on_triangle(p, v[0], v[1], v[2], q, b);
            sub(q, p, d);
            const double dd = vec3_dot(d, d);
            if (dd < best) {
              best = dd;
              best_t = t;
              memcpy(point, q, 3 * sizeof *q);
              memcpy(bary, b, sizeof bary);
            }
          }
        }
    /* the cells not yet visited lie beyond the box of rings 0..r: stop when the best point is
       nearer than that box's nearest face */
    double margin = DBL_MAX;
    for (int a = 0; a < 3; a++) {
      const double lo = x->lo[a] + (c[a] - r) * x->cell, hi = x->lo[a] + (c[a] + r + 1) * x->cell;
      margin = fmin(margin, fmin(p[a] - lo, hi - p[a]));
    }
    if (best < DBL_MAX &&
        (margin <= 0.0 ? sqrt(best) <= (double)r * x->cell : best <= margin * margin))
      break;
  }
  if (normal) interpolated_normal(x, best_t, bary[0], bary[1], bary[2], normal);
  return best;
}

/* Möller–Trumbore: t of the hit with triangle t, or -1, with barycentrics. */
static double ray_triangle(const coh_mesh_index *x, size_t t, const double *o, const double *dir,
                           double *u, double *v) {
  const coh_mesh *m = x->mesh;
  double a[3], b[3], c[3], e1[3], e2[3], pv[3], tv[3], qv[3];
  vertex(m, m->triangles[3 * t], a);
  vertex(m, m->triangles[3 * t + 1], b);
  vertex(m, m->triangles[3 * t + 2], c);
  sub(b, a, e1);
  sub(c, a, e2);
  vec3_cross(dir, e2, pv);
  const double det = vec3_dot(e1, pv);
  if (fabs(det) < 1e-300) return -1.0;
  const double inv = 1.0 / det;
  sub(o, a, tv);
  *u = vec3_dot(tv, pv) * inv;
  if (*u < 0.0 || *u > 1.0) return -1.0;
  vec3_cross(tv, e1, qv);
  *v = vec3_dot(dir, qv) * inv;
  if (*v < 0.0 || *u + *v > 1.0) return -1.0;
  return vec3_dot(e2, qv) * inv;
}

double coh_mesh_index_ray(const coh_mesh_index *x, const double *o, const double *dir, double t_max,
                          double *normal) {
  /* clip the ray to the grid's box, then walk its cells (Amanatides & Woo) */
  double t0 = 0.0, t1 = t_max;
  for (int a = 0; a < 3; a++) {
    const double lo = x->lo[a], hi = x->lo[a] + x->n[a] * x->cell;
    if (fabs(dir[a]) < 1e-300) {
      if (o[a] < lo || o[a] > hi) return -1.0;
      continue;
    }
    double ta = (lo - o[a]) / dir[a], tb = (hi - o[a]) / dir[a];
    if (ta > tb) {
      const double s = ta;
      ta = tb;
      tb = s;
    }
    t0 = fmax(t0, ta);
    t1 = fmin(t1, tb);
  }
  if (t0 > t1) return -1.0;
  int c[3], step[3];
  double next[3], delta[3];
  for (int a = 0; a < 3; a++) {
    const double p = o[a] + t0 * dir[a];
    c[a] = (int)floor((p - x->lo[a]) / x->cell);
    c[a] = c[a] < 0 ? 0 : c[a] >= x->n[a] ? x->n[a] - 1 : c[a];
    step[a] = dir[a] > 0 ? 1 : -1;
    const double edge = x->lo[a] + (c[a] + (dir[a] > 0 ? 1 : 0)) * x->cell;
    next[a] = fabs(dir[a]) < 1e-300 ? DBL_MAX : (edge - o[a]) / dir[a];
    delta[a] = fabs(dir[a]) < 1e-300 ? DBL_MAX : x->cell / fabs(dir[a]);
  }
  double best = -1.0, bu = 0.0, bv = 0.0;
  size_t best_t = 0;
  for (;;) {
    const size_t cell = (size_t)c[0] + (size_t)x->n[0] * ((size_t)c[1] + (size_t)x->n[1] * c[2]);
    for (size_t e = x->start[cell]; e < x->start[cell + 1]; e++) {
      double u = 0.0, v = 0.0;
      const double t = ray_triangle(x, x->items[e], o, dir, &u, &v);
      if (t > 1e-12 * (1.0 + t_max) && t <= t_max && (best < 0.0 || t < best)) {
        best = t;
        best_t = x->items[e];
        bu = u;
        bv = v;
      }
    }
    const int a = next[0] < next[1] ? (next[0] < next[2] ? 0 : 2) : (next[1] < next[2] ? 1 : 2);
    /* a hit inside this cell is the nearest: cells further on start beyond it */
    if ((best >= 0.0 && best <= next[a]) || next[a] > t1) break;
    c[a] += step[a];
    if (c[a] < 0 || c[a] >= x->n[a]) break;
    next[a] += delta[a];
  }
  if (best >= 0.0 && normal) interpolated_normal(x, best_t, 1.0 - bu - bv, bu, bv, normal);
  return best;
}
