/* Kernel Nyström reconstruction on the back end named by $COH_DEVICE: exact recovery, an
 * independent double-precision Nyström, OpenCL against cpu-ref, the kernel estimate against a
 * sweep of gamma, accuracy on dipole transport, reciprocity, out-of-core streaming, relighting,
 * RGB, negative samples, adaptive sampling and bad input. */
#include <cblas.h>
#include <float.h>
#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "test_random.h"
#include "coh/context.h"
#include "coh/npy.h"
#include "coh/nystrom.h"

static coh_ctx *ctx;

/* k distinct indices of [0, n), a seeded shuffle. */
static void pick(int n, int k, uint32_t seed, int *out) {
  int *p = malloc(sizeof(int) * (size_t)n);
  for (int i = 0; i < n; i++)
    p[i] = i;
  for (int i = n - 1; i > 0; i--) {
    int j = (int)(test_hash32(seed * 0x9e3779b9U ^ test_hash32((uint32_t)i)) % (uint32_t)(i + 1));
    int t = p[i];
    p[i] = p[j];
    p[j] = t;
  }
  memcpy(out, p, sizeof(int) * (size_t)k);
  free(p);
}

typedef struct problem {
  coh_nystrom_synthetic *gen;
  int m, n, ch, c, r;
  float *t; /* full matrix */
  float *cols, *rows;
  int *ci, *ri;
} problem;

static void problem_free(problem *p) {
  coh_nystrom_synthetic_destroy(&p->gen);
  free(p->t);
  free(p->cols);
  free(p->rows);
  free(p->ci);
  free(p->ri);
  memset(p, 0, sizeof *p);
}

static int problem_make(problem *p, const char *spec, int c, int r, uint32_t seed) {
  memset(p, 0, sizeof *p);
  if (coh_nystrom_synthetic_create(spec, &p->gen) != COH_SUCCESS) {
    CHECK(0, "synthetic %s: %s", spec, coh_last_error());
    return 0;
  }
  const coh_nystrom_synthetic_info *in = coh_nystrom_synthetic_get_info(p->gen);
  p->m = in->m;
  p->n = in->n;
  p->ch = in->channels;
  p->c = c;
  p->r = r;
  const size_t nch = (size_t)p->ch;
  p->t = malloc(sizeof(float) * (size_t)p->m * (size_t)p->n * nch);
  p->cols = malloc(sizeof(float) * (size_t)p->m * (size_t)c * nch);
  p->rows = malloc(sizeof(float) * (size_t)(r > 0 ? r : 1) * (size_t)p->n * nch);
  p->ci = malloc(sizeof(int) * (size_t)c);
  p->ri = malloc(sizeof(int) * (size_t)(r > 0 ? r : 1));
  pick(p->n, c, seed, p->ci);
  if (r > 0) pick(p->m, r, seed + 77, p->ri);
  CHECK_OK(coh_nystrom_synthetic_block(p->gen, 0, p->m, 0, p->n, p->t));
  CHECK_OK(coh_nystrom_synthetic_columns(p->gen, p->ci, c, p->cols));
  if (r > 0) CHECK_OK(coh_nystrom_synthetic_rows(p->gen, p->ri, r, p->rows));
  return 1;
}

static coh_nystrom_samples samples_of(const problem *p) {
  coh_nystrom_samples s = {p->m, p->n, p->ch, p->c,  p->ci,  p->cols,
                           NULL, NULL, p->r,  p->ri, p->rows};
  return s;
}

/* With eq. 5.9's gamma rule (the thesis'), what these checks of the pipeline and of the estimate
 * were written for; the default held-out rule is checked in test_defaults.c. */
static coh_nystrom_options options(coh_nystrom_kernel kernel, double gamma, double rcond) {
  coh_nystrom_options o;
  coh_nystrom_options_default(&o);
  o.gamma_rule = COH_NYSTROM_GAMMA_OBJECTIVE;
  o.kernel = kernel;
  o.gamma[0] = o.gamma[1] = o.gamma[2] = gamma;
  o.rcond = rcond;
  return o;
}

/* Full reconstruction; returns NULL on failure (after a failed check). */
static float *reconstruct(coh_ctx *on, const coh_nystrom_samples *s, const coh_nystrom_options *o,
                          coh_nystrom_plan_info *info) {
  coh_nystrom_plan *plan = NULL;
  coh_status st = coh_nystrom_plan_create(on, s, o, &plan);
  CHECK(st == COH_SUCCESS, "plan: %s", coh_last_error());
  if (st != COH_SUCCESS) return NULL;
  if (info) *info = *coh_nystrom_plan_get_info(plan);
  float *out = malloc(sizeof(float) * (size_t)s->m * (size_t)s->n * (size_t)s->channels);
  st = coh_nystrom_reconstruct_block(plan, 0, s->m, 0, s->n, out, NULL);
  CHECK(st == COH_SUCCESS, "reconstruct: %s", coh_last_error());
  coh_nystrom_plan_destroy(&plan);
  if (st != COH_SUCCESS) {
    free(out);
    return NULL;
  }
  return out;
}

static double unsampled_error(const problem *p, const float *rec) {
  return coh_nystrom_unsampled_error(p->t, rec, p->m, p->n, p->ch, p->ri, p->r, p->ci, p->c);
}

static double rel_diff(const float *a, const float *b, size_t count) {
  return coh_nystrom_relative_error(a, b, count);
}

/* ---- exact recovery -----------------------------------------------------------------------------
 */

