/* Benchmark: the multigrid diffusion solver on the heterogeneous n^3 problem of
 * bench/diffusion_problem.h to a relative residual of 1e-6, in one run: the engine on its OpenCL
 * device and on cpu-ref, and hypre (Struct PCG+PFMG and PFMG, on as many MPI ranks as the device
 * has compute units) on the same matrix and right-hand side. Prints a table (or --json) with
 * setup, solve and build times, iterations, convergence factors (the engine's default solver, PCG
 * from the full-multigrid start, which the ratios use; PCG from zero and V-cycles beside it), the
 * ratios of setup + solve,
 * per-cycle time against the bandwidth bound of the byte model (docs/diffusion-solver.md; the
 * bandwidth is measured here with a triad kernel), and bytes per unknown (device buffers, and
 * process RSS growth). Timings on a shared machine are noisy: each engine solve runs --repeats
 * times and the fastest is reported; hypre runs once per --repeats too.
 * usage: bench_diffusion [--size N] [--device D] [--ranks R] [--repeats K] [--smooth S]
 *                        [--no-hypre] [--no-cpu-ref] [--json]   (--smooth: PCG-V(S,S), default 2)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <coh/coh.h>

#include "diffusion_problem.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double rss_bytes(void) {
  long pages = 0, resident = 0;
  FILE *f = fopen("/proc/self/statm", "r");
  if (!f) return 0.0;
  if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
  fclose(f);
  return (double)resident * (double)sysconf(_SC_PAGESIZE);
}

/* Triad c = a + s b on the context's device (OpenCL) or in C (cpu-ref): GB/s, best of 10, 12
 * bytes per element (two reads, one write). */
static const char *triad_source =
    "__kernel void triad(__global const float *a, __global const float *b, __global float *c,\n"
    "                    float s) { size_t i = get_global_id(0); c[i] = a[i] + s * b[i]; }\n";

static double bandwidth(coh_ctx *ctx) {
  const size_t n = (size_t)1 << 24;
  double best = 0.0;
  if (coh_ctx_backend(ctx) == COH_BACKEND_CPU_REF) {
    float *a = malloc(n * 4), *b = malloc(n * 4), *c = malloc(n * 4);
    if (!a || !b || !c) return 0.0;
    for (size_t i = 0; i < n; i++)
      a[i] = b[i] = c[i] = 1.0f;
    for (int r = 0; r < 10; r++) {
      double t0 = now();
      for (size_t i = 0; i < n; i++)
        c[i] = a[i] + 0.5f * b[i];
      double t = now() - t0;
      if (12.0 * n / t > best) best = 12.0 * n / t;
      a[r] = c[n - 1 - r]; /* keep the loop */
    }
    free(a);
    free(b);
    free(c);
    return best / 1e9;
  }
  cl_context cc = coh_ctx_cl_context(ctx);
  cl_command_queue q = coh_ctx_cl_queue(ctx);
  cl_device_id dev;
  cl_int err = clGetCommandQueueInfo(q, CL_QUEUE_DEVICE, sizeof dev, &dev, NULL);
  cl_program prog = clCreateProgramWithSource(cc, 1, &triad_source, NULL, &err);
  if (err || clBuildProgram(prog, 1, &dev, "", NULL, NULL)) return 0.0;
  cl_kernel k = clCreateKernel(prog, "triad", &err);
  cl_mem m[3];
  for (int i = 0; i < 3; i++) {
    m[i] = clCreateBuffer(cc, CL_MEM_READ_WRITE, n * 4, NULL, &err);
    float one = 1.0f;
    clEnqueueFillBuffer(q, m[i], &one, sizeof one, 0, n * 4, 0, NULL, NULL);
  }
  float s = 0.5f;
  for (int i = 0; i < 3; i++)
    clSetKernelArg(k, (cl_uint)i, sizeof(cl_mem), &m[i]);
  clSetKernelArg(k, 3, sizeof s, &s);
  const size_t global = n, local = 256;
  for (int r = 0; r < 11; r++) {
    clFinish(q);
    double t0 = now();
    clEnqueueNDRangeKernel(q, k, 1, NULL, &global, &local, 0, NULL, NULL);
    clFinish(q);
    double t = now() - t0;
    if (r > 0 && 12.0 * n / t > best) best = 12.0 * n / t; /* the first run compiles */
  }
  for (int i = 0; i < 3; i++)
    clReleaseMemObject(m[i]);
  clReleaseKernel(k);
  clReleaseProgram(prog);
  return best / 1e9;
}

