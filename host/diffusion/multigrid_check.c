/* Self-check of the multigrid, light and output ops (docs/diffusion-solver.md, "Verification"):
 * each op on the device against its cpu-ref twin with identical inputs, on a small anisotropic,
 * heterogeneous grid with odd and even sizes, norm-wise (ARCHITECTURE.md conventions 6-7):
 *   error = ||y_dev - y_ref||_inf / (eps S),   eps = FLT_EPSILON,
 * S the op's natural scale (|A||x| for stencils, the sum of |terms| for sums); and a whole RGB
 * solve on the device against the same solve on cpu-ref. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/timer.h"
#include "diffusion/light_internal.h"
#include "diffusion/multigrid_internal.h"
#include "selftest/checks.h"

/* Tolerances in eps units, from counting the roundings of the longest float path: stencil rows
 * (7 or 27 products and their sums, a division) 64; the Galerkin products (up to 147 terms per
 * entry) 256, plus one bfloat16 unit (2^-7 of the entry) for the stored entries; transfers (27
 * weighted terms) 32; interpolation weights, stored in 8-bit fixed point, 1 unit of the storage
 * (the device rounds a float weight, the twin a double one); ops computed in double and rounded
 * once 2. The end-to-end solve: both back ends converge to the same double solution, so they agree
 * within the solver tolerance times the conditioning; 1e-4 relative (the bound). */
#define TOL_STENCIL 64.0
#define TOL_RAP 256.0
#define TOL_TRANSFER 32.0
#define TOL_WEIGHTS 1.0
#define TOL_DOUBLE 2.0
#define TOL_SOLVE 1e-4
/* The float-float ops against their double twins, in units of FF_EPS = FLT_EPSILON^2 (2^-46, the
 * float-float unit): a few sloppy additions per value (axpy 8); a residual row's 14 additions and
 * 7 products, a dot product's chunk of some 130 additions (64). */
#define FF_EPS ((double)FLT_EPSILON * (double)FLT_EPSILON)
#define TOL_FF_AXPY 8.0
#define TOL_FF_SUM 64.0

typedef struct check_env {
  coh_ctx *dev, *ref;
  coh_diffusion_plan *plan; /* on ref: the source of every level's layout and input stencils */
  coh_check_sink sink;
  void *user;
  int *failures;
  int fp64; /* the device has double precision: the double ops are checked too */
} check_env;

static void report(const check_env *env, const char *op, const char *case_name, const char *metric,
                   double error, double tolerance, double dev_s, double ref_s) {
  coh_check_result r;
  memset(&r, 0, sizeof r);
  snprintf(r.op, sizeof r.op, "%s", op);
  snprintf(r.case_name, sizeof r.case_name, "%s", case_name);
  snprintf(r.metric, sizeof r.metric, "%s", metric);
  r.error = error;
  r.tolerance = tolerance;
  r.passed = error <= tolerance; /* false for NaN */
  r.device_seconds = dev_s;
  r.reference_seconds = ref_s;
  if (!r.passed) (*env->failures)++;
  if (env->sink) env->sink(&r, env->user);
}

/* A buffer on each back end holding the same data. */
typedef struct twin {
  coh_buffer *d, *r;
  size_t bytes;
} twin;

static coh_status twin_make(const check_env *env, size_t bytes, const void *init, twin *t) {
  coh_status st = COH_SUCCESS;
  void *zero = NULL;
  t->d = t->r = NULL;
  t->bytes = bytes;
  if (!init) {
    zero = coh_calloc(1, bytes, "zeros");
    if (!zero) return COH_ERROR_OUT_OF_MEMORY;
    init = zero;
  }
  COH_TRY(st, coh_buffer_create(env->dev, bytes, &t->d));
  COH_TRY(st, coh_buffer_create(env->ref, bytes, &t->r));
  COH_TRY(st, coh_buffer_write(env->dev, t->d, 0, bytes, init));
  COH_TRY(st, coh_buffer_write(env->ref, t->r, 0, bytes, init));
cleanup:
  free(zero);
  return st;
}

static void twin_free(twin *t) {
  coh_buffer_destroy(&t->d);
  coh_buffer_destroy(&t->r);
}

/* Reads both copies of a float twin: dev and ref arrays of bytes/4 floats (caller frees). */
static coh_status twin_read(const check_env *env, const twin *t, float **dev, float **ref) {
  *dev = coh_malloc(t->bytes, "a check result");
  *ref = coh_malloc(t->bytes, "a check result");
  if (!*dev || !*ref) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_buffer_read(env->dev, t->d, 0, t->bytes, *dev);
  if (st == COH_SUCCESS) st = coh_buffer_read(env->ref, t->r, 0, t->bytes, *ref);
  return st;
}

/* max |dev - ref| / (eps max scale) over n floats; NaN anywhere gives NaN. */
static double normwise(const float *dev, const float *ref, const double *scale, size_t n) {
  double diff = 0.0, s = 0.0;
  for (size_t i = 0; i < n; i++) {
    double e = fabs((double)dev[i] - (double)ref[i]);
    if (isnan(e)) return NAN;
    if (e > diff) diff = e;
    if (scale[i] > s) s = scale[i];
  }
  return diff == 0.0 ? 0.0 : diff / (FLT_EPSILON * (s > 0.0 ? s : 1.0));
}

static float *random_floats(size_t n, uint32_t stream, double lo, double hi) {
  float *a = coh_malloc(n * sizeof *a, "check data");
  if (a)
    for (size_t i = 0; i < n; i++)
      a[i] = (float)(lo + (hi - lo) * coh_hash_uniform(stream, i));
  return a;
}

/* A padded volume of level l with random data inside and zero pads. */
static float *random_level(const coh_mg_dims *l, uint32_t stream, double lo, double hi) {
  const size_t pad = (size_t)coh_mg_pad(l), n = coh_mg_nodes(l);
  float *a = coh_calloc(coh_mg_padded(l), sizeof *a, "check data");
  if (a)
    for (size_t i = 0; i < n; i++)
      a[pad + i] = (float)(lo + (hi - lo) * coh_hash_uniform(stream, i));
  return a;
}

/* The reference plan's interpolation weights of level l (27 planes of 8-bit weights). */
static coh_status read_weights(const check_env *env, int l, coh_mg_weight **out) {
  const size_t bytes = coh_mg_weight_bytes(coh_mg_padded(&env->plan->level[l]));
  *out = coh_malloc(bytes, "a weights copy");
  if (!*out) return COH_ERROR_OUT_OF_MEMORY;
  return coh_buffer_read(env->ref, env->plan->channel[0].weights[l], 0, bytes, *out);
}

/* The weights of both back ends: the largest difference in units of the storage (2^-7; the
 * device rounds a float weight, the twin a double one, so 1 where they straddle a rounding
 * boundary), and whether every weight lies in [0, 1]. */
static coh_status compare_weights(const check_env *env, const twin *t, double *units,
                                  int *in_unit_range) {
  coh_mg_weight *d = coh_malloc(t->bytes, "weights"), *r = coh_malloc(t->bytes, "weights");
  coh_status st = d && r ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  if (st == COH_SUCCESS) st = coh_buffer_read(env->dev, t->d, 0, t->bytes, d);
  if (st == COH_SUCCESS) st = coh_buffer_read(env->ref, t->r, 0, t->bytes, r);
  *units = 0.0;
  *in_unit_range = 1;
  for (size_t i = 0; st == COH_SUCCESS && i < t->bytes / sizeof *d; i++) {
    const double e = fabs((double)d[i] - (double)r[i]);
    if (e > *units) *units = e;
    if (d[i] > COH_MG_WEIGHT_ONE || r[i] > COH_MG_WEIGHT_ONE) *in_unit_range = 0;
  }
  free(d);
  free(r);
  return st;
}

/* The reference plan's finest stencil K (kappa and the excess). */
static coh_status read_finest(const check_env *env, float **out) {
  const size_t count = 2 * coh_mg_padded(&env->plan->level[0]);
  *out = coh_malloc(count * sizeof **out, "a stencil copy");
  if (!*out) return COH_ERROR_OUT_OF_MEMORY;
  return coh_buffer_read(env->ref, env->plan->channel[0].stencil[0], 0, count * sizeof **out, *out);
}

/* A coarse stencil's buffer (bfloat16 entries, float row sums) as 14 float planes: the 13 upper
 * entries and the row sum. */
static float *decode27(const void *raw, size_t plane) {
  float *d = coh_malloc(COH_MG_STENCIL_PLANES * plane * sizeof *d, "a decoded stencil");
  if (d)
    for (int m = 0; m < COH_MG_STENCIL_PLANES; m++)
      for (size_t p = 0; p < plane; p++)
        d[(size_t)m * plane + p] = (float)coh_mg_a27(raw, plane, m, p);
  return d;
}

/* The reference plan's coarse stencil of level l >= 1: the buffer's bytes and, when decoded is
 * not NULL, its float planes. */
