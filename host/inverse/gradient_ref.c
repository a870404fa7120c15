/* cpu-ref twin of kernels/inverse_gradient.cl, and the regulariser (host, double). */
#include <stddef.h>

#include "core/error.h"
#include "inverse/inverse_internal.h"

static double dharmonic(double kp, double kq) {
  const double s = kp + kq;
  return s > 0.0 ? 2.0 * kq * kq / (s * s) : 0.0;
}

static double half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

coh_status coh_inverse_gradient_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const float *kappa = coh_ref_ptr(args[0]);
  const double *phi = coh_ref_ptr(args[1]), *psi = coh_ref_ptr(args[2]);
  double *gk = coh_ref_ptr(args[3]), *gm = coh_ref_ptr(args[4]);
  const int nx = args[5].v.i32, ny = args[6].v.i32, nz = args[7].v.i32;
  const double hx = args[8].v.f64, hy = args[9].v.f64, hz = args[10].v.f64;
  const size_t stride[3] = {1, (size_t)nx, (size_t)nx * (size_t)ny};
  size_t p = 0;
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, p++) {
        const double ex = hx * half(i, nx), ey = hy * half(j, ny), ez = hz * half(k, nz);
        const double c[3] = {ey * ez / hx, ex * ez / hy, ex * ey / hz};
        const int at[3] = {i, j, k}, len[3] = {nx, ny, nz};
        double s = 0.0;
        for (int a = 0; a < 3; a++)
          for (int side = -1; side <= 1; side += 2) {
            const int t = at[a] + side;
            if (t < 0 || t >= len[a]) continue;
            const size_t q = side < 0 ? p - stride[a] : p + stride[a];
            s += c[a] * dharmonic(kappa[p], kappa[q]) * (phi[p] - phi[q]) * (psi[p] - psi[q]);
          }
        gk[p] -= s;
        gm[p] -= ex * ey * ez * phi[p] * psi[p];
      }
  return COH_SUCCESS;
}

double coh_inverse_regulariser(const coh_grid *g, const float *kappa, double lambda, double *grad) {
  const size_t stride[3] = {1, (size_t)g->nx, (size_t)g->nx * (size_t)g->ny};
  const double h[3] = {g->hx, g->hy, g->hz};
  const int len[3] = {g->nx, g->ny, g->nz};
  double r = 0.0;
  size_t p = 0;
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++, p++) {
        const int at[3] = {i, j, k};
        for (int a = 0; a < 3; a++) {
          if (at[a] + 1 >= len[a]) continue;
          const size_t q = p + stride[a];
          const double d = ((double)kappa[q] - kappa[p]) / h[a];
          r += d * d;
          if (grad) {
            grad[q] += lambda * 2.0 * d / h[a];
            grad[p] -= lambda * 2.0 * d / h[a];
          }
        }
      }
  return lambda * r;
}
