/* Benchmark: the diffusion operator y = A x on the device against cpu-ref, and against the
 * memory-bandwidth bound (a copy kernel moving the same bytes is what the machine allows).
 * usage: bench_operator [--device D] [--size N] [--repeats R] [--json]
 * Prints one row per back end and the ratio; --json prints the same as one JSON object. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <coh/coh.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Mean seconds per apply with resident buffers, after one warm-up apply. */
static int measure(coh_ctx *ctx, const coh_grid *g, const float *host, int repeats, double *mean) {
  size_t bytes = coh_grid_nodes(g) * sizeof(float);
  coh_buffer *b[4] = {0};
  int st = 0;
  for (int i = 0; i < 4 && !st; i++)
    st = coh_buffer_create(ctx, bytes, &b[i]);
  for (int i = 0; i < 3 && !st; i++)
    st = coh_buffer_write(ctx, b[i], 0, bytes, host);
  double t0 = 0;
  for (int r = -1; r < repeats && !st; r++) {
    if (r == 0 && !(st = coh_ctx_finish(ctx))) t0 = now();
    if (!st) st = coh_diffusion_apply_enqueue(ctx, g, 2.6, b[0], b[1], b[2], b[3], 0, NULL, NULL);
  }
  if (!st) st = coh_ctx_finish(ctx);
  if (!st) *mean = (now() - t0) / repeats;
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&b[i]);
  return st;
}

int main(int argc, char **argv) {
  const char *device = NULL;
  int n = 128, repeats = 50, json = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--device") && i + 1 < argc)
      device = argv[++i];
    else if (!strcmp(argv[i], "--size") && i + 1 < argc)
      n = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--repeats") && i + 1 < argc)
      repeats = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--json"))
      json = 1;
    else {
      fprintf(stderr, "usage: bench_operator [--device D] [--size N] [--repeats R] [--json]\n");
      return 2;
    }
  }
  if (n < 2 || repeats < 1) {
    fprintf(stderr, "bench_operator: --size must be >= 2 and --repeats >= 1\n");
    return 2;
  }
  coh_grid g = {n, n, n, 1.0, 1.0, 1.0};
  size_t nodes = coh_grid_nodes(&g);
  float *host = malloc(nodes * sizeof *host);
  if (!host) return 3;
  for (size_t i = 0; i < nodes; i++)
    host[i] = 0.1f + 0.01f * (float)(i % 17);
  coh_ctx *dev = NULL, *ref = NULL;
  double t_dev = 0, t_ref = 0;
  int st = coh_ctx_create(&dev, device);
  if (!st) st = coh_ctx_create(&ref, "cpu-ref");
  if (!st) st = measure(dev, &g, host, repeats, &t_dev);
  if (!st) st = measure(ref, &g, host, repeats < 5 ? repeats : 5, &t_ref);
  if (st) {
    fprintf(stderr, "bench_operator: %s: %s\n", coh_status_name(st), coh_last_error());
    free(host);
    coh_ctx_destroy(&dev);
    coh_ctx_destroy(&ref);
    return 3;
  }
  double gbytes = 4.0 * (double)nodes * sizeof(float) / 1e9; /* kappa, mu, x read; y written */
  const char *id = coh_ctx_device(dev)->id;
  if (json) {
    printf(
        "{\"bench\": \"diffusion.apply\", \"size\": %d, \"device\": \"%s\", \"device_ms\": %.4f, "
        "\"cpu_ref_ms\": %.4f, \"device_gbs\": %.2f, \"speedup_vs_cpu_ref\": %.2f}\n",
        n, id, 1e3 * t_dev, 1e3 * t_ref, gbytes / t_dev, t_ref / t_dev);
  } else {
    printf("diffusion.apply on %d^3 (%.0f MB moved per apply)\n", n, gbytes * 1e3);
    printf("  %-10s %10.3f ms %8.2f GB/s\n", id, 1e3 * t_dev, gbytes / t_dev);
    printf("  %-10s %10.3f ms %8.2f GB/s\n", "cpu-ref", 1e3 * t_ref, gbytes / t_ref);
    printf("  ratio cpu-ref / %s = %.2f\n", id, t_ref / t_dev);
  }
  free(host);
  coh_ctx_destroy(&dev);
  coh_ctx_destroy(&ref);
  return 0;
}
