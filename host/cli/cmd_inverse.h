/* coh inverse: the parsed experiment shared by its files (cmd_inverse.c: options;
 * cmd_inverse_load.c: inputs, checks and synthetic measurements; cmd_inverse_run.c: acquisition,
 * outputs, report). */
#ifndef COH_CLI_CMD_INVERSE_H
#define COH_CLI_CMD_INVERSE_H

#include "coh/coh.h"

typedef struct inverse_args {
  const char *manifest, *grid, *spacing, *synthetic, *lights, *setup, *noise, *seed, *truth_kappa,
      *truth_mu, *eta, *C, *lambda, *epsilon, *max_iter, *homogeneous_iter, *sigma_a0, *sigma_s0,
      *tol, *checkpoint, *checkpoint_every, *e_sources, *track_e, *out_kappa, *out_mu,
      *out_measurements, *out_picture, *device;
  int recompute, resume, json, quiet;
  void *log; /* FILE * for the progress lines; NULL: stderr */
} inverse_args;

typedef struct inverse_experiment {
  coh_grid grid;
  double C;
  int synthetic, lights, e_sources, track_e;
  double noise;
  unsigned seed;
  float *truth_kappa, *truth_mu; /* synthetic: the volume the measurements come from */
  coh_inverse_measurements ms;   /* synthetic: filled by inverse_prepare */
  coh_inverse_options options;
  coh_inverse_acquire_options acquire;
} inverse_experiment;

/* Parses and checks every option and input file; the synthetic truth is built here. */
coh_status inverse_load(const inverse_args *a, inverse_experiment *e);
/* Synthetic: renders the measurements (and saves them with --out-measurements). */
coh_status inverse_prepare(coh_ctx *ctx, const inverse_args *a, inverse_experiment *e);
/* Acquires every channel, writes the outputs and prints the report. */
coh_status inverse_run(coh_ctx *ctx, const inverse_args *a, inverse_experiment *e);
void inverse_free(inverse_experiment *e);

#endif
