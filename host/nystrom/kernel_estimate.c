/* Estimating the light transport kernel f(x) = x^gamma from the sampled block A (thesis 5.2.2):
 * g(gamma) = e_r e_s with e_r = ||f(A)||_* / ||f(A)||_2 (eq. 5.7) and e_s = int 1/f'(x) p(x) dx
 * (eq. 5.8), minimised by golden-section search in log(gamma) (eq. 5.9).
 *
 * Rules (docs/nystrom.md): entries below 0 count as 0; x = a_ij / max(a) lies in [0, 1]; p(x) is a
 * histogram of `bins` equal bins over [0, 1] (x = 1 in the last); 1/f'(x) = x^(1-gamma) / gamma is
 * evaluated at max(bin centre, x_floor), which keeps e_s finite for gamma > 1 at zero entries. */
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "nystrom/nystrom_internal.h"

void coh_nystrom_estimate_defaults(coh_nystrom_estimate_options *o) {
  if (!o) return;
  o->bins = 1000;
  o->x_floor = 1e-3;
  o->gamma_min = 1e-3;
  o->gamma_max = 1e3;
  o->log_tolerance = 1e-4;
}

coh_status nys_estimate_resolve(const coh_nystrom_estimate_options *in,
                                coh_nystrom_estimate_options *out) {
  coh_nystrom_estimate_defaults(out);
  if (!in) return COH_SUCCESS;
  if (in->bins) out->bins = in->bins;
  if (in->x_floor != 0.0) out->x_floor = in->x_floor;
  if (in->gamma_min != 0.0) out->gamma_min = in->gamma_min;
  if (in->gamma_max != 0.0) out->gamma_max = in->gamma_max;
  if (in->log_tolerance != 0.0) out->log_tolerance = in->log_tolerance;
  if (out->bins < 1 || out->bins > 1000000)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel estimate: bins = %d, must be 1..1000000",
                    out->bins);
  if (!(out->x_floor > 0.0 && out->x_floor < 1.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel estimate: x_floor = %g, must be in (0, 1)",
                    out->x_floor);
  if (!(out->gamma_min > 0.0 && out->gamma_max >= out->gamma_min && isfinite(out->gamma_max)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "kernel estimate: gamma interval [%g, %g] must satisfy 0 < min <= max < inf",
                    out->gamma_min, out->gamma_max);
  if (!(out->log_tolerance > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel estimate: log_tolerance = %g, must be > 0",
                    out->log_tolerance);
  return COH_SUCCESS;
}

coh_status coh_nystrom_singular_values(const float *a, int rows, int cols, size_t ld,
                                       double *sigma) {
  if (!a || !sigma || rows < 1 || cols < 1 || ld < (size_t)cols)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "singular values: a %dx%d matrix with leading dimension %zu", rows, cols, ld);
  size_t count;
  if (!coh_mul_size((size_t)rows, (size_t)cols, &count)) return COH_ERROR_OUT_OF_MEMORY;
  double *work = coh_malloc(count * sizeof(double), "a matrix for its SVD");
  if (!work) return COH_ERROR_OUT_OF_MEMORY;
  for (int i = 0; i < rows; i++)
    for (int j = 0; j < cols; j++)
      work[(size_t)i * (size_t)cols + (size_t)j] = a[(size_t)i * ld + (size_t)j];
  coh_status st = nys_svd_values(work, rows, cols, sigma);
  free(work);
  return st;
}

coh_status nys_svd_values(double *a, int rows, int cols, double *sigma) {
  coh_status st = nys_blas_ready("singular values");
  if (st != COH_SUCCESS) return st;
  /* jobz 'N': no vectors; LAPACKE still checks ldu and ldvt against the row-major shapes. */
  lapack_int info =
      LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'N', rows, cols, a, cols, sigma, NULL, rows, NULL, cols);
  if (info != 0)
    return coh_fail(info < 0 ? COH_ERROR_INTERNAL : COH_ERROR_BAD_INPUT,
                    "LAPACKE_dgesdd on a %dx%d matrix failed (info %d%s)", rows, cols, (int)info,
                    info > 0 ? ": no convergence" : "");
  return COH_SUCCESS;
}

