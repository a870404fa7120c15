/* coh solid: lazy solid texture synthesis (thesis ch.7) — pre-compute candidates from
 * exemplars, then synthesise full volumes, planar cuts, mesh surfaces, or report the dependency
 * chain of a voxel set, all from the same seed-defined infinite volume. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli.h"
#include "core/error.h"

static double seconds_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int usage(const char *sub, const char *what, const char *value) {
  fprintf(stderr, "coh solid %s: %s '%s' (coh solid %s --help)\n", sub, what, value ? value : "",
          sub);
  return 2;
}

/* ---- synthesis options shared by volume, cut, surface and chain ----------------------------- */

typedef struct synth_opts {
  const char *cands, *seed, *passes, *levels, *rule, *jitter, *tile, *device;
  const char *start;
  int two_d, no_share, json, profile;
} synth_opts;

#define SYNTH_OPTIONS(o)                                                                           \
  {"cands", "FILE", &(o).cands, NULL, "candidate file from coh solid precompute"},                 \
      {"seed", "S", &(o).seed, NULL, "seed of the infinite volume (default 1)"},                   \
      {"passes", "P", &(o).passes, NULL, "correction passes per level, 0-4 (default 2)"},          \
      {"levels", "L", &(o).levels, NULL, "corrected levels (default: all in the file)"},           \
      {"rule", "R", &(o).rule, NULL, "jacobi (default) or subpasses: what a pass reads"},          \
      {"jitter", "A", &(o).jitter, NULL, "jitter amplitude scale, 0-8 (default 1)"},               \
      {"2d", NULL, NULL, &(o).two_d, "2D k-coherent candidates only (no 3D triples)"},             \
      {"tile", "T", &(o).tile, NULL, "finest-level tile edge of large requests (default 64)"},     \
      {"no-share", NULL, NULL, &(o).no_share,                                                      \
       "tiles compute their own coarse levels (same result, slower; for comparisons)"},            \
      {"start", "S", &(o).start, NULL,                                                             \
       "start tiling: slab (the thesis'; default), slab-layers or planes"},                        \
      {"device", "D", &(o).device, NULL, "cl:N, cl:TEXT or cpu-ref (default: $COH_DEVICE...)"},    \
      {"json", NULL, NULL, &(o).json, "print a JSON report (voxel counts, chain, seconds)"}, {     \
    "profile", NULL, NULL, &(o).profile, "print a per-op timing table at the end"                  \
  }

static int synth_params(const char *sub, const synth_opts *o, coh_solid_params *p) {
  coh_solid_params_defaults(p);
  long v;
  if (o->seed) {
    if (!cli_integer(o->seed, 0, 4294967295L, &v)) return usage(sub, "bad --seed", o->seed);
    p->seed = (uint32_t)v;
  }
  if (o->passes) {
    if (!cli_integer(o->passes, 0, COH_SOLID_MAX_PASSES, &v))
      return usage(sub, "bad --passes (0 to 4)", o->passes);
    p->passes = (int)v;
  }
  if (o->levels) {
    if (!cli_integer(o->levels, 1, COH_SOLID_MAX_LEVELS, &v))
      return usage(sub, "bad --levels", o->levels);
    p->levels = (int)v;
  }
  if (o->rule) {
    if (!strcmp(o->rule, "jacobi"))
      p->rule = COH_SOLID_JACOBI;
    else if (!strcmp(o->rule, "subpasses"))
      p->rule = COH_SOLID_SUBPASSES;
    else
      return usage(sub, "bad --rule (jacobi or subpasses)", o->rule);
  }
  if (o->jitter) {
    double a;
    if (!cli_numbers(o->jitter, ',', &a, 1, 0) || a < 0 || a > 8)
      return usage(sub, "bad --jitter (0 to 8)", o->jitter);
    p->jitter = (float)a;
  }
  if (o->tile) {
    if (!cli_integer(o->tile, 8, 1024, &v)) return usage(sub, "bad --tile (8 to 1024)", o->tile);
    p->tile = (int)v;
  }
  if (o->two_d) p->use_3d = 0;
  if (o->no_share) p->share_coarse = 0;
  if (o->start) {
    if (!strcmp(o->start, "slab"))
      p->start = COH_SOLID_START_SLAB;
    else if (!strcmp(o->start, "slab-layers"))
      p->start = COH_SOLID_START_SLAB_LAYERS;
    else if (!strcmp(o->start, "planes"))
      p->start = COH_SOLID_START_PLANES;
    else
      return usage(sub, "bad --start (slab, slab-layers or planes)", o->start);
  }
  return 0;
}

/* Empty statistics of a request; phase times (which wait for the device after every phase) only
 * for the JSON report. */
static coh_solid_stats request_stats(int json) {
  coh_solid_stats s;
  memset(&s, 0, sizeof s);
  s.time_phases = json;
  return s;
}