static void test_exact_rank(void) {
  /* Exactly k samples, and more. With exactly k the held-out truncation cannot see the k-th
   * direction (every fold keeps fewer than k rows) and may drop it, so that case fixes rcond. */
  const struct {
    int c, r;
    double rcond;
  } cases[] = {{5, 5, 1e-6}, {8, 6, 0.0}, {8, 6, 1e-6}};
  for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
    problem p;
    if (!problem_make(&p, "lowrank:m=300,n=200,k=5,p=1,seed=4", cases[t].c, cases[t].r, 11))
      continue;
    const coh_nystrom_samples s = samples_of(&p);
    coh_nystrom_options id = options(COH_NYSTROM_KERNEL_IDENTITY, 0, cases[t].rcond);
    coh_nystrom_options one = options(COH_NYSTROM_KERNEL_POWER, 1.0, cases[t].rcond);
    coh_nystrom_plan_info info;
    float *a = reconstruct(ctx, &s, &id, &info), *b = reconstruct(ctx, &s, &one, NULL);
    if (a && b) {
      double ea = rel_diff(p.t, a, (size_t)p.m * p.n), eb = rel_diff(p.t, b, (size_t)p.m * p.n);
      printf("  rank 5 from %d columns, %d rows (rcond %s): error %.2e (identity), %.2e (gamma "
             "1), rank kept %d\n",
             cases[t].c, cases[t].r, cases[t].rcond > 0 ? "1e-6" : "held out", ea, eb,
             info.rank_kept[0]);
      CHECK(ea < 2e-6 && eb < 2e-6, "exact recovery: %g, %g", ea, eb);
      CHECK(info.rank_kept[0] == 5, "rank kept %d", info.rank_kept[0]);
    }
    free(a);
    free(b);
    problem_free(&p);
  }
}

/* ---- an independent Nyström in double -----------------------------------------------------------
 */

/* T ~ s f^-1(f(C) pinv(f(A)) f(R)) with pinv from LAPACK's dgesvd (the plan uses dgesdd and a
 * balanced split), truncated at rcond, all in double. */
static void nystrom_double(const problem *p, int power, double gamma, double rcond, float *out) {
  const int m = p->m, n = p->n, c = p->c, r = p->r, kk = r < c ? r : c;
  double top = 0.0;
  for (size_t e = 0; e < (size_t)m * c; e++)
    top = fmax(top, p->cols[e]);
  for (size_t e = 0; e < (size_t)r * n; e++)
    top = fmax(top, p->rows[e]);
  double *fc = malloc(sizeof(double) * (size_t)m * c), *fr = malloc(sizeof(double) * (size_t)r * n);
  double *fa = malloc(sizeof(double) * (size_t)r * c), *u = malloc(sizeof(double) * (size_t)r * r);
  double *vt = malloc(sizeof(double) * (size_t)c * c), *sv = malloc(sizeof(double) * (size_t)kk);
  double *w = calloc((size_t)c * r, sizeof(double)), *pr = malloc(sizeof(double) * (size_t)c * n);
  double *k = malloc(sizeof(double) * (size_t)m * n), *superb = malloc(sizeof(double) * (size_t)kk);
#define F(x) (power ? pow(fmax((x), 0.0) / top, gamma) : fmax((x), 0.0) / top)
  for (size_t e = 0; e < (size_t)m * c; e++)
    fc[e] = F(p->cols[e]);
  for (size_t e = 0; e < (size_t)r * n; e++)
    fr[e] = F(p->rows[e]);
#undef F
  for (int i = 0; i < r; i++)
    for (int j = 0; j < c; j++)
      fa[i * c + j] = fc[(size_t)p->ri[i] * c + j];
  LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', r, c, fa, c, sv, u, r, vt, c, superb);
  for (int l = 0; l < kk && sv[l] > rcond * sv[0]; l++)
    for (int a = 0; a < c; a++)
      for (int b = 0; b < r; b++)
        w[a * r + b] += vt[l * c + a] * u[b * r + l] / sv[l];
  cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, c, n, r, 1, w, r, fr, n, 0, pr, n);
  cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, m, n, c, 1, fc, c, pr, n, 0, k, n);
  for (size_t e = 0; e < (size_t)m * n; e++)
    out[e] = (float)(power ? top * pow(fmax(k[e], 0.0), 1.0 / gamma) : top * k[e]);
  free(fc);
  free(fr);
  free(fa);
  free(u);
  free(vt);
  free(sv);
  free(w);
  free(pr);
  free(k);
  free(superb);
}

static void test_against_double(void) {
  problem p;
  if (!problem_make(&p, "dipole:pixels=24x20,lights=16x12,sigma_a=0.1,sigma_s=1,spacing=0.06", 30,
                    34, 5))
    return;
  const coh_nystrom_samples s = samples_of(&p);
  const size_t count = (size_t)p.m * p.n;
  float *want = malloc(sizeof(float) * count);
  const struct {
    coh_nystrom_kernel kernel;
    double gamma, tol;
  } cases[] = {{COH_NYSTROM_KERNEL_IDENTITY, 1.0, 2e-5}, {COH_NYSTROM_KERNEL_POWER, 1.0, 2e-5},
               {COH_NYSTROM_KERNEL_POWER, 0.2, 1e-4},    {COH_NYSTROM_KERNEL_POWER, 0.05, 4e-4},
               {COH_NYSTROM_KERNEL_POWER, 0.01, 1e-3},   {COH_NYSTROM_KERNEL_POWER, 0.001, 1e-2}};
  for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
    coh_nystrom_options o = options(cases[t].kernel, cases[t].gamma, 1e-4);
    float *got = reconstruct(ctx, &s, &o, NULL);
    if (!got) continue;
    nystrom_double(&p, cases[t].kernel == COH_NYSTROM_KERNEL_POWER, cases[t].gamma, 1e-4, want);
    double d = rel_diff(want, got, count);
    printf("  %s gamma %.3f: float pipeline vs double Nystrom %.2e\n",
           cases[t].kernel == COH_NYSTROM_KERNEL_POWER ? "power   " : "identity", cases[t].gamma,
           d);
    CHECK(d < cases[t].tol, "case %zu: %g >= %g", t, d, cases[t].tol);
    free(got);
  }
  free(want);
  problem_free(&p);
}

