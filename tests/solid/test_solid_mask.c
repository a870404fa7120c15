/* ComputeMask against a brute-force set computation written from §7.4.2 (dilate by the 61-voxel
 * shape per pass, or per sub-pass for the class of the sub-pass, Downsample = floor(v / 2)), for
 * both read rules and several voxel sets (each level's need array, voxels, updates, the chain);
 * and the thesis' chain of one voxel: 6778 with N = 5,
 * 2 passes and 3 corrected levels, 11,693 with 4 (both under the Jacobi rule). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/solid.h"
#include "solid/synth.h"

#define G 160 /* brute-force grid edge, centred on 0 */
#define OFF (G / 2)

static size_t idx(int x, int y, int z) {
  return (size_t)(x + OFF) + G * ((size_t)(y + OFF) + G * (size_t)(z + OFF));
}

static int in_shape(int a, int b, int c) { /* three orthogonal 5x5 planes */
  int ax = a < 0 ? -a : a, by = b < 0 ? -b : b, cz = c < 0 ? -c : c;
  return (ax <= 2 && by <= 2 && cz == 0) || (ax <= 2 && cz <= 2 && by == 0) ||
         (by <= 2 && cz <= 2 && ax == 0);
}

/* out = in | dilate(in restricted to class cls (all when < 0)) */
static void dilate(const uint8_t *in, uint8_t *out, int cls) {
  memcpy(out, in, (size_t)G * G * G);
  for (int z = -OFF + 2; z < OFF - 2; z++)
    for (int y = -OFF + 2; y < OFF - 2; y++)
      for (int x = -OFF + 2; x < OFF - 2; x++) {
        if (!in[idx(x, y, z)]) continue;
        if (cls >= 0 && ((x & 1) | (y & 1) << 1 | (z & 1) << 2) != cls) continue;
        for (int c = -2; c <= 2; c++)
          for (int b = -2; b <= 2; b++)
            for (int a = -2; a <= 2; a++)
              if (in_shape(a, b, c)) out[idx(x + a, y + b, z + c)] = 1;
      }
}

static size_t count(const uint8_t *s) {
  size_t n = 0;
  for (size_t i = 0; i < (size_t)G * G * G; i++)
    n += s[i];
  return n;
}

static int fdiv2(int v) { return v >= 0 ? v / 2 : -((-v + 1) / 2); }

/* The brute-force chain, and per level the need of every voxel (which must equal the
 * schedule's): Q + 1 for the voxels wanted at the level, else the last stage q (counted
 * backwards, Q .. 1) whose dilation reaches the voxel, 0 for none. updates[d]: the seeds of the
 * level's stages, summed (the corrections computed). */
static size_t brute(const int32_t *xyz, size_t n, int levels, int passes, coh_solid_read_rule rule,
                    uint8_t **level_need, size_t *updates) {
  const size_t cells = (size_t)G * G * G;
  uint8_t *r = calloc(cells, 1), *t = calloc(cells, 1);
  const int sub = rule == COH_SOLID_JACOBI ? 1 : 8, Q = sub * passes;
  for (size_t i = 0; i < n; i++)
    r[idx(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2])] = 1;
  size_t chain = 0;
  for (int d = 0; d < levels; d++) {
    uint8_t *nd = calloc(cells, 1);
    for (size_t c = 0; c < cells; c++)
      nd[c] = r[c] ? (uint8_t)(Q + 1) : 0;
    updates[d] = 0;
    for (int p = passes; p >= 1; p--) {
      for (int s = sub; s >= 1; s--) {
        const int q = sub * (p - 1) + s, cls = rule == COH_SOLID_JACOBI ? -1 : s - 1;
        for (int z = -OFF; z < OFF; z++)
          for (int y = -OFF; y < OFF; y++)
            for (int x = -OFF; x < OFF; x++)
              updates[d] +=
                  r[idx(x, y, z)] && (cls < 0 || ((x & 1) | (y & 1) << 1 | (z & 1) << 2) == cls);
        dilate(r, t, cls);
        for (size_t c = 0; c < cells; c++)
          if (t[c] && !r[c]) nd[c] = (uint8_t)q;
        memcpy(r, t, cells);
      }
      chain += count(r);
    }
    level_need[d] = nd;
    memset(t, 0, cells);
    for (int z = -OFF; z < OFF; z++)
      for (int y = -OFF; y < OFF; y++)
        for (int x = -OFF; x < OFF; x++)
          if (r[idx(x, y, z)]) t[idx(fdiv2(x), fdiv2(y), fdiv2(z))] = 1;
    memcpy(r, t, cells);
  }
  free(r);
  free(t);
  return chain;
}

