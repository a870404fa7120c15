/* Embedding Coherence in a caller's OpenCL pipeline.
 *
 * The caller owns the cl_context, an out-of-order command queue without profiling, and the
 * buffers. The engine is given the context and queue, wraps the caller's cl_mem objects, and
 * enqueues the diffusion operator after the caller's own (non-blocking) upload, returning an event
 * the caller waits on. The result is compared against the engine's cpu-ref back end.
 * Exit: 0 success, 1 mismatch or failure, 77 when this machine has no OpenCL device. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <coh/coh.h>

#define FAIL(...)                                                                                  \
  do {                                                                                             \
    fprintf(stderr, __VA_ARGS__);                                                                  \
    fprintf(stderr, "\n");                                                                         \
    rc = 1;                                                                                        \
    goto cleanup;                                                                                  \
  } while (0)

/* Context, queue and the four buffers' reference counts (OpenCL warns they may be stale while
 * other threads work; here nothing else runs). */
static cl_int reference_counts(cl_context context, cl_command_queue queue, const cl_mem *mem,
                               cl_uint counts[6]) {
  cl_int err =
      clGetContextInfo(context, CL_CONTEXT_REFERENCE_COUNT, sizeof(cl_uint), &counts[0], NULL);
  if (err == CL_SUCCESS)
    err = clGetCommandQueueInfo(queue, CL_QUEUE_REFERENCE_COUNT, sizeof(cl_uint), &counts[1], NULL);
  for (int i = 0; i < 4 && err == CL_SUCCESS; i++)
    err = clGetMemObjectInfo(mem[i], CL_MEM_REFERENCE_COUNT, sizeof(cl_uint), &counts[2 + i], NULL);
  return err;
}

