/* Inverse diffusion: kappa, mu volumes from surface measurements (thesis §6.3.2-6.3.5;
 * docs/inverse.md). One channel at a time (RGB channels are solved separately, as the thesis).
 *
 * Measurements: M images of the outgoing radiance L_o on the front face (z = 0) under M light
 * maps L_i on the lit face (front: thick samples, the directly lit pixels masked out; back: thin
 * samples seen from the front, §6.3.1). The model's radiance is eq. 8.9 of the engine's
 * convention (include/coh/diffusion.h) with F_t = ft:
 *   L^R(x) = ft [(1 + 1/C) phi(x) - 4 L_i(x) / (1 + F_dr)] / (4 pi).
 *
 * Parameters: x = (log sigma_a per node, then log sigma_s' per node), so that
 *   mu = sigma_a,  kappa = 1 / (3 (sigma_a + sigma_s'))
 * are positive and kappa <= 1/(3 mu) for every x (no projection needed); optional box bounds on
 * x keep them in a physical range.
 *
 * Objective (normalised by S = sum_m sum_x w_m(x) L_m(x)^2 so that lambda does not depend on units
 * or exposure):
 *   f(x) = (1/S) sum_m sum_x w_m(x) (L^R_m(x) - L_m(x))^2 + lambda R(kappa),
 *   R(kappa) = sum over grid links pq of ((kappa_p - kappa_q) / h_pq)^2
 * (forward differences on every link: the discrete sum over the volume of |grad kappa|^2).
 *
 * Gradient: the discrete adjoint of the discretisation the solver uses. With A(kappa, mu) phi_m
 * = b_m, A symmetric, and psi_m = A^{-1} g_m where g_m = df/dphi_m (nonzero on the front face
 * only: (2/S) w (L^R - L) ft (1 + 1/C) / (4 pi) per node), the exact gradient of f is
 *   df/dmu_p    = - sum_m V_p psi_p phi_p,
 *   df/dkappa_p = - sum_m sum_{q ~ p} (a_pq / h_pq) (2 kappa_q^2 / (kappa_p + kappa_q)^2)
 *                                        (phi_p - phi_q)(psi_p - psi_q)  + lambda dR/dkappa_p,
 * the discrete eq. 6.8 (the adjoint field psi is eq. 6.6-6.7's phi with the "virtual light" g_m,
 * derived here rather than copied: eq. 6.7's constant disagrees with the thesis' own text), then
 * the chain rule to x. The per-node sums are the op inverse.gradient (OpenCL and cpu-ref). */
#ifndef COH_INVERSE_H
#define COH_INVERSE_H

#include <stddef.h>

#include "coh/diffusion.h"
#include "coh/optimize.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_inverse_data {
  coh_grid grid;
  double C;
  coh_diffusion_face lit_face; /* the face the light enters: FRONT or BACK */
  int count;                   /* M >= 1 measurements */
  const float *light;          /* M maps (ny, nx) of L_i on the lit face */
  const float *radiance;       /* M maps (ny, nx) of the measured L_o on the front face */
  const float *mask;           /* M maps (ny, nx) of weights (1 valid, 0 ignored) or NULL: all 1 */
} coh_inverse_data;

typedef struct coh_inverse_options {
  double lambda;    /* regulariser weight; default 1e-5 */
  double tol;       /* relative residual of every forward and adjoint solve; default 1e-6 */
  double ft;        /* F_t of the radiance; default 1 (ignored as in §6.3.1) */
  int store_fields; /* 1 (default): keep the M forward fields of the best point evaluated, so a
                       gradient costs M adjoint solves; 0: keep none and recompute them (memory
                       O(nodes) instead of O(M nodes)) */
} coh_inverse_options;
COH_API coh_inverse_options coh_inverse_defaults(void);

typedef struct coh_inverse_problem coh_inverse_problem;

/* Copies the measurements (checked: finite, mask in [0, 1], some valid pixel, light >= 0),
 * builds the light right-hand sides and a diffusion plan. */