int coh_nystrom_rank_at_energy(const double *sigma, int count, double energy) {
  if (!sigma || count < 1) return 0;
  double total = 0.0;
  for (int i = 0; i < count; i++)
    total += sigma[i] * sigma[i];
  if (!(total > 0.0)) return 0;
  double acc = 0.0;
  for (int i = 0; i < count; i++) {
    acc += sigma[i] * sigma[i];
    if (acc >= energy * total * (1.0 - 1e-12)) return i + 1;
  }
  return count;
}

/* The normalised, clamped block and its histogram: what every evaluation of g shares. */
typedef struct estimate_data {
  int r, c;
  double *x;      /* r*c values in [0, 1] */
  double *work;   /* r*c: f(A) for the SVD (LAPACK overwrites it) */
  double *sigma;  /* min(r, c) */
  double *p;      /* bins fractions */
  double *log_xb; /* log(max(bin centre, floor)) */
  coh_nystrom_estimate_options opt;
} estimate_data;

static void estimate_free(estimate_data *d) {
  free(d->x);
  free(d->work);
  free(d->sigma);
  free(d->p);
  free(d->log_xb);
  memset(d, 0, sizeof *d);
}

static coh_status estimate_prepare(const float *a, int r, int c, int channels, int channel,
                                   const coh_nystrom_estimate_options *options, estimate_data *d) {
  memset(d, 0, sizeof *d);
  coh_status st = nys_estimate_resolve(options, &d->opt);
  if (st != COH_SUCCESS) return st;
  if (!a || r < 1 || c < 1 || channels < 1 || channels > COH_NYSTROM_MAX_CHANNELS || channel < 0 ||
      channel >= channels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel estimate: block %dx%d, channel %d of %d", r,
                    c, channel, channels);
  const size_t count = (size_t)r * (size_t)c;
  const int bins = d->opt.bins;
  d->r = r;
  d->c = c;
  d->x = coh_malloc(count * sizeof(double), "the normalised block A");
  d->work = coh_malloc(count * sizeof(double), "f(A)");
  d->sigma = coh_malloc((size_t)(r < c ? r : c) * sizeof(double), "singular values of f(A)");
  d->p = coh_calloc((size_t)bins, sizeof(double), "the histogram of A");
  d->log_xb = coh_malloc((size_t)bins * sizeof(double), "histogram bin values");
  if (!d->x || !d->work || !d->sigma || !d->p || !d->log_xb) {
    estimate_free(d);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  double top = 0.0;
  for (size_t e = 0; e < count; e++) {
    double v = a[e * (size_t)channels + (size_t)channel];
    if (!isfinite(v)) {
      estimate_free(d);
      return coh_fail(COH_ERROR_BAD_INPUT, "kernel estimate: A[%zu][%zu] is %g", e / (size_t)c,
                      e % (size_t)c, v);
    }
    d->x[e] = v > 0.0 ? v : 0.0;
    if (d->x[e] > top) top = d->x[e];
  }
  if (!(top > 0.0)) {
    estimate_free(d);
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "kernel estimate: every entry of the %dx%d sampled block A (channel %d) is "
                    "<= 0; no kernel can be estimated",
                    r, c, channel);
  }
  for (size_t e = 0; e < count; e++) {
    d->x[e] /= top;
    int b = (int)(d->x[e] * bins);
    if (b >= bins) b = bins - 1;
    d->p[b] += 1.0 / (double)count;
  }
  for (int b = 0; b < bins; b++) {
    double centre = (b + 0.5) / bins;
    d->log_xb[b] = log(centre > d->opt.x_floor ? centre : d->opt.x_floor);
  }
  return COH_SUCCESS;
}

/* e_s = sum_b p_b x_b^(1-gamma) / gamma, in logs (gamma up to 1e3 overflows the powers). */
static double slope_factor(const estimate_data *d, double gamma) {
  double sum = 0.0, lg = log(gamma);
  for (int b = 0; b < d->opt.bins; b++)
    if (d->p[b] > 0.0) sum += d->p[b] * exp((1.0 - gamma) * d->log_xb[b] - lg);
  return sum;
}

