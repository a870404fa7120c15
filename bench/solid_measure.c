/* Solid texture quality figures and ground-truth solids: see solid_measure.h for the conventions.
 * Nearest-neighbour searches are exact: neighbourhoods are sorted by the sum of their components
 * and a query walks outward from its own sum, stopping once (sum difference)^2 / dim reaches the
 * best squared distance (Cauchy-Schwarz makes that a lower bound), with partial-distance early
 * exit per neighbourhood row. Identical neighbourhoods are stored once, so a flat volume's
 * coverage set is one entry. Distances are integer sums of squares: bit-for-bit deterministic. */
#include "solid_measure.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NB 5 /* neighbourhood side */
#define NB_R 2

static char last_error[256];

const char *sm_last_error(void) { return last_error; }

static int fail(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(last_error, sizeof last_error, fmt, ap);
  va_end(ap);
  return -1;
}

void sm_params_defaults(sm_params *p) {
  p->s2e_samples = 1000;
  p->coverage_samples = 300;
  p->coverage_slice_step = 4;
  p->max_lag = 12;
  p->seed = 1;
}

/* ---- small helpers ----------------------------------------------------------------------------
 */

static uint64_t splitmix(uint64_t *s) {
  uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static int rand_below(uint64_t *s, int n) { return (int)(splitmix(s) % (uint64_t)n); }

static double rand_unit(uint64_t *s) { return (double)(splitmix(s) >> 11) * 0x1.0p-53; }

static int axis_size(const sm_volume *v, int a) { return a == 0 ? v->nx : a == 1 ? v->ny : v->nz; }

static size_t voxel_index(const sm_volume *v, const int p[3]) {
  return (size_t)p[0] + (size_t)v->nx * ((size_t)p[1] + (size_t)v->ny * (size_t)p[2]);
}

static int check_volume(const sm_volume *v, const char *what) {
  if (!v || !v->vox) return fail("%s: no volume", what);
  if (v->channels != 1 && v->channels != 3)
    return fail("%s: %d channels (1 or 3 wanted)", what, v->channels);
  if (v->nx < NB || v->ny < NB || v->nz < NB)
    return fail("%s: volume %dx%dx%d smaller than %d on a side", what, v->nx, v->ny, v->nz, NB);
  return 0;
}

static int check_image(const sm_image *im, int channels, const char *what) {
  if (!im || !im->pix) return fail("%s: no image", what);
  if (im->channels != channels)
    return fail("%s: %d channels, the volume has %d", what, im->channels, channels);
  if (im->w < NB || im->h < NB)
    return fail("%s: image %dx%d smaller than %d on a side", what, im->w, im->h, NB);
  return 0;
}

/* Internally luminance is kept as three times the channel mean, an integer, so sums are exact
 * and a constant volume has exactly zero deviation; LUM_SCALE converts back to 8-bit levels. */
#define LUM_SCALE 3.0

/* ---- exact nearest-neighbour set --------------------------------------------------------------
 */

typedef struct {
  uint8_t *vec; /* n x dim, sorted by key then bytes, duplicates removed */
  int32_t *key; /* component sums */
  size_t n, cap;
  int dim;
} nnset;

static int nnset_init(nnset *s, size_t cap, int dim) {
  s->vec = malloc(cap * (size_t)dim);
  s->key = malloc(cap * sizeof *s->key);
  s->n = 0;
  s->cap = cap;
  s->dim = dim;
  if (!s->vec || !s->key) {
    free(s->vec);
    free(s->key);
    s->vec = NULL;
    s->key = NULL;
    return fail("out of memory for %zu neighbourhoods", cap);
  }
  return 0;
}

static void nnset_free(nnset *s) {
  free(s->vec);
  free(s->key);
  s->vec = NULL;
  s->key = NULL;
}

static int32_t vec_key(const uint8_t *v, int dim) {
  int32_t k = 0;
  for (int i = 0; i < dim; i++)
    k += v[i];
  return k;
}

static uint8_t *nnset_push(nnset *s) { return s->vec + s->n++ * (size_t)s->dim; }

/* Order by key (s->key holds the keys of the unsorted entries), then bytes. */
static int entry_cmp(const nnset *s, size_t a, size_t b) {
  if (s->key[a] != s->key[b]) return s->key[a] < s->key[b] ? -1 : 1;
  return memcmp(s->vec + a * (size_t)s->dim, s->vec + b * (size_t)s->dim, (size_t)s->dim);
}

/* Bottom-up merge sort of an index array (deterministic, no global comparator context). */
static int sort_indices(const nnset *s, size_t *idx) {
  size_t n = s->n;
  size_t *tmp = malloc((n ? n : 1) * sizeof *tmp);
  if (!tmp) return fail("out of memory sorting %zu neighbourhoods", n);
  for (size_t i = 0; i < n; i++)
    idx[i] = i;
  for (size_t width = 1; width < n; width *= 2) {
    for (size_t lo = 0; lo < n; lo += 2 * width) {
      size_t mid = lo + width < n ? lo + width : n, hi = lo + 2 * width < n ? lo + 2 * width : n;
      size_t i = lo, j = mid, k = lo;
      while (i < mid && j < hi)
        tmp[k++] = entry_cmp(s, idx[j], idx[i]) < 0 ? idx[j++] : idx[i++];
      while (i < mid)
        tmp[k++] = idx[i++];
      while (j < hi)
        tmp[k++] = idx[j++];
    }
    memcpy(idx, tmp, n * sizeof *idx);
  }
  free(tmp);
  return 0;
}

/* Sorts the pushed entries by key and removes duplicates. */
static int nnset_finish(nnset *s) {
  size_t n = s->n, dim = (size_t)s->dim;
  size_t *idx = malloc((n ? n : 1) * sizeof *idx);
  uint8_t *sorted = malloc((n ? n : 1) * dim);
  int32_t *keys = malloc((n ? n : 1) * sizeof *keys);
  int st = idx && sorted && keys ? 0 : fail("out of memory sorting %zu neighbourhoods", n);
  for (size_t i = 0; i < n && !st; i++)
    s->key[i] = vec_key(s->vec + i * dim, s->dim);
  if (!st) st = sort_indices(s, idx);
  size_t m = 0;
  for (size_t i = 0; i < n && !st; i++) {
    const uint8_t *v = s->vec + idx[i] * dim;
    if (m > 0 && keys[m - 1] == s->key[idx[i]] && memcmp(sorted + (m - 1) * dim, v, dim) == 0)
      continue;
    memcpy(sorted + m * dim, v, dim);
    keys[m++] = s->key[idx[i]];
  }
  free(idx);
  if (st) {
    free(sorted);
    free(keys);
    return -1;
  }
  free(s->vec);
  free(s->key);
  s->vec = sorted;
  s->key = keys;
  s->n = m;
  return 0;
}

/* Squared distance, abandoned (returning a value >= best) once a row's partial sum reaches it. */
static int64_t ssd_bounded(const uint8_t *a, const uint8_t *b, int dim, int row, int64_t best) {
  int64_t d = 0;
  for (int i = 0; i < dim; i += row) {
    for (int j = i; j < i + row; j++) {
      int t = (int)a[j] - (int)b[j];
      d += t * t;
    }
    if (d >= best) return d;
  }
  return d;
}

/* Smallest squared distance from q to the set (exact). */
static int64_t nnset_nearest(const nnset *s, const uint8_t *q, int row) {
  int32_t kq = vec_key(q, s->dim);
  size_t lo = 0, hi = s->n; /* first key >= kq */
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (s->key[mid] < kq)
      lo = mid + 1;
    else
      hi = mid;
  }
  int64_t best = INT64_MAX;
  size_t up = lo, down = lo; /* next candidates: up, down - 1 */
  while (up < s->n || down > 0) {
    int64_t gu = up < s->n ? (int64_t)s->key[up] - kq : INT64_MAX;
    int64_t gd = down > 0 ? (int64_t)kq - s->key[down - 1] : INT64_MAX;
    int take_up = gu <= gd;
    int64_t gap = take_up ? gu : gd;
    if (best < INT64_MAX && gap * gap >= best * s->dim) break; /* none further out is nearer */
    size_t i = take_up ? up++ : --down;
    int64_t d = ssd_bounded(q, s->vec + i * (size_t)s->dim, s->dim, row, best);
    if (d < best) best = d;
    if (best == 0) break;
  }
  return best;
}