static coh_status read_coarse(const check_env *env, int l, void **raw, float **decoded) {
  const size_t plane = coh_mg_padded(&env->plan->level[l]), bytes = coh_mg_stencil27_bytes(plane);
  *raw = coh_malloc(bytes, "a stencil copy");
  if (!*raw) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_buffer_read(env->ref, env->plan->channel[0].stencil[l], 0, bytes, *raw);
  if (st == COH_SUCCESS && decoded && !(*decoded = decode27(*raw, plane)))
    st = COH_ERROR_OUT_OF_MEMORY;
  return st;
}

/* A Galerkin product on both back ends: the entries are bfloat16 roundings of float sums that
 * agree within TOL_RAP eps of the row scale dmax, so they differ by at most one bfloat16 unit
 * (2^-7 of the entry) plus that; the float row sums by the latter. The worst ratio to this bound
 * (1 is the tolerance). */
static coh_status compare27(const check_env *env, const twin *t, size_t plane, double dmax,
                            double *worst) {
  void *d = coh_malloc(t->bytes, "a check result"), *r = coh_malloc(t->bytes, "a check result");
  coh_status st = d && r ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  if (st == COH_SUCCESS) st = coh_buffer_read(env->dev, t->d, 0, t->bytes, d);
  if (st == COH_SUCCESS) st = coh_buffer_read(env->ref, t->r, 0, t->bytes, r);
  *worst = 0.0;
  for (int m = 0; st == COH_SUCCESS && m < COH_MG_STENCIL_PLANES; m++)
    for (size_t p = 0; p < plane; p++) {
      const double a = coh_mg_a27(d, plane, m, p), b = coh_mg_a27(r, plane, m, p);
      const double unit = m < 13 ? 0x1p-7 * fmax(fabs(a), fabs(b)) : 0.0;
      const double e = fabs(a - b) / (unit + TOL_RAP * FLT_EPSILON * dmax);
      if (!(e <= *worst)) *worst = e; /* NaN sticks */
    }
  free(d);
  free(r);
  return st;
}

/* The reference plan's finest link planes (mg_links of its K on cpu-ref). */
static coh_status read_links(const check_env *env, float **out) {
  const coh_diffusion_plan *pl = env->plan;
  const size_t count = 4 * coh_mg_padded(&pl->level[0]);
  coh_buffer *L = NULL;
  coh_status st = COH_SUCCESS;
  *out = coh_malloc(count * sizeof **out, "a links copy");
  if (!*out) return COH_ERROR_OUT_OF_MEMORY;
  COH_TRY(st, coh_buffer_create(env->ref, count * sizeof(float), &L));
  COH_TRY(st, coh_mg_fill(env->ref, count, L));
  COH_TRY(st, coh_mg_links(env->ref, &pl->params, pl->channel[0].stencil[0], L));
  COH_TRY(st, coh_buffer_read(env->ref, L, 0, count * sizeof **out, *out));
cleanup:
  coh_buffer_destroy(&L);
  return st;
}

/* Row scale |A||x| (+ |b|) of the finest level at every padded index (0 in the pads). */
static void scale7(const coh_mg_dims *l, const float *L, const float *x, const float *b,
                   double *scale) {
  const size_t pad = coh_mg_pad(l), plane = coh_mg_padded(l), n = coh_mg_nodes(l);
  const size_t sy = (size_t)l->n[0], sz = sy * l->n[1];
  memset(scale, 0, plane * sizeof *scale);
  for (size_t p = pad; p < pad + n; p++) {
    const double g[6] = {
        L[p - 1], L[p], L[plane + p - sy], L[plane + p], L[2 * plane + p - sz], L[2 * plane + p]};
    const size_t q[6] = {p - 1, p + 1, p - sy, p + sy, p - sz, p + sz};
    double s = L[3 * plane + p] * fabs(x[p]);
    for (int m = 0; m < 6; m++)
      s += g[m] * (fabs(x[p]) + fabs(x[q[m]]));
    scale[p] = s + (b ? fabs(b[p]) : 0.0);
  }
}

/* Row scale of a 27-point level: |diag||x_p| + sum |a_pq| |x_q| (+ |r|). */
static void scale27(const coh_mg_dims *l, const float *A, const float *x, const float *r,
                    double *scale) {
  const size_t pad = coh_mg_pad(l), plane = coh_mg_padded(l), n = coh_mg_nodes(l);
  const ptrdiff_t sy = l->n[0], sz = sy * l->n[1];
  memset(scale, 0, plane * sizeof *scale);
  for (size_t p = pad; p < pad + n; p++) {
    double s = 0.0, asum = 0.0;
    for (int t = 0; t < 27; t++) {
      if (t == 13) continue;
      const ptrdiff_t off = (t % 3 - 1) + sy * ((t / 3) % 3 - 1) + sz * (t / 9 - 1);
      const size_t q = (size_t)((ptrdiff_t)p + off);
      const double a = t > 13 ? A[(size_t)(t - 14) * plane + p] : A[(size_t)(12 - t) * plane + q];
      asum += a;
      s += fabs(a) * fabs(x[q]);
    }
    scale[p] = s + fabs(A[13 * plane + p] - asum) * fabs(x[p]) + (r ? fabs(r[p]) : 0.0);
  }
}

/* Compares twin `out` norm-wise with scale and reports it. */
static coh_status compare(const check_env *env, const twin *out, const double *scale,
                          const char *op, const char *case_name, const char *metric, double tol,
                          double dev_s, double ref_s) {
  float *d = NULL, *r = NULL;
  coh_status st = twin_read(env, out, &d, &r);
  if (st == COH_SUCCESS)
    report(env, op, case_name, metric, normwise(d, r, scale, out->bytes / sizeof(float)), tol,
           dev_s, ref_s);
  free(d);
  free(r);
  return st;
}

/* Times fn on each back end (after a finish, so device time is the op's). */
#define RUN_BOTH(dev_s, ref_s, call_dev, call_ref)                                                 \
  do {                                                                                             \
    double t0_ = coh_now_seconds();                                                                \
    COH_TRY(st, call_dev);                                                                         \
    COH_TRY(st, coh_ctx_finish(env->dev));                                                         \
    double t1_ = coh_now_seconds();                                                                \
    COH_TRY(st, call_ref);                                                                         \
    (dev_s) = t1_ - t0_;                                                                           \
    (ref_s) = coh_now_seconds() - t1_;                                                             \
  } while (0)

