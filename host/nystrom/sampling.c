/* Where the sampled columns and rows go (include/coh/nystrom.h, docs/nystrom.md "Sampling").
 *
 * Nyström extrapolates from A = T[I, J]. For local transport (subsurface scattering) T_ij falls
 * off with the distance between pixel i and light j, so independent random I and J make A a block
 * of mostly far-apart pairs whose small singular values are noise, and random J leaves holes that
 * the reconstruction must bridge. Rows at the pixels under the sampled lights put the transport's
 * peaks on A's diagonal (as reciprocal sampling does), and farthest-point lights cover the surface
 * evenly. Lloyd's relaxation of the farthest-point lights (a centroidal Voronoi tessellation of
 * the light grid) covers it more evenly still: every light's nearest sample is closer on average,
 * and the Nyström error at a light follows that distance. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"

/* All of [0, n) in a seeded random order (Fisher-Yates). */
static void shuffled(int n, uint32_t seed, int *p) {
  for (int i = 0; i < n; i++)
    p[i] = i;
  for (int i = n - 1; i > 0; i--) {
    int j = (int)(coh_hash32(seed * 0x9e3779b9U ^ coh_hash32((uint32_t)i)) % (uint32_t)(i + 1));
    int t = p[i];
    p[i] = p[j];
    p[j] = t;
  }
}

/* Farthest-point sampling on a w x h grid (positions in units of the grid's extent, so the light
 * and pixel grids share coordinates), from the first point of a seeded order; ties go to the
 * earlier point of that order. */
static void spread(int w, int h, int k, const int *order, double *d2, int *out) {
  const int n = w * h;
  const double sx = w > 1 ? 1.0 / (w - 1) : 0.0, sy = h > 1 ? 1.0 / (h - 1) : 0.0;
  for (int q = 0; q < n; q++)
    d2[q] = INFINITY;
  int next = order[0];
  for (int s = 0; s < k; s++) {
    out[s] = next;
    const double x0 = (next % w) * sx, y0 = (next / w) * sy;
    double best = -1.0;
    for (int t = 0; t < n; t++) {
      const int q = order[t];
      const double dx = (q % w) * sx - x0, dy = (q / w) * sy - y0, d = dx * dx + dy * dy;
      if (d < d2[q]) d2[q] = d;
      if (d2[q] > best) {
        best = d2[q];
        next = q;
      }
    }
  }
}

/* Lloyd's relaxation of k generators on the points of a w x h grid (uniform weight, positions as in
 * spread()): each generator moves to the centroid of the grid points nearest to it (ties to the
 * earlier generator) until none moves by more than 1e-9 of the extent or LLOYD_ITERATIONS passes;
 * then each, in order, takes the free grid point nearest to it, and the result is put in
 * farthest-point order among themselves from the first, so every prefix stays spread. O(passes w h
 * k). gx, gy, sx, sy: k doubles each; cnt: k ints; d2: k doubles; used: w h bytes, zeroed. */
#define LLOYD_ITERATIONS 64
static void lloyd(int w, int h, int k, int *idx, double *gx, double *gy, double *sx, double *sy,
                  int *cnt, double *d2, unsigned char *used) {
  const int n = w * h;
  const double ux = w > 1 ? 1.0 / (w - 1) : 0.0, uy = h > 1 ? 1.0 / (h - 1) : 0.0;
  for (int s = 0; s < k; s++) {
    gx[s] = (idx[s] % w) * ux;
    gy[s] = (idx[s] / w) * uy;
  }
  for (int it = 0; it < LLOYD_ITERATIONS; it++) {
    for (int s = 0; s < k; s++) {
      sx[s] = sy[s] = 0.0;
      cnt[s] = 0;
    }
    for (int q = 0; q < n; q++) {
      const double x = (q % w) * ux, y = (q / w) * uy;
      int best = 0;
      double bd = INFINITY;
      for (int s = 0; s < k; s++) {
        const double d = (x - gx[s]) * (x - gx[s]) + (y - gy[s]) * (y - gy[s]);
        if (d < bd) {
          bd = d;
          best = s;
        }
      }
      sx[best] += x;
      sy[best] += y;
      cnt[best]++;
    }
    double moved = 0.0;
    for (int s = 0; s < k; s++) {
      if (!cnt[s]) continue; /* no grid point of its own: it stays */
      const double nx = sx[s] / cnt[s], ny = sy[s] / cnt[s];
      moved = fmax(moved, fmax(fabs(nx - gx[s]), fabs(ny - gy[s])));
      gx[s] = nx;
      gy[s] = ny;
    }
    if (moved <= 1e-9) break;
  }
  for (int s = 0; s < k; s++) { /* snap: k <= n, so a free point always remains */
    int best = -1;
    double bd = INFINITY;
    for (int q = 0; q < n; q++) {
      const double dx = (q % w) * ux - gx[s], dy = (q / w) * uy - gy[s], d = dx * dx + dy * dy;
      if (!used[q] && d < bd) {
        bd = d;
        best = q;
      }
    }
    used[best] = 1;
    idx[s] = best;
  }
  /* farthest-point order among the snapped points, from the first (ties to the earlier one) */
  for (int s = 0; s < k; s++)
    d2[s] = INFINITY;
  for (int s = 0; s + 1 < k; s++) {
    const double x0 = (idx[s] % w) * ux, y0 = (idx[s] / w) * uy;
    int next = s + 1;
    for (int t = s + 1; t < k; t++) {
      const double dx = (idx[t] % w) * ux - x0, dy = (idx[t] / w) * uy - y0;
      d2[t] = fmin(d2[t], dx * dx + dy * dy);
      if (d2[t] > d2[next]) next = t;
    }
    const int tq = idx[s + 1];
    const double td = d2[s + 1];
    idx[s + 1] = idx[next];
    d2[s + 1] = d2[next];
    idx[next] = tq;
    d2[next] = td;
  }
}

