/* Regular-grid diffusion (thesis eq. 6.2 / 8.7 with the Robin boundary of eq. 8.8).
 *
 * Grid: vertex-centred. Node (i,j,k) sits at (i*hx, j*hy, k*hz), i = 0..nx-1, and carries the
 * material (kappa, mu), as the thesis samples material on grid nodes. Arrays are x-fastest:
 * index = i + nx*(j + ny*k); k = 0 is the front (lit) face z = 0. Lengths in mm, kappa in mm,
 * mu in 1/mm. Every dimension needs at least 2 nodes; spacing may be anisotropic.
 *
 * Discretisation: finite volumes on the dual cells (half cells on faces, quarter cells on edges,
 * eighth cells on corners), which keeps the matrix symmetric positive definite:
 *   (A phi)_p = sum_{q in N(p)} g_pq (phi_p - phi_q) + (sum_{faces f of p} a_f / (2C)) phi_p
 *               + mu_p V_p phi_p
 *   g_pq  = kappa_pq a_pq / h_axis,   kappa_pq = 2 kappa_p kappa_q / (kappa_p + kappa_q)
 *           (harmonic mean: the flux through a jump is continuous; 0 when both are 0)
 *   a_pq  = the dual-cell cross-section normal to the link, e.g. for an x-link
 *           hy*w(j,ny) * hz*w(k,nz), with w = 1/2 on the first and last node of an axis, else 1
 *   V_p   = hx w(i,nx) * hy w(j,ny) * hz w(k,nz)
 *   a_f   = the area of the dual cell's face on the domain boundary (1, 2 or 3 faces for face,
 *           edge and corner nodes).
 * The Robin condition phi + 2 C kappa dphi/dn = q, with q = 4 L_i / (1 - F_dr), enters as the
 * outward flux kappa dphi/dn = (q - phi) / (2C) through each boundary face: the a_f/(2C) term
 * above, and a_f q_f / (2C) on the right-hand side, b_p = sum_f a_f q_f / (2C) + s_p V_p.
 * A phi = b is the discrete form of -div(kappa grad phi) + mu phi = s integrated over dual cells
 * (rows scaled by cell volume); a peer solver given this matrix and b sees the same system. */
#ifndef COH_DIFFUSION_H
#define COH_DIFFUSION_H

#include "coh/context.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_grid {
  int nx, ny, nz;    /* node counts, each >= 2 */
  double hx, hy, hz; /* node spacing in mm, > 0 */
} coh_grid;

COH_API size_t coh_grid_nodes(const coh_grid *grid);
/* COH_ERROR_INVALID_ARGUMENT naming the offending field. */
COH_API coh_status coh_grid_validate(const coh_grid *grid);

/* Fresnel diffuse reflectance F_dr and the boundary constant C = (1 + F_dr) / (1 - F_dr). */
typedef enum coh_fdr_formula {
  COH_FDR_GROENHUIS, /* Groenhuis et al. 1983 / Egan polynomial: -1.440/eta^2 + 0.710/eta + 0.668
                        + 0.0636 eta; C(1.3) = 2.60 */
} coh_fdr_formula;
COH_API double coh_fresnel_diffuse_reflectance(double eta, coh_fdr_formula formula);
COH_API double coh_boundary_constant(double eta, coh_fdr_formula formula);

/* y = A x (float32 on the device; the cpu-ref twin computes in double). Host convenience form:
 * arrays of coh_grid_nodes(grid) floats; kappa >= 0, mu >= 0, C > 0 (NaN or negative coefficients
 * are refused with COH_ERROR_BAD_INPUT naming the first bad node). */
COH_API coh_status coh_diffusion_apply(coh_ctx *ctx, const coh_grid *grid, double C,
                                       const float *kappa, const float *mu, const float *x,
                                       float *y);

/* Enqueue form over buffers (coh_buffer_wrap() makes a caller's cl_mem one): no validation of the
 * coefficient values (they are on the device), no blocking. */
COH_API coh_status coh_diffusion_apply_enqueue(coh_ctx *ctx, const coh_grid *grid, double C,
                                               coh_buffer *kappa, coh_buffer *mu, coh_buffer *x,
                                               coh_buffer *y, cl_uint wait_count,
                                               const cl_event *wait_list, cl_event *event);

