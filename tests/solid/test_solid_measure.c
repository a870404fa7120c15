/* The solid quality measure (bench/solid_measure.c): W1 closed forms, the axis mapping of slices
 * and autocovariance, a flat and an i.i.d.-pixel volume against a consistent solid, the
 * ground-truth generators against their own slices, determinism and bad arguments. No device
 * needed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "solid_measure.h"

#define CHECK_SM(expr) CHECK((expr) == 0, "%s: %s", #expr, sm_last_error())

static size_t voxels(int n) { return (size_t)n * n * n; }

/* The middle slice of each orientation as exemplars; pix holds 3 slices of n^2 x channels. */
static void middle_slices(const sm_volume *v, uint8_t *pix, sm_image ex[3]) {
  CHECK_SM(sm_volume_exemplars(v, v->nx / 2, pix, ex));
}

static sm_params quick_params(void) {
  sm_params p;
  sm_params_defaults(&p);
  p.s2e_samples = 300;
  p.coverage_samples = 150;
  return p;
}

/* ---- W1 ------------------------------------------------------------------------------------- */

static void test_w1(void) {
  uint64_t a[256], b[256];
  uint64_t s = 7;
  for (int l = 0; l < 256; l++)
    a[l] = l < 200 ? (s = s * 6364136223846793005ull + 1) >> 54 : 0;
  CHECK(sm_w1_hist(a, a) == 0.0);
  for (int l = 0; l < 256; l++)
    b[l] = 3 * a[l]; /* other total, same distribution */
  CHECK(sm_w1_hist(a, b) == 0.0, "%g", sm_w1_hist(a, b));
  for (int k = 1; k <= 55; k += 9) {
    memset(b, 0, sizeof b);
    for (int l = 0; l + k < 256; l++)
      b[l + k] = a[l];
    CHECK(sm_w1_hist(a, b) == (double)k, "shift %d: W1 %.17g", k, sm_w1_hist(a, b));
    CHECK(sm_w1_hist(b, a) == (double)k);
  }
  /* two spikes: all mass at 10 against all at 250 */
  memset(a, 0, sizeof a);
  memset(b, 0, sizeof b);
  a[10] = 5;
  b[250] = 2;
  CHECK(sm_w1_hist(a, b) == 240.0);
}

/* Exact contrast and W1: a random two-level image A (28/228) stacked along z against A as all
 * three exemplars has contrast 1 and W1 0; the same with levels 78/178 has contrast 1/2 and W1
 * 50 (every bit of mass moves 50 levels). */
static void test_contrast_exact(void) {
  const int n = 16;
  uint8_t a[16 * 16], hi[16 * 16 * 16], lo[16 * 16 * 16];
  uint64_t s = 5;
  for (int i = 0; i < n * n; i++) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    a[i] = (s >> 62) ? 28 : 228; /* about a quarter bright */
  }
  for (int i = 0; i < n * n * n; i++) {
    hi[i] = a[i % (n * n)];
    lo[i] = hi[i] == 228 ? 178 : 78;
  }
  sm_image ex[3] = {{a, n, n, 1}, {a, n, n, 1}, {a, n, n, 1}};
  sm_volume vh = {hi, n, n, n, 1}, vl = {lo, n, n, n, 1};
  sm_params p = quick_params();
  sm_figures f;
  CHECK_SM(sm_measure(&vh, ex, &p, &f));
  CHECK(fabs(f.contrast - 1) < 1e-12 && f.w1 == 0.0, "contrast %.15f W1 %g", f.contrast, f.w1);
  CHECK_SM(sm_measure(&vl, ex, &p, &f));
  CHECK(fabs(f.contrast - 0.5) < 1e-12 && f.w1 == 50.0, "contrast %.15f W1 %.17g", f.contrast,
        f.w1);
}

/* ---- nearest neighbours against brute force ---------------------------------------------- */