static coh_status check_finest(const check_env *env, const float *kappa, const float *mu) {
  coh_status st = COH_SUCCESS;
  const coh_diffusion_plan *pl = env->plan;
  const coh_mg_dims *l0 = &pl->level[0];
  const size_t n = coh_mg_nodes(l0), len = coh_mg_padded(l0), pad = coh_mg_pad(l0);
  twin tK = {0}, tL = {0}, tb = {0}, tx = {0}, tout = {0}, txd = {0};
  float *L = NULL, *K = NULL, *b = random_level(l0, 11, -1.0, 1.0),
        *x = random_level(l0, 12, -1.0, 1.0);
  double *scale = coh_calloc(4 * len, sizeof *scale, "check scales"), *xd = NULL;
  double dev_s = 0.0, ref_s = 0.0;
  char name[64];
  snprintf(name, sizeof name, "%dx%dx%d", l0->n[0], l0->n[1], l0->n[2]);
  K = coh_calloc(2 * len, sizeof *K, "check stencil");
  if (!b || !x || !scale || !K) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  /* The excess (from mu in K's second plane) and the link planes: double arithmetic rounded once,
   * so the two agree to a rounding of each value. */
  memcpy(K + pad, kappa, n * sizeof *K);
  memcpy(K + len + pad, mu, n * sizeof *K);
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), K, &tK));
  {
    const coh_diffusion_precision w = env->fp64 ? COH_DIFFUSION_DOUBLE : COH_DIFFUSION_FLOAT_FLOAT;
    RUN_BOTH(dev_s, ref_s, coh_mg_excess(env->dev, w, &pl->params, tK.d),
             coh_mg_excess(env->ref, w, &pl->params, tK.r));
  }
  free(K);
  K = NULL;
  COH_TRY(st, read_finest(env, &K));
  for (size_t i = 0; i < 2 * len; i++)
    scale[i] = fabs(K[i]);
  COH_TRY(st, compare(env, &tK, scale, "diffusion.mg_excess", name, "|K-K_ref|_inf / (eps |K|_inf)",
                      TOL_DOUBLE, dev_s, ref_s));
  twin_free(&tK);
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), K, &tK));
  COH_TRY(st, twin_make(env, 4 * len * sizeof(float), NULL, &tL));
  RUN_BOTH(dev_s, ref_s, coh_mg_links(env->dev, &pl->params, tK.d, tL.d),
           coh_mg_links(env->ref, &pl->params, tK.r, tL.r));
  COH_TRY(st, read_links(env, &L));
  for (size_t i = 0; i < 4 * len; i++)
    scale[i] = fabs(L[i]);
  COH_TRY(st, compare(env, &tL, scale, "diffusion.mg_links", name, "|L-L_ref|_inf / (eps |L|_inf)",
                      TOL_DOUBLE, dev_s, ref_s));

  /* Stencil ops on identical K (the reference's); their scales from its links. */
  COH_TRY(st, twin_make(env, len * sizeof(float), b, &tb));
  for (int colour = 0; colour < 2; colour++) {
    twin_free(&tx);
    COH_TRY(st, twin_make(env, len * sizeof(float), x, &tx));
    RUN_BOTH(dev_s, ref_s, coh_mg_smooth7(env->dev, &pl->params, tK.d, tb.d, tx.d, colour, 1),
             coh_mg_smooth7(env->ref, &pl->params, tK.r, tb.r, tx.r, colour, 1));
    /* x_p = (b_p + sum g x_q) / diag: scale |A||x| + |b| over the diagonal bounds it. */
    scale7(l0, L, x, b, scale);
    for (size_t p = pad; p < pad + n; p++) {
      const size_t sy = (size_t)l0->n[0], sz = sy * l0->n[1];
      double diag = L[p - 1] + L[p] + L[len + p - sy] + L[len + p] + L[2 * len + p - sz] +
                    L[2 * len + p] + L[3 * len + p];
      scale[p] /= diag;
    }
    char c[80];
    snprintf(c, sizeof c, "%s colour %d", name, colour);
    COH_TRY(st,
            compare(env, &tx, scale, "diffusion.mg_smooth7", c,
                    "|x-x_ref|_inf / (eps |(|b|+|A||x|)/diag|_inf)", TOL_STENCIL, dev_s, ref_s));
  }
  twin_free(&tx);
  COH_TRY(st, twin_make(env, len * sizeof(float), x, &tx));
  COH_TRY(st, twin_make(env, len * sizeof(float), NULL, &tout));
  for (int apply = 0; apply < 2; apply++) {
    RUN_BOTH(dev_s, ref_s,
             coh_mg_residual7f(env->dev, &pl->params, tK.d, tb.d, tx.d, tout.d, apply, 1),
             coh_mg_residual7f(env->ref, &pl->params, tK.r, tb.r, tx.r, tout.r, apply, 1));
    scale7(l0, L, x, apply ? NULL : b, scale);
    COH_TRY(st, compare(env, &tout, scale, "diffusion.mg_residual7f", apply ? "A x" : "b - A x",
                        "|r-r_ref|_inf / (eps |(|b|+|A||x|)|_inf)", TOL_STENCIL, dev_s, ref_s));
  }
  /* The double residual: x in double. */
  if (!env->fp64) goto cleanup;
  xd = coh_calloc(len, sizeof *xd, "check data");
  if (!xd) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = pad; i < pad + n; i++)
    xd[i] = (double)x[i] * (1.0 + 1e-9 * coh_hash_uniform(13, i));
  COH_TRY(st, twin_make(env, len * sizeof(double), xd, &txd));
  RUN_BOTH(
      dev_s, ref_s,
      coh_mg_residual7w(env->dev, COH_DIFFUSION_DOUBLE, &pl->params, tK.d, tb.d, txd.d, tout.d, 1),
      coh_mg_residual7w(env->ref, COH_DIFFUSION_DOUBLE, &pl->params, tK.r, tb.r, txd.r, tout.r, 1));
  scale7(l0, L, x, b, scale);
  COH_TRY(st, compare(env, &tout, scale, "diffusion.mg_residual7d", name,
                      "|r-r_ref|_inf / (eps |(|b|+|A||x|)|_inf)", TOL_DOUBLE, dev_s, ref_s));
cleanup:
  twin_free(&tK);
  twin_free(&tL);
  twin_free(&tb);
  twin_free(&tx);
  twin_free(&tout);
  twin_free(&txd);
  free(L);
  free(K);
  free(b);
  free(x);
  free(xd);
  free(scale);
  return st;
}

/* Transfers between levels l and l+1, and the coarse level l+1's smoother, residual and
 * Galerkin product. */
static coh_status check_levels(const check_env *env, int l) {
  coh_status st = COH_SUCCESS;
  const coh_diffusion_plan *pl = env->plan;
  const coh_mg_dims *f = &pl->level[l], *c = &pl->level[l + 1];
  const size_t lf = coh_mg_padded(f), lc = coh_mg_padded(c);
  const size_t bytes_f = l == 0 ? 4 * lf * sizeof(float) : coh_mg_stencil27_bytes(lf),
               bytes_c = coh_mg_stencil27_bytes(lc), planes_c = COH_MG_STENCIL_PLANES * lc;
  const size_t wbytes = coh_mg_weight_bytes(lc);
  twin tf = {0}, tc = {0}, tA = {0}, tAc = {0}, tr = {0}, tx = {0}, ty = {0}, tW = {0}, tU = {0};
  float *xf = random_level(f, 21 + l, -1.0, 1.0), *xc = random_level(c, 31 + l, -1.0, 1.0);
  float *rc = random_level(c, 41 + l, -1.0, 1.0), *Af = NULL, *Ac = NULL, *U = NULL;
  void *Afr = NULL, *Acr = NULL; /* coarse stencils as stored */
  float *ones = NULL, *p1d = NULL, *p1r = NULL;
  coh_mg_weight *W = NULL;
  double *scale = coh_calloc(planes_c > lf ? planes_c : lf, sizeof *scale, "check scales");
  double dev_s = 0.0, ref_s = 0.0;
  char name[80];
  snprintf(name, sizeof name, "%dx%dx%d -> %dx%dx%d", f->n[0], f->n[1], f->n[2], c->n[0], c->n[1],
           c->n[2]);
  if (!xf || !xc || !rc || !scale) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  /* Interpolation weights from the reference's fine stencil (convex combinations, so within
   * [0, 1]), compared in storage units; the downstream ops all use the reference's weights. */
  COH_TRY(st, l == 0 ? read_links(env, &Af) : read_coarse(env, l, &Afr, NULL));
  COH_TRY(st, read_weights(env, l + 1, &W));
  COH_TRY(st, twin_make(env, bytes_f, l == 0 ? (void *)Af : Afr, &tA));
  COH_TRY(st, twin_make(env, wbytes, NULL, &tW));
  RUN_BOTH(dev_s, ref_s, coh_mg_interp(env->dev, f, c, tA.d, tW.d, l == 0),
           coh_mg_interp(env->ref, f, c, tA.r, tW.r, l == 0));
  {
    double units = 0.0;
    int unit_range = 0;
    COH_TRY(st, compare_weights(env, &tW, &units, &unit_range));
    report(env, l == 0 ? "diffusion.mg_interp7" : "diffusion.mg_interp27", name,
           "max |k-k_ref| (weights k 2^-7; NaN if one is outside [0, 1])", unit_range ? units : NAN,
           TOL_WEIGHTS, dev_s, ref_s);
  }
  twin_free(&tW);
  COH_TRY(st, twin_make(env, wbytes, W, &tW));

  /* restrict: scale P^T |x| (at most 27 max|W| |x|_inf; the rows of P sum to 1, so about
   * 8 |x|_inf for positive weights). */
  COH_TRY(st, twin_make(env, lf * sizeof(float), xf, &tf));
  COH_TRY(st, twin_make(env, lc * sizeof(float), NULL, &tc));
  RUN_BOTH(dev_s, ref_s, coh_mg_restrict(env->dev, f, c, tW.d, tf.d, tc.d, 1),
           coh_mg_restrict(env->ref, f, c, tW.r, tf.r, tc.r, 1));
  for (size_t i = 0; i < lc; i++)
    scale[i] = 8.0;
  COH_TRY(st, compare(env, &tc, scale, "diffusion.mg_restrict", name,
                      "|y-y_ref|_inf / (eps 8 |x|_inf)", TOL_TRANSFER, dev_s, ref_s));
  twin_free(&tc);
  COH_TRY(st, twin_make(env, lc * sizeof(float), xc, &tc));
  RUN_BOTH(dev_s, ref_s, coh_mg_prolong(env->dev, f, c, tW.d, tc.d, tf.d, 1, 1),
           coh_mg_prolong(env->ref, f, c, tW.r, tc.r, tf.r, 1, 1));
  for (size_t i = 0; i < lf; i++)
    scale[i] = 2.0;
  COH_TRY(st, compare(env, &tf, scale, "diffusion.mg_prolong", name,
                      "|y-y_ref|_inf / (eps (|y|+|Px|)_inf bound 2)", TOL_TRANSFER, dev_s, ref_s));

  /* Property: the rows of P sum to 1 up to the weights' rounding (P 1 = 1 within 8 half
   * units of 2^-7: at most 8 parents), on the device; and U = A (P 1) for the Galerkin row
   * sums, from the reference. */
  ones = coh_calloc(lc, sizeof *ones, "check ones");
  if (!ones) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = coh_mg_pad(c); i < coh_mg_pad(c) + coh_mg_nodes(c); i++)
    ones[i] = 1.0f;
  twin_free(&tc);
  twin_free(&tf);
  COH_TRY(st, twin_make(env, lc * sizeof(float), ones, &tc));
  COH_TRY(st, twin_make(env, lf * sizeof(float), NULL, &tf));
  COH_TRY(st, twin_make(env, lf * sizeof(float), NULL, &tU));
  COH_TRY(st, coh_mg_prolong(env->dev, f, c, tW.d, tc.d, tf.d, 0, 1));
  COH_TRY(st, coh_mg_prolong(env->ref, f, c, tW.r, tc.r, tf.r, 0, 1));
  COH_TRY(st, twin_read(env, &tf, &p1d, &p1r));
  {
    double worst = 0.0;
    for (size_t p = coh_mg_pad(f); p < coh_mg_pad(f) + coh_mg_nodes(f); p++)
      if (!(fabs(p1d[p] - 1.0) <= worst)) worst = fabs(p1d[p] - 1.0);
    report(env, "diffusion.mg_prolong", name, "P 1 = 1: max |(P 1) - 1| in half weight units",
           worst * 2.0 * COH_MG_WEIGHT_ONE, 8.0, 0.0, 0.0);
  }
  if (l == 0)
    COH_TRY(st, coh_mg_residual7f(env->ref, &pl->params, pl->channel[0].stencil[0], tf.r, tf.r,
                                  tU.r, 1, 1));
  else
    COH_TRY(st, coh_mg_residual27(env->ref, f, tA.r, tf.r, tf.r, tU.r, 1, 1));
  U = coh_malloc(lf * sizeof *U, "check U");
  if (!U) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, coh_buffer_read(env->ref, tU.r, 0, lf * sizeof *U, U));
  COH_TRY(st, coh_buffer_write(env->dev, tU.d, 0, lf * sizeof *U, U));

  /* Galerkin product from the reference's fine stencil and weights. */
  COH_TRY(st, read_coarse(env, l + 1, &Acr, &Ac));
  COH_TRY(st, twin_make(env, bytes_c, NULL, &tAc));
  RUN_BOTH(dev_s, ref_s,
           l == 0 ? coh_mg_rap7(env->dev, f, c, tA.d, tW.d, tU.d, tAc.d)
                  : coh_mg_rap27(env->dev, f, c, tA.d, tW.d, tU.d, tAc.d),
           l == 0 ? coh_mg_rap7(env->ref, f, c, tA.r, tW.r, tU.r, tAc.r)
                  : coh_mg_rap27(env->ref, f, c, tA.r, tW.r, tU.r, tAc.r));
  {
    /* Scale: the coarse diagonal (the largest entry of an SPD row), per plane position. */
    double dmax = 0.0;
    const size_t n = coh_mg_nodes(c), pad = coh_mg_pad(c);
    for (size_t p = pad; p < pad + n; p++) {
      double off = 0.0;
      for (int m = 0; m < 13; m++)
        off += 2.0 * fabs(Ac[m * lc + p]);
      double d = fabs(Ac[13 * lc + p]) + off;
      if (d > dmax) dmax = d;
    }
    double worst = 0.0;
    COH_TRY(st, compare27(env, &tAc, lc, dmax, &worst));
    report(env, l == 0 ? "diffusion.mg_rap7" : "diffusion.mg_rap27", name,
           "max |Ac-Ac_ref| / (2^-7 |Ac| (bfloat16 entries) + 256 eps max row |Ac|)", worst, 1.0,
           dev_s, ref_s);
  }

  /* Coarse smoother and residual on the reference's coarse stencil. */
  twin_free(&tAc);
  COH_TRY(st, twin_make(env, bytes_c, Acr, &tAc));
  COH_TRY(st, twin_make(env, lc * sizeof(float), rc, &tr));
  COH_TRY(st, twin_make(env, lc * sizeof(float), xc, &tx));
  COH_TRY(st, twin_make(env, lc * sizeof(float), NULL, &ty));
  RUN_BOTH(dev_s, ref_s, coh_mg_smooth27rb(env->dev, c, tAc.d, tr.d, tx.d, ty.d, 1, 1),
           coh_mg_smooth27rb(env->ref, c, tAc.r, tr.r, tx.r, ty.r, 1, 1));
  scale27(c, Ac, xc, rc, scale);
  {
    const size_t n = coh_mg_nodes(c), pad = coh_mg_pad(c);
    for (size_t p = pad; p < pad + n; p++) {
      double asum = 0.0;
      const ptrdiff_t sy = c->n[0], sz = sy * c->n[1];
      for (int t = 0; t < 27; t++) {
        if (t == 13) continue;
        const ptrdiff_t off = (t % 3 - 1) + sy * ((t / 3) % 3 - 1) + sz * (t / 9 - 1);
        asum += t > 13 ? Ac[(size_t)(t - 14) * lc + p]
                       : Ac[(size_t)(12 - t) * lc + (size_t)((ptrdiff_t)p + off)];
      }
      scale[p] /= fabs(Ac[13 * lc + p] - asum);
    }
  }
  COH_TRY(st, compare(env, &ty, scale, "diffusion.mg_smooth27rb", name,
                      "|x-x_ref|_inf / (eps |(|r|+|A||x|)/diag|_inf)", TOL_STENCIL, dev_s, ref_s));
  RUN_BOTH(dev_s, ref_s, coh_mg_residual27(env->dev, c, tAc.d, tr.d, tx.d, ty.d, 0, 1),
           coh_mg_residual27(env->ref, c, tAc.r, tr.r, tx.r, ty.r, 0, 1));
  scale27(c, Ac, xc, rc, scale);
  COH_TRY(st, compare(env, &ty, scale, "diffusion.mg_residual27", name,
                      "|r-r_ref|_inf / (eps |(|r|+|A||x|)|_inf)", TOL_STENCIL, dev_s, ref_s));