static double rms_of_ssd(int64_t ssd, int dim) { return sqrt((double)ssd / dim); }

/* ---- neighbourhoods ------------------------------------------------------------------------ */

/* 5x5 neighbourhood of exemplar pixel (u, v), toroidal, rows along u. */
static void image_neighbourhood(const sm_image *im, int u, int v, uint8_t *out) {
  int c = im->channels;
  for (int dv = -NB_R; dv <= NB_R; dv++)
    for (int du = -NB_R; du <= NB_R; du++) {
      int uu = ((u + du) % im->w + im->w) % im->w, vv = ((v + dv) % im->h + im->h) % im->h;
      memcpy(out, im->pix + ((size_t)uu + (size_t)im->w * (size_t)vv) * (size_t)c, (size_t)c);
      out += c;
    }
}

/* 5x5 neighbourhood of voxel p in orientation e (u axis (e+1)%3, v axis (e+2)%3), same layout
 * as image_neighbourhood; p must be at least 2 from the volume's faces along u and v. */
static void volume_neighbourhood(const sm_volume *vol, int e, const int p[3], uint8_t *out) {
  int c = vol->channels, au = (e + 1) % 3, av = (e + 2) % 3;
  int q[3] = {p[0], p[1], p[2]};
  for (int dv = -NB_R; dv <= NB_R; dv++)
    for (int du = -NB_R; du <= NB_R; du++) {
      q[au] = p[au] + du;
      q[av] = p[av] + dv;
      memcpy(out, vol->vox + voxel_index(vol, q) * (size_t)c, (size_t)c);
      out += c;
    }
}

static int exemplar_set(const sm_image *im, nnset *s) {
  int dim = NB * NB * im->channels;
  if (nnset_init(s, (size_t)im->w * (size_t)im->h, dim)) return -1;
  for (int v = 0; v < im->h; v++)
    for (int u = 0; u < im->w; u++)
      image_neighbourhood(im, u, v, nnset_push(s));
  if (nnset_finish(s)) {
    nnset_free(s);
    return -1;
  }
  return 0;
}

int sm_image_nearest(const sm_image *im, const uint8_t *queries, int count, double *rms) {
  if (!im || check_image(im, im->channels, "sm_image_nearest")) return -1;
  if (im->channels != 1 && im->channels != 3)
    return fail("sm_image_nearest: %d channels (1 or 3 wanted)", im->channels);
  if (!queries || !rms || count < 0) return fail("sm_image_nearest: no queries or output");
  nnset ex;
  if (exemplar_set(im, &ex)) return -1;
  for (int i = 0; i < count; i++)
    rms[i] =
        rms_of_ssd(nnset_nearest(&ex, queries + (size_t)i * ex.dim, NB * im->channels), ex.dim);
  nnset_free(&ex);
  return 0;
}

/* Every step-th slice of orientation e, every interior in-plane position. */
static int coverage_set(const sm_volume *vol, int e, int step, nnset *s) {
  int au = (e + 1) % 3, av = (e + 2) % 3;
  int nn = axis_size(vol, e), nu = axis_size(vol, au), nv = axis_size(vol, av);
  size_t slices = (size_t)((nn + step - 1) / step);
  size_t cap = slices * (size_t)(nu - 2 * NB_R) * (size_t)(nv - 2 * NB_R);
  if (nnset_init(s, cap, NB * NB * vol->channels)) return -1;
  int p[3];
  for (p[e] = 0; p[e] < nn; p[e] += step)
    for (p[av] = NB_R; p[av] < nv - NB_R; p[av]++)
      for (p[au] = NB_R; p[au] < nu - NB_R; p[au]++)
        volume_neighbourhood(vol, e, p, nnset_push(s));
  if (nnset_finish(s)) {
    nnset_free(s);
    return -1;
  }
  return 0;
}

static double slice_to_exemplar(const sm_volume *vol, int e, const nnset *ex, int samples,
                                uint64_t *rng, uint8_t *q) {
  int au = (e + 1) % 3, av = (e + 2) % 3, row = NB * vol->channels;
  double sum = 0.0;
  for (int i = 0; i < samples; i++) {
    int p[3];
    p[e] = rand_below(rng, axis_size(vol, e));
    p[au] = NB_R + rand_below(rng, axis_size(vol, au) - 2 * NB_R);
    p[av] = NB_R + rand_below(rng, axis_size(vol, av) - 2 * NB_R);
    volume_neighbourhood(vol, e, p, q);
    sum += rms_of_ssd(nnset_nearest(ex, q, row), ex->dim);
  }
  return sum / samples;
}

static double exemplar_to_slice(const sm_image *im, const nnset *cov, int samples, uint64_t *rng,
                                uint8_t *q) {
  int row = NB * im->channels;
  double sum = 0.0;
  for (int i = 0; i < samples; i++) {
    int u = NB_R + rand_below(rng, im->w - 2 * NB_R), v = NB_R + rand_below(rng, im->h - 2 * NB_R);
    image_neighbourhood(im, u, v, q);
    sum += rms_of_ssd(nnset_nearest(cov, q, row), cov->dim);
  }
  return sum / samples;
}

