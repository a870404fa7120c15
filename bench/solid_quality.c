/* The quality table of bench_solid: see solid_quality.h. */
#include "solid_quality.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int sq_parse_variant(const char *spec, sq_variant *v) {
  memset(v, 0, sizeof *v);
  coh_solid_precompute_defaults(&v->pre);
  coh_solid_params_defaults(&v->syn);
  const char *colon = strchr(spec, ':');
  const size_t nl = colon ? (size_t)(colon - spec) : strlen(spec);
  if (nl == 0 || nl >= sizeof v->name) return -1;
  memcpy(v->name, spec, nl);
  if (!colon) return 0;
  char buf[256];
  if (strlen(colon + 1) >= sizeof buf) return -1;
  strcpy(buf, colon + 1);
  for (char *save = NULL, *kv = strtok_r(buf, ",", &save); kv; kv = strtok_r(NULL, ",", &save)) {
    char *eq = strchr(kv, '=');
    if (!eq) return -1;
    *eq = 0;
    const double x = atof(eq + 1);
    const int i = (int)x;
    if (!strcmp(kv, "pd"))
      v->pre.pca_dims = i;
    else if (!strcmp(kv, "pdc"))
      v->pre.pca_dims_coarse = i;
    else if (!strcmp(kv, "beta"))
      v->pre.reuse_beta = (float)x;
    else if (!strcmp(kv, "stack"))
      v->pre.force_stack = i;
    else if (!strcmp(kv, "probe"))
      v->pre.probe_size = i;
    else if (!strcmp(kv, "start"))
      v->syn.start = (coh_solid_start)i;
    else if (!strcmp(kv, "passes"))
      v->syn.passes = i;
    else if (!strcmp(kv, "use3d"))
      v->syn.use_3d = i;
    else if (!strcmp(kv, "levels"))
      v->syn.levels = i;
    else if (!strcmp(kv, "k2f"))
      v->syn.k2_fine = i;
    else if (!strcmp(kv, "k3f"))
      v->syn.k3_fine = i;
    else if (!strcmp(kv, "k2c"))
      v->syn.k2_coarse = i;
    else if (!strcmp(kv, "k3c"))
      v->syn.k3_coarse = i;
    else if (!strcmp(kv, "jitter"))
      v->syn.jitter = (float)x;
    else
      return -1;
  }
  return 0;
}

/* 8-bit values of a coh_image (encoded [0,1]), colour channels only (1 or 3). */
static int to8(const coh_image *img, uint8_t **out, int *channels) {
  const int ch = img->channels, cc = ch >= 3 ? 3 : 1;
  const size_t n = (size_t)img->width * (size_t)img->height;
  *out = malloc(n * (size_t)cc);
  if (!*out) return -1;
  for (size_t i = 0; i < n; i++)
    for (int c = 0; c < cc; c++) {
      float x = img->pixels[i * (size_t)ch + (size_t)c];
      x = x < 0 ? 0 : x > 1 ? 1 : x;
      (*out)[i * (size_t)cc + (size_t)c] = (uint8_t)(x * 255.0f + 0.5f);
    }
  *channels = cc;
  return 0;
}

/* The exemplars of an input as coh_images (for the pre-computation) and 8-bit sm_images. */
typedef struct prepared {
  coh_image img[3];
  uint8_t *pix[3];
  sm_image ex[3];
  uint8_t *truth; /* truth_n^3 (1 channel) */
  int sets;
} prepared;

static void prepared_free(prepared *p) {
  for (int e = 0; e < 3; e++) {
    coh_image_free(&p->img[e]);
    free(p->pix[e]);
  }
  free(p->truth);
  memset(p, 0, sizeof *p);
}

static int prepare(const sq_input *in, prepared *p) {
  memset(p, 0, sizeof *p);
  if (in->path) {
    coh_solid_exemplars ex;
    if (coh_solid_exemplars_read(in->path, NULL, NULL, 0, p->img, &ex)) return -1;
    int cc;
    if (to8(&p->img[0], &p->pix[0], &cc)) return -1;
    for (int e = 0; e < 3; e++)
      p->ex[e] = (sm_image){p->pix[0], p->img[0].width, p->img[0].height, cc};
    p->sets = 1;
    return 0;
  }
  const int n = in->truth_n;
  p->truth = malloc((size_t)n * n * n);
  if (!p->truth || sm_truth_generate(in->kind, n, 1, 1, p->truth)) return -1;
  const sm_volume tv = {p->truth, n, n, n, 1};
  for (int e = 0; e < 3; e++) {
    int w, h;
    p->pix[e] = malloc((size_t)n * n);
    if (!p->pix[e] || sm_volume_slice(&tv, e, n / 2, p->pix[e], &w, &h)) return -1;
    p->ex[e] = (sm_image){p->pix[e], w, h, 1};
    if (coh_image_alloc(&p->img[e], w, h, 1)) return -1;
    for (size_t i = 0; i < (size_t)w * (size_t)h; i++)
      p->img[e].pixels[i] = p->pix[e][i] / 255.0f;
  }
  p->sets = 3;
  return 0;
}

