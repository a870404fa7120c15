/* Candidate pre-computation (§7.3): exemplar levels, then per level and exemplar the PCA codes,
 * the 2D k-coherent candidates and the 3D candidates. One image used thrice is computed once
 * (the cyclic axis mapping makes its candidate set serve the three directions). */
#include <stdlib.h>
#include <string.h>

#include "coh/image.h"
#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "solid/solid_internal.h"

void coh_solid_precompute_defaults(coh_solid_precompute_params *p) {
  if (!p) return;
  memset(p, 0, sizeof *p);
  p->levels = 4;
  p->strip_s = 65;
  p->keep = 100;
  p->k3 = 12;
  p->k2 = 4;
  p->pca_dims = 8;
  p->pca_dims_coarse = 8;
  p->reuse_beta = 1.0f;
  p->probe_size = 32;
  p->force_stack = 0;
}

static coh_status check_params(const coh_solid_precompute_params *p) {
  if (p->levels < 1 || p->levels > COH_SOLID_MAX_LEVELS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: levels %d (1 to %d)", p->levels,
                    COH_SOLID_MAX_LEVELS);
  if (p->strip_s < 1 || p->strip_s > 256)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: S = %d (1 to 256)", p->strip_s);
  if (p->k3 < 1 || p->k3 > SOLID_MAX_K3)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: k3 = %d (1 to %d)", p->k3,
                    SOLID_MAX_K3);
  if (p->keep < p->k3 || p->keep > 1024)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: keep = %d (k3 = %d to 1024)",
                    p->keep, p->k3);
  if (p->k2 < 1 || p->k2 > SOLID_MAX_K2)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: k2 = %d (1 to %d)", p->k2,
                    SOLID_MAX_K2);
  if (p->pca_dims < 1 || p->pca_dims > SOLID_MAX_D2)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: pca_dims = %d (1 to %d)",
                    p->pca_dims, SOLID_MAX_D2);
  if (p->pca_dims_coarse < 0 || p->pca_dims_coarse > SOLID_MAX_D2)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid precompute: pca_dims_coarse = %d (0 to %d; 0: pca_dims)",
                    p->pca_dims_coarse, SOLID_MAX_D2);
  if (!(p->reuse_beta >= 0.0f && p->reuse_beta <= 8.0f))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: reuse beta %g (0 to 8)",
                    (double)p->reuse_beta);
  if (p->reuse_beta > 0.0f && (p->probe_size < 16 || p->probe_size > 128))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: probe size %d (16 to 128)",
                    p->probe_size);
  return COH_SUCCESS;
}

/* Reports a finished step to the caller's progress function, if any. */
static void report(const coh_solid_precompute_params *p, const char *stage, int level, int *done,
                   int total, double t0) {
  ++*done;
  if (!p->progress) return;
  const coh_solid_precompute_progress pr = {stage, level, *done, total, coh_now_seconds() - t0};
  p->progress(p->progress_user, &pr);
}

static int same_image(const coh_image *a, const coh_image *b) {
  if (a == b) return 1;
  if (!a || !b || a->width != b->width || a->height != b->height || a->channels != b->channels)
    return 0;
  size_t n = (size_t)a->width * (size_t)a->height * (size_t)a->channels;
  return memcmp(a->pixels, b->pixels, n * sizeof(float)) == 0;
}

void coh_solid_cands_destroy(coh_solid_cands **cands) {
  if (!cands || !*cands) return;
  coh_solid_cands *c = *cands;
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++)
    for (int e = 0; e < 3; e++) {
      solid_level *lv = &c->level[d][e];
      free(lv->pix);
      free(lv->basis);
      free(lv->codes);
      free(lv->cand2);
      free(lv->cand3);
      free(lv->n3);
      free(lv->cb3);
      free(lv->weight);
    }
  free(c);
  *cands = NULL;
}