static void test_nearest(int channels) {
  const int w = 24, h = 20, dim = 25 * channels, count = 400;
  uint8_t *pix = malloc((size_t)w * h * channels), *q = malloc((size_t)count * dim);
  double *rms = malloc(count * sizeof *rms);
  if (!pix || !q || !rms) {
    CHECK(0, "out of memory");
    free(pix), free(q), free(rms);
    return;
  }
  uint64_t s = 99;
  /* smooth blobs plus noise, so many neighbourhoods share their sums */
  for (int i = 0; i < w * h * channels; i++) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    int x = i / channels % w, y = i / channels / w;
    pix[i] = (uint8_t)(100 + 60 * sin(x * 0.7) * cos(y * 0.5) + (int)((s >> 58) - 32));
  }
  sm_image im = {pix, w, h, channels};
  /* queries: neighbourhoods of the image itself perturbed, and unrelated random ones */
  for (int k = 0; k < count; k++) {
    uint8_t *qk = q + (size_t)k * dim;
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    int u0 = (int)((s >> 33) % w), v0 = (int)((s >> 45) % h), noise = k % 4 == 3 ? 256 : 8 * k % 40;
    for (int j = 0; j < 25; j++)
      for (int c = 0; c < channels; c++) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        int u = (u0 + j % 5 - 2 + w) % w, v = (v0 + j / 5 - 2 + h) % h;
        int val = noise == 256 ? (int)(s >> 56)
                               : pix[(u + w * v) * channels + c] + (int)((s >> 40) % (noise + 1)) -
                                     noise / 2;
        qk[j * channels + c] = (uint8_t)(val < 0 ? 0 : val > 255 ? 255 : val);
      }
  }
  CHECK_SM(sm_image_nearest(&im, q, count, rms));
  int wrong = 0, exact = 0;
  for (int k = 0; k < count; k++) {
    int64_t best = INT64_MAX;
    for (int v0 = 0; v0 < h; v0++)
      for (int u0 = 0; u0 < w; u0++) {
        int64_t d = 0;
        for (int j = 0; j < 25; j++)
          for (int c = 0; c < channels; c++) {
            int u = (u0 + j % 5 - 2 + w) % w, v = (v0 + j / 5 - 2 + h) % h;
            int t = (int)q[(size_t)k * dim + j * channels + c] - pix[(u + w * v) * channels + c];
            d += t * t;
          }
        if (d < best) best = d;
      }
    wrong += rms[k] != sqrt((double)best / dim);
    exact += best == 0;
  }
  CHECK(wrong == 0, "%d of %d nearest distances differ from brute force (%d channels)", wrong,
        count, channels);
  CHECK(exact > 0, "no query found its own neighbourhood (the zero-noise cases)");
  free(pix), free(q), free(rms);
}

/* ---- axis mapping -----------------------------------------------------------------------------
 */

static void test_slice_mapping(void) {
  const int nx = 7, ny = 9, nz = 11;
  uint8_t *vox = malloc((size_t)nx * ny * nz * 3), *sl = malloc(11 * 11 * 3);
  if (!vox || !sl) {
    CHECK(0, "out of memory");
    free(vox);
    free(sl);
    return;
  }
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        uint8_t *c = vox + ((size_t)x + nx * ((size_t)y + ny * z)) * 3;
        c[0] = (uint8_t)x, c[1] = (uint8_t)y, c[2] = (uint8_t)z;
      }
  sm_volume v = {vox, nx, ny, nz, 3};
  /* docs/solid.md: E_x u = +y, v = +z; E_y u = +z, v = +x; E_z u = +x, v = +y */
  const int want_w[3] = {ny, nz, nx}, want_h[3] = {nz, nx, ny};
  size_t bad = 0;
  for (int e = 0; e < 3; e++) {
    int w = 0, h = 0;
    CHECK_SM(sm_volume_slice(&v, e, 4, sl, &w, &h));
    CHECK(w == want_w[e] && h == want_h[e], "orientation %d: %dx%d", e, w, h);
    for (int vv = 0; vv < h; vv++)
      for (int u = 0; u < w; u++) {
        const uint8_t *c = sl + ((size_t)u + (size_t)w * vv) * 3;
        int x = e == 0   ? 4
                : e == 1 ? vv
                         : u,
            y = e == 0   ? u
                : e == 1 ? 4
                         : vv,
            z = e == 0   ? vv
                : e == 1 ? u
                         : 4;
        bad += c[0] != x || c[1] != y || c[2] != z;
      }
  }
  CHECK(bad == 0, "%zu slice pixels off the stated mapping", bad);
  free(vox);
  free(sl);
}