cleanup:
  twin_free(&tf);
  twin_free(&tc);
  twin_free(&tA);
  twin_free(&tAc);
  twin_free(&tr);
  twin_free(&tx);
  twin_free(&ty);
  twin_free(&tW);
  twin_free(&tU);
  free(ones);
  free(p1d);
  free(p1r);
  free(U);
  free(xf);
  free(xc);
  free(rc);
  free(Af);
  free(Ac);
  free(Afr);
  free(Acr);
  free(W);
  free(scale);
  return st;
}

/* The x-vectorised set-up kernels from the finest level: the anisotropic grid of the check
 * coarsens z alone at first, so they would run only from 20x14x5. An isotropic 37 x 20 x 19 grid
 * (kappa and mu of the check's first channel, cut out) coarsens every axis at once: 37 x 20 x 19
 * -> 19 x 11 x 10 -> 10 x 6 x 5, with odd axes (all vector), even ones (the last two coarse
 * indices generic), and a row of 19 regular nodes (a full and a partial 16-lane vector). */
static coh_status check_vectorised_setup(check_env *env, const float *kappa, const float *mu) {
  coh_status st = COH_SUCCESS;
  const coh_grid g = {37, 20, 19, 0.1, 0.1, 0.1};
  const coh_grid *big = &env->plan->grid;
  const size_t n = coh_grid_nodes(&g);
  float *k = coh_malloc(n * sizeof *k, "check kappa"), *m = coh_malloc(n * sizeof *m, "check mu");
  coh_diffusion_plan *saved = env->plan, *iso = NULL;
  if (!k || !m) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  size_t p = 0;
  for (int z = 0; z < g.nz; z++)
    for (int y = 0; y < g.ny; y++)
      for (int x = 0; x < g.nx; x++, p++) {
        const size_t q =
            (size_t)(x % big->nx) +
            (size_t)big->nx * ((size_t)(y % big->ny) + (size_t)big->ny * (z % big->nz));
        k[p] = kappa[q];
        m[p] = mu[q];
      }
  COH_TRY(st, coh_diffusion_plan_create(env->ref, &g, 2.6, 1, k, m, &iso));
  env->plan = iso;
  for (int l = 0; l < 2 && l + 1 < iso->levels; l++)
    COH_TRY(st, check_levels(env, l));
cleanup:
  env->plan = saved;
  coh_diffusion_plan_destroy(&iso);
  free(k);
  free(m);
  return st;
}

