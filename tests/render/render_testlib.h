/* Shared by the render tests: meshes built in memory and the pixel-exact orthographic camera. */
#ifndef COH_TESTS_RENDER_TESTLIB_H
#define COH_TESTS_RENDER_TESTLIB_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/coh.h"

/* A growable mesh with optional colours (always allocated, 3 per vertex). */
typedef struct test_mesh {
  coh_mesh m;
  size_t vcap, tcap;
} test_mesh;

static inline size_t tm_vertex(test_mesh *t, double x, double y, double z, const double *rgb) {
  if (t->m.vertex_count == t->vcap) {
    t->vcap = t->vcap ? 2 * t->vcap : 64;
    t->m.positions = realloc(t->m.positions, 3 * t->vcap * sizeof(float));
    t->m.colors = realloc(t->m.colors, 3 * t->vcap * sizeof(float));
  }
  float *p = t->m.positions + 3 * t->m.vertex_count, *c = t->m.colors + 3 * t->m.vertex_count;
  p[0] = (float)x;
  p[1] = (float)y;
  p[2] = (float)z;
  for (int i = 0; i < 3; i++)
    c[i] = rgb ? (float)rgb[i] : 1.0f;
  return t->m.vertex_count++;
}

static inline void tm_triangle(test_mesh *t, size_t a, size_t b, size_t c) {
  if (t->m.triangle_count == t->tcap) {
    t->tcap = t->tcap ? 2 * t->tcap : 64;
    t->m.triangles = realloc(t->m.triangles, 3 * t->tcap * sizeof(unsigned));
  }
  unsigned *d = t->m.triangles + 3 * t->m.triangle_count++;
  d[0] = (unsigned)a;
  d[1] = (unsigned)b;
  d[2] = (unsigned)c;
}

static inline void tm_free(test_mesh *t) {
  free(t->m.positions);
  free(t->m.colors);
  free(t->m.triangles);
  memset(t, 0, sizeof *t);
}

/* Looking down -z from z = 10 with view height = h pixels: world (x, y) is screen
 * (w/2 + x, h/2 - y), so pixel coordinates map to world ones exactly. */
static inline coh_render_camera pixel_camera(int w, int h) {
  coh_render_camera c;
  memset(&c, 0, sizeof c);
  c.eye[2] = 10.0;
  c.up[1] = 1.0;
  c.projection = COH_RENDER_ORTHOGRAPHIC;
  c.view_height = h;
  c.width = w;
  c.height = h;
  return c;
}

/* Pixel coordinates (x right, y down; pixel i has its centre at i + 0.5) to the pixel camera's
 * world x, y. */
static inline double world_x(int w, double sx) { return sx - 0.5 * w; }
static inline double world_y(int h, double sy) { return 0.5 * h - sy; }

/* A triangle given in pixel coordinates at depth z, wound to face the pixel camera. */
static inline void tm_screen_triangle(test_mesh *t, int w, int h, const double *sx,
                                      const double *sy, double z) {
  size_t v[3];
  for (int k = 0; k < 3; k++)
    v[k] = tm_vertex(t, world_x(w, sx[k]), world_y(h, sy[k]), z, NULL);
  /* Front faces run counter-clockwise in world x, y (seen from +z), which is counter-clockwise
   * on screen too: a negative signed area in pixel coordinates, whose y runs down. */
  double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
  if (area < 0)
    tm_triangle(t, v[0], v[1], v[2]);
  else
    tm_triangle(t, v[0], v[2], v[1]);
}

/* A UV sphere of radius r about c, counter-clockwise from outside. */
static inline void tm_sphere(test_mesh *t, const double *c, double r, int rings, int segments) {
  size_t base = t->m.vertex_count;
  tm_vertex(t, c[0], c[1], c[2] + r, NULL);
  for (int i = 1; i < rings; i++) {
    double th = M_PI * i / rings;
    for (int j = 0; j < segments; j++) {
      double ph = 2 * M_PI * j / segments;
      tm_vertex(t, c[0] + r * sin(th) * cos(ph), c[1] + r * sin(th) * sin(ph), c[2] + r * cos(th),
                NULL);
    }
  }
  size_t south = tm_vertex(t, c[0], c[1], c[2] - r, NULL);
#define RING(i, j) (base + 1 + (size_t)((i)-1) * (size_t)segments + (size_t)((j) % segments))
  for (int j = 0; j < segments; j++)
    tm_triangle(t, base, RING(1, j), RING(1, j + 1));
  for (int i = 1; i + 1 < rings; i++)
    for (int j = 0; j < segments; j++) {
      tm_triangle(t, RING(i, j), RING(i + 1, j), RING(i + 1, j + 1));
      tm_triangle(t, RING(i, j), RING(i + 1, j + 1), RING(i, j + 1));
    }
  for (int j = 0; j < segments; j++)
    tm_triangle(t, RING(rings - 1, j), south, RING(rings - 1, j + 1));
#undef RING
}

#endif