/* Both directions of the neighbourhood distance for orientation e. */
static int neighbourhood_figures(const sm_volume *vol, const sm_image *im, int e,
                                 const sm_params *p, uint64_t *rng, double *s2e, double *e2s) {
  nnset ex, cov;
  uint8_t q[NB * NB * 3];
  if (exemplar_set(im, &ex)) return -1;
  *s2e = slice_to_exemplar(vol, e, &ex, p->s2e_samples, rng, q);
  nnset_free(&ex);
  if (coverage_set(vol, e, p->coverage_slice_step, &cov)) return -1;
  *e2s = exemplar_to_slice(im, &cov, p->coverage_samples, rng, q);
  nnset_free(&cov);
  return 0;
}

/* ---- histograms and W1 ------------------------------------------------------------------------
 */

double sm_w1_hist(const uint64_t ha[256], const uint64_t hb[256]) {
  uint64_t na = 0, nb = 0;
  for (int l = 0; l < 256; l++) {
    na += ha[l];
    nb += hb[l];
  }
  if (na == 0 || nb == 0) return NAN;
  /* sum_l |CDF_a(l) - CDF_b(l)| with both CDFs scaled by the other's total: integers, exact */
  unsigned __int128 sum = 0;
  unsigned __int128 ca = 0, cb = 0;
  for (int l = 0; l < 255; l++) {
    ca += ha[l];
    cb += hb[l];
    unsigned __int128 x = ca * nb, y = cb * na;
    sum += x > y ? x - y : y - x;
  }
  return (double)sum / ((double)na * (double)nb);
}

static void histogram_add(const uint8_t *px, size_t n, int channels, int c, uint64_t h[256]) {
  for (size_t i = 0; i < n; i++)
    h[px[i * (size_t)channels + (size_t)c]]++;
}

static void colour_w1(const sm_volume *vol, const sm_image ex[3], sm_figures *out) {
  double sum = 0.0;
  for (int c = 0; c < 3; c++)
    out->w1_channel[c] = 0.0;
  for (int c = 0; c < vol->channels; c++) {
    uint64_t hv[256] = {0}, he[256] = {0};
    histogram_add(vol->vox, (size_t)vol->nx * vol->ny * vol->nz, vol->channels, c, hv);
    for (int e = 0; e < 3; e++)
      histogram_add(ex[e].pix, (size_t)ex[e].w * ex[e].h, ex[e].channels, c, he);
    out->w1_channel[c] = sm_w1_hist(hv, he);
    sum += out->w1_channel[c];
  }
  out->w1 = sum / vol->channels;
}

/* ---- autocovariance ---------------------------------------------------------------------------
 */

/* A set of parallel lines through a luminance grid: line j holds lum[offs[j] + k*step], k < len.
 * Autocovariance and spectra are taken over all lines of a set together. */
typedef struct {
  double *lum; /* luminance of every element of the grid */
  size_t *offs;
  size_t lines;
  size_t step;
  int len;
} line_set;

static void lines_acf(const line_set *ls, int lags, double *acf) {
  double mean = 0.0, var = 0.0;
  size_t n = ls->lines * (size_t)ls->len;
  for (size_t j = 0; j < ls->lines; j++)
    for (int k = 0; k < ls->len; k++)
      mean += ls->lum[ls->offs[j] + (size_t)k * ls->step];
  mean /= (double)n;
  for (size_t j = 0; j < ls->lines; j++)
    for (int k = 0; k < ls->len; k++) {
      double d = ls->lum[ls->offs[j] + (size_t)k * ls->step] - mean;
      var += d * d;
    }
  var /= (double)n;
  for (int lag = 1; lag <= lags; lag++) {
    double cov = 0.0;
    for (size_t j = 0; j < ls->lines; j++) {
      const double *l = ls->lum + ls->offs[j];
      for (int k = 0; k + lag < ls->len; k++)
        cov += (l[(size_t)k * ls->step] - mean) * (l[(size_t)(k + lag) * ls->step] - mean);
    }
    cov /= (double)(ls->lines * (size_t)(ls->len - lag));
    acf[lag - 1] = var > 1e-12 ? cov / var : 0.0; /* a constant has no structure: 0 */
  }
}

/* Luminance (x3, see LUM_SCALE) of n pixels or voxels of 1 or 3 channels. */
static double *luminance_of(const uint8_t *px, size_t n, int channels) {
  double *lum = malloc((n ? n : 1) * sizeof *lum);
  if (!lum) {
    fail("out of memory for %zu luminances", n);
    return NULL;
  }
  for (size_t i = 0; i < n; i++) {
    const uint8_t *c = px + i * (size_t)channels;
    lum[i] = channels == 1 ? 3 * c[0] : c[0] + c[1] + c[2];
  }
  return lum;
}

static double *volume_luminance(const sm_volume *v) {
  return luminance_of(v->vox, (size_t)v->nx * v->ny * v->nz, v->channels);
}

static double *image_luminance(const sm_image *im) {
  return luminance_of(im->pix, (size_t)im->w * im->h, im->channels);
}

static size_t axis_stride(const sm_volume *v, int a) {
  return a == 0 ? 1 : a == 1 ? (size_t)v->nx : (size_t)v->nx * v->ny;
}

/* The lines along axis a of the volume, optionally restricted to the slice p[e] = index
 * (e < 0: every line). */
static int volume_lines(const sm_volume *v, double *lum, int a, int e, int index, line_set *ls) {
  int b = (a + 1) % 3, c = (a + 2) % 3;
  int nb = axis_size(v, b), nc = axis_size(v, c);
  ls->offs = malloc((size_t)nb * nc * sizeof *ls->offs);
  if (!ls->offs) return fail("out of memory for line offsets");
  ls->lum = lum;
  ls->step = axis_stride(v, a);
  ls->len = axis_size(v, a);
  ls->lines = 0;
  int p[3] = {0, 0, 0};
  for (p[c] = 0; p[c] < nc; p[c]++)
    for (p[b] = 0; p[b] < nb; p[b]++)
      if (e < 0 || p[e] == index) ls->offs[ls->lines++] = voxel_index(v, p);
  return 0;
}

static int volume_axis_acf(const sm_volume *v, double *lum, int a, int lags, double *acf) {
  line_set ls;
  if (volume_lines(v, lum, a, -1, 0, &ls)) return -1;
  lines_acf(&ls, lags, acf);
  free(ls.offs);
  return 0;
}

