/* Synthesis of one tile (§7.4.1 with the masks of §7.4.2): ComputeMask, then from the start
 * level: tiling + jitter, the correction stages, and per finer level coordinate inheritance and
 * its stages; finally the colours of the requested box. Each stage reads one state buffer and
 * writes the other (a voxel a stage does not compute is copied), so a stage's reads never see
 * its own writes and the result is the same in any execution order. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "solid/synth.h"

typedef struct accounting {
  size_t live, peak;
} accounting;

static void take(accounting *a, size_t bytes) {
  a->live += bytes;
  if (a->live > a->peak) a->peak = a->live;
}

static size_t count_of(const solid_box *b) {
  return (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
}

/* Waits for the device when phase timings are wanted, and adds the seconds since *t to *into. */
static coh_status lap(coh_solid_plan *plan, coh_solid_stats *stats, double *t, double *into) {
  if (!stats || !stats->time_phases) return COH_SUCCESS;
  coh_status st = coh_ctx_finish(plan->ctx);
  double now = coh_now_seconds();
  *into += now - *t;
  *t = now;
  return st;
}

/* A buffer zeroed on the device (values a kernel leaves alone, or reads only for lanes it drops,
 * should not be whatever memory held). */
static coh_status create_zeroed(coh_ctx *ctx, size_t bytes, coh_buffer **b) {
  coh_status st = coh_buffer_create(ctx, bytes, b);
  if (st == COH_SUCCESS) st = coh_buffer_fill_zero(ctx, *b, 0, bytes);
  if (st != COH_SUCCESS) coh_buffer_destroy(b);
  return st;
}

/* A growing host list of groups. */
typedef struct group_list {
  uint32_t *v;
  size_t n, cap;
} group_list;

static coh_status push_group(group_list *l, uint32_t group) {
  if (l->n == l->cap) {
    const size_t cap = l->cap ? 2 * l->cap : 4096;
    uint32_t *v = realloc(l->v, cap * sizeof *v);
    if (!v) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "solid: voxel groups (%zu)", cap);
    l->v = v;
    l->cap = cap;
  }
  l->v[l->n++] = group;
  return COH_SUCCESS;
}

/* Appends the groups of the voxels with need >= t along `axis` to list (NULL: counts only);
 * *groups and *voxels = their numbers. One pass in memory order: along y or z, each line keeps its
 * open run (start, length) while the scan moves on. */
