/* The ground-truth solids of bench/solid_measure.h and what the quality measure says about them:
 * per generator, the truth's own statistics (bright fraction, slice-to-slice spread and
 * autocovariance variation), then the measure of the truth, a flat volume (the exemplars' mean
 * colour), an i.i.d. volume (random exemplar pixels) and the shuffled truth against the truth's
 * middle slices, and each against the truth in 3D. --png PREFIX writes the three exemplar slices
 * of each solid side by side (PREFIX_balls.png, ...), 8-bit values as they are.
 * --json: one JSON object on stdout (the table goes to stderr); --quick: n = 32; --device is
 * accepted and ignored (nothing here runs on a device), so `./do bench ARGS` can pass it.
 * usage: bench_solid_truth [--n N] [--channels 1|3] [--seed S] [--png PREFIX] [--quick] [--json]
 *                          [--device D] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <coh/coh.h>

#include "solid_measure.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
  int n, channels, json;
  uint64_t seed;
  const char *png;
} options;

static FILE *out; /* the table: stdout, or stderr under --json */

static int parse(int argc, char **argv, options *o) {
  *o = (options){64, 1, 0, 1, NULL};
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--n") && i + 1 < argc)
      o->n = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--channels") && i + 1 < argc)
      o->channels = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--seed") && i + 1 < argc)
      o->seed = strtoull(argv[++i], NULL, 10);
    else if (!strcmp(argv[i], "--png") && i + 1 < argc)
      o->png = argv[++i];
    else if (!strcmp(argv[i], "--device") && i + 1 < argc)
      i++;
    else if (!strcmp(argv[i], "--quick"))
      o->n = 32;
    else if (!strcmp(argv[i], "--json"))
      o->json = 1;
    else {
      fprintf(stderr, "usage: bench_solid_truth [--n N] [--channels 1|3] [--seed S] [--png PREFIX] "
                      "[--quick] [--json] [--device D]\n");
      return -1;
    }
  }
  if (o->n < 16 || o->n > 256 || (o->channels != 1 && o->channels != 3)) {
    fprintf(stderr, "bench_solid_truth: n %d (16..256) or channels %d (1 or 3) out of range\n",
            o->n, o->channels);
    return -1;
  }
  return 0;
}

/* The three exemplars side by side, 2 pixels apart, as one 8-bit image. */
static int write_slices(const char *prefix, const char *name, const sm_image ex[3]) {
  int n = ex[0].w, gap = 2, ch = ex[0].channels;
  coh_image img;
  if (coh_image_alloc(&img, 3 * n + 2 * gap, n, ch)) return -1;
  memset(img.pixels, 0, (size_t)img.width * img.height * ch * sizeof(float));
  for (int e = 0; e < 3; e++)
    for (int v = 0; v < n; v++)
      for (int u = 0; u < n; u++)
        for (int c = 0; c < ch; c++)
          img.pixels[((size_t)(e * (n + gap) + u) + (size_t)img.width * v) * ch + c] =
              ex[e].pix[((size_t)u + (size_t)n * v) * ch + c] / 255.0f;
  char path[1024];
  snprintf(path, sizeof path, "%s_%s.png", prefix, name);
  int st = coh_image_write(path, &img, COH_IMAGE_KEEP_ENCODING);
  coh_image_free(&img);
  if (st)
    fprintf(stderr, "bench_solid_truth: %s: %s\n", path, coh_last_error());
  else
    printf("  wrote %s (E_x | E_y | E_z)\n", path);
  return st ? -1 : 0;
}

static void fill_flat(const sm_image ex[3], size_t nvox, int ch, uint8_t *vox) {
  for (int c = 0; c < ch; c++) {
    double sum = 0;
    size_t cnt = 0;
    for (int e = 0; e < 3; e++)
      for (size_t i = 0; i < (size_t)ex[e].w * ex[e].h; i++, cnt++)
        sum += ex[e].pix[i * ch + c];
    uint8_t m = (uint8_t)(sum / (double)cnt + 0.5);
    for (size_t i = 0; i < nvox; i++)
      vox[i * ch + c] = m;
  }
}