/* A volume varying only along z: autocovariance structure along z only, equal to E_x's v and
 * E_y's u curves; the measure against its own slices finds every neighbourhood (distance 0),
 * and against transposed exemplars it does not. */
static void test_z_only(void) {
  const int n = 32, period = 8;
  uint8_t *vox = malloc(voxels(n)), *pix = malloc(3 * (size_t)n * n), *tr = malloc((size_t)n * n);
  if (!vox || !pix || !tr) {
    CHECK(0, "out of memory");
    free(vox), free(pix), free(tr);
    return;
  }
  for (size_t i = 0; i < voxels(n); i++) {
    int z = (int)(i / ((size_t)n * n));
    vox[i] = (uint8_t)lround(128 + 90 * cos(2 * M_PI * z / period));
  }
  sm_volume v = {vox, n, n, n, 1};
  double ax[12], ay[12], az[12], exv[12], eyu[12], ezu[12];
  CHECK_SM(sm_volume_acf(&v, 0, 12, ax));
  CHECK_SM(sm_volume_acf(&v, 1, 12, ay));
  CHECK_SM(sm_volume_acf(&v, 2, 12, az));
  sm_image ex[3];
  middle_slices(&v, pix, ex);
  CHECK_SM(sm_image_acf(&ex[0], 1, 12, exv));
  CHECK_SM(sm_image_acf(&ex[1], 0, 12, eyu));
  CHECK_SM(sm_image_acf(&ex[2], 0, 12, ezu));
  double worst_xy = 0, worst_slice = 0, z_min = 1, flat_z = 0;
  for (int k = 0; k < 12; k++) {
    worst_xy = fmax(worst_xy, fmax(fabs(ax[k] - 1), fabs(ay[k] - 1)));
    worst_slice = fmax(worst_slice, fmax(fabs(exv[k] - az[k]), fabs(eyu[k] - az[k])));
    z_min = fmin(z_min, az[k]);
    flat_z = fmax(flat_z, fabs(ezu[k]));
  }
  /* constant lines along x and y: fully correlated at every lag */
  CHECK(worst_xy < 1e-12, "acf along x/y departs from 1 by %g", worst_xy);
  CHECK(z_min < -0.5, "acf along z should swing negative at half a period: min %.3f", z_min);
  CHECK(fabs(az[period - 1] - 1) < 0.25 && az[period / 2 - 1] < -0.5, "lag 8 %.3f, lag 4 %.3f",
        az[period - 1], az[period / 2 - 1]);
  CHECK(worst_slice < 1e-12, "E_x v / E_y u curves differ from the volume's z by %g", worst_slice);
  CHECK(flat_z == 0.0, "E_z (z = const) is constant: acf 0 by convention, got %g", flat_z);

  sm_params p = quick_params();
  sm_figures f;
  CHECK_SM(sm_measure(&v, ex, &p, &f));
  /* E_x and E_y neighbourhoods occur in every slice of theirs; E_z (one constant level) is
   * found in the volume, but the other z slices hold other levels */
  CHECK(f.s2e[0] == 0.0 && f.s2e[1] == 0.0 && f.exemplar_to_slice == 0.0, "s2e %g %g, e2s %g",
        f.s2e[0], f.s2e[1], f.exemplar_to_slice);
  CHECK(f.s2e[2] > 10, "E_z s2e %g", f.s2e[2]);
  /* slices against slices: every slice of an orientation has the same curve as its exemplar */
  CHECK(f.acf_error[0] < 1e-12 && f.acf_error[1] < 1e-12 && f.acf_error[2] < 1e-12,
        "acf errors %g %g %g", f.acf_error[0], f.acf_error[1], f.acf_error[2]);
  /* E_x transposed: its stripes now run the wrong way */
  for (int vv = 0; vv < n; vv++)
    for (int u = 0; u < n; u++)
      tr[u + n * vv] = ex[0].pix[vv + n * u];
  sm_image bad[3] = {{tr, n, n, 1}, ex[1], ex[2]};
  sm_figures g;
  CHECK_SM(sm_measure(&v, bad, &p, &g));
  CHECK(g.s2e[0] > 10 && g.e2s[0] > 10 && g.s2e[1] == 0.0,
        "transposed E_x: s2e %.2f e2s %.2f (E_y s2e %.2f)", g.s2e[0], g.e2s[0], g.s2e[1]);
  CHECK(g.acf_error[2] > 0.2 && g.acf_error[1] > 0.2, "transposed E_x acf errors y %.3f z %.3f",
        g.acf_error[1], g.acf_error[2]);
  free(vox), free(pix), free(tr);
}

