/* Requests on the infinite volume: boxes, voxel sets, the dependency chain of a set. Large
 * requests are cut into tiles of at most `tile`^3 finest voxels (a box into sub-boxes, a voxel
 * set by floor(v / tile)); each tile is synthesised with its own exact dependency chain, so the
 * memory of a request is bounded by the tile's and the result does not depend on the cut. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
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

static size_t box_voxels(const solid_box *b) {
  return (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
}

/* The tiles of a request: their boxes, masks (NULL: the whole box) and where results go. */
typedef struct tile_job {
  size_t count;
  const solid_box *boxes;
  coh_status (*mask)(void *user, size_t i, uint8_t **mask);
  void (*store)(void *user, size_t i, const uint16_t *sums);
  void *user;
} tile_job;

typedef struct box_user {
  const coh_solid_plan *plan;
  const solid_box *boxes;
  const int32_t *origin, *size;
  uint8_t *rgb8;
  float *rgbf;
} box_user;

static coh_status box_mask(void *user, size_t i, uint8_t **mask) {
  (void)user;
  (void)i;
  *mask = NULL; /* the whole tile */
  return COH_SUCCESS;
}

static void box_store(void *user, size_t t, const uint16_t *sums) {
  const box_user *u = user;
  const solid_box *tb = &u->boxes[t];
  const int cc = u->plan->cands->color_channels;
  size_t i = 0;
  for (int z = 0; z < tb->n[2]; z++)
    for (int y = 0; y < tb->n[1]; y++)
      for (int x = 0; x < tb->n[0]; x++, i++) {
        const int32_t r[3] = {tb->o[0] - u->origin[0] + x, tb->o[1] - u->origin[1] + y,
                              tb->o[2] - u->origin[2] + z};
        size_t to =
            (size_t)r[0] + (size_t)u->size[0] * ((size_t)r[1] + (size_t)u->size[1] * (size_t)r[2]);
        store(sums, i, cc, u->rgb8, u->rgbf, to);
      }
}

static coh_status synth_tiles(coh_solid_plan *plan, const tile_job *job, coh_solid_stats *stats);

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
  const int T = plan->params.tile;
  size_t nt = 1;
  for (int a = 0; a < 3; a++)
    nt *= (size_t)((size[a] + T - 1) / T);
  solid_box *boxes = coh_malloc(nt * sizeof *boxes, "tile boxes");
  if (!boxes) return COH_ERROR_OUT_OF_MEMORY;
  size_t t = 0;
  for (int32_t tz = 0; tz < size[2]; tz += T)
    for (int32_t ty = 0; ty < size[1]; ty += T)
      for (int32_t tx = 0; tx < size[0]; tx += T, t++) {
        const solid_box tb = {{origin[0] + tx, origin[1] + ty, origin[2] + tz},
                              {size[0] - tx < T ? size[0] - tx : T,
                               size[1] - ty < T ? size[1] - ty : T,
                               size[2] - tz < T ? size[2] - tz : T}};
        boxes[t] = tb;
      }
  if (stats) stats->requested += (size_t)size[0] * (size_t)size[1] * (size_t)size[2];
  box_user u = {plan, boxes, origin, size, rgb8, rgbf};
  tile_job job = {nt, boxes, box_mask, box_store, &u};
  st = synth_tiles(plan, &job, stats);
  free(boxes);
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

/* A group of voxels synthesised as one tile: members k[s..e) and their bounding box. */
typedef struct group {
  solid_box box;
  size_t s, e;
} group;

/* Sorts the voxels by tile (floor(v / T)) and cuts them into groups: one tile's voxels, then the
 * following tiles' too while the bounding box stays within one tile's volume (thin sets such as
 * axis-aligned cuts then share their coarse levels). */
static coh_status make_groups(const int32_t *xyz, size_t count, int T, keyed **keys, group **groups,
                              size_t *ngroups) {
  coh_status st = COH_SUCCESS;
  keyed *k = coh_malloc(count * sizeof *k, "voxel order");
  group *g = coh_malloc(count * sizeof *g, "voxel groups");
  size_t ng = 0;
  if (!k || !g) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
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
    size_t e = s;
    int32_t lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
      lo[a] = INT32_MAX;
      hi[a] = INT32_MIN;
    }
    while (e < count) {
      size_t f = e + 1;
      while (f < count && !memcmp(k[f].key, k[e].key, sizeof k[e].key))
        f++;
      int32_t nlo[3], nhi[3];
      memcpy(nlo, lo, sizeof lo);
      memcpy(nhi, hi, sizeof hi);
      for (size_t i = e; i < f; i++)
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
      e = f;
    }
    for (int a = 0; a < 3; a++) {
      g[ng].box.o[a] = lo[a];
      g[ng].box.n[a] = hi[a] - lo[a] + 1;
    }
    g[ng].s = s;
    g[ng].e = e;
    ng++;
    s = e;
  }
