/* The kernel Nyström plan: validation of the samples, the kernel per channel, and the balanced
 * factors of the truncated pseudo-inverse,
 *   f(A) = U S V^T,  keep s_i > rcond s_1 (k of them),
 *   K = f(C) f(A)^+ f(R) = [f(C) V_k S_k^-1/2] [S_k^-1/2 U_k^T f(R)] = (f(C) M) Rf,
 * so that every row block of K costs two GEMMs, f(C_blk) M (b x c x k) and G Rf (b x k x width).
 * The balanced split keeps the float32 products free of the cancellation that f(A)^+ f(R) alone
 * would carry (entries up to 1/s_k). M and Rf are built in double from the samples. */
#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "nystrom/nystrom_internal.h"

void coh_nystrom_options_default(coh_nystrom_options *o) {
  if (!o) return;
  memset(o, 0, sizeof *o);
  o->kernel = COH_NYSTROM_KERNEL_POWER;
  o->rcond = 0.0; /* chosen by held-out rows */
  coh_nystrom_estimate_defaults(&o->estimate);
  o->gemm = COH_NYSTROM_GEMM_AUTO;
  o->negatives = COH_NYSTROM_NEGATIVE_CLAMP;
  o->block_bytes = (size_t)2 << 20;
}

static coh_status resolve_options(const coh_nystrom_options *in, coh_nystrom_options *out) {
  coh_nystrom_options_default(out);
  if (in) {
    *out = *in;
    if (out->block_bytes == 0) out->block_bytes = (size_t)2 << 20;
  }
  coh_status st = nys_estimate_resolve(in ? &in->estimate : NULL, &out->estimate);
  if (st != COH_SUCCESS) return st;
  if (out->kernel != COH_NYSTROM_KERNEL_POWER && out->kernel != COH_NYSTROM_KERNEL_IDENTITY)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: unknown kernel %d", (int)out->kernel);
  if (!(out->rcond >= 0.0 && out->rcond < 1.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "nystrom: rcond = %g, must be in (0, 1), or 0 to choose it from the samples",
                    out->rcond);
  for (int ch = 0; ch < COH_NYSTROM_MAX_CHANNELS; ch++)
    if (!(out->gamma[ch] >= 0.0 && isfinite(out->gamma[ch])))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "nystrom: gamma[%d] = %g, must be > 0 (fixed) or 0 (estimated)", ch,
                      out->gamma[ch]);
  if (out->negatives != COH_NYSTROM_NEGATIVE_CLAMP && out->negatives != COH_NYSTROM_NEGATIVE_REFUSE)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: unknown negatives policy %d",
                    (int)out->negatives);
  if (out->gamma_rule != COH_NYSTROM_GAMMA_OBJECTIVE &&
      out->gamma_rule != COH_NYSTROM_GAMMA_HELDOUT)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: unknown gamma rule %d",
                    (int)out->gamma_rule);
  if (out->block_rows < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: block_rows = %d, must be >= 0",
                    out->block_rows);
  return COH_SUCCESS;
}

/* Indices in [0, limit), none repeated. */
static coh_status check_indices(const char *what, const int *idx, int count, int limit) {
  if (!idx) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: %s index is NULL", what);
  unsigned char *seen = coh_calloc((size_t)limit, 1, "an index check");
  if (!seen) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  for (int i = 0; i < count && st == COH_SUCCESS; i++) {
    if (idx[i] < 0 || idx[i] >= limit)
      st = coh_fail(COH_ERROR_BAD_INPUT, "nystrom: %s index %d (entry %d) is outside [0, %d)", what,
                    idx[i], i, limit);
    else if (seen[idx[i]]++)
      st = coh_fail(COH_ERROR_BAD_INPUT, "nystrom: %s index %d appears twice (entry %d)", what,
                    idx[i], i);
  }
  free(seen);
  return st;
}

