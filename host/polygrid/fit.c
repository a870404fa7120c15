/* Fitting a polycube's polygrid to the object (thesis §6.4.1, Fig. 6.5 d-f): boundary nodes
 * projected onto the mesh and evened out, the first interior layer at d along the inward normal,
 * the remaining interior nodes placed smoothly and then by minimising the variance of their
 * link lengths; a validity check that repairs inverted cells or refuses. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "polygrid/mesh_index.h"
#include "polygrid/polygrid_internal.h"

coh_polygrid_fit_options coh_polygrid_fit_defaults(void) {
  coh_polygrid_fit_options o;
  memset(&o, 0, sizeof o);
  o.even_iterations = 0; /* auto */
  o.first_layer = 0.1;
  o.smooth_iterations = 400;
  o.variance_iterations = 20;
  o.max_invalid_fraction = 0.01;
  return o;
}

static double dist2(const double *a, const double *b) {
  return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
         (a[2] - b[2]) * (a[2] - b[2]);
}

/* Surface neighbours of the boundary nodes: nodes of the axis-aligned surface within 1.01 h
 * whose normals are not opposite (flat neighbours at h, across an edge at h / sqrt 2), found
 * through a hash of the lattice of half cells. At most 8 per node. */
#define MAX_ADJ 8
typedef struct surface_graph {
  int *adj; /* MAX_ADJ per node, -1 padded */
} surface_graph;

static coh_status build_surface_graph(const coh_polygrid *g, const double *x0, const double *n0,
                                      surface_graph *sg) {
  const size_t nb = g->boundary;
  sg->adj = coh_malloc(MAX_ADJ * (nb ? nb : 1) * sizeof(int), "surface adjacency");
  /* sort the nodes into buckets of edge h */
  double lo[3] = {DBL_MAX, DBL_MAX, DBL_MAX};
  for (size_t i = 0; i < nb; i++)
    for (int a = 0; a < 3; a++)
      lo[a] = fmin(lo[a], x0[3 * i + (size_t)a]);
  int dim[3] = {1, 1, 1};
  for (size_t i = 0; i < nb; i++)
    for (int a = 0; a < 3; a++) {
      const int c = (int)floor((x0[3 * i + (size_t)a] - lo[a]) / g->h) + 2;
      if (c > dim[a]) dim[a] = c;
    }
  const size_t cells = (size_t)dim[0] * dim[1] * dim[2];
  size_t *start = coh_calloc(cells + 1, sizeof *start, "surface buckets");
  int *items = coh_malloc((nb ? nb : 1) * sizeof *items, "surface buckets");
  if (!sg->adj || !start || !items) {
    free(start);
    free(items);
    free(sg->adj);
    sg->adj = NULL;
    return COH_ERROR_OUT_OF_MEMORY;
  }
#define BUCKET(i)                                                                                  \
  ((size_t)floor((x0[3 * (i)] - lo[0]) / g->h) +                                                   \
   (size_t)dim[0] * ((size_t)floor((x0[3 * (i) + 1] - lo[1]) / g->h) +                             \
                     (size_t)dim[1] * (size_t)floor((x0[3 * (i) + 2] - lo[2]) / g->h)))
  for (size_t i = 0; i < nb; i++)
    start[BUCKET(i) + 1]++;
  for (size_t c = 0; c < cells; c++)
    start[c + 1] += start[c];
  for (size_t i = 0; i < nb; i++)
    items[start[BUCKET(i)]++] = (int)i;
  for (size_t c = cells; c > 0; c--)
    start[c] = start[c - 1];
  start[0] = 0;
  const double r2 = 1.0201 * g->h * g->h;
  for (size_t i = 0; i < nb; i++) {
    int count = 0;
    const int ci = (int)floor((x0[3 * i] - lo[0]) / g->h),
              cj = (int)floor((x0[3 * i + 1] - lo[1]) / g->h),
              ck = (int)floor((x0[3 * i + 2] - lo[2]) / g->h);
    for (int k = ck - 1; k <= ck + 1; k++)
      for (int j = cj - 1; j <= cj + 1; j++)
        for (int ii = ci - 1; ii <= ci + 1; ii++) {
          if (ii < 0 || j < 0 || k < 0 || ii >= dim[0] || j >= dim[1] || k >= dim[2]) continue;
          const size_t c = (size_t)ii + (size_t)dim[0] * ((size_t)j + (size_t)dim[1] * k);
          for (size_t e = start[c]; e < start[c + 1]; e++) {
            const size_t o = (size_t)items[e];
            if (o == i || count == MAX_ADJ) continue;
            const double nd = n0[3 * i] * n0[3 * o] + n0[3 * i + 1] * n0[3 * o + 1] +
                              n0[3 * i + 2] * n0[3 * o + 2];
            if (nd > -0.5 && dist2(x0 + 3 * i, x0 + 3 * o) <= r2)
              sg->adj[MAX_ADJ * i + count++] = (int)o;
          }
        }
    for (; count < MAX_ADJ; count++)
      sg->adj[MAX_ADJ * i + count] = -1;
  }
#undef BUCKET
  free(start);
  free(items);
  return COH_SUCCESS;
}

