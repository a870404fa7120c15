/* Jitter (§7.4.1) on a hashed lattice in absolute start-level coordinates.
 *
 * The thesis perturbs the tiled start level by J[v] = V[v + sum_i A_i d_i exp(-|v - c_i|^2 /
 * 2 sigma_i^2)] with ~200 Gaussians placed at random points of a unit volume, which has no
 * meaning for an unbounded volume. Here space is cut into cells of 8^3 start-level voxels; cell
 * c holds G/8 Gaussians (G per 16^3, 200 by default) whose centre (1/16 voxel), width class and
 * direction are hashed from (seed, c, i). Width classes sigma = 0.75 .. 2.5 voxels carry amplitudes
 * 2 .. 1 voxels times the user's scale (more at small scales, as the thesis asks). Everything is
 * integer: the table below is computed once on the host (exp, directions), and the sum rounds to
 * whole voxels, so every device computes the same displacement. */
#include <math.h>
#include <stdlib.h>

#include "core/alloc.h"

#include "solid/synth.h"

void solid_jitter_table(float amplitude, int32_t *t) {
  for (int j = 0; j < SOLID_JIT_CLASSES; j++) {
    double sigma = 0.75 + 0.25 * j;
    double amp = (double)amplitude * (2.0 - (double)j / (SOLID_JIT_CLASSES - 1));
    t[SOLID_J_M + j] = (int32_t)lrint(4096.0 / (sigma * sigma)); /* index = r2 * m / 65536 */
    t[SOLID_J_RC2 + j] = (int32_t)floor((3.0 * sigma * 16.0) * (3.0 * sigma * 16.0));
    t[SOLID_J_AQ + j] = (int32_t)lrint(amp * 256.0);
  }
  const double golden = M_PI * (3.0 - sqrt(5.0)); /* Fibonacci sphere */
  for (int i = 0; i < SOLID_JIT_DIRS; i++) {
    double z = 1.0 - (2.0 * i + 1.0) / SOLID_JIT_DIRS, r = sqrt(1.0 - z * z);
    double a = golden * i;
    t[SOLID_J_DIR + 3 * i + 0] = (int32_t)lrint(4096.0 * r * cos(a));
    t[SOLID_J_DIR + 3 * i + 1] = (int32_t)lrint(4096.0 * r * sin(a));
    t[SOLID_J_DIR + 3 * i + 2] = (int32_t)lrint(4096.0 * z);
  }
  for (int i = 0; i < SOLID_JIT_EXP; i++)
    t[SOLID_J_EXP + i] = (int32_t)lrint(32768.0 * exp(-(double)i / 32.0));
}

void solid_jitter_cell_range(const int32_t o[3], const int32_t n[3], int32_t c0[3], int32_t cn[3]) {
  for (int a = 0; a < 3; a++) {
    c0[a] = solid_floor_div(o[a] - SOLID_JIT_REACH, SOLID_JIT_CELL);
    cn[a] = solid_floor_div(o[a] + n[a] - 1 + SOLID_JIT_REACH, SOLID_JIT_CELL) - c0[a] + 1;
  }
}

void solid_jitter_cells(uint32_t seed, int per_cell, const int32_t c0[3], const int32_t cn[3],
                        int32_t *out) {
  const uint32_t hs = solid_hash32(seed ^ 0x6a09e667u);
  size_t k = 0;
  for (int32_t cz = c0[2]; cz < c0[2] + cn[2]; cz++)
    for (int32_t cy = c0[1]; cy < c0[1] + cn[1]; cy++)
      for (int32_t cx = c0[0]; cx < c0[0] + cn[0]; cx++) {
        const uint32_t hc = solid_hash32(
            solid_hash32(solid_hash32(hs ^ (uint32_t)cx) ^ (uint32_t)cy) ^ (uint32_t)cz);
        for (int i = 0; i < per_cell; i++, k += SOLID_JIT_ENTRY) {
          const uint32_t hg = solid_hash32(hc ^ ((uint32_t)i * 0x9e3779b9u));
          out[k + 0] = cx * 128 + (int32_t)(hg & 127u);
          out[k + 1] = cy * 128 + (int32_t)((hg >> 7) & 127u);
          out[k + 2] = cz * 128 + (int32_t)((hg >> 14) & 127u);
          out[k + 3] = (int32_t)((hg >> 21) & 7u);
          out[k + 4] = (int32_t)(solid_hash32(hg ^ 0x5bd1e995u) & (SOLID_JIT_DIRS - 1));
        }
      }
}

