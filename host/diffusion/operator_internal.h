/* Internal: shared between operator.c (op descriptor, host API), operator_ref.c (cpu-ref twin and
 * the |A||x| reference) and operator_check.c (self-check). */
#ifndef COH_DIFFUSION_OPERATOR_INTERNAL_H
#define COH_DIFFUSION_OPERATOR_INTERNAL_H

#include "coh/diffusion.h"
#include "coh/selftest.h"
#include "runtime/op.h"

/* The kernel's scalar arguments, as the device sees them (float spacing and 1/(2C)): the cpu-ref
 * twin and the |A||x| reference start from exactly these values, so device and reference differ
 * only by the device's float arithmetic. */
typedef struct coh_diffusion_params {
  int nx, ny, nz; /* the whole grid */
  /* The slab computed: buffers hold grid layers from k_base on; layers k_begin..k_end-1 are
   * computed (the whole grid: 0, 0, nz). */
  int k_base, k_begin, k_end;
  float hx, hy, hz;
  float inv_2c;
} coh_diffusion_params;

/* Validates grid (coh_grid_validate) and C (finite, > 0; COH_ERROR_INVALID_ARGUMENT) and fills
 * params. */
coh_status coh_diffusion_params_make(const coh_grid *grid, double C, coh_diffusion_params *params);

/* Norm-wise tolerance of y = A x on the device, in units of FLT_EPSILON (2^-23):
 *   ||y_dev - y_ref||_inf <= COH_DIFFUSION_APPLY_TOL * FLT_EPSILON * || |A||x| ||_inf.
 * Counting the roundings on the longest path from the float inputs to y_p in the kernel: face
 * coefficient a/h (2), harmonic mean (sum, product, division: up to 4.5 with OpenCL's 2.5-ulp
 * division), x_p - x_q (1), times kappa (1), axis sum (1), times a/h (1), sum of the three axes
 * (2), plus the diagonal (1); about 14 unit roundoffs u = eps/2, i.e. 7 eps, plus 0.5 eps for the
 * reference's own rounding to float. 16 leaves a factor 2 over that first-order bound; a wrong
 * stencil entry is off by O(1/eps). The same constant bounds the symmetry metric below. */
#define COH_DIFFUSION_APPLY_TOL 16.0

/* The op twin (signature of the coh_op in operator.c): args are kappa, mu, x, y (buffers), nx,
 * ny, nz, k_base, k_begin, k_end (int), hx, hy, hz, inv_2c (float). Computes in double, writes
 * float. */
coh_status coh_diffusion_apply_ref(const coh_arg *args, const coh_range *range);

/* Matrix-free rows in double on host arrays: out = A x, or with absolute != 0, out = |A||x| (the
 * same stencil with |entries| and |x|), the scale of the norm-wise comparison. */
void coh_diffusion_rows_ref(const coh_diffusion_params *params, const float *kappa, const float *mu,
                            const float *x, int absolute, double *out);

/* Self-check of diffusion.apply on device against reference (a cpu-ref context): norm-wise error
 * on several grids and the symmetry of the device operator. Calls sink (when not NULL) for every
 * result and adds the number of failed results to *failures. Returns a failing status only when
 * a check could not run. */
coh_status coh_diffusion_operator_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink,
                                        void *user, int *failures);

#endif
