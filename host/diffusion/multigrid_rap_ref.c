/* cpu-ref twins of kernels/diffusion_mg_rap.cl (Galerkin coarse operators with the black-box
 * weights W), in double, with the same (offset, step) pair enumeration as the kernels; an entry
 * is rounded to float and then to bfloat16 (the kernels sum in float and round that). */
#include <stddef.h>
#include <stdlib.h>

#include "core/error.h"
#include "diffusion/multigrid_internal.h"

static const int pairs0[7][2] = {{-1, 0}, {-1, 1}, {0, -1}, {0, 0}, {0, 1}, {1, -1}, {1, 0}};
static const int pairs_up[3][2] = {{0, 1}, {1, 0}, {1, 1}};
static const int pairs_down[3][2] = {{0, -1}, {-1, 0}, {-1, -1}};

static int pair_count(int D) { return D == 0 ? 7 : 3; }
static const int *pair(int D, int m) {
  return D == 0 ? pairs0[m] : D > 0 ? pairs_up[m] : pairs_down[m];
}

/* One axis of a coarse node: fine and coarse counts, coarsened, its index, its fine node. */
typedef struct axis {
  int n, nc, c, I, f;
} axis;

static axis axis_make(int n, int nc, int c, int I) {
  axis a = {n, nc, c, I, coh_mg_fine_of_ref(I, n, c)};
  return a;
}

/* The partner offset b of W_{I+D} for the fine node f(I) + m (out of range, 99, when I+D lies
 * outside the coarse grid). */
static int partner(axis ax, int D, int m) {
  if (ax.I + D < 0 || ax.I + D >= ax.nc) return 99;
  return m - (coh_mg_fine_of_ref(ax.I + D, ax.n, ax.c) - ax.f);
}

/* W_J[b] (0 for b outside {-1,0,1}^3). */
static double wget(const coh_mg_weight *W, size_t planec, size_t q, int bx, int by, int bz) {
  if (abs(bx) > 1 || abs(by) > 1 || abs(bz) > 1) return 0.0;
  return (double)W[(size_t)((bx + 1) + 3 * (by + 1) + 9 * (bz + 1)) * planec + q] /
         COH_MG_WEIGHT_ONE;
}

static int inside(int i, int j, int k, int nx, int ny, int nz) {
  return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz;
}

/* A fine level: the finest one's 4 link planes (seven_point) or a 27-point level's 14 planes,
 * padded. */
typedef struct fine_level {
  const void *A; /* the link planes (seven_point) or a coarse stencil */
  int nx, ny, nz, seven_point;
  size_t pad, plane;
} fine_level;

static size_t at(const fine_level *g, int i, int j, int k) {
  return g->pad + (size_t)i + (size_t)g->nx * ((size_t)j + (size_t)g->ny * (size_t)k);
}

/* The +axis link of node (i,j,k) (0 outside the grid, as the pads and boundary links are). */
static double link7(const fine_level *g, int a, int i, int j, int k) {
  if (!inside(i, j, k, g->nx, g->ny, g->nz)) return 0.0;
  return ((const float *)g->A)[(size_t)a * g->plane + at(g, i, j, k)];
}

static double entry7(const fine_level *g, int i, int j, int k, int sx, int sy, int sz) {
  if (!inside(i, j, k, g->nx, g->ny, g->nz)) return 0.0;
  if (sx > 0) return -link7(g, 0, i, j, k);
  if (sx < 0) return -link7(g, 0, i - 1, j, k);
  if (sy > 0) return -link7(g, 1, i, j, k);
  if (sy < 0) return -link7(g, 1, i, j - 1, k);
  if (sz > 0) return -link7(g, 2, i, j, k);
  if (sz < 0) return -link7(g, 2, i, j, k - 1);
  return link7(g, 0, i - 1, j, k) + link7(g, 0, i, j, k) + link7(g, 1, i, j - 1, k) +
         link7(g, 1, i, j, k) + link7(g, 2, i, j, k - 1) + link7(g, 2, i, j, k) +
         ((const float *)g->A)[3 * g->plane + at(g, i, j, k)];
}

static double off27(const fine_level *g, int i, int j, int k, int sx, int sy, int sz) {
  if (!inside(i, j, k, g->nx, g->ny, g->nz) || !inside(i + sx, j + sy, k + sz, g->nx, g->ny, g->nz))
    return 0.0;
  const int t = (sx + 1) + 3 * (sy + 1) + 9 * (sz + 1);
  return t > 13 ? coh_mg_a27(g->A, g->plane, t - 14, at(g, i, j, k))
                : coh_mg_a27(g->A, g->plane, 12 - t, at(g, i + sx, j + sy, k + sz));
}

static double entry27(const fine_level *g, int i, int j, int k, int sx, int sy, int sz) {
  if (sx || sy || sz) return off27(g, i, j, k, sx, sy, sz);
  if (!inside(i, j, k, g->nx, g->ny, g->nz)) return 0.0;
  double off = 0.0;
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++)
        if (dx || dy || dz) off += off27(g, i, j, k, dx, dy, dz);
  return coh_mg_a27(g->A, g->plane, 13, at(g, i, j, k)) - off;
}

static double entry(const fine_level *g, int i, int j, int k, int sx, int sy, int sz) {
  return g->seven_point ? entry7(g, i, j, k, sx, sy, sz) : entry27(g, i, j, k, sx, sy, sz);
}

/* U = A (P 1) at a fine node (0 outside the grid). */
static double rowsum(const fine_level *g, const float *U, int i, int j, int k) {
  if (!inside(i, j, k, g->nx, g->ny, g->nz)) return 0.0;
  return U[at(g, i, j, k)];
}

