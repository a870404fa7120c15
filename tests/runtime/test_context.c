/* Contexts, device choice, buffers, kernel builds and errors, on the back end $COH_DEVICE names. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "coh/coh.h"

static void check_device_list(void) {
  coh_device_info *devs = NULL;
  size_t n = 0;
  CHECK_OK(coh_devices_list(&devs, &n));
  CHECK(n >= 1 && strcmp(devs[n - 1].id, "cpu-ref") == 0, "cpu-ref must be listed last");
  int defaults = 0;
  for (size_t i = 0; i < n; i++) {
    defaults += devs[i].is_default;
    if (i + 1 < n) {
      char id[32];
      snprintf(id, sizeof id, "cl:%zu", i);
      CHECK(strcmp(devs[i].id, id) == 0, "device %zu has id %s", i, devs[i].id);
      CHECK(devs[i].max_alloc_bytes > 0 && devs[i].global_mem_bytes > 0, "%s lacks sizes",
            devs[i].id);
    }
  }
  CHECK(defaults == 1, "%d defaults", defaults);
  coh_devices_free(&devs);
  CHECK(devs == NULL);
  coh_devices_free(NULL);
}

static void check_names(void) {
  coh_ctx *ctx = NULL;
  CHECK_FAILS_WITH(coh_ctx_create(&ctx, "cl:999"), COH_ERROR_NO_DEVICE);
  CHECK(ctx == NULL);
  CHECK(strstr(coh_last_error(), "cl:999") != NULL, "message: %s", coh_last_error());
  CHECK_FAILS_WITH(coh_ctx_create(&ctx, "gpu"), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_ctx_create(&ctx, "cl:no-such-device-name"), COH_ERROR_NO_DEVICE);
  CHECK_OK(coh_ctx_create(&ctx, "cpu-ref"));
  CHECK(ctx && coh_ctx_backend(ctx) == COH_BACKEND_CPU_REF);
  coh_ctx_destroy(&ctx);
  CHECK(ctx == NULL);
  coh_ctx_destroy(&ctx);
  coh_ctx_destroy(NULL);
  CHECK(strcmp(coh_status_name(-30), "CL_INVALID_VALUE") == 0);
  CHECK(strcmp(coh_status_name(COH_ERROR_BAD_INPUT), "COH_ERROR_BAD_INPUT") == 0);
  CHECK(coh_status_exit_code(COH_ERROR_BAD_INPUT) == 2 && coh_status_exit_code(-5) == 3);
  /* A device the user names and the machine lacks is bad input, not a device failure. */
  CHECK(coh_status_exit_code(COH_ERROR_NO_DEVICE) == 2);
  CHECK(coh_status_exit_code(COH_ERROR_INTERNAL) == 3);
}

