/* ComputeMask (§7.4.2): from the voxels requested at the finest level, the exact set each stage
 * of synthesis must compute, level by level, so that requested voxels get their whole
 * dependency chain and nothing more.
 *
 * A level runs Q stages (Jacobi: one per pass; sub-passes: 8 per pass). need[v] = 1 + the last
 * stage after which voxel v is still read: stage q computes {need >= q + 1} (of its parity
 * class, with sub-passes) and reads {need >= q}. Going backwards, stage q adds the dilation of
 * what it computes by the 61-voxel shape (three orthogonal 5x5 planes) with need = q. What a
 * level needs before its first stage comes from the parent level: Downsample(v) = floor(v / 2),
 * required at the parent's end. The dilation is separable: plane xy = dilate_x o dilate_y.
 *
 * The sets are bit-packed, 64 voxels of an x row per word: a dilation along x is a few shifts
 * per word, along y or z an OR of whole rows, and only the rows a set can occupy are visited,
 * so a stage costs a few word operations per row instead of several byte operations per voxel
 * of the box. The nested sets {need >= t} are kept one per t; need itself is written once, over
 * the final (cropped) box. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

#define MAX_STAGES (8 * COH_SOLID_MAX_PASSES)

static size_t box_count(const solid_box *b) {
  return (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
}

void solid_schedule_free(solid_schedule *s) {
  if (!s) return;
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++)
    free(s->level[d].need);
  memset(s, 0, sizeof *s);
}

/* ---- bit-packed sets ------------------------------------------------------------------------ */

/* A binary set over a box of n voxels: row (y, z) holds x = 0 .. n[0] - 1 in w words, bit i of
 * word j being x = 64 j + i (box-relative). Bits past n[0] stay 0. */
typedef struct bitset3 {
  int32_t n[3];
  int w;
  uint64_t *bits;
} bitset3;

/* Rows [y0, y1) x [z0, z1): a set is empty outside them (not necessarily full inside). */
typedef struct rowspan {
  int y0, y1, z0, z1;
} rowspan;

static uint64_t *row_at(const bitset3 *s, int y, int z) {
  return s->bits + (size_t)s->w * ((size_t)y + (size_t)s->n[1] * (size_t)z);
}

/* Set bits of v (SWAR: without a popcount instruction in the baseline ISA, the builtin is a call
 * into libgcc). */
static int popcount64(uint64_t v) {
  v -= (v >> 1) & 0x5555555555555555u;
  v = (v & 0x3333333333333333u) + ((v >> 2) & 0x3333333333333333u);
  v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0fu;
  return (int)((v * 0x0101010101010101u) >> 56);
}

static void or_row(uint64_t *dst, const uint64_t *src, int w) {
  for (int j = 0; j < w; j++)
    dst[j] |= src[j];
}

/* Whether the 8 bytes at m are all 0 (one load instead of 8 tests). */
static int zero8(const uint8_t *m) {
  uint64_t v;
  memcpy(&v, m, sizeof v);
  return v == 0;
}

/* If row r is non-empty, widens [*lo, *hi) to its set bits and returns 1. */
static int row_extent(const uint64_t *r, int w, int *lo, int *hi) {
  int j0 = 0, j1 = w - 1;
  while (j0 < w && !r[j0])
    j0++;
  if (j0 == w) return 0;
  while (!r[j1])
    j1--;
  const int a = 64 * j0 + __builtin_ctzll(r[j0]), b = 64 * j1 + 64 - __builtin_clzll(r[j1]);
  if (a < *lo) *lo = a;
  if (b > *hi) *hi = b;
  return 1;
}

/* Bits b .. b + 63 of a row (0 outside it); b may be negative. */
static uint64_t read64(const uint64_t *r, int w, int64_t b) {
  const int64_t j = b >= 0 ? b / 64 : -((-b + 63) / 64);
  const int s = (int)(b - 64 * j);
  const uint64_t lo = j >= 0 && j < w ? r[j] : 0, hi = j + 1 >= 0 && j + 1 < w ? r[j + 1] : 0;
  return s ? lo >> s | hi << (64 - s) : lo;
}

/* Bit i (i < 32) of the result = bit 2i | bit 2i + 1 of v: Downsample along x. */
static uint64_t pack_pairs(uint64_t v) {
  v = (v | v >> 1) & 0x5555555555555555u;
  v = (v | v >> 1) & 0x3333333333333333u;
  v = (v | v >> 2) & 0x0f0f0f0f0f0f0f0fu;
  v = (v | v >> 4) & 0x00ff00ff00ff00ffu;
  v = (v | v >> 8) & 0x0000ffff0000ffffu;
  return (v | v >> 16) & 0x00000000ffffffffu;
}

