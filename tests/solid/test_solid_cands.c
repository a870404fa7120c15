/* Exemplar levels, PCA, nearest neighbours, 3D and 2D candidates and the candidate file: closed
 * forms (the binomial filter's attenuation of a cosine), brute-force references (nearest strips,
 * crossbar errors recomputed from the stated axis mapping), invariants of the coherence filter,
 * determinism, and every bad-input case of the file and the exemplars. No device needed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "coh/image.h"
#include "coh/solid.h"
#include "solid/solid_internal.h"

static coh_solid_cands *precompute_image(const coh_image *img, const coh_image *ey,
                                         const coh_image *ez, int force_stack, int feature) {
  coh_solid_precompute_params p;
  coh_solid_precompute_defaults(&p);
  p.force_stack = force_stack & 1;
  p.no_filter = force_stack >> 1; /* 2: the unfiltered comparison set */
  coh_solid_exemplars ex = {{img, ey, ez}, feature};
  coh_solid_cands *c = NULL;
  CHECK_OK(coh_solid_precompute(&ex, &p, &c));
  return c;
}

/* ---- levels ---------------------------------------------------------------------------- */

static void test_levels(void) {
  /* Pyramid levels are the stack sampled every 2^d pixels, exactly. */
  coh_image img;
  CHECK_OK(coh_solid_example_exemplar(64, 48, 3, 5, &img));
  solid_image8 e8;
  CHECK_OK(solid_image8_from(&img, 3, 0, "cells", &e8));
  solid_level pyr[4], stk[4];
  memset(pyr, 0, sizeof pyr);
  memset(stk, 0, sizeof stk);
  CHECK_OK(solid_build_levels(&e8, 4, 0, pyr));
  CHECK_OK(solid_build_levels(&e8, 4, 1, stk));
  size_t diff = 0;
  for (int d = 0; d < 4; d++) {
    const solid_level *p = &pyr[d], *s = &stk[d];
    CHECK(p->w == 64 >> d && p->h == 48 >> d && p->step == 1 && p->mult == 2);
    CHECK(s->w == 64 && s->h == 48 && s->step == 1 << d && s->mult == 1);
    for (int y = 0; y < p->h; y++)
      for (int x = 0; x < p->w; x++)
        for (int c = 0; c < 3; c++)
          diff += p->pix[((size_t)x + (size_t)p->w * (size_t)y) * 3 + (size_t)c] !=
                  s->pix[((size_t)(x << d) + 64 * (size_t)(y << d)) * 3 + (size_t)c];
    free(p->pix);
    free(s->pix);
  }
  CHECK(diff == 0, "%zu pyramid pixels differ from the sampled stack", diff);
  solid_image8_free(&e8);
  coh_image_free(&img);

  /* A cosine of period 64/k along x: level d has amplitude prod_j cos^4(pi k 2^j / 64)
   * (the binomial filter's response), mean unchanged. */
  const int W = 64, k = 3;
  CHECK_OK(coh_image_alloc(&img, W, 32, 1));
  for (int y = 0; y < 32; y++)
    for (int x = 0; x < W; x++)
      img.pixels[y * W + x] = (float)((128.0 + 100.0 * cos(2 * M_PI * k * x / W)) / 255.0);
  solid_image8 i8;
  CHECK_OK(solid_image8_from(&img, 1, 0, "cosine", &i8));
  solid_level lv[4];
  memset(lv, 0, sizeof lv);
  CHECK_OK(solid_build_levels(&i8, 4, 1, lv));
  double expect = 100.0;
  for (int d = 0; d < 4; d++) {
    if (d > 0) expect *= pow(cos(M_PI * k * (1 << (d - 1)) / W), 4);
    double worst = 0.0;
    for (int x = 0; x < W; x++) {
      double want = 128.0 + expect * cos(2 * M_PI * k * x / W);
      double e = fabs(lv[d].pix[7 * W + x] - want);
      if (e > worst) worst = e;
    }
    /* rounding: 0.5 at level 0, then up to 0.5 inherited plus 0.5 of the level's own */
    CHECK(worst <= (d == 0 ? 0.501 : 1.001), "level %d: %.2f from the closed form", d, worst);
    free(lv[d].pix);
  }
  solid_image8_free(&i8);
  coh_image_free(&img);
}

/* ---- PCA and nearest neighbours ---------------------------------------------------------- */

