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

#include "solid_quality.h"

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

/* The Fig. 7.12 analogue (--figure): per exemplar a row of the exemplar's top-left N x N pixels
 * and the middle z slice (E_z's orientation: x right, y down) of each configuration's volume,
 * FIG_SCALE times enlarged, FIG_GAP white pixels apart. */
enum { FIG_SCALE = 2, FIG_GAP = 4 };
static int FIG_COLS = 6;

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

/* ---- speed: pre-computation, volumes, cuts (with the coarse-level cache), chains ------------ */

/* Median of k timings of a 256^2 cut (plan warm; counts only, no phase timings). */
static int time_cut(coh_solid_plan *plan, const double pt[3], const double nm[3], int k,
                    int drop_cache, double *median, coh_solid_stats *stats) {
  double t[16];
  int st = 0;
  for (int i = 0; i < k && !st; i++) {
    coh_image cut = {0};
    if (drop_cache) coh_solid_cache_drop(plan);
    if (stats) memset(stats, 0, sizeof *stats);
    const double t0 = now();
    st = coh_solid_cut(plan, pt, nm, 256, &cut, stats);
    t[i] = now() - t0;
    coh_image_free(&cut);
  }
  for (int i = 1; i < k; i++) /* insertion sort */
    for (int j = i; j > 0 && t[j] < t[j - 1]; j--) {
      const double x = t[j];
      t[j] = t[j - 1];
      t[j - 1] = x;
    }
  *median = t[k / 2];
  return st;
}