static int image_dir_acf(const sm_image *im, double *lum, int dir, int lags, double *acf) {
  int nlines = dir == 0 ? im->h : im->w;
  line_set ls = {lum, malloc((size_t)nlines * sizeof(size_t)), (size_t)nlines,
                 dir == 0 ? 1 : (size_t)im->w, dir == 0 ? im->w : im->h};
  if (!ls.offs) return fail("out of memory for line offsets");
  for (int j = 0; j < nlines; j++)
    ls.offs[j] = dir == 0 ? (size_t)j * im->w : (size_t)j;
  lines_acf(&ls, lags, acf);
  free(ls.offs);
  return 0;
}

int sm_volume_acf(const sm_volume *vol, int axis, int lags, double *acf) {
  if (check_volume(vol, "sm_volume_acf")) return -1;
  if (axis < 0 || axis > 2) return fail("sm_volume_acf: axis %d (0..2 wanted)", axis);
  if (!acf || lags < 1 || lags >= axis_size(vol, axis))
    return fail("sm_volume_acf: %d lags on a side of %d", lags, axis_size(vol, axis));
  double *lum = volume_luminance(vol);
  if (!lum) return -1;
  int st = volume_axis_acf(vol, lum, axis, lags, acf);
  free(lum);
  return st;
}

int sm_image_acf(const sm_image *img, int dir, int lags, double *acf) {
  if (!img || check_image(img, img->channels, "sm_image_acf")) return -1;
  if (img->channels != 1 && img->channels != 3)
    return fail("sm_image_acf: %d channels (1 or 3 wanted)", img->channels);
  if (dir < 0 || dir > 1) return fail("sm_image_acf: direction %d (0 u, 1 v)", dir);
  int len = dir == 0 ? img->w : img->h;
  if (!acf || lags < 1 || lags >= len)
    return fail("sm_image_acf: %d lags on a side of %d", lags, len);
  double *lum = image_luminance(img);
  if (!lum) return -1;
  int st = image_dir_acf(img, lum, dir, lags, acf);
  free(lum);
  return st;
}

static double rms_diff(const double *a, const double *b, int n) {
  double s = 0.0;
  for (int i = 0; i < n; i++)
    s += (a[i] - b[i]) * (a[i] - b[i]);
  return sqrt(s / n);
}

/* The two slice orientations that contain volume axis a: k = 0 is E_(a+2), in which a is the u
 * axis (image direction 0); k = 1 is E_(a+1), in which a is v (direction 1). */
static int containing_orientation(int a, int k) { return k == 0 ? (a + 2) % 3 : (a + 1) % 3; }

/* One slice's normalised autocovariance along a (its own mean and variance, as an exemplar's). */
static int slice_acf(const sm_volume *vol, double *lum, int a, int e, int index, int lags,
                     double *acf) {
  line_set ls;
  if (volume_lines(vol, lum, a, e, index, &ls)) return -1;
  lines_acf(&ls, lags, acf);
  free(ls.offs);
  return 0;
}

/* Mean over every slice normal to e of the slice autocovariance along a: what an exemplar of
 * orientation e shows along a, in expectation, if the volume is right. */
static int slice_mean_acf(const sm_volume *vol, double *lum, int a, int e, int lags, double *acf) {
  int ns = axis_size(vol, e);
  for (int k = 0; k < lags; k++)
    acf[k] = 0.0;
  for (int i = 0; i < ns; i++) {
    double one[SM_MAX_LAGS];
    if (slice_acf(vol, lum, a, e, i, lags, one)) return -1;
    for (int k = 0; k < lags; k++)
      acf[k] += one[k] / ns;
  }
  return 0;
}

/* acf_error[a]: RMS over lags and the two orientations containing a of (the volume's slice-mean
 * curve - the exemplar's curve); slices are compared with slices, so a consistent solid gives
 * only the slice-to-slice variation however anisotropic it is. */
static int acf_errors(const sm_volume *vol, double *vlum, const sm_image ex[3], double *elum[3],
                      int lags, sm_figures *out) {
  double sum = 0.0;
  for (int a = 0; a < 3; a++) {
    double sq = 0.0;
    for (int k = 0; k < 2; k++) {
      int e = containing_orientation(a, k);
      double va[SM_MAX_LAGS], ea[SM_MAX_LAGS];
      if (slice_mean_acf(vol, vlum, a, e, lags, va) || image_dir_acf(&ex[e], elum[e], k, lags, ea))
        return -1;
      double r = rms_diff(va, ea, lags);
      sq += r * r;
    }
    out->acf_error[a] = sqrt(sq / 2);
    sum += out->acf_error[a];
  }
  out->acf_error_mean = sum / 3;
  return 0;
}

/* ---- power spectrum ---------------------------------------------------------------------------
 */

/* Adds the power at frequencies 1..m/2 of every length-m segment of the lines (mean removed per
 * segment) to pw; returns the number of segments. Plain DFT: m is at most a few hundred. */
static size_t lines_power(const line_set *ls, int m, double *pw) {
  double cs[256], sn[256]; /* e^{-2 pi i j / m}, j < m <= 256 */
  for (int j = 0; j < m; j++) {
    cs[j] = cos(2.0 * M_PI * j / m);
    sn[j] = sin(2.0 * M_PI * j / m);
  }
  size_t segs = 0;
  for (size_t j = 0; j < ls->lines; j++)
    for (int s0 = 0; s0 + m <= ls->len; s0 += m) {
      const double *l = ls->lum + ls->offs[j] + (size_t)s0 * ls->step;
      double mean = 0.0;
      for (int k = 0; k < m; k++)
        mean += l[(size_t)k * ls->step];
      mean /= m;
      for (int f = 1; f <= m / 2; f++) {
        double re = 0.0, im = 0.0;
        for (int k = 0; k < m; k++) {
          double x = l[(size_t)k * ls->step] - mean;
          int j = (f * k) % m;
          re += x * cs[j];
          im -= x * sn[j];
        }
        pw[f - 1] += re * re + im * im;
      }
      segs++;
    }
  return segs;
}

/* log10 of the spectrum normalised to unit sum; a flat (zero) spectrum gets the floor. */
static void log_spectrum(double *pw, int nf) {
  double total = 0.0;
  for (int f = 0; f < nf; f++)
    total += pw[f];
  for (int f = 0; f < nf; f++)
    pw[f] = log10((total > 0 ? pw[f] / total : 0.0) + 1e-6);
}

