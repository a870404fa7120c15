/* Requests on the infinite volume: boxes, voxel sets, the dependency chain of a set. Large
 * requests are cut into tiles of at most `tile`^3 finest voxels (a box into sub-boxes, a voxel
 * set by floor(v / tile)); each tile is synthesised with its own exact dependency chain, so the
 * memory of a request is bounded by the tile's and the result does not depend on the cut. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

static coh_status check_coord(int64_t v, const char *what) {
  if (v <= -(int64_t)COH_SOLID_COORD_LIMIT || v >= (int64_t)COH_SOLID_COORD_LIMIT)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid: %s coordinate %lld is outside the supported range (|x| < 2^26)", what,
                    (long long)v);
  return COH_SUCCESS;
}

static void store(const uint16_t *sums, size_t from, int cc, uint8_t *rgb8, float *rgbf,
                  size_t to) {
  for (int c = 0; c < cc; c++) {
    const unsigned s = sums[from * (size_t)cc + (size_t)c];
    if (rgb8) rgb8[to * (size_t)cc + (size_t)c] = (uint8_t)((s + 1) / 3); /* round(s / 3) */
    if (rgbf) rgbf[to * (size_t)cc + (size_t)c] = (float)s / 765.0f;
  }
}

coh_status coh_solid_synthesize_box(coh_solid_plan *plan, const int32_t origin[3],
                                    const int32_t size[3], uint8_t *rgb8, float *rgbf,
                                    coh_solid_stats *stats) {
  if (!plan || !origin || !size)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid box: NULL plan, origin or size");
  coh_status st = COH_SUCCESS;
  for (int a = 0; a < 3; a++) {
    if (size[a] < 1)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid box: size[%d] = %d (>= 1)", a, size[a]);
    if ((st = check_coord(origin[a], "box")) != COH_SUCCESS ||
        (st = check_coord((int64_t)origin[a] + size[a], "box")) != COH_SUCCESS)
      return st;
  }
  const int T = plan->params.tile, cc = plan->cands->color_channels;
  uint16_t *sums = coh_malloc((size_t)T * (size_t)T * (size_t)T * (size_t)cc * sizeof(uint16_t),
                              "solid tile colours");
  if (!sums) return COH_ERROR_OUT_OF_MEMORY;
  if (stats) stats->requested += (size_t)size[0] * (size_t)size[1] * (size_t)size[2];
  for (int32_t tz = 0; tz < size[2] && st == COH_SUCCESS; tz += T)
    for (int32_t ty = 0; ty < size[1] && st == COH_SUCCESS; ty += T)
      for (int32_t tx = 0; tx < size[0] && st == COH_SUCCESS; tx += T) {
        solid_box tb = {{origin[0] + tx, origin[1] + ty, origin[2] + tz},
                        {size[0] - tx < T ? size[0] - tx : T, size[1] - ty < T ? size[1] - ty : T,
                         size[2] - tz < T ? size[2] - tz : T}};
        st = solid_synthesize_tile(plan, &tb, NULL, NULL, sums, stats);
        if (st != COH_SUCCESS) break;
        size_t i = 0;
        for (int z = 0; z < tb.n[2]; z++)
          for (int y = 0; y < tb.n[1]; y++)
            for (int x = 0; x < tb.n[0]; x++, i++) {
              size_t to = (size_t)(tx + x) +
                          (size_t)size[0] * ((size_t)(ty + y) + (size_t)size[1] * (size_t)(tz + z));
              store(sums, i, cc, rgb8, rgbf, to);
            }
      }
  free(sums);
  return st;
}

/* ---- voxel sets, grouped by tile ----------------------------------------------------------- */

typedef struct keyed {
  int32_t key[3];
  size_t index;
} keyed;

static int by_tile(const void *a, const void *b) {
  const keyed *x = a, *y = b;
  for (int i = 2; i >= 0; i--)
    if (x->key[i] != y->key[i]) return x->key[i] < y->key[i] ? -1 : 1;
  return x->index < y->index ? -1 : x->index > y->index;
}

typedef coh_status (*group_fn)(void *user, const solid_box *box, const uint8_t *mask,
                               const keyed *members, size_t count);