/* Vector ops, the coarsest solve, the light and output ops. */
static coh_status check_vectors(const check_env *env) {
  coh_status st = COH_SUCCESS;
  const coh_diffusion_plan *pl = env->plan;
  const coh_mg_dims *lc = &pl->level[pl->levels - 1];
  const size_t n = 1003, m = coh_mg_nodes(lc), len = coh_mg_padded(lc);
  twin ta = {0}, tb = {0}, tpart = {0}, td = {0}, tinv = {0}, tr = {0}, tx = {0}, tscalar = {0};
  float *a = random_floats(n, 51, -1.0, 1.0), *b = random_floats(n, 52, -1.0, 1.0);
  float *r = random_level(lc, 53, -1.0, 1.0);
  double *scale = coh_calloc(len > n ? len : n, sizeof *scale, "check scales"),
         *inv = coh_malloc(m * m * sizeof *inv, "check inverse"),
         *xd = coh_calloc(n, sizeof *xd, "check data");
  double dev_s = 0.0, ref_s = 0.0, dot_d = 0.0, dot_r = 0.0;
  if (!a || !b || !r || !scale || !inv || !xd) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, twin_make(env, n * sizeof(float), a, &ta));
  COH_TRY(st, twin_make(env, n * sizeof(float), b, &tb));
  COH_TRY(st, twin_make(env, COH_MG_DOT_ITEMS * sizeof(double), NULL, &tpart));
  if (env->fp64) {
    RUN_BOTH(dev_s, ref_s,
             coh_mg_dot(env->dev, COH_DIFFUSION_DOUBLE, n, ta.d, tb.d, tpart.d, &dot_d, 1),
             coh_mg_dot(env->ref, COH_DIFFUSION_DOUBLE, n, ta.r, tb.r, tpart.r, &dot_r, 1));
    double abs_sum = 0.0;
    for (size_t i = 0; i < n; i++)
      abs_sum += fabs((double)a[i] * b[i]);
    report(env, "diffusion.mg_dot", "1003 values", "|d-d_ref| / (eps sum |x y|)",
           fabs(dot_d - dot_r) / (FLT_EPSILON * abs_sum), TOL_DOUBLE, dev_s, ref_s);
  }
  {
    /* max |x| of two vectors (a and b one after another in a buffer), exact */
    double md[2], mr[2];
    float *ab = coh_malloc(2 * n * sizeof *ab, "check data");
    twin tab = {0};
    if (!ab) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    memcpy(ab, a, n * sizeof *ab);
    memcpy(ab + n, b, n * sizeof *ab);
    st = twin_make(env, 2 * n * sizeof(float), ab, &tab);
    free(ab);
    if (st == COH_SUCCESS) {
      const double t0 = coh_now_seconds();
      st = coh_mg_maxabs(env->dev, n, tab.d, tpart.d, md, 2);
      dev_s = coh_now_seconds() - t0;
    }
    if (st == COH_SUCCESS) {
      const double t0 = coh_now_seconds();
      st = coh_mg_maxabs(env->ref, n, tab.r, tpart.r, mr, 2);
      ref_s = coh_now_seconds() - t0;
    }
    twin_free(&tab);
    if (st != COH_SUCCESS) goto cleanup;
    double truth[2] = {0.0, 0.0};
    for (size_t i = 0; i < n; i++) {
      truth[0] = fmax(truth[0], fabs((double)a[i]));
      truth[1] = fmax(truth[1], fabs((double)b[i]));
    }
    const double e = fmax(fmax(fabs(md[0] - mr[0]), fabs(md[1] - mr[1])),
                          fmax(fabs(md[0] - truth[0]), fabs(md[1] - truth[1])));
    report(env, "diffusion.mg_maxabs", "2 x 1003 values", "|m-m_ref| and |m-max|x|| (exact)", e,
           0.0, dev_s, ref_s);
  }
  {
    const float beta = -0.75f;
    COH_TRY(st, twin_make(env, sizeof beta, &beta, &tscalar));
  }
  RUN_BOTH(dev_s, ref_s, coh_mg_xpby(env->dev, n, ta.d, tscalar.d, tb.d, 1),
           coh_mg_xpby(env->ref, n, ta.r, tscalar.r, tb.r, 1));
  for (size_t i = 0; i < n; i++)
    scale[i] = fabs(a[i]) + 0.75 * fabs(b[i]);
  COH_TRY(st, compare(env, &tb, scale, "diffusion.mg_xpby", "1003 values",
                      "|p-p_ref|_inf / (eps |(|z|+|b p|)|_inf)", TOL_DOUBLE, dev_s, ref_s));
  if (env->fp64) { /* x (double) += alpha p */
    for (size_t i = 0; i < n; i++)
      xd[i] = coh_hash_uniform(54, i);
    COH_TRY(st, twin_make(env, n * sizeof(double), xd, &td));
    {
      const double alpha = 0.3;
      twin_free(&tscalar);
      COH_TRY(st, twin_make(env, sizeof alpha, &alpha, &tscalar));
    }
    RUN_BOTH(dev_s, ref_s,
             coh_mg_axpy_w(env->dev, COH_DIFFUSION_DOUBLE, n, tscalar.d, ta.d, td.d, 1),
             coh_mg_axpy_w(env->ref, COH_DIFFUSION_DOUBLE, n, tscalar.r, ta.r, td.r, 1));
    {
      double *x1 = coh_malloc(n * sizeof *x1, "check"), *x2 = coh_malloc(n * sizeof *x2, "check");
      double worst = 0.0;
      if (!x1 || !x2) st = COH_ERROR_OUT_OF_MEMORY;
      if (st == COH_SUCCESS) st = coh_buffer_read(env->dev, td.d, 0, n * sizeof *x1, x1);
      if (st == COH_SUCCESS) st = coh_buffer_read(env->ref, td.r, 0, n * sizeof *x2, x2);
      for (size_t i = 0; st == COH_SUCCESS && i < n; i++) {
        double e = fabs(x1[i] - x2[i]) / (DBL_EPSILON * (fabs(xd[i]) + 0.3 * fabs(a[i])));
        if (!(e <= worst)) worst = e;
      }
      free(x1);
      free(x2);
      if (st != COH_SUCCESS) goto cleanup;
      report(env, "diffusion.mg_axpy_d", "1003 values", "|x-x_ref|_inf / (eps_double (|x|+|a p|))",
             worst, TOL_DOUBLE, dev_s, ref_s);
    }
  }
  RUN_BOTH(dev_s, ref_s, coh_mg_fill(env->dev, n, ta.d), coh_mg_fill(env->ref, n, ta.r));
  for (size_t i = 0; i < n; i++)
    scale[i] = 1.0;
  COH_TRY(st, compare(env, &ta, scale, "diffusion.mg_fill", "1003 values", "|x-0|_inf / eps", 0.0,
                      dev_s, ref_s));

  /* Layout conversions of the buffer form: exact copies and conversions. */
  {
    const coh_mg_dims *l0 = &pl->level[0];
    const size_t n0 = coh_mg_nodes(l0), len0 = coh_mg_padded(l0);
    twin tin = {0}, tpf = {0}, tpd = {0}, tout = {0};
    float *in = random_floats(n0, 55, -1.0, 1.0);
    double *sc = coh_calloc(len0, sizeof *sc, "check scales");
    if (!in || !sc) st = COH_ERROR_OUT_OF_MEMORY;
    if (st == COH_SUCCESS) st = twin_make(env, n0 * sizeof(float), in, &tin);
    if (st == COH_SUCCESS) st = twin_make(env, len0 * sizeof(float), NULL, &tpf);
    if (st == COH_SUCCESS) st = twin_make(env, len0 * sizeof(double), NULL, &tpd);
    if (st == COH_SUCCESS) st = twin_make(env, n0 * sizeof(float), NULL, &tout);
    const int d = env->fp64; /* the double conversions, where the device has fp64 */
    if (st == COH_SUCCESS) {
      double t0 = coh_now_seconds();
      st = coh_mg_pack(env->dev, COH_DIFFUSION_DOUBLE, l0, tin.d, 0, tpf.d, 0, 0, 0, 1.0f);
      if (st == COH_SUCCESS && d)
        st = coh_mg_pack(env->dev, COH_DIFFUSION_DOUBLE, l0, tin.d, 0, tpd.d, 0, 1, 0, 1.0f);
      if (st == COH_SUCCESS && d)
        st = coh_mg_unpack(env->dev, COH_DIFFUSION_DOUBLE, l0, tpd.d, 0, tout.d, 0, 1.0f);
      if (st == COH_SUCCESS) st = coh_ctx_finish(env->dev);
      dev_s = coh_now_seconds() - t0;
      t0 = coh_now_seconds();
      if (st == COH_SUCCESS)
        st = coh_mg_pack(env->ref, COH_DIFFUSION_DOUBLE, l0, tin.r, 0, tpf.r, 0, 0, 0, 1.0f);
      if (st == COH_SUCCESS && d)
        st = coh_mg_pack(env->ref, COH_DIFFUSION_DOUBLE, l0, tin.r, 0, tpd.r, 0, 1, 0, 1.0f);
      if (st == COH_SUCCESS && d)
        st = coh_mg_unpack(env->ref, COH_DIFFUSION_DOUBLE, l0, tpd.r, 0, tout.r, 0, 1.0f);
      ref_s = coh_now_seconds() - t0;
    }
    for (size_t i = 0; i < len0 && sc; i++)
      sc[i] = 1.0;
    if (st == COH_SUCCESS)
      st = compare(env, &tpf, sc, "diffusion.mg_pack_f", "finest layout", "|y-y_ref|_inf / eps",
                   0.0, dev_s, ref_s);
    if (st == COH_SUCCESS && d)
      st = compare(env, &tout, sc, "diffusion.mg_unpack_d", "after mg_pack_d",
                   "|y-y_ref|_inf / eps", 0.0, dev_s, ref_s);
    if (st == COH_SUCCESS && d) {
      /* and the round trip returns the input exactly */
      float *back = coh_malloc(n0 * sizeof *back, "check");
      if (back && coh_buffer_read(env->dev, tout.d, 0, n0 * sizeof *back, back) == COH_SUCCESS) {
        double worst = 0.0;
        for (size_t i = 0; i < n0; i++)
          worst = fmax(worst, fabs((double)back[i] - in[i]));
        report(env, "diffusion.mg_unpack_d", "round trip equals the input", "|y-x|_inf / eps",
               worst / FLT_EPSILON, 0.0, dev_s, ref_s);
      }
      free(back);
    }
    twin_free(&tin);
    twin_free(&tpf);
    twin_free(&tpd);
    twin_free(&tout);
    free(in);
    free(sc);
    if (st != COH_SUCCESS) goto cleanup;
  }

  /* The coarsest solve with the reference plan's inverse. */
  if (!env->fp64) goto cleanup;
  COH_TRY(st, coh_buffer_read(env->ref, pl->channel[0].inverse, 0, m * m * sizeof *inv, inv));
  COH_TRY(st, twin_make(env, m * m * sizeof *inv, inv, &tinv));
  COH_TRY(st, twin_make(env, len * sizeof(float), r, &tr));
  COH_TRY(st, twin_make(env, len * sizeof(float), NULL, &tx));
  RUN_BOTH(dev_s, ref_s, coh_mg_coarsest(env->dev, COH_DIFFUSION_DOUBLE, lc, tinv.d, tr.d, tx.d, 1),
           coh_mg_coarsest(env->ref, COH_DIFFUSION_DOUBLE, lc, tinv.r, tr.r, tx.r, 1));
  {
    const size_t pad = coh_mg_pad(lc);
    for (size_t i = 0; i < len; i++)
      scale[i] = 0.0;
    for (size_t i = 0; i < m; i++) {
      double s = 0.0;
      for (size_t q = 0; q < m; q++)
        s += fabs(inv[i * m + q]) * fabs(r[pad + q]);
      scale[pad + i] = s;
    }
  }
  COH_TRY(st, compare(env, &tx, scale, "diffusion.mg_coarsest", "dense inverse",
                      "|x-x_ref|_inf / (eps |(|A^-1||r|)|_inf)", TOL_DOUBLE, dev_s, ref_s));
