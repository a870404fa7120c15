/* The adaptive sampling scheme of thesis Fig. 5.2: take a batch of columns and rows, estimate f
 * from A, and stop once the error is small. By default the error is estimated by the plan's
 * held-out rows (cv_error, times a safety factor calibrated on generated matrices); the thesis'
 * rule, e_r / min(r, c) < epsilon, fired at 40 samples on every material tried, about 2x
 * optimistic (1/20-DL 64x64 dipole, epsilon 0.05: 40 samples, true error 9.47%; the held-out
 * stop: 80 samples, 2.40%). For RGB the largest channel counts. Indices are drawn from the
 * candidates in a random order fixed by the seed, or in a sampling pattern's order. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/context.h"
#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"

void coh_nystrom_adaptive_defaults(coh_nystrom_adaptive_options *o) {
  if (!o) return;
  memset(o, 0, sizeof *o);
  o->batch = 10;
  o->epsilon = 0.05;
  o->max_samples = 300;
  o->seed = 1;
  o->stop = COH_NYSTROM_STOP_HELDOUT;
  o->safety = COH_NYSTROM_STOP_SAFETY;
  coh_nystrom_estimate_defaults(&o->estimate);
}

/* The held-out error of the default plan (largest over channels; NaN where nothing could be held
 * out), built on a cpu-ref context: the estimate needs no device. */
static coh_status heldout_error(coh_ctx *ctx, const coh_nystrom_adaptive_result *res,
                                const coh_nystrom_adaptive_options *o, double *cv) {
  coh_nystrom_samples s = coh_nystrom_adaptive_samples(res);
  coh_nystrom_options po;
  coh_nystrom_options_default(&po);
  po.estimate = o->estimate;
  coh_nystrom_plan *plan = NULL;
  coh_status st = coh_nystrom_plan_create(ctx, &s, &po, &plan);
  if (st != COH_SUCCESS) return st;
  const coh_nystrom_plan_info *in = coh_nystrom_plan_get_info(plan);
  *cv = 0.0;
  for (int ch = 0; ch < in->channels; ch++)
    *cv = isnan(in->cv_error[ch]) || isnan(*cv) ? NAN : fmax(*cv, in->cv_error[ch]);
  coh_nystrom_plan_destroy(&plan);
  return COH_SUCCESS;
}

/* The candidates (or 0..limit-1) in a seeded random order (Fisher-Yates). */
static coh_status make_pool(const int *candidates, int count, int limit, uint32_t seed,
                            const char *what, int **pool, int *size) {
  const int n = candidates ? count : limit;
  if (n < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "adaptive sampling: no %s candidates", what);
  int *p = coh_malloc((size_t)n * sizeof(int), "a candidate pool");
  unsigned char *seen = coh_calloc((size_t)limit, 1, "a candidate check");
  coh_status st = COH_SUCCESS;
  if (!p || !seen) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int i = 0; i < n; i++) {
    p[i] = candidates ? candidates[i] : i;
    if (p[i] < 0 || p[i] >= limit || seen[p[i]]++) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "adaptive sampling: %s candidate %d (entry %d) is out of [0, %d) or repeated",
                    what, p[i], i, limit);
      goto cleanup;
    }
  }
  for (int i = n - 1; i > 0; i--) {
    int j = (int)(coh_hash32(seed * 0x9e3779b9U ^ coh_hash32((uint32_t)i)) % (uint32_t)(i + 1));
    int t = p[i];
    p[i] = p[j];
    p[j] = t;
  }
cleanup:
  free(seen);
  if (st != COH_SUCCESS) {
    free(p);
    return st;
  }
  *pool = p;
  *size = n;
  return COH_SUCCESS;
}

/* Puts front[0..k) first in pool (a permutation of the same indices), the rest after in their
 * present order. */