static void add_scaled(double *acc, const double *x, size_t n, double s) {
  for (size_t i = 0; i < n; i++)
    acc[i] += s * x[i];
}

int sq_run(coh_ctx *ctx, const sq_input *in, const sq_variant *v, int n, int seeds, sq_result *out,
           float *slice, float *exemplar) {
  memset(out, 0, sizeof *out);
  prepared p;
  coh_solid_cands *c = NULL;
  coh_solid_plan *plan = NULL;
  uint8_t *vol = NULL;
  int st = -1;
  if (prepare(in, &p)) goto done;
  coh_solid_exemplars ex = {
      {&p.img[0], p.sets == 3 ? &p.img[1] : NULL, p.sets == 3 ? &p.img[2] : NULL}, 0};
  double t0 = now();
  if (coh_solid_precompute(&ex, &v->pre, &c)) goto done;
  out->seconds_pre = now() - t0;
  const int cc = p.ex[0].channels;
  vol = malloc((size_t)n * n * n * (size_t)cc);
  if (!vol) goto done;
  sm_params mp;
  sm_params_defaults(&mp);
  out->is_truth = in->path == NULL;
  if (out->is_truth) {
    const sm_volume tv = {p.truth, in->truth_n, in->truth_n, in->truth_n, 1};
    sm_truth_stats ts;
    if (sm_truth_statistics(&tv, mp.max_lag, &ts)) goto done;
    out->truth_bright = ts.bright;
    memcpy(out->truth_variation, ts.slice_variation, sizeof out->truth_variation);
  }
  for (int s = 1; s <= seeds; s++) {
    coh_solid_params sp = v->syn;
    sp.seed = (uint32_t)s;
    if (coh_solid_plan_create(ctx, c, &sp, &plan)) goto done;
    const int32_t o[3] = {0, 0, 0}, sz[3] = {n, n, n};
    t0 = now();
    if (coh_solid_synthesize_box(plan, o, sz, vol, NULL, NULL)) goto done;
    out->seconds_synth += now() - t0;
    coh_solid_plan_destroy(&plan);
    const sm_volume sv = {vol, n, n, n, cc};
    sm_figures f;
    mp.seed = (uint64_t)s;
    if (sm_measure(&sv, p.ex, &mp, &f)) goto done;
    add_scaled(&out->f.two_sided, &f.two_sided, 1, 1.0 / seeds);
    add_scaled(&out->f.slice_to_exemplar, &f.slice_to_exemplar, 1, 1.0 / seeds);
    add_scaled(&out->f.exemplar_to_slice, &f.exemplar_to_slice, 1, 1.0 / seeds);
    add_scaled(&out->f.w1, &f.w1, 1, 1.0 / seeds);
    add_scaled(out->f.acf_error, f.acf_error, 3, 1.0 / seeds);
    add_scaled(&out->f.acf_error_mean, &f.acf_error_mean, 1, 1.0 / seeds);
    add_scaled(&out->f.contrast, &f.contrast, 1, 1.0 / seeds);
    add_scaled(&out->f.spectrum_error_mean, &f.spectrum_error_mean, 1, 1.0 / seeds);
    if (out->is_truth) {
      const sm_volume tv = {p.truth, in->truth_n, in->truth_n, in->truth_n, 1};
      sm_truth_compare tc;
      if (sm_compare_truth(&sv, &tv, mp.max_lag, &tc)) goto done;
      add_scaled(&out->t.bright_ratio, &tc.bright_ratio, 1, 1.0 / seeds);
      add_scaled(&out->t.contrast, &tc.contrast, 1, 1.0 / seeds);
      add_scaled(out->t.acf_error, tc.acf_error, 3, 1.0 / seeds);
      add_scaled(out->t.acf_ratio, tc.acf_ratio, 3, 1.0 / seeds);
      add_scaled(&out->t.w1, &tc.w1, 1, 1.0 / seeds);
    }
    if (s == 1 && slice)
      for (size_t i = 0; i < (size_t)n * n; i++)
        for (int k = 0; k < 3; k++)
          slice[i * 3 + (size_t)k] =
              vol[((size_t)n * n * (size_t)(n / 2) + i) * (size_t)cc + (size_t)(cc == 3 ? k : 0)] /
              255.0f;
  }
  if (exemplar) {
    const sm_image *ez = &p.ex[2];
    for (int y = 0; y < n; y++)
      for (int x = 0; x < n; x++)
        for (int k = 0; k < 3; k++)
          exemplar[((size_t)x + (size_t)n * (size_t)y) * 3 + (size_t)k] =
              ez->pix[((size_t)(x % ez->w) + (size_t)ez->w * (size_t)(y % ez->h)) *
                          (size_t)ez->channels +
                      (size_t)(ez->channels == 3 ? k : 0)] /
              255.0f;
  }
  st = 0;
done:
  if (st && !coh_last_error()[0]) fprintf(stderr, "solid quality: %s\n", sm_last_error());
  free(vol);
  coh_solid_plan_destroy(&plan);
  coh_solid_cands_destroy(&c);
  prepared_free(&p);
  return st;
}
