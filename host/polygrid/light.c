/* Incident light on the polygrid's boundary nodes (a directional light with a shadow test against
 * the polycube: the first pass of §6.4, before the mapping to the mesh) and the radiance out. */
#include <math.h>

#include "polygrid/polygrid_internal.h"

static int inside(const coh_polycube *p, const double *x) {
  int c[3];
  const int n[3] = {p->nx, p->ny, p->nz};
  for (int a = 0; a < 3; a++) {
    c[a] = (int)floor((x[a] - p->origin[a]) / p->cube_size);
    if (c[a] < 0 || c[a] >= n[a]) return 0;
  }
  return p->occupied[(size_t)c[0] + (size_t)n[0] * ((size_t)c[1] + (size_t)n[1] * (size_t)c[2])];
}

/* Marches from x towards the light (along -dir) in steps of a quarter cell until the point leaves
 * the lattice's box; 1 when it meets a cube. */
static int shadowed(const coh_polycube *p, const double *x, const double *to_light, double step) {
  const double lo[3] = {p->origin[0], p->origin[1], p->origin[2]};
  const double hi[3] = {lo[0] + p->nx * p->cube_size, lo[1] + p->ny * p->cube_size,
                        lo[2] + p->nz * p->cube_size};
  double y[3] = {x[0], x[1], x[2]};
  for (;;) {
    for (int a = 0; a < 3; a++)
      y[a] += step * to_light[a];
    if (y[0] < lo[0] || y[1] < lo[1] || y[2] < lo[2] || y[0] > hi[0] || y[1] > hi[1] ||
        y[2] > hi[2])
      return 0;
    if (inside(p, y)) return 1;
  }
}

void coh_polygrid_directional_light(const coh_polygrid *g, const coh_polycube *pc, double C,
                                    const double direction[3], double irradiance, float *q) {
  const double len =
      sqrt(direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]);
  const double to_light[3] = {-direction[0] / len, -direction[1] / len, -direction[2] / len};
  const double fdr = (C - 1.0) / (C + 1.0), R = g->res;
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + d];
      if (base < 0) continue;
      double normal[3] = {0, 0, 0};
      normal[d / 2] = d % 2 ? 1.0 : -1.0;
      const double cosine =
          normal[0] * to_light[0] + normal[1] * to_light[1] + normal[2] * to_light[2];
      for (int f = 0; f < (int)(R * R); f++) {
        double x[3];
        coh_polygrid_face_point(g, b, d, f, x, NULL);
        const int lit = cosine > 0.0 && !shadowed(pc, x, to_light, 0.25 * g->h);
        q[base + f] = lit ? (float)(4.0 * irradiance * cosine / (1.0 - fdr)) : 0.0f;
      }
    }
}

void coh_polygrid_radiance(const coh_polygrid *g, double C, double ft, const float *phi_b,
                           const float *q, float *radiance) {
  coh_diffusion_light_coefficients k;
  if (coh_diffusion_light_scales(C, &k) != COH_SUCCESS) return; /* C > 0 is the caller's */
  for (size_t b = 0; b < g->boundary; b++)
    radiance[b] = (float)coh_polygrid_radiance_at(&k, ft, phi_b[b], q[b]);
}
