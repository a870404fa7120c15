/* Exemplars: 8-bit channel planes, the optional feature-distance channel, and the toroidal
 * Gaussian stack from which both level kinds are taken.
 *
 * The stack applies the binomial filter [1 4 6 4 1]/16 with taps 2^d apart at level d (a trous),
 * in double, and rounds each level to 8 bits once. A pyramid level is the stack level sampled
 * every 2^d pixels, which is exactly the blur-and-decimate pyramid of the same filter; it exists
 * only where the size is divisible by 2^(levels-1), which coordinate inheritance (2 V + offset
 * mod w) needs. Elsewhere the stack itself is the level (step 2^d, inheritance V + offset 2^d). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/solid_internal.h"

static uint8_t to8(double v) {
  double r = floor(v + 0.5);
  return (uint8_t)(r < 0.0 ? 0.0 : r > 255.0 ? 255.0 : r);
}

coh_status solid_image8_from(const coh_image *img, int color_channels, int feature,
                             const char *what, solid_image8 *out) {
  memset(out, 0, sizeof *out);
  if (!img || !img->pixels || img->width <= 0 || img->height <= 0)
    return coh_fail(COH_ERROR_BAD_INPUT, "exemplar %s: empty image", what);
  if (img->channels < 1 || img->channels > 4)
    return coh_fail(COH_ERROR_BAD_INPUT, "exemplar %s: %d channels (1 to 4 expected)", what,
                    img->channels);
  if (img->width < COH_SOLID_MIN_EXEMPLAR || img->height < COH_SOLID_MIN_EXEMPLAR)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "exemplar %s: %dx%d is too small: the level pyramid needs at least %dx%d", what,
                    img->width, img->height, COH_SOLID_MIN_EXEMPLAR, COH_SOLID_MIN_EXEMPLAR);
  if (img->width > COH_SOLID_MAX_EXEMPLAR || img->height > COH_SOLID_MAX_EXEMPLAR)
    return coh_fail(COH_ERROR_BAD_INPUT, "exemplar %s: %dx%d is larger than the %dx%d supported",
                    what, img->width, img->height, COH_SOLID_MAX_EXEMPLAR, COH_SOLID_MAX_EXEMPLAR);
  const int in_color = img->channels >= 3 ? 3 : 1;
  const size_t n = (size_t)img->width * (size_t)img->height;
  out->w = img->width;
  out->h = img->height;
  out->channels = color_channels + (feature ? 1 : 0);
  out->pix = coh_malloc(n * (size_t)out->channels, "exemplar channels");
  if (!out->pix) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < n; p++) {
    const float *src = img->pixels + p * (size_t)img->channels;
    for (int c = 0; c < color_channels; c++) {
      float v = src[in_color == 3 ? c : 0]; /* grey promoted to RGB when another is RGB */
      if (!isfinite(v)) {
        solid_image8_free(out);
        return coh_fail(COH_ERROR_BAD_INPUT, "exemplar %s: pixel %zu is not finite", what, p);
      }
      out->pix[p * (size_t)out->channels + (size_t)c] = to8(255.0 * (double)v);
    }
  }
  if (feature) {
    uint8_t *f = coh_malloc(n, "feature distance");
    if (!f) {
      solid_image8_free(out);
      return COH_ERROR_OUT_OF_MEMORY;
    }
    solid_feature_distance(out, color_channels, f);
    for (size_t p = 0; p < n; p++)
      out->pix[p * (size_t)out->channels + (size_t)color_channels] = f[p];
    free(f);
  }
  return COH_SUCCESS;
}

void solid_image8_free(solid_image8 *img) {
  if (!img) return;
  free(img->pix);
  memset(img, 0, sizeof *img);
}

/* Signed distance (toroidal, Euclidean, in pixels) to the contour of {luminance > mean},
 * positive inside, clamped to +-R and mapped to 0..255 (128 on the contour). */
