/* cpu-ref twins of kernels/diffusion_mg.cl, diffusion_mg_fine.cl and diffusion_mg_ff.cl: the same
 * arguments and padded layouts, the same arithmetic in double (float results rounded once at the
 * end; the finest links in the kernels' float operations), with plain bounds checks where the
 * kernels rely on pads. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "diffusion/multigrid_internal.h"

static double half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

/* The batch of a level kernel's launch: its z range covers nz * m (kernels' COH_MG_BATCH). */
static int batch_of(const coh_range *range, int nz) { return (int)(range->global[2] / (size_t)nz); }

int coh_mg_fine_of_ref(int I, int n, int coarsen) {
  return coarsen ? (2 * I < n - 1 ? 2 * I : n - 1) : I;
}

int coh_mg_regular_count(int n, int m, int coarsen) { return coarsen ? ((n & 1) ? m : m - 2) : 0; }

int coh_mg_axis_state_ref(int I, int a, int n, int coarsen) {
  if (a == 0) return 1;
  const int i = coh_mg_fine_of_ref(I, n, coarsen) + a;
  return (coarsen && i >= 0 && i < n - 1 && (i & 1)) ? 2 : 0;
}

void coh_mg_parents_ref(int i, int n, int coarsen, int *lo, int *hi, int *a_lo, int *a_hi) {
  if (!coarsen) {
    *lo = *hi = i;
    *a_lo = *a_hi = 0;
  } else if ((i & 1) == 0 || i == n - 1) {
    *lo = *hi = (i + 1) / 2;
    *a_lo = *a_hi = 0;
  } else {
    *lo = i / 2;
    *hi = *lo + 1;
    *a_lo = 1;
    *a_hi = -1;
  }
}

/* The finest level's sizes, float spacing and padded strides from the kernels' (nx, ny, nz, hx, hy,
 * hz) arguments at args[first]. */
typedef struct finest {
  int n[3];
  float h[3];
  size_t stride[3], pad, plane;
} finest;

static finest finest_of(const coh_arg *args, int first) {
  finest f;
  for (int a = 0; a < 3; a++) {
    f.n[a] = args[first + a].v.i32;
    f.h[a] = args[first + 3 + a].v.f32;
  }
  f.stride[0] = 1;
  f.stride[1] = (size_t)f.n[0];
  f.stride[2] = (size_t)f.n[0] * (size_t)f.n[1];
  f.pad = coh_mg_pad_of(f.n[0], f.n[1]);
  f.plane = f.stride[2] * (size_t)f.n[2] + 2 * f.pad;
  return f;
}

/* The link from node `at` (padded index p) to its + neighbour along axis a, 0 without one: the
 * float operations of the kernels' coh_mg_link1 (kernels/diffusion_mg_common.cl), in the same
 * order, so the same float. */
static float link_ref(const finest *f, const float *K, const int at[3], size_t p, int a) {
  if (at[a] + 1 >= f->n[a]) return 0.0f;
  float w[3];
  for (int b = 0; b < 3; b++)
    w[b] = (at[b] == 0 || at[b] == f->n[b] - 1) ? 0.5f : 1.0f;
  const float *h = f->h;
  const float factor = a == 0   ? h[1] * h[2] / h[0] * (w[1] * w[2])
                       : a == 1 ? h[0] * h[2] / h[1] * (w[0] * w[2])
                                : h[0] * h[1] / h[2] * (w[0] * w[1]);
  const float ka = K[p], kb = K[p + f->stride[a]], s = ka + kb;
  return s > 0.0f ? factor * (2.0f * (ka * kb) / s) : 0.0f;
}

coh_status coh_mg_excess_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  float *K = coh_ref_ptr(args[0]);
  const finest f = finest_of(args, 1);
  const double inv_2c = args[7].v.f32;
  size_t p = f.pad;
  for (int k = 0; k < f.n[2]; k++)
    for (int j = 0; j < f.n[1]; j++)
      for (int i = 0; i < f.n[0]; i++, p++) {
        const double ex = (double)f.h[0] * half(i, f.n[0]), ey = (double)f.h[1] * half(j, f.n[1]),
                     ez = (double)f.h[2] * half(k, f.n[2]);
        double face = 0.0;
        face += (i == 0 ? ey * ez : 0.0) + (i == f.n[0] - 1 ? ey * ez : 0.0);
        face += (j == 0 ? ex * ez : 0.0) + (j == f.n[1] - 1 ? ex * ez : 0.0);
        face += (k == 0 ? ex * ey : 0.0) + (k == f.n[2] - 1 ? ex * ey : 0.0);
        K[f.plane + p] = (float)(face * inv_2c + (double)K[f.plane + p] * (ex * ey * ez));
      }
  return COH_SUCCESS;
}