COH_API coh_status coh_inverse_problem_create(coh_ctx *ctx, const coh_inverse_data *data,
                                              const coh_inverse_options *options,
                                              coh_inverse_problem **problem);
COH_API void coh_inverse_problem_destroy(coh_inverse_problem **problem);

/* 2 * nodes. */
COH_API size_t coh_inverse_parameter_count(const coh_inverse_problem *problem);

/* f(x) and (grad not NULL) its gradient: a coh_objective_fn (user = the problem). */
COH_API coh_status coh_inverse_objective(void *problem, const double *x, double *f, double *grad);
/* The same objective for a homogeneous material, x = (log sigma_a, log sigma_s'): the first fit. */
COH_API coh_status coh_inverse_objective_homogeneous(void *problem, const double *x, double *f,
                                                     double *grad);
/* The data term (without lambda R) of the last evaluation. */
COH_API double coh_inverse_last_misfit(const coh_inverse_problem *problem);

typedef struct coh_inverse_stats {
  long evaluations, gradients; /* objective calls, of which with a gradient */
  long forward_solves, adjoint_solves, cycles;
  long reused_fields;      /* gradients that reused the stored forward fields */
  double forward_seconds;  /* forward solves (and the material updates) */
  double gradient_seconds; /* the gradient calls in all (adjoint solves, gradient op) */
  double adjoint_seconds;  /* of which adjoint solves */
  size_t device_bytes;     /* the plan, right-hand sides and fields */
  size_t field_bytes;      /* of which stored fields */
} coh_inverse_stats;
COH_API void coh_inverse_get_stats(const coh_inverse_problem *problem, coh_inverse_stats *stats);

/* x from sigma_a, sigma_s' (n nodes each, > 0) and back to kappa, mu (floats for a plan). */
COH_API void coh_inverse_parameters(size_t n, const float *sigma_a, const float *sigma_s,
                                    double *x);
COH_API void coh_inverse_material(size_t n, const double *x, float *kappa, float *mu);

/* ---- Acquisition: the homogeneous fit, then the heterogeneous NLCG, with checkpoints ---- */

typedef struct coh_inverse_progress {
  int stage;       /* 0: homogeneous fit, 1: heterogeneous */
  int iteration;   /* iterations done in this stage */
  double f;        /* objective */
  double misfit;   /* its data term */
  double seconds;  /* since the run began (a resumed run counts its earlier time) */
  const double *x; /* the current parameters (2 * nodes; valid during the call) */
  double sigma_a_homogeneous, sigma_s_homogeneous; /* the homogeneous fit (in stage 1) */
} coh_inverse_progress;
typedef void (*coh_inverse_progress_fn)(void *user, const coh_inverse_progress *progress);

typedef struct coh_inverse_acquire_options {
  double sigma_a0, sigma_s0;  /* the homogeneous fit's start, per mm; default 0.05 and 1 */
  int homogeneous_iterations; /* default 30 */
  int max_iterations;         /* heterogeneous NLCG iterations; default 200 */
  double epsilon;             /* stop when the data term (normalised by sum L^2) falls below
                                 epsilon: the thesis' 1e-4 sum L^2, default 1e-4 (the
                                 regulariser is not in units of L^2, so it is left out) */
  double sigma_a_range[2], sigma_s_range[2]; /* bounds, per mm; default [1e-5, 10], [1e-3, 1e3] */
  const char *checkpoint;                    /* a file to write the whole state to, or NULL */
  int checkpoint_every; /* iterations between checkpoints (default 5; also after the
                           homogeneous fit and at the end) */
  int resume;           /* continue from `checkpoint` (it must exist and match the data) */
  coh_inverse_progress_fn progress;
  void *user;
} coh_inverse_acquire_options;
COH_API coh_inverse_acquire_options coh_inverse_acquire_defaults(void);

typedef struct coh_inverse_report {
  int homogeneous_iterations, iterations;
  double objective_initial;     /* f at the homogeneous start */
  double objective_homogeneous; /* after the homogeneous fit */
  double objective_final;
  double misfit_final;
  double sigma_a_homogeneous, sigma_s_homogeneous;
  int stop; /* coh_ncg_stop of the heterogeneous stage */
  int resumed;
  double seconds; /* the whole run (a resumed run counts its earlier time) */
  coh_inverse_stats stats;
} coh_inverse_report;

