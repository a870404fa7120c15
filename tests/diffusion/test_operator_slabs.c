/* The host form of y = A x splits grids whose arrays exceed the largest allocation into z-slabs
 * with halo layers: the result must be bit-identical to the one-slab result, on every back end.
 * COH_MAX_ALLOC_BYTES forces the split (it lowers the device's limit for new contexts). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "test_random.h"
#include "coh/coh.h"

/* y under an allocation cap of `layers` z-layers (0: no cap). */
static int apply_capped(const coh_grid *g, int layers, const float *k, const float *m,
                        const float *x, float *y) {
  char cap[32];
  if (layers) {
    snprintf(cap, sizeof cap, "%zu", (size_t)layers * (size_t)g->nx * (size_t)g->ny * 4);
    setenv("COH_MAX_ALLOC_BYTES", cap, 1);
  } else {
    unsetenv("COH_MAX_ALLOC_BYTES");
  }
  coh_ctx *ctx = NULL;
  int st = coh_ctx_create(&ctx, NULL);
  if (st == COH_SUCCESS) st = coh_diffusion_apply(ctx, g, 2.6, k, m, x, y);
  coh_ctx_destroy(&ctx);
  unsetenv("COH_MAX_ALLOC_BYTES");
  return st;
}

int main(void) {
  coh_ctx *probe = NULL;
  int st = coh_ctx_create(&probe, NULL);
  if (st == COH_ERROR_NO_DEVICE) return check_skip("operator_slabs", coh_last_error());
  coh_ctx_destroy(&probe);
  const coh_grid g = {13, 11, 29, 0.7, 1.1, 0.3};
  const size_t n = coh_grid_nodes(&g);
  float *k = malloc(n * 4), *m = malloc(n * 4), *x = malloc(n * 4);
  float *whole = malloc(n * 4), *sliced = malloc(n * 4);
  for (size_t i = 0; i < n; i++) {
    k[i] = 0.01f + (test_uniform(1, i) < 0.5 ? 1.0f : 0.001f); /* 1:1000 jumps */
    m[i] = 0.05f * (float)test_uniform(2, i);
    x[i] = (float)(2.0 * test_uniform(3, i) - 1.0);
  }
  CHECK_OK(apply_capped(&g, 0, k, m, x, whole));
  /* 3 layers: one owned layer per slab (the smallest split); 7 and 28: uneven last slabs. */
  const int caps[] = {3, 7, 12, 28};
  for (unsigned c = 0; c < sizeof caps / sizeof caps[0]; c++) {
    memset(sliced, 0xff, n * 4);
    CHECK_OK(apply_capped(&g, caps[c], k, m, x, sliced));
    CHECK(memcmp(whole, sliced, n * 4) == 0, "slabs of %d layers differ from one slab", caps[c]);
  }
  CHECK_FAILS_WITH(apply_capped(&g, 2, k, m, x, sliced), COH_ERROR_OUT_OF_MEMORY);
  CHECK(strstr(coh_last_error(), "largest allocation") != NULL, "%s", coh_last_error());
  free(k);
  free(m);
  free(x);
  free(whole);
  free(sliced);
  return check_finish("operator_slabs");
}
