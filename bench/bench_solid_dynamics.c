/* Diagnostics of the synthesis dynamics (companion of bench_solid): for each exemplar and
 * configuration (3D or 2D candidates, 2 or 4 passes) the quality figure of §7.5.5 together with
 * what it does not show:
 *   coherent  the fraction of neighbouring voxel pairs that continue each other's exemplar
 *             coordinate (for the two exemplars whose planes contain the pair's axis, one step
 *             along that exemplar axis), at the finest level;
 *   disparity the RMS difference between a voxel's three exemplar values and their mean;
 *   contrast  the standard deviation of the volume's colours over the exemplar's (a volume that
 *             drifts to flat exemplar regions falls well below 1; the mean of three independent
 *             lookups gives about 0.58);
 *   coverage  the reverse of the quality figure: the mean distance (8-bit RMS) from random
 *             exemplar neighbourhoods to their nearest slice neighbourhood (three slices per
 *             axis), which grows when the volume lacks the exemplar's structure (a flat volume
 *             matches the slice figure well, not this one).
 * usage: bench_solid_dynamics [--device D] [--exemplars DIR] [--size N] [--seeds K] [--quick]
 * Internal API (the finest-level triples), hence the static library. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "coh/coh.h"
#include "solid/synth.h"

typedef struct figures {
  double error, coherent, disparity, contrast, coverage;
} figures;

/* Mean over 100 random pixels of each exemplar of the distance to the nearest 5x5 neighbourhood
 * of the slices x, y or z = N/4, N/2, 3N/4 in that exemplar's orientation. */
static double coverage(const coh_solid_cands *c, const float *vol, int N, uint32_t seed) {
  const int cc = c->color_channels, ch = c->channels, S = 100;
  double total = 0;
  for (int e = 0; e < 3; e++) {
    const solid_level *lv = solid_lv(c, 0, e);
    for (int s = 0; s < S; s++) {
      const uint32_t h = solid_hash32(seed * 7919u + (uint32_t)(e * S + s));
      const int px = (int)(h % (uint32_t)lv->w), py = (int)((h >> 16) % (uint32_t)lv->h);
      double best = 1e300;
      for (int k = 1; k <= 3; k++)
        for (int b = 2; b < N - 2; b++)
          for (int a = 2; a < N - 2; a++) {
            double dsum = 0;
            for (int dv = -2; dv <= 2 && dsum < best; dv++)
              for (int du = -2; du <= 2; du++) {
                /* E_x (u, v) = (y, z), E_y = (z, x), E_z = (x, y); the slice axis is e */
                int r[3];
                r[e] = k * N / 4;
                r[(e + 1) % 3] = a + du;
                r[(e + 2) % 3] = b + dv;
                const float *vp =
                    vol + ((size_t)r[0] + (size_t)N * ((size_t)r[1] + (size_t)N * (size_t)r[2])) *
                              (size_t)cc;
                const uint8_t *ep = lv->pix + ((size_t)solid_mod(px + du, lv->w) +
                                               (size_t)lv->w * (size_t)solid_mod(py + dv, lv->h)) *
                                                  (size_t)ch;
                for (int q = 0; q < cc; q++) {
                  const double t = 255.0 * vp[q] - ep[q];
                  dsum += t * t;
                }
              }
            if (dsum < best) best = dsum;
          }
      total += sqrt(best / (25.0 * cc));
    }
  }
  return total / (3.0 * S);
}

/* Exemplar-axis step of a move along volume axis a in the plane of exemplar e (a != e):
 * E_x (u = y, v = z), E_y (u = z, v = x), E_z (u = x, v = y). */
static void step_of(int e, int a, int *du, int *dv) {
  const int along_u = (e == 0 && a == 1) || (e == 1 && a == 2) || (e == 2 && a == 0);
  *du = along_u;
  *dv = !along_u;
}