static coh_status group_voxels(const int32_t *xyz, size_t count, int T, group_fn fn, void *user) {
  coh_status st = COH_SUCCESS;
  keyed *k = coh_malloc(count * sizeof *k, "voxel order");
  uint8_t *mask = NULL;
  if (!k) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t i = 0; i < count; i++) {
    for (int a = 0; a < 3; a++) {
      COH_TRY(st, check_coord(xyz[3 * i + (size_t)a], "voxel"));
      k[i].key[a] = solid_floor_div(xyz[3 * i + (size_t)a], T);
    }
    k[i].index = i;
  }
  qsort(k, count, sizeof *k, by_tile);
  const double budget = (double)T * T * T;
  for (size_t s = 0; s < count;) {
    /* One tile's voxels, then the following tiles' too while the bounding box stays within one
     * tile's volume (thin sets such as axis-aligned cuts then share their coarse levels). */
    size_t e = s;
    int32_t lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
      lo[a] = INT32_MAX;
      hi[a] = INT32_MIN;
    }
    while (e < count) {
      size_t g = e + 1;
      while (g < count && !memcmp(k[g].key, k[e].key, sizeof k[e].key))
        g++;
      int32_t nlo[3], nhi[3];
      memcpy(nlo, lo, sizeof lo);
      memcpy(nhi, hi, sizeof hi);
      for (size_t i = e; i < g; i++)
        for (int a = 0; a < 3; a++) {
          int32_t v = xyz[3 * k[i].index + (size_t)a];
          if (v < nlo[a]) nlo[a] = v;
          if (v > nhi[a]) nhi[a] = v;
        }
      double vol = 1.0;
      for (int a = 0; a < 3; a++)
        vol *= (double)nhi[a] - nlo[a] + 1;
      if (e > s && vol > budget) break;
      memcpy(lo, nlo, sizeof lo);
      memcpy(hi, nhi, sizeof hi);
      e = g;
    }
    solid_box box;
    for (int a = 0; a < 3; a++) {
      box.o[a] = lo[a];
      box.n[a] = hi[a] - lo[a] + 1;
    }
    mask = coh_calloc((size_t)box.n[0] * (size_t)box.n[1] * (size_t)box.n[2], 1, "voxel mask");
    if (!mask) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (size_t i = s; i < e; i++) {
      const int32_t *v = xyz + 3 * k[i].index;
      mask[(size_t)(v[0] - box.o[0]) +
           (size_t)box.n[0] *
               ((size_t)(v[1] - box.o[1]) + (size_t)box.n[1] * (size_t)(v[2] - box.o[2]))] = 1;
    }
    COH_TRY(st, fn(user, &box, mask, k + s, e - s));
    free(mask);
    mask = NULL;
    s = e;
  }
cleanup:
  free(mask);
  free(k);
  return st;
}

typedef struct voxels_job {
  coh_solid_plan *plan;
  const int32_t *xyz;
  uint8_t *rgb8;
  float *rgbf;
  coh_solid_stats *stats;
} voxels_job;

static coh_status synth_group(void *user, const solid_box *box, const uint8_t *mask,
                              const keyed *members, size_t count) {
  voxels_job *job = user;
  const int cc = job->plan->cands->color_channels;
  const size_t n = (size_t)box->n[0] * (size_t)box->n[1] * (size_t)box->n[2];
  uint16_t *sums = coh_malloc(n * (size_t)cc * sizeof(uint16_t), "solid voxel colours");
  if (!sums) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = solid_synthesize_tile(job->plan, box, mask, NULL, sums, job->stats);
  if (st == COH_SUCCESS)
    for (size_t i = 0; i < count; i++) {
      const int32_t *v = job->xyz + 3 * members[i].index;
      size_t from = (size_t)(v[0] - box->o[0]) +
                    (size_t)box->n[0] * ((size_t)(v[1] - box->o[1]) +
                                         (size_t)box->n[1] * (size_t)(v[2] - box->o[2]));
      store(sums, from, cc, job->rgb8, job->rgbf, members[i].index);
    }
  free(sums);
  return st;
}

coh_status coh_solid_synthesize_voxels(coh_solid_plan *plan, const int32_t *xyz, size_t count,
                                       uint8_t *rgb8, float *rgbf, coh_solid_stats *stats) {
  if (!plan || (!xyz && count))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid voxels: NULL plan or coordinates");
  if (count == 0) return COH_SUCCESS;
  if (stats) stats->requested += count;
  voxels_job job = {plan, xyz, rgb8, rgbf, stats};
  return group_voxels(xyz, count, plan->params.tile, synth_group, &job);
}

typedef struct chain_job {
  const coh_solid_params *params;
  int levels;
  coh_solid_stats *stats;
} chain_job;

static coh_status chain_group(void *user, const solid_box *box, const uint8_t *mask,
                              const keyed *members, size_t count) {
  (void)members;
  (void)count;
  chain_job *job = user;
  solid_schedule sch;
  coh_status st =
      solid_schedule_build(box, mask, job->levels, job->params->passes, job->params->rule, &sch);
  if (st != COH_SUCCESS) return st;
  coh_solid_stats *s = job->stats;
  s->levels = job->levels;
  s->chain += sch.chain;
  s->tiles++;
  size_t bytes = 0;
  for (int d = 0; d < job->levels; d++) {
    const int slot = job->levels - 1 - d;
    s->level_voxels[slot] += sch.voxels[d];
    s->level_updates[slot] += sch.updates[d];
    const solid_box *b = &sch.level[d].box;
    bytes += (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2] * 26; /* mask + 2 states */
  }
  if (bytes > s->peak_bytes) s->peak_bytes = bytes;
  solid_schedule_free(&sch);
  return COH_SUCCESS;
}

coh_status coh_solid_chain(const coh_solid_params *params, int file_levels, const int32_t *xyz,
                           size_t count, coh_solid_stats *stats) {
  if (!params || !stats || (!xyz && count))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid chain: NULL argument");
  if (file_levels < 1 || file_levels > COH_SOLID_MAX_LEVELS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid chain: %d file levels", file_levels);
  int levels;
  coh_status st = solid_params_check(params, file_levels, &levels);
  if (st != COH_SUCCESS) return st;
  stats->requested += count;
  if (count == 0) return COH_SUCCESS;
  chain_job job = {params, levels, stats};
  return group_voxels(xyz, count, params->tile, chain_group, &job);
}