/* The float excess of kernels/diffusion_mg_ff.cl (float-float plans), in its float operations and
 * order (no contraction on either side), so the same floats. */
coh_status coh_mg_excess_f_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  float *K = coh_ref_ptr(args[0]);
  const finest f = finest_of(args, 1);
  const float inv_2c = args[7].v.f32;
  size_t p = f.pad;
  for (int k = 0; k < f.n[2]; k++)
    for (int j = 0; j < f.n[1]; j++)
      for (int i = 0; i < f.n[0]; i++, p++) {
        const float ex = f.h[0] * (float)half(i, f.n[0]), ey = f.h[1] * (float)half(j, f.n[1]),
                    ez = f.h[2] * (float)half(k, f.n[2]);
        float face = 0.0f;
        face += (i == 0 ? ey * ez : 0.0f) + (i == f.n[0] - 1 ? ey * ez : 0.0f);
        face += (j == 0 ? ex * ez : 0.0f) + (j == f.n[1] - 1 ? ex * ez : 0.0f);
        face += (k == 0 ? ex * ey : 0.0f) + (k == f.n[2] - 1 ? ex * ey : 0.0f);
        const float vol = ex * ey * ez, a = face * inv_2c, b = K[f.plane + p] * vol;
        K[f.plane + p] = a + b;
      }
  return COH_SUCCESS;
}

/* The 3 padded link planes of coh_mg_links from K into L (the volume; pads untouched). */
static void links_fill(const finest *f, const float *K, float *L) {
  size_t p = f->pad;
  for (int k = 0; k < f->n[2]; k++)
    for (int j = 0; j < f->n[1]; j++)
      for (int i = 0; i < f->n[0]; i++, p++) {
        const int at[3] = {i, j, k};
        for (int a = 0; a < 3; a++)
          L[a * f->plane + p] = link_ref(f, K, at, p, a);
      }
}

coh_status coh_mg_links_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *K = coh_ref_ptr(args[0]);
  float *L = coh_ref_ptr(args[1]);
  const finest f = finest_of(args, 2);
  links_fill(&f, K, L);
  for (size_t p = f.pad; p < f.pad + f.stride[2] * (size_t)f.n[2]; p++)
    L[3 * f.plane + p] = K[f.plane + p];
  return COH_SUCCESS;
}

/* The twins of the stencil kernels evaluate the links once per node into a temporary of 3 such
 * planes (zero pads), the values the kernels compute where they use them. */
static float *links_temp(const finest *f, const float *K) {
  float *L = coh_malloc(3 * f->plane * sizeof *L, "the cpu-ref links");
  if (!L) return NULL;
  const size_t end = f->pad + f->stride[2] * (size_t)f->n[2];
  for (int a = 0; a < 3; a++) {
    float *plane = L + (size_t)a * f->plane;
    memset(plane, 0, f->pad * sizeof *L);
    memset(plane + end, 0, (f->plane - end) * sizeof *L);
  }
  links_fill(f, K, L);
  return L;
}

/* The finest row at padded index p: link sum, sum g x_q and the flux sum g (x_p - x_q), x as
 * float or double. Reads stay inside the padded buffers, like the kernels'. */
typedef struct row7 {
  double gsum, off, flux, excess;
} row7;

static row7 row7_at(const finest *f, const float *L, const float *K, const float *xf,
                    const double *xd, size_t p) {
  const size_t sy = f->stride[1], sz = f->stride[2], plane = f->plane;
  const float *lx = L, *ly = L + plane, *lz = L + 2 * plane, *ex = K + plane;
  const double g[6] = {lx[p - 1], lx[p], ly[p - sy], ly[p], lz[p - sz], lz[p]};
  const size_t q[6] = {p - 1, p + 1, p - sy, p + sy, p - sz, p + sz};
  const double xp = xf ? (double)xf[p] : xd[p];
  row7 r = {0.0, 0.0, 0.0, ex[p]};
  for (int m = 0; m < 6; m++) {
    const double xq = xf ? (double)xf[q[m]] : xd[q[m]];
    r.gsum += g[m];
    r.off += g[m] * xq;
    r.flux += g[m] * (xp - xq);
  }
  return r;
}

