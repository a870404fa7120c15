/* Reuse weights from a probe synthesis: a static, lazy-compatible stand-in for the histogram
 * matching of Kopf et al. A few exemplar pixels ("hubs": low-contrast neighbourhoods that match
 * many current neighbourhoods) otherwise supply a large share of all voxels and flatten the
 * volume. One fixed-seed synthesis with no weights counts how often each pixel is used; the
 * weights frozen into the candidate file make the searches of every later synthesis prefer
 * the others. The volume stays a function of the file, the parameters and the seed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

#define PROBE_SEED 0x51a7e5edu

static void free_weights(coh_solid_cands *c) {
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++)
    for (int e = 0; e < 3; e++) {
      free(c->level[d][e].weight);
      c->level[d][e].weight = NULL;
    }
}

static coh_status weights_from_counts(coh_solid_cands *c, const coh_solid_plan *plan, float beta) {
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++) {
      solid_level *lv = &c->level[d][e];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      const uint32_t *count = plan->usage[d][e];
      lv->weight = coh_malloc(n * sizeof(uint16_t), "reuse weights");
      if (!lv->weight) return COH_ERROR_OUT_OF_MEMORY;
      double total = 0.0;
      for (size_t p = 0; p < n; p++)
        total += count[p];
      const double mean = total / (double)n;
      for (size_t p = 0; p < n; p++) {
        const double usage = mean > 0.0 ? count[p] / mean : 0.0;
        const double w = SOLID_WEIGHT_ONE * (1.0 + beta * fmax(0.0, usage - 1.0));
        lv->weight[p] = (uint16_t)(w >= SOLID_WEIGHT_MAX ? SOLID_WEIGHT_MAX : lrint(w));
      }
    }
  return COH_SUCCESS;
}

coh_status solid_probe_weights(coh_solid_cands *c, float beta, int probe_size) {
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = NULL;
  coh_solid_plan *plan = NULL;
  uint8_t *rgb = NULL;
  free_weights(c); /* the probe runs without weights */
  c->reuse_beta = 0.0f;
  COH_TRY(st, coh_ctx_create(&ctx, "cpu-ref"));
  coh_solid_params prm;
  coh_solid_params_defaults(&prm);
  prm.seed = PROBE_SEED;
  COH_TRY(st, coh_solid_plan_create(ctx, c, &prm, &plan));
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++) {
      const solid_level *lv = &c->level[d][e];
      plan->usage[d][e] = coh_calloc((size_t)lv->w * (size_t)lv->h, sizeof(uint32_t), "usage");
      if (!plan->usage[d][e]) {
        st = COH_ERROR_OUT_OF_MEMORY;
        goto cleanup;
      }
    }
  const int32_t origin[3] = {0, 0, 0}, size[3] = {probe_size, probe_size, probe_size};
  const size_t voxels = (size_t)probe_size * (size_t)probe_size * (size_t)probe_size;
  rgb = coh_malloc(voxels * (size_t)c->color_channels, "probe volume");
  if (!rgb) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, coh_solid_synthesize_box(plan, origin, size, rgb, NULL, NULL));
  COH_TRY(st, weights_from_counts(c, plan, beta));
  c->reuse_beta = beta;
  c->probe_size = probe_size;
cleanup:
  if (st != COH_SUCCESS) {
    free_weights(c);
    coh_fail_context(st, "solid probe synthesis");
  }
  free(rgb);
  coh_solid_plan_destroy(&plan);
  coh_ctx_destroy(&ctx);
  return st;
}

double solid_max_weight(const coh_solid_cands *c, int d) {
  int best = SOLID_WEIGHT_ONE;
  for (int e = 0; e < c->sets; e++) {
    const solid_level *lv = &c->level[d][e];
    if (!lv->weight) continue;
    for (size_t p = 0; p < (size_t)lv->w * (size_t)lv->h; p++)
      if (lv->weight[p] > best) best = lv->weight[p];
  }
  return (double)best / SOLID_WEIGHT_ONE;
}
