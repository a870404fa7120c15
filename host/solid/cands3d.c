/* 3D candidates of one exemplar at one level (§7.3): crossbar-consistent triples, then the
 * coherence filter.
 *
 * With the cyclic axis mapping (coh/solid.h) the crossbar of the triple (p in A = E_e, s in
 * B = E_(e+1), t in C = E_(e+2)) is three pairs of 5-pixel strips along the shared lines:
 *   vertical strip of A at p   ~ horizontal strip of B at s
 *   horizontal strip of A at p ~ vertical strip of C at t
 *   vertical strip of B at s   ~ horizontal strip of C at t
 * (for e = x: the z line, the y line and the x line). The crossbar error CB is the sum of the
 * three squared 8-bit differences. The S best s and the S best t come from exact nearest
 * neighbour searches on the first two pairs; the S^2 triples are ranked by CB, then by (s, t). */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "solid/solid_internal.h"

/* Strip of 5 pixels through p: vertical (along v) or horizontal (along u), all channels. */
static void strip(const solid_level *lv, int ch, uint32_t p, int vertical, int32_t *out) {
  int i = 0;
  for (int t = -SOLID_HALF; t <= SOLID_HALF; t++) {
    uint32_t q = vertical ? solid_offset(lv, p, 0, t) : solid_offset(lv, p, t, 0);
    for (int c = 0; c < ch; c++)
      out[i++] = lv->pix[(size_t)q * (size_t)ch + (size_t)c];
  }
}

static uint32_t ssd(const int32_t *a, const int32_t *b, int n) {
  uint32_t s = 0;
  for (int i = 0; i < n; i++) {
    int32_t e = a[i] - b[i];
    s += (uint32_t)(e * e);
  }
  return s;
}

uint32_t solid_crossbar(const coh_solid_cands *c, int d, int e, uint32_t p, uint32_t s,
                        uint32_t t) {
  const solid_level *A = solid_lv(c, d, e), *B = solid_lv(c, d, (e + 1) % 3),
                    *C = solid_lv(c, d, (e + 2) % 3);
  const int ch = c->channels, n = SOLID_N * ch;
  int32_t a[SOLID_N * SOLID_MAX_CH], b[SOLID_N * SOLID_MAX_CH];
  uint32_t cb = 0;
  strip(A, ch, p, 1, a);
  strip(B, ch, s, 0, b);
  cb += ssd(a, b, n);
  strip(A, ch, p, 0, a);
  strip(C, ch, t, 1, b);
  cb += ssd(a, b, n);
  strip(B, ch, s, 1, a);
  strip(C, ch, t, 0, b);
  cb += ssd(a, b, n);
  return cb;
}

/* All strips of a level as floats for FLANN and as ints for exact errors. */
static coh_status all_strips(const solid_level *lv, int ch, int vertical, float **f, int32_t **i) {
  const size_t n = (size_t)lv->w * (size_t)lv->h, dims = (size_t)SOLID_N * (size_t)ch;
  *f = coh_malloc(n * dims * sizeof(float), "strips");
  *i = coh_malloc(n * dims * sizeof(int32_t), "strips");
  if (!*f || !*i) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < n; p++) {
    strip(lv, ch, (uint32_t)p, vertical, *i + p * dims);
    for (size_t k = 0; k < dims; k++)
      (*f)[p * dims + k] = (float)(*i)[p * dims + k];
  }
  return COH_SUCCESS;
}

/* Key (cb, s, t): cb < 2^22 (3 pairs x 5 x 4 channels x 255^2), s and t < 2^18 (512^2). */
static uint64_t key_of(uint32_t cb, uint32_t s, uint32_t t) {
  return ((uint64_t)cb << 36) | ((uint64_t)s << 18) | (uint64_t)t;
}

static int cmp_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return x < y ? -1 : x > y;
}

static void sift_down(uint64_t *heap, size_t size, size_t i) {
  for (;;) {
    size_t l = 2 * i + 1, r = l + 1, big = i;
    if (l < size && heap[l] > heap[big]) big = l;
    if (r < size && heap[r] > heap[big]) big = r;
    if (big == i) return;
    uint64_t t = heap[i];
    heap[i] = heap[big];
    heap[big] = t;
    i = big;
  }
}