static void test_eigen(void) {
  /* A = R diag(9, 4, 1, 0.25) R^T with R a product of rotations: values recovered, vectors
   * orthonormal and eigen. */
  const int n = 4;
  double R[16] = {0}, A[16] = {0}, vals[4], vecs[16], keep[16];
  const double lam[4] = {9, 4, 1, 0.25};
  for (int i = 0; i < 4; i++)
    R[i * 4 + i] = 1.0;
  const int pairs[3][2] = {{0, 1}, {1, 3}, {2, 0}};
  for (int r = 0; r < 3; r++) {
    double c = cos(0.3 + r), s = sin(0.3 + r), T[16];
    memcpy(T, R, sizeof T);
    int p = pairs[r][0], q = pairs[r][1];
    for (int k = 0; k < 4; k++) {
      R[k * 4 + p] = c * T[k * 4 + p] - s * T[k * 4 + q];
      R[k * 4 + q] = s * T[k * 4 + p] + c * T[k * 4 + q];
    }
  }
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++)
      for (int k = 0; k < 4; k++)
        A[i * 4 + j] += R[i * 4 + k] * lam[k] * R[j * 4 + k];
  memcpy(keep, A, sizeof A);
  solid_symmetric_eigen(n, A, vals, vecs);
  for (int i = 0; i < 4; i++) {
    CHECK(fabs(vals[i] - lam[i]) < 1e-9, "eigenvalue %d: %g, wanted %g", i, vals[i], lam[i]);
    double av[4] = {0}, dot = 0;
    for (int r = 0; r < 4; r++)
      for (int c = 0; c < 4; c++)
        av[r] += keep[r * 4 + c] * vecs[i * 4 + c];
    double res = 0;
    for (int r = 0; r < 4; r++) {
      res = fmax(res, fabs(av[r] - vals[i] * vecs[i * 4 + r]));
      dot += vecs[i * 4 + r] * vecs[i * 4 + r];
    }
    CHECK(res < 1e-9 && fabs(dot - 1) < 1e-12, "eigenvector %d: residual %g, norm^2 %g", i, res,
          dot);
  }
}

static void test_knn(void) {
  /* FLANN's exact single kd-tree against brute force, ties included (integer data). */
  enum { ROWS = 300, DIMS = 5, K = 17, Q = 40 };
  float data[ROWS * DIMS], qs[Q * DIMS];
  uint32_t out[Q * K];
  for (int i = 0; i < ROWS * DIMS; i++)
    data[i] = (float)(solid_hash32((uint32_t)i) % 7);
  for (int i = 0; i < Q * DIMS; i++)
    qs[i] = (float)(solid_hash32((uint32_t)i + 99999u) % 7);
  CHECK_OK(solid_knn(data, ROWS, qs, Q, DIMS, K, out));
  int bad = 0;
  for (int q = 0; q < Q; q++) {
    double dk = 0; /* the K-th smallest brute-force distance */
    double d[ROWS];
    for (int r = 0; r < ROWS; r++) {
      d[r] = 0;
      for (int c = 0; c < DIMS; c++)
        d[r] += (double)(qs[q * DIMS + c] - data[r * DIMS + c]) *
                (qs[q * DIMS + c] - data[r * DIMS + c]);
    }
    double sorted[ROWS];
    memcpy(sorted, d, sizeof d);
    for (int i = 0; i < ROWS; i++)
      for (int j = i + 1; j < ROWS; j++)
        if (sorted[j] < sorted[i]) {
          double t = sorted[i];
          sorted[i] = sorted[j];
          sorted[j] = t;
        }
    dk = sorted[K - 1];
    for (int j = 0; j < K; j++) {
      uint32_t r = out[q * K + j];
      if (r >= ROWS || d[r] > dk) bad++;
      if (j > 0 && (d[out[q * K + j - 1]] > d[r] ||
                    (d[out[q * K + j - 1]] == d[r] && out[q * K + j - 1] > r)))
        bad++; /* ordered by (distance, index) */
    }
  }
  CHECK(bad == 0, "%d nearest-neighbour answers differ from brute force or are out of order", bad);
}

/* ---- 3D candidates ------------------------------------------------------------------------ */

/* The crossbar error written out independently from the axis mapping of coh/solid.h: for E_x at
 * a, E_y at b, E_z at c, the z line (E_x column ~ E_y row), the y line (E_x row ~ E_z column) and
 * the x line (E_y column ~ E_z row). */