/* The coarse weights and their layout. */
typedef struct coarse_level {
  const coh_mg_weight *W;
  int m[3];
  size_t pad, plane;
} coarse_level;

static size_t cat(const coarse_level *c, int I, int J, int K) {
  return c->pad + (size_t)I + (size_t)c->m[0] * ((size_t)J + (size_t)c->m[1] * (size_t)K);
}

/* A_c(I, I+D) = sum over the pairs; a 7-point fine level steps along one axis at a time. */
static double rap_sum(const fine_level *g, const coarse_level *cl, axis X, axis Y, axis Z, int Dx,
                      int Dy, int Dz) {
  if (X.I + Dx < 0 || X.I + Dx >= X.nc || Y.I + Dy < 0 || Y.I + Dy >= Y.nc || Z.I + Dz < 0 ||
      Z.I + Dz >= Z.nc)
    return 0.0;
  const size_t q = cat(cl, X.I, Y.I, Z.I), qJ = cat(cl, X.I + Dx, Y.I + Dy, Z.I + Dz);
  double acc = 0.0;
  for (int mz = 0; mz < pair_count(Dz); mz++) {
    const int az = pair(Dz, mz)[0], sz = pair(Dz, mz)[1];
    for (int my = 0; my < pair_count(Dy); my++) {
      const int ay = pair(Dy, my)[0], sy = pair(Dy, my)[1];
      if (g->seven_point && sy && sz) continue;
      for (int mx = 0; mx < pair_count(Dx); mx++) {
        const int ax = pair(Dx, mx)[0], sx = pair(Dx, mx)[1];
        if (g->seven_point && sx && (sy || sz)) continue;
        const double w = wget(cl->W, cl->plane, q, ax, ay, az) *
                         wget(cl->W, cl->plane, qJ, partner(X, Dx, ax + sx),
                              partner(Y, Dy, ay + sy), partner(Z, Dz, az + sz));
        if (w != 0.0) acc += w * entry(g, X.f + ax, Y.f + ay, Z.f + az, sx, sy, sz);
      }
    }
  }
  return acc;
}

/* The coarse nodes in the box lo..hi (exclusive). */
static coh_status rap(const coh_arg *args, int seven_point, const int lo[3], const int hi[3]) {
  const int n[3] = {args[4].v.i32, args[5].v.i32, args[6].v.i32};
  const int m[3] = {args[7].v.i32, args[8].v.i32, args[9].v.i32};
  const int c[3] = {args[10].v.i32, args[11].v.i32, args[12].v.i32};
  fine_level g = {coh_ref_ptr(args[0]),      n[0], n[1], n[2], seven_point,
                  coh_mg_pad_of(n[0], n[1]), 0};
  g.plane = (size_t)n[0] * n[1] * n[2] + 2 * g.pad;
  coarse_level cl = {coh_ref_ptr(args[1]), {m[0], m[1], m[2]}, coh_mg_pad_of(m[0], m[1]), 0};
  cl.plane = (size_t)m[0] * m[1] * m[2] + 2 * cl.pad;
  const float *U = coh_ref_ptr(args[2]);
  void *Ac = coh_ref_ptr(args[3]);
  for (int K = lo[2]; K < hi[2]; K++)
    for (int J = lo[1]; J < hi[1]; J++)
      for (int I = lo[0]; I < hi[0]; I++) {
        const size_t q = cat(&cl, I, J, K);
        const axis X = axis_make(n[0], m[0], c[0], I), Y = axis_make(n[1], m[1], c[1], J),
                   Z = axis_make(n[2], m[2], c[2], K);
        for (int t = 14; t < 27; t++)
          coh_mg_a27_set(Ac, cl.plane, t - 14, q,
                         rap_sum(&g, &cl, X, Y, Z, t % 3 - 1, (t / 3) % 3 - 1, t / 9 - 1));
        double sum = 0.0;
        for (int cz = -1; cz <= 1; cz++)
          for (int cy = -1; cy <= 1; cy++)
            for (int cx = -1; cx <= 1; cx++) {
              const double w = wget(cl.W, cl.plane, q, cx, cy, cz);
              if (w != 0.0) sum += w * rowsum(&g, U, X.f + cx, Y.f + cy, Z.f + cz);
            }
        coh_mg_a27_set(Ac, cl.plane, 13, q, sum);
      }
  return COH_SUCCESS;
}

/* The generic ops take a box of coarse nodes (args 13..18), the vector ops the regular nodes. */
static coh_status rap_box(const coh_arg *args, int seven_point) {
  const int lo[3] = {args[13].v.i32, args[14].v.i32, args[15].v.i32},
            hi[3] = {args[16].v.i32, args[17].v.i32, args[18].v.i32};
  return rap(args, seven_point, lo, hi);
}

static coh_status rap_regular(const coh_arg *args, int seven_point) {
  const int lo[3] = {0, 0, 0};
  const int hi[3] = {coh_mg_regular_count(args[4].v.i32, args[7].v.i32, args[10].v.i32),
                     args[8].v.i32, args[9].v.i32};
  return rap(args, seven_point, lo, hi);
}

coh_status coh_mg_rap7_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return rap_box(args, 1);
}

coh_status coh_mg_rap27_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return rap_box(args, 0);
}

coh_status coh_mg_rap7v_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return rap_regular(args, 1);
}

coh_status coh_mg_rap27v_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return rap_regular(args, 0);
}
