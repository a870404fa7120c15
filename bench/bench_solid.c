/* Benchmark of lazy solid synthesis (`./do bench` runs it with the others): pre-computation
 * of 64^2 and 128^2 exemplars, full 64^3 and 128^3 volumes on the device and on cpu-ref
 * (voxels/s, seconds per level), a 256^2 planar cut, the dependency chain of one voxel under
 * both read rules, and the quality figure of §7.5.5 per exemplar: the slice neighbourhood error
 * of 3D-candidate synthesis after 2 and 4 iterations against 2D candidates only and against a
 * random tiling, on every exemplar of ../shared/data/exemplars when present and the project's
 * gravel_64 (--figure FILE.png: the Fig. 7.12 analogue, slices of each configuration).
 * usage: bench_solid [--device D] [--exemplars DIR] [--quick] [--json] [--figure FILE.png]
 * Timings on a shared 2-core machine are noisy: compare ratios from one run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <glob.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <coh/coh.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int json = 0;
static FILE *out; /* human-readable lines go to stdout, or stderr under --json */

static int exists(const char *p) { return access(p, R_OK) == 0; }

static long rss_kb(void) {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

static int precompute(const char *path, const coh_image *generated, coh_solid_cands **c,
                      double *seconds) {
  coh_image img[3];
  coh_solid_exemplars ex;
  int st;
  double t0 = now();
  if (path) {
    st = coh_solid_exemplars_read(path, NULL, NULL, 0, img, &ex);
    if (st) return st;
  } else {
    memset(img, 0, sizeof img);
    ex = (coh_solid_exemplars){{generated, NULL, NULL}, 0};
  }
  st = coh_solid_precompute(&ex, NULL, c);
  *seconds = now() - t0;
  for (int e = 0; e < 3; e++)
    coh_image_free(&img[e]);
  return st;
}

typedef struct run {
  double seconds;
  coh_solid_stats stats;
} run;

static int synth(coh_ctx *ctx, const coh_solid_cands *c, const coh_solid_params *p, int n,
                 float *vol, run *r) {
  coh_solid_plan *plan = NULL;
  int st = coh_solid_plan_create(ctx, c, p, &plan);
  if (st) return st;
  const int32_t o[3] = {0, 0, 0}, s[3] = {n, n, n};
  memset(&r->stats, 0, sizeof r->stats);
  r->stats.time_phases = 1; /* seconds per level for the table (waits after every phase) */
  double t0 = now();
  uint8_t *v8 = vol ? NULL : malloc((size_t)n * n * n * 3);
  st = coh_solid_synthesize_box(plan, o, s, v8, vol, &r->stats);
  r->seconds = now() - t0;
  free(v8);
  coh_solid_plan_destroy(&plan);
  return st;
}

/* Random tiling: 16^3 blocks, each with its own random offset in each exemplar (the three
 * exemplar planes tiled straight, colour = mean of the three), from the finest exemplar image. */
static void random_tiling(const coh_image *img, int n, uint32_t seed, float *vol) {
  const int w = img->width, h = img->height, ch = img->channels, cc = ch >= 3 ? 3 : 1;
  for (int z = 0; z < n; z++)
    for (int y = 0; y < n; y++)
      for (int x = 0; x < n; x++) {
        uint32_t b = (uint32_t)(x / 16 + 97 * (y / 16) + 9973 * (z / 16)) * 2654435761u ^ seed;
        const int uv[3][2] = {{y, z}, {z, x}, {x, y}}; /* E_x (y,z), E_y (z,x), E_z (x,y) */
        for (int k = 0; k < cc; k++) {
          double s = 0;
          for (int e = 0; e < 3; e++) {
            uint32_t hsh = b * (uint32_t)(e + 1) * 0x9e3779b9u;
            hsh ^= hsh >> 15;
            int u = (uv[e][0] + (int)(hsh % (uint32_t)w)) % w;
            int v = (uv[e][1] + (int)((hsh >> 12) % (uint32_t)h)) % h;
            s += floor(255.0 * img->pixels[((size_t)u + (size_t)w * (size_t)v) * (size_t)ch +
                                           (size_t)(ch >= 3 ? k : 0)] +
                       0.5);
          }
          vol[((size_t)x + (size_t)n * ((size_t)y + (size_t)n * (size_t)z)) * (size_t)cc +
              (size_t)k] = (float)(s / 765.0);
        }
      }
}

/* The Fig. 7.12 analogue (--figure): per exemplar a row of the exemplar's top-left N x N pixels
 * and the middle z slice (E_z's orientation: x right, y down) of each configuration's volume,
 * FIG_SCALE times enlarged, FIG_GAP white pixels apart. */
enum { FIG_COLS = 6, FIG_SCALE = 2, FIG_GAP = 4 };

static int figure_open(coh_image *fig, int n, int rows) {
  const int cell = n * FIG_SCALE;
  if (coh_image_alloc(fig, FIG_COLS * cell + (FIG_COLS + 1) * FIG_GAP,
                      rows * cell + (rows + 1) * FIG_GAP, 3))
    return 1;
  for (size_t i = 0; i < (size_t)fig->width * (size_t)fig->height * 3; i++)
    fig->pixels[i] = 1.0f;
  return 0;
}

/* Cell (row, col): n x n pixels of a w x h picture with `ch` channels (1: grey) whose pixel
 * (x, y) is at src[(x + y * w) * ch], repeated toroidally where the picture is smaller (an
 * exemplar may be as small as COH_SOLID_MIN_EXEMPLAR). */
static void figure_cell(coh_image *fig, int row, int col, const float *src, int n, int w, int h,
                        int ch) {
  const int x0 = FIG_GAP + col * (n * FIG_SCALE + FIG_GAP);
  const int y0 = FIG_GAP + row * (n * FIG_SCALE + FIG_GAP);
  for (int y = 0; y < n * FIG_SCALE; y++)
    for (int x = 0; x < n * FIG_SCALE; x++) {
      const float *v =
          src +
          ((size_t)(x / FIG_SCALE % w) + (size_t)(y / FIG_SCALE % h) * (size_t)w) * (size_t)ch;
      float *d = fig->pixels + ((size_t)(x0 + x) + (size_t)(y0 + y) * (size_t)fig->width) * 3;
      for (int c = 0; c < 3; c++)
        d[c] = v[ch >= 3 ? c : 0];
    }
}

/* Writes the first `rows` rows of the figure. */
static int figure_write(const coh_image *fig, int rows, int n, const char *path) {
  coh_image used = *fig;
  used.height = rows * (n * FIG_SCALE + FIG_GAP) + FIG_GAP;
  return coh_image_write(path, &used, COH_IMAGE_KEEP_ENCODING); /* 8-bit values as they are */
}

int main(int argc, char **argv) {
  const char *device = NULL, *dir = NULL, *figure_path = NULL;
  int quick = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--device") && i + 1 < argc)
      device = argv[++i];
    else if (!strcmp(argv[i], "--exemplars") && i + 1 < argc)
      dir = argv[++i];
    else if (!strcmp(argv[i], "--quick"))
      quick = 1;
    else if (!strcmp(argv[i], "--json"))
      json = 1;
    else if (!strcmp(argv[i], "--figure") && i + 1 < argc)
      figure_path = argv[++i];
    else if (!strcmp(argv[i], "--help")) {
      printf("usage: bench_solid [--device D] [--exemplars DIR] [--quick] [--json] "
             "[--figure FILE.png]\n");
      return 0;
    }
  }
  out = json ? stderr : stdout;
  if (!dir) dir = exists("../shared/data/exemplars") ? "../shared/data/exemplars" : NULL;
  char p64[1024] = "", p128[1024] = "";
  if (dir) {
    snprintf(p64, sizeof p64, "%s/gimp_terra.png", dir);
    snprintf(p128, sizeof p128, "%s/skimage_gravel_128.png", dir);
  }
  if (!dir || !exists(p64)) snprintf(p64, sizeof p64, "tests/data/exemplars/gravel_64.png");
  coh_image gen128 = {0};
  int st = 0;
  if (!dir || !exists(p128)) {
    p128[0] = 0;
    st = coh_solid_example_exemplar(128, 128, 3, 5, &gen128);
  }
  coh_ctx *dev = NULL, *ref = NULL;
  if (!st) st = coh_ctx_create(&dev, device);
  if (!st) st = coh_ctx_create(&ref, "cpu-ref");
  if (st) {
    fprintf(stderr, "bench_solid: %s\n", coh_last_error());
    return 3;
  }
  fprintf(out, "solid synthesis on %s (%s) vs cpu-ref; exemplars: %s, %s\n",
          coh_ctx_device(dev)->id, coh_ctx_device(dev)->name, p64,
          p128[0] ? p128 : "(generated 128x128 RGB)");

  /* 1. pre-computation */
  coh_solid_cands *c64 = NULL, *c128 = NULL;
  double t64 = 0, t128 = 0;
  if (exists(p64)) st = precompute(p64, NULL, &c64, &t64);
  if (!st) st = precompute(p128[0] ? p128 : NULL, &gen128, &c128, &t128);
  if (st || !c64) {
    fprintf(stderr, "bench_solid: precompute: %s\n", coh_last_error());
    return 3;
  }
  coh_solid_cands_info i64, i128;
  coh_solid_cands_describe(c64, &i64);
  coh_solid_cands_describe(c128, &i128);
  fprintf(out, "precompute 64^2: %.2f s, file %zu bytes; 128^2: %.2f s, file %zu bytes\n", t64,
          i64.file_bytes, t128, i128.file_bytes);

  /* 2. full volumes: warm-up (kernel builds) then timed */
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  run warm, d64, r64, d128, r128 = {0};
  long rss0 = rss_kb();
  st = synth(dev, c64, &p, 16, NULL, &warm);
  if (!st) st = synth(dev, c64, &p, 64, NULL, &d64);
  long rss1 = rss_kb();
  if (!st) st = synth(ref, c64, &p, 64, NULL, &r64);
  if (!st) st = synth(dev, c128, &p, 128, NULL, &d128);
  if (!st && !quick) st = synth(ref, c128, &p, 128, NULL, &r128);
  if (st) {
    fprintf(stderr, "bench_solid: synthesis: %s\n", coh_last_error());
    return 3;
  }
  const double v64 = 64.0 * 64 * 64, v128 = 128.0 * 128 * 128;
  fprintf(out, "64^3: device %.3f s (%.0f voxels/s), cpu-ref %.3f s (%.0f voxels/s), ratio %.2f\n",
          d64.seconds, v64 / d64.seconds, r64.seconds, v64 / r64.seconds,
          r64.seconds / d64.seconds);
  fprintf(out, "      per level (coarse to fine) device:");
  for (int l = 0; l < d64.stats.levels; l++)
    fprintf(out, " %.3f", d64.stats.seconds_level[l]);
  fprintf(out, " s; cpu-ref:");
  for (int l = 0; l < r64.stats.levels; l++)
    fprintf(out, " %.3f", r64.stats.seconds_level[l]);
  fprintf(out, " s\n      peak request buffers %.1f MB (max RSS grew %.1f MB), chain %zu\n",
          d64.stats.peak_bytes / 1e6, (rss1 - rss0) / 1024.0, d64.stats.chain);
  fprintf(out, "128^3: device %.3f s (%.0f voxels/s, %zu tiles)", d128.seconds, v128 / d128.seconds,
          d128.stats.tiles);
  if (!quick)
    fprintf(out, ", cpu-ref %.3f s (%.0f voxels/s), ratio %.2f", r128.seconds, v128 / r128.seconds,
            r128.seconds / d128.seconds);
  fprintf(out, "\n");

  /* 3. 256^2 cuts, warm: at an angle (the headline), normal to z and normal to x */
  coh_solid_plan *plan = NULL;
  coh_image cut = {0};
  coh_solid_stats cs;
  memset(&cs, 0, sizeof cs);
  const double pt[3] = {1000.5, -300.25, 77.0};
  const double normals[3][3] = {{0.3, -0.5, 0.81}, {0, 0, 1}, {1, 0, 0}};
  double tcut[3] = {0, 0, 0};
  st = coh_solid_plan_create(dev, c64, &p, &plan);
  if (!st) st = coh_solid_cut(plan, pt, normals[0], 32, &cut, NULL);
  coh_image_free(&cut);
  for (int k = 0; k < 3 && !st; k++) {
    /* counts only (cs.time_phases = 0): phase timings wait for the device after every phase */
    double t0 = now();
    st = coh_solid_cut(plan, pt, normals[k], 256, &cut, k == 0 ? &cs : NULL);
    tcut[k] = now() - t0;
    coh_image_free(&cut);
  }
  coh_solid_plan_destroy(&plan);
  if (st) {
    fprintf(stderr, "bench_solid: cut: %s\n", coh_last_error());
    return 3;
  }
  fprintf(out,
          "256^2 cut: %.3f s on the device at an angle (%zu voxels, chain %zu, %zu tiles); "
          "normal to z %.3f s, normal to x %.3f s\n",
          tcut[0], cs.requested, cs.chain, cs.tiles, tcut[1], tcut[2]);

  /* 4. chains of one voxel */
  size_t chain[2][2][2]; /* rule, levels 3/4, passes 2/4 */
  const int32_t v0[3] = {0, 0, 0};
  for (int r = 0; r < 2; r++)
    for (int l = 0; l < 2; l++)
      for (int q = 0; q < 2; q++) {
        coh_solid_params cp = p;
        cp.rule = r ? COH_SOLID_SUBPASSES : COH_SOLID_JACOBI;
        cp.levels = 3 + l;
        cp.passes = 2 + 2 * q;
        coh_solid_stats s;
        memset(&s, 0, sizeof s);
        coh_solid_chain(&cp, 4, v0, 1, &s);
        chain[r][l][q] = s.chain;
      }
  fprintf(out,
          "chain of voxel (0,0,0): jacobi 2 passes %zu (3 levels) / %zu (4 levels), 4 passes "
          "%zu / %zu; sub-passes 2 passes %zu / %zu, 4 passes %zu / %zu\n",
          chain[0][0][0], chain[0][1][0], chain[0][0][1], chain[0][1][1], chain[1][0][0],
          chain[1][1][0], chain[1][0][1], chain[1][1][1]);

  /* 5. quality per exemplar: 3D / 2D candidates after 2 and 4 iterations, sub-passes, tiling */
  /* every exemplar of the directory (--quick: gimp_terra), then the project's gravel_64 */
  glob_t found;
  memset(&found, 0, sizeof found);
  char pattern[1024];
  snprintf(pattern, sizeof pattern, "%s/%s", dir ? dir : ".", quick ? "gimp_terra.png" : "*.png");
  if (!dir || glob(pattern, 0, NULL, &found) != 0) found.gl_pathc = 0;
  const size_t n_ex = found.gl_pathc + 1;
  const int N = quick ? 32 : 48, samples = quick ? 80 : 150;
  float *vol = malloc((size_t)N * N * N * 3 * sizeof(float));
  coh_image fig = {0};
  int fig_rows = 0, met = 0, measured = 0;
  if (figure_path && figure_open(&fig, N, (int)n_ex)) {
    fprintf(stderr, "bench_solid: --figure: no memory for the picture; not written\n");
    figure_path = NULL;
  }
  if (json)
    printf("{\n  \"device\": \"%s\",\n  \"precompute\": {\"s64\": %.4f, \"s128\": %.4f, "
           "\"bytes64\": %zu, \"bytes128\": %zu},\n",
           coh_ctx_device(dev)->id, t64, t128, i64.file_bytes, i128.file_bytes);
  if (json)
    printf(
        "  \"volume64\": {\"device_s\": %.4f, \"ref_s\": %.4f, \"peak_bytes\": %zu},\n"
        "  \"volume128\": {\"device_s\": %.4f, \"ref_s\": %.4f},\n  \"cut256_s\": %.4f, "
        "\"cut256_z_s\": %.4f, \"cut256_x_s\": %.4f,\n"
        "  \"chain\": {\"jacobi_2p_3l\": %zu, \"jacobi_2p_4l\": %zu, \"subpasses_2p_3l\": %zu},\n"
        "  \"quality\": [",
        d64.seconds, r64.seconds, d64.stats.peak_bytes, d128.seconds, r128.seconds, tcut[0],
        tcut[1], tcut[2], chain[0][0][0], chain[0][1][0], chain[1][0][0]);
  fprintf(out,
          "quality: mean 5x5 slice-neighbourhood distance to the exemplar (8-bit RMS; lower is "
          "better), %d^3 volumes, seeds 1-2:\n",
          N);
  fprintf(out, "  %-24s %7s %7s %7s %7s %7s %7s\n", "exemplar", "3D@2", "3D@4", "2D@2", "2D@4",
          "sub@2", "tiling");
  int first = 1;
  for (size_t k = 0; k < n_ex && !st; k++) {
    const char *path =
        k < found.gl_pathc ? found.gl_pathv[k] : "tests/data/exemplars/gravel_64.png";
    const char *name = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
    if (!exists(path)) continue;
    coh_solid_cands *c = NULL;
    double tp;
    if (precompute(path, NULL, &c, &tp)) { /* reported, not counted among the measured */
      fprintf(out, "  %-24s precompute failed: %s\n", name, coh_last_error());
      continue;
    }
    double q[6] = {0};
    coh_solid_cands_info ci;
    const int cc = coh_solid_cands_describe(c, &ci) == COH_SUCCESS ? ci.channels : 3;
    const int conf[5][3] = {{1, 2, 0}, {1, 4, 0}, {0, 2, 0}, {0, 4, 0}, {1, 2, 1}};
    for (int m = 0; m < 5 && !st; m++)
      for (uint32_t seed = 1; seed <= 2 && !st; seed++) {
        coh_solid_params qp = p;
        qp.use_3d = conf[m][0];
        qp.passes = conf[m][1];
        qp.rule = conf[m][2] ? COH_SOLID_SUBPASSES : COH_SOLID_JACOBI;
        qp.seed = seed;
        run r;
        st = synth(dev, c, &qp, N, vol, &r);
        double e = 0;
        const int32_t sz[3] = {N, N, N};
        if (!st) st = coh_solid_slice_error(c, vol, sz, samples, 7 + seed, &e);
        q[m] += e / 2;
        if (!st && figure_path && seed == 1 && m < 4)
          figure_cell(&fig, fig_rows, 1 + m, vol + (size_t)N * N * (N / 2) * cc, N, N, N, cc);
      }
    coh_image img[3];
    coh_solid_exemplars ex;
    if (!st && !coh_solid_exemplars_read(path, NULL, NULL, 0, img, &ex)) {
      for (uint32_t seed = 1; seed <= 2; seed++) {
        double e = 0;
        const int32_t sz[3] = {N, N, N};
        random_tiling(&img[0], N, seed, vol);
        coh_solid_slice_error(c, vol, sz, samples, 7 + seed, &e);
        q[5] += e / 2;
        if (figure_path && seed == 1)
          figure_cell(&fig, fig_rows, 5, vol + (size_t)N * N * (N / 2) * cc, N, N, N, cc);
      }
      if (figure_path) {
        figure_cell(&fig, fig_rows, 0, img[0].pixels, N, img[0].width, img[0].height,
                    img[0].channels);
        fig_rows++;
      }
      for (int e = 0; e < 3; e++)
        coh_image_free(&img[e]);
    }
    fprintf(out, "  %-24s %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f\n", name, q[0], q[1], q[2], q[3],
            q[4], q[5]);
    if (!st) {
      measured++;
      met += q[0] <= q[3];
    }
    if (json)
      printf("%s\n    {\"exemplar\": \"%s\", \"d3_2\": %.3f, \"d3_4\": %.3f, \"d2_2\": %.3f, "
             "\"d2_4\": %.3f, \"sub_2\": %.3f, \"tiling\": %.3f}",
             first ? "" : ",", name, q[0], q[1], q[2], q[3], q[4], q[5]);
    first = 0;
    coh_solid_cands_destroy(&c);
  }
  globfree(&found);
  if (json) printf("\n  ]\n}\n");
  fprintf(out, "3D@2 <= 2D@4 (the target) on %d of %d exemplars\n", met, measured);
  if (!st && figure_path && fig_rows) {
    if (figure_write(&fig, fig_rows, N, figure_path))
      fprintf(stderr, "bench_solid: --figure: %s\n", coh_last_error());
    else
      fprintf(out,
              "figure (rows: exemplars; columns: exemplar, 3D@2, 3D@4, 2D@2, 2D@4, tiling): "
              "%s\n",
              figure_path);
  }
  coh_image_free(&fig);
  free(vol);
  coh_image_free(&gen128);
  coh_solid_cands_destroy(&c64);
  coh_solid_cands_destroy(&c128);
  coh_ctx_destroy(&dev);
  coh_ctx_destroy(&ref);
  if (st) {
    fprintf(stderr, "bench_solid: %s\n", coh_last_error());
    return 3;
  }
  return 0;
}