/* The schedule of the voxels xyz against brute force: every level's need, voxels and updates,
 * the chain, and the counts solid_level_counts takes from need alone (as for shared levels).
 * full: the voxels fill their bounding box, which is passed without a mask. */
static void compare(const char *what, const int32_t *xyz, size_t n, int levels, int passes,
                    coh_solid_read_rule rule, int full) {
  solid_box box;
  int32_t lo[3] = {1 << 30, 1 << 30, 1 << 30}, hi[3] = {-(1 << 30), -(1 << 30), -(1 << 30)};
  for (size_t i = 0; i < n; i++)
    for (int a = 0; a < 3; a++) {
      if (xyz[3 * i + (size_t)a] < lo[a]) lo[a] = xyz[3 * i + (size_t)a];
      if (xyz[3 * i + (size_t)a] > hi[a]) hi[a] = xyz[3 * i + (size_t)a];
    }
  for (int a = 0; a < 3; a++) {
    box.o[a] = lo[a];
    box.n[a] = hi[a] - lo[a] + 1;
  }
  uint8_t *mask = calloc((size_t)box.n[0] * (size_t)box.n[1] * (size_t)box.n[2], 1);
  for (size_t i = 0; i < n; i++)
    mask[(size_t)(xyz[3 * i] - box.o[0]) +
         (size_t)box.n[0] * ((size_t)(xyz[3 * i + 1] - box.o[1]) +
                             (size_t)box.n[1] * (size_t)(xyz[3 * i + 2] - box.o[2]))] = 1;
  solid_schedule s;
  CHECK_OK(solid_schedule_build(&box, full ? NULL : mask, levels, passes, rule, &s));
  uint8_t *need[COH_SOLID_MAX_LEVELS] = {0};
  size_t updates[COH_SOLID_MAX_LEVELS] = {0};
  size_t chain = brute(xyz, n, levels, passes, rule, need, updates);
  CHECK(s.chain == chain, "%s: chain %zu, brute force %zu", what, s.chain, chain);
  size_t chain_counted = 0;
  for (int d = 0; d < levels; d++) {
    size_t diff = 0, total = 0, outside = 0;
    const solid_box *b = &s.level[d].box;
    for (int z = -OFF; z < OFF; z++)
      for (int y = -OFF; y < OFF; y++)
        for (int x = -OFF; x < OFF; x++) {
          int inside = x >= b->o[0] && x < b->o[0] + b->n[0] && y >= b->o[1] &&
                       y < b->o[1] + b->n[1] && z >= b->o[2] && z < b->o[2] + b->n[2];
          int got =
              inside ? s.level[d].need[(size_t)(x - b->o[0]) +
                                       (size_t)b->n[0] * ((size_t)(y - b->o[1]) +
                                                          (size_t)b->n[1] * (size_t)(z - b->o[2]))]
                     : 0;
          diff += (size_t)(got != need[d][idx(x, y, z)]);
          total += need[d][idx(x, y, z)] > 0;
          outside += inside && (x <= -OFF + 2 || x >= OFF - 3 || y <= -OFF + 2 || y >= OFF - 3 ||
                                z <= -OFF + 2 || z >= OFF - 3);
        }
    CHECK(outside == 0, "%s level %d: the level box reaches the brute-force grid's edge", what, d);
    CHECK(diff == 0, "%s level %d: %zu voxels' need differs from brute force (of %zu)", what, d,
          diff, total);
    CHECK(s.voxels[d] == total, "%s level %d: %zu voxels, brute force %zu", what, d, s.voxels[d],
          total);
    CHECK(s.updates[d] == updates[d], "%s level %d: %zu updates, brute force %zu", what, d,
          s.updates[d], updates[d]);
    size_t v, u, c;
    solid_level_counts(&s.level[d], passes, rule, &v, &u, &c);
    CHECK(v == s.voxels[d] && u == s.updates[d], "%s level %d: counted from need %zu, %zu", what, d,
          v, u);
    chain_counted += c;
    free(need[d]);
  }
  CHECK(chain_counted == s.chain, "%s: chain counted from need %zu", what, chain_counted);
  solid_schedule_free(&s);
  free(mask);
}

