/* The validity of a polygrid's geometry (include/coh/polygrid.h): the orientation of every
 * interior node's local frame, boundary nodes outside their cells, link lengths and weights. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "polygrid/polygrid_internal.h"

void coh_polygrid_link_end(const coh_polygrid *g, size_t n, int d, long link, double *x) {
  if (link >= 0) {
    coh_polygrid_node_position(g, (size_t)link, x);
    return;
  }
  const size_t R = (size_t)g->res, b = n / (R * R * R);
  const size_t i = (size_t)(-1 - link), f = i - (size_t)g->boundary_base[6 * b + (size_t)d];
  coh_polygrid_face_point(g, b, d, (int)f, x, NULL);
}

double coh_polygrid_frame_determinant(const coh_polygrid *g, size_t p) {
  double e[3][3];
  for (int a = 0; a < 3; a++) {
    double lo[3], hi[3];
    coh_polygrid_link_end(g, p, 2 * a, coh_polygrid_link(g, p, 2 * a), lo);
    coh_polygrid_link_end(g, p, 2 * a + 1, coh_polygrid_link(g, p, 2 * a + 1), hi);
    for (int k = 0; k < 3; k++)
      e[a][k] = hi[k] - lo[k];
  }
  return e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
         e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
         e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
}

coh_status coh_polygrid_inverted_nodes(const coh_polygrid *g, unsigned char **out) {
  unsigned char *bad = coh_calloc(g->nodes ? g->nodes : 1, 1, "the inverted nodes");
  if (!bad) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < g->nodes; p++)
    bad[p] = !(coh_polygrid_frame_determinant(g, p) > 0.0);
  *out = bad;
  return COH_SUCCESS;
}

coh_status coh_polygrid_validity_check(const coh_polygrid *g, coh_polygrid_validity *v) {
  if (!g || !v) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid validity: NULL argument");
  memset(v, 0, sizeof *v);
  double wmin = DBL_MAX, wmax = 0.0;
  for (size_t p = 0; p < g->nodes; p++) {
    v->inverted += !(coh_polygrid_frame_determinant(g, p) > 0.0);
    double x[3], lmin = DBL_MAX, lmax = 0.0, len[6], extent[3] = {0, 0, 0};
    long link[6];
    coh_polygrid_node_position(g, p, x);
    for (int d = 0; d < 6; d++) {
      double y[3];
      link[d] = coh_polygrid_link(g, p, d);
      coh_polygrid_link_end(g, p, d, link[d], y);
      len[d] = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                    (x[2] - y[2]) * (x[2] - y[2]));
      v->degenerate += len[d] < 1e-6 * g->h;
      lmin = fmin(lmin, len[d]);
      lmax = fmax(lmax, len[d]);
      extent[d / 2] += (link[d] >= 0 ? 0.5 : 1.0) * len[d];
    }
    v->max_aspect = fmax(v->max_aspect, lmin > 0.0 ? lmax / lmin : INFINITY);
    for (int d = 0; d < 6; d++) { /* this node's share of each link weight, unit kappa */
      const double w = extent[(d / 2 + 1) % 3] * extent[(d / 2 + 2) % 3] / fmax(len[d], 1e-300);
      wmin = fmin(wmin, w);
      wmax = fmax(wmax, w);
    }
  }
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + (size_t)d];
      for (int f = 0; base >= 0 && f < g->res * g->res; f++) {
        double xb[3], xc[3], nrm[3];
        size_t cell = 0;
        coh_polygrid_face_point(g, b, d, f, xb, &cell);
        coh_polygrid_node_position(g, cell, xc);
        coh_polygrid_boundary_normal(g, b, d, f, nrm);
        v->inward_boundary +=
            !((xb[0] - xc[0]) * nrm[0] + (xb[1] - xc[1]) * nrm[1] + (xb[2] - xc[2]) * nrm[2] > 0.0);
      }
    }
  v->min_weight_ratio = wmax > 0.0 ? wmin / wmax : 0.0;
  return COH_SUCCESS;
}