static uint32_t crossbar_ref(const coh_solid_cands *c, int d, int e, uint32_t p, uint32_t s,
                             uint32_t t) {
  uint32_t co[3];
  co[e] = p;
  co[(e + 1) % 3] = s;
  co[(e + 2) % 3] = t;
  const int ch = c->channels;
  const int line[3][2][2] = {/* {exemplar, vertical?} pairs */
                             {{0, 1}, {1, 0}},
                             {{0, 0}, {2, 1}},
                             {{1, 1}, {2, 0}}};
  uint32_t cb = 0;
  for (int l = 0; l < 3; l++)
    for (int k = -2; k <= 2; k++) {
      int val[2][SOLID_MAX_CH];
      for (int side = 0; side < 2; side++) {
        const int ex = line[l][side][0], vert = line[l][side][1];
        const solid_level *lv = solid_lv(c, d, ex);
        int u = (int)(co[ex] % (uint32_t)lv->w), v = (int)(co[ex] / (uint32_t)lv->w);
        if (vert)
          v = solid_mod(v + k * lv->step, lv->h);
        else
          u = solid_mod(u + k * lv->step, lv->w);
        for (int q = 0; q < ch; q++)
          val[side][q] = lv->pix[((size_t)u + (size_t)lv->w * (size_t)v) * (size_t)ch + (size_t)q];
      }
      for (int q = 0; q < ch; q++)
        cb += (uint32_t)((val[0][q] - val[1][q]) * (val[0][q] - val[1][q]));
    }
  return cb;
}

static int continuous(const coh_solid_cands *c, int d, int e, uint32_t p, uint32_t s, uint32_t t) {
  const solid_level *A = solid_lv(c, d, e), *B = solid_lv(c, d, (e + 1) % 3),
                    *C = solid_lv(c, d, (e + 2) % 3);
  int s_ok = 0, t_ok = 0;
  for (int sg = -1; sg <= 1; sg += 2) {
    uint32_t q = solid_offset(A, p, 0, sg), want = solid_offset(B, s, sg, 0);
    for (int j = 0; j < A->n3[q]; j++)
      s_ok |= A->cand3[((size_t)q * (size_t)c->k3 + (size_t)j) * 2] == want;
    q = solid_offset(A, p, sg, 0);
    want = solid_offset(C, t, 0, sg);
    for (int j = 0; j < A->n3[q]; j++)
      t_ok |= A->cand3[((size_t)q * (size_t)c->k3 + (size_t)j) * 2 + 1] == want;
  }
  return s_ok && t_ok;
}

static void test_cands3d(const coh_solid_cands *c, const coh_solid_cands *unfiltered,
                         const char *what) {
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++) {
      const solid_level *lv = &c->level[d][e];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      size_t bad_cb = 0, unsorted = 0, bad_count = 0, coherent = 0, kept = 0;
      double best = 0, rnd = 0;
      for (size_t p = 0; p < n; p++) {
        int cnt = lv->n3[p];
        if (cnt < 1 || cnt > c->k3) bad_count++;
        for (int k = 0; k < cnt; k++) {
          const uint32_t *st = lv->cand3 + (p * (size_t)c->k3 + (size_t)k) * 2;
          uint32_t cb = crossbar_ref(c, d, e, (uint32_t)p, st[0], st[1]);
          bad_cb += cb != lv->cb3[p * (size_t)c->k3 + (size_t)k];
          if (k > 0 &&
              lv->cb3[p * (size_t)c->k3 + (size_t)k] < lv->cb3[p * (size_t)c->k3 + (size_t)k - 1])
            unsorted++;
          const int cont = continuous(c, d, e, (uint32_t)p, st[0], st[1]);
          coherent += (size_t)cont;
          kept++;
        }
        best += lv->cb3[p * (size_t)c->k3];
        rnd += crossbar_ref(c, d, e, (uint32_t)p, solid_hash32((uint32_t)p) % (uint32_t)n,
                            solid_hash32((uint32_t)p + 7u) % (uint32_t)n);
      }
      CHECK(bad_count == 0, "%s level %d: %zu pixels keep 0 or more than k3", what, d, bad_count);
      CHECK(bad_cb == 0,
            "%s level %d set %d: %zu stored crossbar errors differ from the "
            "independent computation",
            what, d, e, bad_cb);
      CHECK(unsorted == 0, "%s level %d: %zu candidate lists not sorted by crossbar error", what, d,
            unsorted);
      CHECK(best * 2 < rnd, "%s level %d: best crossbar %.0f is not well below random %.0f", what,
            d, best / (double)n, rnd / (double)n);
      if (unfiltered) { /* the filter raises continuity over the plain crossbar ranking */
        size_t ucoh = 0, ukept = 0;
        const solid_level *ul = &unfiltered->level[d][e];
        for (size_t p = 0; p < n; p++)
          for (int k = 0; k < ul->n3[p]; k++) {
            const uint32_t *st = ul->cand3 + (p * (size_t)c->k3 + (size_t)k) * 2;
            ucoh += (size_t)continuous(unfiltered, d, e, (uint32_t)p, st[0], st[1]);
            ukept++;
          }
        const double fc = (double)coherent / (double)kept, fu = (double)ucoh / (double)ukept;
        printf("%s level %d set %d: continuous candidates %.3f filtered, %.3f unfiltered\n", what,
               d, e, fc, fu);
        CHECK(fc >= fu && (d > 0 || fc > 1.15 * fu),
              "%s level %d: the filter does not raise continuity (%.3f vs %.3f)", what, d, fc, fu);
      }
      /* 2D candidates: the pixel itself first, all indices valid. */
      size_t bad2 = 0;
      for (size_t p = 0; p < n; p++) {
        bad2 += lv->cand2[p * (size_t)c->k2] != p;
        for (int k = 0; k < c->k2; k++)
          bad2 += lv->cand2[p * (size_t)c->k2 + (size_t)k] >= n;
      }
      CHECK(bad2 == 0, "%s level %d: %zu bad 2D candidates", what, d, bad2);
    }
}