static coh_status check_samples(const coh_nystrom_samples *s) {
  if (!s) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: samples is NULL");
  if (s->m < 1 || s->n < 1)
    return coh_fail(COH_ERROR_BAD_INPUT, "nystrom: the matrix is %d x %d; both must be >= 1", s->m,
                    s->n);
  if (s->channels != 1 && s->channels != 3)
    return coh_fail(COH_ERROR_BAD_INPUT, "nystrom: %d channels; 1 or 3 are supported", s->channels);
  if (s->c < 1 || s->c > s->n)
    return coh_fail(COH_ERROR_BAD_INPUT, "nystrom: %d sampled columns of a matrix with %d", s->c,
                    s->n);
  if (!s->columns == !s->column_reader)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "nystrom: give the sampled columns either as an array or as a reader");
  coh_status st = check_indices("column", s->col_index, s->c, s->n);
  if (st != COH_SUCCESS) return st;
  const int reciprocal = !s->rows && !s->row_index && s->r == 0;
  if (reciprocal) {
    if (s->m != s->n)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "nystrom: reciprocal sampling (no rows given) needs a square matrix; this "
                      "one is %d x %d",
                      s->m, s->n);
    return COH_SUCCESS;
  }
  if (!s->rows || !s->row_index || s->r < 1 || s->r > s->m)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "nystrom: %d sampled rows (rows %s, row index %s) of a matrix with %d", s->r,
                    s->rows ? "given" : "NULL", s->row_index ? "given" : "NULL", s->m);
  return check_indices("row", s->row_index, s->r, s->m);
}

coh_status nys_column_rows(const coh_nystrom_plan *p, int row0, int count, float *tmp,
                           const float **rows) {
  if (p->columns) {
    *rows = p->columns + (size_t)row0 * (size_t)p->c * (size_t)p->channels;
    return COH_SUCCESS;
  }
  coh_status st = p->reader(p->reader_user, row0, count, tmp);
  if (st != COH_SUCCESS)
    return coh_fail_context(st, "reading rows %d..%d of the sampled columns", row0,
                            row0 + count - 1);
  *rows = tmp;
  return COH_SUCCESS;
}

/* Entry checks shared by C and R: NaN/Inf refused, negatives counted or refused, max per channel.
 */
typedef struct scan_state {
  coh_nystrom_negatives policy;
  size_t negatives;
  double most_negative;
  double max[COH_NYSTROM_MAX_CHANNELS];
} scan_state;

static coh_status scan_values(scan_state *s, const float *v, int rows, int cols, int channels,
                              int row0, const char *what) {
  for (int i = 0; i < rows; i++)
    for (int j = 0; j < cols; j++)
      for (int ch = 0; ch < channels; ch++) {
        const double x = v[((size_t)i * (size_t)cols + (size_t)j) * (size_t)channels + (size_t)ch];
        if (!isfinite(x))
          return coh_fail(COH_ERROR_BAD_INPUT, "nystrom: %s[%d][%d] (channel %d) is %g", what,
                          row0 + i, j, ch, x);
        if (x < 0.0) {
          if (s->policy == COH_NYSTROM_NEGATIVE_REFUSE)
            return coh_fail(COH_ERROR_BAD_INPUT,
                            "nystrom: %s[%d][%d] (channel %d) is %g < 0 (negatives refused)", what,
                            row0 + i, j, ch, x);
          s->negatives++;
          if (x < s->most_negative) s->most_negative = x;
        } else if (x > s->max[ch]) {
          s->max[ch] = x;
        }
      }
  return COH_SUCCESS;
}

static int pass_rows(const coh_nystrom_plan *p) {
  size_t per_row = (size_t)p->c * (size_t)p->channels * sizeof(float);
  size_t rows = ((size_t)4 << 20) / (per_row ? per_row : 1);
  if (rows < 1) rows = 1;
  if (rows > (size_t)p->m) rows = (size_t)p->m;
  return (int)rows;
}