coh_status coh_mg_smooth7_ref(const coh_arg *args, const coh_range *range) {
  const finest f = finest_of(args, 3);
  (void)range;
  const int colour = args[9].v.i32, m = args[10].v.i32;
  const float *K = coh_ref_ptr(args[0]);
  float *L = links_temp(&f, K);
  if (!L) return COH_ERROR_OUT_OF_MEMORY;
  for (int rhs = 0; rhs < m; rhs++) {
    const float *b = (const float *)coh_ref_ptr(args[1]) + rhs * f.plane;
    float *x = (float *)coh_ref_ptr(args[2]) + rhs * f.plane;
    for (int k = 0; k < f.n[2]; k++)
      for (int j = 0; j < f.n[1]; j++)
        for (int i = (j + k + colour) & 1; i < f.n[0]; i += 2) {
          const size_t p = f.pad + (size_t)i + f.stride[1] * (size_t)j + f.stride[2] * (size_t)k;
          const row7 r = row7_at(&f, L, K, x, NULL, p);
          x[p] = (float)(((double)b[p] + r.off) / (r.gsum + r.excess));
        }
  }
  free(L);
  return COH_SUCCESS;
}

coh_status coh_mg_residual7f_ref(const coh_arg *args, const coh_range *range) {
  const finest f = finest_of(args, 4);
  (void)range;
  const int apply = args[10].v.i32, m = args[11].v.i32;
  const float *K = coh_ref_ptr(args[0]);
  float *L = links_temp(&f, K);
  if (!L) return COH_ERROR_OUT_OF_MEMORY;
  for (int rhs = 0; rhs < m; rhs++) {
    const float *r = (const float *)coh_ref_ptr(args[1]) + rhs * f.plane,
                *x = (const float *)coh_ref_ptr(args[2]) + rhs * f.plane;
    float *out = (float *)coh_ref_ptr(args[3]) + rhs * f.plane;
    for (size_t p = f.pad; p < f.pad + f.stride[2] * (size_t)f.n[2]; p++) {
      const row7 w = row7_at(&f, L, K, x, NULL, p);
      const double ax = w.flux + w.excess * x[p];
      out[p] = (float)(apply ? ax : (double)r[p] - ax);
    }
  }
  free(L);
  return COH_SUCCESS;
}

/* r = b - A x in double for right-hand side rhs, x its double iterate (the twin of mg_residual7d,
 * and of mg_residual7ff with x = hi + lo). */
static coh_status residual7_double(const coh_arg *args, int rhs, const double *x) {
  const finest f = finest_of(args, 4);
  const float *b = (const float *)coh_ref_ptr(args[1]) + rhs * f.plane;
  float *r = (float *)coh_ref_ptr(args[3]) + rhs * f.plane;
  const float *K = coh_ref_ptr(args[0]);
  float *L = links_temp(&f, K);
  if (!L) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = f.pad; p < f.pad + f.stride[2] * (size_t)f.n[2]; p++) {
    const row7 w = row7_at(&f, L, K, NULL, x, p);
    r[p] = (float)((double)b[p] - (w.flux + w.excess * x[p]));
  }
  free(L);
  return COH_SUCCESS;
}

coh_status coh_mg_residual7d_ref(const coh_arg *args, const coh_range *range) {
  const finest f = finest_of(args, 4);
  coh_status st = COH_SUCCESS;
  (void)range;
  for (int rhs = 0; rhs < args[10].v.i32 && st == COH_SUCCESS; rhs++)
    st = residual7_double(args, rhs, (const double *)coh_ref_ptr(args[2]) + rhs * f.plane);
  return st;
}

coh_status coh_mg_residual7ff_ref(const coh_arg *args, const coh_range *range) {
  const finest f = finest_of(args, 4);
  double *xd = coh_malloc(f.plane * sizeof *xd, "the cpu-ref float-float iterate");
  if (!xd) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  (void)range;
  for (int rhs = 0; rhs < args[10].v.i32 && st == COH_SUCCESS; rhs++) {
    const float *x = (const float *)coh_ref_ptr(args[2]) + 2 * rhs * f.plane;
    for (size_t q = 0; q < f.plane; q++)
      xd[q] = (double)x[q] + (double)x[f.plane + q];
    st = residual7_double(args, rhs, xd);
  }
  free(xd);
  return st;
}