/* Boundary node positions onto the surface: the nearer hit along the polycube face's normal
 * (either way, within a cube) whose surface normal agrees, else the closest point. */
static void project(const coh_mesh_index *mi, const double *x, const double *axis, double reach,
                    double *out, double *normal) {
  double best = -1.0, nrm[3], bn[3] = {0, 0, 0};
  for (int s = 0; s < 2; s++) {
    const double dir[3] = {s ? -axis[0] : axis[0], s ? -axis[1] : axis[1], s ? -axis[2] : axis[2]};
    const double t = coh_mesh_index_ray(mi, x, dir, reach, nrm);
    if (t >= 0.0 && nrm[0] * axis[0] + nrm[1] * axis[1] + nrm[2] * axis[2] > 0.0 &&
        (best < 0.0 || t < best)) {
      best = t;
      for (int a = 0; a < 3; a++) {
        out[a] = x[a] + t * dir[a];
        bn[a] = nrm[a];
      }
    }
  }
  if (best >= 0.0) {
    memcpy(normal, bn, sizeof bn);
    return;
  }
  coh_mesh_index_closest(mi, x, out, normal);
}

/* Every node's six links (coh_polygrid_link), tabled once for the passes below. */
static long *link_table(const coh_polygrid *g) {
  long *links = coh_malloc(6 * (g->nodes ? g->nodes : 1) * sizeof *links, "the link table");
  for (size_t p = 0; links && p < g->nodes; p++)
    for (int d = 0; d < 6; d++)
      links[6 * p + (size_t)d] = coh_polygrid_link(g, p, d);
  return links;
}

/* The far end of a tabled link: an interior node's position or a boundary node's. */
static const double *link_end(const long link, const double *x, const double *xb) {
  return link >= 0 ? x + 3 * (size_t)link : xb + 3 * (size_t)(-1 - link);
}

/* Gauss-Seidel centroid passes: each node with move[p] != 0 goes to the mean of its six link
 * ends. */
static void centroid_passes(size_t n, const long *links, double *x, const double *xb,
                            const unsigned char *move, int iterations) {
  for (int it = 0; it < iterations; it++)
    for (size_t p = 0; p < n; p++) {
      if (!move[p]) continue;
      double mean[3] = {0, 0, 0};
      for (int d = 0; d < 6; d++) {
        const double *y = link_end(links[6 * p + (size_t)d], x, xb);
        for (int a = 0; a < 3; a++)
          mean[a] += y[a] / 6.0;
      }
      memcpy(x + 3 * p, mean, sizeof mean);
    }
}

/* Gauss-Seidel Laplacian smoothing of the displacement of the free nodes (free_node[n] != 0):
 * each takes the mean displacement of its six linked nodes; then the positions themselves, each
 * node at the centroid of its links' ends, which puts the second layer between the first and the
 * third where the surface moved by more than a cell. */
static void smooth_interior(size_t n, const long *links, const double *x0, const double *xb0,
                            double *x, const double *xb, const unsigned char *free_node,
                            int iterations) {
  for (int it = 0; it < iterations; it++)
    for (size_t p = 0; p < n; p++) {
      if (!free_node[p]) continue;
      double mean[3] = {0, 0, 0};
      for (int d = 0; d < 6; d++) {
        const long link = links[6 * p + (size_t)d];
        const double *now = link_end(link, x, xb), *was = link_end(link, x0, xb0);
        for (int a = 0; a < 3; a++)
          mean[a] += (now[a] - was[a]) / 6.0;
      }
      for (int a = 0; a < 3; a++)
        x[3 * p + (size_t)a] = x0[3 * p + (size_t)a] + mean[a];
    }
  centroid_passes(n, links, x, xb, free_node, iterations);
}

