/* Internal: the inverse module's op (kernels/inverse_gradient.cl, twin in gradient_ref.c) and the
 * helpers its files share. */
#ifndef COH_INVERSE_INTERNAL_H
#define COH_INVERSE_INTERNAL_H

#include "coh/inverse.h"
#include "runtime/op.h"

#include <stdint.h>

/* The problem (problem.c); checkpoint.c saves and restores its fields and cache. */
struct coh_inverse_problem {
  coh_ctx *ctx;
  coh_grid grid;
  size_t n, nf;
  double C;
  coh_diffusion_face lit;
  int M;
  coh_inverse_options opt;
  float *measured, *weight; /* M * nf */
  float *front_light;       /* M * nf: L_i on the front face (zero when back-lit) */
  float *lit_rhs;           /* M * nf: the right-hand side's lit layer */
  double S;                 /* sum w L^2 */
  double rad_phi, rad_light;
  coh_diffusion_plan *plan;
  coh_buffer *rhs, *adj_rhs; /* recompute mode: float volumes, zero off their layer */
  /* store: the M forward and M adjoint right-hand sides (float volumes, zero off their layer),
   * solved the plan's batch at a time (coh_diffusion_plan_solve_buffer_list) */
  coh_buffer **rhs_m, **adj_rhs_m;
  coh_buffer **best, **trial, **adj; /* double volumes: M each (store) or 1 (recompute) */
  coh_buffer *kappa_buf, *gk, *gm;
  float *kappa, *mu, *adj_face;
  double *face, *grad_k, *grad_m, *x_best;
  int have_best;
  double f_best, misfit_best, last_misfit;
  coh_inverse_stats stats;
};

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

/* The problem's resumable state (store mode: the best point, its fields and the adjoint fields)
 * written to / read from a checkpoint stream (checkpoint.c). */
typedef struct coh_ckpt_writer coh_ckpt_writer;
typedef struct coh_ckpt_reader coh_ckpt_reader;
coh_status coh_ckpt_put(coh_ckpt_writer *w, const void *data, size_t bytes);
coh_status coh_ckpt_get(coh_ckpt_reader *r, void *data, size_t bytes, const char *what);
coh_status coh_inverse_problem_save(coh_inverse_problem *p, coh_ckpt_writer *w);
coh_status coh_inverse_problem_load(coh_inverse_problem *p, coh_ckpt_reader *r);
/* A checksum of the measurements and setup, so a checkpoint is never resumed on other data. */
uint64_t coh_inverse_problem_fingerprint(const coh_inverse_problem *p);

#endif