static coh_status pool_front(int *pool, int size, const int *front, int k, int limit) {
  unsigned char *in_front = coh_calloc((size_t)limit, 1, "a pool reorder");
  int *rest = coh_malloc((size_t)size * sizeof(int), "a pool reorder");
  if (!in_front || !rest) {
    free(in_front);
    free(rest);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (int i = 0; i < k; i++)
    in_front[front[i]] = 1;
  int nr = 0;
  for (int i = 0; i < size; i++)
    if (!in_front[pool[i]]) rest[nr++] = pool[i];
  memcpy(pool, front, (size_t)k * sizeof(int));
  memcpy(pool + k, rest, (size_t)nr * sizeof(int));
  free(in_front);
  free(rest);
  return COH_SUCCESS;
}

/* The pools in the pattern's order (first max_samples of each). */
static coh_status pattern_pools(const coh_nystrom_adaptive_options *o, int m, int n, int *cpool,
                                int csize, int *rpool, int rsize) {
  if (o->col_candidates || o->row_candidates || o->pixel_w * o->pixel_h != m ||
      o->light_w * o->light_h != n || o->pixel_w < 1 || o->light_w < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "adaptive sampling: pattern %s needs the grids (pixels %dx%d for m = %d, "
                    "lights %dx%d for n = %d) and no candidate lists",
                    coh_nystrom_pattern_name(o->pattern), o->pixel_w, o->pixel_h, m, o->light_w,
                    o->light_h, n);
  int k = o->max_samples < n ? o->max_samples : n;
  const int kr = rpool ? (k < m ? k : m) : 0;
  int *fc = coh_malloc((size_t)k * sizeof(int), "pattern columns");
  int *fr = coh_malloc((size_t)(kr > 0 ? kr : 1) * sizeof(int), "pattern rows");
  coh_status st = fc && fr ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  if (st == COH_SUCCESS)
    st = coh_nystrom_pick_samples(o->pixel_w, o->pixel_h, o->light_w, o->light_h, o->pattern,
                                  o->seed, k, fc, kr, kr > 0 ? fr : NULL);
  if (st == COH_SUCCESS) st = pool_front(cpool, csize, fc, k, n);
  if (st == COH_SUCCESS && rpool) st = pool_front(rpool, rsize, fr, kr, m);
  free(fc);
  free(fr);
  return st;
}

/* Appends nc new columns (m x nc x ch) to C (m x c x ch). */
static coh_status grow_columns(coh_nystrom_adaptive_result *res, const float *add, int nc) {
  const size_t nch = (size_t)res->channels, old = (size_t)res->c, wide = old + (size_t)nc;
  float *next = coh_malloc((size_t)res->m * wide * nch * sizeof(float), "the sampled columns");
  if (!next) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t i = 0; i < (size_t)res->m; i++) {
    if (old) memcpy(next + i * wide * nch, res->columns + i * old * nch, old * nch * sizeof(float));
    memcpy(next + (i * wide + old) * nch, add + i * (size_t)nc * nch,
           (size_t)nc * nch * sizeof(float));
  }
  free(res->columns);
  res->columns = next;
  return COH_SUCCESS;
}

/* Records the step's factors; *stop says whether the stop rule holds. */
static coh_status record_step(coh_ctx *ctx, coh_nystrom_adaptive_result *res,
                              const coh_nystrom_adaptive_options *o, int *stop) {
  coh_status st = COH_SUCCESS;
  const size_t nch = (size_t)res->channels, rr = (size_t)(res->rows ? res->r : res->c);
  const int *rows = res->rows ? res->row_index : res->col_index;
  float *a = coh_malloc(rr * (size_t)res->c * nch * sizeof(float), "the sampled block A");
  coh_nystrom_adaptive_step *h =
      realloc(res->history, (size_t)(res->steps + 1) * sizeof *res->history);
  if (!a || !h) {
    free(a);
    if (h) res->history = h;
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "adaptive sampling: out of memory");
  }
  res->history = h;
  for (size_t i = 0; i < rr; i++)
    memcpy(a + i * (size_t)res->c * nch, res->columns + (size_t)rows[i] * (size_t)res->c * nch,
           (size_t)res->c * nch * sizeof(float));
  coh_nystrom_adaptive_step *s = &res->history[res->steps];
  memset(s, 0, sizeof *s);
  s->r = (int)rr;
  s->c = res->c;
  const int small = s->r < s->c ? s->r : s->c;
  for (int ch = 0; ch < res->channels; ch++) {
    coh_nystrom_kernel_fit fit;
    st = coh_nystrom_estimate_kernel(a, s->r, s->c, res->channels, ch, &o->estimate, &fit);
    if (st != COH_SUCCESS) break;
    s->gamma[ch] = fit.gamma;
    s->rank_factor[ch] = fit.rank_factor;
    s->rank95[ch] = fit.rank95;
    double q = fit.rank_factor / small;
    if (q > s->ratio) s->ratio = q;
  }
  free(a);
  s->cv_error = s->estimate = NAN;
  if (st == COH_SUCCESS && o->stop == COH_NYSTROM_STOP_HELDOUT) {
    st = heldout_error(ctx, res, o, &s->cv_error);
    s->estimate = o->safety * s->cv_error;
  }
  if (st != COH_SUCCESS) return coh_fail_context(st, "adaptive step %d", res->steps + 1);
  res->steps++;
  *stop = o->stop == COH_NYSTROM_STOP_HELDOUT ? s->estimate < o->epsilon : s->ratio < o->epsilon;
  return COH_SUCCESS;
}