typedef struct engine_run {
  char id[32], name[256];
  int ok;
  coh_diffusion_plan_info info;
  coh_diffusion_report pcg, pcg_zero, vcycle; /* pcg: the default, from the full-multigrid start */
  double plan_seconds;                        /* wall clock of plan creation, build included */
  double bandwidth_gbs, rss_per_unknown;
} engine_run;

/* Plan and solve `repeats` times; keeps the fastest setup + solve (PCG from the full-multigrid
 * start, the default), the fastest PCG solve from zero and the fastest V-cycle solve. b is the
 * engine's right-hand side. */
static int run_engine(const char *device, coh_diffusion_precision precision, int n,
                      const float *kappa, const float *mu, const float *b, int repeats, int smooth,
                      engine_run *out, float *stencil) {
  memset(out, 0, sizeof *out);
  const coh_grid g = {n, n, n, 1.0 / n, 1.0 / n, 1.0 / n};
  const size_t nodes = coh_grid_nodes(&g);
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  coh_ctx *ctx = NULL;
  float *phi = calloc(nodes, sizeof *phi);
  int st = coh_ctx_create(&ctx, device);
  if (st || !phi) goto done;
  snprintf(out->id, sizeof out->id, "%s", coh_ctx_device(ctx)->id);
  snprintf(out->name, sizeof out->name, "%s", coh_ctx_device(ctx)->name);
  out->bandwidth_gbs = bandwidth(ctx);
  double best = INFINITY, first_build = 0.0;
  for (int r = 0; r < repeats && !st; r++) {
    coh_diffusion_plan *plan = NULL;
    const double rss0 = rss_bytes(), t0 = now();
    coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
    po.precision = precision;
    st = coh_diffusion_plan_create_with(ctx, &g, C, 1, kappa, mu, &po, &plan);
    const double t1 = now();
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = COH_DIFFUSION_FMG_PCG;
    o.pre_smooth = o.post_smooth = smooth;
    coh_diffusion_report pcg, pcg0, vc;
    if (!st) st = coh_diffusion_plan_solve(plan, 1, b, phi, &o, &pcg);
    o.solver = COH_DIFFUSION_PCG;
    if (!st) st = coh_diffusion_plan_solve(plan, 1, b, phi, &o, &pcg0);
    o.solver = COH_DIFFUSION_VCYCLE;
    o.pre_smooth = o.post_smooth = -1;
    if (!st) st = coh_diffusion_plan_solve(plan, 1, b, phi, &o, &vc);
    coh_diffusion_plan_info info;
    if (!st) st = coh_diffusion_plan_get_info(plan, &info);
    if (!st && r == 0 && stencil) st = coh_diffusion_plan_get_stencil(plan, 0, stencil);
    const double rss1 = rss_bytes();
    coh_diffusion_plan_destroy(&plan);
    if (st) break;
    if (r == 0 || info.setup_seconds + pcg.seconds < best) {
      best = info.setup_seconds + pcg.seconds;
      out->info = info;
      out->pcg = pcg;
      out->plan_seconds = t1 - t0;
      out->rss_per_unknown = (rss1 - rss0) / (double)nodes;
    }
    if (r == 0 || vc.seconds < out->vcycle.seconds) out->vcycle = vc;
    if (r == 0 || pcg0.seconds < out->pcg_zero.seconds) out->pcg_zero = pcg0;
    if (r == 0) first_build = info.build_seconds; /* later plans find the kernels built */
  }
  out->info.build_seconds = first_build;
  out->ok = !st;
done:
  if (st)
    fprintf(stderr, "bench_diffusion: %s: %s: %s\n", device ? device : "default",
            coh_status_name(st), coh_last_error());
  free(phi);
  coh_ctx_destroy(&ctx);
  return st;
}

