/* Synthesis on the back end named by $COH_DEVICE: bit-identical to cpu-ref (on OpenCL), spatial
 * determinism (a voxel alone, in a full volume, in another subset, in any order or tiling, in a
 * cut or on a mesh, is the same), quality against a random-coordinate baseline, the jitter's
 * properties, and bad arguments. Every cpu-ref run also checks the dependency masks (a stage
 * that reads outside its input mask fails). usage: test_solid_synth DATA_DIR */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/image.h"
#include "coh/mesh.h"
#include "coh/solid.h"
#include "solid/synth.h"
#include "solid_measure.h"

static coh_solid_plan *make_plan(coh_ctx *ctx, const coh_solid_cands *c, uint32_t seed,
                                 coh_solid_read_rule rule, int use_3d, int tile) {
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  p.seed = seed;
  p.rule = rule;
  p.use_3d = use_3d;
  p.tile = tile;
  coh_solid_plan *plan = NULL;
  CHECK_OK(coh_solid_plan_create(ctx, c, &p, &plan));
  return plan;
}

static size_t count3(const int32_t n[3]) { return (size_t)n[0] * (size_t)n[1] * (size_t)n[2]; }

static void test_device_vs_ref(coh_ctx *ctx, coh_ctx *ref, const coh_solid_cands *c,
                               const char *what) {
  const solid_box box = {{-9, 4, 30}, {20, 17, 13}};
  const size_t n = count3(box.n);
  for (int mode = 0; mode < 3; mode++) {
    coh_solid_read_rule rule = mode == 1 ? COH_SOLID_SUBPASSES : COH_SOLID_JACOBI;
    int use3d = mode != 2;
    coh_solid_plan *pd = make_plan(ctx, c, 77, rule, use3d, 64);
    coh_solid_plan *pr = make_plan(ref, c, 77, rule, use3d, 64);
    uint32_t *td = calloc(n * 3, 4), *tr = calloc(n * 3, 4);
    uint16_t *sd = calloc(n * 3, 2), *sr = calloc(n * 3, 2);
    if (pd && pr) {
      CHECK_OK(solid_synthesize_tile(pd, &box, NULL, td, sd, NULL));
      CHECK_OK(solid_synthesize_tile(pr, &box, NULL, tr, sr, NULL));
      size_t diff = 0;
      for (size_t i = 0; i < 3 * n; i++)
        diff += td[i] != tr[i];
      CHECK(diff == 0, "%s mode %d: %zu triple entries differ between %s and cpu-ref", what, mode,
            diff, coh_ctx_device(ctx)->id);
      CHECK(memcmp(sd, sr, n * (size_t)c->color_channels * 2) == 0,
            "%s mode %d: colour sums differ", what, mode);
    }
    /* Thin sets: cuts whose finest-level sets are one voxel thick along x or y, or slanted,
     * run their groups of lanes along y or z (the host picks the axis per stage). */
    const double normals[3][3] = {{1, 0, 0}, {0, 1, 0}, {0.81, -0.5, 0.3}};
    for (int k = 0; pd && pr && k < 3; k++) {
      const double pt[3] = {3.5, -2.5, 40.5};
      coh_image cd = {0}, cr = {0};
      CHECK_OK(coh_solid_cut(pd, pt, normals[k], 24, &cd, NULL));
      CHECK_OK(coh_solid_cut(pr, pt, normals[k], 24, &cr, NULL));
      const size_t values = (size_t)24 * 24 * (size_t)(cd.pixels ? cd.channels : 0);
      CHECK(cd.pixels && cr.pixels && memcmp(cd.pixels, cr.pixels, values * sizeof *cd.pixels) == 0,
            "%s mode %d: cut %d differs between %s and cpu-ref", what, mode, k,
            coh_ctx_device(ctx)->id);
      coh_image_free(&cd);
      coh_image_free(&cr);
    }
    free(td);
    free(tr);
    free(sd);
    free(sr);
    coh_solid_plan_destroy(&pd);
    coh_solid_plan_destroy(&pr);
  }
}