typedef struct transfer {
  int n[3], m[3], c[3];
  size_t padf, padc, planef, planec; /* pads and padded sizes of the fine and coarse levels */
} transfer;

static transfer transfer_of(const coh_arg *args, int first) {
  transfer t;
  for (int a = 0; a < 3; a++) {
    t.n[a] = args[first + a].v.i32;
    t.m[a] = args[first + 3 + a].v.i32;
    t.c[a] = args[first + 6 + a].v.i32;
  }
  t.padf = coh_mg_pad_of(t.n[0], t.n[1]);
  t.padc = coh_mg_pad_of(t.m[0], t.m[1]);
  t.planef = (size_t)t.n[0] * t.n[1] * t.n[2] + 2 * t.padf;
  t.planec = (size_t)t.m[0] * t.m[1] * t.m[2] + 2 * t.padc;
  return t;
}

static int wt(int ax, int ay, int az) { return (ax + 1) + 3 * (ay + 1) + 9 * (az + 1); }

coh_mg_weight coh_mg_weight_of(double w) {
  const double k = nearbyint(w * COH_MG_WEIGHT_ONE); /* the default rounding: half to even */
  return (coh_mg_weight)(k < 0.0 ? 0.0 : k > 255.0 ? 255.0 : k);
}

static double weight_at(const coh_mg_weight *W, size_t i) {
  return (double)W[i] / COH_MG_WEIGHT_ONE;
}

coh_status coh_mg_restrict_ref(const coh_arg *args, const coh_range *range) {
  const coh_mg_weight *W = coh_ref_ptr(args[1]);
  const transfer t = transfer_of(args, 3);
  const size_t padf = t.padf, padc = t.padc, planec = t.planec, planef = t.planef;
  for (int rhs = 0; rhs < batch_of(range, t.m[2]); rhs++) {
    const float *fine = (const float *)coh_ref_ptr(args[0]) + rhs * planef;
    float *coarse = (float *)coh_ref_ptr(args[2]) + rhs * planec;
    size_t q = padc;
    for (int K = 0; K < t.m[2]; K++)
      for (int J = 0; J < t.m[1]; J++)
        for (int I = 0; I < t.m[0]; I++, q++) {
          const int v[3] = {coh_mg_fine_of_ref(I, t.n[0], t.c[0]),
                            coh_mg_fine_of_ref(J, t.n[1], t.c[1]),
                            coh_mg_fine_of_ref(K, t.n[2], t.c[2])};
          double sum = 0.0;
          for (int c = -1; c <= 1; c++)
            for (int b = -1; b <= 1; b++)
              for (int a = -1; a <= 1; a++) {
                const double w = weight_at(W, (size_t)wt(a, b, c) * planec + q);
                if (w == 0.0) continue; /* (the node may lie outside the grid) */
                sum +=
                    w * fine[padf + (size_t)(v[0] + a) +
                             (size_t)t.n[0] * ((size_t)(v[1] + b) + (size_t)t.n[1] * (v[2] + c))];
              }
          coarse[q] = (float)sum;
        }
  }
  return COH_SUCCESS;
}

coh_status coh_mg_prolong_ref(const coh_arg *args, const coh_range *range) {
  const coh_mg_weight *W = coh_ref_ptr(args[1]);
  const transfer t = transfer_of(args, 3);
  const int add = args[12].v.i32;
  const size_t padf = t.padf, padc = t.padc, planec = t.planec, planef = t.planef;
  for (int rhs = 0; rhs < batch_of(range, t.n[2]); rhs++) {
    const float *coarse = (const float *)coh_ref_ptr(args[0]) + rhs * planec;
    float *fine = (float *)coh_ref_ptr(args[2]) + rhs * planef;
    size_t p = padf;
    for (int k = 0; k < t.n[2]; k++)
      for (int j = 0; j < t.n[1]; j++)
        for (int i = 0; i < t.n[0]; i++, p++) {
          int par[3][2], off[3][2];
          const int idx[3] = {i, j, k};
          for (int d = 0; d < 3; d++)
            coh_mg_parents_ref(idx[d], t.n[d], t.c[d], &par[d][0], &par[d][1], &off[d][0],
                               &off[d][1]);
          double v = 0.0;
          for (int c = 0; c < 2; c++)
            for (int b = 0; b < 2; b++)
              for (int a = 0; a < 2; a++) {
                if ((a && par[0][1] == par[0][0]) || (b && par[1][1] == par[1][0]) ||
                    (c && par[2][1] == par[2][0]))
                  continue;
                const size_t q = padc + (size_t)par[0][a] +
                                 (size_t)t.m[0] * ((size_t)par[1][b] + (size_t)t.m[1] * par[2][c]);
                v += weight_at(W, (size_t)wt(off[0][a], off[1][b], off[2][c]) * planec + q) *
                     coarse[q];
              }
          fine[p] = (float)(add ? (double)fine[p] + v : v);
        }
  }
  return COH_SUCCESS;
}