int main(void) {
  const int32_t origin[3] = {0, 0, 0}, odd[3] = {5, -3, 7};
  compare("one voxel, jacobi, 3 levels", origin, 1, 3, 2, COH_SOLID_JACOBI, 0);
  compare("one odd voxel, jacobi, 4 levels", odd, 1, 4, 2, COH_SOLID_JACOBI, 0);
  compare("one voxel, sub-passes, 2 levels", odd, 1, 2, 1, COH_SOLID_SUBPASSES, 0);
  int32_t scattered[3 * 9];
  for (int i = 0; i < 9; i++)
    for (int a = 0; a < 3; a++)
      scattered[3 * i + a] = (int32_t)(solid_hash32((uint32_t)(3 * i + a)) % 13) - 6;
  compare("9 scattered voxels, jacobi, 3 levels", scattered, 9, 3, 2, COH_SOLID_JACOBI, 0);
  compare("9 scattered voxels, jacobi, 2 levels, 3 passes", scattered, 9, 2, 3, COH_SOLID_JACOBI,
          0);
  compare("9 scattered voxels, sub-passes, 3 levels", scattered, 9, 3, 1, COH_SOLID_SUBPASSES, 0);
  compare("9 scattered voxels, no passes", scattered, 9, 3, 0, COH_SOLID_JACOBI, 0);

  /* Sets with holes, over boxes wider than one 64-voxel word, at odd and negative origins. */
  static int32_t many[3 * 4096];
  size_t n = 0;
  for (int y = -24; y <= 24; y++) /* a ring in z = 1: its hole outlasts a level's dilation */
    for (int x = -24; x <= 24; x++)
      if (x * x + y * y >= 19 * 19 && x * x + y * y <= 22 * 22) {
        const int32_t v[3] = {x, y, 1};
        memcpy(many + 3 * n++, v, sizeof v);
      }
  compare("a ring, jacobi, 4 levels", many, n, 4, 2, COH_SOLID_JACOBI, 0);
  compare("a ring, sub-passes, 2 levels", many, n, 2, 1, COH_SOLID_SUBPASSES, 0);
  n = 0;
  for (int x = -43; x <= 41; x++) /* a gappy line along x, 85 voxels long */
    if (x % 7) {
      const int32_t v[3] = {x, 3, -2 + (x > 20)};
      memcpy(many + 3 * n++, v, sizeof v);
    }
  compare("a gappy line, jacobi, 4 levels", many, n, 4, 2, COH_SOLID_JACOBI, 0);
  compare("a gappy line, sub-passes, 3 levels", many, n, 3, 1, COH_SOLID_SUBPASSES, 0);
  n = 0;
  for (int z = -3; z < 0; z++) /* a box of 70 x 5 x 3, without a mask */
    for (int y = 4; y < 9; y++)
      for (int x = -9; x < 61; x++) {
        const int32_t v[3] = {x, y, z};
        memcpy(many + 3 * n++, v, sizeof v);
      }
  compare("a 70 x 5 x 3 box, jacobi, 4 levels", many, n, 4, 2, COH_SOLID_JACOBI, 1);
  compare("a 70 x 5 x 3 box, sub-passes, 2 levels", many, n, 2, 1, COH_SOLID_SUBPASSES, 1);

  /* The thesis' number (§7.4.2): 6778 for one voxel, N = 5, 2 passes, the last 3 levels. */
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  coh_solid_stats st;
  const size_t want[2] = {6778, 11693};
  for (int L = 3; L <= 4; L++) {
    memset(&st, 0, sizeof st);
    p.levels = L;
    CHECK_OK(coh_solid_chain(&p, 4, origin, 1, &st));
    CHECK(st.chain == want[L - 3], "chain of one voxel, %d levels: %zu (thesis rule: %zu)", L,
          st.chain, want[L - 3]);
    printf("chain of voxel (0,0,0), jacobi, 2 passes, %d levels: %zu\n", L, st.chain);
  }
  /* Other voxels differ (Downsample's alignment), the sub-pass rule grows much faster. */
  for (int rule = 0; rule < 2; rule++)
    for (int passes = 2; passes <= 4; passes += 2) {
      memset(&st, 0, sizeof st);
      p.levels = 3;
      p.passes = passes;
      p.rule = (coh_solid_read_rule)rule;
      CHECK_OK(coh_solid_chain(&p, 4, odd, 1, &st));
      printf("chain of voxel (5,-3,7), %s, %d passes, 3 levels: %zu (peak %zu bytes)\n",
             rule ? "sub-passes" : "jacobi", passes, st.chain, st.peak_bytes);
      CHECK(st.chain > 0);
    }
  p.passes = 2;
  p.rule = COH_SOLID_JACOBI;
  CHECK_FAILS_WITH(coh_solid_chain(&p, 0, origin, 1, &st), COH_ERROR_INVALID_ARGUMENT);
  p.levels = 5;
  CHECK_FAILS_WITH(coh_solid_chain(&p, 4, origin, 1, &st), COH_ERROR_INVALID_ARGUMENT);
  p.levels = 3;
  const int32_t far[3] = {1 << 27, 0, 0};
  CHECK_FAILS_WITH(coh_solid_chain(&p, 4, far, 1, &st), COH_ERROR_INVALID_ARGUMENT);
  return check_finish("solid mask");
}