/* ---- OpenCL against cpu-ref ---------------------------------------------------------------------
 */

static void test_backends_agree(void) {
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) return;
  coh_ctx *ref = NULL;
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  problem p;
  if (ref && problem_make(&p,
                          "dipole:pixels=33x31,lights=17x19,sigma_s=0.8,spacing=0.1,"
                          "sigma_a=0.05/0.1/0.2",
                          40, 45, 8)) {
    const coh_nystrom_samples s = samples_of(&p);
    coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0.0, 0.0);
    o.block_rows = 97; /* several blocks and a short last one */
    coh_nystrom_plan_info di, ri;
    float *dev = reconstruct(ctx, &s, &o, &di), *cpu = reconstruct(ref, &s, &o, &ri);
    if (dev && cpu) {
      double d = rel_diff(cpu, dev, (size_t)p.m * p.n * 3);
      printf("  %s vs cpu-ref, RGB, gamma %.3f/%.3f/%.3f: relative difference %.2e\n",
             coh_ctx_device(ctx)->id, di.gamma[0], di.gamma[1], di.gamma[2], d);
      CHECK(d < 2e-5, "device vs cpu-ref %g", d);
      for (int ch = 0; ch < 3; ch++)
        CHECK(di.gamma[ch] == ri.gamma[ch] && di.rank_kept[ch] == ri.rank_kept[ch],
              "channel %d: plans differ", ch);
    }
    free(dev);
    free(cpu);
    problem_free(&p);
  }
  coh_ctx_destroy(&ref);
}

/* ---- the kernel estimate against a sweep (Fig. 5.6c) --------------------------------------------
 */

static double median3(const double v[3]) {
  double a = fmin(v[0], v[1]), b = fmax(v[0], v[1]);
  return fmax(a, fmin(b, v[2]));
}

static void test_gamma_recovery(void) {
  /* T = (U V^T)^p with multiplicative noise, samples well above rank f(T) = k at 1/p, three random
   * sample sets each. The estimate's error against the best of a 21-point sweep over [0.05, 1]
   * varies with the sample set and the noise: for p = 2 at 0.2% noise the estimate (0.55-0.65)
   * costs 1.2-1.75x the best, at 0.5% 1.0-1.2x (docs/nystrom.md). The median of three is held to
   * 1.2 and to half of plain Nyström's error. */
  const struct {
    double p, noise;
    int k, s;
  } cases[] = {{2.0, 0.005, 8, 40}, {4.0, 0.002, 6, 80}};
  for (size_t t = 0; t < 2; t++) {
    char spec[128];
    snprintf(spec, sizeof spec, "lowrank:m=600,n=500,k=%d,p=%g,mnoise=%g,seed=3", cases[t].k,
             cases[t].p, cases[t].noise);
    double ratio[3], gain[3], held_ratio[3];
    for (int rep = 0; rep < 3; rep++) {
      problem p;
      ratio[rep] = gain[rep] = held_ratio[rep] = NAN;
      if (!problem_make(&p, spec, cases[t].s, cases[t].s, 2 + (uint32_t)rep)) continue;
      const coh_nystrom_samples s = samples_of(&p);
      coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0.0, 0.0);
      coh_nystrom_plan_info info;
      float *rec = reconstruct(ctx, &s, &o, &info);
      double est = rec ? unsampled_error(&p, rec) : NAN;
      free(rec);
      double best = INFINITY, best_gamma = 0;
      for (int i = 0; i <= 20; i++) {
        double gamma = 0.05 * pow(20.0, i / 20.0);
        coh_nystrom_options og = options(COH_NYSTROM_KERNEL_POWER, gamma, 0.0);
        float *r = reconstruct(ctx, &s, &og, NULL);
        double e = r ? unsampled_error(&p, r) : NAN;
        free(r);
        if (e < best) {
          best = e;
          best_gamma = gamma;
        }
      }
      coh_nystrom_options op = options(COH_NYSTROM_KERNEL_IDENTITY, 0.0, 0.0);
      float *r = reconstruct(ctx, &s, &op, NULL);
      double plain = r ? unsampled_error(&p, r) : NAN;
      free(r);
      coh_nystrom_options oh = options(COH_NYSTROM_KERNEL_POWER, 0.0, 0.0);
      oh.gamma_rule = COH_NYSTROM_GAMMA_HELDOUT;
      coh_nystrom_plan_info hinfo;
      r = reconstruct(ctx, &s, &oh, &hinfo);
      double held = r ? unsampled_error(&p, r) : NAN;
      free(r);
      ratio[rep] = est / best;
      gain[rep] = plain / est;
      held_ratio[rep] = held / best;
      printf("  held-out rule: gamma %.3f error %.2e (ratio %.2f)\n", hinfo.gamma[0], held,
             held_ratio[rep]);
      CHECK(hinfo.objective_gamma[0] == info.gamma[0], "held-out rule reports eq. 5.9's gamma");
      printf("  (UV^T)^%g, k %d, %d samples, set %d: gamma %.3f error %.2e; sweep best %.3f "
             "%.2e (ratio %.2f); plain %.2e (%.1fx)\n",
             cases[t].p, cases[t].k, cases[t].s, rep, info.gamma[0], est, best_gamma, best,
             ratio[rep], plain, gain[rep]);
      CHECK(info.gamma[0] >= 1.0 / cases[t].p && info.gamma[0] <= 1.0, "gamma %g", info.gamma[0]);
      problem_free(&p);
    }
    CHECK(median3(ratio) <= 1.2, "p = %g: median error ratio to the sweep's best %g > 1.2",
          cases[t].p, median3(ratio));
    CHECK(median3(gain) >= 2.0, "p = %g: median plain / kernel %g < 2", cases[t].p, median3(gain));
    CHECK(median3(held_ratio) <= 1.2, "p = %g: held-out rule, median ratio to the best %g > 1.2",
          cases[t].p, median3(held_ratio));
  }
}