static int spectrum_errors(const sm_volume *vol, double *vlum, const sm_image ex[3],
                           double *elum[3], sm_figures *out) {
  double sum = 0.0;
  for (int a = 0; a < 3; a++) {
    int eu = (a + 2) % 3, ev = (a + 1) % 3;
    int m = axis_size(vol, a);
    if (ex[eu].w < m) m = ex[eu].w;
    if (ex[ev].h < m) m = ex[ev].h;
    if (m > 128) m = 128;
    int nf = m / 2;
    double pv[64] = {0}, pe[64] = {0};
    line_set ls;
    if (volume_lines(vol, vlum, a, -1, 0, &ls)) return -1;
    /* a plain DFT per line: every k-th line, at most 4096, is plenty for a mean spectrum */
    size_t keep = (ls.lines + 4095) / 4096;
    for (size_t j = 0; keep > 1 && j * keep < ls.lines; j++)
      ls.offs[j] = ls.offs[j * keep];
    if (keep > 1) ls.lines = (ls.lines + keep - 1) / keep;
    lines_power(&ls, m, pv);
    free(ls.offs);
    line_set lu = {elum[eu], malloc((size_t)ex[eu].h * sizeof(size_t)), (size_t)ex[eu].h, 1,
                   ex[eu].w};
    line_set lv = {elum[ev], malloc((size_t)ex[ev].w * sizeof(size_t)), (size_t)ex[ev].w,
                   (size_t)ex[ev].w, ex[ev].h};
    if (!lu.offs || !lv.offs) {
      free(lu.offs);
      free(lv.offs);
      return fail("out of memory for line offsets");
    }
    for (size_t j = 0; j < lu.lines; j++)
      lu.offs[j] = j * (size_t)ex[eu].w;
    for (size_t j = 0; j < lv.lines; j++)
      lv.offs[j] = j;
    /* the two exemplar directions weigh equally, whatever their line counts */
    double pu[64] = {0}, pvv[64] = {0};
    size_t su = lines_power(&lu, m, pu), sv = lines_power(&lv, m, pvv);
    free(lu.offs);
    free(lv.offs);
    for (int f = 0; f < nf; f++)
      pe[f] = pu[f] / (double)su + pvv[f] / (double)sv;
    log_spectrum(pv, nf);
    log_spectrum(pe, nf);
    out->spectrum_error[a] = rms_diff(pv, pe, nf);
    sum += out->spectrum_error[a];
  }
  out->spectrum_error_mean = sum / 3;
  return 0;
}

/* ---- luminance statistics ---------------------------------------------------------------------
 */

/* Sum of squared deviations from m (two passes: a constant gives exactly 0). */
static double sq_dev(const double *lum, size_t n, double m) {
  double s = 0.0;
  for (size_t i = 0; i < n; i++)
    s += (lum[i] - m) * (lum[i] - m);
  return s;
}

static double sum_of(const double *lum, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; i++)
    s += lum[i];
  return s;
}

int sm_volume_lum_stats(const sm_volume *vol, double threshold, double *std, double *bright) {
  if (check_volume(vol, "sm_volume_lum_stats")) return -1;
  double *lum = volume_luminance(vol);
  if (!lum) return -1;
  size_t n = (size_t)vol->nx * vol->ny * vol->nz, above = 0;
  for (size_t i = 0; i < n; i++)
    above += lum[i] > LUM_SCALE * threshold;
  if (std) *std = sqrt(sq_dev(lum, n, sum_of(lum, n) / (double)n) / (double)n) / LUM_SCALE;
  if (bright) *bright = (double)above / (double)n;
  free(lum);
  return 0;
}

/* ---- the whole measure ------------------------------------------------------------------------
 */

static int check_params(const sm_params *p) {
  if (!p) return fail("sm_measure: no parameters");
  if (p->s2e_samples < 1 || p->coverage_samples < 1 || p->coverage_slice_step < 1 || p->max_lag < 1)
    return fail("sm_measure: samples %d/%d, slice step %d and max lag %d must be >= 1",
                p->s2e_samples, p->coverage_samples, p->coverage_slice_step, p->max_lag);
  return 0;
}

static int lags_for(const sm_volume *vol, const sm_image ex[3], int max_lag) {
  int side = vol->nx;
  if (vol->ny < side) side = vol->ny;
  if (vol->nz < side) side = vol->nz;
  for (int e = 0; ex && e < 3; e++) {
    if (ex[e].w < side) side = ex[e].w;
    if (ex[e].h < side) side = ex[e].h;
  }
  int lags = max_lag < side / 3 ? max_lag : side / 3;
  return lags > SM_MAX_LAGS ? SM_MAX_LAGS : lags;
}

static int structure_figures(const sm_volume *vol, const sm_image ex[3], sm_figures *out) {
  double *vlum = volume_luminance(vol), *elum[3] = {NULL, NULL, NULL};
  int st = vlum ? 0 : -1;
  for (int e = 0; e < 3 && !st; e++)
    if (!(elum[e] = image_luminance(&ex[e]))) st = -1;
  if (!st) st = acf_errors(vol, vlum, ex, elum, out->lags, out);
  if (!st) st = spectrum_errors(vol, vlum, ex, elum, out);
  if (!st) {
    size_t nv = (size_t)vol->nx * vol->ny * vol->nz, ne[3];
    double es = 0, en = 0, ess = 0, vm = sum_of(vlum, nv) / (double)nv;
    for (int e = 0; e < 3; e++) {
      ne[e] = (size_t)ex[e].w * ex[e].h;
      es += sum_of(elum[e], ne[e]);
      en += (double)ne[e];
    }
    for (int e = 0; e < 3; e++)
      ess += sq_dev(elum[e], ne[e], es / en);
    double estd = sqrt(ess / en), vstd = sqrt(sq_dev(vlum, nv, vm) / (double)nv);
    out->contrast = estd > 0 ? vstd / estd : NAN; /* pooled over the three exemplars */
  }
  free(vlum);
  for (int e = 0; e < 3; e++)
    free(elum[e]);
  return st;
}

int sm_measure(const sm_volume *vol, const sm_image ex[3], const sm_params *p, sm_figures *out) {
  if (!out) return fail("sm_measure: no output");
  memset(out, 0, sizeof *out);
  if (check_volume(vol, "sm_measure") || check_params(p)) return -1;
  if (!ex) return fail("sm_measure: no exemplars");
  for (int e = 0; e < 3; e++)
    if (check_image(&ex[e], vol->channels, e == 0 ? "E_x" : e == 1 ? "E_y" : "E_z")) return -1;
  out->lags = lags_for(vol, ex, p->max_lag);
  if (out->lags < 1) return fail("sm_measure: sides too short for one autocovariance lag");
  uint64_t rng = p->seed;
  double s2e = 0, e2s = 0;
  for (int e = 0; e < 3; e++) {
    if (neighbourhood_figures(vol, &ex[e], e, p, &rng, &out->s2e[e], &out->e2s[e])) return -1;
    s2e += out->s2e[e];
    e2s += out->e2s[e];
  }
  out->slice_to_exemplar = s2e / 3;
  out->exemplar_to_slice = e2s / 3;
  out->two_sided = 0.5 * (out->slice_to_exemplar + out->exemplar_to_slice);
  colour_w1(vol, ex, out);
  return structure_figures(vol, ex, out);
}

