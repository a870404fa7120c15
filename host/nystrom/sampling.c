/* Where the sampled columns and rows go (include/coh/nystrom.h, docs/nystrom.md "Sampling").
 *
 * Nyström extrapolates from A = T[I, J]. For local transport (subsurface scattering) T_ij falls
 * off with the distance between pixel i and light j, so independent random I and J make A a block
 * of mostly far-apart pairs whose small singular values are noise, and random J leaves holes that
 * the reconstruction must bridge. Rows at the pixels under the sampled lights put the transport's
 * peaks on A's diagonal (as reciprocal sampling does), and farthest-point lights cover the surface
 * evenly. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"

static uint32_t mix(uint32_t v) {
  v ^= v >> 16;
  v *= 0x7feb352dU;
  v ^= v >> 15;
  v *= 0x846ca68bU;
  v ^= v >> 16;
  return v;
}

/* All of [0, n) in a seeded random order (Fisher-Yates). */
static void shuffled(int n, uint32_t seed, int *p) {
  for (int i = 0; i < n; i++)
    p[i] = i;
  for (int i = n - 1; i > 0; i--) {
    int j = (int)(mix(seed * 0x9e3779b9U ^ mix((uint32_t)i)) % (uint32_t)(i + 1));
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
  }
  return "unknown";
}

coh_status coh_nystrom_pick_samples(int pixel_w, int pixel_h, int light_w, int light_h,
                                    coh_nystrom_pattern pattern, uint32_t seed, int c,
                                    int *col_index, int r, int *row_index) {
  const double m = (double)pixel_w * pixel_h, n = (double)light_w * light_h;
  if (pixel_w < 1 || pixel_h < 1 || light_w < 1 || light_h < 1 || m > 1 << 28 || n > 1 << 28 ||
      c < 1 || c > n || r < 0 || r > m || !col_index || (r > 0 && !row_index) ||
      pattern < COH_NYSTROM_PATTERN_RANDOM || pattern > COH_NYSTROM_PATTERN_SPREAD)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "pick samples: %d columns of a %dx%d light grid and %d rows of a %dx%d pixel "
                    "grid (pattern %d): need 1 <= columns <= lights, 0 <= rows <= pixels",
                    c, light_w, light_h, r, pixel_w, pixel_h, (int)pattern);
  coh_status st = COH_SUCCESS;
  const int nl = light_w * light_h, np = pixel_w * pixel_h;
  int *order = coh_malloc((size_t)(nl > np ? nl : np) * sizeof(int), "a random order");
  double *d2 = pattern == COH_NYSTROM_PATTERN_SPREAD
                   ? coh_malloc((size_t)nl * sizeof(double), "farthest-point distances")
                   : NULL;
  unsigned char *used = r > 0 ? coh_calloc((size_t)np, 1, "the rows taken") : NULL;
  if (!order || (pattern == COH_NYSTROM_PATTERN_SPREAD && !d2) || (r > 0 && !used)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  shuffled(nl, seed, order);
  if (pattern == COH_NYSTROM_PATTERN_SPREAD)
    spread(light_w, light_h, c, order, d2, col_index);
  else
    memcpy(col_index, order, (size_t)c * sizeof(int));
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
  free(used);
  return st;
}