static int speed(coh_ctx *dev, coh_ctx *ref, const char *dir, int quick) {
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
  fprintf(out, "solid synthesis on %s (%s) vs cpu-ref; exemplars: %s, %s\n",
          coh_ctx_device(dev)->id, coh_ctx_device(dev)->name, p64,
          p128[0] ? p128 : "(generated 128x128 RGB)");
  /* 1. pre-computation */
  coh_solid_cands *c64 = NULL, *c128 = NULL;
  double t64 = 0, t128 = 0;
  if (!st && exists(p64)) st = precompute(p64, NULL, &c64, &t64);
  if (!st) st = precompute(p128[0] ? p128 : NULL, &gen128, &c128, &t128);
  coh_image_free(&gen128);
  if (st || !c64) {
    fprintf(stderr, "bench_solid: precompute: %s\n", coh_last_error());
    coh_solid_cands_destroy(&c64);
    coh_solid_cands_destroy(&c128);
    return 1;
  }
  coh_solid_cands_info i64, i128;
  coh_solid_cands_describe(c64, &i64);
  coh_solid_cands_describe(c128, &i128);
  fprintf(out,
          "precompute 64^2: %.2f s (probe %.2f s), file %zu bytes; 128^2: %.2f s, file %zu "
          "bytes\n",
          t64, i64.seconds[5], i64.file_bytes, t128, i128.file_bytes);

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
  const double v64 = 64.0 * 64 * 64, v128 = 128.0 * 128 * 128;
  if (!st) {
    fprintf(
        out, "64^3: device %.3f s (%.0f voxels/s), cpu-ref %.3f s (%.0f voxels/s), ratio %.2f\n",
        d64.seconds, v64 / d64.seconds, r64.seconds, v64 / r64.seconds, r64.seconds / d64.seconds);
    fprintf(out, "      per level (coarse to fine) device:");
    for (int l = 0; l < d64.stats.levels; l++)
      fprintf(out, " %.3f", d64.stats.seconds_level[l]);
    fprintf(out, " s; cpu-ref:");
    for (int l = 0; l < r64.stats.levels; l++)
      fprintf(out, " %.3f", r64.stats.seconds_level[l]);
    fprintf(out, " s\n      peak request buffers %.1f MB (max RSS grew %.1f MB), chain %zu\n",
            d64.stats.peak_bytes / 1e6, (rss1 - rss0) / 1024.0, d64.stats.chain);
    fprintf(out, "128^3: device %.3f s (%.0f voxels/s, %zu tiles)", d128.seconds,
            v128 / d128.seconds, d128.stats.tiles);
    if (!quick)
      fprintf(out, ", cpu-ref %.3f s (%.0f voxels/s), ratio %.2f", r128.seconds,
              v128 / r128.seconds, r128.seconds / d128.seconds);
    fprintf(out, "\n");
  }

  /* 3. 256^2 cuts, warm: at an angle (the headline), normal to z and normal to x, each without
   * the coarse-level cache (dropped before every cut), repeated (the cache of the previous
   * identical cut), and inside a region whose coarse levels were cached once */
  coh_solid_plan *plan = NULL;
  coh_image cut = {0};
  coh_solid_stats cs;
  const double pt[3] = {1000.5, -300.25, 77.0};
  const double normals[3][3] = {{0.3, -0.5, 0.81}, {0, 0, 1}, {1, 0, 0}};
  double cold[3] = {0, 0, 0}, again[3] = {0, 0, 0}, region = 0, region_prep = 0;
  const int reps = quick ? 3 : 7;
  if (!st) st = coh_solid_plan_create(dev, c64, &p, &plan);
  if (!st) st = coh_solid_cut(plan, pt, normals[0], 32, &cut, NULL);
  coh_image_free(&cut);
  for (int k = 0; k < 3 && !st; k++) {
    st = time_cut(plan, pt, normals[k], reps, 1, &cold[k], k == 0 ? &cs : NULL);
    if (!st) st = time_cut(plan, pt, normals[k], reps, 0, &again[k], NULL);
  }
  size_t hits = 0;
  /* regions whose coarse levels are cached once: 272 x 272 x 32 around the z cut (then a z cut
   * 6 voxels deeper), and 400^3 around the slanted cut (then a slanted cut 7 voxels further) */
  double region_a = 0, region_a_prep = 0;
  size_t hits_a = 0;
  if (!st) {
    const int32_t ro[3] = {1000 - 136, -300 - 136, 77 - 16}, rn[3] = {272, 272, 32};
    double t0 = now();
    st = coh_solid_cache_region(plan, ro, rn, NULL);
    region_prep = now() - t0;
    const double pt2[3] = {pt[0], pt[1], pt[2] + 6};
    coh_solid_stats rs;
    if (!st) st = time_cut(plan, pt2, normals[1], reps, 0, &region, &rs);
    hits = rs.cache_hits;
    const int32_t ao[3] = {1000 - 200, -300 - 200, 77 - 200}, an[3] = {400, 400, 400};
    t0 = now();
    if (!st) st = coh_solid_cache_region(plan, ao, an, NULL);
    region_a_prep = now() - t0;
    const double pt3[3] = {pt[0] + 7, pt[1], pt[2]};
    if (!st) st = time_cut(plan, pt3, normals[0], reps, 0, &region_a, &rs);
    hits_a = rs.cache_hits;
  }
  coh_solid_plan_destroy(&plan);
  if (!st)
    fprintf(out,
            "256^2 cut (median of %d): at an angle %.3f s (%zu voxels, chain %zu, %zu tiles), "
            "repeated %.3f s; normal to z %.3f s, repeated %.3f s; normal to x %.3f s, repeated "
            "%.3f s\n"
            "  coarse levels of a 272x272x32 region cached in %.3f s; then a z cut 6 voxels "
            "deeper, inside it, %.3f s (%zu cache hit)\n"
            "  coarse levels of a 400^3 region cached in %.3f s; then a slanted cut 7 voxels "
            "further, inside it, %.3f s (%zu cache hit)\n",
            reps, cold[0], cs.requested, cs.chain, cs.tiles, again[0], cold[1], again[1], cold[2],
            again[2], region_prep, region, hits, region_a_prep, region_a, hits_a);

  /* 4. chains of one voxel */
  size_t chain[2][2][2]; /* rule, levels 3/4, passes 2/4 */
  const int32_t v0[3] = {0, 0, 0};
  for (int r = 0; r < 2; r++)
    for (int l = 0; l < 2; l++)
      for (int qq = 0; qq < 2; qq++) {
        coh_solid_params cp = p;
        cp.rule = r ? COH_SOLID_SUBPASSES : COH_SOLID_JACOBI;
        cp.levels = 3 + l;
        cp.passes = 2 + 2 * qq;
        coh_solid_stats s;
        memset(&s, 0, sizeof s);
        coh_solid_chain(&cp, 4, v0, 1, &s);
        chain[r][l][qq] = s.chain;
      }
  if (!st)
    fprintf(out,
            "chain of voxel (0,0,0): jacobi 2 passes %zu (3 levels) / %zu (4 levels), 4 passes "
            "%zu / %zu; sub-passes 2 passes %zu / %zu, 4 passes %zu / %zu\n",
            chain[0][0][0], chain[0][1][0], chain[0][0][1], chain[0][1][1], chain[1][0][0],
            chain[1][1][0], chain[1][0][1], chain[1][1][1]);
  if (!st && json)
    printf("  \"precompute\": {\"s64\": %.4f, \"probe64\": %.4f, \"s128\": %.4f, \"bytes64\": "
           "%zu, \"bytes128\": %zu},\n"
           "  \"volume64\": {\"device_s\": %.4f, \"ref_s\": %.4f, \"peak_bytes\": %zu},\n"
           "  \"volume128\": {\"device_s\": %.4f, \"ref_s\": %.4f},\n"
           "  \"cut256\": {\"angle_s\": %.4f, \"angle_repeated_s\": %.4f, \"z_s\": %.4f, "
           "\"z_repeated_s\": %.4f, \"x_s\": %.4f, \"x_repeated_s\": %.4f, \"region_cache_s\": "
           "%.4f, \"z_in_region_s\": %.4f, \"region400_cache_s\": %.4f, "
           "\"angle_in_region_s\": %.4f},\n"
           "  \"chain\": {\"jacobi_2p_3l\": %zu, \"jacobi_2p_4l\": %zu, \"subpasses_2p_3l\": "
           "%zu},\n",
           t64, i64.seconds[5], t128, i64.file_bytes, i128.file_bytes, d64.seconds, r64.seconds,
           d64.stats.peak_bytes, d128.seconds, r128.seconds, cold[0], again[0], cold[1], again[1],
           cold[2], again[2], region_prep, region, region_a_prep, region_a, chain[0][0][0],
           chain[0][1][0], chain[1][0][0]);
  if (st) fprintf(stderr, "bench_solid: %s\n", coh_last_error());
  coh_solid_cands_destroy(&c64);
  coh_solid_cands_destroy(&c128);
  return st;
}

