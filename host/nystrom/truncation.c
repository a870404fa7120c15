/* Choosing the truncation of f(A)^+ by holding out sampled rows.
 *
 * Nyström extrapolates: a row i outside the samples is f(C_i) f(A)^+ f(R). Small singular values
 * of f(A) make that unstable (errors of 10^2..10^20 on dipole transport at rcond 1e-6), large
 * thresholds throw away detail, and the best threshold depends on the data and the sample count.
 * The sampled rows R = T[I, :] give an honest test of exactly this extrapolation: split I into
 * folds, rebuild from the other rows (A1 = f(A)[I1, :], R1 = f(R)[I1, :]) and predict the held-out
 * rows on columns that were not sampled, T[I2, j] ~ f^-1(f(A)[I2, :] f(A1)^+ f(R1)[:, j]), in the
 * T domain (eq. 5.10's measure). The relative threshold with the least total held-out error over a
 * log grid (10^-0.5 .. 10^-7 in quarter decades) wins; that error is reported as cv_error. */
#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "nystrom/nystrom_internal.h"

#define GRID 27 /* 10^-0.5 ... 10^-7 */
#define FOLDS 4

static double grid_rcond(int q) { return pow(10.0, -0.5 - 0.25 * q); }

static double inverse_map(double k, double gamma, double scale, int power) {
  return power ? scale * (k > 0.0 ? pow(k, 1.0 / gamma) : 0.0) : scale * k;
}

/* Adds one fold's held-out squared errors per grid threshold to num[] (den: sum of squares). */
static coh_status fold(const nys_cv_input *in, int f, double *num, double *den) {
  const int r = in->r, c = in->c, nv = in->nv;
  int n1 = 0, n2 = 0;
  for (int i = 0; i < r; i++) {
    if (i % FOLDS == f)
      n2++;
    else
      n1++;
  }
  if (n1 < 1 || n2 < 1) return COH_SUCCESS;
  const int kk = n1 < c ? n1 : c;
  coh_status st = COH_SUCCESS;
  double *a1 = coh_malloc((size_t)n1 * (size_t)c * sizeof(double), "a fold of f(A)");
  double *a2 = coh_malloc((size_t)n2 * (size_t)c * sizeof(double), "a fold of f(A)");
  double *r1 = coh_malloc((size_t)n1 * (size_t)nv * sizeof(double), "a fold of f(R)");
  double *t2 = coh_malloc((size_t)n2 * (size_t)nv * sizeof(double), "held-out rows");
  double *u = coh_malloc((size_t)n1 * (size_t)kk * sizeof(double), "U of a fold");
  double *vt = coh_malloc((size_t)kk * (size_t)c * sizeof(double), "V^T of a fold");
  double *sv = coh_malloc((size_t)kk * sizeof(double), "singular values of a fold");
  double *av = coh_malloc((size_t)n2 * (size_t)kk * sizeof(double), "f(A2) V");
  double *ur = coh_malloc((size_t)kk * (size_t)nv * sizeof(double), "U^T f(R1)");
  double *k2 = coh_calloc((size_t)n2 * (size_t)nv, sizeof(double), "held-out predictions");
  double err_k[1] = {0.0};
  if (!a1 || !a2 || !r1 || !t2 || !u || !vt || !sv || !av || !ur || !k2) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int i = 0, i1 = 0, i2 = 0; i < r; i++) {
    if (i % FOLDS == f) {
      memcpy(a2 + (size_t)i2 * c, in->fa + (size_t)i * c, (size_t)c * sizeof(double));
      memcpy(t2 + (size_t)i2 * nv, in->tv + (size_t)i * nv, (size_t)nv * sizeof(double));
      i2++;
    } else {
      memcpy(a1 + (size_t)i1 * c, in->fa + (size_t)i * c, (size_t)c * sizeof(double));
      memcpy(r1 + (size_t)i1 * nv, in->frv + (size_t)i * nv, (size_t)nv * sizeof(double));
      i1++;
    }
  }
  lapack_int info = LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'S', n1, c, a1, c, sv, u, kk, vt, c);
  if (info != 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "nystrom: SVD of a held-out fold failed (info %d)",
                  (int)info);
    goto cleanup;
  }
  /* av = f(A2) V (n2 x kk), ur = U^T f(R1) (kk x nv) */
  cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n2, kk, c, 1.0, a2, c, vt, c, 0.0, av, kk);
  cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, kk, nv, n1, 1.0, u, kk, r1, nv, 0.0, ur, nv);
  /* The ranks the grid asks for; the held-out error is evaluated only at those. */
  int kq[GRID];
  for (int q = 0; q < GRID; q++) {
    kq[q] = 0;
    while (kq[q] < kk && sv[kq[q]] > grid_rcond(q) * sv[0])
      kq[q]++;
  }
  int done = 0; /* singular values accumulated into k2 */
  for (int q = 0; q < GRID; q++) {
    if (q > 0 && kq[q] == kq[q - 1]) {
      num[q] += err_k[0];
      continue;
    }
    for (; done < kq[q]; done++) {
      const double inv = 1.0 / sv[done];
      for (int i = 0; i < n2; i++) {
        const double w = av[(size_t)i * kk + done] * inv;
        for (int j = 0; j < nv; j++)
          k2[(size_t)i * nv + j] += w * ur[(size_t)done * nv + j];
      }
    }
    double e = 0.0;
    for (size_t x = 0; x < (size_t)n2 * (size_t)nv; x++) {
      const double d = inverse_map(k2[x], in->gamma, in->scale, in->power) - t2[x];
      e += d * d;
    }
    err_k[0] = isfinite(e) ? e : INFINITY; /* the error at the latest rank */
    num[q] += err_k[0];
  }
  for (size_t x = 0; x < (size_t)n2 * (size_t)nv; x++)
    *den += t2[x] * t2[x];
cleanup:
  free(a1);
  free(a2);
  free(r1);
  free(t2);
  free(u);
  free(vt);
  free(sv);
  free(av);
  free(ur);
  free(k2);
  return st;
}

coh_status nys_choose_rcond(const nys_cv_input *in, double *rcond, double *cv_error) {
  *rcond = NYS_RCOND_FALLBACK;
  *cv_error = NAN;
  if (in->r < 2 || in->nv < 1) return COH_SUCCESS; /* nothing to hold out */
  double num[GRID] = {0}, den = 0.0;
  for (int f = 0; f < FOLDS; f++) {
    coh_status st = fold(in, f, num, &den);
    if (st != COH_SUCCESS) return st;
  }
  if (!(den > 0.0)) return COH_SUCCESS;
  int best = -1;
  for (int q = 0; q < GRID; q++)
    if (best < 0 || num[q] < num[best]) best = q;
  *rcond = grid_rcond(best);
  *cv_error = sqrt(num[best] / den);
  return COH_SUCCESS;
}