cleanup:
  twin_free(&ta);
  twin_free(&tb);
  twin_free(&tpart);
  twin_free(&tscalar);
  twin_free(&td);
  twin_free(&tinv);
  twin_free(&tr);
  twin_free(&tx);
  free(a);
  free(b);
  free(r);
  free(scale);
  free(inv);
  free(xd);
  return st;
}

/* |x - y|_inf / (FF_EPS max scale) over n doubles (NaN anywhere gives NaN). */
static double normwise_ff(const double *x, const double *y, const double *scale, size_t n) {
  double diff = 0.0, s = 0.0;
  for (size_t i = 0; i < n; i++) {
    const double e = fabs(x[i] - y[i]);
    if (isnan(e)) return NAN;
    diff = fmax(diff, e);
    s = fmax(s, scale[i]);
  }
  return diff == 0.0 ? 0.0 : diff / (FF_EPS * (s > 0.0 ? s : 1.0));
}

/* A float-float twin's values hi + lo (planes of `len` floats) on each back end, as doubles. */
static coh_status read_ff(const check_env *env, const twin *t, size_t len, double *dev,
                          double *ref) {
  float *d = NULL, *r = NULL;
  coh_status st = twin_read(env, t, &d, &r);
  for (size_t i = 0; st == COH_SUCCESS && i < len; i++) {
    dev[i] = (double)d[i] + (double)d[len + i];
    ref[i] = (double)r[i] + (double)r[len + i];
  }
  free(d);
  free(r);
  return st;
}

/* The float-float ops (devices without fp64; kernels/diffusion_mg_ff.cl) against their double
 * twins: the float excess, the residual of a float-float iterate where b nearly equals A x (so
 * that only the wide arithmetic resolves r), x += alpha p, the dot product, the float coarsest
 * solve and the layout conversions. */
static coh_status check_float_float(const check_env *env, const float *kappa, const float *mu) {
  const coh_diffusion_precision FF = COH_DIFFUSION_FLOAT_FLOAT;
  coh_status st = COH_SUCCESS;
  const coh_diffusion_plan *pl = env->plan;
  const coh_mg_dims *l0 = &pl->level[0], *lc = &pl->level[pl->levels - 1];
  const size_t n = coh_mg_nodes(l0), len = coh_mg_padded(l0), pad = coh_mg_pad(l0);
  const size_t m = coh_mg_nodes(lc), lenc = coh_mg_padded(lc), padc = coh_mg_pad(lc);
  const size_t nv = 1003;
  twin tK = {0}, tb = {0}, tx = {0}, tr = {0}, tp = {0}, tpart = {0}, tinv = {0}, trc = {0},
       txc = {0}, tin = {0}, tout = {0};
  float *K = coh_calloc(2 * len, sizeof *K, "check stencil"), *L = NULL,
        *x = coh_calloc(2 * len, sizeof *x, "check iterate"), *b = NULL, *rd = NULL, *rr = NULL,
        *a = random_floats(nv, 151, -1.0, 1.0), *c = random_floats(nv, 152, -1.0, 1.0),
        *invf = coh_malloc(m * m * sizeof *invf, "check inverse"),
        *rc = random_level(lc, 153, -1.0, 1.0), *in = random_floats(n, 154, -1.0, 1.0);
  double *scale = coh_calloc(4 * len, sizeof *scale, "check scales"),
         *inv = coh_malloc(m * m * sizeof *inv, "check inverse"),
         *vd = coh_malloc(2 * len * sizeof *vd, "check values"), *vr = NULL;
  double dev_s = 0.0, ref_s = 0.0;
  char name[64];
  snprintf(name, sizeof name, "%dx%dx%d float-float", l0->n[0], l0->n[1], l0->n[2]);
  if (!K || !x || !a || !c || !invf || !rc || !in || !scale || !inv || !vd) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  vr = vd + len;
  /* The float excess (its twin does the same float operations). */
  memcpy(K + pad, kappa, n * sizeof *K);
  memcpy(K + len + pad, mu, n * sizeof *K);
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), K, &tK));
  RUN_BOTH(dev_s, ref_s, coh_mg_excess(env->dev, FF, &pl->params, tK.d),
           coh_mg_excess(env->ref, FF, &pl->params, tK.r));
  COH_TRY(st, twin_read(env, &tK, &rd, &rr));
  for (size_t i = 0; i < 2 * len; i++)
    scale[i] = fabs(rr[i]);
  report(env, "diffusion.mg_excess_f", name, "|K-K_ref|_inf / (eps |K|_inf)",
         normwise(rd, rr, scale, 2 * len), TOL_DOUBLE, dev_s, ref_s);
  free(rd);
  free(rr);
  rd = rr = NULL;
  twin_free(&tK);

  /* The residual: x = hi + lo, b = A x rounded to float (so r is of the order of float rounding
   * and the float-float arithmetic must resolve it). */
  free(K);
  K = NULL;
  COH_TRY(st, read_finest(env, &K));
  COH_TRY(st, read_links(env, &L));
  for (size_t i = pad; i < pad + n; i++) {
    x[i] = (float)(2.0 * coh_hash_uniform(155, i) - 1.0);
    x[len + i] = (float)((double)x[i] * 4e-8 * (coh_hash_uniform(156, i) - 0.5));
  }
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), K, &tK));
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), x, &tx));
  COH_TRY(st, twin_make(env, len * sizeof(float), NULL, &tb));
  COH_TRY(st, twin_make(env, len * sizeof(float), NULL, &tr));
  COH_TRY(st, coh_mg_residual7w(env->ref, FF, &pl->params, tK.r, tb.r, tx.r, tr.r, 1)); /* -A x */
  b = coh_malloc(len * sizeof *b, "check rhs");
  if (!b) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, coh_buffer_read(env->ref, tr.r, 0, len * sizeof *b, b));
  for (size_t i = 0; i < len; i++)
    b[i] = -b[i];
  twin_free(&tb);
  COH_TRY(st, twin_make(env, len * sizeof(float), b, &tb));
  RUN_BOTH(dev_s, ref_s, coh_mg_residual7w(env->dev, FF, &pl->params, tK.d, tb.d, tx.d, tr.d, 1),
           coh_mg_residual7w(env->ref, FF, &pl->params, tK.r, tb.r, tx.r, tr.r, 1));
  COH_TRY(st, twin_read(env, &tr, &rd, &rr));
  scale7(l0, L, x, b, scale);
  {
    double worst = 0.0, smax = 0.0, rmax = 0.0;
    for (size_t i = 0; i < len; i++) {
      const double e = fabs((double)rd[i] - (double)rr[i]);
      worst = isnan(e) || isnan(worst) ? NAN : fmax(worst, e);
      smax = fmax(smax, scale[i]);
      rmax = fmax(rmax, fabs((double)rr[i]));
    }
    char c2[96];
    snprintf(c2, sizeof c2, "%s, b ~ A x (|r|/|A||x| = %.1e)", name, rmax / smax);
    report(env, "diffusion.mg_residual7ff", c2, "|r-r_double|_inf / (eps_ff |(|b|+|A||x|)|_inf)",
           worst / (FF_EPS * smax), TOL_FF_SUM, dev_s, ref_s);
  }

  /* x += alpha p over the padded finest buffer (alpha not a float). */
  COH_TRY(st, twin_make(env, len * sizeof(float), b, &tp));
  {
    const float alpha[2] = {0.3f, (float)((0.3 + 1e-9) - (double)0.3f)}; /* hi + lo */
    COH_TRY(st, twin_make(env, sizeof alpha, alpha, &tpart));
  }
  RUN_BOTH(dev_s, ref_s, coh_mg_axpy_w(env->dev, FF, len, tpart.d, tp.d, tx.d, 1),
           coh_mg_axpy_w(env->ref, FF, len, tpart.r, tp.r, tx.r, 1));
  COH_TRY(st, read_ff(env, &tx, len, vd, vr));
  for (size_t i = 0; i < len; i++)
    scale[i] = fabs((double)x[i]) + 0.3 * fabs((double)b[i]);
  report(env, "diffusion.mg_axpy_ff", name, "|x-x_double|_inf / (eps_ff |(|x|+|a p|)|_inf)",
         normwise_ff(vd, vr, scale, len), TOL_FF_AXPY, dev_s, ref_s);

  /* The dot product, partial sums as float pairs. */
  twin_free(&tb);
  twin_free(&tp);
  COH_TRY(st, twin_make(env, nv * sizeof(float), a, &tb));
  COH_TRY(st, twin_make(env, nv * sizeof(float), c, &tp));
  twin_free(&tpart);
  COH_TRY(st, twin_make(env, COH_MG_DOT_ITEMS * sizeof(double), NULL, &tpart));
  {
    double dot_d = 0.0, dot_r = 0.0, abs_sum = 0.0;
    RUN_BOTH(dev_s, ref_s, coh_mg_dot(env->dev, FF, nv, tb.d, tp.d, tpart.d, &dot_d, 1),
             coh_mg_dot(env->ref, FF, nv, tb.r, tp.r, tpart.r, &dot_r, 1));
    for (size_t i = 0; i < nv; i++)
      abs_sum += fabs((double)a[i] * c[i]);
    report(env, "diffusion.mg_dot_ff", "1003 values", "|d-d_double| / (eps_ff sum |x y|)",
           fabs(dot_d - dot_r) / (FF_EPS * abs_sum), TOL_FF_SUM, dev_s, ref_s);
  }

  /* The coarsest solve with the reference plan's inverse rounded to float. */
  COH_TRY(st, coh_buffer_read(env->ref, pl->channel[0].inverse, 0, m * m * sizeof *inv, inv));
  for (size_t i = 0; i < m * m; i++)
    invf[i] = (float)inv[i];
  COH_TRY(st, twin_make(env, m * m * sizeof *invf, invf, &tinv));
  COH_TRY(st, twin_make(env, lenc * sizeof(float), rc, &trc));
  COH_TRY(st, twin_make(env, lenc * sizeof(float), NULL, &txc));
  RUN_BOTH(dev_s, ref_s, coh_mg_coarsest(env->dev, FF, lc, tinv.d, trc.d, txc.d, 1),
           coh_mg_coarsest(env->ref, FF, lc, tinv.r, trc.r, txc.r, 1));
  memset(scale, 0, lenc * sizeof *scale);
  for (size_t i = 0; i < m; i++) {
    double sum = 0.0;
    for (size_t q = 0; q < m; q++)
      sum += fabs((double)invf[i * m + q]) * fabs((double)rc[padc + q]);
    scale[padc + i] = sum;
  }
  COH_TRY(st, compare(env, &txc, scale, "diffusion.mg_coarsest_f", "dense inverse in float",
                      "|x-x_double|_inf / (eps |(|A^-1||r|)|_inf)", TOL_DOUBLE, dev_s, ref_s));

  /* Layout conversions: exact, and the round trip returns the input. */
  twin_free(&tx);
  COH_TRY(st, twin_make(env, n * sizeof(float), in, &tin));
  COH_TRY(st, twin_make(env, 2 * len * sizeof(float), NULL, &tx));
  COH_TRY(st, twin_make(env, n * sizeof(float), NULL, &tout));
  RUN_BOTH(dev_s, ref_s, coh_mg_pack(env->dev, FF, l0, tin.d, 0, tx.d, 0, 1, 0, 1.0f),
           coh_mg_pack(env->ref, FF, l0, tin.r, 0, tx.r, 0, 1, 0, 1.0f));
  for (size_t i = 0; i < 2 * len; i++)
    scale[i] = 1.0;
  COH_TRY(st, compare(env, &tx, scale, "diffusion.mg_pack_ff", "finest layout",
                      "|y-y_ref|_inf / eps", 0.0, dev_s, ref_s));
  RUN_BOTH(dev_s, ref_s, coh_mg_unpack(env->dev, FF, l0, tx.d, 0, tout.d, 0, 1.0f),
           coh_mg_unpack(env->ref, FF, l0, tx.r, 0, tout.r, 0, 1.0f));
  free(rd);
  free(rr);
  rd = rr = NULL;
  COH_TRY(st, twin_read(env, &tout, &rd, &rr));
  {
    double worst = 0.0;
    for (size_t i = 0; i < n; i++) {
      const double e = fmax(fabs((double)rd[i] - in[i]), fabs((double)rr[i] - in[i]));
      worst = isnan(e) || isnan(rd[i]) || isnan(rr[i]) || isnan(worst) ? NAN : fmax(worst, e);
    }
    report(env, "diffusion.mg_unpack_ff", "round trip equals the input on both", "|y-x|_inf / eps",
           worst / FLT_EPSILON, 0.0, dev_s, ref_s);
  }