/* Against a brute-force search at a few pixels: every kept triple is among the `keep` best of the
 * S x S pairs of the S best strips (nearest strips found by brute force here). */
static void test_crossbar_selection(const coh_solid_cands *c) {
  const int d = 1, e = 0;
  const solid_level *A = solid_lv(c, d, 0);
  const uint32_t n = (uint32_t)(A->w * A->h);
  int bad = 0;
  for (int trial = 0; trial < 4; trial++) {
    const uint32_t p = solid_hash32((uint32_t)trial + 5u) % n;
    /* brute-force S best s (vertical of A ~ horizontal of B) and t (horizontal of A ~ vertical C)
     */
    uint64_t *ks = malloc(n * sizeof *ks), *kt = malloc(n * sizeof *kt);
    for (uint32_t q = 0; q < n; q++) {
      uint32_t ds = 0, dt = 0;
      for (int k = -2; k <= 2; k++)
        for (int ch = 0; ch < c->channels; ch++) {
          int a1 = A->pix[(size_t)solid_offset(A, p, 0, k) * (size_t)c->channels + (size_t)ch];
          int b1 = A->pix[(size_t)solid_offset(A, q, k, 0) * (size_t)c->channels + (size_t)ch];
          int a2 = A->pix[(size_t)solid_offset(A, p, k, 0) * (size_t)c->channels + (size_t)ch];
          int b2 = A->pix[(size_t)solid_offset(A, q, 0, k) * (size_t)c->channels + (size_t)ch];
          ds += (uint32_t)((a1 - b1) * (a1 - b1));
          dt += (uint32_t)((a2 - b2) * (a2 - b2));
        }
      ks[q] = ((uint64_t)ds << 32) | q;
      kt[q] = ((uint64_t)dt << 32) | q;
    }
    /* the S-th distances: every strip strictly nearer must have been a candidate */
    for (uint32_t i = 0; i < n; i++)
      for (uint32_t j = i + 1; j < n; j++) {
        if (ks[j] < ks[i]) {
          uint64_t t = ks[i];
          ks[i] = ks[j];
          ks[j] = t;
        }
        if (kt[j] < kt[i]) {
          uint64_t t = kt[i];
          kt[i] = kt[j];
          kt[j] = t;
        }
      }
    const uint32_t S = (uint32_t)c->strip_s < n ? (uint32_t)c->strip_s : n;
    const uint32_t ds_max = (uint32_t)(ks[S - 1] >> 32), dt_max = (uint32_t)(kt[S - 1] >> 32);
    for (int k = 0; k < A->n3[p]; k++) {
      uint32_t s = A->cand3[((size_t)p * (size_t)c->k3 + (size_t)k) * 2];
      uint32_t t = A->cand3[((size_t)p * (size_t)c->k3 + (size_t)k) * 2 + 1];
      uint32_t ds = 0, dt = 0;
      for (int kk = -2; kk <= 2; kk++)
        for (int ch = 0; ch < c->channels; ch++) {
          int a1 = A->pix[(size_t)solid_offset(A, p, 0, kk) * (size_t)c->channels + (size_t)ch];
          int b1 = A->pix[(size_t)solid_offset(A, s, kk, 0) * (size_t)c->channels + (size_t)ch];
          int a2 = A->pix[(size_t)solid_offset(A, p, kk, 0) * (size_t)c->channels + (size_t)ch];
          int b2 = A->pix[(size_t)solid_offset(A, t, 0, kk) * (size_t)c->channels + (size_t)ch];
          ds += (uint32_t)((a1 - b1) * (a1 - b1));
          dt += (uint32_t)((a2 - b2) * (a2 - b2));
        }
      if (ds > ds_max || dt > dt_max) bad++; /* s or t was not among the S nearest strips */
    }
    (void)e;
    free(ks);
    free(kt);
  }
  CHECK(bad == 0, "%d kept triples use strips outside the S nearest (brute force)", bad);
}

/* The coherence rule on a hand-made 4x4 level: a neighbour's coordinate counts as continuous only
 * when offset by one step along the shared axis, and a pixel left with none keeps its best. */
