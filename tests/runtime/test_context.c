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

int main(void) {
  check_device_list();
  check_names();
  coh_ctx *ctx = NULL;
  int st = coh_ctx_create(&ctx, NULL); /* $COH_DEVICE */
  if (st == COH_ERROR_NO_DEVICE) return check_skip("context", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("context");
  printf("back end: %s (%s)\n", coh_ctx_device(ctx)->id, coh_ctx_device(ctx)->name);
  check_buffers(ctx);
  coh_ctx_destroy(&ctx);
  check_build_failure(NULL);
  return check_finish("context");
}
