/* ComputeMask (§7.4.2): from the voxels requested at the finest level, the exact set each stage
 * of synthesis must compute, level by level, so that requested voxels get their whole
 * dependency chain and nothing more.
 *
 * A level runs Q stages (Jacobi: one per pass; sub-passes: 8 per pass). need[v] = 1 + the last
 * stage after which voxel v is still read: stage q computes {need >= q + 1} (of its parity
 * class, with sub-passes) and reads {need >= q}. Going backwards, stage q adds the dilation of
 * what it computes by the 61-voxel shape (three orthogonal 5x5 planes) with need = q. What a
 * level needs before its first stage comes from the parent level: Downsample(v) = floor(v / 2),
 * required at the parent's end. The dilation is separable: plane xy = dilate_x o dilate_y. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

static size_t box_count(const solid_box *b) {
  return (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
}

void solid_schedule_free(solid_schedule *s) {
  if (!s) return;
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++)
    free(s->level[d].need);
  memset(s, 0, sizeof *s);
}

/* 1D dilation by +-2 along axis a of the binary array over [lo, hi) (box-relative) of box n:
 * row by row, each output row the OR of the input rows (or shifted runs) within reach. */
static void dilate_axis(const uint8_t *in, uint8_t *out, const int32_t n[3], const int lo[3],
                        const int hi[3], int a) {
  const size_t stride[3] = {1, (size_t)n[0], (size_t)n[0] * (size_t)n[1]};
  const int len = hi[0] - lo[0];
  for (int z = lo[2]; z < hi[2]; z++)
    for (int y = lo[1]; y < hi[1]; y++) {
      const size_t row = (size_t)lo[0] + stride[1] * (size_t)y + stride[2] * (size_t)z;
      uint8_t *o = out + row;
      memset(o, 0, (size_t)len);
      const int c = a == 1 ? y : z;
      for (int k = -SOLID_HALF; k <= SOLID_HALF; k++) {
        if (a == 0) { /* shifted runs of the same row, clipped to [lo, hi) */
          const int from = k < 0 ? -k : 0, to = k > 0 ? len - k : len;
          const uint8_t *r = in + row;
          for (int x = from; x < to; x++)
            o[x] |= r[x + k];
        } else {
          const int t = c + k;
          if (t < lo[a] || t >= hi[a]) continue;
          const uint8_t *r = in + (size_t)((ptrdiff_t)row + (ptrdiff_t)k * (ptrdiff_t)stride[a]);
          for (int x = 0; x < len; x++)
            o[x] |= r[x];
        }
      }
    }
}

/* need[v] = max(need, value) on the 61-shape dilation of {need >= thr} (class cls, or any when
 * cls < 0). Works inside the bounding box of the set, grown by 2. */
static coh_status dilate_stage(uint8_t *need, const solid_box *box, int thr, int cls, int value,
                               uint8_t *s, uint8_t *a, uint8_t *b, uint8_t *c) {
  const int32_t *n = box->n;
  int lo[3] = {n[0], n[1], n[2]}, hi[3] = {0, 0, 0};
  size_t p = 0;
  for (int z = 0; z < n[2]; z++)
    for (int y = 0; y < n[1]; y++)
      for (int x = 0; x < n[0]; x++, p++) {
        int in = need[p] >= thr;
        if (in && cls >= 0) {
          int k = ((box->o[0] + x) & 1) | ((box->o[1] + y) & 1) << 1 | ((box->o[2] + z) & 1) << 2;
          in = k == cls;
        }
        s[p] = (uint8_t)in;
        if (in) {
          const int q[3] = {x, y, z};
          for (int i = 0; i < 3; i++) {
            if (q[i] < lo[i]) lo[i] = q[i];
            if (q[i] + 1 > hi[i]) hi[i] = q[i] + 1;
          }
        }
      }
  if (hi[0] == 0) return COH_SUCCESS; /* nothing computed in this stage */
  for (int i = 0; i < 3; i++) {
    if (lo[i] < SOLID_HALF || hi[i] > n[i] - SOLID_HALF)
      return coh_fail(COH_ERROR_INTERNAL, "solid mask: dilation leaves its box on axis %d", i);
    lo[i] -= SOLID_HALF;
    hi[i] += SOLID_HALF;
  }
  /* a = dilate_x(s); b = dilate_y(a) (plane xy); c = dilate_z(a) (plane xz) */
  dilate_axis(s, a, n, lo, hi, 0);
  dilate_axis(a, b, n, lo, hi, 1);
  dilate_axis(a, c, n, lo, hi, 2);
  for (int z = lo[2]; z < hi[2]; z++)
    for (int y = lo[1]; y < hi[1]; y++)
      for (int x = lo[0]; x < hi[0]; x++) {
        size_t q = (size_t)x + (size_t)n[0] * ((size_t)y + (size_t)n[1] * (size_t)z);
        b[q] |= c[q];
      }
  /* plane yz: a = dilate_y(s); c = dilate_z(a) */
  dilate_axis(s, a, n, lo, hi, 1);
  dilate_axis(a, c, n, lo, hi, 2);
  for (int z = lo[2]; z < hi[2]; z++)
    for (int y = lo[1]; y < hi[1]; y++)
      for (int x = lo[0]; x < hi[0]; x++) {
        size_t q = (size_t)x + (size_t)n[0] * ((size_t)y + (size_t)n[1] * (size_t)z);
        if ((b[q] | c[q]) && need[q] < value) need[q] = (uint8_t)value;
      }
  return COH_SUCCESS;
}