static void test_coherence_rule(void) {
  coh_solid_cands *c = calloc(1, sizeof *c);
  c->shared = 1;
  c->sets = 1;
  c->levels = 1;
  c->channels = 1;
  c->k3 = 4;
  solid_level *lv = &c->level[0][0];
  lv->w = lv->h = 4;
  lv->step = 1;
  lv->mult = 2;
  enum { N = 16, CAP = 4 };
  solid_triple_set in[N], out[N];
  uint32_t store[2][N][3][CAP];
  for (int p = 0; p < N; p++) {
    in[p] = (solid_triple_set){0, store[0][p][0], store[0][p][1], store[0][p][2]};
    out[p] = (solid_triple_set){0, store[1][p][0], store[1][p][1], store[1][p][2]};
  }
  /* pixel 5 = (1,1): candidate 0 (s = 10, t = 3) and candidate 1 (s = 0, t = 0). */
  in[5].count = 2;
  in[5].s[0] = 10, in[5].t[0] = 3, in[5].cb[0] = 1;
  in[5].s[1] = 0, in[5].t[1] = 0, in[5].cb[1] = 2;
  /* neighbour along v, (1,2) = 9: s continuous for candidate 0 means s' = 10 + (1,0) = 11. */
  in[9].count = 1;
  in[9].s[0] = 11, in[9].t[0] = 0, in[9].cb[0] = 0;
  /* neighbour along u, (2,1) = 6: t' = 3 + (0,1) = 7 continues candidate 0. A unit step in the
   * wrong direction must not count: candidate 1 has t = 0, and the neighbour (0,1) = 4 offers
   * t' = 1 = 0 + (1,0), not 0 + (0,-1) = 12. */
  in[6].count = 1;
  in[6].s[0] = 0, in[6].t[0] = 7, in[6].cb[0] = 0;
  in[4].count = 1;
  in[4].s[0] = 0, in[4].t[0] = 1, in[4].cb[0] = 0;
  /* pixel 5's v-neighbour (1,0) = 1 offers s' = 0 + (-1,0) = 3 for candidate 1 (continuous). */
  in[1].count = 1;
  in[1].s[0] = 3, in[1].t[0] = 0, in[1].cb[0] = 0;
  uint8_t fell[N] = {0};
  solid_coherence_step(c, 0, 0, in, out, fell);
  CHECK(out[5].count == 1 && out[5].s[0] == 10 && out[5].t[0] == 3,
        "pixel 5 keeps exactly its continuous candidate (count %d)", out[5].count);
  CHECK(!fell[5], "pixel 5 had a coherent candidate");
  /* pixel 0 with one non-coherent candidate keeps it as a fallback */
  in[0].count = 2;
  in[0].s[0] = 9, in[0].t[0] = 9, in[0].cb[0] = 5;
  in[0].s[1] = 8, in[0].t[1] = 8, in[0].cb[1] = 6;
  solid_coherence_step(c, 0, 0, in, out, fell);
  CHECK(out[0].count == 1 && out[0].s[0] == 9 && fell[0], "a pixel with none keeps its best");
  free(c);
}

/* solid_coherence_step against an independent transcription of the rule on random lists, on a
 * non-square pyramid level and on a stack level (step 2). */