/* ---- flat and i.i.d. volumes against a consistent solid ------------------------------------ */

static void fill_flat(const sm_image ex[3], int n, int channels, uint8_t *vox) {
  for (int c = 0; c < channels; c++) {
    double sum = 0;
    size_t cnt = 0;
    for (int e = 0; e < 3; e++)
      for (size_t i = 0; i < (size_t)ex[e].w * ex[e].h; i++, cnt++)
        sum += ex[e].pix[i * channels + c];
    uint8_t m = (uint8_t)lround(sum / (double)cnt);
    for (size_t i = 0; i < voxels(n); i++)
      vox[i * channels + c] = m;
  }
}

static void fill_iid(const sm_image ex[3], int n, int channels, uint64_t seed, uint8_t *vox) {
  for (size_t i = 0; i < voxels(n); i++) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    const sm_image *im = &ex[(seed >> 60) % 3];
    size_t px = (seed >> 20) % ((size_t)im->w * im->h);
    memcpy(vox + i * channels, im->pix + px * channels, (size_t)channels);
  }
}

static void test_flat_and_iid(sm_truth_kind kind, int channels) {
  const int n = 32;
  uint8_t *truth = malloc(voxels(n) * channels), *other = malloc(voxels(n) * channels);
  uint8_t *pix = malloc(3 * (size_t)n * n * channels);
  if (!truth || !other || !pix) {
    CHECK(0, "out of memory");
    free(truth), free(other), free(pix);
    return;
  }
  const char *name = sm_truth_name(kind);
  CHECK_SM(sm_truth_generate(kind, n, channels, 3, truth));
  sm_volume tv = {truth, n, n, n, channels}, ov = {other, n, n, n, channels};
  sm_image ex[3];
  middle_slices(&tv, pix, ex);
  sm_params p = quick_params();
  sm_figures ft, ff, fi;
  CHECK_SM(sm_measure(&tv, ex, &p, &ft));
  fill_flat(ex, n, channels, other);
  CHECK_SM(sm_measure(&ov, ex, &p, &ff));
  CHECK(ff.contrast == 0.0, "%s: flat contrast %g", name, ff.contrast);
  CHECK(ft.contrast > 0.8 && ft.contrast < 1.25, "%s: truth contrast %.3f", name, ft.contrast);
  CHECK(ff.exemplar_to_slice > 3 * ft.exemplar_to_slice + 5, "%s: coverage flat %.2f truth %.2f",
        name, ff.exemplar_to_slice, ft.exemplar_to_slice);
  CHECK(ff.two_sided > ft.two_sided, "%s: two-sided flat %.2f truth %.2f", name, ff.two_sided,
        ft.two_sided);
  CHECK(ff.w1 > 3 * ft.w1 + 5, "%s: W1 flat %.2f truth %.2f", name, ff.w1, ft.w1);
  CHECK(ff.spectrum_error_mean > ft.spectrum_error_mean, "%s: spectrum flat %.3f truth %.3f", name,
        ff.spectrum_error_mean, ft.spectrum_error_mean);

  fill_iid(ex, n, channels, 11, other);
  CHECK_SM(sm_measure(&ov, ex, &p, &fi));
  CHECK(fi.exemplar_to_slice > 2 * ft.exemplar_to_slice + 5, "%s: coverage iid %.2f truth %.2f",
        name, fi.exemplar_to_slice, ft.exemplar_to_slice);
  CHECK(fi.slice_to_exemplar > ft.slice_to_exemplar, "%s: s2e iid %.2f truth %.2f", name,
        fi.slice_to_exemplar, ft.slice_to_exemplar);
  CHECK(fi.acf_error_mean > 2 * ft.acf_error_mean, "%s: acf iid %.3f truth %.3f", name,
        fi.acf_error_mean, ft.acf_error_mean);
  CHECK(fi.spectrum_error_mean > ft.spectrum_error_mean, "%s: spectrum iid %.3f truth %.3f", name,
        fi.spectrum_error_mean, ft.spectrum_error_mean);
  /* the i.i.d. volume keeps the colours: W1 and contrast cannot tell it from the truth */
  CHECK(fi.w1 < 3 && fi.contrast > 0.8, "%s: iid W1 %.2f contrast %.3f", name, fi.w1, fi.contrast);
  printf("%s/%dch n=%d: truth s2e %.2f e2s %.2f W1 %.2f acf %.3f contrast %.3f spec %.3f | "
         "flat e2s %.2f W1 %.2f | iid e2s %.2f acf %.3f\n",
         name, channels, n, ft.slice_to_exemplar, ft.exemplar_to_slice, ft.w1, ft.acf_error_mean,
         ft.contrast, ft.spectrum_error_mean, ff.exemplar_to_slice, ff.w1, fi.exemplar_to_slice,
         fi.acf_error_mean);
  free(truth), free(other), free(pix);
}