coh_status coh_solid_precompute(const coh_solid_exemplars *ex,
                                const coh_solid_precompute_params *params,
                                coh_solid_cands **cands) {
  coh_status st = COH_SUCCESS;
  coh_solid_cands *c = NULL;
  solid_image8 img[3];
  double *proj = NULL;
  memset(img, 0, sizeof img);
  if (!cands) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: cands is NULL");
  *cands = NULL;
  if (!ex || !ex->image[0])
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid precompute: no exemplar E_x");
  coh_solid_precompute_params p;
  if (params)
    p = *params;
  else
    coh_solid_precompute_defaults(&p);
  COH_TRY(st, check_params(&p));

  const coh_image *im[3] = {ex->image[0], ex->image[1] ? ex->image[1] : ex->image[0],
                            ex->image[2] ? ex->image[2] : ex->image[0]};
  static const char *names[3] = {"E_x", "E_y", "E_z"};
  c = coh_calloc(1, sizeof *c, "candidate set");
  if (!c) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  c->shared = same_image(im[0], im[1]) && same_image(im[0], im[2]);
  c->sets = c->shared ? 1 : 3;
  c->feature = ex->feature ? 1 : 0;
  c->levels = p.levels;
  c->strip_s = p.strip_s;
  c->keep = p.keep;
  c->k2 = p.k2;
  c->k3 = p.k3;
  c->d2 = p.pca_dims;
  c->d2_coarse = p.pca_dims_coarse ? p.pca_dims_coarse : p.pca_dims;
  c->no_filter = p.no_filter;
  c->color_channels = 1;
  for (int e = 0; e < 3; e++)
    if (im[e]->pixels && im[e]->channels >= 3) c->color_channels = 3;
  c->channels = c->color_channels + c->feature;

  double t0 = coh_now_seconds();
  const int need = 4 << (p.levels - 1); /* the coarsest level keeps >= 4 pixels a side */
  int divisible = !p.force_stack;
  for (int e = 0; e < c->sets; e++) {
    COH_TRY(st, solid_image8_from(im[e], c->color_channels, c->feature, names[e], &img[e]));
    if (img[e].w < need || img[e].h < need) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "exemplar %s: %dx%d is too small for %d levels (at least %dx%d)", names[e],
                    img[e].w, img[e].h, p.levels, need, need);
      goto cleanup;
    }
    const int m = 1 << (p.levels - 1);
    if (img[e].w % m || img[e].h % m) divisible = 0;
  }
  c->stack = !divisible;
  for (int e = 0; e < 3; e++) {
    c->width[e] = img[c->shared ? 0 : e].w;
    c->height[e] = img[c->shared ? 0 : e].h;
  }
  solid_level tmp[COH_SOLID_MAX_LEVELS];
  for (int e = 0; e < c->sets; e++) {
    memset(tmp, 0, sizeof tmp);
    st = solid_build_levels(&img[e], p.levels, c->stack, tmp);
    for (int d = 0; d < p.levels; d++)
      c->level[d][e] = tmp[d]; /* owned by c from here, also on failure */
    if (st != COH_SUCCESS) goto cleanup;
  }
  double t1 = coh_now_seconds();
  c->seconds[0] = t1 - t0;

  int done = 0;
  const int total = 2 * p.levels * c->sets + (p.reuse_beta > 0.0f ? 1 : 0);
  const int knn_dims_max = 12;
  for (int d = 0; d < p.levels; d++)
    for (int e = 0; e < c->sets; e++) {
      solid_level *lv = &c->level[d][e];
      const int full = SOLID_N * SOLID_N * c->channels;
      const int dims = full < knn_dims_max ? full : knn_dims_max;
      double ta = coh_now_seconds();
      proj = coh_malloc((size_t)lv->w * (size_t)lv->h * (size_t)dims * sizeof(double),
                        "neighbourhood projections");
      if (!proj) {
        st = COH_ERROR_OUT_OF_MEMORY;
        goto cleanup;
      }
      lv->d2 = d == 0 ? c->d2 : c->d2_coarse;
      COH_TRY(st, solid_level_pca(lv, c->channels, lv->d2, dims, proj));
      double tb = coh_now_seconds();
      c->seconds[4] += tb - ta;
      COH_TRY(st, solid_build_cands2d(lv, c->k2, dims, proj));
      c->seconds[3] += coh_now_seconds() - tb;
      free(proj);
      proj = NULL;
      report(&p, "codes", d, &done, total, t0);
    }
  for (int d = 0; d < p.levels; d++)
    for (int e = 0; e < c->sets; e++) {
      COH_TRY(st, solid_build_cands3d(c, d, e, &c->seconds[1], &c->seconds[2]));
      report(&p, "candidates", d, &done, total, t0);
    }
  if (p.reuse_beta > 0.0f) {
    const double tp = coh_now_seconds();
    COH_TRY(st, solid_probe_weights(c, p.reuse_beta, p.probe_size));
    c->seconds[5] = coh_now_seconds() - tp;
    report(&p, "probe", 0, &done, total, t0);
  }
  *cands = c;
  c = NULL;