static void test_coherence_random(void) {
  for (int variant = 0; variant < 2; variant++) {
    coh_solid_cands *c = calloc(1, sizeof *c);
    c->shared = 1;
    c->sets = 1;
    c->levels = 1;
    c->channels = 1;
    solid_level *lv = &c->level[0][0];
    lv->w = variant ? 8 : 6;
    lv->h = variant ? 6 : 5;
    lv->step = variant ? 2 : 1;
    const int W = lv->w, H = lv->h, S = lv->step, N = W * H, CAP = 6;
    solid_triple_set *in = calloc((size_t)N, sizeof *in), *out = calloc((size_t)N, sizeof *out);
    uint32_t *store = calloc((size_t)N * CAP * 6, sizeof(uint32_t));
    uint8_t *fell = calloc((size_t)N, 1);
    for (int p = 0; p < N; p++) {
      uint32_t *b = store + (size_t)p * CAP * 6;
      in[p] = (solid_triple_set){0, b, b + CAP, b + 2 * CAP};
      out[p] = (solid_triple_set){0, b + 3 * CAP, b + 4 * CAP, b + 5 * CAP};
      in[p].count = (int)(solid_hash32((uint32_t)p * 31u + (uint32_t)variant) % (CAP + 1));
      for (int k = 0; k < in[p].count; k++) {
        const uint32_t h = solid_hash32((uint32_t)(p * CAP + k) * 7u + 1u);
        if (h & 1) { /* a coherent layout: s moves along u with p's v, t along v with p's u */
          in[p].s[k] = (uint32_t)(((p / W + k) % W) + W * 0);
          in[p].t[k] = (uint32_t)(0 + W * ((p % W + k) % H));
        } else {
          in[p].s[k] = (h >> 1) % (uint32_t)N;
          in[p].t[k] = (h >> 12) % (uint32_t)N;
        }
        in[p].cb[k] = (uint32_t)k;
      }
    }
    solid_coherence_step(c, 0, 0, in, out, fell);
    int mismatch = 0, kept = 0, fallbacks = 0;
    for (int p = 0; p < N; p++) {
      const int pu = p % W, pv = p / W;
      int want = 0;
      uint32_t ws[8], wt[8];
      for (int k = 0; k < in[p].count; k++) {
        const int su = (int)(in[p].s[k] % (uint32_t)W), sv = (int)(in[p].s[k] / (uint32_t)W);
        const int tu = (int)(in[p].t[k] % (uint32_t)W), tv = (int)(in[p].t[k] / (uint32_t)W);
        int s_ok = 0, t_ok = 0;
        for (int sg = -1; sg <= 1; sg += 2) {
          /* the neighbour along v: its s must sit one step along u */
          int q = pu + W * (((pv + sg * S) % H + H) % H);
          uint32_t s_want = (uint32_t)(((su + sg * S) % W + W) % W + W * sv);
          for (int j = 0; j < in[q].count; j++)
            s_ok |= in[q].s[j] == s_want;
          /* the neighbour along u: its t must sit one step along v */
          q = ((pu + sg * S) % W + W) % W + W * pv;
          uint32_t t_want = (uint32_t)(tu + W * (((tv + sg * S) % H + H) % H));
          for (int j = 0; j < in[q].count; j++)
            t_ok |= in[q].t[j] == t_want;
        }
        if (s_ok && t_ok) {
          ws[want] = in[p].s[k];
          wt[want++] = in[p].t[k];
        }
      }
      int fb = 0;
      if (want == 0 && in[p].count > 0) {
        ws[0] = in[p].s[0];
        wt[0] = in[p].t[0];
        want = 1;
        fb = 1;
      }
      mismatch += out[p].count != want || fell[p] != fb;
      for (int k = 0; k < want && k < out[p].count; k++)
        mismatch += out[p].s[k] != ws[k] || out[p].t[k] != wt[k];
      kept += want - fb;
      fallbacks += fb;
    }
    CHECK(mismatch == 0, "coherence step, variant %d: %d pixels differ from the transcription",
          variant, mismatch);
    CHECK(kept > 0 && fallbacks > 0, "variant %d exercises both outcomes (%d kept, %d fallbacks)",
          variant, kept, fallbacks);
    free(in);
    free(out);
    free(store);
    free(fell);
    free(c);
  }
}

/* ---- files -------------------------------------------------------------------------------- */

static size_t file_size(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return 0;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fclose(f);
  return n < 0 ? 0 : (size_t)n;
}

static int same_files(const char *a, const char *b) {
  FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
  int same = fa && fb;
  while (same) {
    int x = fgetc(fa), y = fgetc(fb);
    if (x != y) same = 0;
    if (x == EOF || y == EOF) break;
  }
  if (fa) fclose(fa);
  if (fb) fclose(fb);
  return same;
}

static void write_bytes(const char *path, const unsigned char *b, size_t n) {
  FILE *f = fopen(path, "wb");
  if (f) {
    fwrite(b, 1, n, f);
    fclose(f);
  }
}

static unsigned char *read_bytes(const char *path, size_t *n) {
  *n = file_size(path);
  unsigned char *b = malloc(*n ? *n : 1);
  FILE *f = fopen(path, "rb");
  if (f) {
    if (fread(b, 1, *n, f) != *n) *n = 0;
    fclose(f);
  }
  return b;
}

static void reseal(unsigned char *b, size_t n) { /* recompute the FNV-1a trailer */
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n - 8; i++) {
    h ^= b[i];
    h *= 1099511628211ull;
  }
  for (int i = 0; i < 8; i++)
    b[n - 8 + (size_t)i] = (unsigned char)(h >> (8 * i));
}