static coh_status scan_columns(coh_nystrom_plan *p, scan_state *s) {
  const int rows = pass_rows(p);
  float *tmp = NULL;
  coh_status st = COH_SUCCESS;
  if (!p->columns) {
    tmp = coh_malloc((size_t)rows * (size_t)p->c * (size_t)p->channels * sizeof(float),
                     "a block of sampled columns");
    if (!tmp) return COH_ERROR_OUT_OF_MEMORY;
  }
  for (int row0 = 0; row0 < p->m && st == COH_SUCCESS; row0 += rows) {
    const int count = p->m - row0 < rows ? p->m - row0 : rows;
    const float *v;
    st = nys_column_rows(p, row0, count, tmp, &v);
    if (st == COH_SUCCESS) st = scan_values(s, v, count, p->c, p->channels, row0, "columns");
  }
  free(tmp);
  return st;
}

/* A = C[I, :] (r x c x channels); in reciprocal mode I = J. */
static coh_status gather_a(coh_nystrom_plan *p, float *a) {
  const size_t row_floats = (size_t)p->c * (size_t)p->channels;
  float *tmp = NULL;
  if (!p->columns && !(tmp = coh_malloc(row_floats * sizeof(float), "a sampled row")))
    return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  for (int i = 0; i < p->r && st == COH_SUCCESS; i++) {
    const float *v;
    st = nys_column_rows(p, p->row_index[i], 1, tmp, &v);
    if (st == COH_SUCCESS) memcpy(a + (size_t)i * row_floats, v, row_floats * sizeof(float));
  }
  free(tmp);
  return st;
}

/* Validation columns for the truncation choice: up to `limit` unsampled columns, evenly spread,
 * and R on them (r x nv x channels). */
typedef struct validation {
  int nv;
  float *tv;
} validation;

static coh_status gather_validation(coh_nystrom_plan *p, const float *rows, validation *v) {
  v->nv = 0;
  v->tv = NULL;
  if (p->opt.rcond > 0.0 || p->r < 2 || p->c >= p->n) return COH_SUCCESS;
  coh_status st = COH_SUCCESS;
  unsigned char *sampled = coh_calloc((size_t)p->n, 1, "a column mask");
  int *free_cols = coh_malloc((size_t)p->n * sizeof(int), "unsampled columns");
  float *tmp = NULL;
  if (!sampled || !free_cols) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int j = 0; j < p->c; j++)
    sampled[p->col_index[j]] = 1;
  int free_count = 0;
  for (int j = 0; j < p->n; j++)
    if (!sampled[j]) free_cols[free_count++] = j;
  /* Keep the held-out work near 2e7 multiply-adds per fold and threshold. */
  double budget = 2e7 / ((double)p->r * (double)p->c);
  int limit = budget < 64 ? 64 : budget > 2048 ? 2048 : (int)budget;
  v->nv = free_count < limit ? free_count : limit;
  const size_t nch = (size_t)p->channels;
  v->tv = coh_malloc((size_t)p->r * (size_t)v->nv * nch * sizeof(float), "validation rows");
  if (p->reciprocal && !p->columns)
    tmp = coh_malloc((size_t)p->c * nch * sizeof(float), "a sampled row");
  if (!v->tv || (p->reciprocal && !p->columns && !tmp)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int t = 0; t < v->nv; t++) {
    const int j = free_cols[(int)((double)t * free_count / v->nv)];
    const float *crow = NULL;
    if (p->reciprocal) COH_TRY(st, nys_column_rows(p, j, 1, tmp, &crow)); /* R[i, j] = C[j, i] */
    for (int i = 0; i < p->r; i++)
      for (size_t ch = 0; ch < nch; ch++) {
        float x = p->reciprocal ? crow[(size_t)i * nch + ch]
                                : rows[((size_t)i * (size_t)p->n + (size_t)j) * nch + ch];
        v->tv[((size_t)i * (size_t)v->nv + (size_t)t) * nch + ch] = x > 0.0f ? x : 0.0f;
      }
  }
