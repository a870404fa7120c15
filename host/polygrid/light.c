/* Incident light on the polygrid's boundary nodes (the first pass of §6.4): a directional light
 * shadowed by the polycube for axis-aligned grids, directional or point lights shadowed by the
 * mesh for fitted ones; and the radiance out. */
#include <math.h>

#include "core/error.h"
#include "polygrid/mesh_index.h"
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

coh_status coh_polygrid_mesh_light(const coh_polygrid *g, const coh_mesh *mesh, double C,
                                   const coh_polygrid_light *light, float *q) {
  if (!g || !mesh || !light || !q || !g->boundary_position)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "polygrid light: needs a grid fitted to the mesh (coh_polygrid_fit_to_mesh)");
  const double *v = light->vector;
  const double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(light->power >= 0.0) || !isfinite(light->power) || (!light->point && !(len > 0.0)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid light: power %g, direction of length %g",
                    light->power, len);
  coh_mesh_index mi;
  coh_status st = coh_mesh_index_build(mesh, &mi);
  if (st != COH_SUCCESS) return st;
  const double fdr = (C - 1.0) / (C + 1.0), eps = 1e-4 * g->h;
  for (size_t i = 0; i < g->boundary; i++) {
    const float *x = g->boundary_position + 3 * i, *n = g->boundary_normal + 3 * i;
    double to[3], dist = INFINITY, e = light->power;
    if (light->point) {
      for (int a = 0; a < 3; a++)
        to[a] = v[a] - x[a];
      dist = sqrt(to[0] * to[0] + to[1] * to[1] + to[2] * to[2]);
      if (!(dist > 0.0)) {
        q[i] = 0.0f;
        continue;
      }
      e /= dist * dist;
    } else {
      dist = INFINITY;
    }
    const double tl = light->point ? dist : len;
    for (int a = 0; a < 3; a++)
      to[a] = light->point ? to[a] / tl : -v[a] / tl;
    const double cosine = n[0] * to[0] + n[1] * to[1] + n[2] * to[2];
    double origin[3];
    for (int a = 0; a < 3; a++)
      origin[a] = x[a] + eps * n[a];
    const double reach = light->point ? dist - 2.0 * eps : 1e300;
    const int lit = cosine > 0.0 && coh_mesh_index_ray(&mi, origin, to, reach, NULL) < 0.0;
    q[i] = lit ? (float)(4.0 * e * cosine / (1.0 - fdr)) : 0.0f;
  }
  coh_mesh_index_free(&mi);
  return COH_SUCCESS;
}