cleanup:
  if (st != COH_SUCCESS) {
    free(k);
    free(g);
    k = NULL;
    g = NULL;
    ng = 0;
  }
  *keys = k;
  *groups = g;
  *ngroups = ng;
  return st;
}

static coh_status group_mask(const int32_t *xyz, const keyed *k, const group *g, uint8_t **out) {
  const solid_box *box = &g->box;
  uint8_t *mask =
      coh_calloc((size_t)box->n[0] * (size_t)box->n[1] * (size_t)box->n[2], 1, "voxel mask");
  *out = mask;
  if (!mask) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t i = g->s; i < g->e; i++) {
    const int32_t *v = xyz + 3 * k[i].index;
    mask[(size_t)(v[0] - box->o[0]) +
         (size_t)box->n[0] *
             ((size_t)(v[1] - box->o[1]) + (size_t)box->n[1] * (size_t)(v[2] - box->o[2]))] = 1;
  }
  return COH_SUCCESS;
}

/* Copies a group's colour sums to the caller's arrays. */
static void store_group(const coh_solid_plan *plan, const int32_t *xyz, const keyed *k,
                        const group *g, const uint16_t *sums, uint8_t *rgb8, float *rgbf) {
  const int cc = plan->cands->color_channels;
  const solid_box *box = &g->box;
  for (size_t i = g->s; i < g->e; i++) {
    const int32_t *v = xyz + 3 * k[i].index;
    size_t from = (size_t)(v[0] - box->o[0]) +
                  (size_t)box->n[0] *
                      ((size_t)(v[1] - box->o[1]) + (size_t)box->n[1] * (size_t)(v[2] - box->o[2]));
    store(sums, from, cc, rgb8, rgbf, k[i].index);
  }
}

/* row[x] = max(row[x], src[x]): a voxel of the union runs the stages of the group needing it
 * longest. Zero runs of src (most of a thin set's box) are skipped 8 bytes at a time. */
static void max_row(uint8_t *row, const uint8_t *src, int n) {
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    uint64_t v;
    memcpy(&v, src + x, sizeof v);
    if (!v) continue;
    for (int i = x; i < x + 8; i++)
      if (src[i] > row[i]) row[i] = src[i];
  }
  for (; x < n; x++)
    if (src[x] > row[x]) row[x] = src[x];
}

/* u->need over u->box (which holds every group's level-d box): the union of the groups' masks. */
static coh_status union_level(const solid_schedule *sch, size_t ng, int d, solid_mask_level *u) {
  u->need = coh_calloc(box_voxels(&u->box), 1, "shared mask");
  if (!u->need) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t i = 0; i < ng; i++) {
    const solid_mask_level *m = &sch[i].level[d];
    for (int z = 0; z < m->box.n[2]; z++)
      for (int y = 0; y < m->box.n[1]; y++) {
        uint8_t *row =
            u->need + (size_t)(m->box.o[0] - u->box.o[0]) +
            (size_t)u->box.n[0] * ((size_t)(m->box.o[1] + y - u->box.o[1]) +
                                   (size_t)u->box.n[1] * (size_t)(m->box.o[2] + z - u->box.o[2]));
        max_row(row, m->need + (size_t)m->box.n[0] * ((size_t)y + (size_t)m->box.n[1] * (size_t)z),
                m->box.n[0]);
      }
  }
  return COH_SUCCESS;
}

/* Groups sharing their coarse levels (the coarse-level cache of §7.5.2 within a request, which
 * leaves the volume's definition unchanged): every group's schedule is built, the union of their
 * masks is taken at the levels ds.. where its bounding box stays within 2 max(tile, 64)^3, those
 * levels are synthesised once, and each group continues from them. Returns COH_SUCCESS with
 * *done = 0 when sharing does not apply (one group, no level to share, schedules too large). */

/* Whether the cache holds the final values of every voxel that the schedules' level dc + 1 reads
 * at level dc (need >= final in the union of the schedules at dc). */