/* Crops need (over `box`) to the bounding box of need > 0; an empty set keeps one voxel. */
static coh_status crop(uint8_t **need, solid_box *box) {
  const int32_t *n = box->n;
  int lo[3] = {n[0], n[1], n[2]}, hi[3] = {0, 0, 0};
  size_t p = 0;
  for (int z = 0; z < n[2]; z++)
    for (int y = 0; y < n[1]; y++)
      for (int x = 0; x < n[0]; x++, p++)
        if ((*need)[p]) {
          const int q[3] = {x, y, z};
          for (int i = 0; i < 3; i++) {
            if (q[i] < lo[i]) lo[i] = q[i];
            if (q[i] + 1 > hi[i]) hi[i] = q[i] + 1;
          }
        }
  if (hi[0] == 0) return coh_fail(COH_ERROR_INTERNAL, "solid mask: empty level");
  solid_box nb;
  for (int i = 0; i < 3; i++) {
    nb.o[i] = box->o[i] + lo[i];
    nb.n[i] = hi[i] - lo[i];
  }
  uint8_t *out = coh_malloc(box_count(&nb), "synthesis mask");
  if (!out) return COH_ERROR_OUT_OF_MEMORY;
  for (int z = 0; z < nb.n[2]; z++)
    for (int y = 0; y < nb.n[1]; y++)
      memcpy(out + (size_t)nb.n[0] * ((size_t)y + (size_t)nb.n[1] * (size_t)z),
             *need + (size_t)lo[0] +
                 (size_t)n[0] * ((size_t)(y + lo[1]) + (size_t)n[1] * (size_t)(z + lo[2])),
             (size_t)nb.n[0]);
  free(*need);
  *need = out;
  *box = nb;
  return COH_SUCCESS;
}

void solid_level_counts(const solid_mask_level *lv, int passes, coh_solid_read_rule rule,
                        size_t *voxels, size_t *updates, size_t *chain) {
  const solid_box *lb = &lv->box;
  const uint8_t *nd = lv->need;
  const int Q = solid_stage_count(passes, rule);
  size_t hist[8][256];
  memset(hist, 0, sizeof hist);
  size_t p = 0;
  for (int z = 0; z < lb->n[2]; z++)
    for (int y = 0; y < lb->n[1]; y++)
      for (int x = 0; x < lb->n[0]; x++, p++) {
        int k = ((lb->o[0] + x) & 1) | ((lb->o[1] + y) & 1) << 1 | ((lb->o[2] + z) & 1) << 2;
        hist[k][nd[p]]++;
      }
  size_t at_least[258] = {0}; /* at_least[v] = |{need >= v}| */
  for (int v = 255; v >= 0; v--) {
    size_t t = 0;
    for (int k = 0; k < 8; k++)
      t += hist[k][v];
    at_least[v] = at_least[v + 1] + t;
  }
  *voxels = at_least[1];
  *updates = 0;
  for (int q = 1; q <= Q; q++) {
    int cls = solid_stage_class(q, rule);
    for (int v = q + 1; v < 256; v++)
      for (int k = 0; k < 8; k++)
        if (cls < 0 || k == cls) *updates += hist[k][v];
  }
  *chain = 0;
  for (int pp = 1; pp <= passes; pp++) /* input of pass pp = input of its first stage */
    *chain += at_least[rule == COH_SOLID_SUBPASSES ? 8 * (pp - 1) + 1 : pp];
}