typedef struct hypre_run {
  int ok, ranks;
  double assembly, setup[2], solve[2], residual[2], factor[2];
  int iterations[2];
} hypre_run;

static int json_number(const char *text, const char *section, const char *key, double *v) {
  const char *s = section ? strstr(text, section) : text;
  if (!s) return 0;
  char pattern[64];
  snprintf(pattern, sizeof pattern, "\"%s\": ", key);
  const char *p = strstr(s, pattern);
  return p && sscanf(p + strlen(pattern), "%lf", v) == 1;
}

/* Writes the engine's matrix and b, runs the peer under mpirun, parses its JSON. */
static void run_hypre(const char *self, int n, const float *stencil, const float *b, int ranks,
                      int repeats, hypre_run *out) {
  memset(out, 0, sizeof *out);
  char dir[4096], peer[4096 + 64], file[] = "/tmp/coh_bench_diffusion_XXXXXX";
  snprintf(dir, sizeof dir, "%s", self);
  char *slash = strrchr(dir, '/');
  if (slash)
    *slash = '\0';
  else
    snprintf(dir, sizeof dir, ".");
  snprintf(peer, sizeof peer, "%s/diffusion_hypre_peer", dir);
  if (access(peer, X_OK) != 0) {
    fprintf(stderr, "bench_diffusion: no %s (hypre was not found at build time): no hypre column\n",
            peer);
    return;
  }
  int fd = mkstemp(file);
  FILE *f = fd >= 0 ? fdopen(fd, "wb") : NULL;
  if (!f) return;
  const size_t nodes = (size_t)n * n * n;
  const int dims[3] = {n, n, n};
  fwrite(BENCH_DIFFUSION_MAGIC, 1, 8, f);
  fwrite(dims, sizeof(int), 3, f);
  fwrite(stencil, sizeof(float), 4 * nodes, f);
  fwrite(b, sizeof(float), nodes, f);
  fclose(f);
  for (int r = 0; r < repeats; r++) {
    char cmd[16384], text[8192];
    snprintf(cmd, sizeof cmd,
             "mpirun --allow-run-as-root --oversubscribe -np %d '%s' '%s' 1e-6 2>/dev/null", ranks,
             peer, file);
    FILE *p = popen(cmd, "r");
    size_t len = p ? fread(text, 1, sizeof text - 1, p) : 0;
    int rc = p ? pclose(p) : -1;
    text[len] = '\0';
    hypre_run h;
    memset(&h, 0, sizeof h);
    double v;
    h.ranks = ranks;
    h.ok = rc == 0 && json_number(text, NULL, "assembly_seconds", &h.assembly);
    const char *sec[2] = {"\"pcg_pfmg\"", "\"pfmg\""};
    for (int w = 0; w < 2 && h.ok; w++) {
      h.ok &= json_number(text, sec[w], "setup_seconds", &h.setup[w]);
      h.ok &= json_number(text, sec[w], "solve_seconds", &h.solve[w]);
      h.ok &= json_number(text, sec[w], "residual", &h.residual[w]);
      h.ok &= json_number(text, sec[w], "convergence_factor", &h.factor[w]);
      h.ok &= json_number(text, sec[w], "iterations", &v);
      h.iterations[w] = (int)v;
    }
    if (!h.ok) {
      fprintf(stderr, "bench_diffusion: the hypre run failed (exit %d): %s\n", rc, text);
      break;
    }
    if (!out->ok || h.setup[0] + h.solve[0] < out->setup[0] + out->solve[0]) *out = h;
  }
  remove(file);
}

static const char *precision_name(const engine_run *e) {
  return e->info.precision == COH_DIFFUSION_FLOAT_FLOAT ? "float-float" : "double";
}