/* x-dilation by +-2 of one row: shifts within each word plus the bits carried in from its
 * neighbours (nothing reaches past the row's ends: sets keep 2 voxels from the box faces). */
static void dilate_x_row(const uint64_t *in, uint64_t *out, int w) {
  for (int j = 0; j < w; j++) {
    const uint64_t c = in[j], p = j > 0 ? in[j - 1] : 0, n = j + 1 < w ? in[j + 1] : 0;
    out[j] = c | c << 1 | c << 2 | c >> 1 | c >> 2 | p >> 63 | p >> 62 | n << 63 | n << 62;
  }
}

/* Dilation by +-2 along axis 1 (y) or 2 (z) over the rows `dst`: each row the OR of the rows of
 * `in` within reach, those outside `src` read as empty. Or'ed into out when `accumulate`. */
static void dilate_rows(const bitset3 *in, rowspan src, bitset3 *out, rowspan dst, int axis,
                        int accumulate) {
  const uint64_t *from[2 * SOLID_HALF + 1];
  for (int z = dst.z0; z < dst.z1; z++)
    for (int y = dst.y0; y < dst.y1; y++) {
      int m = 0;
      for (int k = -SOLID_HALF; k <= SOLID_HALF; k++) {
        const int ty = axis == 1 ? y + k : y, tz = axis == 2 ? z + k : z;
        if (ty >= src.y0 && ty < src.y1 && tz >= src.z0 && tz < src.z1)
          from[m++] = row_at(in, ty, tz);
      }
      uint64_t *o = row_at(out, y, z);
      for (int j = 0; j < out->w; j++) { /* in a register: o may not alias the sources */
        uint64_t v = accumulate ? o[j] : 0;
        for (int i = 0; i < m; i++)
          v |= from[i][j];
        o[j] = v;
      }
    }
}

static rowspan grow(rowspan r, int axis, int by) {
  if (axis == 1) {
    r.y0 -= by;
    r.y1 += by;
  } else {
    r.z0 -= by;
    r.z1 += by;
  }
  return r;
}

static rowspan span_union(rowspan a, rowspan b) {
  rowspan u = {a.y0 < b.y0 ? a.y0 : b.y0, a.y1 > b.y1 ? a.y1 : b.y1, a.z0 < b.z0 ? a.z0 : b.z0,
               a.z1 > b.z1 ? a.z1 : b.z1};
  return u;
}

/* The seeds of a stage: s = the voxels of `set` (rows r) of parity class cls (all when
 * cls < 0), over the rows r. Returns how many; *tight gets their rows, [*xlo, *xhi) their x
 * range. A set over box origin o: voxel x of the row is in class bit 0 when (o[0] + x) is odd. */
static size_t stage_seeds(const bitset3 *set, rowspan r, const int32_t o[3], int cls, bitset3 *s,
                          rowspan *tight, int *xlo, int *xhi) {
  const uint64_t even = 0x5555555555555555u; /* bits at even x */
  const uint64_t xmask = cls < 0 ? ~(uint64_t)0 : ((cls ^ o[0]) & 1) ? ~even : even;
  rowspan t = {r.y1, r.y0, r.z1, r.z0};
  size_t count = 0;
  *xlo = set->n[0];
  *xhi = 0;
  for (int z = r.z0; z < r.z1; z++)
    for (int y = r.y0; y < r.y1; y++) {
      const uint64_t *in = row_at(set, y, z);
      uint64_t *out = row_at(s, y, z);
      const int row_in =
          cls < 0 || (((o[1] + y) & 1) == ((cls >> 1) & 1) && ((o[2] + z) & 1) == ((cls >> 2) & 1));
      for (int j = 0; j < set->w; j++)
        out[j] = row_in ? in[j] & xmask : 0;
      if (!row_in || !row_extent(out, set->w, xlo, xhi)) continue;
      for (int j = 0; j < set->w; j++)
        count += (size_t)popcount64(out[j]);
      if (y < t.y0) t.y0 = y;
      if (y + 1 > t.y1) t.y1 = y + 1;
      if (z < t.z0) t.z0 = z;
      if (z + 1 > t.z1) t.z1 = z + 1;
    }
  *tight = t;
  return count;
}

/* One stage, backwards: next = cur | dilate61(seeds), the seeds being cur's voxels of class
 * cls. With a = dilate_x(s) and b = dilate_y(s), the planes are xy = dilate_y(a),
 * xz = dilate_z(a), yz = dilate_z(b): next |= dilate_y(a) | dilate_z(a | b). tmp: 3 sets. */
