/* The quality table of bench_solid: synthesis variants (pre-computation + synthesis parameters)
 * run on exemplar images and on exemplars sliced from the ground-truth solids of
 * solid_measure.h, each volume measured with sm_measure (and, for the truths, against the truth
 * in 3D with sm_compare_truth). */
#ifndef COH_BENCH_SOLID_QUALITY_H
#define COH_BENCH_SOLID_QUALITY_H

#include <coh/coh.h>

#include "solid_measure.h"

typedef struct sq_variant {
  char name[32];
  coh_solid_precompute_params pre;
  coh_solid_params syn;
} sq_variant;

/* "NAME" or "NAME:key=value,...": keys pd, pdc (PCA dimensions fine / coarse), beta, probe,
 * slab (0/1), passes, use3d, levels, k2f, k3f, k2c, k3c, jitter. Starts from the defaults. */
int sq_parse_variant(const char *spec, sq_variant *v);

/* One input: an exemplar file (shared for the three directions), or a truth solid whose
 * middle x, y and z slices are E_x, E_y, E_z. */
typedef struct sq_input {
  char name[64];
  const char *path;   /* NULL: a truth */
  sm_truth_kind kind; /* for a truth */
  int truth_n;        /* truth side (and exemplar size) */
} sq_input;

typedef struct sq_result {
  sm_figures f; /* mean over the seeds */
  int is_truth;
  sm_truth_compare t; /* mean over the seeds (truths only) */
  double truth_bright, truth_variation[3];
  double seconds_pre, seconds_synth; /* pre-computation; synthesis of all seeds */
} sq_result;

/* Runs variant v on input in: pre-computation, `seeds` volumes of n^3 (seeds 1..), measures.
 * slice (may be NULL): n*n*3 floats in [0,1], the middle z slice of seed 1 (for a figure);
 * exemplar (may be NULL): n*n*3 floats, E_z's top-left n x n pixels (toroidally). */
int sq_run(coh_ctx *ctx, const sq_input *in, const sq_variant *v, int n, int seeds, sq_result *out,
           float *slice, float *exemplar);

#endif