static coh_status groups_of(const solid_mask_level *level, int t, int axis, group_list *list,
                            size_t *groups, size_t *voxels) {
  const uint8_t *need = level->need;
  const int32_t *nb = level->box.n;
  const size_t n = count_of(&level->box);
  size_t g = 0, v = 0;
  coh_status st = COH_SUCCESS;
  if (axis == 0) { /* runs of consecutive box indices */
    for (size_t i = 0; i < n && st == COH_SUCCESS;) {
      if (need[i] < t) {
        uint64_t word = 1; /* most of a slanted set's box is need = 0: skip it 8 at a time */
        if ((i & 7) == 0 && i + 8 <= n) memcpy(&word, need + i, sizeof word);
        i += word == 0 ? 8 : 1;
        continue;
      }
      const size_t start = i;
      while (i < n && i - start < SOLID_LANES && need[i] >= t)
        i++;
      if (list) st = push_group(list, (uint32_t)(start << 4 | (i - start - 1)));
      g++;
      v += i - start;
    }
    *groups = g;
    *voxels = v;
    return st;
  }
  const size_t lines = axis == 1 ? (size_t)nb[0] : (size_t)nb[0] * (size_t)nb[1];
  uint32_t *start = coh_malloc(lines * sizeof(uint32_t), "voxel runs");
  uint8_t *len = coh_calloc(lines, 1, "voxel runs");
  if (!start || !len) {
    free(start);
    free(len);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  size_t i = 0;
  for (int z = 0; z < nb[2]; z++)
    for (int y = 0; y < nb[1]; y++)
      for (int x = 0; x < nb[0] && st == COH_SUCCESS; x++, i++) {
        const size_t key = axis == 1 ? (size_t)x : (size_t)x + (size_t)nb[0] * (size_t)y;
        const int last = axis == 1 ? y == nb[1] - 1 : z == nb[2] - 1;
        if (need[i] >= t) {
          if (len[key] == 0) start[key] = (uint32_t)i;
          len[key]++;
          v++;
        }
        if (len[key] && (need[i] < t || len[key] == SOLID_LANES || last)) {
          if (list) st = push_group(list, start[key] << 4 | (uint32_t)(len[key] - 1));
          g++;
          len[key] = 0;
        }
      }
  free(start);
  free(len);
  *groups = g;
  *voxels = v;
  return st;
}

coh_status solid_groups_create(coh_ctx *ctx, const solid_mask_level *level, int stages,
                               solid_groups *out) {
  memset(out, 0, sizeof *out);
  const size_t n = count_of(&level->box);
  if (stages > SOLID_MAX_STAGES)
    return coh_fail(COH_ERROR_INTERNAL, "solid: %d stages (at most %d)", stages, SOLID_MAX_STAGES);
  if (n >= SOLID_MAX_GROUP_START)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "solid: a level box of %zu voxels (below 2^28 supported; use a smaller --tile)",
                    n);
  group_list list = {NULL, 0, 0};
  coh_status st = COH_SUCCESS;
  for (int t = 1; t <= stages + 1 && st == COH_SUCCESS; t++) {
    /* along x, unless its lanes are less than half full and y or z gives fewer groups */
    size_t groups, voxels, other_groups, other_voxels;
    int axis = 0;
    out->offset[t - 1] = list.n;
    st = groups_of(level, t, 0, &list, &groups, &voxels);
    for (int a = 1; a < 3 && st == COH_SUCCESS && 2 * voxels < groups * SOLID_LANES; a++) {
      st = groups_of(level, t, a, NULL, &other_groups, &other_voxels);
      if (st == COH_SUCCESS && other_groups < groups) {
        groups = other_groups;
        axis = a;
      }
    }
    if (st == COH_SUCCESS && axis != 0) {
      list.n = out->offset[t - 1];
      st = groups_of(level, t, axis, &list, &groups, &voxels);
    }
    out->axis[t - 1] = axis;
    out->count[t - 1] = groups;
  }
  const size_t bytes = (list.n ? list.n : 1) * sizeof(uint32_t);
  if (st == COH_SUCCESS) st = coh_buffer_create(ctx, bytes, &out->buffer);
  if (st == COH_SUCCESS && list.n)
    st = coh_buffer_write(ctx, out->buffer, 0, list.n * sizeof(uint32_t), list.v);
  out->bytes = bytes;
  free(list.v);
  if (st != COH_SUCCESS) solid_groups_free(out);
  return st;
}

void solid_groups_free(solid_groups *g) {
  if (!g) return;
  coh_buffer_destroy(&g->buffer);
  memset(g, 0, sizeof *g);
}

/* The probe's usage counts: every exemplar coordinate of the voxels whose final values this
 * level holds (need >= final). */
static coh_status count_usage(coh_solid_plan *plan, coh_buffer *state, const uint8_t *need,
                              size_t n, int d, int final) {
  uint32_t *host = coh_malloc(n * 12, "probe state");
  if (!host) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = coh_buffer_read(plan->ctx, state, 0, n * 12, host);
  const coh_solid_cands *c = plan->cands;
  for (size_t i = 0; i < n && st == COH_SUCCESS; i++) {
    if (need[i] < final) continue;
    for (int e = 0; e < 3; e++) {
      const int set = c->shared ? 0 : e;
      const solid_level *lv = &c->level[d][set];
      const uint32_t px = host[3 * i + (size_t)e];
      if (px >= (uint32_t)(lv->w * lv->h)) {
        st = coh_fail(COH_ERROR_INTERNAL, "solid probe: coordinate %u outside level %d", px, d);
        break;
      }
      plan->usage[d][set][px]++;
    }
  }
  free(host);
  return st;
}

/* Runs levels d_hi down to d_lo of a schedule. At d_hi = L - 1 the level is initialised (tiling +
 * jitter), else upsampled from *prev (state over *prev_box with needs *prev_need), which is
 * destroyed after use when own_parent. On return *prev, *prev_need, *prev_box hold level d_lo. */