/* ---- accuracy on smooth dipole transport --------------------------------------------------------
 */

static void test_dipole_accuracy(void) {
  /* sigma_tr = 0.574/mm: spacing 0.0435 mm = 1/40 of the diffusion length; 50 samples. */
  problem p;
  if (!problem_make(&p, "dipole:pixels=64x64,lights=32x32,sigma_a=0.1,sigma_s=1,spacing=0.0435", 50,
                    50, 2))
    return;
  const coh_nystrom_samples s = samples_of(&p);
  coh_nystrom_options ok = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_options op = options(COH_NYSTROM_KERNEL_IDENTITY, 0, 0);
  coh_nystrom_plan_info info;
  float *k = reconstruct(ctx, &s, &ok, &info), *pl = reconstruct(ctx, &s, &op, NULL);
  if (k && pl) {
    double ek = unsampled_error(&p, k), ep = unsampled_error(&p, pl);
    printf("  dipole 64x64 px / 32x32 lights, 50 samples: kernel (gamma %.3f) %.2f%%, plain "
           "%.2f%%, held-out estimate %.2f%%\n",
           info.gamma[0], 100 * ek, 100 * ep, 100 * info.cv_error[0]);
    CHECK(ek < 0.05, "kernel Nystrom error %g >= 5%%", ek);
    CHECK(ek < ep, "kernel %g not below plain %g", ek, ep);
    CHECK(info.cv_error[0] > 0.25 * ek && info.cv_error[0] < 4 * ek,
          "held-out estimate %g far from the true error %g", info.cv_error[0], ek);
    for (size_t e = 0; e < (size_t)p.m * p.n; e++)
      if (!(k[e] >= 0.0f)) {
        CHECK(0, "reconstructed entry %zu is %g", e, k[e]);
        break;
      }
  }
  free(k);
  free(pl);
  problem_free(&p);
}

/* ---- reciprocity --------------------------------------------------------------------------------
 */

static void test_reciprocity(void) {
  problem p;
  if (!problem_make(&p, "dipole:pixels=24x24,lights=24x24,sigma_a=0.1,sigma_s=1,spacing=0.07", 40,
                    0, 6))
    return;
  /* Rows at the column indices, from the symmetric generator. */
  float *rows = malloc(sizeof(float) * (size_t)p.c * p.n);
  CHECK_OK(coh_nystrom_synthetic_rows(p.gen, p.ci, p.c, rows));
  coh_nystrom_samples recip = {p.m, p.n, 1, p.c, p.ci, p.cols, NULL, NULL, 0, NULL, NULL};
  coh_nystrom_samples both = {p.m, p.n, 1, p.c, p.ci, p.cols, NULL, NULL, p.c, p.ci, rows};
  coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_plan_info ia, ib;
  float *a = reconstruct(ctx, &recip, &o, &ia), *b = reconstruct(ctx, &both, &o, &ib);
  if (a && b) {
    const size_t count = (size_t)p.m * p.n;
    double d = rel_diff(b, a, count);
    float *at = malloc(sizeof(float) * count);
    for (int i = 0; i < p.m; i++)
      for (int j = 0; j < p.n; j++)
        at[(size_t)j * p.n + i] = a[(size_t)i * p.n + j];
    double asym = rel_diff(a, at, count);
    int ri[40];
    memcpy(ri, p.ci, sizeof ri);
    double err = coh_nystrom_unsampled_error(p.t, a, p.m, p.n, 1, ri, p.c, p.ci, p.c);
    printf("  reciprocal sampling (40 columns = rows): vs explicit rows %.2e, asymmetry %.2e, "
           "error %.2f%%\n",
           d, asym, 100 * err);
    CHECK(ia.reciprocal == 1 && ib.reciprocal == 0 && ia.r == p.c, "reciprocal flag");
    CHECK(ia.gamma[0] == ib.gamma[0], "gamma %g vs %g", ia.gamma[0], ib.gamma[0]);
    CHECK(ib.a_mismatch == 0.0, "A from C and from R differ by %g", ib.a_mismatch);
    CHECK(d < 1e-6, "reciprocal vs explicit rows %g", d);
    CHECK(asym < 1e-5, "reconstruction asymmetric: %g", asym);
    free(at);
  }
  free(a);
  free(b);
  free(rows);
  problem_free(&p);
}

/* ---- out of core --------------------------------------------------------------------------------
 */

typedef struct memory_writer {
  float *dst;
  size_t row_floats;
  int next, calls;
} memory_writer;

static coh_status to_memory(void *user, int row0, int count, const float *src) {
  memory_writer *w = user;
  if (row0 != w->next) return coh_fail(COH_ERROR_INTERNAL, "rows out of order");
  memcpy(w->dst + (size_t)row0 * w->row_floats, src, sizeof(float) * w->row_floats * (size_t)count);
  w->next += count;
  w->calls++;
  return COH_SUCCESS;
}