/* Off-diagonal sums of a 27-point row at padded index p (the kernels' COH_MG_ROW27). */
static void row27(const void *A, const float *x, int nx, int ny, int nz, size_t p, double *asum,
                  double *ax) {
  const ptrdiff_t sy = nx, sz = (ptrdiff_t)nx * ny;
  const size_t plane = (size_t)sz * nz + 2 * coh_mg_pad_of(nx, ny);
  double s = 0.0, v = 0.0;
  for (int t = 0; t < 27; t++) {
    if (t == 13) continue;
    const ptrdiff_t off = (t % 3 - 1) + sy * ((t / 3) % 3 - 1) + sz * (t / 9 - 1);
    const double a = t > 13 ? coh_mg_a27(A, plane, t - 14, p)
                            : coh_mg_a27(A, plane, 12 - t, (size_t)((ptrdiff_t)p + off));
    s += a;
    v += a * x[(size_t)((ptrdiff_t)p + off)];
  }
  *asum = s;
  *ax = v;
}

coh_status coh_mg_smooth27rb_ref(const coh_arg *args, const coh_range *range) {
  const void *A = coh_ref_ptr(args[0]);
  const int nx = args[4].v.i32, ny = args[5].v.i32, nz = args[6].v.i32, colour = args[7].v.i32;
  const size_t pad = coh_mg_pad_of(nx, ny), plane = (size_t)nx * ny * nz + 2 * pad;
  for (int rhs = 0; rhs < batch_of(range, nz); rhs++) {
    const float *r = (const float *)coh_ref_ptr(args[1]) + rhs * plane,
                *x = (const float *)coh_ref_ptr(args[2]) + rhs * plane;
    float *y = (float *)coh_ref_ptr(args[3]) + rhs * plane;
    size_t p = pad;
    for (int k = 0; k < nz; k++)
      for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++, p++) {
          if (((i + j + k) & 1) != colour) {
            y[p] = x[p];
            continue;
          }
          double asum, ax;
          row27(A, x, nx, ny, nz, p, &asum, &ax);
          y[p] = (float)(((double)r[p] - ax) / (coh_mg_a27(A, plane, 13, p) - asum));
        }
  }
  return COH_SUCCESS;
}

coh_status coh_mg_residual27_ref(const coh_arg *args, const coh_range *range) {
  const void *A = coh_ref_ptr(args[0]);
  const int nx = args[4].v.i32, ny = args[5].v.i32, nz = args[6].v.i32, apply = args[7].v.i32;
  const size_t pad = coh_mg_pad_of(nx, ny), n = (size_t)nx * ny * nz, plane = n + 2 * pad;
  for (int rhs = 0; rhs < batch_of(range, nz); rhs++) {
    const float *r = (const float *)coh_ref_ptr(args[1]) + rhs * plane,
                *x = (const float *)coh_ref_ptr(args[2]) + rhs * plane;
    float *out = (float *)coh_ref_ptr(args[3]) + rhs * plane;
    for (size_t p = pad; p < pad + n; p++) {
      double asum, ax;
      row27(A, x, nx, ny, nz, p, &asum, &ax);
      const double axp = coh_mg_a27(A, plane, 13, p) * x[p] + (ax - asum * x[p]);
      out[p] = (float)(apply ? axp : (double)r[p] - axp);
    }
  }
  return COH_SUCCESS;
}

coh_status coh_mg_fill_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  float *x = coh_ref_ptr(args[0]);
  for (int q = 0; q < args[1].v.i32; q++)
    x[q] = 0.0f;
  return COH_SUCCESS;
}