static coh_status run_levels(coh_solid_plan *plan, const solid_schedule *sch, int d_hi, int d_lo,
                             coh_buffer **prev, coh_buffer **prev_need, solid_box *prev_box,
                             int own_parent, accounting *acc, coh_solid_stats *stats, double *t) {
  coh_status st = COH_SUCCESS;
  coh_buffer *a = NULL, *b = NULL, *need = NULL, *col = NULL;
  solid_groups groups;
  memset(&groups, 0, sizeof groups);
  double dummy = 0.0;
  const int L = plan->levels;
  const coh_solid_params *p = &plan->params;
  const int Q = sch->stages;
  for (int d = d_hi; d >= d_lo; d--) {
    const solid_box *lb = &sch->level[d].box;
    const size_t n = count_of(lb);
    /* a box too large for the kernels' 32-bit indices fails before its buffers are zeroed */
    if (solid_col_bytes(lb, plan->cands->channels) / sizeof(uint16_t) > (size_t)INT32_MAX / 3) {
      st = coh_fail(COH_ERROR_UNSUPPORTED,
                    "solid: a level box of %zu voxels exceeds the kernels' 32-bit indices (use a "
                    "smaller --tile)",
                    n);
      goto cleanup;
    }
    COH_TRY(st, solid_groups_create(plan->ctx, &sch->level[d], Q, &groups));
    COH_TRY(st, coh_buffer_create(plan->ctx, n, &need));
    COH_TRY(st, coh_buffer_write(plan->ctx, need, 0, n, sch->level[d].need));
    COH_TRY(st, create_zeroed(plan->ctx, n * 12, &a)); /* upsampling skips need = 0 */
    COH_TRY(st, create_zeroed(plan->ctx, n * 12, &b)); /* not all its voxels are written */
    const size_t ncol = solid_col_bytes(lb, plan->cands->channels);
    if (Q > 0) COH_TRY(st, create_zeroed(plan->ctx, ncol, &col));
    take(acc, n * 25 + (Q > 0 ? ncol : 0) + groups.bytes);
    if (d == L - 1) {
      COH_TRY(st, solid_enqueue_init(plan, a, need, lb, d));
      COH_TRY(st, lap(plan, stats, t, stats ? &stats->seconds_init : &dummy));
    } else {
      COH_TRY(st, solid_enqueue_upsample(plan, *prev, *prev_need, prev_box, a, need, &groups, lb, d,
                                         Q + 1));
      COH_TRY(st, lap(plan, stats, t, stats ? &stats->seconds_upsample : &dummy));
      if (own_parent) {
        coh_buffer_destroy(prev);
        coh_buffer_destroy(prev_need);
        acc->live -= count_of(prev_box) * 13;
      }
      *prev = *prev_need = NULL;
      own_parent = 1;
    }
    double tl = *t;
    for (int q = 1; q <= Q; q++) {
      COH_TRY(st, solid_enqueue_color_stage(plan, a, need, &groups, lb, col, d, q));
      COH_TRY(st, solid_enqueue_correct(plan, a, b, need, &groups, col, lb, d, q,
                                        solid_stage_class(q, p->rule)));
      coh_buffer *tmp = a;
      a = b;
      b = tmp;
    }
    COH_TRY(st, lap(plan, stats, t, stats ? &stats->seconds_correct : &dummy));
    if (plan->usage[d][0]) COH_TRY(st, count_usage(plan, a, sch->level[d].need, n, d, Q + 1));
    if (stats) {
      const int slot = L - 1 - d;            /* coarsest first */
      stats->seconds_level[slot] += *t - tl; /* 0 unless stats->time_phases */
      stats->level_voxels[slot] += sch->voxels[d];
      stats->level_updates[slot] += sch->updates[d];
    }
    coh_buffer_destroy(&b);
    coh_buffer_destroy(&col);
    acc->live -= n * 12 + (Q > 0 ? ncol : 0) + groups.bytes;
    solid_groups_free(&groups);
    *prev = a;
    a = NULL;
    *prev_need = need;
    need = NULL;
    *prev_box = *lb;
  }
cleanup:
  solid_groups_free(&groups);
  coh_buffer_destroy(&col);
  coh_buffer_destroy(&a);
  coh_buffer_destroy(&b);
  coh_buffer_destroy(&need);
  return st;
}

coh_status solid_synthesize_shared(coh_solid_plan *plan, const solid_schedule *sch, int ds,
                                   solid_shared *out, coh_solid_stats *stats) {
  memset(out, 0, sizeof *out);
  accounting acc = {0, 0};
  const double t0 = coh_now_seconds();
  double t = t0;
  coh_status st = run_levels(plan, sch, plan->levels - 1, ds, &out->state, &out->need, &out->box, 1,
                             &acc, stats, &t);
  out->ds = ds;
  out->bytes = acc.peak;
  if (stats) stats->seconds_total += coh_now_seconds() - t0; /* t moves only with phase timings */
  if (st != COH_SUCCESS) solid_shared_free(out);
  return st;
}

void solid_shared_free(solid_shared *sh) {
  if (!sh) return;
  coh_buffer_destroy(&sh->state);
  coh_buffer_destroy(&sh->need);
  memset(sh, 0, sizeof *sh);
}