static int cache_covers(const solid_cache *cache, const solid_schedule *sch, size_t ng) {
  if (!cache || !cache->need) return 0;
  const int dc = cache->shared.ds, final = cache->final;
  const solid_box *cb = &cache->shared.box;
  for (size_t i = 0; i < ng; i++) {
    if (sch[i].stages + 1 != final || sch[i].levels <= dc) return 0;
    const solid_mask_level *m = &sch[i].level[dc];
    size_t j = 0;
    for (int z = 0; z < m->box.n[2]; z++)
      for (int y = 0; y < m->box.n[1]; y++)
        for (int x = 0; x < m->box.n[0]; x++, j++) {
          if (m->need[j] < final) continue;
          const int32_t r[3] = {m->box.o[0] + x - cb->o[0], m->box.o[1] + y - cb->o[1],
                                m->box.o[2] + z - cb->o[2]};
          if (r[0] < 0 || r[0] >= cb->n[0] || r[1] < 0 || r[1] >= cb->n[1] || r[2] < 0 ||
              r[2] >= cb->n[2])
            return 0;
          if (cache->need[(size_t)r[0] +
                          (size_t)cb->n[0] * ((size_t)r[1] + (size_t)cb->n[1] * (size_t)r[2])] <
              final)
            return 0;
        }
  }
  return 1;
}

/* Keeps a request's shared state (and its host mask) as the plan's cache, unless a region is
 * pinned there. Takes sh and need over. */
static coh_status keep_cache(coh_solid_plan *plan, solid_shared *sh, uint8_t **need, int final) {
  if (plan->cache && plan->cache->pinned) return COH_SUCCESS;
  if (!plan->cache) {
    plan->cache = coh_calloc(1, sizeof *plan->cache, "coarse-level cache");
    if (!plan->cache) return COH_ERROR_OUT_OF_MEMORY;
  }
  solid_cache_clear(plan->cache);
  plan->cache->shared = *sh;
  memset(sh, 0, sizeof *sh);
  plan->cache->need = *need;
  *need = NULL;
  plan->cache->final = final;
  return COH_SUCCESS;
}

