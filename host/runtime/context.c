/* Contexts: the engine's own (device chosen by name) or over a caller's cl_context and queue. */
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "coh/coh.h"
#include "core/alloc.h"
#include "core/error.h"
#include "runtime/context_internal.h"

const char *coh_version(void) { return COH_VERSION_STRING; }

static int make_writable_dir(const char *path) {
  char buf[4096];
  snprintf(buf, sizeof buf, "%s", path);
  for (char *p = buf + 1; *p; p++) {
    if (*p != '/') continue;
    *p = '\0';
    if (mkdir(buf, 0700) != 0 && errno != EEXIST) return 0;
    *p = '/';
  }
  if (mkdir(buf, 0700) != 0 && errno != EEXIST) return 0;
  return access(buf, W_OK) == 0;
}

/* A shared temporary folder is only safe as a kernel cache when it is a real directory that we
 * own and nobody else can write: PoCL loads compiled kernels from it. */
static int private_dir(const char *path) {
  if (mkdir(path, 0700) != 0 && errno != EEXIST) return 0;
  struct stat st;
  return lstat(path, &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == getuid() &&
         (st.st_mode & 077) == 0;
}

/* PoCL caches compiled kernels under $POCL_CACHE_DIR (default ~/.cache/pocl): when the caller has
 * not set it and that default is not writable (no HOME, read-only home), point it at a private
 * temporary folder, or PoCL fails every build. Runs once, before the engine's first OpenCL call
 * (setenv is not thread-safe: a program that reads its environment from other threads while it
 * creates its first context should set POCL_CACHE_DIR itself). */
static void prepare_pocl_cache(void) {
  if (getenv("POCL_CACHE_DIR")) return;
  const char *xdg = getenv("XDG_CACHE_HOME");
  const char *home = getenv("HOME");
  char path[4096];
  if (xdg && *xdg)
    snprintf(path, sizeof path, "%s/pocl", xdg);
  else if (home && *home)
    snprintf(path, sizeof path, "%s/.cache/pocl", home);
  else
    path[0] = '\0';
  if (path[0] && make_writable_dir(path)) return;
  const char *tmp = getenv("TMPDIR");
  snprintf(path, sizeof path, "%s/coh-pocl-cache-%ld", tmp && *tmp ? tmp : "/tmp", (long)getuid());
  if (!private_dir(path)) { /* taken by someone else, or unsafe: a fresh one of our own */
    snprintf(path, sizeof path, "%s/coh-pocl-cache-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(path)) return;
  }
  setenv("POCL_CACHE_DIR", path, 0);
}

static pthread_once_t environment_once = PTHREAD_ONCE_INIT;
void coh_runtime_prepare_environment(void) { pthread_once(&environment_once, prepare_pocl_cache); }

static int env_flag(const char *name) {
  const char *v = getenv(name);
  return v && *v && strcmp(v, "0") != 0;
}

/* COH_MAX_ALLOC_BYTES lowers the largest single allocation below the device's own limit: to
 * exercise chunked paths in tests, or to leave room on a shared device. */
static coh_status apply_allocation_cap(coh_device_info *info) {
  const char *v = getenv("COH_MAX_ALLOC_BYTES");
  if (!v || !*v) return COH_SUCCESS;
  char *end;
  errno = 0;
  unsigned long long cap = strtoull(v, &end, 10);
  if (*end != '\0' || cap == 0 || errno || v[0] == '-')
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "COH_MAX_ALLOC_BYTES='%s' is not a positive number of bytes", v);
  if (cap < info->max_alloc_bytes) info->max_alloc_bytes = cap;
  return COH_SUCCESS;
}

static coh_ctx *ctx_alloc(void) {
  coh_ctx *ctx = coh_calloc(1, sizeof *ctx, "a context");
  if (ctx) ctx->profiling = env_flag("COH_PROFILE");
  return ctx;
}

static coh_status read_queue_properties(coh_ctx *ctx) {
  cl_command_queue_properties props = 0;
  cl_int err = clGetCommandQueueInfo(ctx->queue, CL_QUEUE_PROPERTIES, sizeof props, &props, NULL);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "clGetCommandQueueInfo(CL_QUEUE_PROPERTIES)");
  ctx->out_of_order = (props & CL_QUEUE_OUT_OF_ORDER_EXEC_MODE_ENABLE) != 0;
  ctx->queue_profiling = (props & CL_QUEUE_PROFILING_ENABLE) != 0;
  return COH_SUCCESS;
}

coh_status coh_ctx_create(coh_ctx **out, const char *device) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_ctx_create: ctx is NULL");
  *out = NULL;
  coh_runtime_prepare_environment();
  coh_ctx *ctx = ctx_alloc();
  if (!ctx) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  cl_platform_id platform = NULL;
  COH_TRY(st, coh_device_choose(device, &ctx->info, &platform, &ctx->device));
  COH_TRY(st, apply_allocation_cap(&ctx->info));
  if (!ctx->device) {
    ctx->backend = COH_BACKEND_CPU_REF;
    *out = ctx;
    return COH_SUCCESS;
  }
  ctx->backend = COH_BACKEND_OPENCL;
  cl_int err = CL_SUCCESS;
  cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)platform, 0};
  ctx->context = clCreateContext(props, 1, &ctx->device, NULL, NULL, &err);
  if (err != CL_SUCCESS) {
    st = coh_fail_cl(err, "clCreateContext");
    goto cleanup;
  }
  /* Profiling costs next to nothing and lets COH_PROFILE be switched on later. */
  ctx->queue = clCreateCommandQueue(ctx->context, ctx->device, CL_QUEUE_PROFILING_ENABLE, &err);
  if (err != CL_SUCCESS) {
    st = coh_fail_cl(err, "clCreateCommandQueue");
    goto cleanup;
  }
  COH_TRY(st, read_queue_properties(ctx));
  *out = ctx;
  return COH_SUCCESS;