/* Moves the m smallest of n distinct keys, sorted, to the front: a bounded max-heap. */
static void select_smallest(uint64_t *k, size_t n, size_t m) {
  if (m > n) m = n;
  for (size_t i = m / 2; i-- > 0;)
    sift_down(k, m, i);
  for (size_t i = m; i < n; i++)
    if (k[i] < k[0]) {
      k[0] = k[i];
      sift_down(k, m, 0);
    }
  qsort(k, m, sizeof *k, cmp_u64);
}

static int cmp_u32(const void *a, const void *b) {
  uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
  return x < y ? -1 : x > y;
}

/* Whether `want` is among the n values at list (sorted when `sorted`). */
static int has(const uint32_t *list, int n, uint32_t want, int sorted) {
  if (sorted) return n > 0 && bsearch(&want, list, (size_t)n, sizeof want, cmp_u32) != NULL;
  for (int j = 0; j < n; j++)
    if (list[j] == want) return 1;
  return 0;
}

size_t solid_coherence_step(const coh_solid_cands *c, int d, int e, const solid_triple_set *in,
                            solid_triple_set *out, uint8_t *fell) {
  const solid_level *A = solid_lv(c, d, e), *B = solid_lv(c, d, (e + 1) % 3),
                    *C = solid_lv(c, d, (e + 2) % 3);
  const size_t n = (size_t)A->w * (size_t)A->h;
  size_t removed = 0, total = 0;
  /* Sorted copies of every list's s and t for binary search (linear scans if memory is short). */
  for (size_t p = 0; p < n; p++)
    total += (size_t)in[p].count;
  uint32_t *ss = malloc((total ? total : 1) * sizeof *ss),
           *ts = malloc((total ? total : 1) * sizeof *ts);
  size_t *start = malloc((n + 1) * sizeof *start);
  const int sorted = ss && ts && start;
  if (sorted) {
    size_t at = 0;
    for (size_t p = 0; p < n; p++) {
      start[p] = at;
      memcpy(ss + at, in[p].s, (size_t)in[p].count * sizeof *ss);
      memcpy(ts + at, in[p].t, (size_t)in[p].count * sizeof *ts);
      qsort(ss + at, (size_t)in[p].count, sizeof *ss, cmp_u32);
      qsort(ts + at, (size_t)in[p].count, sizeof *ts, cmp_u32);
      at += (size_t)in[p].count;
    }
    start[n] = at;
  }
  for (size_t p = 0; p < n; p++) {
    const solid_triple_set *cur = &in[p];
    solid_triple_set *dst = &out[p];
    dst->count = 0;
    for (int k = 0; k < cur->count; k++) {
      const uint32_t s = cur->s[k], t = cur->t[k];
      int s_ok = 0, t_ok = 0;
      for (int sg = -1; sg <= 1 && !s_ok; sg += 2) {
        /* Along A's v the shared axis is B's u: the neighbour's s must move by one step in u. */
        const uint32_t q = solid_offset(A, (uint32_t)p, 0, sg);
        s_ok =
            has(sorted ? ss + start[q] : in[q].s, in[q].count, solid_offset(B, s, sg, 0), sorted);
      }
      for (int sg = -1; sg <= 1 && s_ok && !t_ok; sg += 2) {
        /* Along A's u the shared axis is C's v. */
        const uint32_t q = solid_offset(A, (uint32_t)p, sg, 0);
        t_ok =
            has(sorted ? ts + start[q] : in[q].t, in[q].count, solid_offset(C, t, 0, sg), sorted);
      }
      if (s_ok && t_ok) {
        dst->s[dst->count] = s;
        dst->t[dst->count] = t;
        dst->cb[dst->count] = cur->cb[k];
        dst->count++;
      }
    }
    if (dst->count == 0 && cur->count > 0) { /* none coherent: keep the best-crossbar triple */
      dst->s[0] = cur->s[0];
      dst->t[0] = cur->t[0];
      dst->cb[0] = cur->cb[0];
      dst->count = 1;
      if (fell) fell[p] = 1;
    }
    removed += (size_t)(cur->count - dst->count);
  }
  free(ss);
  free(ts);
  free(start);
  return removed;
}

