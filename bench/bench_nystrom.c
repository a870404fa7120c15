/* Benchmark: kernel Nyström reconstruction on the device against OpenBLAS sgemm and CLBlast sgemm
 * of the same shapes, measured in the same run.
 * usage: bench_nystrom [--device D] [--pixels P] [--lights L] [--samples K] [--repeats R]
 *                      [--gemm auto|host|clblast] [--block-rows B] [--no-clblast] [--json]
 * T is P^2 x L^2 (a noisy low-rank power, so f(A) keeps k ~ K). The engine's GEMM part is the two
 * GEMMs per row block, f(C_blk) M (b x K x k) and G Rf (b x k x L^2), timed apart from the inverse
 * map; the peers run the same flops as single calls, (P^2 x K)(K x k) and (P^2 x k)(k x L^2):
 * OpenBLAS on host memory, CLBlast on the device's buffers (its first call, which compiles, is not
 * timed). OpenBLAS is also timed on the engine's own row blocks (the route's floor, without its
 * maps and ops). Each figure is the best of R runs. Prints GFLOP/s, end-to-end rows per second and
 * the ratios of the engine's GEMM part to the better single-call peer and to blocked OpenBLAS. */
#include <cblas.h>
#include <clblast_c.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <coh/coh.h>
#include <coh/nystrom.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static coh_status discard(void *user, int row0, int count, const float *src) {
  (void)row0;
  (void)count;
  *(volatile float *)user = src[0]; /* touch the block */
  return COH_SUCCESS;
}

static void fill(float *a, size_t n, unsigned seed) {
  for (size_t i = 0; i < n; i++) {
    seed = seed * 1664525u + 1013904223u;
    a[i] = (float)((seed >> 8) / 16777216.0);
  }
}

/* The best time of `repeats` OpenBLAS calls C = A B (row major, M x N x K). */
static double openblas_time(int M, int N, int K, int repeats) {
  float *a = malloc(sizeof(float) * (size_t)M * K), *b = malloc(sizeof(float) * (size_t)K * N);
  float *c = malloc(sizeof(float) * (size_t)M * N);
  double best = INFINITY;
  if (a && b && c) {
    fill(a, (size_t)M * K, 1);
    fill(b, (size_t)K * N, 2);
    for (int r = -1; r < repeats; r++) {
      double t = now();
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, M, N, K, 1.0f, a, K, b, N, 0.0f, c, N);
      if (r >= 0 && now() - t < best) best = now() - t;
    }
  }
  free(a);
  free(b);
  free(c);
  return best;
}

/* The same two products in the engine's row blocks (b rows), each block's output reused: what
 * OpenBLAS alone does for the engine's shapes, without maps, transfers or ops. */
static double openblas_blocked_time(int M, int N, int K, int k, int b, int repeats) {
  float *a = malloc(sizeof(float) * (size_t)M * K), *mk = malloc(sizeof(float) * (size_t)K * k);
  float *rf = malloc(sizeof(float) * (size_t)k * N), *g = malloc(sizeof(float) * (size_t)b * k);
  float *c = malloc(sizeof(float) * (size_t)b * N);
  double best = INFINITY;
  if (a && mk && rf && g && c) {
    fill(a, (size_t)M * K, 5);
    fill(mk, (size_t)K * k, 6);
    fill(rf, (size_t)k * N, 7);
    for (int r = -1; r < repeats; r++) {
      double t = now();
      for (int i0 = 0; i0 < M; i0 += b) {
        const int rows = M - i0 < b ? M - i0 : b;
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, rows, k, K, 1.0f, a + (size_t)i0 * K,
                    K, mk, k, 0.0f, g, k);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, rows, N, k, 1.0f, g, k, rf, N, 0.0f,
                    c, N);
      }
      if (r >= 0 && now() - t < best) best = now() - t;
    }
  }
  free(a);
  free(mk);
  free(rf);
  free(g);
  free(c);
  return best;
}

