/* Internal: the inverse module's op (kernels/inverse_gradient.cl, twin in gradient_ref.c) and the
 * helpers its files share. */
#ifndef COH_INVERSE_INTERNAL_H
#define COH_INVERSE_INTERNAL_H

#include "coh/inverse.h"
#include "runtime/op.h"

/* gk -= the kappa sums, gm -= the mu sums of one measurement (phi, psi: double volumes; kappa:
 * float; gk, gm: double volumes). */
coh_status coh_inverse_gradient_enqueue(coh_ctx *ctx, const coh_grid *grid, coh_buffer *kappa,
                                        coh_buffer *phi, coh_buffer *psi, coh_buffer *gk,
                                        coh_buffer *gm);
coh_status coh_inverse_gradient_ref(const coh_arg *args, const coh_range *range);

/* The regulariser R(kappa) of include/coh/inverse.h, and (grad not NULL) grad += lambda dR/dkappa.
 */
double coh_inverse_regulariser(const coh_grid *grid, const float *kappa, double lambda,
                               double *grad);

#endif
