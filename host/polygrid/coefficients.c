/* The precomputed coefficients of the polygrid relaxation (formulas in include/coh/polygrid.h):
 * link weights from the node positions (fitted or axis-aligned) and the material, the diagonal,
 * the boundary update, and the count of degenerate links (coh_polygrid_validity_check counts
 * the rest). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "polygrid/polygrid_internal.h"

void coh_polygrid_coefficients_free(coh_polygrid_coefficients *c) {
  if (!c) return;
  free(c->weight);
  free(c->diagonal);
  free(c->source);
  free(c->boundary_weight);
  free(c->alpha);
  free(c->beta);
  free(c->cell);
  free(c->scale);
  memset(c, 0, sizeof *c);
}

static double distance(const double *a, const double *b) {
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
              (a[2] - b[2]) * (a[2] - b[2]));
}

static double harmonic(double a, double b) { return a + b > 0.0 ? 2.0 * a * b / (a + b) : 0.0; }

coh_status coh_polygrid_coefficients_compute(const coh_polygrid *g, coh_polygrid_form form,
                                             double C, const float *kappa, const float *mu,
                                             const float *source, coh_polygrid_coefficients *c) {
  memset(c, 0, sizeof *c);
  if (!(C > 0.0) || (form != COH_POLYGRID_CONSERVATIVE && form != COH_POLYGRID_PHI_PRIME))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid coefficients: C %g, form %d", C,
                    (int)form);
  const size_t n = g->nodes, nb = g->boundary ? g->boundary : 1;
  for (size_t p = 0; p < n; p++)
    if (!(kappa[p] > 0.0f && isfinite(kappa[p]) && mu[p] >= 0.0f && isfinite(mu[p])) ||
        (source && !isfinite(source[p])))
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "polygrid: node %zu has kappa %g, mu %g%s (need kappa > 0, mu >= 0, finite)",
                      p, (double)kappa[p], (double)mu[p],
                      source && !isfinite(source[p]) ? ", a non-finite source" : "");
  const int phi_prime = form == COH_POLYGRID_PHI_PRIME;
  double *area = coh_malloc(3 * n * sizeof *area, "link areas");
  double *length = coh_malloc(6 * n * sizeof *length, "link lengths");
  double *volume = coh_malloc(n * sizeof *volume, "cell volumes");
  double *boundary_area = coh_malloc(nb * sizeof *boundary_area, "boundary areas");
  c->weight = coh_calloc(3 * n, sizeof(float), "link weights");
  c->diagonal = coh_malloc(n * sizeof(float), "diagonals");
  c->boundary_weight = coh_calloc(nb, sizeof(float), "boundary weights");
  c->alpha = coh_calloc(nb, sizeof(float), "boundary coefficients");
  c->beta = coh_calloc(nb, sizeof(float), "boundary coefficients");
  c->cell = coh_calloc(nb, sizeof(int), "boundary cells");
  if (source) c->source = coh_malloc(n * sizeof(float), "sources");
  if (phi_prime) c->scale = coh_malloc(n * sizeof(float), "kappa scales");
  if (!area || !length || !volume || !boundary_area || !c->weight || !c->diagonal ||
      !c->boundary_weight || !c->alpha || !c->beta || !c->cell || (source && !c->source) ||
      (phi_prime && !c->scale)) {
    free(area);
    free(length);
    free(volume);
    free(boundary_area);
    coh_polygrid_coefficients_free(c);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  /* pass 1: link lengths, the cell's edge vectors, areas and volumes.
     Edge vector a: half of each link along a (a boundary neighbour's whole, it sits on the
     surface); area of the face across a: |e_b x e_c|; volume |det(e_x, e_y, e_z)|. Vectors
     rather than lengths, so that sheared cells do not count more area and volume than they
     span. */
  for (size_t p = 0; p < n; p++) {
    double x[3], end[6][3], e[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    coh_polygrid_node_position(g, p, x);
    for (int d = 0; d < 6; d++) {
      const long link = coh_polygrid_link(g, p, d);
      coh_polygrid_link_end(g, p, d, link, end[d]);
      length[6 * p + (size_t)d] = distance(x, end[d]);
      if (length[6 * p + (size_t)d] < 1e-6 * g->h) c->degenerate++;
      const double w = link >= 0 ? 0.5 : 1.0, sign = d % 2 ? 1.0 : -1.0;
      for (int k = 0; k < 3; k++)
        e[d / 2][k] += w * sign * (end[d][k] - x[k]);
    }
    for (int a = 0; a < 3; a++) {
      const double *u = e[(a + 1) % 3], *v = e[(a + 2) % 3];
      const double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
                   cz = u[0] * v[1] - u[1] * v[0];
      area[3 * p + (size_t)a] = sqrt(cx * cx + cy * cy + cz * cz);
    }
    volume[p] = fabs(e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
                     e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                     e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]));
    c->volume += volume[p];
  }
  /* the boundary nodes' areas: the parallelogram of their face neighbours (half the span between
     the two on each side of the face's u and v lines, one-sided at the face's edge): h^2 on an
     axis-aligned grid, the surface's own area element once fitted */
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + (size_t)d], R = g->res;
      for (int f = 0; base >= 0 && f < R * R; f++) {
        const int u = f % R, v = f / R;
        double t[2][3];
        for (int k = 0; k < 2; k++) {
          const int at = k ? v : u, step = k ? R : 1;
          const int lo = at > 0 ? f - step : f, hi = at < R - 1 ? f + step : f;
          double xl[3], xh[3];
          coh_polygrid_face_point(g, b, d, lo, xl, NULL);
          coh_polygrid_face_point(g, b, d, hi, xh, NULL);
          for (int a = 0; a < 3; a++)
            t[k][a] = (xh[a] - xl[a]) / (double)((hi - lo) / step);
        }
        const double cx = t[0][1] * t[1][2] - t[0][2] * t[1][1],
                     cy = t[0][2] * t[1][0] - t[0][0] * t[1][2],
                     cz = t[0][0] * t[1][1] - t[0][1] * t[1][0];
        boundary_area[(size_t)base + (size_t)f] = sqrt(cx * cx + cy * cy + cz * cz);
        c->area += boundary_area[(size_t)base + (size_t)f];
      }
    }
  /* pass 2: weights, diagonals, the boundary update */
  for (size_t p = 0; p < n; p++) {
    const double kp = kappa[p];
    double sum = 0.0;
    for (int d = 0; d < 6; d++) {
      const long link = coh_polygrid_link(g, p, d);
      const int a = d / 2;
      const double L = fmax(length[6 * p + (size_t)d], 1e-6 * g->h);
      if (link >= 0) {
        const size_t q = (size_t)link;
        const double K = phi_prime ? 1.0 : harmonic(kp, kappa[q]);
        const double w = K * 0.5 * (area[3 * p + (size_t)a] + area[3 * q + (size_t)a]) / L;
        if (d % 2) c->weight[3 * p + (size_t)a] = (float)w;
        sum += w;
      } else {
        const size_t i = (size_t)(-1 - link);
        const double w = (phi_prime ? 1.0 : kp) * boundary_area[i] / L;
        const double alpha = 2.0 * C * kp / (2.0 * C * kp + L);
        c->boundary_weight[i] = (float)w;
        c->alpha[i] = (float)(1.0 - alpha); /* stored as 1 - alpha: alpha is near 1 */
        c->beta[i] = (float)((1.0 - alpha) * (phi_prime ? kp : 1.0));
        c->cell[i] = (int)p;
        sum += w;
      }
    }
    c->diagonal[p] = (float)(sum + (phi_prime ? mu[p] / kp : mu[p]) * volume[p]);
    if (source) c->source[p] = (float)(source[p] * volume[p]);
    if (phi_prime) c->scale[p] = kappa[p];
  }
  free(area);
  free(length);
  free(volume);
  free(boundary_area);
  return COH_SUCCESS;
}