/* ---- slices --------------------------------------------------------------------------------- */

int sm_volume_slice(const sm_volume *vol, int e, int index, uint8_t *out, int *w, int *h) {
  if (check_volume(vol, "sm_volume_slice")) return -1;
  if (e < 0 || e > 2) return fail("sm_volume_slice: orientation %d (0..2 wanted)", e);
  if (index < 0 || index >= axis_size(vol, e))
    return fail("sm_volume_slice: index %d outside 0..%d", index, axis_size(vol, e) - 1);
  if (!out) return fail("sm_volume_slice: no output buffer");
  int au = (e + 1) % 3, av = (e + 2) % 3, nu = axis_size(vol, au), nv = axis_size(vol, av);
  int c = vol->channels, p[3];
  p[e] = index;
  for (p[av] = 0; p[av] < nv; p[av]++)
    for (p[au] = 0; p[au] < nu; p[au]++)
      memcpy(out + ((size_t)p[au] + (size_t)nu * p[av]) * c,
             vol->vox + voxel_index(vol, p) * (size_t)c, (size_t)c);
  if (w) *w = nu;
  if (h) *h = nv;
  return 0;
}

int sm_volume_exemplars(const sm_volume *vol, int index, uint8_t *buf, sm_image ex[3]) {
  if (check_volume(vol, "sm_volume_exemplars")) return -1;
  if (vol->nx != vol->ny || vol->nx != vol->nz)
    return fail("sm_volume_exemplars: volume %dx%dx%d is not cubic", vol->nx, vol->ny, vol->nz);
  if (!buf || !ex) return fail("sm_volume_exemplars: no output");
  size_t plane = (size_t)vol->nx * vol->nx * (size_t)vol->channels;
  for (int e = 0; e < 3; e++) {
    int w, h;
    if (sm_volume_slice(vol, e, index, buf + e * plane, &w, &h)) return -1;
    ex[e] = (sm_image){buf + e * plane, w, h, vol->channels};
  }
  return 0;
}

/* ---- ground-truth solids ----------------------------------------------------------------------
 */

const char *sm_truth_name(sm_truth_kind kind) {
  switch (kind) {
  case SM_TRUTH_BALLS: return "balls";
  case SM_TRUTH_LAYERED: return "layered";
  case SM_TRUTH_VEINED: return "veined";
  }
  return "unknown";
}

/* Feature sizes are in voxels, whatever n (n a multiple of 16 keeps every solid periodic), so a
 * 64^2 crop of a bigger solid's slice is statistically a 64^2 slice of a 64^3 one. */
#define BALL_RADII                                                                                 \
  { 3.05, 4.0, 4.9 }
#define BALL_FILL 0.36   /* ball volume / solid volume at which placement stops */
#define BALL_OVERLAP 0.9 /* centres at least 0.9 (r1 + r2) apart */
#define LAYER_PERIOD 8   /* voxels along z */
#define NOISE_CELL 16    /* lattice spacing of the warp and of the coarsest turbulence octave */
#define VEIN_PERIOD 16   /* veins repeat every 16 in x + y + z */

static uint64_t hash3(uint64_t seed, int x, int y, int z) {
  uint64_t s = seed ^ ((uint64_t)(uint32_t)x * 0x9E3779B1ull) ^
               ((uint64_t)(uint32_t)y * 0x85EBCA77ull << 21) ^
               ((uint64_t)(uint32_t)z * 0xC2B2AE3Dull << 42);
  return splitmix(&s);
}

static double lattice(uint64_t seed, int x, int y, int z) {
  return (double)(hash3(seed, x, y, z) >> 11) * 0x1.0p-53 * 2.0 - 1.0;
}

static double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

/* Periodic value noise in [-1, 1]: lattice of `cells` cells over the period. */
static double value_noise(uint64_t seed, int cells, double x, double y, double z) {
  int ix = (int)floor(x), iy = (int)floor(y), iz = (int)floor(z);
  double fx = smooth(x - ix), fy = smooth(y - iy), fz = smooth(z - iz), r = 0.0;
  for (int k = 0; k < 8; k++) {
    int dx = k & 1, dy = (k >> 1) & 1, dz = k >> 2;
    double wgt = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz);
    int cx = ((ix + dx) % cells + cells) % cells, cy = ((iy + dy) % cells + cells) % cells,
        cz = ((iz + dz) % cells + cells) % cells;
    r += wgt * lattice(seed, cx, cy, cz);
  }
  return r;
}

/* Turbulence: three octaves of |noise| (cells of 16, 8, 4 voxels), periodic over n voxels. */
static double turbulence(uint64_t seed, int n, int x, int y, int z) {
  double t = 0.0, amp = 1.0;
  for (int cells = n / NOISE_CELL, o = 0; o < 3 && cells <= n; cells *= 2, o++) {
    double s = (double)cells / n;
    t += amp * fabs(value_noise(seed + (uint64_t)o, cells, x * s, y * s, z * s));
    amp *= 0.5;
  }
  return t;
}

static double noise_unit(uint64_t seed, int x, int y, int z) {
  return (double)(hash3(seed ^ 0x5151, x, y, z) >> 11) * 0x1.0p-53 - 0.5;
}

/* Writes level t in [0, 1] (dark..bright) plus noise as grey or a warm/cool colour pair. */
static void put_level(uint8_t *vox, int channels, double t, double noise) {
  static const double dark[3] = {SM_TRUTH_DARK - 5, SM_TRUTH_DARK, SM_TRUTH_DARK + 5};
  static const double bright[3] = {SM_TRUTH_BRIGHT + 10, SM_TRUTH_BRIGHT, SM_TRUTH_BRIGHT - 10};
  for (int c = 0; c < channels; c++) {
    int k = channels == 1 ? 1 : c;
    double v = dark[k] + t * (bright[k] - dark[k]) + noise;
    vox[c] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : lround(v));
  }
}

typedef struct {
  double (*ball)[4]; /* centre x, y, z, radius */
  int *next, *head;  /* per grid cell, a list of the balls whose centre lies in it */
  int count, cap, cells;
} ball_grid;