cleanup:
  free(proj);
  for (int e = 0; e < 3; e++)
    solid_image8_free(&img[e]);
  coh_solid_cands_destroy(&c);
  if (st != COH_SUCCESS) coh_fail_context(st, "solid precompute");
  return st;
}

coh_status coh_solid_exemplars_read(const char *ex_path, const char *ey_path, const char *ez_path,
                                    int feature, coh_image images[3], coh_solid_exemplars *ex) {
  coh_status st = COH_SUCCESS;
  if (!images || !ex || !ex_path)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid exemplars: NULL argument");
  memset(images, 0, 3 * sizeof *images);
  memset(ex, 0, sizeof *ex);
  const char *paths[3] = {ex_path, ey_path, ez_path};
  for (int e = 0; e < 3; e++) {
    if (!paths[e]) continue;
    COH_TRY(st, coh_image_read(paths[e], &images[e], COH_IMAGE_KEEP_ENCODING));
    const coh_image *im = &images[e];
    if (im->width < COH_SOLID_MIN_EXEMPLAR || im->height < COH_SOLID_MIN_EXEMPLAR) {
      st =
          coh_fail(COH_ERROR_BAD_INPUT,
                   "exemplar '%s': %dx%d is too small: the level pyramid needs at least %dx%d",
                   paths[e], im->width, im->height, COH_SOLID_MIN_EXEMPLAR, COH_SOLID_MIN_EXEMPLAR);
      goto cleanup;
    }
    ex->image[e] = &images[e];
  }
  ex->feature = feature;
  return COH_SUCCESS;
cleanup:
  for (int e = 0; e < 3; e++)
    coh_image_free(&images[e]);
  memset(ex, 0, sizeof *ex);
  return st;
}

coh_status coh_solid_cands_describe(const coh_solid_cands *c, coh_solid_cands_info *info) {
  if (!c || !info) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid describe: NULL argument");
  memset(info, 0, sizeof *info);
  info->levels = c->levels;
  info->shared = c->shared;
  info->stack = c->stack;
  info->feature = c->feature;
  info->channels = c->color_channels;
  for (int e = 0; e < 3; e++) {
    info->width[e] = c->width[e];
    info->height[e] = c->height[e];
  }
  info->k2 = c->k2;
  info->k3 = c->k3;
  info->pca_dims = c->d2;
  info->pca_dims_coarse = c->d2_coarse;
  info->reuse_beta = c->reuse_beta;
  info->probe_size = c->probe_size;
  for (int d = 0; d < c->levels; d++)
    info->max_reuse_weight[d] = solid_max_weight(c, d);
  memcpy(info->seconds, c->seconds, sizeof info->seconds);
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++) {
    info->mean_kept[d] = c->mean_kept[d];
    info->filter_iterations[d] = c->filter_iterations[d];
    info->fallback_fraction[d] = c->fallback_fraction[d];
  }
  info->file_bytes = solid_cands_file_bytes(c);
  return COH_SUCCESS;
}
