/* Self-checks: every registered op run on a device against its cpu-ref twin, on awkward sizes,
 * plus properties that need no reference (e.g. symmetry of the diffusion operator). This is what
 * a user runs to trust a new GPU or driver (`coh selftest`), and what CI runs on PoCL. */
#ifndef COH_SELFTEST_H
#define COH_SELFTEST_H

#include "coh/context.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_check_result {
  char op[48];        /* op name, e.g. "diffusion.apply" */
  char case_name[64]; /* e.g. "33x33x33 jump1000" */
  char metric[96];    /* what error measures, e.g. "|y-y_ref|_inf / |(|A||x|)|_inf" */
  double error;       /* measured value of the metric */
  double tolerance;   /* the op's stated bound for it */
  int passed;         /* error <= tolerance, and no NaN */
  double device_seconds, reference_seconds; /* wall clock, including transfers on the device */
} coh_check_result;

typedef void (*coh_check_sink)(const coh_check_result *result, void *user);

/* Runs every check on ctx (against a cpu-ref context the call creates). Calls sink for each
 * result. Returns COH_ERROR_MISMATCH when a check failed, another status when a check could not
 * run (device failure), COH_SUCCESS otherwise. */
COH_API coh_status coh_selftest_run(coh_ctx *ctx, coh_check_sink sink, void *user);

#ifdef __cplusplus
}
#endif
#endif