coh_status coh_mg_maxabs_ref(const coh_arg *args, const coh_range *range) {
  const float *x = coh_ref_ptr(args[0]);
  float *partial = coh_ref_ptr(args[1]);
  const int n = args[2].v.i32, G = (int)range->global[0], chunk = (n + G - 1) / G;
  for (int rhs = 0; rhs < (int)range->global[1]; rhs++)
    for (int g = 0; g < G; g++) {
      const int begin = g * chunk < n ? g * chunk : n, end = begin + chunk < n ? begin + chunk : n;
      float v = 0.0f;
      for (int q = begin; q < end; q++)
        v = fmaxf(v, fabsf(x[(size_t)rhs * n + q]));
      partial[rhs * G + g] = v;
    }
  return COH_SUCCESS;
}

coh_status coh_mg_xpby_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *z = coh_ref_ptr(args[0]), *betas = coh_ref_ptr(args[2]);
  float *p = coh_ref_ptr(args[1]);
  const int n = args[3].v.i32, m = args[4].v.i32;
  for (int q = 0; q < n * m; q++) {
    const double beta = betas[q / n];
    p[q] = beta == 0.0 ? z[q] : (float)((double)z[q] + beta * (double)p[q]);
  }
  return COH_SUCCESS;
}

coh_status coh_mg_axpy_d_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *p = coh_ref_ptr(args[0]);
  double *x = coh_ref_ptr(args[1]);
  const double *alpha = coh_ref_ptr(args[2]);
  const int n = args[3].v.i32, m = args[4].v.i32;
  for (int q = 0; q < n * m; q++)
    x[q] += alpha[q / n] * (double)p[q];
  return COH_SUCCESS;
}

/* The kernels' partition of a dot product: work item g of G sums a chunk of whole 8-vectors, the
 * first also the tail. */
static double dot_partial(const float *x, const float *y, int n, int g, int G) {
  const int nv = n / 8, chunk = (nv + G - 1) / G;
  const int begin = g * chunk < nv ? g * chunk : nv, end = begin + chunk < nv ? begin + chunk : nv;
  double s = 0.0;
  for (int q = 8 * begin; q < 8 * end; q++)
    s += (double)x[q] * (double)y[q];
  if (g == 0)
    for (int q = 8 * nv; q < n; q++)
      s += (double)x[q] * (double)y[q];
  return s;
}

/* A double as a float-float pair: its float and the rounded rest. */
static void split_ff(double v, float *hi, float *lo) {
  *hi = (float)v;
  *lo = (float)(v - (double)*hi);
}

/* The dot products' partial sums, per right-hand side (range (G, m)): doubles, or (ff) float
 * pairs hi, lo. */
static void dot_partials(const coh_arg *args, const coh_range *range, int ff) {
  const float *x = coh_ref_ptr(args[0]), *y = coh_ref_ptr(args[1]);
  const int G = (int)range->global[0], n = args[3].v.i32;
  for (int rhs = 0; rhs < (int)range->global[1]; rhs++)
    for (int g = 0; g < G; g++) {
      const int at = rhs * G + g;
      const double v = dot_partial(x + (size_t)rhs * n, y + (size_t)rhs * n, n, g, G);
      if (ff) {
        float *partial = coh_ref_ptr(args[2]);
        split_ff(v, &partial[2 * at], &partial[2 * at + 1]);
      } else {
        ((double *)coh_ref_ptr(args[2]))[at] = v;
      }
    }
}

coh_status coh_mg_dot_ref(const coh_arg *args, const coh_range *range) {
  dot_partials(args, range, 0);
  return COH_SUCCESS;
}

coh_status coh_mg_dot_ff_ref(const coh_arg *args, const coh_range *range) {
  dot_partials(args, range, 1);
  return COH_SUCCESS;
}

/* x = A^-1 r on the coarsest level for each right-hand side (range (n, m)), the inverse in
 * double (inv_d) or float (inv_f), the sums in double. */
