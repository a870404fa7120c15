/* cpu-ref twins of the interpolation kernels of kernels/diffusion_mg_rap.cl (black-box weights,
 * tools/gen_mg_rap.py has the definition), in double, with the kernels' order of evaluation. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#include "core/error.h"
#include "diffusion/multigrid_internal.h"

/* The kernels' COH_MG_MIN_COUPLING (kernels/diffusion_mg_common.cl): collapsed couplings are
 * raised to it, so that every weight is a convex combination. */
#define COH_MG_MIN_COUPLING_REF 1e-30

typedef struct fine_level {
  const void *A; /* the link planes (seven) or a coarse stencil */
  int n[3], seven;
  size_t pad, plane;
} fine_level;

static int inside(const fine_level *g, int i, int j, int k) {
  return i >= 0 && j >= 0 && k >= 0 && i < g->n[0] && j < g->n[1] && k < g->n[2];
}

static size_t at(const fine_level *g, int i, int j, int k) {
  return g->pad + (size_t)i + (size_t)g->n[0] * ((size_t)j + (size_t)g->n[1] * (size_t)k);
}

/* c(t) = -a(i, i + t), t != 0, at fine node (i,j,k) inside the grid (0 toward nodes outside). */
static double coupling(const fine_level *g, int i, int j, int k, int tx, int ty, int tz) {
  if (!inside(g, i + tx, j + ty, k + tz)) return 0.0;
  if (g->seven) {
    if ((tx != 0) + (ty != 0) + (tz != 0) != 1) return 0.0;
    const int axis = tx ? 0 : ty ? 1 : 2, forward = tx + ty + tz > 0;
    return ((const float *)g->A)[(size_t)axis * g->plane +
                                 (forward ? at(g, i, j, k) : at(g, i + tx, j + ty, k + tz))];
  }
  const int t = (tx + 1) + 3 * (ty + 1) + 9 * (tz + 1);
  return -(t > 13 ? coh_mg_a27(g->A, g->plane, t - 14, at(g, i, j, k))
                  : coh_mg_a27(g->A, g->plane, 12 - t, at(g, i + tx, j + ty, k + tz)));
}

/* The weights of the coarse nodes in the box lo..hi (exclusive). */
static coh_status interp(const coh_arg *args, int seven, const int lo[3], const int hi[3]) {
  const void *A = coh_ref_ptr(args[0]);
  coh_mg_weight *W = coh_ref_ptr(args[1]);
  const int m[3] = {args[5].v.i32, args[6].v.i32, args[7].v.i32};
  const int c[3] = {args[8].v.i32, args[9].v.i32, args[10].v.i32};
  fine_level g = {A, {args[2].v.i32, args[3].v.i32, args[4].v.i32}, seven, 0, 0};
  g.pad = (size_t)coh_mg_pad_of(g.n[0], g.n[1]);
  g.plane = (size_t)g.n[0] * g.n[1] * g.n[2] + 2 * g.pad;
  const size_t padc = (size_t)coh_mg_pad_of(m[0], m[1]),
               planec = (size_t)m[0] * m[1] * m[2] + 2 * padc;
  for (int K = lo[2]; K < hi[2]; K++)
    for (int J = lo[1]; J < hi[1]; J++)
      for (int I = lo[0]; I < hi[0]; I++) {
        const size_t q = padc + (size_t)I + (size_t)m[0] * ((size_t)J + (size_t)m[1] * (size_t)K);
        const int C[3] = {I, J, K};
        int state[3][3], v[3];
        for (int d = 0; d < 3; d++) {
          v[d] = coh_mg_fine_of_ref(C[d], g.n[d], c[d]);
          for (int a = 0; a < 3; a++)
            state[d][a] = coh_mg_axis_state_ref(C[d], a - 1, g.n[d], c[d]);
        }
        double w[27] = {0};
        for (int odd = 0; odd <= 3; odd++)
          for (int u = 0; u < 27; u++) {
            const int a[3] = {u % 3 - 1, (u / 3) % 3 - 1, u / 9 - 1};
            int zero = 0, count = 0, in[3];
            for (int d = 0; d < 3; d++) {
              const int s = state[d][a[d] + 1];
              zero |= s == 0;
              in[d] = s == 2;
              count += in[d];
            }
            if (zero || count != odd) continue;
            if (odd == 0) {
              w[u] = 1.0;
              continue;
            }
            const int i = v[0] + a[0], j = v[1] + a[1], k = v[2] + a[2];
            double num = 0.0, den = 0.0;
            for (int e = 0; e < 27; e++) {
              const int s[3] = {e % 3 - 1, (e / 3) % 3 - 1, e / 9 - 1};
              if (e == 13 || (!in[0] && s[0]) || (!in[1] && s[1]) || (!in[2] && s[2])) continue;
              double cs = 0.0; /* the stencil collapsed over the axes that are not odd */
              for (int tz = in[2] ? s[2] : -1; tz <= (in[2] ? s[2] : 1); tz++)
                for (int ty = in[1] ? s[1] : -1; ty <= (in[1] ? s[1] : 1); ty++)
                  for (int tx = in[0] ? s[0] : -1; tx <= (in[0] ? s[0] : 1); tx++)
                    cs += coupling(&g, i, j, k, tx, ty, tz);
              cs = fmax(cs, COH_MG_MIN_COUPLING_REF);
              den += cs;
              const int b[3] = {a[0] + s[0], a[1] + s[1], a[2] + s[2]};
              if (abs(b[0]) <= 1 && abs(b[1]) <= 1 && abs(b[2]) <= 1)
                num += cs * w[(b[0] + 1) + 3 * (b[1] + 1) + 9 * (b[2] + 1)];
            }
            w[u] = num / den;
          }
        for (int u = 0; u < 27; u++)
          W[(size_t)u * planec + q] = coh_mg_weight_of(w[u]);
      }
  return COH_SUCCESS;
}

/* The generic ops take a box of coarse nodes (args 11..16), the vector ops the regular nodes. */
static coh_status interp_box(const coh_arg *args, int seven) {
  const int lo[3] = {args[11].v.i32, args[12].v.i32, args[13].v.i32},
            hi[3] = {args[14].v.i32, args[15].v.i32, args[16].v.i32};
  return interp(args, seven, lo, hi);
}

static coh_status interp_regular(const coh_arg *args, int seven) {
  const int lo[3] = {0, 0, 0};
  const int hi[3] = {coh_mg_regular_count(args[2].v.i32, args[5].v.i32, args[8].v.i32),
                     args[6].v.i32, args[7].v.i32};
  return interp(args, seven, lo, hi);
}

coh_status coh_mg_interp7_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return interp_box(args, 1);
}

coh_status coh_mg_interp27_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return interp_box(args, 0);
}

coh_status coh_mg_interp7v_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return interp_regular(args, 1);
}

coh_status coh_mg_interp27v_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  return interp_regular(args, 0);
}
