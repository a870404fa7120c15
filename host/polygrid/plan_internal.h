/* Internal: the polygrid plan's layout, shared by plan.c (create, material, info), relax.c (the
 * sweeps of one level) and solve.c (the schemes). */
#ifndef COH_POLYGRID_PLAN_INTERNAL_H
#define COH_POLYGRID_PLAN_INTERNAL_H

#include "polygrid/polygrid_internal.h"

#define COH_POLYGRID_MAX_LEVELS 8

typedef struct coh_polygrid_level {
  coh_polygrid grid; /* level 0: a shallow copy of the caller's grid (not owned) */
  coh_polygrid_coefficients coef;
  float *kappa, *mu, *source;   /* the level's material (level 0: copies of the caller's) */
  float *phi, *phi_b, *q;       /* host: the level's solution and light */
  float *previous, *previous_b; /* warm solves: the previous solution on this level */
  int solved;                   /* phi, phi_b hold this level's result of the last solve */
  size_t *parent, *parent_b;    /* in the next coarser level */
  coh_buffer *weight, *diagonal, *source_v, *boundary_weight, *alpha, *beta, *cell;
  coh_buffer *neighbour, *boundary_base, *fixed;
} coh_polygrid_level;

struct coh_polygrid_plan {
  coh_ctx *ctx;
  int levels;
  coh_polygrid_form form;
  double C;
  int has_source;
  int half; /* coefficients stored as halves, scaled per level by 1 / the largest diagonal */
  coh_polygrid_level level[COH_POLYGRID_MAX_LEVELS];
  coh_buffer *phi[2], *phi_b, *q; /* sized for the finest level, reused by every level */
  size_t device_bytes;
};

/* Jacobi sweeps of level l from L->phi, L->phi_b (unscaled: phi, not phi') with L->q, nodes with
 * fixed[n] != 0 held (NULL: none). Stops after max_sweeps, when the change per sweep is below
 * tol, or — with a reference radiance — when the error is <= error_target (checked every 16
 * sweeps). Leaves the result in L->phi, L->phi_b. */
coh_status coh_polygrid_relax_level(coh_polygrid_plan *plan, int l, const unsigned char *fixed,
                                    int max_sweeps, double tol, const float *reference,
                                    double error_target, coh_polygrid_solve_report *report);

/* The light of level 0 restricted to levels 1..top (means of the 2 x 2 children). */
void coh_polygrid_restrict_light(coh_polygrid_plan *plan, int top);
/* Level l's phi, phi_b from level l + 1's by injection (every child takes its parent's value);
 * warm: previous + the parent's correction (its phi - its previous). */
void coh_polygrid_prolong(coh_polygrid_plan *plan, int l, int warm);
/* The adaptive scheme's mask of level L: 1 for the nodes deeper than depth_limit (a node at the
 * limit, within 1e-6 h, stays live). Freed by the caller. */
coh_status coh_polygrid_fixed_mask(const coh_polygrid_level *L, double depth_limit,
                                   unsigned char **out);

#endif
