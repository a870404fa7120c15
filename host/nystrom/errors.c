/* Reconstruction errors of thesis 5.4.1: the relative Frobenius error, and eq. 5.10 on the block
 * of T that no sample touched. */
#include <math.h>
#include <stdlib.h>

#include "coh/nystrom.h"

double coh_nystrom_relative_error(const float *truth, const float *approx, size_t count) {
  if (!truth || !approx) return NAN;
  double num = 0.0, den = 0.0;
  for (size_t i = 0; i < count; i++) {
    const double d = (double)truth[i] - (double)approx[i];
    num += d * d;
    den += (double)truth[i] * (double)truth[i];
  }
  return den > 0.0 ? sqrt(num / den) : NAN;
}

static unsigned char *mark(const int *idx, int count, int limit) {
  unsigned char *m = calloc((size_t)limit, 1);
  if (!m) return NULL;
  for (int i = 0; i < count; i++)
    if (idx[i] >= 0 && idx[i] < limit) m[idx[i]] = 1;
  return m;
}

double coh_nystrom_unsampled_error(const float *truth, const float *approx, int m, int n,
                                   int channels, const int *row_index, int r, const int *col_index,
                                   int c) {
  if (!truth || !approx || m < 1 || n < 1 || channels < 1 || (r > 0 && !row_index) ||
      (c > 0 && !col_index))
    return NAN;
  unsigned char *rows = mark(row_index, r, m), *cols = mark(col_index, c, n);
  double num = 0.0, den = 0.0;
  if (rows && cols)
    for (int i = 0; i < m; i++) {
      if (rows[i]) continue;
      for (int j = 0; j < n; j++) {
        if (cols[j]) continue;
        for (int ch = 0; ch < channels; ch++) {
          const size_t e = ((size_t)i * (size_t)n + (size_t)j) * (size_t)channels + (size_t)ch;
          const double d = (double)truth[e] - (double)approx[e];
          num += d * d;
          den += (double)truth[e] * (double)truth[e];
        }
      }
    }
  const int ok = rows && cols;
  free(rows);
  free(cols);
  return ok && den > 0.0 ? sqrt(num / den) : NAN;
}
