/* 2D k-coherent candidates of one exemplar level (first step of the two-step search, §7.4.1):
 * the pixel itself, then the pixels whose 5x5 neighbourhoods are nearest (exactly, in the space
 * of the first PCA components) among those at least `exclude` pixels away in L-infinity
 * (toroidal): 2 in a pyramid, the tap spacing in a stack, so that trivial shifts of the pixel do
 * not crowd the list. Short lists (tiny levels) are completed with the nearest excluded pixels. */
#include <stdlib.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/solid_internal.h"

static int torus_dist(int a, int b, int m) {
  int d = abs(a - b) % m;
  return d < m - d ? d : m - d;
}

coh_status solid_build_cands2d(solid_level *lv, int k2, int dims, const double *proj) {
  coh_status st = COH_SUCCESS;
  const int n = lv->w * lv->h;
  const int exclude = lv->step > 1 ? lv->step : 2;
  const int wide = 2 * exclude - 1;
  int k = k2 + wide * wide;
  if (k > n) k = n;
  float *data = coh_malloc((size_t)n * (size_t)dims * sizeof(float), "2D candidate search");
  uint32_t *nn = coh_malloc((size_t)n * (size_t)k * sizeof(uint32_t), "2D candidate search");
  lv->cand2 = coh_malloc((size_t)n * (size_t)k2 * sizeof(uint32_t), "2D candidates");
  if (!data || !nn || !lv->cand2) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < (size_t)n * (size_t)dims; i++)
    data[i] = (float)proj[i];
  COH_TRY(st, solid_knn(data, n, data, n, dims, k, nn));
  for (int p = 0; p < n; p++) {
    uint32_t *out = lv->cand2 + (size_t)p * (size_t)k2;
    const uint32_t *row = nn + (size_t)p * (size_t)k;
    int got = 0;
    out[got++] = (uint32_t)p;
    const int pu = p % lv->w, pv = p / lv->w;
    for (int pass = 0; pass < 2 && got < k2; pass++)
      for (int j = 0; j < k && got < k2; j++) {
        int q = (int)row[j];
        if (q == p) continue;
        int far = torus_dist(q % lv->w, pu, lv->w) >= exclude ||
                  torus_dist(q / lv->w, pv, lv->h) >= exclude;
        if (far != (pass == 0)) continue; /* first the far ones, then the rest */
        out[got++] = (uint32_t)q;
      }
    while (got < k2) {
      out[got] = out[got - 1];
      got++;
    }
  }
cleanup:
  free(data);
  free(nn);
  return st;
}