/* The best time of CLBlastSgemm on the context's queue, or NaN (no OpenCL, or it failed). */
static double clblast_time(coh_ctx *ctx, int M, int N, int K, int repeats) {
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) return NAN;
  cl_context cl = coh_ctx_cl_context(ctx);
  cl_command_queue q = coh_ctx_cl_queue(ctx);
  cl_int e1, e2, e3;
  cl_mem a = clCreateBuffer(cl, CL_MEM_READ_WRITE, sizeof(float) * (size_t)M * K, NULL, &e1);
  cl_mem b = clCreateBuffer(cl, CL_MEM_READ_WRITE, sizeof(float) * (size_t)K * N, NULL, &e2);
  cl_mem c = clCreateBuffer(cl, CL_MEM_READ_WRITE, sizeof(float) * (size_t)M * N, NULL, &e3);
  double best = NAN;
  if (e1 == CL_SUCCESS && e2 == CL_SUCCESS && e3 == CL_SUCCESS) {
    float *h = malloc(sizeof(float) * (size_t)(M > N ? M : N) * K);
    if (h) {
      fill(h, (size_t)M * K, 3);
      clEnqueueWriteBuffer(q, a, CL_TRUE, 0, sizeof(float) * (size_t)M * K, h, 0, NULL, NULL);
      fill(h, (size_t)K * N, 4);
      clEnqueueWriteBuffer(q, b, CL_TRUE, 0, sizeof(float) * (size_t)K * N, h, 0, NULL, NULL);
      free(h);
    }
    best = INFINITY;
    for (int r = -1; r < repeats; r++) { /* r = -1 compiles CLBlast's kernels */
      double t = now();
      CLBlastStatusCode s = CLBlastSgemm(
          CLBlastLayoutRowMajor, CLBlastTransposeNo, CLBlastTransposeNo, (size_t)M, (size_t)N,
          (size_t)K, 1.0f, a, 0, (size_t)K, b, 0, (size_t)N, 0.0f, c, 0, (size_t)N, &q, NULL);
      clFinish(q);
      if (s != CLBlastSuccess) {
        fprintf(stderr, "bench_nystrom: CLBlastSgemm failed with status %d\n", (int)s);
        best = NAN;
        break;
      }
      if (r >= 0 && now() - t < best) best = now() - t;
    }
  }
  if (a) clReleaseMemObject(a);
  if (b) clReleaseMemObject(b);
  if (c) clReleaseMemObject(c);
  return best;
}