void solid_feature_distance(const solid_image8 *img, int color_channels, uint8_t *out) {
  const int w = img->w, h = img->h, R = 8;
  const size_t n = (size_t)w * (size_t)h;
  double mean = 0.0;
  for (size_t p = 0; p < n; p++) {
    int s = 0;
    for (int c = 0; c < color_channels; c++)
      s += img->pix[p * (size_t)img->channels + (size_t)c];
    mean += (double)s;
  }
  mean /= (double)n;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      const uint8_t *px = img->pix + ((size_t)x + (size_t)w * (size_t)y) * (size_t)img->channels;
      int s = 0;
      for (int c = 0; c < color_channels; c++)
        s += px[c];
      int inside = (double)s > mean;
      int best = (R + 1) * (R + 1);
      for (int dy = -R; dy <= R; dy++)
        for (int dx = -R; dx <= R; dx++) {
          int d2 = dx * dx + dy * dy;
          if (d2 >= best) continue;
          const uint8_t *q =
              img->pix + ((size_t)solid_mod(x + dx, w) + (size_t)w * (size_t)solid_mod(y + dy, h)) *
                             (size_t)img->channels;
          int t = 0;
          for (int c = 0; c < color_channels; c++)
            t += q[c];
          if (((double)t > mean) != inside) best = d2;
        }
      double dist = sqrt((double)best) - 0.5; /* the contour lies between the two pixels */
      if (dist > R) dist = R;
      out[(size_t)x + (size_t)w * (size_t)y] =
          to8(128.0 + (inside ? 1.0 : -1.0) * dist * 127.0 / R);
    }
}

static coh_status blur_axis(const double *in, double *out, int w, int h, int channels, int tap,
                            int along_x) {
  static const double f[5] = {1.0 / 16, 4.0 / 16, 6.0 / 16, 4.0 / 16, 1.0 / 16};
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      for (int c = 0; c < channels; c++) {
        double s = 0.0;
        for (int k = -2; k <= 2; k++) {
          int xx = along_x ? solid_mod(x + k * tap, w) : x;
          int yy = along_x ? y : solid_mod(y + k * tap, h);
          s += f[k + 2] * in[((size_t)xx + (size_t)w * (size_t)yy) * (size_t)channels + (size_t)c];
        }
        out[((size_t)x + (size_t)w * (size_t)y) * (size_t)channels + (size_t)c] = s;
      }
  return COH_SUCCESS;
}

coh_status solid_build_levels(const solid_image8 *img, int levels, int stack, solid_level *level) {
  coh_status st = COH_SUCCESS;
  const int w = img->w, h = img->h, ch = img->channels;
  const size_t n = (size_t)w * (size_t)h * (size_t)ch;
  double *cur = coh_malloc(n * sizeof(double), "exemplar stack");
  double *tmp = coh_malloc(n * sizeof(double), "exemplar stack");
  if (!cur || !tmp) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < n; i++)
    cur[i] = img->pix[i];
  for (int d = 0; d < levels; d++) {
    if (d > 0) { /* S_d = blur with taps 2^(d-1) of S_(d-1) */
      blur_axis(cur, tmp, w, h, ch, 1 << (d - 1), 1);
      blur_axis(tmp, cur, w, h, ch, 1 << (d - 1), 0);
    }
    solid_level *lv = &level[d];
    const int sub = stack ? 1 : 1 << d;
    lv->w = w / sub;
    lv->h = h / sub;
    lv->step = stack ? 1 << d : 1;
    lv->mult = stack ? 1 : 2;
    lv->pix = coh_malloc((size_t)lv->w * (size_t)lv->h * (size_t)ch, "exemplar level");
    if (!lv->pix) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (int y = 0; y < lv->h; y++)
      for (int x = 0; x < lv->w; x++)
        for (int c = 0; c < ch; c++)
          lv->pix[((size_t)x + (size_t)lv->w * (size_t)y) * (size_t)ch + (size_t)c] = to8(
              cur[((size_t)(x * sub) + (size_t)w * (size_t)(y * sub)) * (size_t)ch + (size_t)c]);
  }
cleanup:
  free(cur);
  free(tmp);
  return st;
}