static void test_files(const coh_solid_cands *c, const char *dir) {
  char a[512], b[512], x[512];
  snprintf(a, sizeof a, "%s/a.cands", dir);
  snprintf(b, sizeof b, "%s/b.cands", dir);
  snprintf(x, sizeof x, "%s/x.cands", dir);
  CHECK_OK(coh_solid_cands_save(c, a));
  coh_solid_cands_info info;
  CHECK_OK(coh_solid_cands_describe(c, &info));
  CHECK(file_size(a) == info.file_bytes, "file %zu bytes, described %zu", file_size(a),
        info.file_bytes);
  coh_solid_cands *l = NULL;
  CHECK_OK(coh_solid_cands_load(a, &l));
  if (l) {
    CHECK_OK(coh_solid_cands_save(l, b));
    CHECK(same_files(a, b), "a loaded file saves to the same bytes");
  }
  coh_solid_cands_destroy(&l);

  size_t n;
  unsigned char *bytes = read_bytes(a, &n);
  unsigned char *m = malloc(n);
  /* empty, bad magic, truncated, corrupted, future version, index out of range */
  write_bytes(x, bytes, 0);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  memcpy(m, bytes, n);
  m[0] = 'X';
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "magic") != NULL, "names the magic: %s", coh_last_error());
  write_bytes(x, bytes, n / 2);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  memcpy(m, bytes, n);
  m[n / 2] ^= 0x5a;
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "checksum") != NULL, "names the checksum: %s", coh_last_error());
  memcpy(m, bytes, n);
  m[8] = 1; /* version 1: one PCA dimension count, no reuse weights */
  reseal(m, n);
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_UNSUPPORTED);
  CHECK(strstr(coh_last_error(), "version 1") != NULL, "names the version: %s", coh_last_error());
  /* the last 3D candidate index of the last level (before n3, the weights and the checksum) */
  const solid_level *last = &c->level[c->levels - 1][c->sets - 1];
  const size_t npx = (size_t)last->w * (size_t)last->h;
  CHECK(last->weight != NULL, "the default pre-computation stores reuse weights");
  const size_t wbytes = last->weight ? 2 * npx : 0;
  memcpy(m, bytes, n);
  size_t at = n - 8 - wbytes - npx - 4;
  m[at] = m[at + 1] = m[at + 2] = m[at + 3] = 0xff;
  reseal(m, n);
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "3D candidate") != NULL, "names the index: %s", coh_last_error());
  memcpy(m, bytes, n);
  m[n - 9 - wbytes] = 0; /* a count of 0 in n3 */
  reseal(m, n);
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "keeps 0 candidates") != NULL, "names the count: %s",
        coh_last_error());
  memcpy(m, bytes, n);
  m[n - 10] = m[n - 9] = 0; /* the last reuse weight 0 (below 1 = 64) */
  reseal(m, n);
  write_bytes(x, m, n);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "reuse weight 0") != NULL, "names the weight: %s",
        coh_last_error());
  snprintf(x, sizeof x, "%s/missing.cands", dir);
  CHECK_FAILS_WITH(coh_solid_cands_load(x, &l), COH_ERROR_IO);
  CHECK(l == NULL);
  free(bytes);
  free(m);
}

static void test_bad_exemplars(void) {
  coh_image small, nan_img, empty = {0};
  coh_solid_cands *c = NULL;
  CHECK_OK(coh_solid_example_exemplar(31, 40, 1, 1, &small));
  coh_solid_exemplars ex = {{&small, NULL, NULL}, 0};
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, NULL, &c), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "too small") != NULL, "%s", coh_last_error());
  ex.image[0] = &empty;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, NULL, &c), COH_ERROR_BAD_INPUT);
  CHECK_OK(coh_solid_example_exemplar(32, 32, 1, 1, &nan_img));
  nan_img.pixels[77] = NAN;
  ex.image[0] = &nan_img;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, NULL, &c), COH_ERROR_BAD_INPUT);
  /* 32 is enough for 4 levels, not for 5 */
  nan_img.pixels[77] = 0.5f;
  coh_solid_precompute_params p;
  coh_solid_precompute_defaults(&p);
  p.levels = 5;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, &p, &c), COH_ERROR_BAD_INPUT);
  p.levels = 4;
  p.pca_dims = 13;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, &p, &c), COH_ERROR_INVALID_ARGUMENT);
  p.pca_dims = 8;
  p.reuse_beta = -1.0f;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, &p, &c), COH_ERROR_INVALID_ARGUMENT);
  p.reuse_beta = 1.0f;
  p.probe_size = 8;
  CHECK_FAILS_WITH(coh_solid_precompute(&ex, &p, &c), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_precompute(NULL, NULL, &c), COH_ERROR_INVALID_ARGUMENT);
  CHECK(c == NULL);
  coh_image img[3];
  coh_solid_exemplars rex;
  CHECK_FAILS_WITH(coh_solid_exemplars_read("/nonexistent/x.png", NULL, NULL, 0, img, &rex),
                   COH_ERROR_IO);
  coh_image_free(&small);
  coh_image_free(&nan_img);
}

/* The progress function: every step once, in order, the last one done == total. */
typedef struct progress_log {
  int calls, last_done, total, in_order;
  char last_stage[16];
} progress_log;