void solid_jitter_from_cells(const int32_t *t, const int32_t *cells, int per_cell,
                             const int32_t c0[3], const int32_t cn[3], const int32_t v[3],
                             int32_t out[3]) {
  int32_t sum[3] = {0, 0, 0};
  const int32_t pos[3] = {v[0] * 16, v[1] * 16, v[2] * 16};
  const int32_t R = SOLID_JIT_REACH, Rq = SOLID_JIT_REACH * 16;
  for (int32_t cz = solid_floor_div(v[2] - R, SOLID_JIT_CELL);
       cz <= solid_floor_div(v[2] + R, SOLID_JIT_CELL); cz++)
    for (int32_t cy = solid_floor_div(v[1] - R, SOLID_JIT_CELL);
         cy <= solid_floor_div(v[1] + R, SOLID_JIT_CELL); cy++)
      for (int32_t cx = solid_floor_div(v[0] - R, SOLID_JIT_CELL);
           cx <= solid_floor_div(v[0] + R, SOLID_JIT_CELL); cx++) {
        const size_t cell =
            (size_t)(cx - c0[0]) +
            (size_t)cn[0] * ((size_t)(cy - c0[1]) + (size_t)cn[1] * (size_t)(cz - c0[2]));
        const int32_t *g = cells + cell * (size_t)per_cell * SOLID_JIT_ENTRY;
        for (int i = 0; i < per_cell; i++, g += SOLID_JIT_ENTRY) {
          const int32_t dx = pos[0] - g[0], dy = pos[1] - g[1], dz = pos[2] - g[2];
          if (dx > Rq || dx < -Rq || dy > Rq || dy < -Rq || dz > Rq || dz < -Rq) continue;
          const int cls = g[3];
          const int32_t r2 = dx * dx + dy * dy + dz * dz;
          if (r2 >= t[SOLID_J_RC2 + cls]) continue;
          int32_t idx = (r2 * t[SOLID_J_M + cls]) / 65536;
          if (idx > SOLID_JIT_EXP - 1) idx = SOLID_JIT_EXP - 1;
          const int32_t w = (t[SOLID_J_EXP + idx] * t[SOLID_J_AQ + cls]) / 32768;
          for (int a = 0; a < 3; a++)
            sum[a] += (w * t[SOLID_J_DIR + 3 * g[4] + a]) / 4096;
        }
      }
  for (int a = 0; a < 3; a++)
    out[a] = solid_floor_div(sum[a] + 128, 256);
}

coh_status solid_jitter_at(const int32_t *t, uint32_t seed, int per_cell, const int32_t v[3],
                           int32_t out[3]) {
  /* The cells this one voxel reaches (at most 3 per axis), hashed as for any box. */
  const int32_t one[3] = {1, 1, 1};
  int32_t c0[3], cn[3];
  solid_jitter_cell_range(v, one, c0, cn);
  const size_t entries =
      (size_t)cn[0] * (size_t)cn[1] * (size_t)cn[2] * (size_t)per_cell * SOLID_JIT_ENTRY;
  int32_t *cells = coh_malloc((entries ? entries : 1) * sizeof *cells, "jitter cells");
  if (!cells) return COH_ERROR_OUT_OF_MEMORY;
  solid_jitter_cells(seed, per_cell, c0, cn, cells);
  solid_jitter_from_cells(t, cells, per_cell, c0, cn, v, out);
  free(cells);
  return COH_SUCCESS;
}