int main(int argc, char **argv) {
  const char *device = NULL, *route = "auto";
  int P = 128, L = 64, K = 64, repeats = 3, json = 0, block_rows = 0, no_clblast = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--device") && i + 1 < argc)
      device = argv[++i];
    else if (!strcmp(argv[i], "--pixels") && i + 1 < argc)
      P = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--lights") && i + 1 < argc)
      L = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--samples") && i + 1 < argc)
      K = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--repeats") && i + 1 < argc)
      repeats = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--gemm") && i + 1 < argc)
      route = argv[++i];
    else if (!strcmp(argv[i], "--block-rows") && i + 1 < argc)
      block_rows = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--no-clblast"))
      no_clblast = 1;
    else if (!strcmp(argv[i], "--json"))
      json = 1;
    else {
      fprintf(stderr, "usage: bench_nystrom [--device D] [--pixels P] [--lights L] [--samples K] "
                      "[--repeats R] [--gemm auto|host|clblast] [--block-rows B] [--no-clblast] "
                      "[--json]\n");
      return 2;
    }
  }
  if (P < 2 || L < 2 || K < 2 || K > L * L || K > P * P || repeats < 1 || block_rows < 0) {
    fprintf(stderr, "bench_nystrom: sizes must be >= 2, K <= L^2 and P^2, repeats >= 1\n");
    return 2;
  }
  char spec[160];
  /* Low-rank data with 1% noise: f(A) keeps (nearly) all K samples, the shapes under test. */
  snprintf(spec, sizeof spec, "lowrank:m=%d,n=%d,k=%d,p=2,mnoise=0.01", P * P, L * L, K);
  coh_nystrom_synthetic *gen = NULL;
  coh_ctx *ctx = NULL;
  coh_nystrom_plan *plan = NULL;
  const int m = P * P, n = L * L;
  int *ci = malloc(sizeof(int) * (size_t)K), *ri = malloc(sizeof(int) * (size_t)K);
  float *cols = malloc(sizeof(float) * (size_t)m * K),
        *rows = malloc(sizeof(float) * (size_t)K * n);
  int st = ci && ri && cols && rows ? COH_SUCCESS : COH_ERROR_OUT_OF_MEMORY;
  for (int j = 0; j < K && !st; j++) {
    ci[j] = (int)((long long)j * n / K + (n / K) / 2);
    ri[j] = (int)((long long)j * m / K + (m / K) / 2);
  }
  if (!st) st = coh_nystrom_synthetic_create(spec, &gen);
  if (!st) st = coh_nystrom_synthetic_columns(gen, ci, K, cols);
  if (!st) st = coh_nystrom_synthetic_rows(gen, ri, K, rows);
  if (!st) st = coh_ctx_create(&ctx, device);
  coh_nystrom_options o;
  coh_nystrom_options_default(&o);
  o.gamma[0] = 0.5;
  o.rcond = 1e-6;
  o.block_rows = block_rows;
  o.gemm = !strcmp(route, "host")      ? COH_NYSTROM_GEMM_HOST_BLAS
           : !strcmp(route, "clblast") ? COH_NYSTROM_GEMM_CLBLAST
                                       : COH_NYSTROM_GEMM_AUTO;
  coh_nystrom_samples s = {m, n, 1, K, ci, cols, NULL, NULL, K, ri, rows};
  if (!st) st = coh_nystrom_plan_create(ctx, &s, &o, &plan);
  coh_nystrom_stats best = {INFINITY, INFINITY, INFINITY, INFINITY, 0, 0, 0};
  double best_seconds = INFINITY, best_gemm = INFINITY, best_map = INFINITY;
  volatile float sinkv = 0;
  for (int r = -1; r < repeats && !st; r++) { /* r = -1 builds the kernels */
    coh_nystrom_stats x;
    st = coh_nystrom_reconstruct_stream(plan, 0, m, 0, n, 0, discard, (void *)&sinkv, &x);
    if (r < 0 || st) continue;
    best = x;
    if (x.seconds < best_seconds) best_seconds = x.seconds;
    if (x.gemm_seconds < best_gemm) best_gemm = x.gemm_seconds;
    if (x.map_seconds < best_map) best_map = x.map_seconds;
  }
  if (st) {
    fprintf(stderr, "bench_nystrom: %s: %s\n", coh_status_name(st), coh_last_error());
    coh_nystrom_plan_destroy(&plan);
    coh_ctx_destroy(&ctx);
    coh_nystrom_synthetic_destroy(&gen);
    free(ci);
    free(ri);
    free(cols);
    free(rows);
    return 3;
  }
  const coh_nystrom_plan_info *info = coh_nystrom_plan_get_info(plan);
  const int k = info->rank_kept[0];
  const double flops = best.gemm_flops;
  const double ob = openblas_time(m, k, K, repeats) + openblas_time(m, n, k, repeats);
  const int b = block_rows ? block_rows : info->block_rows;
  const double obb = openblas_blocked_time(m, n, K, k, b, repeats);
  double cb = no_clblast ? NAN : clblast_time(ctx, m, k, K, repeats);
  if (isfinite(cb)) cb += clblast_time(ctx, m, n, k, repeats);
  const double engine_gf = flops / best_gemm / 1e9, ob_gf = flops / ob / 1e9;
  const double obb_gf = flops / obb / 1e9;
  const double cb_gf = isfinite(cb) ? flops / cb / 1e9 : NAN;
  const double peer = isfinite(cb_gf) && cb_gf > ob_gf ? cb_gf : ob_gf;
  const char *id = coh_ctx_device(ctx)->id;
  if (json) {
    printf("{\"bench\": \"nystrom.reconstruct\", \"device\": \"%s\", \"gemm_route\": \"%s\", "
           "\"m\": %d, \"n\": %d, \"samples\": %d, \"rank\": %d, \"block_rows\": %d, "
           "\"gemm_gflop\": %.4f, \"engine_seconds\": %.6f, \"engine_gemm_seconds\": %.6f, "
           "\"engine_map_seconds\": %.6f, \"engine_gemm_gflops\": %.3f, \"rows_per_second\": "
           "%.1f, \"openblas_seconds\": %.6f, \"openblas_gflops\": %.3f, "
           "\"openblas_blocked_seconds\": %.6f, \"openblas_blocked_gflops\": %.3f, ",
           id, info->gemm_route, m, n, K, k, b, flops / 1e9, best_seconds, best_gemm, best_map,
           engine_gf, m / best_seconds, ob, ob_gf, obb, obb_gf);
    if (isfinite(cb))
      printf("\"clblast_seconds\": %.6f, \"clblast_gflops\": %.3f, ", cb, cb_gf);
    else
      printf("\"clblast_seconds\": null, \"clblast_gflops\": null, ");
    printf("\"gemm_ratio_to_best_peer\": %.3f, \"gemm_ratio_to_openblas_blocked\": %.3f}\n",
           engine_gf / peer, engine_gf / obb_gf);
  } else {
    printf("nystrom.reconstruct: T %d x %d from %d samples (rank %d) on %s, GEMM route %s, "
           "%d-row blocks, best of %d\n",
           m, n, K, k, id, info->gemm_route, block_rows ? block_rows : info->block_rows, repeats);
    printf("  engine    total %8.3f s  (%9.0f rows/s)   GEMM %8.3f s %8.2f GFLOP/s   inverse "
           "map %8.3f s (%.2f ns/entry)\n",
           best_seconds, m / best_seconds, best_gemm, engine_gf, best_map,
           1e9 * best_map / ((double)m * n));
    printf(
        "  OpenBLAS  sgemm %8.3f s                      %8.2f GFLOP/s   (one call per product)\n",
        ob, ob_gf);
    printf(
        "  OpenBLAS  sgemm %8.3f s                      %8.2f GFLOP/s   (in the engine's blocks)\n",
        obb, obb_gf);
    if (isfinite(cb))
      printf("  CLBlast   sgemm %8.3f s                      %8.2f GFLOP/s\n", cb, cb_gf);
    else
      printf("  CLBlast   not run (%s)\n", no_clblast ? "--no-clblast" : "no OpenCL device");
    printf("  ratio engine GEMM / best single-call peer = %.2f; / OpenBLAS in the same blocks = "
           "%.2f\n",
           engine_gf / peer, engine_gf / obb_gf);
  }
  coh_nystrom_plan_destroy(&plan);
  coh_ctx_destroy(&ctx);
  coh_nystrom_synthetic_destroy(&gen);
  free(ci);
  free(ri);
  free(cols);
  free(rows);
  return 0;
}