static coh_status evaluate(estimate_data *d, double gamma, double *e_r, double *e_s) {
  const size_t count = (size_t)d->r * (size_t)d->c;
  for (size_t e = 0; e < count; e++)
    d->work[e] = d->x[e] > 0.0 ? pow(d->x[e], gamma) : 0.0;
  coh_status st = nys_svd_values(d->work, d->r, d->c, d->sigma);
  if (st != COH_SUCCESS) return st;
  const int k = d->r < d->c ? d->r : d->c;
  double nuclear = 0.0;
  for (int i = 0; i < k; i++)
    nuclear += d->sigma[i];
  /* sigma_max > 0: the largest entry maps to 1 for every gamma. */
  *e_r = nuclear / d->sigma[0];
  *e_s = slope_factor(d, gamma);
  return COH_SUCCESS;
}

coh_status coh_nystrom_objective(const float *a, int r, int c, int channels, int channel,
                                 double gamma, const coh_nystrom_estimate_options *options,
                                 double *rank_factor, double *slope) {
  if (!rank_factor || !slope || !(gamma > 0.0 && isfinite(gamma)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel objective: gamma = %g must be > 0", gamma);
  estimate_data d;
  coh_status st = estimate_prepare(a, r, c, channels, channel, options, &d);
  if (st != COH_SUCCESS) return st;
  st = evaluate(&d, gamma, rank_factor, slope);
  estimate_free(&d);
  return st;
}

typedef struct probe {
  double u, g, e_r, e_s; /* u = log(gamma) */
} probe;

static coh_status probe_at(estimate_data *d, double u, probe *p, probe *best, int *evaluations) {
  p->u = u;
  coh_status st = evaluate(d, exp(u), &p->e_r, &p->e_s);
  if (st != COH_SUCCESS) return st;
  p->g = p->e_r * p->e_s;
  if (isnan(p->g)) p->g = INFINITY;
  (*evaluations)++;
  if (p->g < best->g) *best = *p;
  return COH_SUCCESS;
}

coh_status coh_nystrom_estimate_kernel(const float *a, int r, int c, int channels, int channel,
                                       const coh_nystrom_estimate_options *options,
                                       coh_nystrom_kernel_fit *fit) {
  if (!fit) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "kernel estimate: fit is NULL");
  memset(fit, 0, sizeof *fit);
  estimate_data d;
  coh_status st = estimate_prepare(a, r, c, channels, channel, options, &d);
  if (st != COH_SUCCESS) return st;
  const double invphi = 0.5 * (sqrt(5.0) - 1.0);
  double lo = log(d.opt.gamma_min), hi = log(d.opt.gamma_max);
  probe best = {0.0, INFINITY, 0.0, 0.0}, p1, p2;
  int evaluations = 0;
  COH_TRY(st, probe_at(&d, hi - invphi * (hi - lo), &p1, &best, &evaluations));
  COH_TRY(st, probe_at(&d, lo + invphi * (hi - lo), &p2, &best, &evaluations));
  while (hi - lo > d.opt.log_tolerance && evaluations < 200) {
    if (p1.g <= p2.g) { /* the minimum lies in [lo, p2] */
      hi = p2.u;
      p2 = p1;
      COH_TRY(st, probe_at(&d, hi - invphi * (hi - lo), &p1, &best, &evaluations));
    } else {
      lo = p1.u;
      p1 = p2;
      COH_TRY(st, probe_at(&d, lo + invphi * (hi - lo), &p2, &best, &evaluations));
    }
  }
  if (!isfinite(best.g)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "kernel estimate: g(gamma) is not finite anywhere on "
                  "[%g, %g]",
                  d.opt.gamma_min, d.opt.gamma_max);
    goto cleanup;
  }
  fit->gamma = exp(best.u);
  fit->rank_factor = best.e_r;
  fit->slope_factor = best.e_s;
  fit->objective = best.g;
  fit->evaluations = evaluations;
  /* rank95 at the chosen gamma (the last SVD may have been elsewhere). */
  double er, es;
  COH_TRY(st, evaluate(&d, fit->gamma, &er, &es));
  fit->rank95 = coh_nystrom_rank_at_energy(d.sigma, d.r < d.c ? d.r : d.c, 0.95);
cleanup:
  estimate_free(&d);
  return st;
}