/* ==== Solving A phi = b: the multigrid plan (docs/diffusion-solver.md) ====
 *
 * A plan is set up once for a grid, C and the material (one channel, or three for RGB), and then
 * solves any number of right-hand sides. Geometric multigrid: red-black Gauss-Seidel on the
 * finest level, Galerkin (P^T A P) 27-point coarse operators with operator-dependent
 * (black-box) interpolation and red-black hybrid Gauss-Seidel, semi-coarsening where an axis
 * runs out of nodes or is much finer than
 * the others, a dense inverse on the coarsest level. Mixed precision: the correction cycles run
 * in float32; the finest level's phi and every residual are double (float-float, two floats, on
 * devices without fp64: coh_diffusion_precision), and the residual reported is the true
 * ||b - A phi||_2 / ||b||_2 of the final iterate, rows scaled by cell volume as above. */

#define COH_DIFFUSION_MAX_LEVELS 24
#define COH_DIFFUSION_MAX_HISTORY 256

typedef enum coh_diffusion_face {
  COH_DIFFUSION_FRONT = 0, /* z = 0, layer k = 0 (the camera side) */
  COH_DIFFUSION_BACK = 1,  /* z = (nz-1) hz, layer k = nz-1 (back-lighting, thesis §6.3.1) */
} coh_diffusion_face;

typedef enum coh_diffusion_solver {
  COH_DIFFUSION_VCYCLE = 0, /* V-cycles (iterative refinement in double) */
  COH_DIFFUSION_FMG = 1,    /* a full-multigrid start, then V-cycles */
  COH_DIFFUSION_PCG = 2,    /* conjugate gradients preconditioned by a symmetric V-cycle */
  COH_DIFFUSION_FMG_PCG = 3 /* PCG from the full-multigrid start (the default) */
} coh_diffusion_solver;

typedef struct coh_diffusion_plan coh_diffusion_plan;

/* The precision of the finest level's iterate phi and of every residual (the correction cycles
 * are float either way; docs/diffusion-solver.md, "Mixed precision"). */
typedef enum coh_diffusion_precision {
  COH_DIFFUSION_PRECISION_AUTO = 0, /* double where the device has fp64, else float-float */
  COH_DIFFUSION_DOUBLE = 1,         /* needs cl_khr_fp64 (COH_ERROR_UNSUPPORTED without) */
  COH_DIFFUSION_FLOAT_FLOAT = 2,    /* phi = hi + lo in two floats (about 44 bits), no fp64 */
} coh_diffusion_precision;

typedef struct coh_diffusion_plan_options {
  coh_diffusion_precision precision; /* default AUTO */
  /* Right-hand sides solved together, in the same kernel launches (1..64, default 1): the work
   * buffers hold this many (about 24 bytes per unknown each), the stencils and the hierarchy are
   * read once for all of them. coh_diffusion_plan_solve and coh_diffusion_plan_solve_buffers_many
   * take their right-hand sides this many at a time. */
  int batch;
} coh_diffusion_plan_options;
COH_API coh_diffusion_plan_options coh_diffusion_plan_defaults(void);

/* kappa and mu hold `channels` (1 or 3) volumes of coh_grid_nodes(grid) floats one after another
 * (planar: channel c at offset c * nodes). kappa > 0 and mu >= 0, finite (COH_ERROR_BAD_INPUT
 * naming the channel and node); C as for coh_diffusion_apply. Builds the kernels, uploads the
 * material and builds the hierarchy. *plan is NULL on failure. */
COH_API coh_status coh_diffusion_plan_create(coh_ctx *ctx, const coh_grid *grid, double C,
                                             int channels, const float *kappa, const float *mu,
                                             coh_diffusion_plan **plan);
/* The same with options (NULL: coh_diffusion_plan_defaults()). */
COH_API coh_status coh_diffusion_plan_create_with(coh_ctx *ctx, const coh_grid *grid, double C,
                                                  int channels, const float *kappa, const float *mu,
                                                  const coh_diffusion_plan_options *options,
                                                  coh_diffusion_plan **plan);
