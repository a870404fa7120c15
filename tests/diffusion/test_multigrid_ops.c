/* The multigrid, light and output ops on the back end named by $COH_DEVICE against their cpu-ref
 * twins (the module's self-check, host/diffusion/multigrid_check.c), including a whole RGB solve
 * on both back ends. On cpu-ref it compares the twins with themselves, which still runs every
 * op and the comparison code. */
#include <stdio.h>
#include <stdlib.h>

#include "check.h"
#include "coh/context.h"
#include "coh/selftest.h"
#include "selftest/checks.h"

static void sink(const coh_check_result *r, void *user) {
  (void)user;
  printf("  %-24s %-30s error %9.3g (tol %g) %s  device %.2f ms, ref %.2f ms\n", r->op,
         r->case_name, r->error, r->tolerance, r->passed ? "ok" : "FAIL", 1e3 * r->device_seconds,
         1e3 * r->reference_seconds);
}

int main(void) {
  coh_ctx *ctx = NULL, *ref = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_multigrid_ops", coh_last_error());
  CHECK_OK(st);
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  if (ctx && ref) {
    printf("device: %s (%s)\n", coh_ctx_device(ctx)->name, coh_ctx_device(ctx)->id);
    int failures = 0;
    CHECK_OK(coh_diffusion_multigrid_check(ctx, ref, sink, NULL, &failures));
    CHECK(failures == 0, "%d results outside tolerance", failures);
  }
  coh_ctx_destroy(&ref);
  coh_ctx_destroy(&ctx);
  return check_finish("test_multigrid_ops");
}
