/* The diffusion benchmark problem (issue: "the heterogeneous 128^3 problem"), shared by
 * bench_diffusion.c and its hypre peer: an n^3 grid of spacing 1/n mm (a small, optically thin
 * cube), random blocks of 8^3 nodes with sigma_s' in [1, 10] and sigma_a in [0.01, 0.1] 1/mm
 * (counter-based hash: the same numbers on every run and machine), and a square light of
 * L_i = 1 covering a quarter of the front face, centred. The peer reads the matrix and b the
 * engine assembled (bench_diffusion writes them), so both solve the same system. */
#ifndef COH_BENCH_DIFFUSION_PROBLEM_H
#define COH_BENCH_DIFFUSION_PROBLEM_H

#include <stddef.h>
#include <stdint.h>

static inline uint32_t bench_hash32(uint32_t v) {
  v ^= v >> 16;
  v *= 0x7feb352dU;
  v ^= v >> 15;
  v *= 0x846ca68bU;
  v ^= v >> 16;
  return v;
}

static inline double bench_uniform(uint32_t stream, uint32_t index) {
  return (double)(bench_hash32(index * 0x9e3779b9U ^ bench_hash32(stream)) >> 8) / 16777216.0;
}

/* kappa, mu: n^3 floats; light: n^2 floats. */
static inline void bench_diffusion_problem(int n, float *kappa, float *mu, float *light) {
  size_t p = 0;
  for (int k = 0; k < n; k++)
    for (int j = 0; j < n; j++)
      for (int i = 0; i < n; i++, p++) {
        const uint32_t block =
            (uint32_t)(i / 8) + 1024u * ((uint32_t)(j / 8) + 1024u * (uint32_t)(k / 8));
        const double ss = 1.0 + 9.0 * bench_uniform(1, block);
        const double sa = 0.01 + 0.09 * bench_uniform(2, block);
        kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
        mu[p] = (float)sa;
      }
  for (int j = 0; j < n; j++)
    for (int i = 0; i < n; i++)
      light[(size_t)i + (size_t)n * j] =
          (i >= n / 4 && i < n / 4 + n / 2 && j >= n / 4 && j < n / 4 + n / 2) ? 1.0f : 0.0f;
}

/* The file bench_diffusion hands its peer: "COHDIFF1", int32 nx, ny, nz, then the finest
 * stencil (coh_diffusion_plan_get_stencil: 4 volumes) and b, float32. */
#define BENCH_DIFFUSION_MAGIC "COHDIFF1"

#endif
