/* ComputeMask against a brute-force set computation written from §7.4.2 (dilate by the 61-voxel
 * shape per pass, or per sub-pass for the class of the sub-pass, Downsample = floor(v / 2)), for
 * both read rules and several voxel sets; and the thesis' chain of one voxel: 6778 with N = 5,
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

/* The brute-force chain, and per level the set needed before the level's first stage (which
 * must equal the schedule's {need >= 1}). */
static size_t brute(const int32_t *xyz, size_t n, int levels, int passes, coh_solid_read_rule rule,
                    uint8_t **level_sets) {
  uint8_t *r = calloc((size_t)G * G * G, 1), *t = calloc((size_t)G * G * G, 1);
  for (size_t i = 0; i < n; i++)
    r[idx(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2])] = 1;
  size_t chain = 0;
  for (int d = 0; d < levels; d++) {
    for (int p = passes; p >= 1; p--) {
      if (rule == COH_SOLID_JACOBI) {
        dilate(r, t, -1);
        memcpy(r, t, (size_t)G * G * G);
      } else {
        for (int s = 8; s >= 1; s--) {
          dilate(r, t, s - 1);
          memcpy(r, t, (size_t)G * G * G);
        }
      }
      chain += count(r);
    }
    level_sets[d] = malloc((size_t)G * G * G);
    memcpy(level_sets[d], r, (size_t)G * G * G);
    memset(t, 0, (size_t)G * G * G);
    for (int z = -OFF; z < OFF; z++)
      for (int y = -OFF; y < OFF; y++)
        for (int x = -OFF; x < OFF; x++)
          if (r[idx(x, y, z)]) t[idx(fdiv2(x), fdiv2(y), fdiv2(z))] = 1;
    memcpy(r, t, (size_t)G * G * G);
  }
  free(r);
  free(t);
  return chain;
}

static void compare(const char *what, const int32_t *xyz, size_t n, int levels, int passes,
                    coh_solid_read_rule rule) {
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
  CHECK_OK(solid_schedule_build(&box, mask, levels, passes, rule, &s));
  uint8_t *sets[COH_SOLID_MAX_LEVELS] = {0};
  size_t chain = brute(xyz, n, levels, passes, rule, sets);
  CHECK(s.chain == chain, "%s: chain %zu, brute force %zu", what, s.chain, chain);
  for (int d = 0; d < levels; d++) {
    size_t diff = 0, total = 0;
    const solid_box *b = &s.level[d].box;
    for (int z = -OFF; z < OFF; z++)
      for (int y = -OFF; y < OFF; y++)
        for (int x = -OFF; x < OFF; x++) {
          int inside = x >= b->o[0] && x < b->o[0] + b->n[0] && y >= b->o[1] &&
                       y < b->o[1] + b->n[1] && z >= b->o[2] && z < b->o[2] + b->n[2];
          int got = inside &&
                    s.level[d].need[(size_t)(x - b->o[0]) +
                                    (size_t)b->n[0] * ((size_t)(y - b->o[1]) +
                                                       (size_t)b->n[1] * (size_t)(z - b->o[2]))];
          diff += (size_t)(got != sets[d][idx(x, y, z)]);
          total += sets[d][idx(x, y, z)];
        }
    CHECK(diff == 0, "%s level %d: %zu voxels differ from brute force (of %zu)", what, d, diff,
          total);
    CHECK(s.voxels[d] == total, "%s level %d: %zu voxels, brute force %zu", what, d, s.voxels[d],
          total);
    free(sets[d]);
  }
  solid_schedule_free(&s);
  free(mask);
}

int main(void) {
  const int32_t origin[3] = {0, 0, 0}, odd[3] = {5, -3, 7};
  compare("one voxel, jacobi, 3 levels", origin, 1, 3, 2, COH_SOLID_JACOBI);
  compare("one odd voxel, jacobi, 4 levels", odd, 1, 4, 2, COH_SOLID_JACOBI);
  compare("one voxel, sub-passes, 2 levels", odd, 1, 2, 1, COH_SOLID_SUBPASSES);
  int32_t scattered[3 * 9];
  for (int i = 0; i < 9; i++)
    for (int a = 0; a < 3; a++)
      scattered[3 * i + a] = (int32_t)(solid_hash32((uint32_t)(3 * i + a)) % 13) - 6;
  compare("9 scattered voxels, jacobi, 3 levels", scattered, 9, 3, 2, COH_SOLID_JACOBI);
  compare("9 scattered voxels, jacobi, 2 levels, 3 passes", scattered, 9, 2, 3, COH_SOLID_JACOBI);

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