cleanup:
  twin_free(&tK);
  twin_free(&tb);
  twin_free(&tx);
  twin_free(&tr);
  twin_free(&tp);
  twin_free(&tpart);
  twin_free(&tinv);
  twin_free(&trc);
  twin_free(&txc);
  twin_free(&tin);
  twin_free(&tout);
  free(K);
  free(L);
  free(x);
  free(b);
  free(rd);
  free(rr);
  free(a);
  free(c);
  free(invf);
  free(rc);
  free(in);
  free(scale);
  free(inv);
  free(vd);
  return st;
}

static coh_status check_light(const check_env *env) {
  coh_status st = COH_SUCCESS;
  const coh_grid *g = &env->plan->grid;
  const size_t nf = (size_t)g->nx * g->ny, n = coh_grid_nodes(g);
  twin tl = {0}, tb = {0}, tphi = {0}, trad = {0}, texit = {0};
  float *light = random_floats(nf, 61, 0.0, 2.0), *b = random_floats(n, 62, 0.0, 1.0),
        *phi = random_floats(nf, 63, 0.0, 3.0);
  double *scale = coh_calloc(n, sizeof *scale, "check scales");
  double dev_s = 0.0, ref_s = 0.0;
  if (!light || !b || !phi || !scale) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, twin_make(env, nf * sizeof(float), light, &tl));
  COH_TRY(st, twin_make(env, n * sizeof(float), b, &tb));
  RUN_BOTH(
      dev_s, ref_s,
      coh_diffusion_rhs_light_enqueue(env->dev, g, env->plan->C, COH_DIFFUSION_BACK, tl.d, tb.d),
      coh_diffusion_rhs_light_enqueue(env->ref, g, env->plan->C, COH_DIFFUSION_BACK, tl.r, tb.r));
  {
    coh_diffusion_light_coefficients k;
    COH_TRY(st, coh_diffusion_light_scales(env->plan->C, &k));
    for (size_t i = 0; i < n; i++)
      scale[i] =
          fabs(b[i]) + (i >= n - nf ? g->hx * g->hy * fabs(light[i - (n - nf)]) * k.rhs : 0.0);
  }
  COH_TRY(st, compare(env, &tb, scale, "diffusion.rhs_light", "back face",
                      "|b-b_ref|_inf / (eps (|b| + |a_f q/(2C)|))", 8.0, dev_s, ref_s));
  COH_TRY(st, twin_make(env, nf * sizeof(float), phi, &tphi));
  COH_TRY(st, twin_make(env, nf * sizeof(float), NULL, &trad));
  COH_TRY(st, twin_make(env, nf * sizeof(float), NULL, &texit));
  RUN_BOTH(dev_s, ref_s,
           coh_diffusion_face_outputs_enqueue(env->dev, nf, env->plan->C, 0.9, tphi.d, tl.d, trad.d,
                                              texit.d),
           coh_diffusion_face_outputs_enqueue(env->ref, nf, env->plan->C, 0.9, tphi.r, tl.r, trad.r,
                                              texit.r));
  for (size_t i = 0; i < nf; i++)
    scale[i] = fabs(phi[i]) + fabs(light[i]);
  COH_TRY(st, compare(env, &trad, scale, "diffusion.face_outputs", "radiance",
                      "|L-L_ref|_inf / (eps (|phi|+|L_i|))", 8.0, dev_s, ref_s));
  COH_TRY(st, compare(env, &texit, scale, "diffusion.face_outputs", "exitance",
                      "|J-J_ref|_inf / (eps (|phi|+|L_i|))", 8.0, dev_s, ref_s));
cleanup:
  twin_free(&tl);
  twin_free(&tb);
  twin_free(&tphi);
  twin_free(&trad);
  twin_free(&texit);
  free(light);
  free(b);
  free(phi);
  free(scale);
  return st;
}