static void test_determinism(coh_ctx *ctx, const coh_solid_cands *c) {
  const int cc = c->color_channels;
  coh_solid_plan *plan = make_plan(ctx, c, 5, COH_SOLID_JACOBI, 1, 64);
  coh_solid_plan *tiny = make_plan(ctx, c, 5, COH_SOLID_JACOBI, 1, 8);
  coh_solid_plan *other = make_plan(ctx, c, 6, COH_SOLID_JACOBI, 1, 64);
  if (!plan || !tiny || !other) goto done;
  const int32_t o[3] = {-11, -3, 2}, n[3] = {22, 19, 17};
  const size_t nv = count3(n);
  uint8_t *full = malloc(nv * (size_t)cc), *tiled = malloc(nv * (size_t)cc),
          *seed2 = malloc(nv * (size_t)cc);
  float *fullf = malloc(nv * (size_t)cc * sizeof(float));
  coh_solid_stats st;
  memset(&st, 0, sizeof st);
  CHECK_OK(coh_solid_synthesize_box(plan, o, n, full, fullf, &st));
  CHECK(st.tiles == 1 && st.requested == nv && st.chain > nv, "stats: %zu tiles, chain %zu",
        st.tiles, st.chain);
  CHECK(st.seconds_total > 0 && st.seconds_init == 0 && st.seconds_correct == 0 && st.levels > 0 &&
            st.seconds_level[st.levels - 1] == 0,
        "without time_phases: total %g s, no phase times (init %g, correct %g)", st.seconds_total,
        st.seconds_init, st.seconds_correct);
  memset(&st, 0, sizeof st);
  st.time_phases = 1; /* 27 tiles sharing their coarse levels: phases of the union and tiles */
  CHECK_OK(coh_solid_synthesize_box(tiny, o, n, tiled, NULL, &st));
  CHECK(st.tiles == 27, "tile 8 cuts 22x19x17 into %zu tiles (27 expected)", st.tiles);
  const double phases = st.seconds_init + st.seconds_upsample + st.seconds_correct +
                        st.seconds_color + st.seconds_transfer;
  CHECK(st.seconds_correct > 0 && phases <= st.seconds_total * (1 + 1e-9) + 1e-6,
        "with time_phases: correct %g s, phases %g s within the total %g s", st.seconds_correct,
        phases, st.seconds_total);
  CHECK(memcmp(full, tiled, nv * (size_t)cc) == 0, "a volume does not depend on its tiling");
  size_t bad8 = 0;
  for (size_t i = 0; i < nv * (size_t)cc; i++)
    bad8 += full[i] != (uint8_t)lrintf(fullf[i] * 255.0f);
  CHECK(bad8 == 0, "rgb8 is the rounded rgbf (%zu differ)", bad8);
  CHECK_OK(coh_solid_synthesize_box(other, o, n, seed2, NULL, NULL));
  size_t same = 0;
  for (size_t i = 0; i < nv * (size_t)cc; i++)
    same += full[i] == seed2[i];
  CHECK(same < nv * (size_t)cc * 9 / 10, "seeds 5 and 6 give different volumes (%zu of %zu equal)",
        same, nv * (size_t)cc);

  /* Single voxels alone, a scattered subset, the same subset reversed: all crops of `full`. */
  enum { M = 40 };
  int32_t xyz[3 * M], rev[3 * M];
  for (int i = 0; i < M; i++)
    for (int a = 0; a < 3; a++)
      xyz[3 * i + a] =
          o[a] + (int32_t)(solid_hash32((uint32_t)(3 * i + a) * 2654435761u) % (uint32_t)n[a]);
  for (int i = 0; i < M; i++)
    memcpy(rev + 3 * i, xyz + 3 * (M - 1 - i), 3 * sizeof(int32_t));
  uint8_t sub[M * 3], subr[M * 3], one[3];
  CHECK_OK(coh_solid_synthesize_voxels(plan, xyz, M, sub, NULL, NULL));
  CHECK_OK(coh_solid_synthesize_voxels(tiny, rev, M, subr, NULL, NULL));
  size_t bad = 0, bad_one = 0;
  for (int i = 0; i < M; i++) {
    size_t j = (size_t)(xyz[3 * i] - o[0]) +
               (size_t)n[0] * ((size_t)(xyz[3 * i + 1] - o[1]) +
                               (size_t)n[1] * (size_t)(xyz[3 * i + 2] - o[2]));
    for (int k = 0; k < cc; k++) {
      bad += sub[i * cc + k] != full[j * (size_t)cc + (size_t)k];
      bad += subr[(M - 1 - i) * cc + k] != full[j * (size_t)cc + (size_t)k];
    }
    if (i < 4) {
      CHECK_OK(coh_solid_synthesize_voxels(plan, xyz + 3 * i, 1, one, NULL, NULL));
      for (int k = 0; k < cc; k++)
        bad_one += one[k] != full[j * (size_t)cc + (size_t)k];
    }
  }
  CHECK(bad == 0, "%zu subset values differ from the full volume", bad);
  CHECK(bad_one == 0, "%zu single-voxel values differ from the full volume", bad_one);

  /* The tile-8 groups of the subset share their coarse levels by default; without sharing each
   * group computes its own: the same bits, more coarse voxels. */
  coh_solid_params up;
  coh_solid_params_defaults(&up);
  up.seed = 5;
  up.tile = 8;
  up.share_coarse = 0;
  coh_solid_plan *alone = NULL;
  CHECK_OK(coh_solid_plan_create(ctx, c, &up, &alone));
  if (alone) {
    uint8_t subu[M * 3];
    coh_solid_stats ss, su;
    memset(&ss, 0, sizeof ss);
    memset(&su, 0, sizeof su);
    coh_solid_cache_drop(tiny); /* it holds this set's coarse levels from above */
    CHECK_OK(coh_solid_synthesize_voxels(tiny, rev, M, subr, NULL, &ss));
    CHECK_OK(coh_solid_synthesize_voxels(alone, rev, M, subu, NULL, &su));
    CHECK(memcmp(subr, subu, (size_t)M * (size_t)cc) == 0,
          "shared coarse levels change the voxel values");
    CHECK(ss.tiles == su.tiles && ss.tiles > 1, "%zu / %zu tiles", ss.tiles, su.tiles);
    CHECK(ss.level_voxels[0] < su.level_voxels[0],
          "sharing computes %zu start-level voxels, the tiles alone %zu", ss.level_voxels[0],
          su.level_voxels[0]);
    printf("coarse levels shared by %zu tiles: %zu start-level voxels instead of %zu\n", ss.tiles,
           ss.level_voxels[0], su.level_voxels[0]);
  }
  coh_solid_plan_destroy(&alone);

  /* Axis-aligned cuts equal slices: z through z = k + 0.5 (columns x, rows y), x (columns y,
   * rows z), y (columns z, rows x). */
  const int k = 7, R = 16;
  for (int axis = 0; axis < 3; axis++) {
    double pt[3], nm[3] = {0, 0, 0};
    const int cu = (axis + 1) % 3, cv = (axis + 2) % 3;
    nm[axis] = 1.0;
    pt[axis] = o[axis] + k + 0.5;
    pt[cu] = o[cu] + 0.5 * R;
    pt[cv] = o[cv] + 0.5 * R;
    coh_image cut = {0};
    CHECK_OK(coh_solid_cut(plan, pt, nm, R, &cut, NULL));
    size_t diff = 0;
    for (int r = 0; r < R && cut.pixels; r++)
      for (int col = 0; col < R; col++) {
        int p[3];
        p[axis] = k;
        p[cu] = col;
        p[cv] = r;
        size_t j = (size_t)p[0] + (size_t)n[0] * ((size_t)p[1] + (size_t)n[1] * (size_t)p[2]);
        for (int q = 0; q < cc; q++)
          diff += cut.pixels[((size_t)r * R + (size_t)col) * (size_t)cc + (size_t)q] !=
                  fullf[j * (size_t)cc + (size_t)q];
      }
    CHECK(diff == 0, "cut normal to axis %d differs from the slice in %zu values", axis, diff);
    coh_image_free(&cut);
  }
  free(full);
  free(tiled);
  free(seed2);
  free(fullf);
done:
  coh_solid_plan_destroy(&plan);
  coh_solid_plan_destroy(&tiny);
  coh_solid_plan_destroy(&other);
}

