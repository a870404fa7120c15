/* The registry of self-checks: add a module's check here when its ops land. */
#include "coh/selftest.h"

#include "core/error.h"
#include "selftest/checks.h"

static const coh_module_check_fn module_checks[] = {
    coh_diffusion_operator_check, coh_diffusion_multigrid_check,
    coh_nystrom_map_check,        coh_solid_check,
    coh_inverse_gradient_check,   coh_polygrid_relax_check,
};

coh_status coh_selftest_run(coh_ctx *ctx, coh_check_sink sink, void *user) {
  if (!ctx || !sink) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_selftest_run: NULL argument");
  coh_ctx *reference = NULL;
  coh_status st = coh_ctx_create(&reference, "cpu-ref");
  if (st != COH_SUCCESS) return st;
  coh_ctx_set_profiling(reference, 0); /* the results carry its times; one table is enough */
  int failures = 0;
  for (unsigned i = 0; i < sizeof module_checks / sizeof module_checks[0] && st == COH_SUCCESS; i++)
    st = module_checks[i](ctx, reference, sink, user, &failures);
  coh_ctx_destroy(&reference);
  if (st == COH_SUCCESS && failures)
    st = coh_fail(COH_ERROR_MISMATCH, "%d self-check%s outside tolerance", failures,
                  failures == 1 ? "" : "s");
  return st;
}