static void test_stream(void) {
  problem p;
  if (!problem_make(&p,
                    "dipole:pixels=40x25,lights=20x15,sigma_a=0.1,sigma_s=1,spacing=0.05,"
                    "sigma_a=0.1/0.12/0.14",
                    25, 30, 4))
    return;
  char dir[] = "/tmp/coh-nystrom-XXXXXX";
  if (!mkdtemp(dir)) {
    CHECK(0, "mkdtemp");
    problem_free(&p);
    return;
  }
  char cpath[256], tpath[256];
  snprintf(cpath, sizeof cpath, "%s/columns.npy", dir);
  snprintf(tpath, sizeof tpath, "%s/T.npy", dir);
  coh_array ca = {COH_DTYPE_F32, 3, {(size_t)p.m, (size_t)p.c, 3}, p.cols};
  CHECK_OK(coh_npy_write(cpath, &ca));
  coh_nystrom_npy_reader *reader = NULL;
  CHECK_OK(coh_nystrom_npy_open(cpath, &reader));
  int rr = 0, cc = 0, nch = 0;
  coh_nystrom_npy_shape(reader, &rr, &cc, &nch);
  CHECK(rr == p.m && cc == p.c && nch == 3, "npy shape %d %d %d", rr, cc, nch);

  coh_nystrom_samples core = samples_of(&p);
  coh_nystrom_samples disk = core;
  disk.columns = NULL;
  disk.column_reader = coh_nystrom_npy_read_rows;
  disk.column_reader_user = reader;
  coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_plan *pc = NULL, *pd = NULL;
  CHECK_OK(coh_nystrom_plan_create(ctx, &core, &o, &pc));
  CHECK_OK(coh_nystrom_plan_create(ctx, &disk, &o, &pd));
  const size_t count = (size_t)p.m * p.n * 3;
  float *mem = calloc(count, sizeof(float)), *blk = calloc(count, sizeof(float));
  if (pc && pd) {
    const coh_nystrom_plan_info *ic = coh_nystrom_plan_get_info(pc);
    const coh_nystrom_plan_info *id = coh_nystrom_plan_get_info(pd);
    CHECK(!memcmp(ic->gamma, id->gamma, sizeof ic->gamma) && ic->rank_kept[2] == id->rank_kept[2],
          "plans from memory and from disk differ");
    memory_writer w = {mem, (size_t)p.n * 3, 0, 0};
    CHECK_OK(coh_nystrom_reconstruct_stream(pc, 0, p.m, 0, p.n, 37, to_memory, &w, NULL));
    CHECK(w.calls == (p.m + 36) / 37, "%d blocks", w.calls);
    coh_nystrom_npy_writer *nw = NULL;
    coh_nystrom_stats st;
    CHECK_OK(coh_nystrom_npy_create(tpath, p.m, p.n, 3, &nw));
    CHECK_OK(coh_nystrom_reconstruct_stream(pd, 0, p.m, 0, p.n, 37, coh_nystrom_npy_write_rows, nw,
                                            &st));
    CHECK_OK(coh_nystrom_npy_commit(&nw));
    coh_array back;
    memset(&back, 0, sizeof back);
    CHECK_OK(coh_npy_read(tpath, &back));
    CHECK(back.ndim == 3 && back.shape[0] == (size_t)p.m && back.shape[1] == (size_t)p.n &&
              back.shape[2] == 3,
          "written shape");
    CHECK(back.data && !memcmp(back.data, mem, count * sizeof(float)),
          "out of core differs from in core (same blocks)");
    CHECK(st.rows == (size_t)p.m && st.blocks == (size_t)((p.m + 36) / 37), "stats rows/blocks");
    coh_array_free(&back);
    /* reconstruct_block uses the plan's block rows: the stream with those is the same too. */
    CHECK_OK(coh_nystrom_reconstruct_block(pc, 0, p.m, 0, p.n, blk, NULL));
    w.next = 0;
    CHECK_OK(
        coh_nystrom_reconstruct_stream(pd, 0, p.m, 0, p.n, ic->block_rows, to_memory, &w, NULL));
    CHECK(!memcmp(blk, mem, count * sizeof(float)), "block request differs from the stream");
    double e = coh_nystrom_relative_error(p.t, blk, count);
    CHECK(e < 0.1, "RGB reconstruction error %g", e);
    /* A writer that fails stops the stream with its status. */
    w.next = 5;
    CHECK_FAILS_WITH(coh_nystrom_reconstruct_stream(pc, 0, p.m, 0, p.n, 37, to_memory, &w, NULL),
                     COH_ERROR_INTERNAL);
  }
  /* An aborted writer leaves nothing behind. */
  char gone[256];
  snprintf(gone, sizeof gone, "%s/never.npy", dir);
  coh_nystrom_npy_writer *nw = NULL;
  CHECK_OK(coh_nystrom_npy_create(gone, 4, 4, 1, &nw));
  coh_nystrom_npy_abort(&nw);
  CHECK(access(gone, F_OK) != 0, "an aborted output exists");
  coh_nystrom_npy_reader *none = NULL;
  CHECK_FAILS_WITH(coh_nystrom_npy_open(gone, &none), COH_ERROR_IO);
  CHECK(none == NULL, "a failed open returns a reader");
  coh_nystrom_plan_destroy(&pc);
  coh_nystrom_plan_destroy(&pd);
  coh_nystrom_npy_close(&reader);
  unlink(cpath);
  unlink(tpath);
  rmdir(dir);
  free(mem);
  free(blk);
  problem_free(&p);
}