/* Sum over the free nodes of the variance of their six link lengths, and its gradient step:
 * each free node moves against d/dx of its own variance and its neighbours'. */
static double variance_sum(size_t n, const long *links, const double *x, const double *xb,
                           const unsigned char *free_node) {
  double total = 0.0;
  for (size_t p = 0; p < n; p++) {
    if (!free_node[p]) continue;
    double len[6], mean = 0.0, var = 0.0;
    for (int d = 0; d < 6; d++) {
      len[d] = sqrt(dist2(x + 3 * p, link_end(links[6 * p + (size_t)d], x, xb)));
      mean += len[d] / 6.0;
    }
    for (int d = 0; d < 6; d++)
      var += (len[d] - mean) * (len[d] - mean) / 6.0;
    total += var;
  }
  return total;
}

static void variance_step(size_t n, const long *links, double *x, const double *xb,
                          const unsigned char *free_node, double step, double *grad) {
  memset(grad, 0, 3 * n * sizeof *grad);
  for (size_t p = 0; p < n; p++) {
    if (!free_node[p]) continue;
    double len[6], dir[6][3], mean = 0.0;
    const long *link = links + 6 * p;
    for (int d = 0; d < 6; d++) {
      const double *y = link_end(link[d], x, xb);
      len[d] = sqrt(dist2(x + 3 * p, y));
      for (int a = 0; a < 3; a++)
        dir[d][a] = len[d] > 0.0 ? (x[3 * p + (size_t)a] - y[a]) / len[d] : 0.0;
      mean += len[d] / 6.0;
    }
    for (int d = 0; d < 6; d++) { /* dVar/dlen_d = 2 (len_d - mean) / 6 */
      const double s = 2.0 * (len[d] - mean) / 6.0;
      for (int a = 0; a < 3; a++) {
        grad[3 * p + (size_t)a] += s * dir[d][a];
        if (link[d] >= 0 && free_node[link[d]])
          grad[3 * (size_t)link[d] + (size_t)a] -= s * dir[d][a];
      }
    }
  }
  for (size_t p = 0; p < n; p++)
    for (int a = 0; free_node[p] && a < 3; a++)
      x[3 * p + (size_t)a] -= step * grad[3 * p + (size_t)a];
}

static void store(coh_polygrid *g, const double *x, const double *xb, const double *nb) {
  for (size_t k = 0; k < 3 * g->nodes; k++)
    g->position[k] = (float)x[k];
  for (size_t k = 0; k < 3 * g->boundary; k++) {
    g->boundary_position[k] = (float)xb[k];
    g->boundary_normal[k] = (float)nb[k];
  }
}