static coh_status dilate_stage(const bitset3 *cur, rowspan cr, const int32_t o[3], int cls,
                               bitset3 *next, rowspan *nr, bitset3 tmp[3], size_t *seeds) {
  for (int z = cr.z0; z < cr.z1; z++) /* rows y0 .. y1 - 1 of one z are contiguous */
    memcpy(row_at(next, cr.y0, z), row_at(cur, cr.y0, z),
           (size_t)(cr.y1 - cr.y0) * (size_t)cur->w * sizeof(uint64_t));
  *nr = cr;
  rowspan sr;
  int xlo, xhi;
  bitset3 *s = &tmp[0], *a = &tmp[1], *b = &tmp[2];
  *seeds = stage_seeds(cur, cr, o, cls, s, &sr, &xlo, &xhi);
  if (*seeds == 0) return COH_SUCCESS; /* nothing computed in this stage */
  const int lo[3] = {xlo, sr.y0, sr.z0}, hi[3] = {xhi, sr.y1, sr.z1};
  for (int i = 0; i < 3; i++)
    if (lo[i] < SOLID_HALF || hi[i] > cur->n[i] - SOLID_HALF)
      return coh_fail(COH_ERROR_INTERNAL, "solid mask: dilation leaves its box on axis %d", i);
  for (int z = sr.z0; z < sr.z1; z++)
    for (int y = sr.y0; y < sr.y1; y++)
      dilate_x_row(row_at(s, y, z), row_at(a, y, z), s->w);
  const rowspan r1 = grow(sr, 1, SOLID_HALF), r2 = grow(r1, 2, SOLID_HALF);
  dilate_rows(s, sr, b, r1, 1, 0);
  for (int z = sr.z0; z < sr.z1; z++) /* b |= a (a's rows lie within b's) */
    for (int y = sr.y0; y < sr.y1; y++)
      or_row(row_at(b, y, z), row_at(a, y, z), s->w);
  dilate_rows(a, sr, next, r1, 1, 1);
  dilate_rows(b, r1, next, r2, 2, 1);
  *nr = span_union(cr, r2);
  return COH_SUCCESS;
}

/* ---- one level ------------------------------------------------------------------------------ */

/* The sets of one level's box: set t = {need >= t} for t = 1 .. q + 1 (set q + 1: the voxels
 * wanted at this level), then 3 temporaries for the dilations, in one allocation. */
typedef struct level_sets {
  solid_box box; /* absolute */
  int q, w;      /* stages, words per row */
  size_t words;  /* per set */
  uint64_t *mem;
  rowspan span[MAX_STAGES + 2]; /* span[t]: set t's rows */
} level_sets;

static bitset3 level_set(const level_sets *L, int t) {
  bitset3 s = {{L->box.n[0], L->box.n[1], L->box.n[2]}, L->w, L->mem + (size_t)(t - 1) * L->words};
  return s;
}

/* The level box around the wanted box `want` (grown by the dependency reach), sets all empty;
 * set q + 1 may hold voxels in want's rows. */
static coh_status level_alloc(level_sets *L, const solid_box *want, int reach, int q) {
  memset(L, 0, sizeof *L);
  for (int i = 0; i < 3; i++) {
    L->box.o[i] = want->o[i] - reach;
    L->box.n[i] = want->n[i] + 2 * reach;
  }
  L->q = q;
  L->w = (L->box.n[0] + 63) / 64;
  L->words = (size_t)L->w * (size_t)L->box.n[1] * (size_t)L->box.n[2];
  L->mem = coh_calloc(L->words * (size_t)(q + 4), sizeof(uint64_t), "synthesis mask sets");
  if (!L->mem) return COH_ERROR_OUT_OF_MEMORY;
  const rowspan r = {reach, reach + want->n[1], reach, reach + want->n[2]};
  L->span[q + 1] = r;
  return COH_SUCCESS;
}

static void level_free(level_sets *L) {
  free(L->mem);
  L->mem = NULL;
}

/* The finest level's wanted voxels: the box want (at offset reach in the level box) where mask
 * is non-zero, or all of it without a mask. Zero runs of the mask are skipped 8 at a time. */
static void place_wanted(level_sets *L, const solid_box *want, const uint8_t *mask, int reach) {
  bitset3 s = level_set(L, L->q + 1);
  const int n0 = want->n[0];
  for (int z = 0; z < want->n[2]; z++)
    for (int y = 0; y < want->n[1]; y++) {
      uint64_t *r = row_at(&s, y + reach, z + reach);
      const uint8_t *m =
          mask ? mask + (size_t)n0 * ((size_t)y + (size_t)want->n[1] * (size_t)z) : NULL;
      for (int x = 0; x < n0; x++) {
        if (m && !(x & 7) && x + 8 <= n0 && zero8(m + x)) {
          x += 7;
          continue;
        }
        if (!m || m[x]) r[(x + reach) / 64] |= (uint64_t)1 << ((x + reach) % 64);
      }
    }
}