cleanup:
  free(sampled);
  free(free_cols);
  free(tmp);
  if (st != COH_SUCCESS) {
    free(v->tv);
    v->tv = NULL;
  }
  return st;
}

static double kernel_of(double x, double inv_scale, double gamma, int power) {
  x = (x > 0.0 ? x : 0.0) * inv_scale;
  return power ? pow(x, gamma) : x;
}

/* Rf = W f(R) in column chunks (W = S_k^-1/2 U_k^T, k x r); R from the rows, or C^T. */
static coh_status build_rf(coh_nystrom_plan *p, const float *rows, int ch, const double *w) {
  nys_channel *c = &p->ch[ch];
  const int power = p->opt.kernel == COH_NYSTROM_KERNEL_POWER;
  const double inv_scale = 1.0 / c->scale;
  const int chunk = p->reciprocal ? pass_rows(p) : 1024;
  const int width_max = chunk < p->n ? chunk : p->n;
  coh_status st = COH_SUCCESS;
  double *fr = coh_malloc((size_t)p->r * (size_t)width_max * sizeof(double), "a block of f(R)");
  double *out = coh_malloc((size_t)c->k * (size_t)width_max * sizeof(double), "a block of Rf");
  float *tmp = NULL;
  if (!fr || !out) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  if (p->reciprocal && !p->columns) {
    tmp = coh_malloc((size_t)width_max * (size_t)p->c * (size_t)p->channels * sizeof(float),
                     "a block of sampled columns");
    if (!tmp) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
  }
  const size_t nch = (size_t)p->channels;
  for (int j0 = 0; j0 < p->n; j0 += width_max) {
    const int w_count = p->n - j0 < width_max ? p->n - j0 : width_max;
    if (p->reciprocal) { /* R[i, j] = T[J_i, j] = T[j, J_i] = C[j, i] */
      const float *v;
      COH_TRY(st, nys_column_rows(p, j0, w_count, tmp, &v));
      for (int jj = 0; jj < w_count; jj++)
        for (int i = 0; i < p->r; i++)
          fr[(size_t)i * (size_t)w_count + (size_t)jj] =
              kernel_of(v[((size_t)jj * (size_t)p->c + (size_t)i) * nch + (size_t)ch], inv_scale,
                        c->gamma, power);
    } else {
      for (int i = 0; i < p->r; i++)
        for (int jj = 0; jj < w_count; jj++)
          fr[(size_t)i * (size_t)w_count + (size_t)jj] =
              kernel_of(rows[((size_t)i * (size_t)p->n + (size_t)(j0 + jj)) * nch + (size_t)ch],
                        inv_scale, c->gamma, power);
    }
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, c->k, w_count, p->r, 1.0, w, p->r, fr,
                w_count, 0.0, out, w_count);
    for (int l = 0; l < c->k; l++)
      for (int jj = 0; jj < w_count; jj++)
        c->rf[(size_t)l * (size_t)p->n + (size_t)(j0 + jj)] =
            (float)out[(size_t)l * (size_t)w_count + (size_t)jj];
  }
cleanup:
  free(fr);
  free(out);
  free(tmp);
  return st;
}

/* Scratch of the held-out evaluations of one channel, allocated once per gamma search: R on the
 * validation columns (the same for every gamma, filled once), f(R) there, f(A) at the gamma
 * being tried (fa: NULL where the caller brings its own f(A)) and the folds' arrays. */
typedef struct heldout_scratch {
  double *tv, *frv, *fa;
  nys_cv_scratch *cv;
} heldout_scratch;

static void heldout_scratch_free(heldout_scratch *s) {
  free(s->tv);
  free(s->frv);
  free(s->fa);
  nys_cv_scratch_destroy(&s->cv);
  *s = (heldout_scratch){0};
}

