/* Internal: the 3-vector arithmetic the renderer (camera, rasteriser, colour transfer) and the
 * polygrid's mesh index, cube carving and cross-flux share (doubles; one evaluation order
 * everywhere, so results are reproducible). */
#ifndef COH_CORE_VEC3_H
#define COH_CORE_VEC3_H

#include <math.h>

static inline double vec3_dot(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void vec3_sub(const double *a, const double *b, double *out) {
  for (int i = 0; i < 3; i++)
    out[i] = a[i] - b[i];
}

static inline void vec3_cross(const double *a, const double *b, double *out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Normalises v in place; 0 when it has no usable length. */
static inline int vec3_normalize(double *v) {
  const double n = sqrt(vec3_dot(v, v));
  if (!(n > 0.0) || !isfinite(n)) return 0;
  for (int i = 0; i < 3; i++)
    v[i] /= n;
  return 1;
}

#endif