/* The whole solver on both back ends: 3 channels, front light plus a volume source, PCG and
 * V-cycles; ||phi_dev - phi_ref||_2 / ||phi_ref||_2. */
static coh_status check_solve(const check_env *env, const coh_grid *g, const float *kappa,
                              const float *mu, coh_diffusion_precision precision) {
  coh_status st = COH_SUCCESS;
  coh_diffusion_plan *dplan = NULL;
  const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
  float *b = coh_calloc(3 * n, sizeof *b, "check rhs"), *pd = coh_calloc(3 * n, sizeof *pd, "phi"),
        *pr = coh_calloc(3 * n, sizeof *pr, "phi"), *light = random_floats(nf, 71, 0.0, 1.0);
  coh_diffusion_report rd[3], rr[3];
  if (!b || !pd || !pr || !light) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int c = 0; c < 3; c++)
    COH_TRY(st, coh_diffusion_rhs_light(env->ref, g, env->plan->C, COH_DIFFUSION_FRONT, light,
                                        b + c * n));
  COH_TRY(st, coh_diffusion_rhs_point(g, 0.5 * (g->nx - 1) * g->hx, 0.3 * (g->ny - 1) * g->hy,
                                      0.6 * (g->nz - 1) * g->hz, 0.2, b + n));
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  po.precision = precision;
  COH_TRY(st, coh_diffusion_plan_create_with(env->dev, g, env->plan->C, 3, kappa, mu, &po, &dplan));
  const coh_diffusion_solver solvers[2] = {COH_DIFFUSION_PCG, COH_DIFFUSION_VCYCLE};
  for (int s = 0; s < 2; s++) {
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = solvers[s];
    o.tol = 1e-7;
    double t0 = coh_now_seconds();
    COH_TRY(st, coh_diffusion_plan_solve(dplan, 1, b, pd, &o, rd));
    double t1 = coh_now_seconds();
    COH_TRY(st, coh_diffusion_plan_solve(env->plan, 1, b, pr, &o, rr));
    double t2 = coh_now_seconds();
    double diff = 0.0, norm = 0.0;
    int converged = 1;
    for (size_t i = 0; i < 3 * n; i++) {
      diff += ((double)pd[i] - pr[i]) * ((double)pd[i] - pr[i]);
      norm += (double)pr[i] * pr[i];
    }
    for (int c = 0; c < 3; c++)
      converged &= rd[c].converged && rr[c].converged;
    char name[96];
    snprintf(name, sizeof name, "%dx%dx%d RGB %s%s", g->nx, g->ny, g->nz, s ? "vcycle" : "pcg",
             precision == COH_DIFFUSION_FLOAT_FLOAT ? " float-float" : "");
    report(env, "diffusion.solve", name, "|phi-phi_ref|_2/|phi_ref|_2 (NaN unless both converged)",
           converged ? sqrt(diff / norm) : NAN, TOL_SOLVE, t1 - t0, t2 - t1);
  }
cleanup:
  coh_diffusion_plan_destroy(&dplan);
  free(b);
  free(pd);
  free(pr);
  free(light);
  return st;
}

/* Batched solves (3 right-hand sides per launch, 4 in all) on both back ends: every batched op
 * against its twin's batch loop, end to end; ||phi_dev - phi_ref||_2 / ||phi_ref||_2. */
static coh_status check_solve_batch(const check_env *env, const coh_grid *g, const float *kappa,
                                    const float *mu, coh_diffusion_precision precision) {
  enum { COUNT = 4 };
  coh_status st = COH_SUCCESS;
  coh_diffusion_plan *dplan = NULL, *rplan = NULL;
  const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
  float *b = coh_calloc(COUNT * n, sizeof *b, "check rhs"),
        *pd = coh_calloc(COUNT * n, sizeof *pd, "phi"),
        *pr = coh_calloc(COUNT * n, sizeof *pr, "phi"), *light = NULL;
  coh_diffusion_report rd[COUNT], rr[COUNT];
  if (!b || !pd || !pr) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int r = 0; r < COUNT; r++) {
    light = random_floats(nf, 171 + (uint32_t)r, 0.0, 1.0);
    if (!light) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    COH_TRY(st, coh_diffusion_rhs_light(env->ref, g, env->plan->C, COH_DIFFUSION_FRONT, light,
                                        b + r * n));
    free(light);
    light = NULL;
  }
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  po.precision = precision;
  po.batch = 3;
  COH_TRY(st, coh_diffusion_plan_create_with(env->dev, g, env->plan->C, 1, kappa, mu, &po, &dplan));
  COH_TRY(st, coh_diffusion_plan_create_with(env->ref, g, env->plan->C, 1, kappa, mu, &po, &rplan));
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  o.tol = 1e-7;
  const double t0 = coh_now_seconds();
  COH_TRY(st, coh_diffusion_plan_solve(dplan, COUNT, b, pd, &o, rd));
  const double t1 = coh_now_seconds();
  COH_TRY(st, coh_diffusion_plan_solve(rplan, COUNT, b, pr, &o, rr));
  const double t2 = coh_now_seconds();
  double diff = 0.0, norm = 0.0;
  int converged = 1;
  for (size_t i = 0; i < COUNT * n; i++) {
    diff += ((double)pd[i] - pr[i]) * ((double)pd[i] - pr[i]);
    norm += (double)pr[i] * pr[i];
  }
  for (int r = 0; r < COUNT; r++)
    converged &= rd[r].converged && rr[r].converged;
  char name[96];
  snprintf(name, sizeof name, "%dx%dx%d, 4 rhs in batches of 3%s", g->nx, g->ny, g->nz,
           precision == COH_DIFFUSION_FLOAT_FLOAT ? " float-float" : "");
  report(env, "diffusion.solve", name, "|phi-phi_ref|_2/|phi_ref|_2 (NaN unless both converged)",
         converged ? sqrt(diff / norm) : NAN, TOL_SOLVE, t1 - t0, t2 - t1);
cleanup:
  coh_diffusion_plan_destroy(&dplan);
  coh_diffusion_plan_destroy(&rplan);
  free(b);
  free(pd);
  free(pr);
  free(light);
  return st;
}

coh_status coh_diffusion_multigrid_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                         void *user, int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion multigrid check: device, reference and failures must not be NULL");
  /* Without fp64 on the device the double ops are skipped; the float ops, the float-float ops and
   * a float-float solve (against the reference's double one) still run. */
  const int fp64 = coh_ctx_device(device)->fp64;
  coh_status st = COH_SUCCESS;
  /* 20 x 14 x 17: even sizes (the odd last node; the x-vectorized transfers) and an odd one,
   * anisotropic spacing (z alone is coarsened twice, then all axes: 20x14x5 -> 11x8x3 has
   * interior nodes in every axis), a 1:100 kappa jump, 5 levels. */
  const coh_grid g = {20, 14, 17, 0.3, 0.25, 0.08};
  const size_t n = coh_grid_nodes(&g);
  float *kappa = coh_malloc(3 * n * sizeof *kappa, "check kappa"),
        *mu = coh_malloc(3 * n * sizeof *mu, "check mu");
  check_env env = {device, reference, NULL, sink, user, failures, fp64};
  if (!kappa || !mu) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int c = 0; c < 3; c++) {
    size_t p = 0;
    for (int k = 0; k < g.nz; k++)
      for (int j = 0; j < g.ny; j++)
        for (int i = 0; i < g.nx; i++, p++) {
          const double sa = 0.01 + 0.3 * coh_hash_uniform(81 + c, p),
                       ss = 0.5 + 4.0 * coh_hash_uniform(91 + c, p);
          const double jump = (i > 10 && j < 7) ? 100.0 : 1.0;
          kappa[c * n + p] = (float)(1.0 / (3.0 * (sa + ss * jump)));
          mu[c * n + p] = (float)sa;
        }
  }
  COH_TRY(st, coh_diffusion_plan_create(reference, &g, 2.6, 3, kappa, mu, &env.plan));
  COH_TRY(st, check_finest(&env, kappa, mu));
  for (int l = 0; l + 1 < env.plan->levels; l++)
    COH_TRY(st, check_levels(&env, l));
  COH_TRY(st, check_vectorised_setup(&env, kappa, mu));
  COH_TRY(st, check_vectors(&env));
  COH_TRY(st, check_float_float(&env, kappa, mu));
  COH_TRY(st, check_light(&env));
  if (fp64) COH_TRY(st, check_solve(&env, &g, kappa, mu, COH_DIFFUSION_DOUBLE));
  COH_TRY(st, check_solve(&env, &g, kappa, mu, COH_DIFFUSION_FLOAT_FLOAT));
  if (fp64) COH_TRY(st, check_solve_batch(&env, &g, kappa, mu, COH_DIFFUSION_DOUBLE));
  COH_TRY(st, check_solve_batch(&env, &g, kappa, mu, COH_DIFFUSION_FLOAT_FLOAT));
cleanup:
  if (st != COH_SUCCESS) coh_fail_context(st, "diffusion multigrid check");
  coh_diffusion_plan_destroy(&env.plan);
  free(kappa);
  free(mu);
  return st;
}