static coh_status heldout_scratch_init(const coh_nystrom_plan *p, const validation *v, int ch,
                                       int with_fa, heldout_scratch *s) {
  const size_t count = (size_t)p->r * (size_t)v->nv, nch = (size_t)p->channels;
  *s = (heldout_scratch){0};
  s->tv = coh_malloc(count * sizeof(double), "R on validation columns");
  s->frv = coh_malloc(count * sizeof(double), "f(R) on validation columns");
  if (with_fa) s->fa = coh_malloc((size_t)p->r * (size_t)p->c * sizeof(double), "f(A)");
  coh_status st = (s->tv && s->frv && (!with_fa || s->fa))
                      ? nys_cv_scratch_create(p->r, p->c, v->nv, &s->cv)
                      : COH_ERROR_OUT_OF_MEMORY;
  if (st != COH_SUCCESS) {
    heldout_scratch_free(s);
    return st;
  }
  for (size_t e = 0; e < count; e++)
    s->tv[e] = v->tv[e * nch + (size_t)ch];
  return COH_SUCCESS;
}

/* The held-out error of f(A) at gamma (fa: r x c, f(A) at that gamma) and the truncation that
 * attains it (truncation.c). */
static coh_status heldout(const coh_nystrom_plan *p, const double *fa, heldout_scratch *s,
                          const validation *v, int ch, double gamma, double *rcond,
                          double *cv_error) {
  const nys_channel *c = &p->ch[ch];
  const size_t count = (size_t)p->r * (size_t)v->nv;
  const int power = p->opt.kernel == COH_NYSTROM_KERNEL_POWER;
  for (size_t e = 0; e < count; e++)
    s->frv[e] = kernel_of(s->tv[e], 1.0 / c->scale, gamma, power);
  const nys_cv_input in = {p->r, p->c, v->nv, fa, s->frv, s->tv, gamma, c->scale, power};
  return nys_choose_rcond(&in, s->cv, rcond, cv_error);
}

/* The held-out truncation choice on f(A) (before the SVD overwrites it). */
static coh_status choose_truncation(coh_nystrom_plan *p, const double *fa, const validation *v,
                                    int ch) {
  nys_channel *c = &p->ch[ch];
  c->rcond = p->opt.rcond > 0.0 ? p->opt.rcond : NYS_RCOND_FALLBACK;
  c->cv_error = NAN;
  if (p->opt.rcond > 0.0 || v->nv < 1) return COH_SUCCESS;
  heldout_scratch s;
  coh_status st = heldout_scratch_init(p, v, ch, 0, &s);
  if (st == COH_SUCCESS) st = heldout(p, fa, &s, v, ch, c->gamma, &c->rcond, &c->cv_error);
  heldout_scratch_free(&s);
  return st;
}

/* The held-out error at gamma (f(A) built here, in s->fa). */
static coh_status heldout_at(const coh_nystrom_plan *p, const float *a, heldout_scratch *s,
                             const validation *v, int ch, double gamma, double *cv_error) {
  const int power = p->opt.kernel == COH_NYSTROM_KERNEL_POWER;
  const size_t count = (size_t)p->r * (size_t)p->c;
  double rcond;
  for (size_t e = 0; e < count; e++)
    s->fa[e] =
        kernel_of(a[e * (size_t)p->channels + (size_t)ch], 1.0 / p->ch[ch].scale, gamma, power);
  coh_status st = heldout(p, s->fa, s, v, ch, gamma, &rcond, cv_error);
  if (st == COH_SUCCESS && !isfinite(*cv_error)) *cv_error = INFINITY;
  return st;
}