/* Replaces the material of every channel (same layout and checks as for create), keeping the
 * grid, C, hierarchy, buffers and kernels: the inverse problem changes the material on every
 * objective evaluation. Recomputes the finest stencil, the Galerkin products and the coarsest
 * inverse; setup_seconds then reports this update. On failure the plan must not be solved with
 * until a later call succeeds. */
COH_API coh_status coh_diffusion_plan_set_material(coh_diffusion_plan *plan, const float *kappa,
                                                   const float *mu);
/* Releases the plan's buffers (not the context); sets *plan to NULL; accepts NULL. */
COH_API void coh_diffusion_plan_destroy(coh_diffusion_plan **plan);

typedef struct coh_diffusion_plan_info {
  int levels;                                 /* level 0 is the finest */
  int dims[COH_DIFFUSION_MAX_LEVELS][3];      /* nodes per axis */
  int coarsened[COH_DIFFUSION_MAX_LEVELS][3]; /* axes halved to make level l from level l-1 */
  double setup_seconds;     /* upload and hierarchy (Galerkin products, coarsest inverse) */
  double build_seconds;     /* kernel compilation (0 when the context had built them already) */
  size_t device_bytes;      /* every buffer the plan holds now, all channels (not the setup's
                             * temporary link planes, 16 bytes per node while it runs) */
  double bytes_per_unknown; /* device_bytes / (nodes * channels) */
  coh_diffusion_precision precision; /* the plan's: DOUBLE or FLOAT_FLOAT */
  int batch;                         /* right-hand sides per launch */
} coh_diffusion_plan_info;
COH_API coh_status coh_diffusion_plan_get_info(const coh_diffusion_plan *plan,
                                               coh_diffusion_plan_info *info);

/* The finest level's matrix as the plan holds it, for a peer solver (bench/, tests): four volumes
 * of coh_grid_nodes floats one after another, the link weights g_pq to the +x, +y and +z
 * neighbour (0 on the last node of the axis), in float as (a/h) (2 (kappa_p kappa_q)) /
 * (kappa_p + kappa_q), the operations every kernel of the plan uses, and the diagonal excess e_p
 * (boundary area / (2C) + mu V) computed in double and rounded once to float (in a float-float
 * plan: in float operations, a few units in the last place from that). The matrix is
 *   (A x)_p = sum_q g_pq (x_p - x_q) + e_p x_p;
 * every residual the plan reports is of this matrix, evaluated in the plan's precision. */
COH_API coh_status coh_diffusion_plan_get_stencil(const coh_diffusion_plan *plan, int channel,
                                                  float *out);

typedef struct coh_diffusion_solve_options {
  coh_diffusion_solver solver;
  double tol;      /* stop when ||b - A phi||_2 / ||b||_2 <= tol; default 1e-6 */
  int max_cycles;  /* V-cycles or PCG iterations, 1..COH_DIFFUSION_MAX_HISTORY; default 100 */
  int pre_smooth;  /* sweeps on each level before the coarse correction; < 0: solver default */
  int post_smooth; /* and after it; < 0: solver default (PCG needs pre == post > 0) */
  int warm_start;  /* phi holds the initial guess (else phi = 0) */
  int phi_double;  /* coh_diffusion_plan_solve_buffers only: phi holds doubles, the finest level's
                      iterate itself (no rounding to float; the inverse problem's gradient test
                      needs it); a double plan only (COH_ERROR_UNSUPPORTED in float-float) */
} coh_diffusion_solve_options;
/* The defaults: PCG from the full-multigrid start (the fastest and most robust,
 * docs/diffusion-solver.md), tol 1e-6, 100 cycles, solver-default smoothing (PCG: V(2,2);
 * V-cycles and FMG: V(1,2)), cold start (a warm start replaces the full-multigrid one). */
COH_API coh_diffusion_solve_options coh_diffusion_solve_defaults(void);

