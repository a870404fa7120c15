/* coh demo: the engine's jobs on embedded defaults, outputs under a results folder.
 * Now: the device listing, the self-check of every op against cpu-ref, the diffusion operator's
 * throughput on the device and on cpu-ref, and a picture of the operator on a layered medium. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "cli/cli.h"

static double now_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void count_result(const coh_check_result *r, void *user) {
  int *counts = user;
  counts[0]++;
  counts[1] += !r->passed;
  printf("  %-16s %-28s error %9.3g (tolerance %g) %s\n", r->op, r->case_name, r->error,
         r->tolerance, r->passed ? "ok" : "FAIL");
}

/* A slab with a buried high-contrast inclusion, and a smooth field to apply the operator to. */
static void make_medium(const coh_grid *g, float *kappa, float *mu, float *x) {
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++) {
        size_t p = (size_t)i + (size_t)g->nx * ((size_t)j + (size_t)g->ny * (size_t)k);
        double dx = i - 0.5 * g->nx, dy = j - 0.5 * g->ny, dz = k - 0.4 * g->nz;
        int inside = dx * dx + dy * dy + dz * dz < 0.04 * g->nx * g->nx;
        kappa[p] = inside ? 0.002f : 0.33f * (1.0f + 0.3f * sinf(0.2f * (float)j));
        mu[p] = inside ? 0.2f : 0.01f;
        x[p] = (float)exp(-(dx * dx + dy * dy) / (0.08 * g->nx * g->nx) - 0.05 * k);
      }
}

/* Writes the middle y-slice (x across, z down) of kappa, x and A x side by side, each panel scaled
 * to its own range, as an 8-bit grey PNG. */
static int write_panels(const char *path, const coh_grid *g, const float *const fields[3]) {
  coh_image img;
  int w = g->nx, h = g->nz, gap = 4;
  int st = coh_image_alloc(&img, 3 * w + 2 * gap, h, 1);
  if (st != COH_SUCCESS) return st;
  for (int f = 0; f < 3; f++) {
    float lo = INFINITY, hi = -INFINITY;
    int j = g->ny / 2;
    for (int k = 0; k < h; k++)
      for (int i = 0; i < w; i++) {
        float v = fields[f][(size_t)i + (size_t)w * ((size_t)j + (size_t)g->ny * (size_t)k)];
        lo = fminf(lo, v);
        hi = fmaxf(hi, v);
      }
    for (int k = 0; k < h; k++)
      for (int i = 0; i < w; i++) {
        float v = fields[f][(size_t)i + (size_t)w * ((size_t)j + (size_t)g->ny * (size_t)k)];
        img.pixels[(size_t)k * (size_t)img.width + (size_t)(f * (w + gap) + i)] =
            hi > lo ? (v - lo) / (hi - lo) : 0.0f;
      }
  }
  st = coh_image_write(path, &img, COH_IMAGE_KEEP_ENCODING);
  coh_image_free(&img);
  return st;
}

/* Mean seconds per application of the operator on ctx, buffers resident, after one warm-up. */
static int time_operator(coh_ctx *ctx, const coh_grid *g, const float *kappa, const float *mu,
                         const float *x, float *y, int repeats, double *seconds) {
  size_t bytes = coh_grid_nodes(g) * sizeof(float);
  coh_buffer *b[4] = {NULL, NULL, NULL, NULL};
  int st = COH_SUCCESS;
  const float *src[3] = {kappa, mu, x};
  for (int i = 0; i < 4 && st == COH_SUCCESS; i++)
    st = coh_buffer_create(ctx, bytes, &b[i]);
  for (int i = 0; i < 3 && st == COH_SUCCESS; i++)
    st = coh_buffer_write(ctx, b[i], 0, bytes, src[i]);
  for (int r = -1; r < repeats && st == COH_SUCCESS; r++) {
    if (r == 0) {
      st = coh_ctx_finish(ctx);
      *seconds = now_seconds();
    }
    if (st == COH_SUCCESS)
      st = coh_diffusion_apply_enqueue(ctx, g, 2.6, b[0], b[1], b[2], b[3], 0, NULL, NULL);
  }
  if (st == COH_SUCCESS) st = coh_ctx_finish(ctx);
  if (st == COH_SUCCESS) *seconds = (now_seconds() - *seconds) / repeats;
  if (st == COH_SUCCESS) st = coh_buffer_read(ctx, b[3], 0, bytes, y);
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&b[i]);
  return st;
}

static int make_folder(const char *path) {
  if (mkdir(path, 0755) == 0 || errno == EEXIST) return 0;
  fprintf(stderr, "coh demo: cannot create the results folder '%s': %s\n", path, strerror(errno));
  return 2;
}