static coh_status build_channel(coh_nystrom_plan *p, const float *a, const float *rows,
                                const validation *v, int ch) {
  nys_channel *c = &p->ch[ch];
  const int r = p->r, cc = p->c, kk = r < cc ? r : cc;
  const int power = p->opt.kernel == COH_NYSTROM_KERNEL_POWER;
  const double inv_scale = 1.0 / c->scale;
  coh_status st = COH_SUCCESS;
  double *fa = coh_malloc((size_t)r * (size_t)cc * sizeof(double), "f(A)");
  double *u = coh_malloc((size_t)r * (size_t)kk * sizeof(double), "U of f(A)");
  double *vt = coh_malloc((size_t)kk * (size_t)cc * sizeof(double), "V^T of f(A)");
  double *sv = coh_malloc((size_t)kk * sizeof(double), "singular values of f(A)");
  double *w = NULL;
  if (!fa || !u || !vt || !sv) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int i = 0; i < r; i++)
    for (int j = 0; j < cc; j++)
      fa[(size_t)i * (size_t)cc + (size_t)j] =
          kernel_of(a[((size_t)i * (size_t)cc + (size_t)j) * (size_t)p->channels + (size_t)ch],
                    inv_scale, c->gamma, power);
  COH_TRY(st, choose_truncation(p, fa, v, ch));
  lapack_int info = LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'S', r, cc, fa, cc, sv, u, kk, vt, cc);
  if (info != 0) {
    st = coh_fail(info < 0 ? COH_ERROR_INTERNAL : COH_ERROR_BAD_INPUT,
                  "nystrom: SVD of f(A) (%dx%d, channel %d) failed (LAPACKE_dgesdd info %d)", r, cc,
                  ch, (int)info);
    goto cleanup;
  }
  if (!(sv[0] > 0.0)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "nystrom: the sampled block A = T[rows, cols] is zero in channel %d; the "
                  "sampled rows and columns do not intersect where light arrives",
                  ch);
    goto cleanup;
  }
  c->k = 0;
  while (c->k < kk && sv[c->k] > c->rcond * sv[0])
    c->k++;
  c->rank95 = coh_nystrom_rank_at_energy(sv, kk, 0.95);
  c->m = coh_malloc((size_t)cc * (size_t)c->k * sizeof(float), "the factor M");
  c->rf = coh_malloc((size_t)c->k * (size_t)p->n * sizeof(float), "the factor Rf");
  w = coh_malloc((size_t)c->k * (size_t)r * sizeof(double), "the factor W");
  if (!c->m || !c->rf || !w) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int l = 0; l < c->k; l++) {
    const double root = 1.0 / sqrt(sv[l]);
    for (int j = 0; j < cc; j++) /* M = V_k S^-1/2: column l of V is row l of V^T */
      c->m[(size_t)j * (size_t)c->k + (size_t)l] = (float)(vt[(size_t)l * (size_t)cc + j] * root);
    for (int i = 0; i < r; i++) /* W = S^-1/2 U_k^T */
      w[(size_t)l * (size_t)r + (size_t)i] = u[(size_t)i * (size_t)kk + (size_t)l] * root;
  }
  st = build_rf(p, rows, ch, w);
cleanup:
  free(fa);
  free(u);
  free(vt);
  free(sv);
  free(w);
  return st;
}

/* gamma per channel: fixed, eq. 5.9's minimiser, or (COH_NYSTROM_GAMMA_HELDOUT) whichever of that
 * minimiser and the grid 10^-3 .. 1 (quarter decades; 10^-3 is eq. 5.9's lower bound) predicts
 * held-out sampled rows best. The held-out error is computed in double; the float pipeline adds
 * rounding that grows as 1/gamma (9e-6 relative at 0.01, 9e-5 at 0.001: test_reconstruct), small
 * against the reconstruction errors where such gammas win. */