static coh_status alloc_sets(solid_triple_set **sets, size_t n, int cap, uint32_t **store) {
  *sets = coh_calloc(n, sizeof **sets, "candidate sets");
  *store = coh_malloc(n * (size_t)cap * 3 * sizeof(uint32_t), "candidate sets");
  if (!*sets || !*store) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < n; p++) {
    uint32_t *base = *store + p * (size_t)cap * 3;
    (*sets)[p].s = base;
    (*sets)[p].t = base + cap;
    (*sets)[p].cb = base + 2 * (size_t)cap;
  }
  return COH_SUCCESS;
}

coh_status solid_build_cands3d(coh_solid_cands *c, int d, int e, double *seconds_ann,
                               double *seconds_filter) {
  coh_status st = COH_SUCCESS;
  solid_level *A = &c->level[d][c->shared ? 0 : e];
  const solid_level *B = solid_lv(c, d, (e + 1) % 3), *C = solid_lv(c, d, (e + 2) % 3);
  const int ch = c->channels, dims = SOLID_N * ch;
  const size_t nA = (size_t)A->w * (size_t)A->h, nB = (size_t)B->w * (size_t)B->h,
               nC = (size_t)C->w * (size_t)C->h;
  const int S1 = (int)((size_t)c->strip_s < nB ? (size_t)c->strip_s : nB);
  const int S2 = (int)((size_t)c->strip_s < nC ? (size_t)c->strip_s : nC);
  const int keep = c->keep < S1 * S2 ? c->keep : S1 * S2;
  float *fAv = NULL, *fAh = NULL, *fBh = NULL, *fBv = NULL, *fCv = NULL, *fCh = NULL;
  int32_t *iAv = NULL, *iAh = NULL, *iBh = NULL, *iBv = NULL, *iCv = NULL, *iCh = NULL;
  uint32_t *nn_s = NULL, *nn_t = NULL, *store[2] = {NULL, NULL};
  uint64_t *keys = NULL;
  uint32_t *d1 = NULL, *d2 = NULL;
  solid_triple_set *sets[2] = {NULL, NULL};
  uint8_t *fell = NULL;
  double t0 = coh_now_seconds();

  COH_TRY(st, all_strips(A, ch, 1, &fAv, &iAv));
  COH_TRY(st, all_strips(A, ch, 0, &fAh, &iAh));
  COH_TRY(st, all_strips(B, ch, 0, &fBh, &iBh));
  COH_TRY(st, all_strips(B, ch, 1, &fBv, &iBv));
  COH_TRY(st, all_strips(C, ch, 1, &fCv, &iCv));
  COH_TRY(st, all_strips(C, ch, 0, &fCh, &iCh));
  nn_s = coh_malloc(nA * (size_t)S1 * sizeof(uint32_t), "best strips");
  nn_t = coh_malloc(nA * (size_t)S2 * sizeof(uint32_t), "best strips");
  if (!nn_s || !nn_t) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, solid_knn(fBh, (int)nB, fAv, (int)nA, dims, S1, nn_s));
  COH_TRY(st, solid_knn(fCv, (int)nC, fAh, (int)nA, dims, S2, nn_t));
  double t1 = coh_now_seconds();
  *seconds_ann += t1 - t0;

  keys = coh_malloc((size_t)S1 * (size_t)S2 * sizeof(uint64_t), "crossbar errors");
  d1 = coh_malloc((size_t)S1 * sizeof(uint32_t), "strip errors");
  d2 = coh_malloc((size_t)S2 * sizeof(uint32_t), "strip errors");
  fell = coh_calloc(nA, 1, "filter fallbacks");
  if (!keys || !d1 || !d2 || !fell) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, alloc_sets(&sets[0], nA, keep, &store[0]));
  COH_TRY(st, alloc_sets(&sets[1], nA, keep, &store[1]));
  for (size_t p = 0; p < nA; p++) {
    const uint32_t *ss = nn_s + p * (size_t)S1, *tt = nn_t + p * (size_t)S2;
    for (int i = 0; i < S1; i++)
      d1[i] = ssd(iAv + p * (size_t)dims, iBh + (size_t)ss[i] * (size_t)dims, dims);
    for (int j = 0; j < S2; j++)
      d2[j] = ssd(iAh + p * (size_t)dims, iCv + (size_t)tt[j] * (size_t)dims, dims);
    size_t m = 0;
    for (int i = 0; i < S1; i++) {
      const int32_t *bv = iBv + (size_t)ss[i] * (size_t)dims;
      for (int j = 0; j < S2; j++) {
        uint32_t cb = d1[i] + d2[j] + ssd(bv, iCh + (size_t)tt[j] * (size_t)dims, dims);
        keys[m++] = key_of(cb, ss[i], tt[j]);
      }
    }
    select_smallest(keys, m, (size_t)keep);
    solid_triple_set *set = &sets[0][p];
    set->count = keep;
    for (int k = 0; k < keep; k++) {
      set->cb[k] = (uint32_t)(keys[k] >> 36);
      set->s[k] = (uint32_t)((keys[k] >> 18) & 0x3ffffu);
      set->t[k] = (uint32_t)(keys[k] & 0x3ffffu);
    }
  }

  /* Coherence filter (§7.3.2), Jacobi iterations until no pixel holds more than k3 or nothing
   * changes; then the k3 lowest crossbar errors of what remains. (Iterating on to a fixed point
   * of the short lists was tried: every candidate then stays continuous, but the lists shrink to
   * about 4 and the slice error of syntheses grew, 12.4 -> 15.2 on gravel_64.) */
  int cur = 0, iterations = 0;
  for (; iterations < (c->no_filter ? 0 : 32); iterations++) {
    int most = 0;
    for (size_t p = 0; p < nA; p++)
      if (sets[cur][p].count > most) most = sets[cur][p].count;
    if (most <= c->k3) break;
    size_t removed = solid_coherence_step(c, d, e, sets[cur], sets[1 - cur], fell);
    cur = 1 - cur;
    if (removed == 0) {
      iterations++;
      break;
    }
  }
  A->cand3 = coh_malloc(nA * (size_t)c->k3 * 2 * sizeof(uint32_t), "3D candidates");
  A->cb3 = coh_malloc(nA * (size_t)c->k3 * sizeof(uint32_t), "crossbar errors");
  A->n3 = coh_malloc(nA, "3D candidate counts");
  if (!A->cand3 || !A->cb3 || !A->n3) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  double kept = 0.0, fallbacks = 0.0;
  for (size_t p = 0; p < nA; p++) {
    fallbacks += fell[p];
    const solid_triple_set *set = &sets[cur][p];
    int count = set->count < c->k3 ? set->count : c->k3;
    A->n3[p] = (uint8_t)count;
    kept += count;
    for (int k = 0; k < c->k3; k++) {
      int src = k < count ? k : count - 1;
      A->cand3[(p * (size_t)c->k3 + (size_t)k) * 2] = set->s[src];
      A->cand3[(p * (size_t)c->k3 + (size_t)k) * 2 + 1] = set->t[src];
      A->cb3[p * (size_t)c->k3 + (size_t)k] = set->cb[src];
    }
  }
  c->mean_kept[d] += kept / (double)nA / (double)c->sets;
  c->fallback_fraction[d] += fallbacks / (double)nA / (double)c->sets;
  c->filter_iterations[d] =
      iterations > c->filter_iterations[d] ? iterations : c->filter_iterations[d];
  *seconds_filter += coh_now_seconds() - t1;
cleanup:
  free(fAv);
  free(fAh);
  free(fBh);
  free(fBv);
  free(fCv);
  free(fCh);
  free(iAv);
  free(iAh);
  free(iBh);
  free(iBv);
  free(iCv);
  free(iCh);
  free(nn_s);
  free(nn_t);
  free(keys);
  free(d1);
  free(d2);
  free(fell);
  free(sets[0]);
  free(sets[1]);
  free(store[0]);
  free(store[1]);
  return st;
}