static void json_stats(FILE *out, const coh_solid_stats *s) {
  fprintf(out, "  \"levels\": [");
  for (int l = 0; l < s->levels; l++)
    fprintf(out, "%s{\"level\": %d, \"voxels\": %zu, \"corrections\": %zu, \"seconds\": %.6f}",
            l ? ", " : "", l - s->levels + 1, s->level_voxels[l], s->level_updates[l],
            s->seconds_level[l]);
  fprintf(out, "],\n  \"requested\": %zu,\n  \"chain\": %zu,\n  \"tiles\": %zu,\n", s->requested,
          s->chain, s->tiles);
  fprintf(out, "  \"peak_bytes\": %zu,\n  \"cache_hits\": %zu,\n", s->peak_bytes, s->cache_hits);
  fprintf(out,
          "  \"seconds\": {\"mask\": %.6f, \"init\": %.6f, \"upsample\": %.6f, \"correct\": %.6f, "
          "\"color\": %.6f, \"transfer\": %.6f, \"synthesis\": %.6f",
          s->seconds_mask, s->seconds_init, s->seconds_upsample, s->seconds_correct,
          s->seconds_color, s->seconds_transfer, s->seconds_total);
}

/* Loads the candidates and opens the plan; returns 0 or an exit code. */
static int open_plan(const char *sub, const synth_opts *o, coh_ctx **ctx, coh_solid_cands **c,
                     coh_solid_plan **plan) {
  char what[32];
  snprintf(what, sizeof what, "solid %s", sub);
  if (!o->cands) return usage(sub, "missing --cands", "");
  coh_solid_params p;
  int rc = synth_params(sub, o, &p);
  if (rc) return rc;
  int st = coh_solid_cands_load(o->cands, c);
  if (st != COH_SUCCESS) return cli_report(what, st);
  if ((rc = cli_open_context(what, o->device, o->profile, ctx))) return rc;
  st = coh_solid_plan_create(*ctx, *c, &p, plan);
  if (st != COH_SUCCESS) return cli_report(what, st);
  return 0;
}

static void close_plan(coh_ctx **ctx, coh_solid_cands **c, coh_solid_plan **plan) {
  coh_solid_plan_destroy(plan);
  coh_solid_cands_destroy(c);
  coh_ctx_destroy(ctx);
}

/* ---- precompute -------------------------------------------------------------------------- */

/* One line per step on a terminal (a pre-computation of a 256^2 exemplar takes tens of seconds). */
static void on_progress(void *user, const coh_solid_precompute_progress *p) {
  (void)user;
  fprintf(stderr, "\rsolid precompute: %-10s level %d  %2d/%d  %6.1f s%s", p->stage, p->level,
          p->done, p->total, p->seconds, p->done == p->total ? "\n" : "");
  fflush(stderr);
}