static coh_status synth_shared(coh_solid_plan *plan, const tile_job *job, coh_solid_stats *stats,
                               int *done) {
  coh_status st = COH_SUCCESS;
  const int L = plan->levels, T = plan->params.tile > 64 ? plan->params.tile : 64;
  const double share_budget = 2.0 * T * T * T; /* voxels of a shared level's box (~16 MB) */
  const size_t budget_bytes = (size_t)128 << 20;
  solid_schedule *sch = NULL, uni;
  solid_shared sh;
  uint8_t *mask = NULL;
  uint16_t *sums = NULL;
  size_t built = 0, bytes = 0;
  memset(&uni, 0, sizeof uni);
  memset(&sh, 0, sizeof sh);
  *done = 0;
  const size_t ng = job->count;
  const int cached = plan->cache && plan->cache->need;
  if ((ng < 2 && !cached) || L < 2) return COH_SUCCESS;
  sch = coh_calloc(ng, sizeof *sch, "tile schedules");
  if (!sch) return COH_ERROR_OUT_OF_MEMORY;
  const double t0 = coh_now_seconds();
  int32_t lo[COH_SOLID_MAX_LEVELS][3], hi[COH_SOLID_MAX_LEVELS][3];
  for (int d = 0; d < L; d++)
    for (int a = 0; a < 3; a++) {
      lo[d][a] = INT32_MAX;
      hi[d][a] = INT32_MIN;
    }
  for (; built < ng; built++) {
    COH_TRY(st, job->mask(job->user, built, &mask));
    COH_TRY(st, solid_schedule_build(&job->boxes[built], mask, L, plan->params.passes,
                                     plan->params.rule, &sch[built]));
    free(mask);
    mask = NULL;
    for (int d = 0; d < L; d++) {
      const solid_box *b = &sch[built].level[d].box;
      bytes += box_voxels(b);
      for (int a = 0; a < 3; a++) {
        if (b->o[a] < lo[d][a]) lo[d][a] = b->o[a];
        if (b->o[a] + b->n[a] > hi[d][a]) hi[d][a] = b->o[a] + b->n[a];
      }
    }
    if (bytes > budget_bytes) goto cleanup; /* not done: the groups go one by one */
  }
  const solid_shared *from = &sh;
  if (cache_covers(plan->cache, sch, ng)) {
    from = &plan->cache->shared;
    if (stats) {
      stats->seconds_mask += coh_now_seconds() - t0;
      stats->cache_hits++;
    }
    goto tiles;
  }
  if (ng < 2) goto cleanup; /* one tile, not cached: it goes alone */
  int ds = L;
  while (ds - 1 >= 1) {
    double vol = 1.0;
    for (int a = 0; a < 3; a++)
      vol *= (double)hi[ds - 1][a] - lo[ds - 1][a];
    /* a shared box the kernels' groups cannot index would fail where the tiles alone succeed */
    if (vol > share_budget || vol >= (double)SOLID_MAX_GROUP_START) break;
    ds--;
  }
  if (ds >= L) goto cleanup; /* not even the start level fits */
  uni.levels = L;
  uni.passes = plan->params.passes;
  uni.rule = plan->params.rule;
  uni.stages = sch[0].stages;
  for (int d = ds; d < L; d++) {
    solid_mask_level *u = &uni.level[d];
    for (int a = 0; a < 3; a++) {
      u->box.o[a] = lo[d][a];
      u->box.n[a] = hi[d][a] - lo[d][a];
    }
    COH_TRY(st, union_level(sch, ng, d, u));
    size_t chain;
    solid_level_counts(u, uni.passes, uni.rule, &uni.voxels[d], &uni.updates[d], &chain);
  }
  if (stats) stats->seconds_mask += coh_now_seconds() - t0;
  COH_TRY(st, solid_synthesize_shared(plan, &uni, ds, &sh, stats));
tiles:
  for (size_t i = 0; i < ng; i++) {
    const int cc = plan->cands->color_channels;
    sums = coh_malloc(box_voxels(&job->boxes[i]) * (size_t)cc * sizeof(uint16_t), "solid colours");
    if (!sums) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    COH_TRY(st, solid_synthesize_scheduled(plan, &sch[i], &job->boxes[i], from, NULL, sums, stats));
    job->store(job->user, i, sums);
    free(sums);
    sums = NULL;
  }
  *done = 1;
  if (from == &sh) COH_TRY(st, keep_cache(plan, &sh, &uni.level[sh.ds].need, uni.stages + 1));
cleanup:
  free(mask);
  free(sums);
  solid_shared_free(&sh);
  solid_schedule_free(&uni);
  for (size_t i = 0; i < built; i++)
    solid_schedule_free(&sch[i]);
  if (built < ng && sch) solid_schedule_free(&sch[built]);
  free(sch);
  return st;
}

coh_status coh_solid_cache_region(coh_solid_plan *plan, const int32_t origin[3],
                                  const int32_t size[3], coh_solid_stats *stats) {
  if (!plan || !origin || !size)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cache region: NULL plan, origin or size");
  coh_status st = COH_SUCCESS;
  double voxels = 1.0;
  for (int a = 0; a < 3; a++) {
    if (size[a] < 1)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cache region: size[%d] = %d (>= 1)", a,
                      size[a]);
    if ((st = check_coord(origin[a], "cache region")) != COH_SUCCESS ||
        (st = check_coord((int64_t)origin[a] + size[a], "cache region")) != COH_SUCCESS)
      return st;
    voxels *= size[a];
  }
  if (voxels > 512.0 * 512.0 * 512.0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid cache region: %.0f voxels (at most 512^3: its coarse levels are kept)",
                    voxels);
  if (plan->levels < 2) return COH_SUCCESS; /* nothing coarser than the finest level */
  const solid_box want = {{origin[0], origin[1], origin[2]}, {size[0], size[1], size[2]}};
  solid_schedule sch;
  solid_shared sh;
  memset(&sh, 0, sizeof sh);
  const double t0 = coh_now_seconds();
  st =
      solid_schedule_build(&want, NULL, plan->levels, plan->params.passes, plan->params.rule, &sch);
  if (st != COH_SUCCESS) return st;
  if (stats) stats->seconds_mask += coh_now_seconds() - t0;
  st = solid_synthesize_shared(plan, &sch, 1, &sh, stats);
  if (st == COH_SUCCESS && plan->cache) plan->cache->pinned = 0; /* a new region replaces it */
  if (st == COH_SUCCESS) st = keep_cache(plan, &sh, &sch.level[1].need, sch.stages + 1);
  if (st == COH_SUCCESS) plan->cache->pinned = 1;
  solid_shared_free(&sh);
  solid_schedule_free(&sch);
  return st;
}

