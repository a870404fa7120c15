/* PCA of exemplar neighbourhoods and the integer codes synthesis compares.
 *
 * A neighbourhood is the 5x5 pixels around p (taps `step` apart), all channels, each value
 * multiplied by 3 so that it lives on the scale of a voxel's colour sum (the three exemplar
 * values added, 0..765). The basis is rounded to integers (1024 = 1.0) and codes are
 * clamp((basis . x - qlo[k]) / qstep, 0, 255) with one qstep for all dimensions, so that squared
 * code differences stay proportional to squared colour differences. Everything downstream of the
 * basis is integer arithmetic, identical on every device. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/solid_internal.h"

void solid_symmetric_eigen(int n, double *a, double *values, double *vecs) {
  /* vecs starts as identity; rotations are applied to its rows (eigenvectors end up in rows). */
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++)
      vecs[i * n + j] = i == j ? 1.0 : 0.0;
  double total = 0.0;
  for (int i = 0; i < n * n; i++)
    total += a[i] * a[i];
  for (int sweep = 0; sweep < 60; sweep++) {
    double off = 0.0;
    for (int i = 0; i < n; i++)
      for (int j = i + 1; j < n; j++)
        off += a[i * n + j] * a[i * n + j];
    if (off <= 1e-26 * total || off == 0.0) break;
    for (int p = 0; p < n; p++)
      for (int q = p + 1; q < n; q++) {
        double apq = a[p * n + q];
        if (fabs(apq) < 1e-300) continue;
        double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
        double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
        double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < n; k++) { /* columns p, q */
          double akp = a[k * n + p], akq = a[k * n + q];
          a[k * n + p] = c * akp - s * akq;
          a[k * n + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; k++) { /* rows p, q */
          double apk = a[p * n + k], aqk = a[q * n + k];
          a[p * n + k] = c * apk - s * aqk;
          a[q * n + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; k++) {
          double vp = vecs[p * n + k], vq = vecs[q * n + k];
          vecs[p * n + k] = c * vp - s * vq;
          vecs[q * n + k] = s * vp + c * vq;
        }
      }
  }
  for (int i = 0; i < n; i++)
    values[i] = a[i * n + i];
  /* Selection sort, descending; ties keep the lower index first. */
  for (int i = 0; i < n; i++) {
    int best = i;
    for (int j = i + 1; j < n; j++)
      if (values[j] > values[best]) best = j;
    if (best != i) {
      double t = values[i];
      values[i] = values[best];
      values[best] = t;
      for (int k = 0; k < n; k++) {
        double v = vecs[i * n + k];
        vecs[i * n + k] = vecs[best * n + k];
        vecs[best * n + k] = v;
      }
    }
  }
  for (int i = 0; i < n; i++) { /* sign: largest-magnitude entry positive */
    int big = 0;
    for (int k = 1; k < n; k++)
      if (fabs(vecs[i * n + k]) > fabs(vecs[i * n + big])) big = k;
    if (vecs[i * n + big] < 0)
      for (int k = 0; k < n; k++)
        vecs[i * n + k] = -vecs[i * n + k];
  }
}

void solid_project(const int16_t *basis, int d2, int channels, const int32_t *values,
                   int32_t *proj) {
  const int n = SOLID_N * SOLID_N * channels;
  for (int k = 0; k < d2; k++) {
    int32_t s = 0;
    for (int i = 0; i < n; i++)
      s += (int32_t)basis[k * n + i] * values[i];
    proj[k] = s;
  }
}

uint8_t solid_quantize(int32_t proj, int32_t lo, int32_t step) {
  int32_t q = (proj - lo) / step;
  return (uint8_t)(q < 0 ? 0 : q > 255 ? 255 : q);
}

/* The 25*channels values (3x scale) of the neighbourhood of pixel p. */
static void gather(const solid_level *lv, int channels, uint32_t p, int32_t *values) {
  int i = 0;
  for (int dv = -SOLID_HALF; dv <= SOLID_HALF; dv++)
    for (int du = -SOLID_HALF; du <= SOLID_HALF; du++) {
      const uint8_t *px = lv->pix + (size_t)solid_offset(lv, p, du, dv) * (size_t)channels;
      for (int c = 0; c < channels; c++)
        values[i++] = 3 * (int32_t)px[c];
    }
}