/* Stages q .. 1; *updates = the seeds over all stages (the corrections computed). */
static coh_status run_stages(level_sets *L, coh_solid_read_rule rule, size_t *updates) {
  bitset3 tmp[3] = {level_set(L, L->q + 2), level_set(L, L->q + 3), level_set(L, L->q + 4)};
  *updates = 0;
  for (int q = L->q; q >= 1; q--) {
    const bitset3 cur = level_set(L, q + 1);
    bitset3 next = level_set(L, q);
    size_t seeds;
    coh_status st = dilate_stage(&cur, L->span[q + 1], L->box.o, solid_stage_class(q, rule), &next,
                                 &L->span[q], tmp, &seeds);
    if (st != COH_SUCCESS) return st;
    *updates += seeds;
  }
  return COH_SUCCESS;
}

/* The bounding box of set 1 (need > 0), relative to the level box: *r its rows, [x0, x1). */
static coh_status crop_span(const level_sets *L, rowspan *r, int *x0, int *x1) {
  const bitset3 s = level_set(L, 1);
  const rowspan in = L->span[1];
  rowspan t = {in.y1, in.y0, in.z1, in.z0};
  *x0 = s.n[0];
  *x1 = 0;
  for (int z = in.z0; z < in.z1; z++)
    for (int y = in.y0; y < in.y1; y++)
      if (row_extent(row_at(&s, y, z), s.w, x0, x1)) {
        if (y < t.y0) t.y0 = y;
        if (y + 1 > t.y1) t.y1 = y + 1;
        if (z < t.z0) t.z0 = z;
        if (z + 1 > t.z1) t.z1 = z + 1;
      }
  *r = t;
  if (*x1 == 0) return coh_fail(COH_ERROR_INTERNAL, "solid mask: empty level");
  return COH_SUCCESS;
}

/* Byte i of the result = bit i of b (0 or 1): 8 voxels of a set as 8 counters. */
static uint64_t spread_bits(uint64_t b) {
  const uint64_t v = (b * 0x0101010101010101u) & 0x8040201008040201u; /* byte i: bit i alone */
  return ((v + 0x7f7f7f7f7f7f7f7fu) >> 7) & 0x0101010101010101u;
}

/* need over the cropped box (rows r, x in [x0, x1)): the sets are nested, so need = the number
 * of sets holding the voxel, summed 8 voxels at a time. at_least[t] = |set t|, t = 1 .. q + 1. */
static coh_status fill_need(const level_sets *L, rowspan r, int x0, int x1, solid_mask_level *out,
                            size_t *at_least) {
  solid_box *b = &out->box;
  const int rel[3][2] = {{x0, x1}, {r.y0, r.y1}, {r.z0, r.z1}};
  for (int i = 0; i < 3; i++) {
    b->o[i] = L->box.o[i] + rel[i][0];
    b->n[i] = rel[i][1] - rel[i][0];
  }
  out->need = coh_calloc(box_count(b), 1, "synthesis mask");
  if (!out->need) return COH_ERROR_OUT_OF_MEMORY;
  const int sets = L->q + 1;
  for (int t = 1; t <= sets; t++)
    at_least[t] = 0;
  for (int z = r.z0; z < r.z1; z++)
    for (int y = r.y0; y < r.y1; y++) {
      const uint64_t *rows[MAX_STAGES + 2];
      for (int t = 1; t <= sets; t++) {
        const bitset3 s = level_set(L, t);
        rows[t] = row_at(&s, y, z);
        for (int j = 0; j < L->w; j++)
          at_least[t] += (size_t)popcount64(rows[t][j]);
      }
      uint8_t *row =
          out->need + (size_t)b->n[0] * ((size_t)(y - r.y0) + (size_t)b->n[1] * (size_t)(z - r.z0));
      for (int c = x0 / 8; 8 * c < x1; c++) { /* voxels 8c .. 8c + 7 of the level's row */
        const int j = c / 8, sh = 8 * (c % 8);
        if (!((rows[1][j] >> sh) & 0xff)) continue; /* set 1 holds the others */
        uint64_t v = 0;
        for (int t = 1; t <= sets; t++)
          v += spread_bits((rows[t][j] >> sh) & 0xff);
        const int at = 8 * c - x0, i0 = at < 0 ? -at : 0, i1 = x1 - x0 - at < 8 ? x1 - x0 - at : 8;
        for (int i = i0; i < i1; i++)
          row[at + i] = (uint8_t)(v >> (8 * i));
      }
    }
  return COH_SUCCESS;
}

