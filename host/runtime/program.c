/* The program registry: each kernel file (kernels/NAME.cl) is built at most once per context, on
 * first use, from the embedded copy, or from $COH_KERNEL_DIR when set (for kernel development
 * without rebuilding the library). Kernels are cached per op. */
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "runtime/context_internal.h"
#include "runtime/embedded_kernels.h"
#include "runtime/host_memory.h"
#include "runtime/kernel_source.h"

/* -w: PoCL's compiler would print "N warnings generated." on stderr on a cold cache; errors
 * still fail the build and reach the error text with their log. */
#define COH_BUILD_OPTIONS "-cl-std=CL1.2 -w"
/* Prepended to every program: contraction off, so that results do not depend on whether a
 * compiler fuses a*b+c (OpenCL C's default is on). Sources start with their own #line 1 "file"
 * (embedded or loaded), so build logs name the right file and line. */
static const char source_prefix[] = "#pragma OPENCL FP_CONTRACT OFF\n";

static const char *embedded_source(const char *file_name) {
  for (unsigned i = 0; i < coh_embedded_kernel_count; i++)
    if (strcmp(coh_embedded_kernels[i].file_name, file_name) == 0)
      return coh_embedded_kernels[i].source;
  return NULL;
}

static coh_status build_failure(cl_program program, cl_device_id device, cl_int err,
                                const char *file_name) {
  size_t log_size = 0;
  clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, 0, NULL, &log_size);
  char *log = log_size ? malloc(log_size + 1) : NULL;
  if (log) {
    if (clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, log_size, log, NULL) !=
        CL_SUCCESS)
      log[0] = '\0';
    log[log_size] = '\0';
  }
  coh_status st =
      coh_fail(COH_ERROR_KERNEL_BUILD, "building kernels '%s' failed (%s); build log:\n%s",
               file_name, coh_status_name(err), log && log[0] ? log : "(empty)");
  free(log);
  return st;
}

/* PoCL compiles with LLVM in the calling process; LLVM throws std::bad_alloc where the address
 * space runs out, which ends the process. Measured with a cold cache (coh selftest, polygrid
 * solve, solid volume under ulimit -v, PoCL 3.1): the first build in a process takes 111-131 MiB
 * that stay mapped (LLVM itself), later builds under 20 MiB; asked for: 160 and 64 MiB. */
#define CPU_FIRST_COMPILE_BYTES ((uint64_t)160 << 20)
#define CPU_LATER_COMPILE_BYTES ((uint64_t)64 << 20)

static atomic_int cpu_compiled; /* a build succeeded on a CPU device in this process */

static coh_status check_compile_room(const coh_ctx *ctx, const char *file_name) {
  if (strcmp(ctx->info.type, "cpu") != 0) return COH_SUCCESS;
  const uint64_t need =
      atomic_load(&cpu_compiled) ? CPU_LATER_COMPILE_BYTES : CPU_FIRST_COMPILE_BYTES;
  const coh_host_headroom h = coh_host_memory_headroom();
  if (!h.bound || strncmp(h.bound, "RLIMIT", 6) != 0 || h.bytes >= need) return COH_SUCCESS;
  return coh_fail(COH_ERROR_OUT_OF_MEMORY,
                  "building kernels '%s' on %s needs about %llu MiB of address space (its "
                  "compiler ends the process below that) and %s = %llu MiB leaves %llu MiB",
                  file_name, ctx->info.name, (unsigned long long)(need >> 20), h.bound,
                  (unsigned long long)(h.limit >> 20), (unsigned long long)(h.bytes >> 20));
}