static int sub_precompute(int argc, char **argv) {
  const char *ex = NULL, *ey = NULL, *ez = NULL, *out = NULL, *levels = NULL, *dims = NULL,
             *dims_coarse = NULL, *beta = NULL, *probe = NULL;
  int feature = 0, json = 0, stack = 0;
  const cli_option options[] = {
      {"exemplar", "IMG", &ex, NULL, "exemplar E_x (also E_y and E_z unless given)"},
      {"ey", "IMG", &ey, NULL, "exemplar E_y (planes y = const)"},
      {"ez", "IMG", &ez, NULL, "exemplar E_z (planes z = const)"},
      {"feature", NULL, NULL, &feature, "add a feature-distance channel"},
      {"levels", "N", &levels, NULL, "exemplar levels, 1-6 (default 4)"},
      {"pca-dims", "D", &dims, NULL,
       "PCA dimensions per exemplar neighbourhood at the finest level, 1-12 (default 8)"},
      {"pca-dims-coarse", "D", &dims_coarse, NULL,
       "PCA dimensions at the coarser levels, 1-12 (default 8)"},
      {"reuse-beta", "B", &beta, NULL,
       "reuse penalty 0-8: distances x (1 + B max(0, usage - 1)) (default 1; 0: none)"},
      {"probe-size", "N", &probe, NULL, "side of the probe volume counting usage (default 32)"},
      {"stack", NULL, NULL, &stack, "Gaussian stack even where a pyramid is possible"},
      {"out", "CANDS", &out, NULL, "candidate file to write"},
      {"json", NULL, NULL, &json, "print a JSON report"},
      {0}};
  const cli_command cmd = {
      "solid precompute",
      "--exemplar IMG [--ey IMG --ez IMG] [--feature] --out CANDS [--json]",
      "Pre-compute the 3D candidates of one to three exemplars (once per exemplar set).",
      "Axis mapping (cyclic): E_x lies in x = const with its columns along +y and rows along +z,\n"
      "E_y in y = const (columns +z, rows +x), E_z in z = const (columns +x, rows +y); one\n"
      "image used thrice then needs one candidate set. Images of any size from 32x32 up;\n"
      "sizes divisible by 2^(levels-1) get a pyramid, others a Gaussian stack.",
      options,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  if (!ex) return usage("precompute", "missing --exemplar", "");
  if (!out) return usage("precompute", "missing --out", "");
  coh_solid_precompute_params pp;
  coh_solid_precompute_defaults(&pp);
  long v;
  if (levels) {
    if (!cli_integer(levels, 1, COH_SOLID_MAX_LEVELS, &v))
      return usage("precompute", "bad --levels", levels);
    pp.levels = (int)v;
  }
  if (dims) {
    if (!cli_integer(dims, 1, 12, &v)) return usage("precompute", "bad --pca-dims (1 to 12)", dims);
    pp.pca_dims = (int)v;
  }
  if (dims_coarse) {
    if (!cli_integer(dims_coarse, 1, 12, &v))
      return usage("precompute", "bad --pca-dims-coarse (1 to 12)", dims_coarse);
    pp.pca_dims_coarse = (int)v;
  }
  if (beta) {
    double b;
    if (!cli_numbers(beta, ',', &b, 1, 0) || !(b >= 0 && b <= 8))
      return usage("precompute", "bad --reuse-beta (0 to 8)", beta);
    pp.reuse_beta = (float)b;
  }
  if (probe) {
    if (!cli_integer(probe, 16, 128, &v))
      return usage("precompute", "bad --probe-size (16 to 128)", probe);
    pp.probe_size = (int)v;
  }
  pp.force_stack = stack;
  if (isatty(fileno(stderr)) && !json) pp.progress = on_progress;
  coh_image images[3];
  coh_solid_exemplars exs;
  coh_solid_cands *c = NULL;
  double t0 = seconds_now();
  int st = coh_solid_exemplars_read(ex, ey, ez, feature, images, &exs);
  if (st != COH_SUCCESS) return cli_report("solid precompute", st);
  st = coh_solid_precompute(&exs, &pp, &c);
  for (int e = 0; e < 3; e++)
    coh_image_free(&images[e]);
  if (st == COH_SUCCESS) st = coh_solid_cands_save(c, out);
  double t1 = seconds_now();
  if (st == COH_SUCCESS) {
    coh_solid_cands_info info;
    coh_solid_cands_describe(c, &info);
    if (json) {
      printf("{\n  \"command\": \"solid precompute\",\n  \"out\": ");
      cli_json_string(stdout, out);
      printf(",\n  \"shared\": %d,\n  \"stack\": %d,\n  \"levels\": %d,\n  \"channels\": %d,\n",
             info.shared, info.stack, info.levels, info.channels);
      printf("  \"file_bytes\": %zu,\n  \"mean_kept\": [", info.file_bytes);
      for (int d = 0; d < info.levels; d++)
        printf("%s%.3f", d ? ", " : "", info.mean_kept[d]);
      printf("],\n  \"filter_iterations\": [");
      for (int d = 0; d < info.levels; d++)
        printf("%s%d", d ? ", " : "", info.filter_iterations[d]);
      printf("],\n  \"fallback_fraction\": [");
      for (int d = 0; d < info.levels; d++)
        printf("%s%.4f", d ? ", " : "", info.fallback_fraction[d]);
      printf("],\n  \"pca_dims\": [%d, %d],\n  \"reuse_beta\": %.3f,\n  \"probe_size\": %d,\n"
             "  \"max_reuse_weight\": [",
             info.pca_dims, info.pca_dims_coarse, (double)info.reuse_beta, info.probe_size);
      for (int d = 0; d < info.levels; d++)
        printf("%s%.3f", d ? ", " : "", info.max_reuse_weight[d]);
      printf("],\n  \"seconds\": {\"levels\": %.4f, \"ann\": %.4f, \"crossbar_filter\": %.4f, "
             "\"cands2d\": %.4f, \"pca\": %.4f, \"probe\": %.4f, \"total\": %.4f}\n}\n",
             info.seconds[0], info.seconds[1], info.seconds[2], info.seconds[3], info.seconds[4],
             info.seconds[5], t1 - t0);
    } else {
      printf("%s: %d levels (%s), %s, %zu bytes, %.2f s\n", out, info.levels,
             info.stack ? "Gaussian stack" : "pyramid",
             info.shared ? "one candidate set for the three directions" : "three candidate sets",
             info.file_bytes, t1 - t0);
    }
  }
  coh_solid_cands_destroy(&c);
  return st == COH_SUCCESS ? 0 : cli_report("solid precompute", st);
}

/* ---- volume ------------------------------------------------------------------------------ */

/* Slice k of `axis` in its exemplar's orientation: x (cols y, rows z), y (cols z, rows x),
 * z (cols x, rows y). */
static int write_slice(const char *dir, char axis, int k, const uint8_t *v, const int32_t n[3],
                       int cc) {
  const int a = axis == 'x' ? 0 : axis == 'y' ? 1 : 2;
  const int cu = (a + 1) % 3, cv = (a + 2) % 3;
  coh_image img;
  int st = coh_image_alloc(&img, n[cu], n[cv], cc);
  if (st != COH_SUCCESS) return st;
  for (int r = 0; r < n[cv]; r++)
    for (int c = 0; c < n[cu]; c++) {
      int p[3];
      p[a] = k;
      p[cu] = c;
      p[cv] = r;
      size_t i = (size_t)p[0] + (size_t)n[0] * ((size_t)p[1] + (size_t)n[1] * (size_t)p[2]);
      for (int ch = 0; ch < cc; ch++)
        img.pixels[((size_t)r * (size_t)n[cu] + (size_t)c) * (size_t)cc + (size_t)ch] =
            v[i * (size_t)cc + (size_t)ch] / 255.0f;
    }
  char path[4096];
  snprintf(path, sizeof path, "%s/%c%04d.png", dir, axis, k);
  st = coh_image_write(path, &img, COH_IMAGE_KEEP_ENCODING);
  coh_image_free(&img);
  return st;
}

static int sub_volume(int argc, char **argv) {
  synth_opts o = {0};
  const char *size = NULL, *origin = NULL, *out = NULL, *slices = NULL;
  int as_float = 0;
  const cli_option options[] = {
      SYNTH_OPTIONS(o),
      {"size", "N[,NY,NZ]", &size, NULL, "voxels along x, y, z"},
      {"origin", "X,Y,Z", &origin, NULL, "absolute voxel of the first corner (default 0,0,0)"},
      {"out", "V.npy", &out, NULL, "volume (nz, ny, nx[, 3]) uint8, or float32 with --float"},
      {"float", NULL, NULL, &as_float, "write float32 values in [0,1]"},
      {"slices", "DIR", &slices, NULL, "also write z slices and the middle x and y slices (PNG)"},
      {0}};
  const cli_command cmd = {"solid volume",
                           "--cands CANDS --size N[,NY,NZ] [--origin X,Y,Z] --seed S --out V.npy "
                           "[--slices DIR]",
                           "Synthesise a box of the infinite solid texture.",
                           "Slices are written in each exemplar's orientation (x: columns y, rows "
                           "z; y: columns z,\nrows x; z: columns x, rows y).",
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  double sz[3], org[3] = {0, 0, 0};
  if (!size || !cli_numbers(size, ',', sz, 3, 1))
    return usage("volume", "bad or missing --size", size);
  if (origin && !cli_numbers(origin, ',', org, 3, 0))
    return usage("volume", "bad --origin", origin);
  if (!out) return usage("volume", "missing --out", "");
  int32_t n[3], o3[3];
  for (int a = 0; a < 3; a++) {
    if (sz[a] < 1 || sz[a] > 4096 || sz[a] != floor(sz[a]))
      return usage("volume", "--size must be whole numbers 1 to 4096", size);
    if (fabs(org[a]) >= COH_SOLID_COORD_LIMIT || org[a] != floor(org[a]))
      return usage("volume", "--origin must be whole numbers with |x| < 2^26", origin);
    n[a] = (int32_t)sz[a];
    o3[a] = (int32_t)org[a];
  }
  coh_ctx *ctx = NULL;
  coh_solid_cands *c = NULL;
  coh_solid_plan *plan = NULL;
  if ((rc = open_plan("volume", &o, &ctx, &c, &plan))) {
    close_plan(&ctx, &c, &plan);
    return rc;
  }
  const int cc = coh_solid_plan_channels(plan);
  const size_t count = (size_t)n[0] * (size_t)n[1] * (size_t)n[2];
  coh_array arr = {0};
  size_t shape[4] = {(size_t)n[2], (size_t)n[1], (size_t)n[0], 3};
  uint8_t *v8 = malloc(count * (size_t)cc);
  int st =
      v8 ? coh_array_alloc(&arr, as_float ? COH_DTYPE_F32 : COH_DTYPE_U8, cc == 3 ? 4 : 3, shape)
         : coh_fail(COH_ERROR_OUT_OF_MEMORY, "a %zu-voxel volume", count);
  coh_solid_stats stats = request_stats(o.json);
  if (st == COH_SUCCESS)
    st = coh_solid_synthesize_box(plan, o3, n, v8, as_float ? arr.data : NULL, &stats);
  if (st == COH_SUCCESS && !as_float) memcpy(arr.data, v8, count * (size_t)cc);
  /* The volume and all its slices, or nothing: the slices go into a staging folder, moved into
   * place after the volume is written. */
  coh_output_dir *staged = NULL;
  if (st == COH_SUCCESS && slices) {
    st = coh_output_dir_open(slices, &staged);
    const char *into = coh_output_dir_path(staged);
    for (int k = 0; k < n[2] && st == COH_SUCCESS; k++)
      st = write_slice(into, 'z', k, v8, n, cc);
    if (st == COH_SUCCESS) st = write_slice(into, 'x', n[0] / 2, v8, n, cc);
    if (st == COH_SUCCESS) st = write_slice(into, 'y', n[1] / 2, v8, n, cc);
  }
  if (st == COH_SUCCESS) st = coh_npy_write(out, &arr);
  int volume_written = st == COH_SUCCESS;
  st = coh_output_dir_finish(&staged, st);
  if (volume_written && st != COH_SUCCESS) (void)remove(out);
  if (st == COH_SUCCESS && o.json) {
    printf("{\n  \"command\": \"solid volume\",\n  \"size\": [%d, %d, %d],\n  \"device\": ", n[0],
           n[1], n[2]);
    cli_json_string(stdout, coh_ctx_device(ctx)->id);
    printf(",\n");
    json_stats(stdout, &stats);
    printf(", \"voxels_per_second\": %.1f}\n}\n",
           stats.seconds_total > 0 ? (double)count / stats.seconds_total : 0.0);
  } else if (st == COH_SUCCESS) {
    printf("%s: %dx%dx%d voxels in %.3f s (chain %zu voxel-passes, %zu tiles)\n", out, n[0], n[1],
           n[2], stats.seconds_total, stats.chain, stats.tiles);
  }
  free(v8);
  coh_array_free(&arr);
  close_plan(&ctx, &c, &plan);
  return st == COH_SUCCESS ? 0 : cli_report("solid volume", st);
}

/* ---- cut --------------------------------------------------------------------------------- */

static int sub_cut(int argc, char **argv) {
  synth_opts o = {0};
  const char *plane = NULL, *res = NULL, *out = NULL;
  const cli_option options[] = {
      SYNTH_OPTIONS(o),
      {"plane", "PX,PY,PZ,NX,NY,NZ", &plane, NULL, "a point of the plane and its normal (voxels)"},
      {"res", "R", &res, NULL, "pixels per side, one voxel each (default 256)"},
      {"out", "CUT.png", &out, NULL, "the cut as an image"},
      {0}};
  const cli_command cmd = {
      "solid cut",
      "--cands CANDS --seed S --plane PX,PY,PZ,NX,NY,NZ --res R --out CUT.png",
      "Synthesise a planar cut through the infinite solid texture (only the voxels it touches).",
      "The image is centred on the point; its columns run along u (the axis after the normal's\n"
      "dominant one, made orthogonal to it), its rows along normal x u. A cut normal to z\n"
      "through z = k + 0.5 equals slice k of a volume.",
      options,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  double pl[6];
  long r = 256;
  if (!plane || !cli_numbers(plane, ',', pl, 6, 0))
    return usage("cut", "bad or missing --plane", plane);
  if (res && !cli_integer(res, 1, 8192, &r)) return usage("cut", "bad --res (1 to 8192)", res);
  if (!out) return usage("cut", "missing --out", "");
  coh_ctx *ctx = NULL;
  coh_solid_cands *c = NULL;
  coh_solid_plan *plan = NULL;
  if ((rc = open_plan("cut", &o, &ctx, &c, &plan))) {
    close_plan(&ctx, &c, &plan);
    return rc;
  }
  coh_image img = {0};
  coh_solid_stats stats = request_stats(o.json);
  double t0 = seconds_now();
  int st = coh_solid_cut(plan, pl, pl + 3, (int)r, &img, &stats);
  double t1 = seconds_now();
  if (st == COH_SUCCESS) st = coh_image_write(out, &img, COH_IMAGE_KEEP_ENCODING);
  if (st == COH_SUCCESS && o.json) {
    printf("{\n  \"command\": \"solid cut\",\n  \"res\": %ld,\n  \"device\": ", r);
    cli_json_string(stdout, coh_ctx_device(ctx)->id);
    printf(",\n");
    json_stats(stdout, &stats);
    printf(", \"cut\": %.6f}\n}\n", t1 - t0);
  } else if (st == COH_SUCCESS) {
    printf("%s: %ldx%ld cut in %.3f s (chain %zu voxel-passes, %zu tiles)\n", out, r, r, t1 - t0,
           stats.chain, stats.tiles);
  }
  coh_image_free(&img);
  close_plan(&ctx, &c, &plan);
  return st == COH_SUCCESS ? 0 : cli_report("solid cut", st);
}

/* ---- surface ----------------------------------------------------------------------------- */

static int sub_surface(int argc, char **argv) {
  synth_opts o = {0};
  const char *mesh_path = NULL, *scale = NULL, *max_edge = NULL, *out = NULL;
  const cli_option options[] = {
      SYNTH_OPTIONS(o),
      {"mesh", "M", &mesh_path, NULL, "triangle mesh (OBJ, OFF, PLY, STL, glTF, ...)"},
      {"scale", "K", &scale, NULL, "voxels per mesh unit (default 1)"},
      {"max-edge", "E", &max_edge, NULL,
       "subdivide until edges are <= E voxels (default 1; 0: no)"},
      {"out", "OUT.ply", &out, NULL, "the mesh with per-vertex colours (PLY)"},
      {0}};
  const cli_command cmd = {"solid surface",
                           "--cands CANDS --seed S --mesh M --scale K --out OUT.ply",
                           "Colour a mesh surface from the infinite solid texture: the voxels "
                           "intersecting its triangles are synthesised, each vertex gets its "
                           "voxel's colour.",
                           NULL,
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  double k = 1.0, e = 1.0;
  if (!mesh_path) return usage("surface", "missing --mesh", "");
  if (scale && (!cli_numbers(scale, ',', &k, 1, 0) || !(k > 0)))
    return usage("surface", "bad --scale (> 0)", scale);
  if (max_edge && (!cli_numbers(max_edge, ',', &e, 1, 0) || e < 0))
    return usage("surface", "bad --max-edge (>= 0)", max_edge);
  if (!out) return usage("surface", "missing --out", "");
  coh_mesh mesh = {0}, colored = {0};
  int st = coh_mesh_read(mesh_path, 1.0, &mesh);
  if (st != COH_SUCCESS) return cli_report("solid surface", st);
  coh_ctx *ctx = NULL;
  coh_solid_cands *c = NULL;
  coh_solid_plan *plan = NULL;
  if ((rc = open_plan("surface", &o, &ctx, &c, &plan))) {
    coh_mesh_free(&mesh);
    close_plan(&ctx, &c, &plan);
    return rc;
  }
  coh_solid_stats stats = request_stats(o.json);
  double t0 = seconds_now();
  st = coh_solid_color_mesh(plan, &mesh, k, e, &colored, &stats);
  double t1 = seconds_now();
  if (st == COH_SUCCESS) st = coh_mesh_write_ply(out, &colored);
  if (st == COH_SUCCESS && o.json) {
    printf("{\n  \"command\": \"solid surface\",\n  \"vertices\": %zu,\n  \"triangles\": %zu,\n"
           "  \"device\": ",
           colored.vertex_count, colored.triangle_count);
    cli_json_string(stdout, coh_ctx_device(ctx)->id);
    printf(",\n");
    json_stats(stdout, &stats);
    printf(", \"surface\": %.6f}\n}\n", t1 - t0);
  } else if (st == COH_SUCCESS) {
    printf("%s: %zu vertices, %zu surface voxels in %.3f s (chain %zu voxel-passes)\n", out,
           colored.vertex_count, stats.requested, t1 - t0, stats.chain);
  }
  coh_mesh_free(&mesh);
  coh_mesh_free(&colored);
  close_plan(&ctx, &c, &plan);
  return st == COH_SUCCESS ? 0 : cli_report("solid surface", st);
}

/* ---- chain ------------------------------------------------------------------------------- */

static int sub_chain(int argc, char **argv) {
  synth_opts o = {0};
  const char *voxel = NULL, *file_levels = NULL;
  const cli_option options[] = {
      SYNTH_OPTIONS(o),
      {"voxel", "X,Y,Z", &voxel, NULL, "the requested voxel (default 0,0,0)"},
      {"file-levels", "N", &file_levels, NULL, "levels of the candidate file (default 4)"},
      {0}};
  const cli_command cmd = {"solid chain",
                           "[--voxel X,Y,Z] [--levels L] [--passes P] [--rule R]",
                           "The dependency chain of one voxel: |Mask| summed over the passes' "
                           "input masks (no synthesis, no candidate file needed).",
                           NULL,
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  double v[3] = {0, 0, 0};
  long fl = 4;
  if (voxel && !cli_numbers(voxel, ',', v, 3, 0)) return usage("chain", "bad --voxel", voxel);
  for (int a = 0; a < 3; a++) /* checked before the cast: 1e30 to int32 is undefined */
    if (fabs(v[a]) >= COH_SOLID_COORD_LIMIT || v[a] != floor(v[a]))
      return usage("chain", "--voxel must be whole numbers of magnitude below 2^26", voxel);
  if (file_levels && !cli_integer(file_levels, 1, COH_SOLID_MAX_LEVELS, &fl))
    return usage("chain", "bad --file-levels", file_levels);
  coh_solid_params p;
  if ((rc = synth_params("chain", &o, &p))) return rc;
  const int32_t xyz[3] = {(int32_t)v[0], (int32_t)v[1], (int32_t)v[2]};
  coh_solid_stats s;
  memset(&s, 0, sizeof s);
  int st = coh_solid_chain(&p, (int)fl, xyz, 1, &s);
  if (st != COH_SUCCESS) return cli_report("solid chain", st);
  if (o.json) {
    printf("{\n  \"command\": \"solid chain\",\n");
    json_stats(stdout, &s);
    printf("}\n}\n");
  } else {
    printf("chain of one voxel: %zu (levels %d, passes %d, rule %s)\n", s.chain, s.levels, p.passes,
           p.rule == COH_SOLID_SUBPASSES ? "subpasses" : "jacobi");
  }
  return 0;
}

int cmd_solid(int argc, char **argv) {
  static const struct {
    const char *name;
    int (*run)(int, char **);
    const char *summary;
  } subs[] = {
      {"precompute", sub_precompute, "pre-compute the 3D candidates of exemplars"},
      {"volume", sub_volume, "synthesise a box (npy volume, PNG slices)"},
      {"cut", sub_cut, "synthesise a planar cut (PNG)"},
      {"surface", sub_surface, "colour a mesh surface (PLY with vertex colours)"},
      {"chain", sub_chain, "report the dependency chain of one voxel"},
  };
  if (argc < 1 || !strcmp(argv[0], "--help") || !strcmp(argv[0], "-h")) {
    FILE *f = argc < 1 ? stderr : stdout;
    fprintf(f, "usage: coh solid COMMAND [options]\n\nLazy solid texture synthesis (thesis ch.7): "
               "one seed-defined infinite volume,\ncomputed only where asked and identical "
               "wherever computed.\n\ncommands:\n");
    for (size_t i = 0; i < sizeof subs / sizeof subs[0]; i++)
      fprintf(f, "  %-11s %s\n", subs[i].name, subs[i].summary);
    fprintf(f, "\n'coh solid COMMAND --help' describes a command's options (--help).\n");
    return argc < 1 ? 2 : 0;
  }
  for (size_t i = 0; i < sizeof subs / sizeof subs[0]; i++)
    if (!strcmp(argv[0], subs[i].name)) return subs[i].run(argc - 1, argv + 1);
  fprintf(stderr, "coh solid: unknown command '%s' (coh solid --help lists them)\n", argv[0]);
  return 2;
}

/* ---- the demo's part --------------------------------------------------------------------- */

/* An octahedron subdivided `levels` times and pushed onto the sphere of radius r around c. */
static int make_sphere(double r, const double c[3], int levels, coh_mesh *m) {
  static const float v0[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                 {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  static const unsigned t0[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                    {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  size_t nt = 8, nv = 6;
  for (int l = 0; l < levels; l++)
    nt *= 4;
  float *pos = malloc(nt * 3 * 3 * sizeof(float));
  unsigned *tri = malloc(nt * 3 * sizeof(unsigned));
  if (!pos || !tri) {
    free(pos);
    free(tri);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo sphere");
  }
  /* unshared vertices: simple, and coh_mesh_write_ply does not mind */
  size_t t = 0;
  for (int f = 0; f < 8; f++) {
    const int n = 1 << levels;
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n - i; j++)
        for (int up = 0; up < 2; up++) {
          if (up && j == n - i - 1) continue;
          double b[3][2] = {{i, j}, {i + 1, j}, {i, j + 1}};
          if (up) {
            b[0][0] = i + 1;
            b[0][1] = j;
            b[1][0] = i + 1;
            b[1][1] = j + 1;
            b[2][0] = i;
            b[2][1] = j + 1;
          }
          for (int k = 0; k < 3; k++) {
            double a = b[k][0] / n, bb = b[k][1] / n, g = 1 - a - bb, p[3], len = 0;
            for (int q = 0; q < 3; q++) {
              p[q] = g * v0[t0[f][0]][q] + a * v0[t0[f][1]][q] + bb * v0[t0[f][2]][q];
              len += p[q] * p[q];
            }
            len = sqrt(len);
            for (int q = 0; q < 3; q++)
              pos[(t * 3 + (size_t)k) * 3 + (size_t)q] = (float)(c[q] + r * p[q] / len);
            tri[t * 3 + (size_t)k] = (unsigned)(t * 3 + (size_t)k);
          }
          t++;
        }
  }
  (void)nv;
  m->positions = pos;
  m->triangles = tri;
  m->colors = NULL;
  m->vertex_count = t * 3;
  m->triangle_count = t;
  return COH_SUCCESS;
}

int cli_solid_demo(coh_ctx *ctx, const char *out_dir) {
  int st;
  coh_image ex = {0}, view = {0}, cut = {0};
  coh_solid_cands *c = NULL;
  coh_solid_plan *plan = NULL;
  coh_mesh sphere = {0}, colored = {0};
  int32_t *xyz = NULL;
  float *rgb = NULL;
  char path[4096];
  printf("\n== lazy solid synthesis: a generated 64x64 RGB exemplar, a solid-textured sphere and a "
         "cut through it\n");
  double t0 = seconds_now();
  st = coh_solid_example_exemplar(64, 64, 3, 3, &ex);
  coh_solid_exemplars exs = {{&ex, NULL, NULL}, 0};
  if (st == COH_SUCCESS) st = coh_solid_precompute(&exs, NULL, &c);
  double t1 = seconds_now();
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  p.seed = 7;
  if (st == COH_SUCCESS) st = coh_solid_plan_create(ctx, c, &p, &plan);
  /* The sphere seen along -z: per pixel the first voxel inside it, Lambert-shaded. */
  const int R = 48, W = 2 * R + 8;
  const double cen[3] = {500.0, 300.0, 200.0};
  size_t n = 0;
  if (st == COH_SUCCESS) {
    xyz = malloc((size_t)W * W * 3 * sizeof(int32_t));
    rgb = malloc((size_t)W * W * 3 * sizeof(float));
    st = xyz && rgb ? coh_image_alloc(&view, W, W, 3) : coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo");
  }
  for (int j = 0; j < W && st == COH_SUCCESS; j++)
    for (int i = 0; i < W; i++) {
      double dx = i + 0.5 - W / 2.0, dy = j + 0.5 - W / 2.0, d2 = R * (double)R - dx * dx - dy * dy;
      if (d2 <= 0) continue;
      xyz[3 * n] = (int32_t)floor(cen[0] + dx);
      xyz[3 * n + 1] = (int32_t)floor(cen[1] + dy);
      xyz[3 * n + 2] = (int32_t)floor(cen[2] + sqrt(d2));
      n++;
    }
  if (st == COH_SUCCESS) st = coh_solid_synthesize_voxels(plan, xyz, n, NULL, rgb, NULL);
  if (st == COH_SUCCESS) {
    const int cc = coh_solid_plan_channels(plan);
    size_t k = 0;
    for (int j = 0; j < W; j++)
      for (int i = 0; i < W; i++) {
        double dx = i + 0.5 - W / 2.0, dy = j + 0.5 - W / 2.0,
               d2 = R * (double)R - dx * dx - dy * dy;
        if (d2 <= 0) continue;
        double shade = 0.25 + 0.75 * fmax(0.0, (-0.4 * dx - 0.5 * dy + 0.77 * sqrt(d2)) / R);
        for (int q = 0; q < 3; q++)
          view.pixels[((size_t)j * W + (size_t)i) * 3 + (size_t)q] =
              (float)(shade * rgb[k * (size_t)cc + (size_t)(cc == 3 ? q : 0)]);
        k++;
      }
    snprintf(path, sizeof path, "%s/solid_sphere.png", out_dir);
    st = coh_image_write(path, &view, COH_IMAGE_KEEP_ENCODING);
  }
  /* A cut through the centre at an angle: the same volume, masked to the disc inside. */
  if (st == COH_SUCCESS) {
    const double nrm[3] = {0.5, -0.3, 0.81};
    st = coh_solid_cut(plan, cen, nrm, W, &cut, NULL);
  }
  if (st == COH_SUCCESS) {
    for (int j = 0; j < W; j++)
      for (int i = 0; i < W; i++) {
        double dx = i + 0.5 - W / 2.0, dy = j + 0.5 - W / 2.0;
        if (dx * dx + dy * dy > (double)R * R)
          for (int q = 0; q < cut.channels; q++)
            cut.pixels[((size_t)j * W + (size_t)i) * (size_t)cut.channels + (size_t)q] = 0.0f;
      }
    snprintf(path, sizeof path, "%s/solid_cut.png", out_dir);
    st = coh_image_write(path, &cut, COH_IMAGE_KEEP_ENCODING);
  }
  if (st == COH_SUCCESS) st = make_sphere(R, cen, 5, &sphere);
  if (st == COH_SUCCESS) st = coh_solid_color_mesh(plan, &sphere, 1.0, 0.0, &colored, NULL);
  if (st == COH_SUCCESS) {
    snprintf(path, sizeof path, "%s/solid_sphere.ply", out_dir);
    st = coh_mesh_write_ply(path, &colored);
  }
  double t2 = seconds_now();
  if (st == COH_SUCCESS)
    printf("  pre-computation %.2f s, sphere view + cut + %zu-vertex PLY %.2f s on %s\n"
           "  %s/solid_sphere.png, %s/solid_cut.png, %s/solid_sphere.ply\n",
           t1 - t0, colored.vertex_count, t2 - t1, coh_ctx_device(ctx)->id, out_dir, out_dir,
           out_dir);
  free(xyz);
  free(rgb);
  coh_image_free(&ex);
  coh_image_free(&view);
  coh_image_free(&cut);
  coh_mesh_free(&sphere);
  coh_mesh_free(&colored);
  coh_solid_plan_destroy(&plan);
  coh_solid_cands_destroy(&c);
  return st;
}