static void log_progress(void *user, const coh_solid_precompute_progress *p) {
  progress_log *l = user;
  l->in_order &= p->done == l->last_done + 1 && p->seconds >= 0.0;
  l->calls++;
  l->last_done = p->done;
  l->total = p->total;
  snprintf(l->last_stage, sizeof l->last_stage, "%s", p->stage);
}

static void test_progress(void) {
  coh_image img;
  coh_solid_cands *c = NULL;
  CHECK_OK(coh_solid_example_exemplar(32, 32, 1, 3, &img));
  coh_solid_exemplars ex = {{&img, NULL, NULL}, 0};
  coh_solid_precompute_params p;
  coh_solid_precompute_defaults(&p);
  progress_log log = {0, 0, 0, 1, ""};
  p.progress = log_progress;
  p.progress_user = &log;
  CHECK_OK(coh_solid_precompute(&ex, &p, &c));
  CHECK(log.in_order && log.calls == 2 * 4 + 1 && log.last_done == log.total &&
            strcmp(log.last_stage, "probe") == 0,
        "progress: %d calls, last %d of %d (%s), in order %d", log.calls, log.last_done, log.total,
        log.last_stage, log.in_order);
  coh_solid_cands_destroy(&c);
  coh_image_free(&img);
}

int main(void) {
  char dir[] = "/tmp/coh_solid_cands_XXXXXX";
  if (!mkdtemp(dir)) return check_skip("solid cands", "no temporary folder");
  test_levels();
  test_eigen();
  test_knn();
  test_coherence_rule();
  test_coherence_random();
  test_bad_exemplars();
  test_progress();

  coh_image rgb, grey;
  CHECK_OK(coh_solid_example_exemplar(32, 32, 3, 11, &rgb));
  CHECK_OK(coh_solid_example_exemplar(36, 40, 1, 12, &grey));
  coh_solid_cands *c1 = precompute_image(&rgb, NULL, NULL, 0, 0);
  coh_solid_cands *c2 = precompute_image(&rgb, NULL, NULL, 0, 0);
  if (c1 && c2) {
    CHECK(c1->shared && c1->sets == 1, "one image thrice shares one candidate set");
    coh_solid_cands *u1 = precompute_image(&rgb, NULL, NULL, 2, 0);
    test_cands3d(c1, u1, "rgb 32");
    coh_solid_cands_destroy(&u1);
    test_crossbar_selection(c1);
    char a[512], b[512];
    snprintf(a, sizeof a, "%s/d1.cands", dir);
    snprintf(b, sizeof b, "%s/d2.cands", dir);
    CHECK_OK(coh_solid_cands_save(c1, a));
    CHECK_OK(coh_solid_cands_save(c2, b));
    CHECK(same_files(a, b), "two pre-computations give the same file");
    coh_solid_cands_info info;
    CHECK_OK(coh_solid_cands_describe(c1, &info));
    printf("32x32 RGB: %zu bytes; kept per pixel:", info.file_bytes);
    for (int d = 0; d < info.levels; d++)
      printf(" %.2f", info.mean_kept[d]);
    printf("; fallbacks:");
    for (int d = 0; d < info.levels; d++)
      printf(" %.3f", info.fallback_fraction[d]);
    printf("\n");
    test_files(c1, dir);
    unlink(a);
    unlink(b);
  }
  /* Three different exemplars (grey, stack: 36x40 is not divisible by 8), with a feature
   * channel: three sets, each checked. */
  coh_image g2, g3;
  CHECK_OK(coh_solid_example_exemplar(36, 40, 1, 13, &g2));
  CHECK_OK(coh_solid_example_exemplar(36, 40, 1, 14, &g3));
  coh_solid_cands *c3 = precompute_image(&grey, &g2, &g3, 0, 1);
  if (c3) {
    CHECK(!c3->shared && c3->sets == 3 && c3->stack && c3->channels == 2,
          "distinct grey exemplars with a feature: 3 sets, stack, 2 channels");
    test_cands3d(c3, NULL, "grey stack x3 + feature");
  }
  coh_solid_cands_destroy(&c1);
  coh_solid_cands_destroy(&c2);
  coh_solid_cands_destroy(&c3);
  coh_image_free(&rgb);
  coh_image_free(&grey);
  coh_image_free(&g2);
  coh_image_free(&g3);
  char x[600];
  snprintf(x, sizeof x, "%s/a.cands", dir);
  unlink(x);
  snprintf(x, sizeof x, "%s/b.cands", dir);
  unlink(x);
  snprintf(x, sizeof x, "%s/x.cands", dir);
  unlink(x);
  rmdir(dir);
  return check_finish("solid cands");
}