int main(void) {
  int rc = 0;
  const coh_grid grid = {19, 13, 7, 1.0, 1.0, 0.5};
  const size_t n = coh_grid_nodes(&grid);
  float *kappa = malloc(n * sizeof *kappa), *mu = malloc(n * sizeof *mu);
  float *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y), *y_ref = malloc(n * sizeof *y_ref);
  cl_context context = NULL;
  cl_command_queue queue = NULL;
  cl_mem mem[4] = {NULL, NULL, NULL, NULL};
  cl_event uploaded[3] = {NULL, NULL, NULL}, applied = NULL;
  coh_ctx *engine = NULL, *reference = NULL;
  coh_buffer *buf[4] = {NULL, NULL, NULL, NULL};
  if (!kappa || !mu || !x || !y || !y_ref) FAIL("out of memory");
  for (size_t i = 0; i < n; i++) {
    kappa[i] = 0.05f + 0.02f * (float)(i % 7);
    mu[i] = 0.01f + 0.005f * (float)(i % 3);
    x[i] = sinf(0.1f * (float)i);
  }

  /* The caller's own OpenCL set-up: first device of the first platform. */
  cl_platform_id platform;
  cl_device_id device;
  cl_uint count = 0;
  if (clGetPlatformIDs(1, &platform, &count) != CL_SUCCESS || count == 0 ||
      clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 1, &device, &count) != CL_SUCCESS) {
    printf("no OpenCL device: skipped\n");
    rc = 77;
    goto cleanup;
  }
  cl_int err;
  context = clCreateContext(NULL, 1, &device, NULL, NULL, &err);
  if (err != CL_SUCCESS) FAIL("clCreateContext: %d", err);
  queue = clCreateCommandQueue(context, device, CL_QUEUE_OUT_OF_ORDER_EXEC_MODE_ENABLE, &err);
  if (err != CL_SUCCESS) /* out-of-order is optional in OpenCL 1.2: fall back to in-order */
    queue = clCreateCommandQueue(context, device, 0, &err);
  if (err != CL_SUCCESS) FAIL("clCreateCommandQueue: %d", err);
  for (int i = 0; i < 4; i++) {
    mem[i] = clCreateBuffer(context, CL_MEM_READ_WRITE, n * sizeof(float), NULL, &err);
    if (err != CL_SUCCESS) FAIL("clCreateBuffer: %d", err);
  }
  const float *host[3] = {kappa, mu, x};
  for (int i = 0; i < 3; i++)
    if (clEnqueueWriteBuffer(queue, mem[i], CL_FALSE, 0, n * sizeof(float), host[i], 0, NULL,
                             &uploaded[i]) != CL_SUCCESS)
      FAIL("clEnqueueWriteBuffer failed");

  /* Reference counts before the engine touches anything: it must give back all it takes. */
  cl_uint refs_before[6], refs_after[6];
  if (reference_counts(context, queue, mem, refs_before) != CL_SUCCESS) FAIL("reference counts");

  /* The engine over the caller's context and queue, on the caller's buffers. */
  if (coh_ctx_create_from_cl(&engine, context, queue) != COH_SUCCESS)
    FAIL("coh_ctx_create_from_cl: %s", coh_last_error());
  for (int i = 0; i < 4; i++)
    if (coh_buffer_wrap(engine, mem[i], &buf[i]) != COH_SUCCESS)
      FAIL("coh_buffer_wrap: %s", coh_last_error());
  if (coh_diffusion_apply_enqueue(engine, &grid, 2.6, buf[0], buf[1], buf[2], buf[3], 3, uploaded,
                                  &applied) != COH_SUCCESS)
    FAIL("coh_diffusion_apply_enqueue: %s", coh_last_error());
  if (clEnqueueReadBuffer(queue, mem[3], CL_TRUE, 0, n * sizeof(float), y, 1, &applied, NULL) !=
      CL_SUCCESS)
    FAIL("clEnqueueReadBuffer failed");

  /* The same product on the reference back end. */
  if (coh_ctx_create(&reference, "cpu-ref") != COH_SUCCESS ||
      coh_diffusion_apply(reference, &grid, 2.6, kappa, mu, x, y_ref) != COH_SUCCESS)
    FAIL("cpu-ref: %s", coh_last_error());
  double worst = 0, scale = 0;
  for (size_t i = 0; i < n; i++) {
    worst = fmax(worst, fabs((double)y[i] - (double)y_ref[i]));
    scale = fmax(scale, fabs((double)y_ref[i]));
  }
  printf("embedded on %s: max |y - y_ref| = %.3g (max |y_ref| = %.3g)\n",
         coh_ctx_device(engine)->name, worst, scale);
  if (!(worst <= 1e-4 * scale)) FAIL("the caller-context result differs from cpu-ref");

  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&buf[i]);
  coh_ctx_destroy(&engine);
  if (reference_counts(context, queue, mem, refs_after) != CL_SUCCESS) FAIL("reference counts");
  /* The caller holds one reference to each buffer. The queue is left out, and the buffers are not
   * compared with their counts before: commands in flight (the caller's uploads) hold references
   * that the runtime drops when it retires them. */
  if (refs_after[0] != refs_before[0])
    FAIL("context: reference count %u after the engine, %u before", refs_after[0], refs_before[0]);
  for (int i = 2; i < 6; i++)
    if (refs_after[i] != 1)
      FAIL("buffer %d: reference count %u after the engine", i - 2, refs_after[i]);
  printf("reference counts of the caller's context and buffers are as before\n");

cleanup:
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&buf[i]);
  coh_ctx_destroy(&engine);
  coh_ctx_destroy(&reference);
  for (int i = 0; i < 3; i++)
    if (uploaded[i]) clReleaseEvent(uploaded[i]);
  if (applied) clReleaseEvent(applied);
  for (int i = 0; i < 4; i++)
    if (mem[i]) clReleaseMemObject(mem[i]);
  if (queue) clReleaseCommandQueue(queue);
  if (context) clReleaseContext(context);
  free(kappa);
  free(mu);
  free(x);
  free(y);
  free(y_ref);
  return rc;
}