static void check_buffers(coh_ctx *ctx) {
  enum { N = 1001 };
  float src[N], dst[N];
  for (int i = 0; i < N; i++)
    src[i] = (float)i * 0.5f - 7.0f;
  coh_buffer *buf = NULL;
  CHECK_OK(coh_buffer_create(ctx, sizeof src, &buf));
  CHECK_OK(coh_buffer_write(ctx, buf, 0, sizeof src, src));
  memset(dst, 0, sizeof dst);
  CHECK_OK(coh_buffer_read(ctx, buf, 0, sizeof dst, dst));
  CHECK(memcmp(src, dst, sizeof src) == 0, "buffer round trip differs");
  CHECK_OK(coh_buffer_read(ctx, buf, 40, 8, dst));
  CHECK(dst[0] == src[10] && dst[1] == src[11], "offset read");
  CHECK_FAILS_WITH(coh_buffer_read(ctx, buf, sizeof src - 4, 8, dst), COH_ERROR_INVALID_ARGUMENT);
  /* zeroing a byte range that starts and ends inside floats: exactly those bytes */
  CHECK_OK(coh_buffer_fill_zero(ctx, buf, 401, 799));
  CHECK_OK(coh_buffer_read(ctx, buf, 0, sizeof dst, dst));
  size_t wrong = 0;
  for (size_t b = 0; b < sizeof src; b++) {
    const unsigned char want = b >= 401 && b < 1200 ? 0 : ((const unsigned char *)src)[b];
    wrong += ((const unsigned char *)dst)[b] != want;
  }
  CHECK(wrong == 0, "coh_buffer_fill_zero: %zu bytes wrong", wrong);
  CHECK_OK(coh_buffer_fill_zero(ctx, buf, sizeof src, 0));
  CHECK_FAILS_WITH(coh_buffer_fill_zero(ctx, buf, sizeof src - 4, 8), COH_ERROR_INVALID_ARGUMENT);
  CHECK(coh_buffer_size(buf) == sizeof src);
  coh_buffer_destroy(&buf);
  CHECK(buf == NULL);
  CHECK_FAILS_WITH(coh_buffer_create(ctx, 0, &buf), COH_ERROR_INVALID_ARGUMENT);
  if (coh_ctx_backend(ctx) == COH_BACKEND_OPENCL) {
    uint64_t limit = coh_ctx_device(ctx)->max_alloc_bytes;
    CHECK_FAILS_WITH(coh_buffer_create(ctx, (size_t)limit + 1, &buf), COH_ERROR_OUT_OF_MEMORY);
    CHECK(strstr(coh_last_error(), "CL_DEVICE_MAX_MEM_ALLOC_SIZE") != NULL, "%s", coh_last_error());
  }
}

/* A broken kernel file in COH_KERNEL_DIR: the error carries the OpenCL build log. */
static void check_build_failure(coh_ctx *unused) {
  (void)unused;
  char dir[] = "/tmp/coh-kernels-XXXXXX";
  if (!mkdtemp(dir)) {
    CHECK(0, "mkdtemp failed");
    return;
  }
  char path[256];
  snprintf(path, sizeof path, "%s/diffusion_operator.cl", dir);
  FILE *f = fopen(path, "w");
  fprintf(f, "__kernel void coh_diffusion_apply(__global float *y) { y[0] = undeclared_thing; }\n");
  fclose(f);
  setenv("COH_KERNEL_DIR", dir, 1);
  coh_ctx *ctx = NULL;
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  if (ctx && coh_ctx_backend(ctx) == COH_BACKEND_OPENCL) {
    coh_grid g = {3, 3, 3, 1, 1, 1};
    float k[27], m[27], x[27], y[27];
    for (int i = 0; i < 27; i++)
      k[i] = m[i] = x[i] = 1;
    CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y), COH_ERROR_KERNEL_BUILD);
    CHECK(strstr(coh_last_error(), "undeclared_thing") != NULL, "no build log in: %s",
          coh_last_error());
  }
  coh_ctx_destroy(&ctx);
  unsetenv("COH_KERNEL_DIR");
  unlink(path);
  rmdir(dir);
}

/* A command whose wait list fails never completes: the context must report it and go on, not
 * hang on it in later commands (the suite's timeout catches a hang). */
static void check_failed_wait_list(coh_ctx *ctx) {
  if (coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) return;
  const coh_grid g = {5, 4, 3, 1, 1, 1};
  const size_t bytes = coh_grid_nodes(&g) * sizeof(float);
  float host[60];
  for (int i = 0; i < 60; i++)
    host[i] = 1.0f;
  coh_buffer *b[4] = {NULL, NULL, NULL, NULL};
  for (int i = 0; i < 4; i++) {
    CHECK_OK(coh_buffer_create(ctx, bytes, &b[i]));
    CHECK_OK(coh_buffer_write(ctx, b[i], 0, bytes, host));
  }
  cl_int err;
  cl_event gate = clCreateUserEvent(coh_ctx_cl_context(ctx), &err);
  CHECK(err == CL_SUCCESS, "clCreateUserEvent: %d", err);
  cl_event done = NULL;
  CHECK_OK(coh_diffusion_apply_enqueue(ctx, &g, 2.6, b[0], b[1], b[2], b[3], 1, &gate, &done));
  clSetUserEventStatus(gate, -1);
  CHECK(coh_ctx_finish(ctx) != COH_SUCCESS, "finish after a failed wait list succeeded");
  /* Both must return; a read may succeed (the buffer still exists) but must not wait forever. */
  coh_clear_error();
  (void)coh_buffer_read(ctx, b[3], 0, bytes, host);
  CHECK_OK(coh_diffusion_apply_enqueue(ctx, &g, 2.6, b[0], b[1], b[2], b[3], 0, NULL, NULL));
  CHECK_OK(coh_buffer_read(ctx, b[3], 0, bytes, host));
  CHECK_OK(coh_ctx_finish(ctx));
  if (done) clReleaseEvent(done);
  clReleaseEvent(gate);
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&b[i]);
}

