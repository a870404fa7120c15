/* cpu-ref twin of kernels/diffusion_operator.cl: the same stencil, matrix-free, in double. */
#include <math.h>
#include <stddef.h>

#include "core/error.h"
#include "diffusion/operator_internal.h"

/* Harmonic face kappa; 0 when both are 0 (as the kernel). */
static double harmonic(double a, double b) {
  double s = a + b;
  return s > 0.0 ? 2.0 * a * b / s : 0.0;
}

/* One row of A x, or of |A||x| when absolute: sum_q g (x_p - x_q) + diag x_p, where |A||x| takes
 * |g| (|x_p| + |x_q|) + |diag| |x_p|. */
static double row(const coh_diffusion_params *d, const float *kappa, const float *mu,
                  const float *x, int i, int j, int k, int absolute) {
  const size_t sy = (size_t)d->nx, sz = (size_t)d->nx * (size_t)d->ny;
  const size_t p = (size_t)i + sy * (size_t)j + sz * (size_t)(k - d->k_base);
  const double hx = d->hx, hy = d->hy, hz = d->hz;
  const double ex = hx * ((i == 0 || i == d->nx - 1) ? 0.5 : 1.0);
  const double ey = hy * ((j == 0 || j == d->ny - 1) ? 0.5 : 1.0);
  const double ez = hz * ((k == 0 || k == d->nz - 1) ? 0.5 : 1.0);
  const double cx = ey * ez / hx, cy = ex * ez / hy, cz = ex * ey / hz; /* a_pq / h */
  const double kp = kappa[p], xp = x[p];

  /* Neighbours in the order -x, +x, -y, +y, -z, +z; present[n] false on the domain boundary. */
  const int present[6] = {i > 0, i<d->nx - 1, j> 0, j<d->ny - 1, k> 0, k < d->nz - 1};
  const ptrdiff_t offset[6] = {-1, 1, -(ptrdiff_t)sy, (ptrdiff_t)sy, -(ptrdiff_t)sz, (ptrdiff_t)sz};
  const double coef[6] = {cx, cx, cy, cy, cz, cz};
  const double area[6] = {ey * ez, ey * ez, ex * ez, ex * ez, ex * ey, ex * ey};

  double sum = 0.0, face = 0.0;
  for (int n = 0; n < 6; n++) {
    if (!present[n]) {
      face += area[n];
      continue;
    }
    size_t q = (size_t)((ptrdiff_t)p + offset[n]);
    double g = coef[n] * harmonic(kp, kappa[q]);
    double xq = x[q];
    sum += absolute ? fabs(g) * (fabs(xp) + fabs(xq)) : g * (xp - xq);
  }
  double diag = face * (double)d->inv_2c + (double)mu[p] * ex * ey * ez;
  return sum + (absolute ? fabs(diag) * fabs(xp) : diag * xp);
}

void coh_diffusion_rows_ref(const coh_diffusion_params *params, const float *kappa, const float *mu,
                            const float *x, int absolute, double *out) {
  size_t p = (size_t)(params->k_begin - params->k_base) * (size_t)params->nx * (size_t)params->ny;
  for (int k = params->k_begin; k < params->k_end; k++)
    for (int j = 0; j < params->ny; j++)
      for (int i = 0; i < params->nx; i++)
        out[p++] = row(params, kappa, mu, x, i, j, k, absolute);
}

coh_status coh_diffusion_apply_ref(const coh_arg *args, const coh_range *range) {
  (void)range; /* the grid comes from nx, ny, nz; the range is only rounded up from them */
  const float *kappa = coh_ref_ptr(args[0]);
  const float *mu = coh_ref_ptr(args[1]);
  const float *x = coh_ref_ptr(args[2]);
  float *y = coh_ref_ptr(args[3]);
  const coh_diffusion_params d = {args[4].v.i32,  args[5].v.i32, args[6].v.i32,  args[7].v.i32,
                                  args[8].v.i32,  args[9].v.i32, args[10].v.f32, args[11].v.f32,
                                  args[12].v.f32, args[13].v.f32};
  if (!kappa || !mu || !x || !y)
    return coh_fail(COH_ERROR_INTERNAL, "diffusion.apply reference: a buffer has no host memory");
  if (d.nx < 1 || d.ny < 1 || d.nz < 1 || d.k_begin < d.k_base || d.k_end > d.nz)
    return coh_fail(COH_ERROR_INTERNAL, "diffusion.apply reference: grid %dx%dx%d, slab %d..%d",
                    d.nx, d.ny, d.nz, d.k_begin, d.k_end);
  size_t p = (size_t)(d.k_begin - d.k_base) * (size_t)d.nx * (size_t)d.ny;
  for (int k = d.k_begin; k < d.k_end; k++)
    for (int j = 0; j < d.ny; j++)
      for (int i = 0; i < d.nx; i++)
        y[p++] = (float)row(&d, kappa, mu, x, i, j, k, 0);
  return COH_SUCCESS;
}
