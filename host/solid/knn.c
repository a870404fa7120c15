/* Nearest neighbours through FLANN's C API: a single kd-tree searched exactly (eps 0, no check
 * limit), one thread, fixed seed, so that the result is the same on every run. FLANN's own order
 * among equal distances is its own; each answer is re-sorted by (distance recomputed in double,
 * index) so that the order does not depend on it. */
#include <flann/flann.h>
#include <stdlib.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/solid_internal.h"

typedef struct ranked {
  double d;
  uint32_t i;
} ranked;

static int by_distance(const void *a, const void *b) {
  const ranked *x = a, *y = b;
  if (x->d != y->d) return x->d < y->d ? -1 : 1;
  return x->i < y->i ? -1 : x->i > y->i;
}

coh_status solid_knn(const float *data, int data_rows, const float *queries, int query_rows,
                     int dims, int k, uint32_t *out) {
  if (k < 1 || k > data_rows || dims < 1)
    return coh_fail(COH_ERROR_INTERNAL, "solid knn: k %d of %d rows, %d dims", k, data_rows, dims);
  coh_status st = COH_SUCCESS;
  int *idx = coh_malloc((size_t)query_rows * (size_t)k * sizeof(int), "nearest-neighbour indices");
  float *dist = coh_malloc((size_t)query_rows * (size_t)k * sizeof(float), "nearest distances");
  ranked *row = coh_malloc((size_t)k * sizeof(ranked), "nearest-neighbour row");
  flann_index_t index = NULL;
  if (!idx || !dist || !row) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  struct FLANNParameters fp = DEFAULT_FLANN_PARAMETERS;
  fp.algorithm = FLANN_INDEX_KDTREE_SINGLE;
  fp.leaf_max_size = 10;
  fp.checks = FLANN_CHECKS_UNLIMITED;
  fp.eps = 0.0f;
  fp.cores = 1;
  fp.trees = 1;
  fp.random_seed = 12345;
  fp.log_level = FLANN_LOG_NONE;
  fp.target_precision = -1.0f;
  float speedup = 0.0f;
  index = flann_build_index((float *)data, data_rows, dims, &speedup, &fp);
  if (!index) {
    st = coh_fail(COH_ERROR_INTERNAL, "FLANN could not build a kd-tree over %d rows", data_rows);
    goto cleanup;
  }
  if (flann_find_nearest_neighbors_index(index, (float *)queries, query_rows, idx, dist, k, &fp) <
      0) {
    st = coh_fail(COH_ERROR_INTERNAL, "FLANN search over %d queries failed", query_rows);
    goto cleanup;
  }
  for (int q = 0; q < query_rows; q++) {
    const float *qv = queries + (size_t)q * (size_t)dims;
    for (int j = 0; j < k; j++) {
      int i = idx[(size_t)q * (size_t)k + (size_t)j];
      if (i < 0 || i >= data_rows) {
        st = coh_fail(COH_ERROR_INTERNAL, "FLANN returned index %d of %d rows", i, data_rows);
        goto cleanup;
      }
      const float *dv = data + (size_t)i * (size_t)dims;
      double s = 0.0;
      for (int c = 0; c < dims; c++) {
        double e = (double)qv[c] - (double)dv[c];
        s += e * e;
      }
      row[j].d = s;
      row[j].i = (uint32_t)i;
    }
    qsort(row, (size_t)k, sizeof *row, by_distance);
    for (int j = 0; j < k; j++)
      out[(size_t)q * (size_t)k + (size_t)j] = row[j].i;
  }
cleanup:
  if (index) flann_free_index(index, &fp);
  free(idx);
  free(dist);
  free(row);
  return st;
}