static double exemplar_std(const solid_level *lv, int channels, int cc) {
  const size_t n = (size_t)lv->w * (size_t)lv->h;
  double s = 0, s2 = 0;
  for (size_t i = 0; i < n; i++)
    for (int k = 0; k < cc; k++) {
      double v = lv->pix[i * (size_t)channels + (size_t)k];
      s += v;
      s2 += v * v;
    }
  s /= (double)(n * (size_t)cc);
  return sqrt(s2 / (double)(n * (size_t)cc) - s * s);
}

static int measure(coh_ctx *ctx, const coh_solid_cands *c, int use_3d, int passes, int N, int seeds,
                   figures *f) {
  memset(f, 0, sizeof *f);
  const int cc = c->color_channels, ch = c->channels;
  const size_t n = (size_t)N * N * N;
  uint32_t *tr = malloc(n * 12);
  uint16_t *sums = malloc(n * (size_t)cc * 2);
  float *vol = malloc(n * (size_t)cc * sizeof(float));
  int st = (!tr || !sums || !vol) ? COH_ERROR_OUT_OF_MEMORY : COH_SUCCESS;
  const double ex_std = exemplar_std(solid_lv(c, 0, 2), ch, cc);
  for (int seed = 1; seed <= seeds && st == COH_SUCCESS; seed++) {
    coh_solid_params p;
    coh_solid_params_defaults(&p);
    p.seed = (uint32_t)seed;
    p.use_3d = use_3d;
    p.passes = passes;
    coh_solid_plan *plan = NULL;
    st = coh_solid_plan_create(ctx, c, &p, &plan);
    const solid_box box = {{0, 0, 0}, {N, N, N}};
    if (st == COH_SUCCESS) st = solid_synthesize_tile(plan, &box, NULL, tr, sums, NULL);
    coh_solid_plan_destroy(&plan);
    if (st != COH_SUCCESS) break;
    double mean = 0, m2 = 0, disp = 0;
    for (size_t i = 0; i < n * (size_t)cc; i++) {
      vol[i] = (float)sums[i] / 765.0f;
      mean += sums[i] / 3.0;
      m2 += (sums[i] / 3.0) * (sums[i] / 3.0);
    }
    mean /= (double)(n * (size_t)cc);
    f->contrast += sqrt(m2 / (double)(n * (size_t)cc) - mean * mean) / ex_std / seeds;
    size_t coherent = 0, pairs = 0;
    for (int z = 0; z < N; z++)
      for (int y = 0; y < N; y++)
        for (int x = 0; x < N; x++) {
          const size_t i = (size_t)x + (size_t)N * ((size_t)y + (size_t)N * (size_t)z);
          for (int k = 0; k < cc; k++) {
            double v[3], m = 0;
            for (int e = 0; e < 3; e++)
              m += v[e] =
                  solid_lv(c, 0, e)->pix[(size_t)tr[3 * i + (size_t)e] * (size_t)ch + (size_t)k];
            m /= 3;
            for (int e = 0; e < 3; e++)
              disp += (v[e] - m) * (v[e] - m);
          }
          for (int a = 0; a < 3; a++) {
            int q[3] = {x, y, z};
            if (++q[a] >= N) continue;
            const size_t j = (size_t)q[0] + (size_t)N * ((size_t)q[1] + (size_t)N * (size_t)q[2]);
            for (int e = 0; e < 3; e++) {
              if (e == a) continue;
              int du, dv;
              step_of(e, a, &du, &dv);
              pairs++;
              coherent += tr[3 * j + (size_t)e] ==
                          solid_offset(solid_lv(c, 0, e), tr[3 * i + (size_t)e], du, dv);
            }
          }
        }
    f->disparity += sqrt(disp / (double)(n * (size_t)cc * 3)) / seeds;
    f->coherent += (double)coherent / (double)pairs / seeds;
    double e = 0;
    const int32_t sz[3] = {N, N, N};
    st = coh_solid_slice_error(c, vol, sz, 150, 7 + (uint32_t)seed, &e);
    f->error += e / seeds;
    f->coverage += coverage(c, vol, N, (uint32_t)seed) / seeds;
  }
  free(tr);
  free(sums);
  free(vol);
  return st;
}

