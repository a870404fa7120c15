/* The precomputed coefficients of the polygrid relaxation (formulas in include/coh/polygrid.h):
 * link weights from the node positions (fitted or axis-aligned) and the material, the diagonal,
 * the boundary update, and the validity counts (inverted local frames, degenerate links). */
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
  c->weight = coh_calloc(3 * n, sizeof(float), "link weights");
  c->diagonal = coh_malloc(n * sizeof(float), "diagonals");
  c->boundary_weight = coh_calloc(nb, sizeof(float), "boundary weights");
  c->alpha = coh_calloc(nb, sizeof(float), "boundary coefficients");
  c->beta = coh_calloc(nb, sizeof(float), "boundary coefficients");
  c->cell = coh_calloc(nb, sizeof(int), "boundary cells");
  if (source) c->source = coh_malloc(n * sizeof(float), "sources");
  if (phi_prime) c->scale = coh_malloc(n * sizeof(float), "kappa scales");
  if (!area || !length || !volume || !c->weight || !c->diagonal || !c->boundary_weight ||
      !c->alpha || !c->beta || !c->cell || (source && !c->source) || (phi_prime && !c->scale)) {
    free(area);
    free(length);
    free(volume);
    coh_polygrid_coefficients_free(c);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  /* pass 1: link lengths, extents, areas, volumes and the local frames' orientation */
  for (size_t p = 0; p < n; p++) {
    double x[3], end[6][3], extent[3];
    coh_polygrid_node_position(g, p, x);
    for (int d = 0; d < 6; d++) {
      const long link = coh_polygrid_link(g, p, d);
      coh_polygrid_link_end(g, p, d, link, end[d]);
      length[6 * p + (size_t)d] = distance(x, end[d]);
      if (length[6 * p + (size_t)d] < 1e-6 * g->h) c->degenerate++;
      /* a boundary neighbour sits on the surface: its whole distance is this cell's */
      extent[d / 2] =
          (d % 2 ? extent[d / 2] : 0.0) + (link >= 0 ? 0.5 : 1.0) * length[6 * p + (size_t)d];
    }
    for (int a = 0; a < 3; a++)
      area[3 * p + (size_t)a] = extent[(a + 1) % 3] * extent[(a + 2) % 3];
    volume[p] = extent[0] * extent[1] * extent[2];
    const double det = coh_polygrid_frame_determinant(g, p);
    if (!(det > 0.0)) c->inverted++;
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
        const double w = (phi_prime ? 1.0 : kp) * area[3 * p + (size_t)a] / L;
        const double alpha = 2.0 * C * kp / (2.0 * C * kp + L);
        c->boundary_weight[i] = (float)w;
        c->alpha[i] = (float)alpha;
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
  return COH_SUCCESS;
}