/* ---- the quality table ---------------------------------------------------------------------- */

typedef struct quality_opts {
  int size, seeds, truths, exemplars;
  const char *only; /* substring of the input names, or NULL */
  int nv;
  sq_variant v[8];
} quality_opts;

static const char *default_variants[] = {
    "previous:pd=4,pdc=4,beta=0,start=0", /* the synthesis before issue 26 */
    "default", "2D@4:use3d=0,passes=4", "3D@4:passes=4"};

static int quality_table(coh_ctx *dev, const char *dir, int quick, const quality_opts *q,
                         const char *figure_path) {
  sq_input inputs[64];
  int ni = 0;
  if (q->exemplars) {
    glob_t found;
    memset(&found, 0, sizeof found);
    char pattern[1024];
    snprintf(pattern, sizeof pattern, "%s/%s", dir ? dir : ".", quick ? "gimp_terra.png" : "*.png");
    static char paths[64][1024];
    if (dir && glob(pattern, 0, NULL, &found) == 0)
      for (size_t k = 0; k < found.gl_pathc && ni < 48; k++) {
        snprintf(paths[ni], sizeof paths[ni], "%s", found.gl_pathv[k]);
        inputs[ni] = (sq_input){"", paths[ni], SM_TRUTH_BALLS, 0};
        ni++;
      }
    globfree(&found);
    if (exists("tests/data/exemplars/gravel_64.png"))
      inputs[ni++] = (sq_input){"", "tests/data/exemplars/gravel_64.png", SM_TRUTH_BALLS, 0};
    for (int i = 0; i < ni; i++) {
      const char *name = strrchr(inputs[i].path, '/') ? strrchr(inputs[i].path, '/') + 1 : "";
      snprintf(inputs[i].name, sizeof inputs[i].name, "%.*s", (int)strcspn(name, "."), name);
    }
  }
  if (q->truths)
    for (int k = 0; k < 3; k++) {
      inputs[ni] = (sq_input){"", NULL, (sm_truth_kind)k, 64};
      snprintf(inputs[ni].name, sizeof inputs[ni].name, "truth:%s",
               sm_truth_name((sm_truth_kind)k));
      ni++;
    }
  const int n = q->size, nv = q->nv;
  FIG_COLS = nv + 1;
  coh_image fig = {0};
  int fig_rows = 0;
  float *slice = malloc((size_t)n * n * 3 * sizeof(float));
  float *exem = malloc((size_t)n * n * 3 * sizeof(float));
  sq_result *res = calloc((size_t)ni * (size_t)nv, sizeof *res);
  char *ran = calloc((size_t)ni, 1);
  if (!slice || !exem || !res || !ran || (figure_path && figure_open(&fig, n, ni))) {
    fprintf(stderr, "bench_solid: no memory for the quality table\n");
    free(slice);
    free(exem);
    free(res);
    free(ran);
    return 1;
  }
  fprintf(out,
          "quality (%d^3 volumes, truths 64^3, seeds 1-%d; 2side = mean of slice->exemplar and "
          "exemplar->slice 5x5 RMS distances, W1 colour histogram, acf = slice autocovariance "
          "error along x y z, contr = luminance std over the exemplar's; truths also: bright "
          "fraction over the truth's and acf error over the truth's slice variation):\n",
          n, q->seeds);
  int st = 0;
  for (int i = 0; i < ni && !st; i++) {
    if (q->only && !strstr(inputs[i].name, q->only)) continue;
    ran[i] = 1;
    for (int k = 0; k < nv && !st; k++) {
      sq_result *r = &res[i * nv + k];
      /* a truth is compared in 3D at 64^3 at least (one 48^3 volume's own slices miss the mean
       * slice autocovariance by more than the truth's slice-to-slice variation) */
      const int side = inputs[i].path || n >= 64 ? n : 64;
      const int direct = figure_path && side == n;
      st = sq_run(dev, &inputs[i], &q->v[k], side, q->seeds, r, direct ? slice : NULL,
                  direct && k == 0 ? exem : NULL);
      sq_result cell; /* the figure's cells are n x n: a truth's seed 1 again at n */
      if (!st && figure_path && !direct)
        st = sq_run(dev, &inputs[i], &q->v[k], n, 1, &cell, slice, k == 0 ? exem : NULL);
      if (st) {
        fprintf(stderr, "bench_solid: %s / %s: %s\n", inputs[i].name, q->v[k].name,
                coh_last_error());
        break;
      }
      fprintf(out, "  %-22s %-10s 2side %6.2f (e2s %6.2f) W1 %6.2f acf %.3f %.3f %.3f contr %.2f",
              inputs[i].name, q->v[k].name, r->f.two_sided, r->f.exemplar_to_slice, r->f.w1,
              r->f.acf_error[0], r->f.acf_error[1], r->f.acf_error[2], r->f.contrast);
      if (r->is_truth)
        fprintf(out, " | bright %.3f (truth %.3f) acf/var %.2f %.2f %.2f", r->t.bright_ratio,
                r->truth_bright, r->t.acf_ratio[0], r->t.acf_ratio[1], r->t.acf_ratio[2]);
      fprintf(out, "  [%.1f s + %.1f s]\n", r->seconds_pre, r->seconds_synth);
      fflush(out);
      if (figure_path) {
        if (k == 0) figure_cell(&fig, fig_rows, 0, exem, n, n, n, 3);
        figure_cell(&fig, fig_rows, 1 + k, slice, n, n, n, 3);
      }
    }
    if (figure_path) fig_rows++;
  }
  /* Summary: each variant against the first, on the exemplar images (not the truths). */
  if (!st && nv > 1) {
    for (int k = 1; k < nv; k++) {
      int m = 0, w1 = 0, acf = 0, contrast = 0, contrast0 = 0;
      for (int i = 0; i < ni; i++) {
        if (!ran[i] || !inputs[i].path) continue;
        const sq_result *a = &res[i * nv], *b = &res[i * nv + k];
        m++;
        w1 += b->f.w1 < a->f.w1;
        acf += b->f.acf_error_mean < a->f.acf_error_mean;
        contrast += b->f.contrast >= 0.85;
        contrast0 += a->f.contrast >= 0.85;
      }
      fprintf(out,
              "%s vs %s on %d exemplars: W1 better on %d, acf error better on %d; contrast >= "
              "0.85 on %d (%s: %d)\n",
              q->v[k].name, q->v[0].name, m, w1, acf, contrast, q->v[0].name, contrast0);
    }
    /* 3D after 2 passes against 2D after 4, by the two-sided measure (variants named so) */
    int i3 = -1, i2 = -1;
    for (int k = 0; k < nv; k++) {
      if (!strcmp(q->v[k].name, "default")) i3 = k;
      if (!strcmp(q->v[k].name, "2D@4")) i2 = k;
    }
    if (i3 >= 0 && i2 >= 0) {
      int m = 0, met = 0;
      for (int i = 0; i < ni; i++) {
        if (!ran[i] || !inputs[i].path) continue;
        m++;
        met += res[i * nv + i3].f.two_sided <= res[i * nv + i2].f.two_sided;
      }
      fprintf(out, "default (3D@2) two-sided <= 2D@4 on %d of %d exemplars\n", met, m);
    }
  }
  if (json) {
    printf("  \"quality\": {\"size\": %d, \"seeds\": %d, \"rows\": [", n, q->seeds);
    int first = 1;
    for (int i = 0; i < ni; i++)
      for (int k = 0; k < nv && ran[i]; k++) {
        const sq_result *r = &res[i * nv + k];
        printf("%s\n    {\"input\": \"%s\", \"variant\": \"%s\", \"two_sided\": %.3f, "
               "\"slice_to_exemplar\": %.3f, \"exemplar_to_slice\": %.3f, \"w1\": %.3f, "
               "\"acf_error\": [%.4f, %.4f, %.4f], \"contrast\": %.3f, \"spectrum_error\": %.4f",
               first ? "" : ",", inputs[i].name, q->v[k].name, r->f.two_sided,
               r->f.slice_to_exemplar, r->f.exemplar_to_slice, r->f.w1, r->f.acf_error[0],
               r->f.acf_error[1], r->f.acf_error[2], r->f.contrast, r->f.spectrum_error_mean);
        if (r->is_truth)
          printf(", \"bright_ratio\": %.4f, \"truth_bright\": %.4f, \"acf_over_variation\": [%.3f, "
                 "%.3f, %.3f]",
                 r->t.bright_ratio, r->truth_bright, r->t.acf_ratio[0], r->t.acf_ratio[1],
                 r->t.acf_ratio[2]);
        printf("}");
        first = 0;
      }
    printf("\n  ]}\n");
  }
  if (!st && figure_path && fig_rows) {
    if (figure_write(&fig, fig_rows, n, figure_path))
      fprintf(stderr, "bench_solid: --figure: %s\n", coh_last_error());
    else {
      fprintf(out, "figure (rows: inputs; columns: exemplar E_z");
      for (int k = 0; k < nv; k++)
        fprintf(out, ", %s", q->v[k].name);
      fprintf(out, "; middle z slices, seed 1): %s\n", figure_path);
    }
  }
  coh_image_free(&fig);
  free(slice);
  free(exem);
  free(res);
  free(ran);
  return st;
}