/* The free pixel nearest to light j (ring search around its position on the pixel grid). */
static int nearest_free_pixel(int pw, int ph, int lw, int lh, int j, const unsigned char *used) {
  const double tx = lw > 1 ? (double)(j % lw) / (lw - 1) * (pw - 1) : 0.5 * (pw - 1);
  const double ty = lh > 1 ? (double)(j / lw) / (lh - 1) * (ph - 1) : 0.5 * (ph - 1);
  const int cx = (int)lround(tx), cy = (int)lround(ty);
  int best = -1;
  double bd = INFINITY;
  /* Past the ring where a free pixel first shows up, one more ring can still hold a nearer one. */
  for (int rad = 0, found = -1; rad <= pw + ph && (found < 0 || rad <= found + 1); rad++)
    for (int y = cy - rad; y <= cy + rad; y++)
      for (int x = cx - rad; x <= cx + rad; x++) {
        if (x < 0 || y < 0 || x >= pw || y >= ph) continue;
        if (abs(x - cx) != rad && abs(y - cy) != rad) continue; /* the ring only */
        const int q = y * pw + x;
        const double d = (x - tx) * (x - tx) + (y - ty) * (y - ty);
        if (!used[q] && d < bd) {
          bd = d;
          best = q;
          if (found < 0) found = rad;
        }
      }
  return best;
}

const char *coh_nystrom_pattern_name(coh_nystrom_pattern pattern) {
  switch (pattern) {
  case COH_NYSTROM_PATTERN_RANDOM: return "random";
  case COH_NYSTROM_PATTERN_COLOCATED: return "colocated";
  case COH_NYSTROM_PATTERN_SPREAD: return "spread";
  case COH_NYSTROM_PATTERN_CVT: return "cvt";
  }
  return "unknown";
}

coh_status coh_nystrom_pick_samples(int pixel_w, int pixel_h, int light_w, int light_h,
                                    coh_nystrom_pattern pattern, uint32_t seed, int c,
                                    int *col_index, int r, int *row_index) {
  const double m = (double)pixel_w * pixel_h, n = (double)light_w * light_h;
  if (pixel_w < 1 || pixel_h < 1 || light_w < 1 || light_h < 1 || m > 1 << 28 || n > 1 << 28 ||
      c < 1 || c > n || r < 0 || r > m || !col_index || (r > 0 && !row_index) ||
      pattern < COH_NYSTROM_PATTERN_RANDOM || pattern > COH_NYSTROM_PATTERN_CVT)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "pick samples: %d columns of a %dx%d light grid and %d rows of a %dx%d pixel "
                    "grid (pattern %d): need 1 <= columns <= lights, 0 <= rows <= pixels",
                    c, light_w, light_h, r, pixel_w, pixel_h, (int)pattern);
  coh_status st = COH_SUCCESS;
  const int nl = light_w * light_h, np = pixel_w * pixel_h;
  int *order = coh_malloc((size_t)(nl > np ? nl : np) * sizeof(int), "a random order");
  const int fps = pattern == COH_NYSTROM_PATTERN_SPREAD || pattern == COH_NYSTROM_PATTERN_CVT;
  const int cvt = pattern == COH_NYSTROM_PATTERN_CVT;
  double *d2 = fps ? coh_malloc((size_t)nl * sizeof(double), "farthest-point distances") : NULL;
  double *gen = cvt ? coh_malloc((size_t)c * 4 * sizeof(double), "Lloyd generators") : NULL;
  int *cnt = cvt ? coh_malloc((size_t)c * sizeof(int), "Lloyd cell sizes") : NULL;
  unsigned char *lused = cvt ? coh_calloc((size_t)nl, 1, "the lights taken") : NULL;
  unsigned char *used = r > 0 ? coh_calloc((size_t)np, 1, "the rows taken") : NULL;
  if (!order || (fps && !d2) || (cvt && (!gen || !cnt || !lused)) || (r > 0 && !used)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  shuffled(nl, seed, order);
  if (fps)
    spread(light_w, light_h, c, order, d2, col_index);
  else
    memcpy(col_index, order, (size_t)c * sizeof(int));
  if (cvt)
    lloyd(light_w, light_h, c, col_index, gen, gen + c, gen + 2 * (size_t)c, gen + 3 * (size_t)c,
          cnt, d2, lused);
  if (r == 0) goto cleanup;
  int done = 0;
  if (pattern != COH_NYSTROM_PATTERN_RANDOM)
    for (; done < r && done < c; done++) {
      const int q = nearest_free_pixel(pixel_w, pixel_h, light_w, light_h, col_index[done], used);
      used[q] = 1; /* q >= 0: fewer rows than pixels were asked for */
      row_index[done] = q;
    }
  shuffled(np, seed + 7919u, order); /* the rest (all rows when random) in a random order */
  for (int t = 0; t < np && done < r; t++)
    if (!used[order[t]]) {
      used[order[t]] = 1;
      row_index[done++] = order[t];
    }
cleanup:
  free(order);
  free(d2);
  free(gen);
  free(cnt);
  free(lused);
  free(used);
  return st;
}