int cmd_demo(int argc, char **argv) {
  const char *device = NULL, *out = "results";
  int profile = 0;
  const cli_option options[] = {
      {"device", "D", &device, NULL,
       "cl:N, cl:TEXT or cpu-ref (default: $COH_DEVICE, else the default)"},
      {"out", "DIR", &out, NULL, "folder for the outputs (default: results)"},
      {"profile", NULL, NULL, &profile, "print a per-op timing table at the end"},
      {0}};
  const cli_command cmd = {"demo",
                           "[--device D] [--out DIR]",
                           "Run the engine's jobs on embedded defaults: device listing, self-check "
                           "against cpu-ref, operator timings, and a picture.",
                           NULL,
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  if ((rc = make_folder(out))) return rc;

  printf("== devices (coh info)\n");
  char *info_argv[] = {NULL};
  if ((rc = cmd_info(0, info_argv))) return rc;

  coh_ctx *ctx = NULL, *ref = NULL;
  float *kappa = NULL, *mu = NULL, *x = NULL, *y = NULL, *y_ref = NULL;
  if ((rc = cli_open_context("demo", device, profile, &ctx))) return rc;
  int st = coh_ctx_create(&ref, "cpu-ref");
  if (st != COH_SUCCESS) goto done;
  printf("\n== self-check of every op on %s against cpu-ref\n", coh_ctx_device(ctx)->id);
  int counts[2] = {0, 0};
  st = coh_selftest_run(ctx, count_result, counts);
  printf("  %d checks, %d passed, %d failed\n", counts[0], counts[0] - counts[1], counts[1]);
  if (st != COH_SUCCESS) goto done;

  const coh_grid g = {128, 128, 128, 1.0, 1.0, 1.0};
  size_t n = coh_grid_nodes(&g);
  kappa = malloc(n * sizeof *kappa);
  mu = malloc(n * sizeof *mu);
  x = malloc(n * sizeof *x);
  y = malloc(n * sizeof *y);
  y_ref = malloc(n * sizeof *y_ref);
  if (!kappa || !mu || !x || !y || !y_ref) {
    fprintf(stderr, "coh demo: out of host memory\n");
    rc = 3;
    goto done;
  }
  make_medium(&g, kappa, mu, x);
  double t_dev = 0, t_ref = 0;
  printf("\n== diffusion operator y = A x on a 128^3 grid (4 floats moved per node)\n");
  st = time_operator(ctx, &g, kappa, mu, x, y, 20, &t_dev);
  if (st == COH_SUCCESS) st = time_operator(ref, &g, kappa, mu, x, y_ref, 3, &t_ref);
  if (st != COH_SUCCESS) goto done;
  double gb = 4.0 * (double)n * sizeof(float) / 1e9, worst = 0, scale = 0;
  for (size_t i = 0; i < n; i++) {
    worst = fmax(worst, fabs((double)y[i] - (double)y_ref[i]));
    scale = fmax(scale, fabs((double)y_ref[i]));
  }
  printf("  %-10s %9.3f ms  %7.2f GB/s\n", coh_ctx_device(ctx)->id, 1e3 * t_dev, gb / t_dev);
  printf("  %-10s %9.3f ms  %7.2f GB/s\n", "cpu-ref", 1e3 * t_ref, gb / t_ref);
  printf("  speed-up %.1fx; max |y - y_ref| / max |y_ref| = %.2g\n", t_ref / t_dev, worst / scale);

  char path[4096];
  snprintf(path, sizeof path, "%s/operator_slice.png", out);
  const float *fields[3] = {kappa, x, y};
  st = write_panels(path, &g, fields);
  if (st != COH_SUCCESS) goto done;
  printf("\n== outputs\n  %s: middle y-slice of kappa | x | A x (z down; each panel scaled to its "
         "range)\n",
         path);
  if ((st = cli_solid_demo(ctx, out)) != COH_SUCCESS) goto done;
  if ((st = cli_diffusion_demo(ctx, out)) != COH_SUCCESS) goto done;
  if ((st = cli_inverse_demo(ctx, out)) != COH_SUCCESS) goto done;
  if ((st = cli_polygrid_demo(ctx, out)) != COH_SUCCESS) goto done;
  if ((st = cli_nystrom_demo(ctx, out)) != COH_SUCCESS) goto done;
  snprintf(path, sizeof path, "%s/demo.json", out);
  cli_text json;
  cli_text_open(&json);
  fprintf(json.stream, "{\"device\": ");
  cli_json_string(json.stream, coh_ctx_device(ctx)->id);
  fprintf(json.stream,
          ", \"selftest\": {\"checks\": %d, \"failed\": %d}, \"operator_128\": {\"device_ms\": "
          "%.4f, \"cpu_ref_ms\": %.4f, \"relative_difference\": %.3g}}\n",
          counts[0], counts[1], 1e3 * t_dev, 1e3 * t_ref, worst / scale);
  st = cli_text_save(&json, path);
  if (st != COH_SUCCESS) goto done;
  printf("  %s: the numbers above\n", path);
done:
  if (st != COH_SUCCESS) rc = cli_report("demo", st);
  free(kappa);
  free(mu);
  free(x);
  free(y);
  free(y_ref);
  coh_ctx_destroy(&ref);
  coh_ctx_destroy(&ctx);
  return rc;
}