#define HELDOUT_GAMMAS 13
static coh_status choose_kernel(coh_nystrom_plan *p, const float *a, const validation *v, int ch) {
  nys_channel *c = &p->ch[ch];
  coh_status st;
  heldout_scratch s = {0};
  c->gamma_objective = 0.0;
  if (p->opt.kernel == COH_NYSTROM_KERNEL_IDENTITY || p->opt.gamma[ch] > 0.0) {
    c->gamma = p->opt.kernel == COH_NYSTROM_KERNEL_IDENTITY ? 1.0 : p->opt.gamma[ch];
    st = coh_nystrom_objective(a, p->r, p->c, p->channels, ch, c->gamma, &p->opt.estimate, &c->e_r,
                               &c->e_s);
    c->g = c->e_r * c->e_s;
    return st;
  }
  coh_nystrom_kernel_fit fit;
  st = coh_nystrom_estimate_kernel(a, p->r, p->c, p->channels, ch, &p->opt.estimate, &fit);
  if (st != COH_SUCCESS) return st;
  c->gamma = c->gamma_objective = fit.gamma;
  c->e_r = fit.rank_factor;
  c->e_s = fit.slope_factor;
  c->g = fit.objective;
  if (p->opt.gamma_rule != COH_NYSTROM_GAMMA_HELDOUT || v->nv < 1 || p->r < 2) return COH_SUCCESS;
  double best = fit.gamma, best_err;
  COH_TRY(st, heldout_scratch_init(p, v, ch, 1, &s));
  COH_TRY(st, heldout_at(p, a, &s, v, ch, fit.gamma, &best_err));
  for (int q = 0; q < HELDOUT_GAMMAS; q++) {
    const double gamma = pow(10.0, -3.0 + 0.25 * q);
    double err;
    COH_TRY(st, heldout_at(p, a, &s, v, ch, gamma, &err));
    if (err < best_err) {
      best_err = err;
      best = gamma;
    }
  }
  if (best != fit.gamma) {
    c->gamma = best;
    COH_TRY(st, coh_nystrom_objective(a, p->r, p->c, p->channels, ch, best, &p->opt.estimate,
                                      &c->e_r, &c->e_s));
    c->g = c->e_r * c->e_s;
  }
cleanup:
  heldout_scratch_free(&s);
  return st;
}

static void fill_info(coh_nystrom_plan *p, const scan_state *s, double a_mismatch, double t0) {
  coh_nystrom_plan_info *in = &p->info;
  memset(in, 0, sizeof *in);
  in->m = p->m;
  in->n = p->n;
  in->r = p->r;
  in->c = p->c;
  in->channels = p->channels;
  in->reciprocal = p->reciprocal;
  in->kernel = p->opt.kernel;
  in->resident_bytes = (size_t)(p->r + p->c) * sizeof(int);
  for (int ch = 0; ch < p->channels; ch++) {
    const nys_channel *c = &p->ch[ch];
    in->gamma[ch] = c->gamma;
    in->objective_gamma[ch] = c->gamma_objective;
    in->rank_factor[ch] = c->e_r;
    in->slope_factor[ch] = c->e_s;
    in->objective[ch] = c->g;
    in->rank_kept[ch] = c->k;
    in->rank95[ch] = c->rank95;
    in->rcond[ch] = c->rcond;
    in->cv_error[ch] = c->cv_error;
    in->scale[ch] = c->scale;
    in->resident_bytes += ((size_t)p->c + (size_t)p->n) * (size_t)c->k * sizeof(float);
  }
  in->negatives_clamped = s->negatives;
  in->most_negative = s->most_negative;
  in->a_mismatch = a_mismatch;
  in->gemm_route = nys_route_name(p->route);
  size_t rows = p->opt.block_rows > 0 ? (size_t)p->opt.block_rows
                                      : p->opt.block_bytes / ((size_t)p->n * sizeof(float));
  if (rows < 1) rows = 1;
  if (rows > (size_t)p->m) rows = (size_t)p->m;
  in->block_rows = (int)rows;
  in->plan_seconds = coh_now_seconds() - t0;
}