/* ---- blocks, selections, relighting -------------------------------------------------------------
 */

static void test_requests_and_relight(void) {
  problem p;
  if (!problem_make(&p, "dipole:pixels=30x20,lights=18x14,sigma_a=0.1,sigma_s=1,spacing=0.06", 30,
                    30, 9))
    return;
  const coh_nystrom_samples s = samples_of(&p);
  coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_plan *plan = NULL;
  CHECK_OK(coh_nystrom_plan_create(ctx, &s, &o, &plan));
  if (!plan) {
    problem_free(&p);
    return;
  }
  const size_t count = (size_t)p.m * p.n;
  float *full = malloc(sizeof(float) * count);
  CHECK_OK(coh_nystrom_reconstruct_block(plan, 0, p.m, 0, p.n, full, NULL));
  /* A block and a selection (unsorted, repeated) agree with the full matrix. */
  float blk[13 * 9];
  CHECK_OK(coh_nystrom_reconstruct_block(plan, 101, 13, 40, 9, blk, NULL));
  float want[13 * 9];
  for (int i = 0; i < 13; i++)
    for (int j = 0; j < 9; j++)
      want[i * 9 + j] = full[(size_t)(101 + i) * p.n + 40 + j];
  CHECK(rel_diff(want, blk, 13 * 9) < 1e-6, "block vs full %g", rel_diff(want, blk, 13 * 9));
  const int rows[5] = {599, 3, 3, 250, 0}, cols[4] = {251, 7, 100, 7};
  float sel[20], swant[20];
  CHECK_OK(coh_nystrom_reconstruct_selection(plan, rows, 5, cols, 4, sel, NULL));
  for (int i = 0; i < 5; i++)
    for (int j = 0; j < 4; j++)
      swant[i * 4 + j] = full[(size_t)rows[i] * p.n + cols[j]];
  CHECK(rel_diff(swant, sel, 20) < 1e-6, "selection vs full %g", rel_diff(swant, sel, 20));

  /* Relighting: B = T L against the reconstructed T times L in double; linear in L. */
  const int q = 3;
  float *l = malloc(sizeof(float) * (size_t)p.n * q), *l2 = malloc(sizeof(float) * (size_t)p.n * q);
  for (int j = 0; j < p.n; j++)
    for (int k = 0; k < q; k++) {
      l[j * q + k] = (float)((test_hash32((uint32_t)(j * q + k)) >> 8) / 16777216.0);
      l2[j * q + k] = k == 1 ? (j == 17 ? 1.0f : 0.0f) : 0.5f; /* a point light, a uniform one */
    }
  float *b = malloc(sizeof(float) * (size_t)p.m * q), *bw = malloc(sizeof(float) * (size_t)p.m * q);
  float *b2 = malloc(sizeof(float) * (size_t)p.m * q),
        *b12 = malloc(sizeof(float) * (size_t)p.m * q);
  coh_nystrom_stats st;
  CHECK_OK(coh_nystrom_relight(plan, l, q, 77, b, &st));
  for (int i = 0; i < p.m; i++)
    for (int k = 0; k < q; k++) {
      double acc = 0.0;
      for (int j = 0; j < p.n; j++)
        acc += (double)full[(size_t)i * p.n + j] * l[j * q + k];
      bw[i * q + k] = (float)acc;
    }
  double d = rel_diff(bw, b, (size_t)p.m * q);
  printf("  relight 3 lights: vs T L %.2e (gemm %.1f ms, map %.1f ms)\n", d, 1e3 * st.gemm_seconds,
         1e3 * st.map_seconds);
  CHECK(d < 1e-5, "relight vs T L: %g", d);
  CHECK_OK(coh_nystrom_relight(plan, l2, q, 0, b2, NULL));
  for (size_t e = 0; e < (size_t)p.n * q; e++)
    l2[e] += l[e];
  CHECK_OK(coh_nystrom_relight(plan, l2, q, 0, b12, NULL));
  for (size_t e = 0; e < (size_t)p.m * q; e++)
    b2[e] += b[e];
  CHECK(rel_diff(b12, b2, (size_t)p.m * q) < 1e-5, "relight is not linear in the light");
  /* A unit light at point 17 gives column 17 of T. */
  float *e17 = calloc((size_t)p.n, sizeof(float)), *b17 = malloc(sizeof(float) * (size_t)p.m);
  float *c17 = malloc(sizeof(float) * (size_t)p.m);
  e17[17] = 1.0f;
  CHECK_OK(coh_nystrom_relight(plan, e17, 1, 0, b17, NULL));
  for (int i = 0; i < p.m; i++)
    c17[i] = full[(size_t)i * p.n + 17];
  CHECK(rel_diff(c17, b17, (size_t)p.m) < 1e-6, "unit light vs column: %g",
        rel_diff(c17, b17, (size_t)p.m));
  free(e17);
  free(b17);
  free(c17);

  l[5] = NAN;
  CHECK_FAILS_WITH(coh_nystrom_relight(plan, l, q, 0, b, NULL), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_nystrom_reconstruct_block(plan, 590, 20, 0, 4, blk, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_nystrom_reconstruct_selection(plan, rows, 5, (int[]){400}, 1, sel, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_nystrom_plan_destroy(&plan);
  coh_nystrom_plan_destroy(&plan); /* NULL is fine */
  free(full);
  free(l);
  free(l2);
  free(b);
  free(bw);
  free(b2);
  free(b12);
  problem_free(&p);
}

/* ---- RGB: each channel is its own matrix --------------------------------------------------------
 */

static void test_rgb(void) {
  problem rgb, one;
  if (!problem_make(&rgb,
                    "dipole:pixels=32x32,lights=16x16,spacing=0.05,sigma_a=0.05/0.1/0.4,"
                    "sigma_s=1",
                    30, 30, 12))
    return;
  if (!problem_make(&one, "dipole:pixels=32x32,lights=16x16,spacing=0.05,sigma_a=0.1,sigma_s=1", 30,
                    30, 12)) {
    problem_free(&rgb);
    return;
  }
  coh_nystrom_samples s3 = samples_of(&rgb), s1 = samples_of(&one);
  coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_plan_info i3, i1;
  float *a = reconstruct(ctx, &s3, &o, &i3), *b = reconstruct(ctx, &s1, &o, &i1);
  if (a && b) {
    int same = 1;
    for (size_t e = 0; e < (size_t)one.m * one.n; e++)
      same &= a[3 * e + 1] == b[e];
    printf("  RGB gammas %.4f %.4f %.4f; green alone %.4f\n", i3.gamma[0], i3.gamma[1], i3.gamma[2],
           i1.gamma[0]);
    CHECK(i3.gamma[1] == i1.gamma[0], "green's gamma %g vs alone %g", i3.gamma[1], i1.gamma[0]);
    CHECK(same, "the green channel differs from the green matrix reconstructed alone");
    CHECK(i3.gamma[0] != i3.gamma[2], "one gamma for every channel");
  }
  free(a);
  free(b);
  problem_free(&rgb);
  problem_free(&one);
}

/* ---- negative samples and bad input -------------------------------------------------------------
 */

static void test_negatives(void) {
  problem p;
  if (!problem_make(&p,
                    "dipole:pixels=20x20,lights=12x12,sigma_a=0.1,sigma_s=1,spacing=0.08,"
                    "noise=0.02,seed=5",
                    20, 20, 3))
    return;
  size_t want = 0;
  double lowest = 0.0;
  for (size_t e = 0; e < (size_t)p.m * p.c; e++)
    if (p.cols[e] < 0) {
      want++;
      lowest = fmin(lowest, p.cols[e]);
    }
  for (size_t e = 0; e < (size_t)p.r * p.n; e++)
    if (p.rows[e] < 0) {
      want++;
      lowest = fmin(lowest, p.rows[e]);
    }
  coh_nystrom_samples s = samples_of(&p);
  coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
  coh_nystrom_plan_info info;
  float *rec = reconstruct(ctx, &s, &o, &info);
  printf("  noisy samples: %zu negatives clamped (lowest %.3g)\n", info.negatives_clamped,
         info.most_negative);
  CHECK(want > 0 && info.negatives_clamped == want, "clamped %zu, the samples hold %zu",
        info.negatives_clamped, want);
  CHECK(info.most_negative == lowest, "most negative %g vs %g", info.most_negative, lowest);
  int finite = rec != NULL;
  for (size_t e = 0; rec && e < (size_t)p.m * p.n; e++)
    finite &= rec[e] >= 0.0f && isfinite(rec[e]);
  CHECK(finite, "reconstruction has negative or non-finite entries");
  free(rec);
  coh_nystrom_plan *plan = NULL;
  o.negatives = COH_NYSTROM_NEGATIVE_REFUSE;
  CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, &s, &o, &plan), COH_ERROR_BAD_INPUT);
  problem_free(&p);
}

static void test_bad_input(void) {
  problem p;
  if (!problem_make(&p, "lowrank:m=50,n=40,k=3,p=2", 6, 5, 1)) return;
  coh_nystrom_plan *plan = NULL;
  coh_nystrom_samples s = samples_of(&p);
  const coh_nystrom_options o = options(COH_NYSTROM_KERNEL_POWER, 0, 0);
#define REFUSED(expr, status)                                                                      \
  do {                                                                                             \
    coh_nystrom_samples b = s;                                                                     \
    expr;                                                                                          \
    CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, &b, &o, &plan), status);                         \
    CHECK(plan == NULL, "a refused plan exists");                                                  \
  } while (0)
  int dup[6], out[6];
  memcpy(dup, p.ci, sizeof dup);
  dup[4] = dup[1];
  memcpy(out, p.ci, sizeof out);
  out[2] = 40;
  REFUSED(b.col_index = dup, COH_ERROR_BAD_INPUT);
  REFUSED(b.col_index = out, COH_ERROR_BAD_INPUT);
  int rout[5];
  memcpy(rout, p.ri, sizeof rout);
  rout[0] = -1;
  REFUSED(b.row_index = rout, COH_ERROR_BAD_INPUT);
  REFUSED(b.channels = 2, COH_ERROR_BAD_INPUT);
  REFUSED(b.c = 41, COH_ERROR_BAD_INPUT);
  REFUSED((b.rows = NULL, b.row_index = NULL, b.r = 0), COH_ERROR_BAD_INPUT); /* 50 x 40 */
  REFUSED(b.column_reader = coh_nystrom_npy_read_rows, COH_ERROR_INVALID_ARGUMENT);
  REFUSED(b.rows = NULL, COH_ERROR_BAD_INPUT);
  float keep = p.cols[7];
  p.cols[7] = NAN;
  REFUSED((void)0, COH_ERROR_BAD_INPUT);
  p.cols[7] = keep;
  keep = p.rows[3];
  p.rows[3] = INFINITY;
  REFUSED((void)0, COH_ERROR_BAD_INPUT);
  p.rows[3] = keep;
  float *zero_c = calloc((size_t)p.m * p.c, sizeof(float));
  float *zero_r = calloc((size_t)p.r * p.n, sizeof(float));
  REFUSED((b.columns = zero_c, b.rows = zero_r), COH_ERROR_BAD_INPUT);
  free(zero_c);
  free(zero_r);
  coh_nystrom_options bad = o;
  bad.rcond = 2.0;
  CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, &s, &bad, &plan), COH_ERROR_INVALID_ARGUMENT);
  bad = o;
  bad.gamma[1] = -1;
  CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, &s, &bad, &plan), COH_ERROR_INVALID_ARGUMENT);
  bad = o;
  bad.gemm = COH_NYSTROM_GEMM_CLBLAST;
  if (coh_ctx_backend(ctx) == COH_BACKEND_CPU_REF)
    CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, &s, &bad, &plan), COH_ERROR_UNSUPPORTED);
  CHECK_FAILS_WITH(coh_nystrom_plan_create(NULL, &s, &o, &plan), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_nystrom_plan_create(ctx, NULL, &o, &plan), COH_ERROR_INVALID_ARGUMENT);