/* Buffers of one context are refused by another with a message (not a CL error deep inside). */
static void check_foreign_buffer(coh_ctx *ctx) {
  coh_ctx *other = NULL;
  CHECK_OK(coh_ctx_create(&other, coh_ctx_backend(ctx) == COH_BACKEND_OPENCL ? "cpu-ref" : "cl:0"));
  if (!other) return;
  coh_buffer *b = NULL;
  float v[4] = {0};
  CHECK_OK(coh_buffer_create(other, sizeof v, &b));
  CHECK_FAILS_WITH(coh_buffer_write(ctx, b, 0, sizeof v, v), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_buffer_read(NULL, b, 0, sizeof v, v), COH_ERROR_INVALID_ARGUMENT);
  coh_buffer_destroy(&b);
  coh_ctx_destroy(&other);
}

static void write_file(const char *dir, const char *name, const char *text) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  FILE *f = fopen(path, "w");
  if (f) {
    fputs(text, f);
    fclose(f);
  }
}

static void remove_file(const char *dir, const char *name) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  unlink(path);
}

/* Kernels from COH_KERNEL_DIR: the project's own sources give the embedded result bit for bit,
 * and a file that #includes a neighbour builds, with errors in the included file reported at
 * its own name and line. */
static void check_kernel_dir(const char *source_kernels) {
  const coh_grid g = {6, 5, 4, 0.5, 1, 2};
  enum { N = 120 };
  float k[N], m[N], x[N], y_embedded[N], y_dir[N];
  for (int i = 0; i < N; i++) {
    k[i] = 0.1f + 0.01f * (float)(i % 7);
    m[i] = 0.02f * (float)(i % 3);
    x[i] = (float)(i % 11) - 5.0f;
  }
  coh_ctx *ctx = NULL;
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  if (!ctx || coh_ctx_backend(ctx) != COH_BACKEND_OPENCL) {
    coh_ctx_destroy(&ctx);
    return;
  }
  CHECK_OK(coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y_embedded));
  coh_ctx_destroy(&ctx);

  setenv("COH_KERNEL_DIR", source_kernels, 1);
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  CHECK_OK(coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y_dir));
  CHECK(memcmp(y_embedded, y_dir, sizeof y_dir) == 0, "kernels from %s differ from the embedded",
        source_kernels);
  coh_ctx_destroy(&ctx);

  char dir[] = "/tmp/coh-kernels-XXXXXX";
  if (!mkdtemp(dir)) return;
  write_file(dir, "helper.cl", "/* a helper */\nfloat helper(int i) { return 2.0f * (float)i; }\n");
  write_file(
      dir, "diffusion_operator.cl",
      "#include \"helper.cl\"\n#include \"helper.cl\"\n"
      "__kernel void coh_diffusion_apply(__global const float *a, __global const float *b,\n"
      "  __global const float *c, __global float *y, int nx, int ny, int nz, int k0, int k1,\n"
      "  int k2, float hx, float hy, float hz, float s) {\n"
      "  size_t i = get_global_id(0) + nx * (get_global_id(1) + ny * get_global_id(2));\n"
      "  y[i] = helper((int)i);\n}\n");
  setenv("COH_KERNEL_DIR", dir, 1);
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  CHECK_OK(coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y_dir));
  int right = 1;
  for (int i = 0; i < N; i++)
    right &= y_dir[i] == 2.0f * (float)i;
  CHECK(right, "a kernel with an #include built from COH_KERNEL_DIR computed the wrong values");
  coh_ctx_destroy(&ctx);

  write_file(dir, "helper.cl", "/* a helper */\n\nfloat helper(int i) { return oops; }\n");
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  CHECK_FAILS_WITH(coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y_dir), COH_ERROR_KERNEL_BUILD);
  CHECK(strstr(coh_last_error(), "helper.cl:3") != NULL,
        "the log does not point at helper.cl:3: %s", coh_last_error());
  coh_ctx_destroy(&ctx);
  unsetenv("COH_KERNEL_DIR");
  remove_file(dir, "helper.cl");
  remove_file(dir, "diffusion_operator.cl");
  rmdir(dir);
}

