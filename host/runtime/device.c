/* Device listing and choice: "cl:N", "cl:TEXT", "cpu-ref", $COH_DEVICE, or the default. */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "runtime/context_internal.h"

typedef struct cl_entry {
  cl_platform_id platform;
  cl_device_id device;
  char platform_name[256];
  char platform_version[256];
  unsigned index_in_platform;
} cl_entry;

static int compare_entries(const void *pa, const void *pb) {
  const cl_entry *a = pa, *b = pb;
  int c = strcmp(a->platform_name, b->platform_name);
  if (c) return c;
  c = strcmp(a->platform_version, b->platform_version);
  if (c) return c;
  if (a->platform != b->platform) return a->platform < b->platform ? -1 : 1;
  return (int)a->index_in_platform - (int)b->index_in_platform;
}

/* All OpenCL devices in a stable order: the ICD loader's platform order depends on directory
 * listing order, so sort platforms by name and version. No runtime or no platform: count 0. */
static coh_status enumerate_cl(cl_entry **out, size_t *count) {
  coh_runtime_prepare_environment();
  *out = NULL;
  *count = 0;
  cl_uint nplat = 0;
  cl_int err = clGetPlatformIDs(0, NULL, &nplat);
  if (err != CL_SUCCESS || nplat == 0) return COH_SUCCESS; /* -1001: no ICD installed */
  cl_platform_id *plats = coh_calloc(nplat, sizeof *plats, "the OpenCL platform list");
  cl_entry *entries = NULL;
  size_t n = 0, cap = 0;
  coh_status st = COH_SUCCESS;
  if (!plats) return COH_ERROR_OUT_OF_MEMORY;
  if (clGetPlatformIDs(nplat, plats, NULL) != CL_SUCCESS) goto cleanup;
  for (cl_uint p = 0; p < nplat; p++) {
    cl_uint ndev = 0;
    if (clGetDeviceIDs(plats[p], CL_DEVICE_TYPE_ALL, 0, NULL, &ndev) != CL_SUCCESS || !ndev)
      continue;
    cl_device_id *devs = coh_calloc(ndev, sizeof *devs, "the OpenCL device list");
    if (!devs) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    if (clGetDeviceIDs(plats[p], CL_DEVICE_TYPE_ALL, ndev, devs, NULL) == CL_SUCCESS) {
      if (n + ndev > cap) {
        cap = (n + ndev) * 2;
        cl_entry *grown = realloc(entries, cap * sizeof *entries);
        if (!grown) {
          free(devs);
          st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory listing OpenCL devices");
          goto cleanup;
        }
        entries = grown;
      }
      for (cl_uint d = 0; d < ndev; d++) {
        cl_entry *e = &entries[n++];
        memset(e, 0, sizeof *e);
        e->platform = plats[p];
        e->device = devs[d];
        e->index_in_platform = d;
        clGetPlatformInfo(plats[p], CL_PLATFORM_NAME, sizeof e->platform_name - 1, e->platform_name,
                          NULL);
        clGetPlatformInfo(plats[p], CL_PLATFORM_VERSION, sizeof e->platform_version - 1,
                          e->platform_version, NULL);
      }
    }
    free(devs);
  }
  if (n) qsort(entries, n, sizeof *entries, compare_entries);
cleanup:
  free(plats);
  if (st != COH_SUCCESS) {
    free(entries);
    return st;
  }
  *out = entries;
  *count = n;
  return COH_SUCCESS;
}

static void info_string(cl_device_id dev, cl_device_info what, char *dst, size_t size) {
  dst[0] = '\0';
  if (clGetDeviceInfo(dev, what, size - 1, dst, NULL) != CL_SUCCESS) dst[0] = '\0';
  dst[size - 1] = '\0';
}