coh_status coh_polygrid_fit_to_mesh(coh_polygrid *g, const coh_mesh *mesh,
                                    const coh_polygrid_fit_options *opt,
                                    coh_polygrid_fit_report *report) {
  if (!g || !mesh || !g->cube_ijk)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid fit: NULL argument");
  if (g->position)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid fit: the grid is already fitted");
  const coh_polygrid_fit_options o = opt ? *opt : coh_polygrid_fit_defaults();
  if (!(o.first_layer > 0.0 && o.first_layer < 1.0) || o.even_iterations < 0 ||
      !(o.max_invalid_fraction >= 0.0) || o.smooth_iterations < 0 || o.variance_iterations < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid fit: first layer %g (need 0 < d < 1 of the node spacing)",
                    o.first_layer);
  const double t0 = coh_now_seconds();
  const size_t n = g->nodes, nb = g->boundary;
  coh_polygrid_fit_report rep;
  memset(&rep, 0, sizeof rep);
  coh_mesh_index mi;
  surface_graph sg = {NULL};
  double *x0 = coh_malloc(3 * n * sizeof *x0, "positions"),
         *x = coh_malloc(3 * n * sizeof *x, "positions");
  double *xb0 = coh_malloc(3 * (nb + 1) * sizeof *xb0, "positions");
  double *nb0 = coh_malloc(3 * (nb + 1) * sizeof *nb0, "normals");
  double *xb = coh_malloc(3 * (nb + 1) * sizeof *xb, "positions");
  double *nrm = coh_malloc(3 * (nb + 1) * sizeof *nrm, "normals");
  double *tmp = coh_malloc(3 * (nb + 1) * sizeof *tmp, "positions");
  double *grad = coh_malloc(3 * n * sizeof *grad, "gradients");
  double *saved = coh_malloc(3 * n * sizeof *saved, "positions");
  long *links = link_table(g);
  unsigned char *free_node = coh_malloc(n ? n : 1, "the free nodes");
  unsigned *layer_count = coh_calloc(n ? n : 1, sizeof *layer_count, "the first layer");
  coh_status st = coh_mesh_index_build(mesh, &mi);
  if (st != COH_SUCCESS) goto cleanup;
  /* An inside-out mesh fails the fit's validity checks in a way that reads as a coarse polycube:
   * name the real cause instead. */
  if (mi.inside_out) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid fit: the mesh is inside out (negative signed volume: its triangles "
                  "wind clockwise seen from outside); flip its faces");
    goto cleanup;
  }
  if (!x0 || !x || !xb0 || !nb0 || !xb || !nrm || !tmp || !grad || !saved || !links || !free_node ||
      !layer_count) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t p = 0; p < n; p++)
    coh_polygrid_node_position(g, p, x0 + 3 * p);
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + (size_t)d];
      for (int f = 0; base >= 0 && f < g->res * g->res; f++) {
        const size_t i = (size_t)base + (size_t)f;
        coh_polygrid_face_point(g, b, d, f, xb0 + 3 * i, NULL);
        coh_polygrid_boundary_normal(g, b, d, f, nb0 + 3 * i);
      }
    }
  COH_TRY(st, build_surface_graph(g, xb0, nb0, &sg));
  /* 1. projection */
  for (size_t i = 0; i < nb; i++)
    project(&mi, xb0 + 3 * i, nb0 + 3 * i, g->cube_size, xb + 3 * i, nrm + 3 * i);
  /* 2. evening out: half a step to the mean of the surface neighbours, back onto the surface;
     untangling the projection of a cube face's staircase takes about R^2 / 2 steps */
  const int evens = o.even_iterations ? o.even_iterations : 8 + g->res * g->res / 2;
  rep.even_iterations = evens;
  for (int it = 0; it < evens; it++) {
    for (size_t i = 0; i < nb; i++) {
      double mean[3] = {0, 0, 0};
      int k = 0;
      for (; k < MAX_ADJ && sg.adj[MAX_ADJ * i + (size_t)k] >= 0; k++)
        for (int a = 0; a < 3; a++)
          mean[a] += xb[3 * (size_t)sg.adj[MAX_ADJ * i + (size_t)k] + (size_t)a];
      for (int a = 0; a < 3; a++)
        tmp[3 * i + (size_t)a] =
            k ? 0.5 * xb[3 * i + (size_t)a] + 0.5 * mean[a] / k : xb[3 * i + (size_t)a];
    }
    for (size_t i = 0; i < nb; i++)
      coh_mesh_index_closest(&mi, tmp + 3 * i, xb + 3 * i, nrm + 3 * i);
  }
  /* the mean distance between connected boundary nodes */
  double sum = 0.0;
  size_t pairs = 0;
  for (size_t i = 0; i < nb; i++)
    for (int k = 0; k < MAX_ADJ && sg.adj[MAX_ADJ * i + (size_t)k] >= 0; k++) {
      sum += sqrt(dist2(xb + 3 * i, xb + 3 * (size_t)sg.adj[MAX_ADJ * i + (size_t)k]));
      pairs++;
    }
  rep.boundary_spacing = pairs ? sum / (double)pairs : g->h;
  rep.first_layer = o.first_layer * rep.boundary_spacing;
  /* 3. the first interior layer: d inside along the normal, averaged over a cell's nodes */
  memcpy(x, x0, 3 * n * sizeof *x);
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + (size_t)d];
      for (int f = 0; base >= 0 && f < g->res * g->res; f++) {
        const size_t i = (size_t)base + (size_t)f;
        double unused[3];
        size_t p = 0;
        coh_polygrid_face_point(g, b, d, f, unused, &p);
        if (!layer_count[p]) memset(x + 3 * p, 0, 3 * sizeof *x);
        layer_count[p]++;
        for (int a = 0; a < 3; a++)
          x[3 * p + (size_t)a] += xb[3 * i + (size_t)a] - rep.first_layer * nrm[3 * i + (size_t)a];
      }
    }
  for (size_t p = 0; p < n; p++) {
    free_node[p] = layer_count[p] == 0;
    for (int a = 0; layer_count[p] && a < 3; a++)
      x[3 * p + (size_t)a] /= layer_count[p];
    rep.first_layer_nodes += layer_count[p] != 0;
  }
  /* 4. the rest: smooth displacements, then less variance of the link lengths */
  smooth_interior(n, links, x0, xb0, x, xb, free_node, o.smooth_iterations);
  rep.variance_before = variance_sum(n, links, x, xb, free_node);
  double step = 0.25, v = rep.variance_before;
  for (int it = 0; it < o.variance_iterations && v > 0.0; it++) {
    memcpy(saved, x, 3 * n * sizeof *x);
    variance_step(n, links, x, xb, free_node, step, grad);
    const double vn = variance_sum(n, links, x, xb, free_node);
    if (vn < v) {
      v = vn;
      step *= 1.2;
    } else {
      memcpy(x, saved, 3 * n * sizeof *x);
      step *= 0.5;
    }
  }
  rep.variance_after = v;
  /* 5. validity: inverted local frames repaired by local smoothing, else refused */
  g->position = coh_malloc(3 * n * sizeof(float), "fitted positions");
  g->boundary_position = coh_malloc(3 * (nb + 1) * sizeof(float), "fitted positions");
  g->boundary_normal = coh_malloc(3 * (nb + 1) * sizeof(float), "fitted normals");
  if (!g->position || !g->boundary_position || !g->boundary_normal) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  store(g, x, xb, nrm);
  COH_TRY(st, coh_polygrid_validity_check(g, &rep.validity));
  rep.inverted_before_repair = rep.validity.inverted;
  for (int round = 0; round < 8 && rep.validity.inverted; round++) {
    unsigned char *bad = NULL;
    COH_TRY(st, coh_polygrid_inverted_nodes(g, &bad));
    /* free nodes in and next to inverted cells take their neighbours' mean */
    for (size_t p = 0; p < n; p++)
      if (bad[p])
        for (int d = 0; d < 6; d++) {
          const long l = links[6 * p + (size_t)d];
          if (l >= 0 && free_node[l]) bad[l] = 2;
        }
    for (size_t p = 0; p < n; p++)
      bad[p] = bad[p] && free_node[p];
    centroid_passes(n, links, x, xb, bad, 20);
    free(bad);
    store(g, x, xb, nrm);
    COH_TRY(st, coh_polygrid_validity_check(g, &rep.validity));
  }
  /* the weights stay positive in inverted cells (they come from lengths), so the relaxation
     converges; such cells are only less accurate: a few are accepted, many refused */
  const double bad = (double)(rep.validity.inverted + rep.validity.inward_boundary);
  if (rep.validity.degenerate || bad > o.max_invalid_fraction * (double)(n + nb)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid fit: %zu inverted cells (of %zu before repair) and %zu boundary "
                  "nodes not outside their cell (more than %g of the nodes), %zu degenerate "
                  "links: the polycube is too coarse for this mesh; use a smaller cube size",
                  rep.validity.inverted, rep.inverted_before_repair, rep.validity.inward_boundary,
                  o.max_invalid_fraction, rep.validity.degenerate);
    goto cleanup;
  }
  rep.seconds = coh_now_seconds() - t0;
  if (report) *report = rep;
cleanup:
  if (st != COH_SUCCESS) {
    free(g->position);
    free(g->boundary_position);
    free(g->boundary_normal);
    g->position = g->boundary_position = g->boundary_normal = NULL;
  }
  coh_mesh_index_free(&mi);
  free(sg.adj);
  free(x0);
  free(x);
  free(xb0);
  free(nb0);
  free(xb);
  free(nrm);
  free(tmp);
  free(grad);
  free(saved);
  free(links);
  free(free_node);
  free(layer_count);
  return st;
}