static coh_status build_program(coh_ctx *ctx, const char *file_name, cl_program *out) {
  *out = NULL;
  const char *dir = getenv("COH_KERNEL_DIR");
  char *loaded = NULL;
  const char *source;
  coh_status st = COH_SUCCESS;
  if (dir && *dir) {
    COH_TRY(st, coh_kernel_source_load(dir, file_name, &loaded));
    source = loaded;
  } else {
    source = embedded_source(file_name);
    if (!source) {
      st = coh_fail(COH_ERROR_NOT_FOUND,
                    "no embedded kernel file '%s' (is it in kernels/meson.build?)", file_name);
      goto cleanup;
    }
  }
  COH_TRY(st, check_compile_room(ctx, file_name));
  const char *sources[2] = {source_prefix, source};
  cl_int err = CL_SUCCESS;
  cl_program program = clCreateProgramWithSource(ctx->context, 2, sources, NULL, &err);
  if (err != CL_SUCCESS) {
    st = coh_fail_cl(err, "clCreateProgramWithSource");
    goto cleanup;
  }
  err = clBuildProgram(program, 1, &ctx->device, COH_BUILD_OPTIONS, NULL, NULL);
  if (err == CL_SUCCESS && strcmp(ctx->info.type, "cpu") == 0) atomic_store(&cpu_compiled, 1);
  if (err != CL_SUCCESS) {
    st = build_failure(program, ctx->device, err, file_name);
    clReleaseProgram(program);
    goto cleanup;
  }
  *out = program;
cleanup:
  free(loaded);
  return st;
}

static coh_status find_program(coh_ctx *ctx, const char *file_name, cl_program *out) {
  for (unsigned i = 0; i < ctx->program_count; i++)
    if (strcmp(ctx->programs[i].file_name, file_name) == 0) {
      *out = ctx->programs[i].program;
      return COH_SUCCESS;
    }
  coh_program_entry *grown =
      realloc(ctx->programs, (ctx->program_count + 1) * sizeof *ctx->programs);
  if (!grown) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory caching a program");
  ctx->programs = grown;
  cl_program program = NULL;
  coh_status st = build_program(ctx, file_name, &program);
  if (st != COH_SUCCESS) return st;
  ctx->programs[ctx->program_count].file_name = file_name;
  ctx->programs[ctx->program_count].program = program;
  ctx->program_count++;
  *out = program;
  return COH_SUCCESS;
}

coh_status coh_program_kernel(coh_ctx *ctx, const coh_op *op, cl_kernel *out) {
  for (unsigned i = 0; i < ctx->kernel_count; i++)
    if (ctx->kernels[i].op == op) {
      *out = ctx->kernels[i].kernel;
      return COH_SUCCESS;
    }
  cl_program program = NULL;
  coh_status st = find_program(ctx, op->program, &program);
  if (st != COH_SUCCESS) return st;
  coh_kernel_entry *grown = realloc(ctx->kernels, (ctx->kernel_count + 1) * sizeof *ctx->kernels);
  if (!grown) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory caching a kernel");
  ctx->kernels = grown;
  cl_int err = CL_SUCCESS;
  cl_kernel kernel = clCreateKernel(program, op->kernel, &err);
  if (err != CL_SUCCESS)
    return coh_fail(err == CL_INVALID_KERNEL_NAME ? COH_ERROR_NOT_FOUND : (coh_status)err,
                    "op %s: no kernel '%s' in %s (%s)", op->name, op->kernel, op->program,
                    coh_status_name(err));
  if (!ctx->info.preferred_work_group_multiple) {
    size_t multiple = 0;
    if (clGetKernelWorkGroupInfo(kernel, ctx->device, CL_KERNEL_PREFERRED_WORK_GROUP_SIZE_MULTIPLE,
                                 sizeof multiple, &multiple, NULL) == CL_SUCCESS)
      ctx->info.preferred_work_group_multiple = multiple;
  }
  ctx->kernels[ctx->kernel_count].op = op;
  ctx->kernels[ctx->kernel_count].kernel = kernel;
  ctx->kernel_count++;
  *out = kernel;
  return COH_SUCCESS;
}

void coh_program_release_all(coh_ctx *ctx) {
  for (unsigned i = 0; i < ctx->kernel_count; i++)
    clReleaseKernel(ctx->kernels[i].kernel);
  for (unsigned i = 0; i < ctx->program_count; i++)
    clReleaseProgram(ctx->programs[i].program);
  free(ctx->kernels);
  free(ctx->programs);
  ctx->kernels = NULL;
  ctx->programs = NULL;
  ctx->kernel_count = ctx->program_count = 0;
}