coh_status coh_device_describe(cl_platform_id platform, cl_device_id device,
                               coh_device_info *info) {
  memset(info, 0, sizeof *info);
  if (!platform && clGetDeviceInfo(device, CL_DEVICE_PLATFORM, sizeof platform, &platform, NULL))
    platform = NULL;
  if (platform)
    clGetPlatformInfo(platform, CL_PLATFORM_NAME, sizeof info->platform - 1, info->platform, NULL);
  info_string(device, CL_DEVICE_NAME, info->name, sizeof info->name);
  info_string(device, CL_DEVICE_VENDOR, info->vendor, sizeof info->vendor);
  info_string(device, CL_DEVICE_VERSION, info->version, sizeof info->version);
  cl_device_type type = 0;
  clGetDeviceInfo(device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
  snprintf(info->type, sizeof info->type, "%s",
           (type & CL_DEVICE_TYPE_GPU)           ? "gpu"
           : (type & CL_DEVICE_TYPE_CPU)         ? "cpu"
           : (type & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
                                                 : "other");
  cl_uint cu = 0;
  cl_ulong mem = 0, alloc = 0, local = 0;
  size_t wg = 0;
  cl_device_fp_config fp64 = 0;
  clGetDeviceInfo(device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cu, &cu, NULL);
  clGetDeviceInfo(device, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof mem, &mem, NULL);
  clGetDeviceInfo(device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof alloc, &alloc, NULL);
  clGetDeviceInfo(device, CL_DEVICE_LOCAL_MEM_SIZE, sizeof local, &local, NULL);
  clGetDeviceInfo(device, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof wg, &wg, NULL);
  if (clGetDeviceInfo(device, CL_DEVICE_DOUBLE_FP_CONFIG, sizeof fp64, &fp64, NULL) != CL_SUCCESS)
    fp64 = 0;
  info->compute_units = cu;
  info->global_mem_bytes = mem;
  info->max_alloc_bytes = alloc;
  info->local_mem_bytes = local;
  info->max_work_group_size = wg;
  info->preferred_work_group_multiple = 0; /* read from the first kernel a context builds */
  info->fp64 = fp64 != 0;
  return COH_SUCCESS;
}

void coh_device_describe_reference(coh_device_info *info) {
  memset(info, 0, sizeof *info);
  snprintf(info->id, sizeof info->id, "cpu-ref");
  snprintf(info->platform, sizeof info->platform, "Coherence");
  snprintf(info->name, sizeof info->name, "cpu-ref (plain C reference)");
  snprintf(info->vendor, sizeof info->vendor, "Coherence");
  snprintf(info->version, sizeof info->version, "reference");
  snprintf(info->type, sizeof info->type, "reference");
  info->compute_units = 1;
  info->max_alloc_bytes = (uint64_t)SIZE_MAX;
  info->max_work_group_size = 1;
  info->preferred_work_group_multiple = 1;
  info->fp64 = 1;
}

/* The default: the first GPU, else the first device; -1 when there is none. */
static long default_index(const cl_entry *entries, size_t n) {
  for (size_t i = 0; i < n; i++) {
    cl_device_type type = 0;
    clGetDeviceInfo(entries[i].device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    if (type & CL_DEVICE_TYPE_GPU) return (long)i;
  }
  return n ? 0 : -1;
}

coh_status coh_devices_list(coh_device_info **devices, size_t *count) {
  *devices = NULL;
  *count = 0;
  cl_entry *entries = NULL;
  size_t n = 0;
  coh_status st = enumerate_cl(&entries, &n);
  if (st != COH_SUCCESS) return st;
  coh_device_info *list = coh_calloc(n + 1, sizeof *list, "the device list");
  if (!list) {
    free(entries);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  long def = default_index(entries, n);
  for (size_t i = 0; i < n; i++) {
    coh_device_describe(entries[i].platform, entries[i].device, &list[i]);
    snprintf(list[i].id, sizeof list[i].id, "cl:%zu", i);
    list[i].is_default = (long)i == def;
  }
  coh_device_describe_reference(&list[n]);
  list[n].is_default = def < 0;
  free(entries);
  *devices = list;
  *count = n + 1;
  return COH_SUCCESS;
}

void coh_devices_free(coh_device_info **devices) {
  if (!devices) return;
  free(*devices);
  *devices = NULL;
}

static int contains_case_insensitive(const char *hay, const char *needle) {
  size_t nl = strlen(needle);
  for (; *hay; hay++) {
    size_t k = 0;
    while (k < nl && hay[k] && tolower((unsigned char)hay[k]) == tolower((unsigned char)needle[k]))
      k++;
    if (k == nl) return 1;
  }
  return nl == 0;
}

static int all_digits(const char *s) {
  if (!*s) return 0;
  for (; *s; s++)
    if (!isdigit((unsigned char)*s)) return 0;
  return 1;
}

coh_status coh_device_choose(const char *spec, coh_device_info *info, cl_platform_id *platform,
                             cl_device_id *device) {
  *platform = NULL;
  *device = NULL;
  const char *origin = "the device";
  if (!spec || !*spec) {
    spec = getenv("COH_DEVICE");
    origin = "COH_DEVICE";
    if (spec && !*spec) spec = NULL;
  }
  if (spec && strcmp(spec, "cpu-ref") == 0) {
    coh_device_describe_reference(info);
    return COH_SUCCESS;
  }
  if (spec && strncmp(spec, "cl:", 3) != 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "%s '%s' is not a device name: use cl:N, cl:TEXT or cpu-ref (coh info lists "
                    "them)",
                    origin, spec);
  cl_entry *entries = NULL;
  size_t n = 0;
  coh_status st = enumerate_cl(&entries, &n);
  if (st != COH_SUCCESS) return st;
  long chosen = -1;
  if (!spec) {
    chosen = default_index(entries, n);
    if (chosen < 0) {
      free(entries);
      fprintf(stderr, "coh: no OpenCL device found; using the cpu-ref back end\n");
      coh_device_describe_reference(info);
      return COH_SUCCESS;
    }
  } else if (all_digits(spec + 3)) {
    unsigned long k = strtoul(spec + 3, NULL, 10);
    if (k >= n) {
      free(entries);
      return coh_fail(COH_ERROR_NO_DEVICE,
                      "%s '%s' does not exist: this machine has %zu OpenCL device%s (coh info "
                      "lists them)",
                      origin, spec, n, n == 1 ? "" : "s");
    }
    chosen = (long)k;
  } else {
    for (size_t i = 0; i < n && chosen < 0; i++) {
      char name[256] = "";
      info_string(entries[i].device, CL_DEVICE_NAME, name, sizeof name);
      if (contains_case_insensitive(name, spec + 3) ||
          contains_case_insensitive(entries[i].platform_name, spec + 3))
        chosen = (long)i;
    }
    if (chosen < 0) {
      free(entries);
      return coh_fail(COH_ERROR_NO_DEVICE,
                      "%s '%s': no OpenCL platform or device name contains '%s' (coh info lists "
                      "them)",
                      origin, spec, spec + 3);
    }
  }
  *platform = entries[chosen].platform;
  *device = entries[chosen].device;
  coh_device_describe(*platform, *device, info);
  snprintf(info->id, sizeof info->id, "cl:%ld", chosen);
  info->is_default = chosen == default_index(entries, n);
  free(entries);
  return COH_SUCCESS;
}
