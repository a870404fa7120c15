/* The non-orthogonal part of the fitted polygrid's fluxes (docs/polygrid.md, "Convergent
 * fitting"). The relaxation's two-point flux w (phi_q - phi_p) across a face is exact only where
 * the link is normal to the face; on a fitted grid the faces are sheared by an amount that does
 * not shrink with R (it is the map's, not the cells'), so the two-point scheme converges to the
 * wrong answer. The full flux K S . grad phi (S the face's vector area, grad phi on the face from
 * the two cells' least-squares gradients with its component along the link replaced by the
 * difference quotient) minus the two-point flux is handed to the relaxation as a source
 * (deferred correction), recomputed from the previous solution until it settles. Measured
 * (docs/polygrid.md): unlimited, the iteration diverges on most fitted spheres (a growing mode at
 * the cells of the polycube's edges); each face's correction limited to its two-point flux, it
 * is stable and halves the error, short of first order. Not yet used by the solve. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/vec3.h"
#include "polygrid/polygrid_internal.h"

/* Solves the 3 x 3 system m g = r (Cramer); 0 when m is singular. */
static int solve3(const double m[3][3], const double r[3], double g[3]) {
  double c0[3], det;
  vec3_cross(m[1], m[2], c0);
  det = vec3_dot(m[0], c0);
  if (!(fabs(det) > 0.0)) return 0;
  for (int i = 0; i < 3; i++) {
    double t[3][3];
    memcpy(t, m, sizeof t);
    for (int k = 0; k < 3; k++)
      t[k][i] = r[k];
    double c[3];
    vec3_cross(t[1], t[2], c);
    g[i] = vec3_dot(t[0], c) / det;
  }
  return 1;
}

/* Per node: its face vector areas S_a = e_b x e_c (oriented along +a), its volume, and its
 * least-squares gradient from the six link ends. */
typedef struct node_geometry {
  double *S;    /* 9 per node */
  double *V;    /* per node */
  double *grad; /* 3 per node */
} node_geometry;

static void node_geometry_of(const coh_polygrid *g, const float *phi, const float *phi_b, size_t p,
                             node_geometry *ng) {
  double x[3], e[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, m[3][3] = {{0}}, r[3] = {0, 0, 0};
  coh_polygrid_node_position(g, p, x);
  for (int d = 0; d < 6; d++) {
    const long link = coh_polygrid_link(g, p, d);
    double end[3], D[3];
    coh_polygrid_link_end(g, p, d, link, end);
    const double w = link >= 0 ? 0.5 : 1.0, sign = d % 2 ? 1.0 : -1.0;
    const double dphi = (link >= 0 ? phi[link] : phi_b[-1 - link]) - phi[p];
    for (int k = 0; k < 3; k++) {
      D[k] = end[k] - x[k];
      e[d / 2][k] += w * sign * D[k];
    }
    for (int i = 0; i < 3; i++) {
      for (int k = 0; k < 3; k++)
        m[i][k] += D[i] * D[k];
      r[i] += D[i] * dphi;
    }
  }
  for (int a = 0; a < 3; a++) {
    double *S = ng->S + 9 * p + 3 * a;
    vec3_cross(e[(a + 1) % 3], e[(a + 2) % 3], S);
    if (vec3_dot(S, e[a]) < 0.0)
      for (int k = 0; k < 3; k++)
        S[k] = -S[k];
  }
  double c[3];
  vec3_cross(e[1], e[2], c);
  ng->V[p] = fabs(vec3_dot(e[0], c));
  if (!solve3(m, r, ng->grad + 3 * p)) memset(ng->grad + 3 * p, 0, 3 * sizeof(double));
}

static double harmonic(double a, double b) { return a + b > 0.0 ? 2.0 * a * b / (a + b) : 0.0; }

coh_status coh_polygrid_cross_flux_source(const coh_polygrid *g, const float *kappa,
                                          const float *phi, const float *phi_b, double limit,
                                          float *source) {
  if (!g || !kappa || !phi || !phi_b || !source || !(limit >= 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "cross flux: NULL argument");
  const size_t n = g->nodes;
  node_geometry ng = {coh_malloc(9 * (n ? n : 1) * sizeof(double), "face areas"),
                      coh_malloc((n ? n : 1) * sizeof(double), "volumes"),
                      coh_malloc(3 * (n ? n : 1) * sizeof(double), "gradients")};
  double *flux = coh_calloc(n ? n : 1, sizeof *flux, "cross fluxes");
  if (!ng.S || !ng.V || !ng.grad || !flux) {
    free(ng.S);
    free(ng.V);
    free(ng.grad);
    free(flux);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (size_t p = 0; p < n; p++)
    node_geometry_of(g, phi, phi_b, p, &ng);
  for (size_t p = 0; p < n; p++)
    for (int a = 0; a < 3; a++) { /* each interior face once: the link along +a */
      const long link = coh_polygrid_link(g, p, 2 * a + 1);
      if (link < 0) continue;
      const size_t q = (size_t)link;
      double xp[3], xq[3], D[3], S[3], gf[3];
      coh_polygrid_node_position(g, p, xp);
      coh_polygrid_node_position(g, q, xq);
      const double *Sp = ng.S + 9 * p + 3 * a, *Sq = ng.S + 9 * q + 3 * a;
      for (int k = 0; k < 3; k++) {
        D[k] = xq[k] - xp[k];
        S[k] = 0.5 * (Sp[k] + Sq[k]);
        gf[k] = 0.5 * (ng.grad[3 * p + k] + ng.grad[3 * q + k]);
      }
      const double L2 = vec3_dot(D, D);
      if (!(L2 > 0.0)) continue;
      const double dphi = (double)phi[q] - phi[p], along = (dphi - vec3_dot(gf, D)) / L2;
      for (int k = 0; k < 3; k++)
        gf[k] += along * D[k];
      const double K = harmonic(kappa[p], kappa[q]);
      const double two_point =
          K * 0.5 * (sqrt(vec3_dot(Sp, Sp)) + sqrt(vec3_dot(Sq, Sq))) / sqrt(L2) * dphi;
      double c = K * vec3_dot(S, gf) - two_point; /* into p, out of q */
      if (fabs(c) > limit * fabs(two_point))
        c = c > 0 ? limit * fabs(two_point) : -limit * fabs(two_point);
      flux[p] += c;
      flux[q] -= c;
    }
  for (size_t p = 0; p < n; p++)
    source[p] = ng.V[p] > 0.0 ? (float)(flux[p] / ng.V[p]) : 0.0f;
  free(ng.S);
  free(ng.V);
  free(ng.grad);
  free(flux);
  return COH_SUCCESS;
}
