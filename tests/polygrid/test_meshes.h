/* Closed test meshes generated in memory: UV spheres and tori, axis-aligned boxes. */
#ifndef COH_TEST_MESHES_H
#define COH_TEST_MESHES_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/mesh.h"

/* A torus (R, r) or (r0 = 0) a sphere of radius R as a closed UV mesh, outward normals. */
static inline void uv_mesh(double R, double r, int nu, int nv, coh_mesh *m) {
  const int sphere = r == 0.0;
  const int rows = sphere ? nv - 1 : nv; /* sphere: rings between the poles */
  memset(m, 0, sizeof *m);
  m->vertex_count = (size_t)nu * rows + (sphere ? 2 : 0);
  m->positions = calloc(3 * m->vertex_count, sizeof(float));
  m->triangle_count = (size_t)2 * nu * (sphere ? rows : nv);
  m->triangles = calloc(3 * m->triangle_count, sizeof(unsigned));
  for (int j = 0; j < rows; j++)
    for (int i = 0; i < nu; i++) {
      const double u = 2 * M_PI * i / nu;
      float *v = m->positions + 3 * ((size_t)j * nu + i);
      if (sphere) {
        const double t = M_PI * (j + 1) / nv;
        v[0] = (float)(R * sin(t) * cos(u));
        v[1] = (float)(R * sin(t) * sin(u));
        v[2] = (float)(R * cos(t));
      } else {
        const double w = 2 * M_PI * j / nv;
        v[0] = (float)((R + r * cos(w)) * cos(u));
        v[1] = (float)((R + r * cos(w)) * sin(u));
        v[2] = (float)(r * sin(w));
      }
    }
  unsigned *t = m->triangles;
  size_t n = 0;
  const unsigned top = (unsigned)(nu * rows), bottom = top + 1;
  if (sphere) {
    m->positions[3 * top + 2] = (float)R;
    m->positions[3 * bottom + 2] = (float)-R;
  }
  for (int j = 0; j < (sphere ? rows - 1 : nv); j++)
    for (int i = 0; i < nu; i++) {
      const unsigned a = (unsigned)(j * nu + i), b = (unsigned)(j * nu + (i + 1) % nu);
      const unsigned c = (unsigned)(((j + 1) % rows) * nu + (i + 1) % nu),
                     d = (unsigned)(((j + 1) % rows) * nu + i);
      /* outward: the sphere's rings run down from the pole, the torus' tube angle up */
      const unsigned q[6] = {a, sphere ? d : b, c, a, c, sphere ? b : d};
      memcpy(t + 3 * n, q, sizeof q);
      n += 2;
    }
  if (sphere)
    for (int i = 0; i < nu; i++) { /* caps */
      const unsigned a = (unsigned)i, b = (unsigned)((i + 1) % nu);
      const unsigned c = (unsigned)((rows - 1) * nu + i),
                     d = (unsigned)((rows - 1) * nu + (i + 1) % nu);
      const unsigned q[6] = {top, a, b, bottom, d, c};
      memcpy(t + 3 * n, q, sizeof q);
      n += 2;
    }
  m->triangle_count = n;
}

/* The box [lo, hi] as 12 triangles, outward counter-clockwise. */
static inline void box_mesh(const double *lo, const double *hi, coh_mesh *m) {
  memset(m, 0, sizeof *m);
  m->vertex_count = 8;
  m->triangle_count = 12;
  m->positions = calloc(24, sizeof(float));
  m->triangles = calloc(36, sizeof(unsigned));
  for (int v = 0; v < 8; v++)
    for (int a = 0; a < 3; a++)
      m->positions[3 * v + a] = (float)(v >> a & 1 ? hi[a] : lo[a]);
  static const unsigned t[36] = {0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4,
                                 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5};
  memcpy(m->triangles, t, sizeof t);
}

#endif