static void test_mesh(coh_ctx *ctx, const coh_solid_cands *c, const char *data) {
  char path[1024];
  snprintf(path, sizeof path, "%s/meshes/cube.obj", data);
  coh_mesh m = {0}, out = {0};
  if (coh_mesh_read(path, 1.0, &m) != COH_SUCCESS) {
    CHECK(0, "reading %s: %s", path, coh_last_error());
    return;
  }
  coh_solid_plan *plan = make_plan(ctx, c, 9, COH_SOLID_JACOBI, 1, 64);
  coh_solid_stats st;
  memset(&st, 0, sizeof st);
  const double scale = 10.3;
  CHECK_OK(coh_solid_color_mesh(plan, &m, scale, 2.0, &out, &st));
  CHECK(out.colors && out.vertex_count > m.vertex_count &&
            out.triangle_count >= 4 * m.triangle_count,
        "subdivided to %zu vertices", out.vertex_count);
  /* The surface voxels of a 10.3 cube: about 6 faces x 10.3^2, well below the 10.3^3 volume. */
  CHECK(st.requested > 500 && st.requested < 1400, "%zu surface voxels", st.requested);
  size_t bad = 0;
  for (size_t v = 0; v < out.vertex_count && out.colors; v += 7) {
    int32_t x[3];
    for (int a = 0; a < 3; a++)
      x[a] = (int32_t)floor((double)out.positions[3 * v + (size_t)a] * scale);
    float rgb[3];
    CHECK_OK(coh_solid_synthesize_voxels(plan, x, 1, NULL, rgb, NULL));
    for (int a = 0; a < 3; a++)
      bad += fabsf(out.colors[3 * v + (size_t)a] - rgb[c->color_channels == 3 ? a : 0]) > 0.0f;
  }
  CHECK(bad == 0, "%zu vertex colours differ from their voxel synthesised alone", bad);
  coh_mesh_free(&out);
  CHECK_FAILS_WITH(coh_solid_color_mesh(plan, &m, -1.0, 1.0, &out, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_mesh empty = {0};
  CHECK_FAILS_WITH(coh_solid_color_mesh(plan, &empty, 1.0, 1.0, &out, NULL), COH_ERROR_BAD_INPUT);
  coh_mesh_free(&m);
  coh_mesh_free(&out);
  coh_solid_plan_destroy(&plan);
}

/* Slice error of a synthesised volume against a volume of random coordinates (each voxel the
 * mean of three random exemplar pixels). */
/* Synthesis against a volume of random exemplar coordinates (each voxel the mean of three random
 * pixels), by the measures a flat or structureless volume cannot win: coverage (exemplar
 * neighbourhoods found in the slices) and the slices' autocovariance (bench/solid_measure.h). */
static void test_quality(coh_ctx *ctx, const coh_solid_cands *c) {
  const int N = 32;
  const int32_t o[3] = {0, 0, 0}, n[3] = {N, N, N};
  const size_t nv = count3(n);
  const int cc = c->color_channels, ch = c->channels;
  uint8_t *v = malloc(nv * (size_t)cc), *r = malloc(nv * (size_t)cc);
  uint8_t *ex = malloc((size_t)c->width[0] * (size_t)c->height[0] * (size_t)cc);
  coh_solid_plan *plan = make_plan(ctx, c, 3, COH_SOLID_JACOBI, 1, 64);
  const solid_level *lv = solid_lv(c, 0, 0);
  if (!plan || !v || !r || !ex) goto done;
  CHECK_OK(coh_solid_synthesize_box(plan, o, n, v, NULL, NULL));
  const uint32_t np = (uint32_t)(lv->w * lv->h);
  for (uint32_t p = 0; p < np; p++)
    for (int k = 0; k < cc; k++)
      ex[(size_t)p * (size_t)cc + (size_t)k] = lv->pix[(size_t)p * (size_t)ch + (size_t)k];
  for (size_t i = 0; i < nv; i++)
    for (int k = 0; k < cc; k++) {
      int s = 0;
      for (int e = 0; e < 3; e++)
        s += lv->pix[(size_t)(solid_hash32((uint32_t)(3 * i) + (uint32_t)e) % np) * (size_t)ch +
                     (size_t)k];
      r[i * (size_t)cc + (size_t)k] = (uint8_t)((s + 1) / 3);
    }
  const sm_image exi = {ex, lv->w, lv->h, cc};
  const sm_image exs[3] = {exi, exi, exi};
  const sm_volume sv = {v, N, N, N, cc}, rv = {r, N, N, N, cc};
  sm_params mp;
  sm_params_defaults(&mp);
  sm_figures fs, fr;
  CHECK(sm_measure(&sv, exs, &mp, &fs) == 0, "%s", sm_last_error());
  CHECK(sm_measure(&rv, exs, &mp, &fr) == 0, "%s", sm_last_error());
  printf("synthesised vs random coordinates: coverage %.2f vs %.2f, autocovariance error %.3f vs "
         "%.3f, contrast %.2f vs %.2f\n",
         fs.exemplar_to_slice, fr.exemplar_to_slice, fs.acf_error_mean, fr.acf_error_mean,
         fs.contrast, fr.contrast);
  CHECK(fs.exemplar_to_slice < 0.8 * fr.exemplar_to_slice &&
            fs.acf_error_mean < 0.5 * fr.acf_error_mean,
        "synthesis (coverage %.2f, acf %.3f) is not clearly better than random coordinates (%.2f, "
        "%.3f)",
        fs.exemplar_to_slice, fs.acf_error_mean, fr.exemplar_to_slice, fr.acf_error_mean);
done:
  free(v);
  free(r);
  free(ex);
  coh_solid_plan_destroy(&plan);
}

/* The kernels divide exemplar indices by the width through a multiplier (no integer division):
 * exact for every width and index the candidate files allow. */
static void test_div_magic(void) {
  size_t bad = 0;
  for (int w = 4; w <= COH_SOLID_MAX_EXEMPLAR; w++) {
    const uint64_t m = solid_div_magic(w);
    for (uint32_t idx = 0; idx < (uint32_t)w * COH_SOLID_MAX_EXEMPLAR; idx++)
      bad += (uint32_t)(((uint64_t)idx * m) >> 32) != idx / (uint32_t)w;
  }
  CHECK(bad == 0, "%zu divisions by the width multiplier are wrong", bad);
}

/* The kernels' voxel groups (solid_groups_create), decoded from the list on cpu-ref: for every
 * threshold t, each voxel with need >= t exactly once, in runs of at most 16 along the chosen
 * axis that stay inside their line along y or z. The cpu-ref twins do not read the lists, so
 * without this only an OpenCL device would notice a list that misses or repeats a voxel. */
static size_t check_groups(coh_ctx *ref, const solid_mask_level *lv, int stages, const char *what) {
  solid_groups g;
  size_t bad = 0;
  const int32_t *nb = lv->box.n;
  const size_t n = count3(nb);
  CHECK_OK(solid_groups_create(ref, lv, stages, &g));
  const uint32_t *list = coh_buffer_host(g.buffer);
  uint8_t *seen = calloc(n ? n : 1, 1);
  for (int t = 1; list && seen && t <= stages + 1; t++) {
    memset(seen, 0, n);
    const size_t stride = solid_axis_stride(&lv->box, g.axis[t - 1]);
    size_t voxels = 0, want = 0;
    for (size_t k = 0; k < g.count[t - 1]; k++) {
      const uint32_t e = list[g.offset[t - 1] + k];
      const size_t i0 = e >> 4, count = (e & 15u) + 1;
      const size_t line = g.axis[t - 1] == 1   ? (i0 / (size_t)nb[0]) % (size_t)nb[1]
                          : g.axis[t - 1] == 2 ? i0 / ((size_t)nb[0] * (size_t)nb[1])
                                               : 0;
      const size_t len = g.axis[t - 1] == 1 ? (size_t)nb[1] : (size_t)nb[2];
      if (g.axis[t - 1] && line + count > len) bad++; /* a run along y or z leaves its line */
      for (size_t l = 0; l < count; l++) {
        const size_t i = i0 + l * stride;
        if (i >= n || lv->need[i] < t || seen[i]++) bad++;
        voxels++;
      }
    }
    for (size_t i = 0; i < n; i++)
      want += lv->need[i] >= t;
    bad += voxels != want;
  }
  CHECK(bad == 0, "%s: %zu wrong entries in the voxel groups", what, bad);
  free(seen);
  solid_groups_free(&g);
  return bad;
}

static void test_groups(coh_ctx *ref) {
  /* random needs over small and odd boxes; planes one voxel thick along x, y and z */
  const int32_t boxes[][3] = {{1, 1, 1},    {5, 1, 1},  {3, 17, 2},  {1, 40, 33},
                              {20, 17, 13}, {2, 3, 70}, {37, 1, 19}, {16, 16, 1}};
  int thin_axis[3] = {0, 0, 0};
  for (size_t b = 0; b < sizeof boxes / sizeof boxes[0]; b++)
    for (int pattern = 0; pattern < 4; pattern++) {
      const int stages = pattern == 3 ? 32 : 2 + pattern;
      solid_mask_level lv = {{{-3, 4, 9}, {boxes[b][0], boxes[b][1], boxes[b][2]}}, NULL};
      const size_t n = count3(lv.box.n);
      lv.need = calloc(n, 1);
      if (!lv.need) continue;
      for (size_t i = 0; i < n; i++) {
        const uint32_t h = solid_hash32((uint32_t)(i * 7919u + b * 131u + (size_t)pattern));
        lv.need[i] = pattern == 0   ? (uint8_t)(h % (uint32_t)(stages + 2)) /* dense */
                     : pattern == 1 ? (uint8_t)(h % 5 == 0 ? 1 + h % 4 : 0) /* sparse */
                                    : (uint8_t)(h % 3 ? stages + 1 - (h >> 8) % 2 : 0);
      }
      char what[64];
      snprintf(what, sizeof what, "box %dx%dx%d pattern %d", boxes[b][0], boxes[b][1], boxes[b][2],
               pattern);
      check_groups(ref, &lv, stages, what);
      free(lv.need);
    }
  for (int a = 0; a < 3; a++) { /* a plane normal to axis a: lanes along a are one voxel long */
    solid_mask_level lv = {{{0, 0, 0}, {24, 24, 24}}, NULL};
    lv.box.n[a] = 3;
    const size_t n = count3(lv.box.n), stride = solid_axis_stride(&lv.box, a);
    lv.need = calloc(n, 1);
    if (!lv.need) continue;
    for (size_t i = 0; i < n; i++)
      lv.need[i] = (i / stride) % 3 == 1 ? 3 : 0;
    char what[64];
    snprintf(what, sizeof what, "plane normal to axis %d", a);
    check_groups(ref, &lv, 2, what);
    solid_groups g;
    CHECK_OK(solid_groups_create(ref, &lv, 2, &g));
    thin_axis[a] = g.axis[2];
    solid_groups_free(&g);
    free(lv.need);
  }
  CHECK(thin_axis[0] != 0 && thin_axis[1] == 0 && thin_axis[2] == 0,
        "the lanes of planes normal to x, y, z run along %d, %d, %d (x: y or z, else x)",
        thin_axis[0], thin_axis[1], thin_axis[2]);

  /* A level box above 2^27 voxels (a 512^3 tile, a large cut with sub-passes): starts past 2^27
   * still fit (start << 4) | (count - 1) in 32 bits. */
  solid_mask_level big = {{{0, 0, 0}, {1024, 1024, 129}}, NULL};
  const size_t nbig = count3(big.box.n);
  big.need = calloc(nbig, 1);
  if (big.need) {
    for (size_t i = nbig - 64; i < nbig; i++)
      big.need[i] = 1;
    for (size_t i = ((size_t)1 << 27) + 3; i < ((size_t)1 << 27) + 40; i++)
      big.need[i] = 1;
    check_groups(ref, &big, 0, "a box of 1024 x 1024 x 129 voxels");
    free(big.need);
  }
}

static void test_jitter(void) {
  int32_t t0[SOLID_J_SIZE], t1[SOLID_J_SIZE];
  solid_jitter_table(0.0f, t0);
  solid_jitter_table(1.0f, t1);
  double mag = 0, step = 0;
  int zero = 1;
  const int K = 400;
  for (int i = 0; i < K; i++) {
    int32_t v[3] = {(int32_t)(solid_hash32((uint32_t)i) % 200) - 100, i % 37 - 18, i / 3 - 60};
    int32_t a[3], b[3], z[3], w[3] = {v[0] + 1, v[1], v[2]};
    CHECK_OK(solid_jitter_at(t0, 3, 25, v, z));
    CHECK_OK(solid_jitter_at(t1, 3, 25, v, a));
    CHECK_OK(solid_jitter_at(t1, 3, 25, w, b));
    zero &= z[0] == 0 && z[1] == 0 && z[2] == 0;
    mag += sqrt((double)(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]));
    step += sqrt((double)((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                          (a[2] - b[2]) * (a[2] - b[2])));
  }
  mag /= K;
  step /= K;
  /* The kernels evaluate the jitter from per-request tables of the cells' Gaussians: a voxel's
   * displacement from a box's table is the one from the cells of its own reach alone (the
   * table's cell indexing; every voxel a function of its absolute coordinates). */
  const int32_t bo[3] = {-21, 5, -40}, bn[3] = {23, 9, 17};
  int32_t c0[3], cn[3];
  solid_jitter_cell_range(bo, bn, c0, cn);
  const size_t entries = (size_t)cn[0] * cn[1] * cn[2] * 25 * SOLID_JIT_ENTRY;
  int32_t *cells = malloc(entries * sizeof *cells);
  size_t differ = 0;
  if (cells) {
    solid_jitter_cells(3, 25, c0, cn, cells);
    for (int z = 0; z < bn[2]; z++)
      for (int y = 0; y < bn[1]; y++)
        for (int x = 0; x < bn[0]; x++) {
          const int32_t v[3] = {bo[0] + x, bo[1] + y, bo[2] + z};
          int32_t a[3], b[3];
          if (solid_jitter_at(t1, 3, 25, v, a) != COH_SUCCESS) a[0] = INT32_MIN;
          solid_jitter_from_cells(t1, cells, 25, c0, cn, v, b);
          differ += a[0] != b[0] || a[1] != b[1] || a[2] != b[2];
        }
  }
  free(cells);
  CHECK(cells != NULL && differ == 0, "%zu jitter displacements from the cell table differ",
        differ);
  printf("jitter: mean displacement %.2f voxels, mean change to the next voxel %.2f\n", mag, step);
  CHECK(zero, "amplitude 0 gives no displacement");
  CHECK(mag > 0.3 && mag < 6.0, "mean displacement %.2f voxels", mag);
  CHECK(step < mag, "the displacement field is smooth (%.2f vs %.2f)", step, mag);
}

static void test_bad_args(coh_ctx *ctx, const coh_solid_cands *c) {
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  coh_solid_plan *plan = NULL;
  p.passes = 5;
  CHECK_FAILS_WITH(coh_solid_plan_create(ctx, c, &p, &plan), COH_ERROR_INVALID_ARGUMENT);
  p.passes = 2;
  p.jitter = -1;
  CHECK_FAILS_WITH(coh_solid_plan_create(ctx, c, &p, &plan), COH_ERROR_INVALID_ARGUMENT);
  p.jitter = 1;
  p.levels = 9;
  CHECK_FAILS_WITH(coh_solid_plan_create(ctx, c, &p, &plan), COH_ERROR_INVALID_ARGUMENT);
  CHECK(plan == NULL);
  plan = make_plan(ctx, c, 1, COH_SOLID_JACOBI, 1, 64);
  const int32_t o[3] = {0, 0, 0}, zero[3] = {4, 0, 4}, far[3] = {1 << 26, 0, 0}, n[3] = {2, 2, 2};
  uint8_t buf[64];
  CHECK_FAILS_WITH(coh_solid_synthesize_box(plan, o, zero, buf, NULL, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_synthesize_box(plan, far, n, buf, NULL, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_synthesize_voxels(plan, far, 1, buf, NULL, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_synthesize_box(NULL, o, n, buf, NULL, NULL),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_image img;
  const double pt[3] = {0, 0, 0}, nz[3] = {0, 0, 0}, nn[3] = {NAN, 0, 1};
  CHECK_FAILS_WITH(coh_solid_cut(plan, pt, nz, 8, &img, NULL), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_cut(plan, pt, nn, 8, &img, NULL), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_solid_cut(plan, pt, pt, 0, &img, NULL), COH_ERROR_INVALID_ARGUMENT);
  CHECK_OK(coh_solid_synthesize_voxels(plan, o, 0, buf, NULL, NULL));
  coh_solid_plan_destroy(&plan);
  coh_solid_plan_destroy(&plan); /* NULL is fine */
}

/* The start tilings other than the default: the device gives cpu-ref's triples. */
static void test_start_device_vs_ref(coh_ctx *ctx, coh_ctx *ref, const coh_solid_cands *c) {
  const solid_box box = {{-7, 3, 12}, {18, 13, 11}};
  const size_t n = count3(box.n);
  const coh_solid_start starts[2] = {COH_SOLID_START_SLAB_LAYERS, COH_SOLID_START_PLANES};
  for (int k = 0; k < 2; k++) {
    coh_solid_params p;
    coh_solid_params_defaults(&p);
    p.seed = 41;
    p.start = starts[k];
    coh_solid_plan *pd = NULL, *pr = NULL;
    uint32_t *td = calloc(n * 3, 4), *tr = calloc(n * 3, 4);
    CHECK_OK(coh_solid_plan_create(ctx, c, &p, &pd));
    CHECK_OK(coh_solid_plan_create(ref, c, &p, &pr));
    if (pd && pr && td && tr) {
      CHECK_OK(solid_synthesize_tile(pd, &box, NULL, td, NULL, NULL));
      CHECK_OK(solid_synthesize_tile(pr, &box, NULL, tr, NULL, NULL));
      CHECK(memcmp(td, tr, n * 12) == 0, "start tiling %d: device and cpu-ref triples differ",
            (int)starts[k]);
    }
    free(td);
    free(tr);
    coh_solid_plan_destroy(&pd);
    coh_solid_plan_destroy(&pr);
  }
}

/* The coarse-level cache: a repeated cut continues from the kept levels, a cut inside a cached
 * region too, a cut outside it does not; every result is the same bits as a fresh plan's. */
static void test_cache(coh_ctx *ctx, const coh_solid_cands *c) {
  coh_solid_plan *a = make_plan(ctx, c, 9, COH_SOLID_JACOBI, 1, 8);
  coh_solid_plan *b = make_plan(ctx, c, 9, COH_SOLID_JACOBI, 1, 8);
  coh_solid_plan *fresh = make_plan(ctx, c, 9, COH_SOLID_JACOBI, 1, 8);
  const double pt[3] = {10.5, -4.5, 7.5}, nm[3] = {0.3, -0.5, 0.81}, far[3] = {200.5, 90.5, 7.5};
  coh_image c0 = {0}, c1 = {0}, c2 = {0}, c3 = {0}, c4 = {0};
  coh_solid_stats s0, s1, s2, s3;
  memset(&s0, 0, sizeof s0);
  memset(&s1, 0, sizeof s1);
  memset(&s2, 0, sizeof s2);
  memset(&s3, 0, sizeof s3);
  if (!a || !b || !fresh) goto done;
  CHECK_OK(coh_solid_cut(a, pt, nm, 24, &c0, &s0));
  CHECK_OK(coh_solid_cut(a, pt, nm, 24, &c1, &s1));
  CHECK(s0.cache_hits == 0 && s1.cache_hits == 1, "repeated cut: %zu then %zu cache hits",
        s0.cache_hits, s1.cache_hits);
  CHECK(s1.level_voxels[0] == 0 && s1.level_voxels[s1.levels - 1] > 0,
        "the repeated cut computes only its finest levels (start level %zu voxels)",
        s1.level_voxels[0]);
  const size_t values = (size_t)24 * 24 * (size_t)c->color_channels * sizeof(float);
  CHECK(c0.pixels && c1.pixels && memcmp(c0.pixels, c1.pixels, values) == 0,
        "a cut from the cache differs from the same cut computed");
  const int32_t ro[3] = {-8, -24, -8}, rn[3] = {40, 40, 32};
  CHECK_OK(coh_solid_cache_region(b, ro, rn, NULL));
  CHECK_OK(coh_solid_cut(b, pt, nm, 24, &c2, &s2));
  CHECK(s2.cache_hits == 1 && s2.level_voxels[1] == 0,
        "a cut inside the cached region: %zu hits, level L-2 voxels %zu", s2.cache_hits,
        s2.level_voxels[1]);
  CHECK(c2.pixels && memcmp(c0.pixels, c2.pixels, values) == 0,
        "a cut inside the cached region differs from the same cut computed");
  CHECK_OK(coh_solid_cut(b, far, nm, 24, &c3, &s3));
  CHECK_OK(coh_solid_cut(fresh, far, nm, 24, &c4, NULL));
  CHECK(s3.cache_hits == 0, "a cut outside the region used the cache");
  CHECK(c3.pixels && c4.pixels && memcmp(c3.pixels, c4.pixels, values) == 0,
        "a cut outside the region differs from a fresh plan's");
  coh_solid_cache_drop(b);
  memset(&s3, 0, sizeof s3);
  coh_image_free(&c3);
  CHECK_OK(coh_solid_cut(b, pt, nm, 24, &c3, &s3));
  CHECK(s3.cache_hits == 0 && c3.pixels && memcmp(c0.pixels, c3.pixels, values) == 0,
        "after coh_solid_cache_drop: %zu hits", s3.cache_hits);
  int32_t big[3] = {600, 600, 600};
  CHECK_FAILS_WITH(coh_solid_cache_region(b, ro, big, NULL), COH_ERROR_INVALID_ARGUMENT);
done:
  coh_image_free(&c0);
  coh_image_free(&c1);
  coh_image_free(&c2);
  coh_image_free(&c3);
  coh_image_free(&c4);
  coh_solid_plan_destroy(&a);
  coh_solid_plan_destroy(&b);
  coh_solid_plan_destroy(&fresh);
}

/* The start level's tiling: with per-layer offsets, E_z's coordinate no longer repeats along z
 * (the thesis' plain tiling gives the same (x, y) pixel, up to the jitter, at every depth). */
static void test_slab_offsets(coh_ctx *ctx, const coh_solid_cands *c) {
  const solid_box box = {{0, 0, 0}, {24, 24, 20}};
  const size_t n = count3(box.n);
  double repeat[2] = {0, 0};
  for (int on = 0; on < 2; on++) {
    coh_solid_params p;
    coh_solid_params_defaults(&p);
    p.seed = 3;
    p.levels = 1; /* the start level is the finest */
    p.passes = 0; /* the tiling as it is */
    p.start = on ? COH_SOLID_START_SLAB_LAYERS : COH_SOLID_START_SLAB;
    coh_solid_plan *plan = NULL;
    uint32_t *t = calloc(n * 3, 4);
    CHECK_OK(coh_solid_plan_create(ctx, c, &p, &plan));
    if (plan && t) {
      CHECK_OK(solid_synthesize_tile(plan, &box, NULL, t, NULL, NULL));
      size_t same = 0, pairs = 0;
      for (int z = 0; z + 10 < box.n[2]; z++)
        for (size_t xy = 0; xy < (size_t)box.n[0] * (size_t)box.n[1]; xy++, pairs++) {
          const size_t i = xy + (size_t)z * (size_t)box.n[0] * (size_t)box.n[1];
          same += t[3 * i + 2] == t[3 * (i + 10 * (size_t)box.n[0] * (size_t)box.n[1]) + 2];
        }
      repeat[on] = (double)same / (double)pairs;
    }
    free(t);
    coh_solid_plan_destroy(&plan);
  }
  printf("E_z coordinate equal 10 voxels deeper: plain tiling %.3f, per-layer offsets %.3f\n",
         repeat[0], repeat[1]);
  CHECK(repeat[0] > 0.05 && repeat[1] < 0.2 * repeat[0],
        "z-streaks: E_z coordinate repeats 10 voxels deeper in %.3f (plain) / %.3f (offsets)",
        repeat[0], repeat[1]);
}

/* Reuse weights: the most used 5 % of the finest level's pixels supply less of the volume with
 * the weights than without (same candidates, weights dropped). */
static double hub_share(coh_ctx *ctx, const coh_solid_cands *c) {
  const solid_box box = {{0, 0, 0}, {32, 32, 32}};
  const size_t n = count3(box.n);
  const solid_level *lv = &c->level[0][0];
  const size_t px = (size_t)lv->w * (size_t)lv->h;
  uint32_t *t = calloc(n * 3, 4), *count = calloc(px, 4);
  coh_solid_plan *plan = make_plan(ctx, c, 11, COH_SOLID_JACOBI, 1, 64);
  double share = -1;
  if (plan && t && count && c->shared) {
    CHECK_OK(solid_synthesize_tile(plan, &box, NULL, t, NULL, NULL));
    for (size_t i = 0; i < 3 * n; i++)
      count[t[i] < px ? t[i] : 0]++;
    size_t top = 0; /* the sum of the px/20 largest counts, by repeated selection */
    for (size_t k = 0; k < px / 20; k++) {
      size_t best = 0;
      for (size_t p = 1; p < px; p++)
        if (count[p] > count[best]) best = p;
      top += count[best];
      count[best] = 0;
    }
    share = (double)top / (double)(3 * n);
  }
  free(t);
  free(count);
  coh_solid_plan_destroy(&plan);
  return share;
}

static void test_reuse_weights(coh_ctx *ctx, coh_solid_cands *c) {
  const double with = hub_share(ctx, c);
  uint16_t *kept[COH_SOLID_MAX_LEVELS];
  for (int d = 0; d < c->levels; d++) {
    kept[d] = c->level[d][0].weight;
    c->level[d][0].weight = NULL;
  }
  const double without = hub_share(ctx, c);
  for (int d = 0; d < c->levels; d++)
    c->level[d][0].weight = kept[d];
  printf("top 5%% of pixels supply %.3f of the coordinates with reuse weights, %.3f without\n",
         with, without);
  CHECK(with > 0 && without > 0 && with < 0.8 * without,
        "reuse weights: top-5%% share %.3f with, %.3f without", with, without);
}

int main(int argc, char **argv) {
  if (argc < 2) return check_skip("solid synth", "usage: test_solid_synth DATA_DIR");
  coh_ctx *ctx = NULL, *ref = NULL;
  if (coh_ctx_create(&ctx, NULL) != COH_SUCCESS) return check_skip("solid synth", coh_last_error());
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  const int on_device = coh_ctx_backend(ctx) == COH_BACKEND_OPENCL;
  printf("device %s\n", coh_ctx_device(ctx)->id);

  coh_image rgb, img[3];
  coh_solid_exemplars ex;
  coh_solid_cands *c_rgb = NULL, *c_grav = NULL;
  CHECK_OK(coh_solid_example_exemplar(32, 32, 3, 21, &rgb));
  coh_solid_exemplars exr = {{&rgb, NULL, NULL}, 0};
  CHECK_OK(coh_solid_precompute(&exr, NULL, &c_rgb));
  char path[1024];
  snprintf(path, sizeof path, "%s/exemplars/gravel_64.png", argv[1]);
  CHECK_OK(coh_solid_exemplars_read(path, NULL, NULL, 0, img, &ex));
  CHECK_OK(coh_solid_precompute(&ex, NULL, &c_grav));
  if (c_rgb && c_grav) {
    if (on_device) {
      test_device_vs_ref(ctx, ref, c_rgb, "rgb 32");
      test_device_vs_ref(ctx, ref, c_grav, "gravel 64");
      test_start_device_vs_ref(ctx, ref, c_rgb);
    }
    test_determinism(ctx, c_rgb);
    test_cache(ctx, c_rgb);
    test_slab_offsets(ctx, c_grav);
    test_reuse_weights(ctx, c_grav);
    test_mesh(ctx, c_rgb, argv[1]);
    test_quality(ctx, c_grav);
    test_bad_args(ctx, c_rgb);
  }
  if (on_device) {
    /* a feature channel (2 channels): the generic correction kernel, not a specialised one */
    coh_image grey;
    coh_solid_cands *c_feat = NULL;
    CHECK_OK(coh_solid_example_exemplar(32, 32, 1, 4, &grey));
    coh_solid_exemplars exf = {{&grey, NULL, NULL}, 1};
    CHECK_OK(coh_solid_precompute(&exf, NULL, &c_feat));
    if (c_feat) test_device_vs_ref(ctx, ref, c_feat, "grey 32 + feature");
    /* 4 dimensions at the finest level, 12 (the generic kernel) above it, no reuse weights */
    coh_solid_cands *c_dims = NULL;
    coh_solid_precompute_params pd;
    coh_solid_precompute_defaults(&pd);
    pd.pca_dims = 4;
    pd.pca_dims_coarse = 12;
    pd.reuse_beta = 0.0f;
    CHECK_OK(coh_solid_precompute(&exf, &pd, &c_dims));
    if (c_dims) test_device_vs_ref(ctx, ref, c_dims, "grey 32 + feature, 4/12 dimensions");
    coh_solid_cands_destroy(&c_dims);
    coh_solid_cands_destroy(&c_feat);
    coh_image_free(&grey);
  }
  test_div_magic();
  test_jitter();
  test_groups(ref);
  coh_solid_cands_destroy(&c_rgb);
  coh_solid_cands_destroy(&c_grav);
  for (int e = 0; e < 3; e++)
    coh_image_free(&img[e]);
  coh_image_free(&rgb);
  coh_ctx_destroy(&ctx);
  coh_ctx_destroy(&ref);
  return check_finish("solid synth");
}