void solid_cache_clear(solid_cache *cache) {
  solid_shared_free(&cache->shared);
  free(cache->need);
  memset(cache, 0, sizeof *cache);
}

coh_status solid_synthesize_scheduled(coh_solid_plan *plan, const solid_schedule *sch,
                                      const solid_box *want, const solid_shared *shared,
                                      uint32_t *triples, uint16_t *sums, coh_solid_stats *stats) {
  coh_status st = COH_SUCCESS;
  coh_buffer *prev = NULL, *prev_need = NULL, *out = NULL;
  uint32_t *host_state = NULL;
  accounting acc = {shared ? shared->bytes : 0, shared ? shared->bytes : 0};
  solid_box prev_box = {{0, 0, 0}, {0, 0, 0}};
  const double t_start = coh_now_seconds();
  double t = t_start;
  const int L = plan->levels;
  int d_hi = L - 1;
  for (int d = 0; d < (shared ? shared->ds : L); d++)
    take(&acc, count_of(&sch->level[d].box));
  if (shared) { /* continue from the shared state of level ds (not ours to destroy) */
    d_hi = shared->ds - 1;
    prev = shared->state;
    prev_need = shared->need;
    prev_box = shared->box;
  }
  st =
      run_levels(plan, sch, d_hi, 0, &prev, &prev_need, &prev_box, shared == NULL, &acc, stats, &t);
  if (st != COH_SUCCESS) {
    if (shared && prev == shared->state) prev = prev_need = NULL;
    goto cleanup;
  }

  const solid_box *fb = &sch->level[0].box;
  const int CC = plan->cands->color_channels;
  if (sums) {
    const size_t nc = count_of(want) * (size_t)CC * sizeof(uint16_t);
    COH_TRY(st, coh_buffer_create(plan->ctx, nc, &out));
    take(&acc, nc);
    COH_TRY(st, solid_enqueue_color(plan, prev, fb, out, want, 0, CC));
    double dummy = 0.0;
    COH_TRY(st, lap(plan, stats, &t, stats ? &stats->seconds_color : &dummy));
    COH_TRY(st, coh_buffer_read(plan->ctx, out, 0, nc, sums));
  }
  if (triples) {
    const size_t n = count_of(fb);
    host_state = coh_malloc(n * 12, "solid state");
    if (!host_state) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    take(&acc, n * 12);
    COH_TRY(st, coh_buffer_read(plan->ctx, prev, 0, n * 12, host_state));
    size_t i = 0;
    for (int z = 0; z < want->n[2]; z++)
      for (int y = 0; y < want->n[1]; y++)
        for (int x = 0; x < want->n[0]; x++, i++) {
          const int r[3] = {want->o[0] + x - fb->o[0], want->o[1] + y - fb->o[1],
                            want->o[2] + z - fb->o[2]};
          if (r[0] < 0 || r[0] >= fb->n[0] || r[1] < 0 || r[1] >= fb->n[1] || r[2] < 0 ||
              r[2] >= fb->n[2]) {
            memset(triples + 3 * i, 0, 12); /* outside the mask's box: not requested */
            continue;
          }
          size_t j =
              (size_t)r[0] + (size_t)fb->n[0] * ((size_t)r[1] + (size_t)fb->n[1] * (size_t)r[2]);
          memcpy(triples + 3 * i, host_state + 3 * j, 12);
        }
  }
  if (stats) {
    double now = coh_now_seconds();
    if (stats->time_phases) stats->seconds_transfer += now - t;
    stats->seconds_total += now - t_start;
    stats->chain += sch->chain;
    stats->tiles++;
    stats->levels = L;
    if (acc.peak > stats->peak_bytes) stats->peak_bytes = acc.peak;
  }
cleanup:
  free(host_state);
  coh_buffer_destroy(&out);
  coh_buffer_destroy(&prev);
  coh_buffer_destroy(&prev_need);
  return st;
}

coh_status solid_synthesize_tile(coh_solid_plan *plan, const solid_box *want, const uint8_t *mask,
                                 uint32_t *triples, uint16_t *sums, coh_solid_stats *stats) {
  solid_schedule sch;
  const double t0 = coh_now_seconds();
  coh_status st =
      solid_schedule_build(want, mask, plan->levels, plan->params.passes, plan->params.rule, &sch);
  if (st != COH_SUCCESS) return st;
  if (stats) stats->seconds_mask += coh_now_seconds() - t0;
  st = solid_synthesize_scheduled(plan, &sch, want, NULL, triples, sums, stats);
  solid_schedule_free(&sch);
  return st;
}