coh_status solid_level_pca(solid_level *lv, int channels, int d2, int dims, double *proj) {
  coh_status st = COH_SUCCESS;
  const int n = SOLID_N * SOLID_N * channels;
  const size_t pixels = (size_t)lv->w * (size_t)lv->h;
  double *cov = coh_calloc((size_t)n * (size_t)n, sizeof(double), "PCA covariance");
  double *mean = coh_calloc((size_t)n, sizeof(double), "PCA mean");
  double *vals = coh_calloc((size_t)n, sizeof(double), "PCA eigenvalues");
  double *vecs = coh_calloc((size_t)n * (size_t)n, sizeof(double), "PCA eigenvectors");
  int32_t *x = coh_calloc((size_t)n, sizeof(int32_t), "PCA sample");
  int32_t *pr = coh_calloc(pixels * (size_t)d2, sizeof(int32_t), "PCA projections");
  lv->basis = coh_calloc((size_t)d2 * (size_t)n, sizeof(int16_t), "PCA basis");
  lv->codes = coh_malloc(pixels * (size_t)d2, "PCA codes");
  if (!cov || !mean || !vals || !vecs || !x || !pr || !lv->basis || !lv->codes) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t p = 0; p < pixels; p++) {
    gather(lv, channels, (uint32_t)p, x);
    for (int i = 0; i < n; i++)
      mean[i] += x[i];
  }
  for (int i = 0; i < n; i++)
    mean[i] /= (double)pixels;
  for (size_t p = 0; p < pixels; p++) {
    gather(lv, channels, (uint32_t)p, x);
    for (int i = 0; i < n; i++) {
      double xi = x[i] - mean[i];
      for (int j = i; j < n; j++)
        cov[i * n + j] += xi * (x[j] - mean[j]);
    }
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < i; j++)
      cov[i * n + j] = cov[j * n + i];
  solid_symmetric_eigen(n, cov, vals, vecs);

  for (int k = 0; k < d2; k++)
    for (int i = 0; i < n; i++)
      lv->basis[k * n + i] = (int16_t)lrint(vecs[k * n + i] * SOLID_BASIS_ONE);
  int32_t lo[SOLID_MAX_D2], hi[SOLID_MAX_D2];
  for (int k = 0; k < d2; k++) {
    lo[k] = INT32_MAX;
    hi[k] = INT32_MIN;
  }
  for (size_t p = 0; p < pixels; p++) {
    gather(lv, channels, (uint32_t)p, x);
    solid_project(lv->basis, d2, channels, x, pr + p * (size_t)d2);
    for (int k = 0; k < d2; k++) {
      int32_t v = pr[p * (size_t)d2 + (size_t)k];
      if (v < lo[k]) lo[k] = v;
      if (v > hi[k]) hi[k] = v;
    }
    if (proj)
      for (int k = 0; k < dims; k++) {
        double s = 0.0;
        for (int i = 0; i < n; i++)
          s += vecs[k * n + i] * (double)x[i];
        proj[p * (size_t)dims + (size_t)k] = s;
      }
  }
  int32_t step = 1;
  for (int k = 0; k < d2; k++) {
    int32_t range = hi[k] - lo[k] + 1;
    int32_t s = (range + 255) / 256;
    if (s > step) step = s;
  }
  memset(lv->qlo, 0, sizeof lv->qlo);
  for (int k = 0; k < d2; k++) /* centre each dimension's range in the 256 codes */
    lv->qlo[k] = lo[k] - (step * 256 - (hi[k] - lo[k] + 1)) / 2;
  lv->qstep = step;
  for (size_t p = 0; p < pixels; p++)
    for (int k = 0; k < d2; k++)
      lv->codes[p * (size_t)d2 + (size_t)k] =
          solid_quantize(pr[p * (size_t)d2 + (size_t)k], lv->qlo[k], step);
cleanup:
  free(cov);
  free(mean);
  free(vals);
  free(vecs);
  free(x);
  free(pr);
  return st;
}
