/* The small inverse problem the checkpoint target resumes and its seed was written by: the
 * checkpoint carries the problem's fingerprint, so both must build the same one. */
#ifndef COH_FUZZ_PROBLEM_H
#define COH_FUZZ_PROBLEM_H

#include "coh/coh.h"

enum { FUZZ_NX = 4, FUZZ_NY = 3, FUZZ_NZ = 3 };

static coh_status fuzz_problem_create(coh_ctx *ctx, coh_inverse_problem **problem) {
  static float light[FUZZ_NX * FUZZ_NY], radiance[FUZZ_NX * FUZZ_NY];
  for (int q = 0; q < FUZZ_NX * FUZZ_NY; q++) {
    light[q] = q % 3 == 0 ? 1.0f : 0.0f;
    radiance[q] = 0.02f + 0.01f * (float)(q % 5);
  }
  const coh_inverse_data data = {{FUZZ_NX, FUZZ_NY, FUZZ_NZ, 0.5, 0.5, 0.5},
                                 2.0,
                                 COH_DIFFUSION_FRONT,
                                 1,
                                 light,
                                 radiance,
                                 NULL};
  const coh_inverse_options options = coh_inverse_defaults();
  return coh_inverse_problem_create(ctx, &data, &options, problem);
}

/* A short acquisition with a checkpoint after every iteration. */
static coh_inverse_acquire_options fuzz_acquire_options(const char *checkpoint, int resume) {
  coh_inverse_acquire_options o = coh_inverse_acquire_defaults();
  o.homogeneous_iterations = 2;
  o.max_iterations = 2;
  o.checkpoint = checkpoint;
  o.checkpoint_every = 1;
  o.resume = resume;
  return o;
}

#endif