static uint64_t lcg(uint64_t *s) {
  *s = *s * 6364136223846793005ull + 1442695040888963407ull;
  return *s >> 16;
}

static void fill_iid(const sm_image ex[3], size_t nvox, int ch, uint64_t seed, uint8_t *vox) {
  for (size_t i = 0; i < nvox; i++) {
    const sm_image *im = &ex[lcg(&seed) % 3];
    memcpy(vox + i * ch, im->pix + (lcg(&seed) % ((size_t)im->w * im->h)) * ch, (size_t)ch);
  }
}

static void fill_shuffled(const uint8_t *truth, size_t nvox, int ch, uint64_t seed, uint8_t *vox) {
  memcpy(vox, truth, nvox * ch);
  for (size_t i = nvox - 1; i > 0; i--) {
    size_t j = lcg(&seed) % (i + 1);
    for (int c = 0; c < ch; c++) {
      uint8_t t = vox[i * ch + c];
      vox[i * ch + c] = vox[j * ch + c];
      vox[j * ch + c] = t;
    }
  }
}

static void print_row(const char *what, const sm_figures *f, const sm_truth_compare *c,
                      double seconds) {
  fprintf(out,
          "  %-9s %6.2f %6.2f %6.2f %6.2f  %.3f %.3f %.3f  %5.3f %5.3f | %5.3f %5.3f "
          "%4.1f %4.1f %4.1f %6.2f  %.2fs\n",
          what, f->slice_to_exemplar, f->exemplar_to_slice, f->two_sided, f->w1, f->acf_error[0],
          f->acf_error[1], f->acf_error[2], f->contrast, f->spectrum_error_mean, c->bright_ratio,
          c->contrast, c->acf_ratio[0], c->acf_ratio[1], c->acf_ratio[2], c->w1, seconds);
}

static void json_truth(const char *name, const options *o, const sm_truth_stats *t) {
  printf("  {\"kind\": \"%s\", \"n\": %d, \"channels\": %d, \"seed\": %llu, \"bright\": %.4f, "
         "\"slice_bright_spread\": %.4f, \"std\": %.3f, \"slice_variation\": [%.5f, %.5f, %.5f], "
         "\"volumes\": [",
         name, o->n, o->channels, (unsigned long long)o->seed, t->bright, t->slice_bright_spread,
         t->std, t->slice_variation[0], t->slice_variation[1], t->slice_variation[2]);
}

static void json_volume(const char *what, const sm_figures *f, const sm_truth_compare *c,
                        int last) {
  printf("{\"volume\": \"%s\", \"slice_to_exemplar\": %.4f, \"exemplar_to_slice\": %.4f, "
         "\"two_sided\": %.4f, \"w1\": %.4f, \"acf_error\": [%.5f, %.5f, %.5f], "
         "\"contrast\": %.4f, \"spectrum_error\": %.4f, \"truth_bright_ratio\": %.4f, "
         "\"truth_contrast\": %.4f, \"truth_acf_ratio\": [%.3f, %.3f, %.3f], "
         "\"truth_w1\": %.4f}%s",
         what, f->slice_to_exemplar, f->exemplar_to_slice, f->two_sided, f->w1, f->acf_error[0],
         f->acf_error[1], f->acf_error[2], f->contrast, f->spectrum_error_mean, c->bright_ratio,
         c->contrast, c->acf_ratio[0], c->acf_ratio[1], c->acf_ratio[2], c->w1, last ? "" : ", ");
}