int solid_stage_count(int passes, coh_solid_read_rule rule) {
  return rule == COH_SOLID_SUBPASSES ? 8 * passes : passes;
}

int solid_stage_class(int q, coh_solid_read_rule rule) {
  return rule == COH_SOLID_SUBPASSES ? (q - 1) % 8 : -1;
}

coh_status solid_schedule_build(const solid_box *want, const uint8_t *desired, int levels,
                                int passes, coh_solid_read_rule rule, solid_schedule *out) {
  coh_status st = COH_SUCCESS;
  memset(out, 0, sizeof *out);
  out->levels = levels;
  out->passes = passes;
  out->rule = rule;
  const int Q = solid_stage_count(passes, rule);
  out->stages = Q;
  const int reach = SOLID_HALF * Q + SOLID_HALF;
  uint8_t *cur = NULL, *s = NULL, *a = NULL, *b = NULL, *c = NULL;
  solid_box dbox = *want; /* the requested set at this level, with its mask `cur` (NULL: full) */
  const uint8_t *dmask = desired;

  for (int d = 0; d < levels; d++) {
    solid_box box;
    for (int i = 0; i < 3; i++) {
      box.o[i] = dbox.o[i] - reach;
      box.n[i] = dbox.n[i] + 2 * reach;
    }
    const size_t count = box_count(&box);
    uint8_t *need = coh_calloc(count, 1, "synthesis mask");
    free(s);
    free(a);
    free(b);
    free(c);
    s = coh_malloc(count, "mask dilation");
    a = coh_malloc(count, "mask dilation");
    b = coh_malloc(count, "mask dilation");
    c = coh_malloc(count, "mask dilation");
    if (!need || !s || !a || !b || !c) {
      free(need);
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (int z = 0; z < dbox.n[2]; z++)
      for (int y = 0; y < dbox.n[1]; y++)
        for (int x = 0; x < dbox.n[0]; x++) {
          size_t dp = (size_t)x + (size_t)dbox.n[0] * ((size_t)y + (size_t)dbox.n[1] * (size_t)z);
          if (dmask && !dmask[dp]) continue;
          size_t p =
              (size_t)(x + reach) +
              (size_t)box.n[0] * ((size_t)(y + reach) + (size_t)box.n[1] * (size_t)(z + reach));
          need[p] = (uint8_t)(Q + 1);
        }
    for (int q = Q; q >= 1; q--) {
      st = dilate_stage(need, &box, q + 1, solid_stage_class(q, rule), q, s, a, b, c);
      if (st != COH_SUCCESS) {
        free(need);
        goto cleanup;
      }
    }
    out->level[d].need = need;
    out->level[d].box = box;
    COH_TRY(st, crop(&out->level[d].need, &out->level[d].box));
    const solid_box *lb = &out->level[d].box;
    const uint8_t *nd = out->level[d].need;

    size_t chain = 0;
    solid_level_counts(&out->level[d], passes, rule, &out->voxels[d], &out->updates[d], &chain);
    out->chain += chain;

    /* Downsample: the parent level must hold floor(v / 2) of every voxel this level reads. */
    if (d + 1 < levels) {
      solid_box pb;
      for (int i = 0; i < 3; i++) {
        pb.o[i] = solid_floor_div(lb->o[i], 2);
        pb.n[i] = solid_floor_div(lb->o[i] + lb->n[i] - 1, 2) - pb.o[i] + 1;
      }
      uint8_t *pm = coh_calloc(box_count(&pb), 1, "synthesis mask");
      if (!pm) {
        st = COH_ERROR_OUT_OF_MEMORY;
        goto cleanup;
      }
      size_t p = 0;
      for (int z = 0; z < lb->n[2]; z++)
        for (int y = 0; y < lb->n[1]; y++)
          for (int x = 0; x < lb->n[0]; x++, p++)
            if (nd[p]) {
              int px = solid_floor_div(lb->o[0] + x, 2) - pb.o[0];
              int py = solid_floor_div(lb->o[1] + y, 2) - pb.o[1];
              int pz = solid_floor_div(lb->o[2] + z, 2) - pb.o[2];
              pm[(size_t)px + (size_t)pb.n[0] * ((size_t)py + (size_t)pb.n[1] * (size_t)pz)] = 1;
            }
      free(cur);
      cur = pm;
      dmask = cur;
      dbox = pb;
    }
  }
cleanup:
  free(cur);
  free(s);
  free(a);
  free(b);
  free(c);
  if (st != COH_SUCCESS) solid_schedule_free(out);
  return st;
}