int main(int argc, char **argv) {
  const char *device = NULL, *dir = NULL;
  int N = 48, seeds = 2;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--device") && i + 1 < argc)
      device = argv[++i];
    else if (!strcmp(argv[i], "--exemplars") && i + 1 < argc)
      dir = argv[++i];
    else if (!strcmp(argv[i], "--size") && i + 1 < argc)
      N = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--seeds") && i + 1 < argc)
      seeds = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--quick")) {
      N = 32;
      seeds = 1;
    } else {
      printf("usage: bench_solid_dynamics [--device D] [--exemplars DIR] [--size N] [--seeds K] "
             "[--quick]\n");
      return strcmp(argv[i], "--help") ? 2 : 0;
    }
  }
  if (N < 8 || N > 64 || seeds < 1) {
    fprintf(stderr, "bench_solid_dynamics: --size 8..64, --seeds >= 1\n");
    return 2;
  }
  if (!dir && access("../shared/data/exemplars", R_OK) == 0) dir = "../shared/data/exemplars";
  coh_ctx *ctx = NULL;
  if (coh_ctx_create(&ctx, device) != COH_SUCCESS) {
    fprintf(stderr, "bench_solid_dynamics: %s\n", coh_last_error());
    return 3;
  }
  const char *names[6] = {"gimp_terra.png",         "gimp_amethyst.png",     "gimp_marble3.png",
                          "skimage_gravel_128.png", "skimage_brick_128.png", "gravel_64.png"};
  const int conf[4][2] = {{1, 2}, {1, 4}, {0, 2}, {0, 4}};
  printf("synthesis dynamics on %s, %d^3 volumes, seeds 1-%d: slice error (lower is better) / "
         "coherent pairs / disparity / contrast / coverage (lower is better)\n",
         coh_ctx_device(ctx)->id, N, seeds);
  printf("  %-24s %-31s %-31s %-31s %-31s %s\n", "exemplar", "3D@2", "3D@4", "2D@2", "2D@4",
         "3D@2 <= 2D@4");
  int st = COH_SUCCESS;
  for (int k = 0; k < 6 && st == COH_SUCCESS; k++) {
    char path[1024];
    if (k < 5 && !dir) continue;
    snprintf(path, sizeof path, k < 5 ? "%s/%s" : "tests/data/%s%s", k < 5 ? dir : "exemplars/",
             names[k]);
    if (access(path, R_OK) != 0) continue;
    coh_image img[3];
    coh_solid_exemplars ex;
    coh_solid_cands *c = NULL;
    st = coh_solid_exemplars_read(path, NULL, NULL, 0, img, &ex);
    if (st == COH_SUCCESS) {
      st = coh_solid_precompute(&ex, NULL, &c);
      for (int e = 0; e < 3; e++)
        coh_image_free(&img[e]);
    }
    figures f[4];
    for (int m = 0; m < 4 && st == COH_SUCCESS; m++)
      st = measure(ctx, c, conf[m][0], conf[m][1], N, seeds, &f[m]);
    if (st == COH_SUCCESS) {
      printf("  %-24s", names[k]);
      for (int m = 0; m < 4; m++) {
        char cell[64];
        snprintf(cell, sizeof cell, "%.2f/%4.1f%%/%.1f/%.2f/%.2f", f[m].error, 100 * f[m].coherent,
                 f[m].disparity, f[m].contrast, f[m].coverage);
        printf(" %-31s", cell);
      }
      printf(" slice %s, coverage %s\n", f[0].error <= f[3].error ? "met" : "missed",
             f[0].coverage <= f[3].coverage ? "met" : "missed");
    }
    coh_solid_cands_destroy(&c);
  }
  coh_ctx_destroy(&ctx);
  if (st != COH_SUCCESS) {
    fprintf(stderr, "bench_solid_dynamics: %s\n", coh_last_error());
    return 3;
  }
  return 0;
}