void coh_solid_cache_drop(coh_solid_plan *plan) {
  if (plan && plan->cache) solid_cache_clear(plan->cache);
}

typedef struct voxels_user {
  const coh_solid_plan *plan;
  const int32_t *xyz;
  const keyed *k;
  const group *g;
  uint8_t *rgb8;
  float *rgbf;
} voxels_user;

static coh_status voxels_mask(void *user, size_t i, uint8_t **mask) {
  const voxels_user *u = user;
  return group_mask(u->xyz, u->k, &u->g[i], mask);
}

static void voxels_store(void *user, size_t i, const uint16_t *sums) {
  const voxels_user *u = user;
  store_group(u->plan, u->xyz, u->k, &u->g[i], sums, u->rgb8, u->rgbf);
}

/* Each tile alone (no sharing). */
static coh_status synth_each(coh_solid_plan *plan, const tile_job *job, coh_solid_stats *stats) {
  coh_status st = COH_SUCCESS;
  uint8_t *mask = NULL;
  uint16_t *sums = NULL;
  const int cc = plan->cands->color_channels;
  for (size_t i = 0; i < job->count; i++) {
    COH_TRY(st, job->mask(job->user, i, &mask));
    sums = coh_malloc(box_voxels(&job->boxes[i]) * (size_t)cc * sizeof(uint16_t), "solid colours");
    if (!sums) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    COH_TRY(st, solid_synthesize_tile(plan, &job->boxes[i], mask, NULL, sums, stats));
    job->store(job->user, i, sums);
    free(mask);
    free(sums);
    mask = NULL;
    sums = NULL;
  }
cleanup:
  free(mask);
  free(sums);
  return st;
}

static coh_status synth_tiles(coh_solid_plan *plan, const tile_job *job, coh_solid_stats *stats) {
  int done = 0;
  coh_status st = COH_SUCCESS;
  if (plan->params.share_coarse) st = synth_shared(plan, job, stats, &done);
  if (st == COH_SUCCESS && !done) st = synth_each(plan, job, stats);
  return st;
}

coh_status coh_solid_synthesize_voxels(coh_solid_plan *plan, const int32_t *xyz, size_t count,
                                       uint8_t *rgb8, float *rgbf, coh_solid_stats *stats) {
  if (!plan || (!xyz && count))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid voxels: NULL plan or coordinates");
  if (count == 0) return COH_SUCCESS;
  coh_status st = COH_SUCCESS;
  keyed *k = NULL;
  group *g = NULL;
  solid_box *boxes = NULL;
  size_t ng = 0;
  COH_TRY(st, make_groups(xyz, count, plan->params.tile, &k, &g, &ng));
  if (stats) stats->requested += count;
  boxes = coh_malloc(ng * sizeof *boxes, "tile boxes");
  if (!boxes) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < ng; i++)
    boxes[i] = g[i].box;
  voxels_user u = {plan, xyz, k, g, rgb8, rgbf};
  tile_job job = {ng, boxes, voxels_mask, voxels_store, &u};
  st = synth_tiles(plan, &job, stats);
cleanup:
  free(boxes);
  free(k);
  free(g);
  return st;
}

static coh_status chain_group(const coh_solid_params *params, int levels, const solid_box *box,
                              const uint8_t *mask, coh_solid_stats *s) {
  solid_schedule sch;
  coh_status st = solid_schedule_build(box, mask, levels, params->passes, params->rule, &sch);
  if (st != COH_SUCCESS) return st;
  s->levels = levels;
  s->chain += sch.chain;
  s->tiles++;
  size_t bytes = 0;
  for (int d = 0; d < levels; d++) {
    const int slot = levels - 1 - d;
    s->level_voxels[slot] += sch.voxels[d];
    s->level_updates[slot] += sch.updates[d];
    bytes += box_voxels(&sch.level[d].box) * 26; /* mask + 2 states */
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
  keyed *k = NULL;
  group *g = NULL;
  uint8_t *mask = NULL;
  size_t ng = 0;
  COH_TRY(st, make_groups(xyz, count, params->tile, &k, &g, &ng));
  for (size_t i = 0; i < ng; i++) {
    COH_TRY(st, group_mask(xyz, k, &g[i], &mask));
    COH_TRY(st, chain_group(params, levels, &g[i].box, mask, stats));
    free(mask);
    mask = NULL;
  }
cleanup:
  free(mask);
  free(k);
  free(g);
  return st;
}