static int grid_cell(const ball_grid *g, int n, const double *c) {
  int k[3];
  for (int i = 0; i < 3; i++)
    k[i] = (int)(c[i] / n * g->cells) % g->cells;
  return k[0] + g->cells * (k[1] + g->cells * k[2]);
}

/* Whether ball b keeps BALL_OVERLAP from every placed ball (periodic distance); cells are at
 * least the largest exclusion distance wide, so the 27 cells around b's hold every candidate
 * (with fewer than 3 cells a side some are visited twice, which changes nothing). */
static int ball_fits(const ball_grid *g, int n, const double *b) {
  int k[3], m = g->cells;
  for (int i = 0; i < 3; i++)
    k[i] = (int)(b[i] / n * m) % m;
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++) {
        int c = (k[0] + dx + m) % m + m * ((k[1] + dy + m) % m + m * ((k[2] + dz + m) % m));
        for (int i = g->head[c]; i >= 0; i = g->next[i]) {
          double d2 = 0.0;
          for (int a = 0; a < 3; a++) {
            double d = fmod(b[a] - g->ball[i][a] + 1.5 * n, (double)n) - 0.5 * n;
            d2 += d * d;
          }
          double lim = BALL_OVERLAP * (b[3] + g->ball[i][3]);
          if (d2 < lim * lim) return 0;
        }
      }
  return 1;
}

static void place_balls(ball_grid *g, int n, uint64_t seed) {
  const double radii[3] = BALL_RADII;
  uint64_t rng = seed;
  double filled = 0.0, target = BALL_FILL * (double)n * n * n;
  for (long attempt = 0; attempt < 100L * g->cap && filled < target && g->count < g->cap;
       attempt++) {
    double b[4] = {rand_unit(&rng) * n, rand_unit(&rng) * n, rand_unit(&rng) * n,
                   radii[rand_below(&rng, 3)]};
    if (!ball_fits(g, n, b)) continue;
    int c = grid_cell(g, n, b);
    memcpy(g->ball[g->count], b, sizeof b);
    g->next[g->count] = g->head[c];
    g->head[c] = g->count++;
    filled += 4.0 / 3.0 * M_PI * b[3] * b[3] * b[3];
  }
}

/* The ball's level into `level`, with a one-voxel linear edge (antialiased), periodic. */
static void rasterise_ball(const double *b, int n, float *level) {
  int r = (int)ceil(b[3]) + 1;
  int c0[3] = {(int)floor(b[0]), (int)floor(b[1]), (int)floor(b[2])};
  for (int dz = -r; dz <= r; dz++)
    for (int dy = -r; dy <= r; dy++)
      for (int dx = -r; dx <= r; dx++) {
        int p[3] = {c0[0] + dx, c0[1] + dy, c0[2] + dz};
        double d2 = 0.0;
        for (int k = 0; k < 3; k++) {
          double d = p[k] + 0.5 - b[k];
          d2 += d * d;
        }
        double t = b[3] - sqrt(d2) + 0.5;
        if (t <= 0) continue;
        size_t idx = (size_t)((p[0] % n + n) % n) +
                     (size_t)n * ((size_t)((p[1] % n + n) % n) + (size_t)n * ((p[2] % n + n) % n));
        float v = (float)(t > 1 ? 1 : t);
        if (v > level[idx]) level[idx] = v;
      }
}

/* Balls of three radii placed at random (periodic), rejected when closer than BALL_OVERLAP of
 * the radii sum to another, until they fill BALL_FILL of the solid. */
static int truth_balls(int n, int channels, uint64_t seed, uint8_t *vox) {
  const double radii[3] = BALL_RADII;
  size_t total = (size_t)n * n * n;
  ball_grid g = {0};
  g.cap = (int)(BALL_FILL * (double)total / (4.0 / 3.0 * M_PI * pow(radii[0], 3))) + 16;
  g.cells = (int)(n / (2 * BALL_OVERLAP * radii[2]));
  if (g.cells < 1) g.cells = 1;
  size_t ncell = (size_t)g.cells * g.cells * g.cells;
  float *level = calloc(total, sizeof *level);
  g.ball = malloc((size_t)g.cap * sizeof *g.ball);
  g.next = malloc((size_t)g.cap * sizeof *g.next);
  g.head = malloc(ncell * sizeof *g.head);
  int st = 0;
  if (!level || !g.ball || !g.next || !g.head) {
    st = fail("sm_truth_generate: out of memory for a %d^3 solid", n);
  } else {
    for (size_t c = 0; c < ncell; c++)
      g.head[c] = -1;
    place_balls(&g, n, seed);
    for (int i = 0; i < g.count; i++)
      rasterise_ball(g.ball[i], n, level);
    for (int z = 0; z < n; z++)
      for (int y = 0; y < n; y++)
        for (int x = 0; x < n; x++) {
          size_t idx = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * z);
          put_level(vox + idx * channels, channels, level[idx], 16.0 * noise_unit(seed, x, y, z));
        }
  }
  free(level);
  free(g.ball);
  free(g.next);
  free(g.head);
  return st;
}

/* Bands along z (LAYER_PERIOD voxels) displaced by a smooth 3D warp of +-1.5 voxels. */
static void truth_layered(int n, int channels, uint64_t seed, uint8_t *vox) {
  const double period = LAYER_PERIOD;
  for (int z = 0; z < n; z++)
    for (int y = 0; y < n; y++)
      for (int x = 0; x < n; x++) {
        int cells = n / NOISE_CELL;
        double s = (double)cells / n;
        double warp = 1.5 * value_noise(seed, cells, x * s, y * s, z * s);
        double t = 0.5 + 0.5 * sin(2.0 * M_PI * (z + 0.5 + warp) / period);
        size_t idx = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * z);
        put_level(vox + idx * channels, channels, t, 16.0 * noise_unit(seed, x, y, z));
      }
}

/* Marble: dark veins where |sin(ramp along (1,1,1) + turbulence)| is small, every VEIN_PERIOD in
 * x + y + z (periodic for n a multiple of 16). */
static void truth_veined(int n, int channels, uint64_t seed, uint8_t *vox) {
  for (int z = 0; z < n; z++)
    for (int y = 0; y < n; y++)
      for (int x = 0; x < n; x++) {
        double ramp = 2.0 * M_PI * (x + y + z) / VEIN_PERIOD;
        double s = fabs(sin(0.5 * (ramp + 4.0 * turbulence(seed, n, x, y, z))));
        double t = s < 0.25 ? s / 0.25 * 0.3 : 0.3 + 0.7 * (s - 0.25) / 0.75; /* sharp veins */
        size_t idx = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * z);
        put_level(vox + idx * channels, channels, t, 12.0 * noise_unit(seed, x, y, z));
      }
}