static int run_kind(const options *o, sm_truth_kind kind, uint8_t *truth, uint8_t *other,
                    uint8_t *pix) {
  int n = o->n, ch = o->channels;
  size_t nvox = (size_t)n * n * n;
  const char *name = sm_truth_name(kind);
  if (sm_truth_generate(kind, n, ch, o->seed, truth)) goto fail;
  sm_volume tv = {truth, n, n, n, ch}, ov = {other, n, n, n, ch};
  sm_image ex[3];
  if (sm_volume_exemplars(&tv, n / 2, pix, ex)) goto fail;
  sm_truth_stats ts;
  if (sm_truth_statistics(&tv, 12, &ts)) goto fail;
  fprintf(out,
          "%s (%d^3, %d channel%s, seed %llu): bright %.3f (slice spread %.3f), std %.1f, "
          "slice acf variation x %.4f y %.4f z %.4f, 3D acf(1) %.3f %.3f %.3f\n",
          name, n, ch, ch > 1 ? "s" : "", (unsigned long long)o->seed, ts.bright,
          ts.slice_bright_spread, ts.std, ts.slice_variation[0], ts.slice_variation[1],
          ts.slice_variation[2], ts.acf[0][0], ts.acf[1][0], ts.acf[2][0]);
  fprintf(out, "  %-9s %6s %6s %6s %6s  %-17s  %5s %5s | %5s %5s %14s %6s\n", "volume", "s2e",
          "e2s", "2side", "W1", "acf err x y z", "contr", "spec", "brt/t", "std/t", "acf/var x y z",
          "W1 3D");
  if (o->json) json_truth(name, o, &ts);
  sm_params p;
  sm_params_defaults(&p);
  for (int which = 0; which < 4; which++) {
    const uint8_t *vox = truth;
    const char *what = "truth";
    if (which == 1) fill_flat(ex, nvox, ch, other), vox = other, what = "flat";
    if (which == 2) fill_iid(ex, nvox, ch, o->seed + 7, other), vox = other, what = "iid";
    if (which == 3)
      fill_shuffled(truth, nvox, ch, o->seed + 9, other), vox = other, what = "shuffled";
    sm_volume v = vox == truth ? tv : ov;
    sm_figures f;
    sm_truth_compare c;
    double t0 = now();
    if (sm_measure(&v, ex, &p, &f)) goto fail;
    double t1 = now();
    if (sm_compare_truth(&v, &tv, 12, &c)) goto fail;
    print_row(what, &f, &c, t1 - t0);
    if (o->json) json_volume(what, &f, &c, which == 3);
  }
  if (o->json) printf("]}%s\n", kind == SM_TRUTH_VEINED ? "" : ",");
  if (o->png && write_slices(o->png, name, ex)) return -1;
  return 0;
fail:
  fprintf(stderr, "bench_solid_truth: %s: %s\n", name, sm_last_error());
  return -1;
}

int main(int argc, char **argv) {
  options o;
  out = stdout;
  if (parse(argc, argv, &o)) return 2;
  if (o.json) out = stderr;
  size_t nvox = (size_t)o.n * o.n * o.n;
  uint8_t *truth = malloc(nvox * o.channels), *other = malloc(nvox * o.channels);
  uint8_t *pix = malloc(3 * (size_t)o.n * o.n * o.channels);
  int st = truth && other && pix ? 0 : -1;
  if (st) fprintf(stderr, "bench_solid_truth: out of memory for %d^3\n", o.n);
  fprintf(out,
          "s2e/e2s/2side: 5x5 neighbourhood RMS distance (8-bit levels), slice->exemplar, "
          "exemplar->slice and their mean; W1 colour histogram; acf err: slice autocovariance "
          "error per axis; contr: luminance std ratio; spec: log-spectrum error (decades); after "
          "|: against the truth in 3D (bright ratio, std ratio, acf error / the truth's slice "
          "variation, W1)\n");
  if (o.json && !st) printf("{\"solid_truth\": [\n");
  for (int k = 0; k < 3 && !st; k++)
    st = run_kind(&o, (sm_truth_kind)k, truth, other, pix);
  if (o.json && !st) printf("]}\n");
  free(truth);
  free(other);
  free(pix);
  return st ? 1 : 0;
}