/* ---- ground truth against its own slices ------------------------------------------------------
 */

static double image_bright(const sm_image *im) {
  size_t above = 0, n = (size_t)im->w * im->h;
  for (size_t i = 0; i < n; i++) {
    const uint8_t *c = im->pix + i * im->channels;
    double l = im->channels == 1 ? c[0] : (c[0] + c[1] + c[2]) / 3.0;
    above += l > SM_TRUTH_THRESHOLD;
  }
  return (double)above / (double)n;
}

/* Shuffles the voxels (same histogram, no structure). */
static void shuffle(uint8_t *vox, size_t n, int channels, uint64_t seed) {
  for (size_t i = n - 1; i > 0; i--) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    size_t j = (seed >> 16) % (i + 1);
    for (int c = 0; c < channels; c++) {
      uint8_t t = vox[i * channels + c];
      vox[i * channels + c] = vox[j * channels + c];
      vox[j * channels + c] = t;
    }
  }
}

static void test_truth(sm_truth_kind kind, int n, int channels) {
  uint8_t *truth = malloc(voxels(n) * channels), *pix = malloc(3 * (size_t)n * n * channels);
  uint8_t *copy = malloc(voxels(n) * channels);
  if (!truth || !pix || !copy) {
    CHECK(0, "out of memory");
    free(truth), free(pix), free(copy);
    return;
  }
  const char *name = sm_truth_name(kind);
  CHECK_SM(sm_truth_generate(kind, n, channels, 5, truth));
  sm_volume tv = {truth, n, n, n, channels};
  sm_truth_stats ts;
  CHECK_SM(sm_truth_statistics(&tv, 12, &ts));
  sm_image ex[3];
  middle_slices(&tv, pix, ex);
  /* every slice of an isotropic solid, and those containing the layering axis z of the layered
   * one (E_x, E_y), holds the solid's bright fraction to within a few % (the slice spread is
   * ~0.03 for balls and veins); a z slice of the layered solid lies in one layer */
  double worst_bright = 0;
  for (int e = 0; e < (kind == SM_TRUTH_LAYERED ? 2 : 3); e++)
    worst_bright = fmax(worst_bright, fabs(image_bright(&ex[e]) - ts.bright));
  /* 3 standard deviations of the slices' own spread; the layered solid's spread includes its z
   * slices, so its x and y slices get a fixed few % */
  double tol = kind == SM_TRUTH_LAYERED ? 0.05 : 3 * ts.slice_bright_spread;
  CHECK(worst_bright <= tol, "%s: a middle slice's bright fraction is %.3f from the volume's %.3f",
        name, worst_bright, ts.bright);
  if (kind != SM_TRUTH_LAYERED)
    CHECK(ts.slice_bright_spread < 0.05, "%s: slice bright spread %.3f", name,
          ts.slice_bright_spread);
  sm_params p = quick_params();
  sm_figures f;
  CHECK_SM(sm_measure(&tv, ex, &p, &f));
  /* an exemplar slice misses the mean slice curve by the slice variation in RMS over slices (its
   * definition), so over five slice indices the RMS of the acf error is about the variation; one
   * slice alone may miss by 2x and more (a vein along the axis raises every lag at once) */
  double sq[3] = {f.acf_error[0] * f.acf_error[0], f.acf_error[1] * f.acf_error[1],
                  f.acf_error[2] * f.acf_error[2]};
  sm_params few = p;
  few.s2e_samples = few.coverage_samples = 20;
  for (int i = 1; i < 8; i += 2) {
    sm_image exi[3];
    sm_figures fi;
    CHECK_SM(sm_volume_exemplars(&tv, i * n / 8, pix, exi));
    CHECK_SM(sm_measure(&tv, exi, &few, &fi));
    for (int a = 0; a < 3; a++)
      sq[a] += fi.acf_error[a] * fi.acf_error[a];
  }
  double rms_err[3];
  for (int a = 0; a < 3; a++) {
    rms_err[a] = sqrt(sq[a] / 5);
    CHECK(rms_err[a] <= 1.5 * ts.slice_variation[a],
          "%s axis %d: RMS acf error against five slices %.4f, slice-to-slice variation %.4f", name,
          a, rms_err[a], ts.slice_variation[a]);
  }
  middle_slices(&tv, pix, ex); /* back to the middle slices */
  /* itself: exact; shuffled: same colours (bright ratio 1, W1 0) but no structure */
  sm_truth_compare c;
  CHECK_SM(sm_compare_truth(&tv, &tv, 12, &c));
  CHECK(c.bright_ratio == 1.0 && c.w1 == 0.0 && c.contrast == 1.0);
  CHECK(c.acf_error[0] == 0.0 && c.acf_error[1] == 0.0 && c.acf_error[2] == 0.0);
  /* another solid of the same kind (other seed) is as right as the truth: it meets issue 26's
   * targets (bright fraction within 10 %, acf error within 1.5x the slice variation). At 64^3;
   * at 32^3 the slices of one solid share too few features (16-voxel noise cells) and other
   * seeds miss by up to 2.3x */
  CHECK_SM(sm_truth_generate(kind, n, channels, 6, copy));
  sm_volume other = {copy, n, n, n, channels};
  CHECK_SM(sm_compare_truth(&other, &tv, 12, &c));
  CHECK(fabs(c.bright_ratio - 1) <= 0.1, "%s other seed: bright ratio %.3f", name, c.bright_ratio);
  for (int a = 0; a < 3; a++)
    CHECK(c.acf_ratio[a] <= 1.5, "%s other seed axis %d: acf error %.2f x the slice variation",
          name, a, c.acf_ratio[a]);
  printf("%s other seed: bright ratio %.3f, acf ratio %.2f %.2f %.2f\n", name, c.bright_ratio,
         c.acf_ratio[0], c.acf_ratio[1], c.acf_ratio[2]);
  memcpy(copy, truth, voxels(n) * channels);
  shuffle(copy, voxels(n), channels, 9);
  sm_volume sv = {copy, n, n, n, channels};
  CHECK_SM(sm_compare_truth(&sv, &tv, 12, &c));
  CHECK(c.bright_ratio == 1.0 && c.w1 == 0.0, "%s shuffled: bright ratio %.17g W1 %g", name,
        c.bright_ratio, c.w1);
  for (int a = 0; a < 3; a++)
    CHECK(c.acf_ratio[a] > 1.5, "%s shuffled axis %d: acf error only %.2f x the slice variation",
          name, a, c.acf_ratio[a]);
  printf("%s/%dch n=%d: bright %.3f (slice spread %.3f, middle slices within %.3f) std %.1f; "
         "slice variation x %.4f y %.4f z %.4f; own-slice acf error (RMS of 5) %.4f %.4f %.4f; "
         "acf(1) %.3f %.3f %.3f\n",
         name, channels, n, ts.bright, ts.slice_bright_spread, worst_bright, ts.std,
         ts.slice_variation[0], ts.slice_variation[1], ts.slice_variation[2], rms_err[0],
         rms_err[1], rms_err[2], ts.acf[0][0], ts.acf[1][0], ts.acf[2][0]);
  free(truth), free(pix), free(copy);
}