typedef struct coh_diffusion_report {
  int cycles;      /* V-cycles or PCG iterations (after the full-multigrid start for FMG and
                      FMG-PCG) */
  int converged;   /* residual <= tol */
  double residual; /* ||b - A phi||_2 / ||b||_2 of the final iterate, in the plan's precision */
  /* residuals[0]: of the initial guess (FMG, FMG-PCG: after the full-multigrid start);
   * residuals[c]:
   * after cycle c; history = cycles + 1 entries. */
  double residuals[COH_DIFFUSION_MAX_HISTORY + 1];
  int history;
  double convergence_factor;   /* (residual / residuals[0])^(1 / cycles); 0 when cycles is 0 */
  double seconds;              /* this solve: upload, cycles, download */
  double cycle_seconds;        /* the cycles alone (wall clock, all of them) */
  double bytes_per_cycle;      /* device bytes one cycle moves by the byte model of
                                  docs/diffusion-solver.md (each array once per kernel) */
  int pre_smooth, post_smooth; /* the sweeps used on every level */
} coh_diffusion_report;

/* Solves `count` right-hand sides for every channel, the plan's batch at a time (one after
 * another with batch 1); each right-hand side stops at its own convergence and has its own report
 * (seconds, cycle_seconds and bytes_per_cycle: its batch's, shared evenly).
 * b and phi hold count * channels volumes: right-hand side r of channel c at offset
 * (r * channels + c) * nodes. phi is the output (and the initial guess with warm_start).
 * reports (count * channels entries, same order) may be NULL. Not reaching tol within
 * max_cycles is not an error: the report says converged = 0. */
COH_API coh_status coh_diffusion_plan_solve(coh_diffusion_plan *plan, int count, const float *b,
                                            float *phi, const coh_diffusion_solve_options *options,
                                            coh_diffusion_report *reports);

/* The enqueue-shaped form over buffers of the plan's context (coh_buffer_wrap() makes a caller's
 * cl_mem one): b and phi are volumes of coh_grid_nodes floats (phi: doubles with phi_double) of
 * channel `channel`, and stay on
 * the device; phi is the output (and the initial guess with warm_start). It blocks: every cycle
 * reads a residual norm back. The values of b are not checked on the host (a non-finite b shows
 * up as a diverged residual, COH_ERROR_INTERNAL). */
COH_API coh_status coh_diffusion_plan_solve_buffers(coh_diffusion_plan *plan, int channel,
                                                    coh_buffer *b, coh_buffer *phi,
                                                    const coh_diffusion_solve_options *options,
                                                    coh_diffusion_report *report);
/* The same for `count` right-hand sides of the channel: b holds count volumes of coh_grid_nodes
 * floats one after another, phi as many (floats, or doubles with phi_double); they are solved the
 * plan's batch at a time (coh_diffusion_plan_options.batch, in the same kernel launches), each to
 * its own convergence; reports (count entries) may be NULL. */
COH_API coh_status coh_diffusion_plan_solve_buffers_many(coh_diffusion_plan *plan, int channel,
                                                         int count, coh_buffer *b, coh_buffer *phi,
                                                         const coh_diffusion_solve_options *options,
                                                         coh_diffusion_report *reports);
/* The same with each right-hand side in buffers of its own: b[i] and phi[i] (count each; one
 * volume each; no phi may be another's b or phi). */
COH_API coh_status coh_diffusion_plan_solve_buffer_list(coh_diffusion_plan *plan, int channel,
                                                        int count, coh_buffer *const *b,
                                                        coh_buffer *const *phi,
                                                        const coh_diffusion_solve_options *options,
                                                        coh_diffusion_report *reports);

/* ---- Right-hand sides (host arrays of coh_grid_nodes floats, accumulated into b) ---- */

/* Incident light on a face: light is an (ny, nx) map of L_i, the irradiance transmitted into the
 * medium; the Robin condition's q = 4 L_i / (1 - F_dr) with F_dr = (C-1)/(C+1) gives
 * b_p += a_f q / (2C) on the face layer (a_f: the dual cell's face area). Runs the op
 * diffusion.rhs_light on ctx. */
COH_API coh_status coh_diffusion_rhs_light(coh_ctx *ctx, const coh_grid *grid, double C,
                                           coh_diffusion_face face, const float *light, float *b);
/* A volume source density s (per mm^3 per node): b_p += s_p V_p. */
COH_API coh_status coh_diffusion_rhs_source(const coh_grid *grid, const float *density, float *b);
/* An isotropic point source of power P at (x, y, z) mm, spread over the 8 surrounding nodes with
 * trilinear weights (b sums to P). COH_ERROR_INVALID_ARGUMENT outside the domain. */