/* Runs the acquisition; x (2 * nodes) receives the result. With a checkpoint file the whole state
 * is written atomically every checkpoint_every iterations, and a resumed run ends bit-identical
 * to an uninterrupted one. */
COH_API coh_status coh_inverse_acquire(coh_inverse_problem *problem,
                                       const coh_inverse_acquire_options *options, double *x,
                                       coh_inverse_report *report);

/* ---- Measurement manifests (docs/inverse.md) ---- */

typedef struct coh_inverse_measurements {
  int count, channels, nx, ny;
  coh_diffusion_face lit_face;
  float *light;    /* channels x count maps (ny, nx), planar by channel */
  float *radiance; /* likewise */
  float *mask;     /* count maps (front setup: directly lit pixels already 0) */
} coh_inverse_measurements;

/* Reads a manifest and every map it names; the maps must be nx x ny (the grid's front face).
 * Missing files, other sizes, NaN pixels, negative light, masks outside [0, 1] and channel
 * counts that disagree are COH_ERROR_BAD_INPUT / IO naming the file. */
COH_API coh_status coh_inverse_manifest_read(const char *path, int nx, int ny,
                                             coh_inverse_measurements *out);
/* Writes channel `channel` of ms as npy maps and DIR/manifest.json (the folder must exist). */
COH_API coh_status coh_inverse_manifest_write(const char *dir, const coh_inverse_measurements *ms,
                                              int channel);
COH_API void coh_inverse_measurements_free(coh_inverse_measurements *ms);

/* ---- Forward rendering and synthetic experiments (§6.3.5) ---- */

/* The front-face radiance L^R for M light maps on lit_face (M * ny * nx floats each). */
COH_API coh_status coh_inverse_render(coh_ctx *ctx, const coh_grid *grid, double C, double ft,
                                      coh_diffusion_face lit_face, const float *kappa,
                                      const float *mu, int count, const float *light,
                                      float *radiance);
/* n x n separately lit regions of the lit face: map r = a + n b lights the nodes with
 * floor(i n / nx) == a and floor(j n / ny) == b (L_i = 1). n*n maps of ny*nx floats. */
COH_API coh_status coh_inverse_region_lights(const coh_grid *grid, int n, float *light);
/* The built-in heterogeneous volume (sigma_a, sigma_s' per node; docs/inverse.md). */
COH_API void coh_inverse_synthetic_volume(const coh_grid *grid, float *sigma_a, float *sigma_s);

/* BSSRDF error E = sum (R'_d - R_d)^2 / sum R_d^2 over front-face pairs x_i != x_j (eq. of §6.3.5),
 * R_d of eq. 8.10 from a unit point light at x_i. Sources: every front node when there are at
 * most `sources` of them, else a regular lattice of about `sources` nodes (all receivers kept). */
COH_API coh_status coh_inverse_bssrdf_error(coh_ctx *ctx, const coh_grid *grid, double C,
                                            const float *kappa_true, const float *mu_true,
                                            const float *kappa, const float *mu, int sources,
                                            double *error);

/* The same in two steps, for E along a run: the true R_d rendered once ... */
typedef struct coh_inverse_bssrdf coh_inverse_bssrdf;
COH_API coh_status coh_inverse_bssrdf_create(coh_ctx *ctx, const coh_grid *grid, double C,
                                             const float *kappa_true, const float *mu_true,
                                             int sources, coh_inverse_bssrdf **reference);
/* ... and E of any volume against it. The reference keeps one diffusion plan and replaces its
 * material on each call (so it is not const, and one reference serves one caller at a time). */
COH_API coh_status coh_inverse_bssrdf_compare(coh_inverse_bssrdf *reference, const float *kappa,
                                              const float *mu, double *error);
COH_API void coh_inverse_bssrdf_destroy(coh_inverse_bssrdf **reference);

#ifdef __cplusplus
}
#endif
#endif