/* The next coarser level's wanted voxels: floor(v / 2) of every voxel v of from's set 1 (rows
 * r), into to's set q + 1 (whose box holds them all). */
static void downsample(const level_sets *from, rowspan r, level_sets *to) {
  const bitset3 c = level_set(from, 1);
  bitset3 p = level_set(to, to->q + 1);
  for (int z = r.z0; z < r.z1; z++)
    for (int y = r.y0; y < r.y1; y++) {
      const uint64_t *cr = row_at(&c, y, z);
      int lo = c.n[0], hi = 0;
      if (!row_extent(cr, c.w, &lo, &hi)) continue;
      const int py = solid_floor_div(from->box.o[1] + y, 2) - to->box.o[1];
      const int pz = solid_floor_div(from->box.o[2] + z, 2) - to->box.o[2];
      uint64_t *pr = row_at(&p, py, pz);
      for (int j = 0; j < p.w; j++) { /* parent word j: child x from 2 (parent x) */
        const int64_t b = 2 * ((int64_t)to->box.o[0] + 64 * j) - from->box.o[0];
        pr[j] |= pack_pairs(read64(cr, c.w, b)) | pack_pairs(read64(cr, c.w, b + 64)) << 32;
      }
    }
}

void solid_level_counts(const solid_mask_level *lv, int passes, coh_solid_read_rule rule,
                        size_t *voxels, size_t *updates, size_t *chain) {
  const solid_box *lb = &lv->box;
  const int Q = solid_stage_count(passes, rule);
  /* hist[k][v]: voxels of parity class k with need v; need 0 counts nowhere, so hist[k][0] stays
   * 0 and runs of 8 zero bytes (most of a thin set's box) are skipped at once. */
  size_t hist[8][256];
  memset(hist, 0, sizeof hist);
  const int n0 = lb->n[0];
  for (int z = 0; z < lb->n[2]; z++)
    for (int y = 0; y < lb->n[1]; y++) {
      const uint8_t *row = lv->need + (size_t)n0 * ((size_t)y + (size_t)lb->n[1] * (size_t)z);
      const int kyz = ((lb->o[1] + y) & 1) << 1 | ((lb->o[2] + z) & 1) << 2;
      for (int x = 0; x < n0; x++) {
        if (!(x & 7) && x + 8 <= n0 && zero8(row + x)) {
          x += 7;
          continue;
        }
        if (row[x]) hist[kyz | ((lb->o[0] + x) & 1)][row[x]]++;
      }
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
  if (Q < 0 || Q > MAX_STAGES)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid mask: %d stages (0 to %d)", Q, MAX_STAGES);
  const int reach = SOLID_HALF * Q + SOLID_HALF;
  level_sets cur, next;
  memset(&cur, 0, sizeof cur);
  memset(&next, 0, sizeof next);
  COH_TRY(st, level_alloc(&cur, want, reach, Q));
  place_wanted(&cur, want, desired, reach);
  for (int d = 0; d < levels; d++) {
    COH_TRY(st, run_stages(&cur, rule, &out->updates[d]));
    rowspan r;
    int x0, x1;
    size_t at_least[MAX_STAGES + 2];
    COH_TRY(st, crop_span(&cur, &r, &x0, &x1));
    COH_TRY(st, fill_need(&cur, r, x0, x1, &out->level[d], at_least));
    out->voxels[d] = at_least[1];
    for (int pp = 1; pp <= passes; pp++) /* input of pass pp = input of its first stage */
      out->chain += at_least[rule == COH_SOLID_SUBPASSES ? 8 * (pp - 1) + 1 : pp];

    /* Downsample: the parent level must hold floor(v / 2) of every voxel this level reads. */
    if (d + 1 < levels) {
      const solid_box *lb = &out->level[d].box;
      solid_box pb;
      for (int i = 0; i < 3; i++) {
        pb.o[i] = solid_floor_div(lb->o[i], 2);
        pb.n[i] = solid_floor_div(lb->o[i] + lb->n[i] - 1, 2) - pb.o[i] + 1;
      }
      COH_TRY(st, level_alloc(&next, &pb, reach, Q));
      downsample(&cur, r, &next);
      level_free(&cur);
      cur = next;
      next.mem = NULL;
    }
  }
cleanup:
  level_free(&cur);
  level_free(&next);
  if (st != COH_SUCCESS) solid_schedule_free(out);
  return st;
}