cleanup:
  ctx->profiling = 0; /* nothing ran: no table for a context that never existed */
  coh_fail_context(st, "creating a context on %s",
                   device && *device ? device : "the default device");
  coh_ctx_destroy(&ctx);
  return st;
}

coh_status coh_ctx_create_from_cl(coh_ctx **out, cl_context context, cl_command_queue queue) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_ctx_create_from_cl: ctx is NULL");
  *out = NULL;
  if (!context || !queue)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "coh_ctx_create_from_cl: context and queue must both be given");
  coh_runtime_prepare_environment();
  cl_context queue_context = NULL;
  cl_device_id device = NULL;
  cl_int err =
      clGetCommandQueueInfo(queue, CL_QUEUE_CONTEXT, sizeof queue_context, &queue_context, NULL);
  if (err != CL_SUCCESS)
    return coh_fail_cl(err, "clGetCommandQueueInfo(CL_QUEUE_CONTEXT) on the caller's queue");
  if (queue_context != context)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "coh_ctx_create_from_cl: the queue belongs to another cl_context");
  err = clGetCommandQueueInfo(queue, CL_QUEUE_DEVICE, sizeof device, &device, NULL);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "clGetCommandQueueInfo(CL_QUEUE_DEVICE)");
  coh_ctx *ctx = ctx_alloc();
  if (!ctx) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  ctx->backend = COH_BACKEND_OPENCL;
  ctx->device = device;
  clRetainContext(context);
  ctx->context = context;
  clRetainCommandQueue(queue);
  ctx->queue = queue;
  COH_TRY(st, coh_device_describe(NULL, device, &ctx->info));
  snprintf(ctx->info.id, sizeof ctx->info.id, "cl:caller");
  COH_TRY(st, apply_allocation_cap(&ctx->info));
  COH_TRY(st, read_queue_properties(ctx));
  *out = ctx;
  return COH_SUCCESS;
cleanup:
  ctx->profiling = 0;
  coh_ctx_destroy(&ctx);
  return st;
}

void coh_ctx_set_last_event(coh_ctx *ctx, cl_event event) {
  if (ctx->last_event) clReleaseEvent(ctx->last_event);
  ctx->last_event = event;
}

/* A failed command (or one whose wait list failed) never completes normally: the engine must not
 * chain further commands on it, or they would wait forever. */
coh_status coh_ctx_check_previous(coh_ctx *ctx) {
  if (!ctx->last_event) return COH_SUCCESS;
  cl_int status = CL_COMPLETE;
  cl_int err = clGetEventInfo(ctx->last_event, CL_EVENT_COMMAND_EXECUTION_STATUS, sizeof status,
                              &status, NULL);
  if (err == CL_SUCCESS && status >= 0) return COH_SUCCESS;
  coh_ctx_set_last_event(ctx, NULL);
  if (err != CL_SUCCESS) return coh_fail_cl(err, "clGetEventInfo on the context's last command");
  return coh_fail((coh_status)status,
                  "an earlier command on this context failed (%s); its results are lost",
                  coh_status_name(status));
}

coh_status coh_ctx_finish(coh_ctx *ctx) {
  if (!ctx) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_ctx_finish: ctx is NULL");
  if (ctx->backend != COH_BACKEND_OPENCL) return COH_SUCCESS;
  cl_int err = clFlush(ctx->queue);
  if (err == CL_SUCCESS && ctx->last_event) err = clWaitForEvents(1, &ctx->last_event);
  if (err != CL_SUCCESS) {
    coh_ctx_set_last_event(ctx, NULL); /* later commands must not wait on a failed one */
    coh_profile_resolve(ctx);
    return coh_fail_cl(err, "waiting for the context's commands");
  }
  coh_profile_resolve(ctx);
  return COH_SUCCESS;
}

void coh_ctx_destroy(coh_ctx **pctx) {
  if (!pctx || !*pctx) return;
  coh_ctx *ctx = *pctx;
  if (ctx->backend == COH_BACKEND_OPENCL && ctx->queue) {
    /* Errors here cannot be returned; the last-error text keeps them. */
    coh_ctx_finish(ctx);
  }
  if (ctx->profiling) coh_ctx_print_profile(ctx, stderr);
  coh_profile_release(ctx);
  coh_program_release_all(ctx);
  coh_ctx_set_last_event(ctx, NULL);
  if (ctx->queue) clReleaseCommandQueue(ctx->queue);
  if (ctx->context) clReleaseContext(ctx->context);
  free(ctx);
  *pctx = NULL;
}

coh_backend coh_ctx_backend(const coh_ctx *ctx) { return ctx->backend; }
const coh_device_info *coh_ctx_device(const coh_ctx *ctx) { return &ctx->info; }
cl_context coh_ctx_cl_context(const coh_ctx *ctx) { return ctx->context; }
cl_command_queue coh_ctx_cl_queue(const coh_ctx *ctx) { return ctx->queue; }
void coh_ctx_set_profiling(coh_ctx *ctx, int enabled) { ctx->profiling = enabled != 0; }