static void print_engine_json(const engine_run *e) {
  const coh_diffusion_report *p = &e->pcg;
  const double cycle = p->cycles ? p->cycle_seconds / p->cycles : 0.0;
  const double bound = e->bandwidth_gbs > 0 ? p->bytes_per_cycle / (e->bandwidth_gbs * 1e9) : 0.0;
  printf("{\"device\": \"%s\", \"device_name\": \"%s\", \"build_seconds\": %.4f, "
         "\"setup_seconds\": %.4f, \"solve_seconds\": %.4f, \"iterations\": %d, \"residual\": "
         "%.3g, \"convergence_factor\": %.4f, \"solver\": \"fmg-pcg\", \"pcg_from_zero\": "
         "{\"solve_seconds\": %.4f, \"iterations\": %d, \"convergence_factor\": %.4f, "
         "\"residual\": %.3g}, \"vcycle\": {\"solve_seconds\": %.4f, \"cycles\": %d, "
         "\"convergence_factor\": %.4f, \"residual\": %.3g}, \"cycle_seconds\": %.6f, "
         "\"bytes_per_cycle\": %.0f, \"bandwidth_gbs\": %.2f, \"bound_seconds\": %.6f, "
         "\"cycle_over_bound\": %.2f, \"device_bytes_per_unknown\": %.2f, "
         "\"rss_bytes_per_unknown\": %.2f, \"precision\": \"%s\"}",
         e->id, e->name, e->info.build_seconds, e->info.setup_seconds, p->seconds, p->cycles,
         p->residual, p->convergence_factor, e->pcg_zero.seconds, e->pcg_zero.cycles,
         e->pcg_zero.convergence_factor, e->pcg_zero.residual, e->vcycle.seconds, e->vcycle.cycles,
         e->vcycle.convergence_factor, e->vcycle.residual, cycle, p->bytes_per_cycle,
         e->bandwidth_gbs, bound, bound > 0 ? cycle / bound : 0.0, e->info.bytes_per_unknown,
         e->rss_per_unknown, precision_name(e));
}

static void print_engine_row(const engine_run *e) {
  const coh_diffusion_report *p = &e->pcg;
  const double cycle = p->cycles ? p->cycle_seconds / p->cycles : 0.0;
  const double bound = e->bandwidth_gbs > 0 ? p->bytes_per_cycle / (e->bandwidth_gbs * 1e9) : 0.0;
  printf("  engine %-8s FMG+PCG-V(%d,%d) %2d it  factor %.3f  setup %7.3f s  solve %7.3f s  "
         "total %7.3f s  (build %.2f s; phi in %s)\n",
         e->id, p->pre_smooth, p->post_smooth, p->cycles, p->convergence_factor,
         e->info.setup_seconds, p->seconds, e->info.setup_seconds + p->seconds,
         e->info.build_seconds, precision_name(e));
  printf("  engine %-8s PCG-V(%d,%d)     %2d it  factor %.3f  from 0          solve %7.3f s\n",
         e->id, e->pcg_zero.pre_smooth, e->pcg_zero.post_smooth, e->pcg_zero.cycles,
         e->pcg_zero.convergence_factor, e->pcg_zero.seconds);
  printf("  engine %-8s V(%d,%d)         %2d cy  factor %.3f                  solve %7.3f s\n",
         e->id, e->vcycle.pre_smooth, e->vcycle.post_smooth, e->vcycle.cycles,
         e->vcycle.convergence_factor, e->vcycle.seconds);
  printf("      per PCG iteration %.2f ms; byte model %.1f MB at the measured %.1f GB/s = %.2f ms "
         "bound: %.2fx the bound\n",
         1e3 * cycle, p->bytes_per_cycle / 1e6, e->bandwidth_gbs, 1e3 * bound,
         bound > 0 ? cycle / bound : 0.0);
  printf("      memory: %.1f device bytes per unknown (plan buffers), RSS grew %.1f bytes per "
         "unknown\n",
         e->info.bytes_per_unknown, e->rss_per_unknown);
}