int sm_truth_generate(sm_truth_kind kind, int n, int channels, uint64_t seed, uint8_t *vox) {
  if (n < 16 || n > 1024 || n % NOISE_CELL)
    return fail("sm_truth_generate: side %d (a multiple of 16 in 16..1024 wanted)", n);
  if (channels != 1 && channels != 3)
    return fail("sm_truth_generate: %d channels (1 or 3 wanted)", channels);
  if (!vox) return fail("sm_truth_generate: no output buffer");
  switch (kind) {
  case SM_TRUTH_BALLS: return truth_balls(n, channels, seed, vox);
  case SM_TRUTH_LAYERED: truth_layered(n, channels, seed, vox); return 0;
  case SM_TRUTH_VEINED: truth_veined(n, channels, seed, vox); return 0;
  }
  return fail("sm_truth_generate: unknown kind %d", (int)kind);
}

/* ---- truth statistics and comparison ----------------------------------------------------------
 */

/* sqrt(mean over the slices containing axis a, both orientations, of (RMS over lags of the
 * slice's curve - its orientation's mean curve)^2). */
static int slice_variation(const sm_volume *vol, double *lum, int a, int lags,
                           double mean[2][SM_MAX_LAGS], double *out) {
  double sum = 0.0;
  int count = 0;
  for (int k = 0; k < 2; k++) {
    int e = containing_orientation(a, k);
    for (int i = 0; i < axis_size(vol, e); i++) {
      double sa[SM_MAX_LAGS];
      if (slice_acf(vol, lum, a, e, i, lags, sa)) return -1;
      double err = rms_diff(sa, mean[k], lags);
      sum += err * err;
      count++;
    }
  }
  *out = sqrt(sum / count);
  return 0;
}

/* Standard deviation over every slice (three orientations) of its bright fraction. */
static double slice_bright_spread(const sm_volume *vol, const double *lum) {
  double sum = 0.0, sumsq = 0.0;
  int count = 0;
  for (int e = 0; e < 3; e++) {
    int au = (e + 1) % 3, av = (e + 2) % 3;
    for (int i = 0; i < axis_size(vol, e); i++) {
      int p[3];
      size_t above = 0, n = (size_t)axis_size(vol, au) * axis_size(vol, av);
      p[e] = i;
      for (p[av] = 0; p[av] < axis_size(vol, av); p[av]++)
        for (p[au] = 0; p[au] < axis_size(vol, au); p[au]++)
          above += lum[voxel_index(vol, p)] > LUM_SCALE * SM_TRUTH_THRESHOLD;
      double f = (double)above / (double)n;
      sum += f;
      sumsq += f * f;
      count++;
    }
  }
  double m = sum / count, v = sumsq / count - m * m;
  return v > 0 ? sqrt(v) : 0.0;
}

int sm_truth_statistics(const sm_volume *truth, int max_lag, sm_truth_stats *out) {
  if (!out) return fail("sm_truth_statistics: no output");
  memset(out, 0, sizeof *out);
  if (check_volume(truth, "sm_truth_statistics")) return -1;
  if (max_lag < 1) return fail("sm_truth_statistics: max lag %d", max_lag);
  out->lags = lags_for(truth, NULL, max_lag);
  if (out->lags < 1) return fail("sm_truth_statistics: sides too short for one lag");
  if (sm_volume_lum_stats(truth, SM_TRUTH_THRESHOLD, &out->std, &out->bright)) return -1;
  double *lum = volume_luminance(truth);
  if (!lum) return -1;
  int st = 0;
  for (int a = 0; a < 3 && !st; a++) {
    st = volume_axis_acf(truth, lum, a, out->lags, out->acf[a]);
    for (int k = 0; k < 2 && !st; k++)
      st = slice_mean_acf(truth, lum, a, containing_orientation(a, k), out->lags,
                          out->slice_acf[a][k]);
    if (!st)
      st = slice_variation(truth, lum, a, out->lags, out->slice_acf[a], &out->slice_variation[a]);
  }
  if (!st) out->slice_bright_spread = slice_bright_spread(truth, lum);
  free(lum);
  return st;
}

int sm_compare_truth(const sm_volume *synth, const sm_volume *truth, int max_lag,
                     sm_truth_compare *out) {
  if (!out) return fail("sm_compare_truth: no output");
  memset(out, 0, sizeof *out);
  if (check_volume(synth, "sm_compare_truth (synth)") ||
      check_volume(truth, "sm_compare_truth (truth)"))
    return -1;
  if (synth->channels != truth->channels)
    return fail("sm_compare_truth: %d channels against the truth's %d", synth->channels,
                truth->channels);
  sm_truth_stats ts;
  if (sm_truth_statistics(truth, max_lag, &ts)) return -1;
  int lags = lags_for(synth, NULL, ts.lags);
  double sstd, sbright;
  if (sm_volume_lum_stats(synth, SM_TRUTH_THRESHOLD, &sstd, &sbright)) return -1;
  out->lags = lags;
  out->bright_ratio = ts.bright > 0 ? sbright / ts.bright : NAN;
  out->contrast = ts.std > 0 ? sstd / ts.std : NAN;
  double *lum = volume_luminance(synth);
  if (!lum) return -1;
  for (int a = 0; a < 3; a++) {
    double acf[SM_MAX_LAGS], sq = 0.0;
    for (int k = 0; k < 2; k++) {
      if (slice_mean_acf(synth, lum, a, containing_orientation(a, k), lags, acf)) {
        free(lum);
        return -1;
      }
      double r = rms_diff(acf, ts.slice_acf[a][k], lags);
      sq += r * r;
    }
    out->acf_error[a] = sqrt(sq / 2);
    out->acf_ratio[a] =
        ts.slice_variation[a] > 0 ? out->acf_error[a] / ts.slice_variation[a] : INFINITY;
    if (volume_axis_acf(synth, lum, a, lags, acf)) {
      free(lum);
      return -1;
    }
    out->acf3d_error[a] = rms_diff(acf, ts.acf[a], lags);
  }
  free(lum);
  double sum = 0.0;
  for (int c = 0; c < synth->channels; c++) {
    uint64_t hs[256] = {0}, ht[256] = {0};
    histogram_add(synth->vox, (size_t)synth->nx * synth->ny * synth->nz, synth->channels, c, hs);
    histogram_add(truth->vox, (size_t)truth->nx * truth->ny * truth->nz, truth->channels, c, ht);
    sum += sm_w1_hist(hs, ht);
  }
  out->w1 = sum / synth->channels;
  return 0;
}