/* Layered: structure along z only; E_z nearly uniform. */
static void test_layered_axes(void) {
  const int n = 32;
  uint8_t *vox = malloc(voxels(n));
  if (!vox) {
    CHECK(0, "out of memory");
    return;
  }
  CHECK_SM(sm_truth_generate(SM_TRUTH_LAYERED, n, 1, 2, vox));
  sm_volume v = {vox, n, n, n, 1};
  double ax[8], az[8];
  CHECK_SM(sm_volume_acf(&v, 0, 8, ax));
  CHECK_SM(sm_volume_acf(&v, 2, 8, az));
  /* period 8 voxels along z: lag 4 anticorrelated, lag 8 correlated again; x decays slowly */
  CHECK(az[3] < -0.3 && az[7] > 0.3, "layered z acf: lag 4 %.3f, lag 8 %.3f", az[3], az[7]);
  CHECK(ax[1] > 0.3, "layered x acf lag 2 %.3f", ax[1]);
  double sd = 0;
  uint8_t *sl = malloc((size_t)n * n);
  if (sl) {
    CHECK_SM(sm_volume_slice(&v, 2, n / 2, sl, NULL, NULL));
    sm_volume one = {sl, n, n, 1, 1}; /* not a valid volume (nz 1): stats by hand */
    double s = 0, ss = 0;
    for (int i = 0; i < n * n; i++)
      s += sl[i], ss += (double)sl[i] * sl[i];
    sd = sqrt(ss / (n * n) - (s / (n * n)) * (s / (n * n)));
    (void)one;
  }
  double vstd = 0;
  CHECK_SM(sm_volume_lum_stats(&v, 125, &vstd, NULL));
  CHECK(sd < 0.6 * vstd, "layered E_z std %.1f against the volume's %.1f", sd, vstd);
  free(sl);
  free(vox);
}