/* Several right-hand sides: the quarter-face light mirrored in x, y and both (4 distinct
 * problems, b for `count` of them), solved by PCG on one plan one at a time and on a plan that
 * batches them into the same launches. Solve seconds of all (setup apart), the best of
 * `repeats`, and the batched plan's device bytes per unknown. */
typedef struct batch_run {
  int ok, count, cycles_single, cycles_batched;
  double single_seconds, batched_seconds, bytes_per_unknown;
} batch_run;

static void run_batch(const char *device, int n, const float *kappa, const float *mu,
                      const float *light, int count, int repeats, batch_run *out) {
  memset(out, 0, sizeof *out);
  out->count = count;
  const coh_grid g = {n, n, n, 1.0 / n, 1.0 / n, 1.0 / n};
  const size_t nodes = coh_grid_nodes(&g), nf = (size_t)n * n;
  const double C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  coh_ctx *ctx = NULL;
  coh_diffusion_plan *single = NULL, *batched = NULL;
  float *b = calloc((size_t)count * nodes, sizeof *b), *phi = calloc((size_t)count * nodes, 4),
        *mirrored = malloc(nf * sizeof *mirrored);
  coh_diffusion_report *rep = calloc((size_t)count, sizeof *rep);
  int st = !b || !phi || !mirrored || !rep;
  if (!st) st = coh_ctx_create(&ctx, device);
  for (int r = 0; r < count && !st; r++) {
    for (int j = 0; j < n; j++)
      for (int i = 0; i < n; i++)
        mirrored[(size_t)j * n + i] =
            light[(size_t)((r & 2) ? n - 1 - j : j) * n + (size_t)((r & 1) ? n - 1 - i : i)];
    st = coh_diffusion_rhs_light(ctx, &g, C, COH_DIFFUSION_FRONT, mirrored, b + r * nodes);
  }
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  if (!st) st = coh_diffusion_plan_create_with(ctx, &g, C, 1, kappa, mu, &po, &single);
  po.batch = count;
  if (!st) st = coh_diffusion_plan_create_with(ctx, &g, C, 1, kappa, mu, &po, &batched);
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  for (int k = 0; k < repeats && !st; k++)
    for (int w = 0; w < 2 && !st; w++) {
      const double t0 = now();
      st = coh_diffusion_plan_solve(w ? batched : single, count, b, phi, &o, rep);
      const double t = now() - t0;
      int cycles = 0;
      for (int r = 0; r < count; r++)
        cycles += rep[r].cycles;
      double *best = w ? &out->batched_seconds : &out->single_seconds;
      if (k == 0 || t < *best) *best = t;
      *(w ? &out->cycles_batched : &out->cycles_single) = cycles;
    }
  coh_diffusion_plan_info info;
  if (!st) st = coh_diffusion_plan_get_info(batched, &info);
  if (!st) out->bytes_per_unknown = info.bytes_per_unknown;
  out->ok = !st;
  if (st)
    fprintf(stderr, "bench_diffusion: batch of %d: %s: %s\n", count, coh_status_name(st),
            coh_last_error());
  coh_diffusion_plan_destroy(&single);
  coh_diffusion_plan_destroy(&batched);
  coh_ctx_destroy(&ctx);
  free(b);
  free(phi);
  free(mirrored);
  free(rep);
}

