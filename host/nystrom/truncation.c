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

struct nys_cv_scratch {
  int r, c, nv; /* the shape it was made for */
  double *a1, *a2, *r1, *t2, *u, *vt, *sv, *av, *ur, *k2;
};

void nys_cv_scratch_destroy(nys_cv_scratch **ps) {
  if (!ps || !*ps) return;
  nys_cv_scratch *s = *ps;
  free(s->a1);
  free(s->a2);
  free(s->r1);
  free(s->t2);
  free(s->u);
  free(s->vt);
  free(s->sv);
  free(s->av);
  free(s->ur);
  free(s->k2);
  free(s);
  *ps = NULL;
}

coh_status nys_cv_scratch_create(int r, int c, int nv, nys_cv_scratch **out) {
  *out = NULL;
  nys_cv_scratch *s = coh_calloc(1, sizeof *s, "the held-out folds' scratch");
  if (!s) return COH_ERROR_OUT_OF_MEMORY;
  s->r = r;
  s->c = c;
  s->nv = nv;
  /* the largest fold of each side: n2 <= ceil(r / FOLDS) held out, n1 <= r - floor(r / FOLDS) */
  const size_t n2 = (size_t)(r + FOLDS - 1) / FOLDS, n1 = (size_t)(r - r / FOLDS);
  const size_t kk = n1 < (size_t)c ? n1 : (size_t)c, cc = (size_t)c, v = (size_t)nv;
  s->a1 = coh_malloc(n1 * cc * sizeof(double), "a fold of f(A)");
  s->a2 = coh_malloc(n2 * cc * sizeof(double), "a fold of f(A)");
  s->r1 = coh_malloc(n1 * v * sizeof(double), "a fold of f(R)");
  s->t2 = coh_malloc(n2 * v * sizeof(double), "held-out rows");
  s->u = coh_malloc(n1 * kk * sizeof(double), "U of a fold");
  s->vt = coh_malloc(kk * cc * sizeof(double), "V^T of a fold");
  s->sv = coh_malloc(kk * sizeof(double), "singular values of a fold");
  s->av = coh_malloc(n2 * kk * sizeof(double), "f(A2) V");
  s->ur = coh_malloc(kk * v * sizeof(double), "U^T f(R1)");
  s->k2 = coh_malloc(n2 * v * sizeof(double), "held-out predictions");
  if (!s->a1 || !s->a2 || !s->r1 || !s->t2 || !s->u || !s->vt || !s->sv || !s->av || !s->ur ||
      !s->k2) {
    nys_cv_scratch_destroy(&s);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  *out = s;
  return COH_SUCCESS;
}

/* Adds one fold's held-out squared errors per grid threshold to num[] (den: sum of squares). */
static coh_status fold(const nys_cv_input *in, nys_cv_scratch *s, int f, double *num, double *den) {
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
  double *a1 = s->a1, *a2 = s->a2, *r1 = s->r1, *t2 = s->t2, *u = s->u, *vt = s->vt, *sv = s->sv,
         *av = s->av, *ur = s->ur, *k2 = s->k2;
  double err_k[1] = {0.0};
  memset(k2, 0, (size_t)n2 * (size_t)nv * sizeof *k2);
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
  if (info != 0)
    return coh_fail(COH_ERROR_BAD_INPUT, "nystrom: SVD of a held-out fold failed (info %d)",
                    (int)info);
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
  return COH_SUCCESS;
}

coh_status nys_choose_rcond(const nys_cv_input *in, nys_cv_scratch *scratch, double *rcond,
                            double *cv_error) {
  *rcond = NYS_RCOND_FALLBACK;
  *cv_error = NAN;
  if (in->r < 2 || in->nv < 1) return COH_SUCCESS; /* nothing to hold out */
  if (!scratch || scratch->r != in->r || scratch->c != in->c || scratch->nv != in->nv)
    return coh_fail(COH_ERROR_INTERNAL, "nystrom: held-out scratch made for another shape");
  double num[GRID] = {0}, den = 0.0;
  for (int f = 0; f < FOLDS; f++) {
    coh_status st = fold(in, scratch, f, num, &den);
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