/* ---- determinism and bad arguments ---------------------------------------------------------- */

static void test_determinism(void) {
  const int n = 32;
  uint8_t *a = malloc(voxels(n) * 3), *b = malloc(voxels(n) * 3), *pix = malloc(3 * n * n * 3);
  if (!a || !b || !pix) {
    CHECK(0, "out of memory");
    free(a), free(b), free(pix);
    return;
  }
  for (int k = 0; k < 3; k++) {
    CHECK_SM(sm_truth_generate((sm_truth_kind)k, n, 3, 17, a));
    CHECK_SM(sm_truth_generate((sm_truth_kind)k, n, 3, 17, b));
    CHECK(memcmp(a, b, voxels(n) * 3) == 0, "%s: same seed, different bytes", sm_truth_name(k));
    CHECK_SM(sm_truth_generate((sm_truth_kind)k, n, 3, 18, b));
    CHECK(memcmp(a, b, voxels(n) * 3) != 0, "%s: seed ignored", sm_truth_name(k));
  }
  sm_volume v = {a, n, n, n, 3};
  sm_image ex[3];
  middle_slices(&v, pix, ex);
  fill_iid(ex, n, 3, 4, b); /* a volume that is not its exemplars' source */
  sm_volume w = {b, n, n, n, 3};
  sm_params p = quick_params();
  sm_figures f1, f2, f3;
  CHECK_SM(sm_measure(&w, ex, &p, &f1));
  CHECK_SM(sm_measure(&w, ex, &p, &f2));
  CHECK(memcmp(&f1, &f2, sizeof f1) == 0, "same seed, different figures");
  p.seed = 2;
  CHECK_SM(sm_measure(&w, ex, &p, &f3));
  CHECK(f3.slice_to_exemplar != f1.slice_to_exemplar, "measure seed ignored");
  free(a), free(b), free(pix);
}