coh_status coh_nystrom_plan_create(coh_ctx *ctx, const coh_nystrom_samples *s,
                                   const coh_nystrom_options *options, coh_nystrom_plan **out) {
  const double t0 = coh_now_seconds();
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: plan pointer is NULL");
  *out = NULL;
  if (!ctx) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: ctx is NULL");
  coh_status st = check_samples(s);
  if (st == COH_SUCCESS) st = nys_blas_ready("nystrom plan");
  if (st != COH_SUCCESS) return st;
  float *a = NULL;
  validation valid = {0, NULL};
  coh_nystrom_plan *p = coh_calloc(1, sizeof *p, "a nystrom plan");
  if (!p) return COH_ERROR_OUT_OF_MEMORY;
  COH_TRY(st, resolve_options(options, &p->opt));
  COH_TRY(st, nys_route_resolve(ctx, p->opt.gemm, &p->route));
  p->ctx = ctx;
  p->m = s->m;
  p->n = s->n;
  p->c = s->c;
  p->channels = s->channels;
  p->reciprocal = !s->rows && !s->row_index && s->r == 0;
  p->r = p->reciprocal ? s->c : s->r;
  p->columns = s->columns;
  p->reader = s->column_reader;
  p->reader_user = s->column_reader_user;
  p->col_index = coh_malloc((size_t)p->c * sizeof(int), "column indices");
  p->row_index = coh_malloc((size_t)p->r * sizeof(int), "row indices");
  if (!p->col_index || !p->row_index) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  memcpy(p->col_index, s->col_index, (size_t)p->c * sizeof(int));
  memcpy(p->row_index, p->reciprocal ? s->col_index : s->row_index, (size_t)p->r * sizeof(int));

  scan_state scan = {p->opt.negatives, 0, 0.0, {0.0, 0.0, 0.0}};
  COH_TRY(st, scan_columns(p, &scan));
  if (!p->reciprocal) COH_TRY(st, scan_values(&scan, s->rows, p->r, p->n, p->channels, 0, "rows"));
  a = coh_malloc((size_t)p->r * (size_t)p->c * (size_t)p->channels * sizeof(float),
                 "the sampled block A");
  if (!a) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, gather_a(p, a));
  /* A measured twice (in C and in R) should agree; report how far it does not. */
  double mismatch = 0.0;
  for (int ch = 0; ch < p->channels; ch++) {
    if (!(scan.max[ch] > 0.0)) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "nystrom: every sampled entry of channel %d is <= 0; nothing to reconstruct",
                    ch);
      goto cleanup;
    }
    p->ch[ch].scale = scan.max[ch];
    if (p->reciprocal) continue;
    for (int i = 0; i < p->r; i++)
      for (int j = 0; j < p->c; j++) {
        const size_t nch = (size_t)p->channels;
        double from_c = a[((size_t)i * (size_t)p->c + (size_t)j) * nch + (size_t)ch];
        double from_r =
            s->rows[((size_t)i * (size_t)p->n + (size_t)p->col_index[j]) * nch + (size_t)ch];
        double d = fabs(from_c - from_r) / scan.max[ch];
        if (d > mismatch) mismatch = d;
      }
  }
  COH_TRY(st, gather_validation(p, s->rows, &valid));
  for (int ch = 0; ch < p->channels; ch++) {
    COH_TRY(st, choose_kernel(p, a, &valid, ch));
    COH_TRY(st, build_channel(p, a, s->rows, &valid, ch));
  }
  fill_info(p, &scan, mismatch, t0);
cleanup:
  free(a);
  free(valid.tv);
  if (st != COH_SUCCESS) {
    coh_nystrom_plan_destroy(&p);
    return st;
  }
  *out = p;
  return COH_SUCCESS;
}

void coh_nystrom_plan_destroy(coh_nystrom_plan **pp) {
  if (!pp || !*pp) return;
  coh_nystrom_plan *p = *pp;
  for (int ch = 0; ch < COH_NYSTROM_MAX_CHANNELS; ch++) {
    free(p->ch[ch].m);
    free(p->ch[ch].rf);
  }
  free(p->col_index);
  free(p->row_index);
  free(p);
  *pp = NULL;
}

const coh_nystrom_plan_info *coh_nystrom_plan_get_info(const coh_nystrom_plan *p) {
  return p ? &p->info : NULL;
}
