/* Internal: the light and face-output ops (kernels/diffusion_light.cl), shared by light.c, its
 * twins in light_ref.c and the self-check. */
#ifndef COH_DIFFUSION_LIGHT_INTERNAL_H
#define COH_DIFFUSION_LIGHT_INTERNAL_H

#include "coh/diffusion.h"
#include "runtime/op.h"

/* The constants of the boundary terms for a given C (F_dr = (C-1)/(C+1)). */
typedef struct coh_diffusion_light_coefficients {
  double fdr;
  double rhs;                  /* b += a_f L_i rhs: 2 / ((1 - F_dr) C) */
  double rad_phi, rad_light;   /* L_d = rad_phi phi - rad_light L_i (times F_t) */
  double exit_phi, exit_light; /* J = exit_phi phi - exit_light L_i */
} coh_diffusion_light_coefficients;

coh_status coh_diffusion_light_scales(double C, coh_diffusion_light_coefficients *k);

/* b (nodes) += the face light's term; light is an (ny, nx) buffer. */
coh_status coh_diffusion_rhs_light_enqueue(coh_ctx *ctx, const coh_grid *grid, double C,
                                           coh_diffusion_face face, coh_buffer *light,
                                           coh_buffer *b);
/* Pointwise outputs over count face values (ft: F_t). */
coh_status coh_diffusion_face_outputs_enqueue(coh_ctx *ctx, size_t count, double C, double ft,
                                              coh_buffer *phi, coh_buffer *light,
                                              coh_buffer *radiance, coh_buffer *exitance);

coh_status coh_diffusion_rhs_light_ref(const coh_arg *args, const coh_range *range);
coh_status coh_diffusion_face_outputs_ref(const coh_arg *args, const coh_range *range);

#endif