static void test_bad_arguments(void) {
  uint8_t buf[8 * 8 * 8 * 3] = {0};
  sm_volume v = {buf, 8, 8, 8, 3};
  sm_image ex[3] = {{buf, 8, 8, 3}, {buf, 8, 8, 3}, {buf, 8, 8, 3}};
  sm_params p;
  sm_params_defaults(&p);
  sm_figures f;
  CHECK_SM(sm_measure(&v, ex, &p, &f)); /* the smallest valid case works */
#define CHECK_REFUSED(expr)                                                                        \
  CHECK((expr) == -1 && sm_last_error()[0] != '\0', "%s was accepted", #expr)
  sm_volume bad = v;
  bad.channels = 2;
  CHECK_REFUSED(sm_measure(&bad, ex, &p, &f));
  bad = v;
  bad.nz = 4;
  CHECK_REFUSED(sm_measure(&bad, ex, &p, &f));
  bad = v;
  bad.vox = NULL;
  CHECK_REFUSED(sm_measure(&bad, ex, &p, &f));
  CHECK_REFUSED(sm_measure(NULL, ex, &p, &f));
  CHECK_REFUSED(sm_measure(&v, NULL, &p, &f));
  CHECK_REFUSED(sm_measure(&v, ex, NULL, &f));
  CHECK_REFUSED(sm_measure(&v, ex, &p, NULL));
  sm_image grey[3] = {{buf, 8, 8, 1}, ex[1], ex[2]};
  CHECK_REFUSED(sm_measure(&v, grey, &p, &f));
  sm_image small[3] = {ex[0], {buf, 3, 8, 3}, ex[2]};
  CHECK_REFUSED(sm_measure(&v, small, &p, &f));
  sm_params q = p;
  q.coverage_slice_step = 0;
  CHECK_REFUSED(sm_measure(&v, ex, &q, &f));
  double acf[8];
  CHECK_REFUSED(sm_volume_acf(&v, 3, 2, acf));
  CHECK_REFUSED(sm_volume_acf(&v, 0, 8, acf));
  CHECK_REFUSED(sm_image_acf(&ex[0], 2, 2, acf));
  CHECK_REFUSED(sm_volume_slice(&v, 0, 8, buf, NULL, NULL));
  CHECK_REFUSED(sm_volume_slice(&v, -1, 0, buf, NULL, NULL));
  CHECK_REFUSED(sm_truth_generate(SM_TRUTH_BALLS, 8, 1, 1, buf));
  CHECK_REFUSED(sm_truth_generate(SM_TRUTH_LAYERED, 24, 1, 1, buf));
  CHECK_REFUSED(sm_truth_generate(SM_TRUTH_BALLS, 16, 2, 1, buf));
  CHECK_REFUSED(sm_truth_generate((sm_truth_kind)7, 16, 1, 1, buf));
  CHECK_REFUSED(sm_truth_generate(SM_TRUTH_VEINED, 16, 1, 1, NULL));
  sm_truth_stats ts;
  CHECK_REFUSED(sm_truth_statistics(&v, 0, &ts));
  sm_volume grey_v = {buf, 8, 8, 8, 1};
  sm_truth_compare c;
  CHECK_REFUSED(sm_compare_truth(&grey_v, &v, 12, &c));
#undef CHECK_REFUSED
}

int main(void) {
  test_w1();
  test_contrast_exact();
  test_nearest(1);
  test_nearest(3);
  test_slice_mapping();
  test_z_only();
  test_layered_axes();
  test_flat_and_iid(SM_TRUTH_LAYERED, 1);
  test_flat_and_iid(SM_TRUTH_BALLS, 3);
  test_flat_and_iid(SM_TRUTH_VEINED, 1);
  test_truth(SM_TRUTH_BALLS, 64, 1);
  test_truth(SM_TRUTH_LAYERED, 64, 3);
  test_truth(SM_TRUTH_VEINED, 64, 1);
  test_determinism();
  test_bad_arguments();
  return check_finish("test_solid_measure");
}