static int usage_exit(void) {
  printf(
      "usage: bench_solid [--device D] [--exemplars DIR] [--quick] [--json] [--figure FILE.png]\n"
      "                   [--quality-only] [--variant NAME[:key=value,...]]... [--size N]\n"
      "                   [--seeds K] [--only TEXT] [--no-truths] [--no-exemplars]\n"
      "  variant keys: pd pdc beta probe (pre-computation), start (0 slab, 1 slab layers, 2 "
      "planes) passes use3d levels k2f k3f\n"
      "  k2c k3c jitter (synthesis); default variants: previous, default, 2D@4, 3D@4\n");
  return 0;
}

int main(int argc, char **argv) {
  const char *device = NULL, *dir = NULL, *figure_path = NULL;
  int quick = 0, quality_only = 0;
  quality_opts q;
  memset(&q, 0, sizeof q);
  q.size = 48;
  q.seeds = 2;
  q.truths = q.exemplars = 1;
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
    else if (!strcmp(argv[i], "--quality-only"))
      quality_only = 1;
    else if (!strcmp(argv[i], "--variant") && i + 1 < argc && q.nv < 8) {
      if (sq_parse_variant(argv[++i], &q.v[q.nv++])) {
        fprintf(stderr, "bench_solid: bad --variant '%s'\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(argv[i], "--size") && i + 1 < argc)
      q.size = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--seeds") && i + 1 < argc)
      q.seeds = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--only") && i + 1 < argc)
      q.only = argv[++i];
    else if (!strcmp(argv[i], "--no-truths"))
      q.truths = 0;
    else if (!strcmp(argv[i], "--no-exemplars"))
      q.exemplars = 0;
    else if (!strcmp(argv[i], "--help"))
      return usage_exit();
    else {
      fprintf(stderr, "bench_solid: unknown argument '%s' (--help)\n", argv[i]);
      return 2;
    }
  }
  if (q.size < 16 || q.size > 128 || q.seeds < 1 || q.seeds > 8) {
    fprintf(stderr, "bench_solid: --size 16..128, --seeds 1..8\n");
    return 2;
  }
  if (q.nv == 0)
    for (size_t k = 0; k < sizeof default_variants / sizeof *default_variants; k++)
      sq_parse_variant(default_variants[k], &q.v[q.nv++]);
  if (quick) {
    q.size = 32;
    q.seeds = 1;
  }
  out = json ? stderr : stdout;
  if (!dir) dir = exists("../shared/data/exemplars") ? "../shared/data/exemplars" : NULL;
  coh_ctx *dev = NULL, *ref = NULL;
  int st = coh_ctx_create(&dev, device);
  if (!st) st = coh_ctx_create(&ref, "cpu-ref");
  if (st) {
    fprintf(stderr, "bench_solid: %s\n", coh_last_error());
    return 3;
  }
  if (json) printf("{\n  \"device\": \"%s\",\n", coh_ctx_device(dev)->id);
  if (!quality_only) st = speed(dev, ref, dir, quick);
  if (!st) st = quality_table(dev, dir, quick, &q, figure_path);
  if (json) printf("}\n");
  coh_ctx_destroy(&dev);
  coh_ctx_destroy(&ref);
  if (st) {
    fprintf(stderr, "bench_solid: %s\n", coh_last_error());
    return 3;
  }
  return 0;
}