/* A kernel that builds with a compiler warning prints nothing: PoCL's compiler wrote "1 warning
 * generated." on stderr on a cold cache (the temporary folder's name keeps the source, and so the
 * cache entry, new). */
static void check_warnings_quiet(void) {
  char dir[] = "/tmp/coh-kernels-XXXXXX", err_path[] = "/tmp/coh-stderr-XXXXXX";
  int err_fd = mkstemp(err_path);
  if (!mkdtemp(dir) || err_fd < 0) {
    CHECK(0, "mkdtemp/mkstemp failed");
    return;
  }
  char source[1024];
  snprintf(source, sizeof source,
           "/* %s */\n"
           "__kernel void coh_diffusion_apply(__global const float *a, __global const float *b,\n"
           "  __global const float *c, __global float *y, int nx, int ny, int nz, int k0, int k1,\n"
           "  int k2, float hx, float hy, float hz, float s) {\n"
           "  size_t i = get_global_id(0) + nx * (get_global_id(1) + ny * get_global_id(2));\n"
           "  i == 0; /* an unused comparison: a warning by default */\n"
           "  y[i] = 3.0f;\n}\n",
           dir);
  write_file(dir, "diffusion_operator.cl", source);
  setenv("COH_KERNEL_DIR", dir, 1);
  coh_ctx *ctx = NULL;
  CHECK_OK(coh_ctx_create(&ctx, NULL));
  if (ctx && coh_ctx_backend(ctx) == COH_BACKEND_OPENCL) {
    const coh_grid g = {3, 3, 3, 1, 1, 1};
    float k[27], m[27], x[27], y[27];
    for (int i = 0; i < 27; i++)
      k[i] = m[i] = x[i] = 1;
    fflush(stderr);
    const int saved = dup(2);
    dup2(err_fd, 2);
    const int st = coh_diffusion_apply(ctx, &g, 2.6, k, m, x, y);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    CHECK_OK(st);
    CHECK(y[13] == 3.0f, "the kernel with a warning did not run: y = %g", y[13]);
    char text[256] = "";
    const ssize_t got = pread(err_fd, text, sizeof text - 1, 0);
    CHECK(got == 0, "a kernel build printed on stderr: %s", got > 0 ? text : "(read failed)");
  }
  coh_ctx_destroy(&ctx);
  unsetenv("COH_KERNEL_DIR");
  close(err_fd);
  unlink(err_path);
  remove_file(dir, "diffusion_operator.cl");
  rmdir(dir);
}

int main(int argc, char **argv) {
  check_device_list();
  check_names();
  coh_ctx *ctx = NULL;
  int st = coh_ctx_create(&ctx, NULL); /* $COH_DEVICE */
  if (st == COH_ERROR_NO_DEVICE) return check_skip("context", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("context");
  printf("back end: %s (%s)\n", coh_ctx_device(ctx)->id, coh_ctx_device(ctx)->name);
  check_buffers(ctx);
  check_failed_wait_list(ctx);
  if (coh_ctx_backend(ctx) == COH_BACKEND_OPENCL) check_foreign_buffer(ctx);
  coh_ctx_destroy(&ctx);
  check_build_failure(NULL);
  check_warnings_quiet();
  if (argc > 1) check_kernel_dir(argv[1]);
  return check_finish("context");
}