#undef REFUSED
  problem_free(&p);
}

/* ---- adaptive sampling --------------------------------------------------------------------------
 */

static int fetch_calls;
static coh_status failing_fetch(void *user, const int *cols, int nc, float *cd, const int *rows,
                                int nr, float *rd) {
  if (++fetch_calls == 2) return coh_fail(COH_ERROR_IO, "camera unplugged");
  return coh_nystrom_synthetic_fetch(user, cols, nc, cd, rows, nr, rd);
}

static void test_adaptive(void) {
  coh_nystrom_synthetic *g = NULL;
  CHECK_OK(coh_nystrom_synthetic_create(
      "dipole:pixels=32x32,lights=32x32,sigma_a=0.1,sigma_s=1,spacing=0.06", &g));
  if (!g) return;
  const coh_nystrom_synthetic_info *in = coh_nystrom_synthetic_get_info(g);
  for (int recip = 0; recip < 2; recip++) {
    coh_nystrom_adaptive_options o;
    coh_nystrom_adaptive_defaults(&o);
    o.stop = COH_NYSTROM_STOP_RANK_FACTOR; /* the thesis' rule; the default in test_defaults.c */
    o.reciprocal = recip;
    coh_nystrom_adaptive_result res;
    CHECK_OK(coh_nystrom_adaptive_run(in->m, in->n, 1, coh_nystrom_synthetic_fetch, g, &o, &res));
    if (res.steps < 1) continue;
    const coh_nystrom_adaptive_step *last = &res.history[res.steps - 1];
    printf("  adaptive%s: %d samples in %d steps, e_r/min(r,c) %.4f, gamma %.3f\n",
           recip ? " (reciprocal)" : "", res.c, res.steps, last->ratio, last->gamma[0]);
    CHECK(res.converged && last->ratio < o.epsilon, "not converged: ratio %g", last->ratio);
    for (int k = 0; k + 1 < res.steps; k++)
      CHECK(res.history[k].ratio >= o.epsilon, "step %d already met the rule", k);
    CHECK(res.c == 10 * res.steps && (recip ? res.rows == NULL : res.r == res.c), "counts");
    /* The gathered samples reconstruct. */
    coh_nystrom_samples s = coh_nystrom_adaptive_samples(&res);
    coh_nystrom_plan *plan = NULL;
    CHECK_OK(coh_nystrom_plan_create(ctx, &s, NULL, &plan));
    CHECK(plan && coh_nystrom_plan_get_info(plan)->reciprocal == recip, "plan from the samples");
    coh_nystrom_plan_destroy(&plan);
    coh_nystrom_adaptive_free(&res);
  }
  /* Candidates run out before the rule holds. */
  coh_nystrom_adaptive_options o;
  coh_nystrom_adaptive_defaults(&o);
  o.epsilon = 1e-6;
  const int cand[] = {3, 900, 17, 512, 44, 1000, 2, 8, 9, 10, 11, 12, 13};
  o.col_candidates = cand;
  o.col_candidate_count = 13;
  coh_nystrom_adaptive_result res;
  CHECK_OK(coh_nystrom_adaptive_run(in->m, in->n, 1, coh_nystrom_synthetic_fetch, g, &o, &res));
  CHECK(!res.converged && res.exhausted && res.c == 13 && res.steps == 2,
        "exhaustion: converged %d exhausted %d c %d steps %d", res.converged, res.exhausted, res.c,
        res.steps);
  coh_nystrom_adaptive_free(&res);
  /* A sampler failure comes back with its status and text. */
  fetch_calls = 0;
  coh_nystrom_adaptive_defaults(&o);
  o.epsilon = 1e-6;
  CHECK_FAILS_WITH(coh_nystrom_adaptive_run(in->m, in->n, 1, failing_fetch, g, &o, &res),
                   COH_ERROR_IO);
  CHECK(strstr(coh_last_error(), "camera unplugged") != NULL, "error text: %s", coh_last_error());
  CHECK(res.columns == NULL && res.history == NULL, "a failed run keeps memory");
  coh_nystrom_synthetic_destroy(&g);
}

int main(void) {
  coh_status st = coh_ctx_create(&ctx, NULL);
  if (st != COH_SUCCESS) return check_skip("nystrom_reconstruct", coh_last_error());
  printf("device %s\n", coh_ctx_device(ctx)->id);
  test_exact_rank();
  test_against_double();
  test_backends_agree();
  test_gamma_recovery();
  test_dipole_accuracy();
  test_reciprocity();
  test_stream();
  test_requests_and_relight();
  test_rgb();
  test_negatives();
  test_bad_input();
  test_adaptive();
  coh_ctx_destroy(&ctx);
  return check_finish("nystrom_reconstruct");
}