coh_status coh_nystrom_adaptive_run(int m, int n, int channels, coh_nystrom_fetch_fn fetch,
                                    void *user, const coh_nystrom_adaptive_options *options,
                                    coh_nystrom_adaptive_result *res) {
  if (!res || !fetch)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "adaptive sampling: NULL fetch or result");
  memset(res, 0, sizeof *res);
  coh_nystrom_adaptive_options o;
  coh_nystrom_adaptive_defaults(&o);
  if (options) {
    o = *options;
    if (o.batch == 0) o.batch = 10;
    if (o.epsilon == 0.0) o.epsilon = 0.05;
    if (o.max_samples == 0) o.max_samples = 300;
    if (o.safety == 0.0) o.safety = COH_NYSTROM_STOP_SAFETY;
  }
  if (m < 1 || n < 1 || (channels != 1 && channels != 3) || o.batch < 1 || !(o.epsilon > 0.0) ||
      o.max_samples < 1 || (o.reciprocal && m != n) ||
      (o.stop != COH_NYSTROM_STOP_HELDOUT && o.stop != COH_NYSTROM_STOP_RANK_FACTOR) ||
      !(o.safety > 0.0 && isfinite(o.safety)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "adaptive sampling: %dx%d matrix, %d channels, batch %d, epsilon %g, max %d, "
                    "stop rule %d, safety %g%s",
                    m, n, channels, o.batch, o.epsilon, o.max_samples, (int)o.stop, o.safety,
                    o.reciprocal && m != n ? " (reciprocal needs m == n)" : "");
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = NULL;
  int *cpool = NULL, *rpool = NULL, csize = 0, rsize = 0;
  float *cadd = NULL, *radd = NULL;
  res->m = m;
  res->n = n;
  res->channels = channels;
  COH_TRY(st,
          make_pool(o.col_candidates, o.col_candidate_count, n, o.seed, "column", &cpool, &csize));
  if (!o.reciprocal)
    COH_TRY(st, make_pool(o.row_candidates, o.row_candidate_count, m, o.seed ^ 0xabcdefU, "row",
                          &rpool, &rsize));
  if (o.pattern != COH_NYSTROM_PATTERN_RANDOM)
    COH_TRY(st, pattern_pools(&o, m, n, cpool, csize, o.reciprocal ? NULL : rpool, rsize));
  if (o.stop == COH_NYSTROM_STOP_HELDOUT) COH_TRY(st, coh_ctx_create(&ctx, "cpu-ref"));
  const int cap = o.max_samples < csize ? o.max_samples : csize;
  res->col_index = coh_malloc((size_t)cap * sizeof(int), "column indices");
  if (!o.reciprocal) res->row_index = coh_malloc((size_t)cap * sizeof(int), "row indices");
  cadd = coh_malloc((size_t)m * (size_t)o.batch * (size_t)channels * sizeof(float), "a batch");
  if (!o.reciprocal)
    radd = coh_malloc((size_t)o.batch * (size_t)n * (size_t)channels * sizeof(float), "a batch");
  if (!res->col_index || !cadd || (!o.reciprocal && (!res->row_index || !radd))) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (;;) {
    int nc = o.batch;
    if (nc > cap - res->c) nc = cap - res->c;
    if (!o.reciprocal && nc > rsize - res->r) nc = rsize - res->r;
    if (nc < 1) {
      res->exhausted = res->c >= csize || (!o.reciprocal && res->r >= rsize);
      break;
    }
    const int *cols = cpool + res->c, *rows = o.reciprocal ? NULL : rpool + res->r;
    st = fetch(user, cols, nc, cadd, rows, o.reciprocal ? 0 : nc, radd);
    if (st != COH_SUCCESS) {
      coh_fail_context(st, "the sampler failed on batch %d", res->steps + 1);
      goto cleanup;
    }
    COH_TRY(st, grow_columns(res, cadd, nc));
    memcpy(res->col_index + res->c, cols, (size_t)nc * sizeof(int));
    res->c += nc;
    if (!o.reciprocal) {
      const size_t row_floats = (size_t)n * (size_t)channels;
      float *grown = realloc(res->rows, (size_t)(res->r + nc) * row_floats * sizeof(float));
      if (!grown) {
        st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "adaptive sampling: out of memory for rows");
        goto cleanup;
      }
      res->rows = grown;
      memcpy(res->rows + (size_t)res->r * row_floats, radd,
             (size_t)nc * row_floats * sizeof(float));
      memcpy(res->row_index + res->r, rows, (size_t)nc * sizeof(int));
      res->r += nc;
    }
    int stop = 0;
    COH_TRY(st, record_step(ctx, res, &o, &stop));
    if (stop) {
      res->converged = 1;
      break;
    }
  }
cleanup:
  coh_ctx_destroy(&ctx);
  free(cpool);
  free(rpool);
  free(cadd);
  free(radd);
  if (st != COH_SUCCESS) coh_nystrom_adaptive_free(res);
  return st;
}

coh_nystrom_samples coh_nystrom_adaptive_samples(const coh_nystrom_adaptive_result *res) {
  coh_nystrom_samples s;
  memset(&s, 0, sizeof s);
  if (!res) return s;
  s.m = res->m;
  s.n = res->n;
  s.channels = res->channels;
  s.c = res->c;
  s.col_index = res->col_index;
  s.columns = res->columns;
  s.r = res->rows ? res->r : 0;
  s.row_index = res->rows ? res->row_index : NULL;
  s.rows = res->rows;
  return s;
}

void coh_nystrom_adaptive_free(coh_nystrom_adaptive_result *res) {
  if (!res) return;
  free(res->history);
  free(res->col_index);
  free(res->columns);
  free(res->row_index);
  free(res->rows);
  memset(res, 0, sizeof *res);
}