static void coarsest(const coh_arg *args, const coh_range *range, const double *inv_d,
                     const float *inv_f) {
  const int n = args[3].v.i32, pad = args[4].v.i32;
  for (int rhs = 0; rhs < (int)range->global[1]; rhs++) {
    const float *r = (const float *)coh_ref_ptr(args[1]) + (size_t)rhs * (n + 2 * pad);
    float *x = (float *)coh_ref_ptr(args[2]) + (size_t)rhs * (n + 2 * pad);
    for (int row = 0; row < n; row++) {
      double s = 0.0;
      for (int q = 0; q < n; q++) {
        const size_t at = (size_t)row * (size_t)n + (size_t)q;
        s += (inv_d ? inv_d[at] : (double)inv_f[at]) * (double)r[pad + q];
      }
      x[pad + row] = (float)s;
    }
  }
}

coh_status coh_mg_coarsest_ref(const coh_arg *args, const coh_range *range) {
  coarsest(args, range, coh_ref_ptr(args[0]), NULL);
  return COH_SUCCESS;
}

coh_status coh_mg_coarsest_f_ref(const coh_arg *args, const coh_range *range) {
  coarsest(args, range, NULL, coh_ref_ptr(args[0]));
  return COH_SUCCESS;
}

coh_status coh_mg_pack_f_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *in = (const float *)coh_ref_ptr(args[0]) + args[4].v.i32;
  float *out = (float *)coh_ref_ptr(args[1]) + args[5].v.i32;
  const int n = args[2].v.i32, pad = args[3].v.i32;
  const float scale = args[6].v.f32;
  for (int q = 0; q < n; q++)
    out[pad + q] = in[q] * scale;
  return COH_SUCCESS;
}

coh_status coh_mg_pack_d_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *in = (const float *)coh_ref_ptr(args[0]) + args[5].v.i32;
  double *out = (double *)coh_ref_ptr(args[1]) + args[6].v.i32;
  const int n = args[2].v.i32, pad = args[3].v.i32, zero = args[4].v.i32;
  for (int q = 0; q < n; q++)
    out[pad + q] = zero ? 0.0 : (double)in[q];
  return COH_SUCCESS;
}

coh_status coh_mg_unpack_d_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const double *in = (const double *)coh_ref_ptr(args[0]) + args[4].v.i32;
  float *out = (float *)coh_ref_ptr(args[1]) + args[5].v.i32;
  const int n = args[2].v.i32, pad = args[3].v.i32;
  for (int q = 0; q < n; q++)
    out[q] = (float)in[pad + q];
  return COH_SUCCESS;
}

/* ---- twins of the float-float ops (kernels/diffusion_mg_ff.cl), in double: a float-float
 * value hi + lo is evaluated exactly and the double result split into its float hi and the
 * rounded rest. ---- */

coh_status coh_mg_axpy_ff_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *p = coh_ref_ptr(args[0]), *alpha = coh_ref_ptr(args[2]);
  float *x = coh_ref_ptr(args[1]);
  const int n = args[3].v.i32, m = args[4].v.i32;
  for (int rhs = 0; rhs < m; rhs++) {
    const double a = (double)alpha[2 * rhs] + (double)alpha[2 * rhs + 1];
    float *xr = x + 2 * (size_t)rhs * n;
    const float *pr = p + (size_t)rhs * n;
    for (int q = 0; q < n; q++)
      split_ff((double)xr[q] + (double)xr[n + q] + a * (double)pr[q], &xr[q], &xr[n + q]);
  }
  return COH_SUCCESS;
}

coh_status coh_mg_pack_ff_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *in = (const float *)coh_ref_ptr(args[0]) + args[6].v.i32;
  float *out = (float *)coh_ref_ptr(args[1]) + args[7].v.i32;
  const int n = args[2].v.i32, pad = args[3].v.i32, zero = args[4].v.i32, plane = args[5].v.i32;
  const float scale = args[8].v.f32;
  for (int q = 0; q < n; q++) {
    out[pad + q] = zero ? 0.0f : in[q] * scale;
    out[plane + pad + q] = 0.0f;
  }
  return COH_SUCCESS;
}

coh_status coh_mg_unpack_ff_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *in = (const float *)coh_ref_ptr(args[0]) + args[5].v.i32;
  float *out = (float *)coh_ref_ptr(args[1]) + args[6].v.i32;
  const int n = args[2].v.i32, pad = args[3].v.i32, plane = args[4].v.i32;
  const float scale = args[7].v.f32;
  for (int q = 0; q < n; q++) /* the kernel's float sum, then the exact scaling */
    out[q] = (in[pad + q] + in[plane + pad + q]) * scale;
  return COH_SUCCESS;
}