COH_API coh_status coh_diffusion_rhs_point(const coh_grid *grid, double x, double y, double z,
                                           double power, float *b);

/* Light maps ((ny, nx) floats, overwritten): a spot (L_i = 1 inside the disc of radius r mm at
 * (x, y) mm, nodes by their position) and a point light (unit flux into the node nearest (x, y):
 * L_i = 1 / a_f there, 0 elsewhere; *node_i, *node_j receive it when not NULL). Both fail with
 * COH_ERROR_INVALID_ARGUMENT when the centre lies outside the face. */
COH_API coh_status coh_diffusion_light_spot(const coh_grid *grid, double x, double y, double r,
                                            float *light);
COH_API coh_status coh_diffusion_light_point(const coh_grid *grid, double x, double y, float *light,
                                             int *node_i, int *node_j);

/* How light on a face enters the medium (docs/diffusion-solver.md, "Light injection", and
 * docs/defaults.md, note D1). The default is the one closest to a Monte Carlo photon tracer near
 * and far from the light (tests/diffusion/test_photon_slab.c); the boundary source of eq. 8.8
 * makes the exit radiance of eq. 8.9 negative on lit nodes and stays an option. */
typedef enum coh_diffusion_injection {
  /* default: the collided source of the refracted beam, sigma_s' L_i exp(-sigma_t' d) at depth
   * d under each lit node, integrated over every dual cell (a column of the lit node's material) */
  COH_DIFFUSION_INJECT_EXPONENTIAL = 0,
  /* the dipole's real source: power alpha' L_i a_f at depth 1/sigma_t' under each lit node
   * (alpha' = sigma_s'/sigma_t', linear between the two nodes around that depth) */
  COH_DIFFUSION_INJECT_BURIED = 1,
  COH_DIFFUSION_INJECT_BOUNDARY = 2, /* eq. 8.8's q on the face: coh_diffusion_rhs_light */
} coh_diffusion_injection;
COH_API const char *coh_diffusion_injection_name(coh_diffusion_injection injection);

/* The light map entering by the given injection, accumulated into b. kappa and mu are one
 * channel's volumes (they set sigma_t' = 1/(3 kappa) and alpha' = 1 - 3 kappa mu of each lit
 * column); C and ctx are used by the boundary injection only. The face outputs then take the light
 * map only for COH_DIFFUSION_INJECT_BOUNDARY (a volume source leaves the face unlit). */
COH_API coh_status coh_diffusion_rhs_inject(coh_ctx *ctx, const coh_grid *grid, double C,
                                            coh_diffusion_face face,
                                            coh_diffusion_injection injection, const float *kappa,
                                            const float *mu, const float *light, float *b);

/* Sets the negative entries of map (count floats) to 0 and returns how many there were: eq. 8.9
 * goes negative on lit nodes under the boundary injection, and no output is silently negative. */
COH_API size_t coh_diffusion_clamp_negative(float *map, size_t count);

/* ---- Outputs on a face ((ny, nx) maps) ----
 * From phi (a volume) and the face's light map (NULL: unlit):
 *   radiance L_d = (F_t / 4 pi) [(1 + 1/C) phi - 4 L_i / (1 + F_dr)]   (eq. 8.9; F_t = ft)
 *   exitance J   = (1 - F_dr) J+ = phi / (2C) - L_i / C             (the flux leaving the face;
 *                  phi / (2C) at unlit points, what the dipole of Jensen et al. predicts)
 * With ft = 1 (angular Fresnel terms ignored, as §6.3.1) and unit incident flux at x_i (a point
 * light map), radiance at x_o is R_d(x_i, x_o) of eq. 8.10. Either output may be NULL. Runs the
 * op diffusion.face_outputs on ctx. */
COH_API coh_status coh_diffusion_face_outputs(coh_ctx *ctx, const coh_grid *grid, double C,
                                              double ft, coh_diffusion_face face, const float *phi,
                                              const float *light, float *radiance, float *exitance);

#ifdef __cplusplus
}
#endif
#endif