int main(int argc, char **argv) {
  const char *device = NULL;
  int n = 128, json = 0, hypre = 1, cpu_ref = 1, float_float = 1, repeats = 2, ranks = 0,
      smooth = 2, batch = 4;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--size") && i + 1 < argc)
      n = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--device") && i + 1 < argc)
      device = argv[++i];
    else if (!strcmp(argv[i], "--ranks") && i + 1 < argc)
      ranks = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--repeats") && i + 1 < argc)
      repeats = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--smooth") && i + 1 < argc)
      smooth = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--batch") && i + 1 < argc)
      batch = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--no-hypre"))
      hypre = 0;
    else if (!strcmp(argv[i], "--no-cpu-ref"))
      cpu_ref = 0;
    else if (!strcmp(argv[i], "--no-float-float"))
      float_float = 0;
    else if (!strcmp(argv[i], "--json"))
      json = 1;
    else {
      fprintf(stderr, "usage: bench_diffusion [--size N] [--device D] [--ranks R] [--repeats K] "
                      "[--smooth S] [--batch B] [--no-hypre] [--no-cpu-ref] [--no-float-float] "
                      "[--json]\n");
      return 2;
    }
  }
  if (n < 8 || repeats < 1 || smooth < 1 || smooth > 8 || batch < 0 || batch > 64) {
    fprintf(stderr, "bench_diffusion: --size must be >= 8, --repeats >= 1, --smooth 1..8, "
                    "--batch 0..64 (0: none)\n");
    return 2;
  }
  const size_t nodes = (size_t)n * n * n;
  float *kappa = malloc(nodes * 4), *mu = malloc(nodes * 4), *light = malloc((size_t)n * n * 4),
        *b = calloc(nodes, 4), *stencil = malloc(4 * nodes * 4);
  if (!kappa || !mu || !light || !b || !stencil) return 3;
  bench_diffusion_problem(n, kappa, mu, light);
  const coh_grid g = {n, n, n, 1.0 / n, 1.0 / n, 1.0 / n};
  coh_ctx *ref = NULL;
  int st = coh_ctx_create(&ref, "cpu-ref");
  if (!st)
    st = coh_diffusion_rhs_light(ref, &g, coh_boundary_constant(1.3, COH_FDR_GROENHUIS),
                                 COH_DIFFUSION_FRONT, light, b);
  coh_ctx_destroy(&ref);
  if (st) {
    fprintf(stderr, "bench_diffusion: %s\n", coh_last_error());
    return 3;
  }
  engine_run dev, cpu, ff;
  memset(&cpu, 0, sizeof cpu);
  memset(&ff, 0, sizeof ff);
  if (run_engine(device, COH_DIFFUSION_PRECISION_AUTO, n, kappa, mu, b, repeats, smooth, &dev,
                 stencil))
    return 3;
  /* The float-float path (devices without fp64) on the same device, when it has fp64 too. */
  if (float_float && dev.info.precision == COH_DIFFUSION_DOUBLE)
    run_engine(device, COH_DIFFUSION_FLOAT_FLOAT, n, kappa, mu, b, repeats, smooth, &ff, NULL);
  if (cpu_ref)
    run_engine("cpu-ref", COH_DIFFUSION_PRECISION_AUTO, n, kappa, mu, b, 1, smooth, &cpu, NULL);
  batch_run bt;
  memset(&bt, 0, sizeof bt);
  if (batch > 1) run_batch(device, n, kappa, mu, light, batch, repeats, &bt);
  if (!ranks) {
    coh_ctx *c = NULL;
    ranks = coh_ctx_create(&c, device) ? 2 : (int)coh_ctx_device(c)->compute_units;
    coh_ctx_destroy(&c);
    if (ranks < 1) ranks = 1;
  }
  hypre_run hy;
  memset(&hy, 0, sizeof hy);
  if (hypre) run_hypre(argv[0], n, stencil, b, ranks, repeats, &hy);

  const double engine_total = dev.info.setup_seconds + dev.pcg.seconds;
  if (json) {
    printf(
        "{\"bench\": \"diffusion\", \"size\": %d, \"unknowns\": %zu, \"tol\": 1e-6, \"engine\": ",
        n, nodes);
    print_engine_json(&dev);
    if (cpu.ok) {
      printf(", \"cpu_ref\": ");
      print_engine_json(&cpu);
    }
    if (bt.ok)
      printf(", \"batch\": {\"right_hand_sides\": %d, \"single_solve_seconds\": %.4f, "
             "\"batched_solve_seconds\": %.4f, \"speedup\": %.3f, \"cycles_single\": %d, "
             "\"cycles_batched\": %d, \"device_bytes_per_unknown\": %.2f}",
             bt.count, bt.single_seconds, bt.batched_seconds,
             bt.single_seconds / bt.batched_seconds, bt.cycles_single, bt.cycles_batched,
             bt.bytes_per_unknown);
    if (ff.ok) {
      printf(", \"engine_float_float\": ");
      print_engine_json(&ff);
      printf(", \"float_float_over_engine\": %.3f",
             (ff.info.setup_seconds + ff.pcg.seconds) / engine_total);
    }
    if (hy.ok) {
      printf(", \"hypre\": {\"ranks\": %d, \"assembly_seconds\": %.4f", hy.ranks, hy.assembly);
      const char *names[2] = {"pcg_pfmg", "pfmg"};
      for (int w = 0; w < 2; w++)
        printf(", \"%s\": {\"setup_seconds\": %.4f, \"solve_seconds\": %.4f, \"iterations\": %d, "
               "\"residual\": %.3g, \"convergence_factor\": %.4f, \"ratio_to_engine\": %.3f}",
               names[w], hy.setup[w], hy.solve[w], hy.iterations[w], hy.residual[w], hy.factor[w],
               (hy.setup[w] + hy.solve[w]) / engine_total);
      printf("}");
    } else {
      printf(", \"hypre\": null");
    }
    if (cpu.ok)
      printf(", \"cpu_ref_over_engine\": %.3f",
             (cpu.info.setup_seconds + cpu.pcg.seconds) / engine_total);
    printf("}\n");
  } else {
    printf("diffusion: %d^3 heterogeneous (8^3 blocks, sigma_s' 1..10, sigma_a 0.01..0.1 per mm, "
           "h = 1/%d mm, quarter-face light), to ||b-Ax||/||b|| <= 1e-6\n",
           n, n);
    print_engine_row(&dev);
    if (ff.ok) print_engine_row(&ff);
    if (cpu.ok) print_engine_row(&cpu);
    if (hy.ok) {
      for (int w = 0; w < 2; w++)
        printf("  hypre %s %d ranks: %2d it  factor %.3f  setup %7.3f s  solve %7.3f s  total "
               "%7.3f s  (assembly %.3f s; residual %.2g)\n",
               w ? "PFMG    " : "PCG+PFMG", hy.ranks, hy.iterations[w], hy.factor[w], hy.setup[w],
               hy.solve[w], hy.setup[w] + hy.solve[w], hy.assembly, hy.residual[w]);
      printf("  ratio (setup + solve): hypre PCG+PFMG / engine %s = %.2f, hypre PFMG / engine = "
             "%.2f\n",
             dev.id, (hy.setup[0] + hy.solve[0]) / engine_total,
             (hy.setup[1] + hy.solve[1]) / engine_total);
    } else {
      printf("  hypre: not run (no peer binary, --no-hypre, or it failed)\n");
    }
    if (cpu.ok)
      printf("  ratio (setup + solve): cpu-ref / engine %s = %.2f\n", dev.id,
             (cpu.info.setup_seconds + cpu.pcg.seconds) / engine_total);
    if (ff.ok)
      printf("  ratio (setup + solve): float-float / double on %s = %.2f\n", dev.id,
             (ff.info.setup_seconds + ff.pcg.seconds) / engine_total);
    if (bt.ok)
      printf("  %d right-hand sides (mirrored lights), PCG solve on %s: one at a time %.3f s "
             "(%d iterations), batched %.3f s (%d): %.2fx; batched plan %.1f device bytes per "
             "unknown\n",
             bt.count, dev.id, bt.single_seconds, bt.cycles_single, bt.batched_seconds,
             bt.cycles_batched, bt.single_seconds / bt.batched_seconds, bt.bytes_per_unknown);
  }
  free(kappa);
  free(mu);
  free(light);
  free(b);
  free(stencil);
  return 0;
}
