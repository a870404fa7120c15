/* coh diffuse: the parsed problem shared by its files (cmd_diffuse.c: options;
 * cmd_diffuse_load.c: inputs and their checks; cmd_diffuse_run.c: solve, outputs, report). */
#ifndef COH_CLI_CMD_DIFFUSE_H
#define COH_CLI_CMD_DIFFUSE_H

#include "coh/coh.h"

typedef struct diffuse_args {
  const char *grid, *spacing, *sigma_a, *sigma_s, *kappa, *mu, *eta, *C, *light, *source, *face,
      *out_face, *solver, *tol, *max_cycles, *warm, *out_phi, *out_radiance, *out_exitance, *out_rd,
      *precision, *device, *inject;
  int json, profile;
} diffuse_args;

typedef struct diffuse_problem {
  coh_grid grid;
  int channels;         /* 1 or 3 */
  float *kappa, *mu;    /* channels planar volumes */
  double C;             /* boundary constant */
  const char *C_source; /* "eta 1.3 (Groenhuis)" or "--C" */
  coh_diffusion_face face, out_face;
  float *light;                      /* (ny, nx) L_i map, or NULL: unlit */
  coh_diffusion_injection injection; /* how the light enters (--inject) */
  int point_light, point_i, point_j; /* a point light's node (for --out-rd) */
  int point_source;
  double source_xyz[3], source_power;
  float *density; /* a source density volume (channels planar), or NULL */
  float *warm;    /* channels planar, or NULL */
  coh_diffusion_solve_options options;
  coh_diffusion_plan_options plan_options; /* the precision */
} diffuse_problem;

/* Parses and checks every input (COH_ERROR_INVALID_ARGUMENT / BAD_INPUT / IO naming the option or
 * file); fills pb. */
int diffuse_load(const diffuse_args *a, diffuse_problem *pb);
/* Builds the right-hand sides, solves, writes the outputs and prints the report. */
int diffuse_run(coh_ctx *ctx, const diffuse_args *a, const diffuse_problem *pb);
void diffuse_free(diffuse_problem *pb);

#endif
