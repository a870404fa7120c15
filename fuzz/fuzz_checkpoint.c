/* libFuzzer target: resuming an inverse acquisition from a checkpoint (header, optimiser state,
 * problem fields), its checksum appended by the harness (fuzz_checksum.h). On cpu-ref, so that
 * no OpenCL runtime sits in the loop. */
#include "coh/coh.h"
#include "fuzz_checksum.h"
#include "fuzz_input.h"
#include "fuzz_problem.h"

static coh_ctx *ctx;

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  if (coh_ctx_create(&ctx, "cpu-ref") != COH_SUCCESS) abort();
  return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  uint8_t *file = with_checksum(data, size);
  const char *path = fuzz_file("input.ckpt", file, size + 8);
  free(file);
  coh_inverse_problem *problem = NULL;
  if (fuzz_problem_create(ctx, &problem) != COH_SUCCESS) abort(); /* the harness's own data */
  double x[2 * FUZZ_NX * FUZZ_NY * FUZZ_NZ];
  coh_inverse_report report;
  const coh_inverse_acquire_options o = fuzz_acquire_options(path, 1);
  (void)coh_inverse_acquire(problem, &o, x, &report);
  coh_inverse_problem_destroy(&problem);
  return 0;
}
