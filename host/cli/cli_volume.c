/* Shared input helpers of the subcommands: volume files, suffixes, error context. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli/cli.h"

/* Prefixes the last error text with context (the library's coh_fail_context is internal). */
coh_status cli_with_context(coh_status st, const char *what) {
  char text[1024];
  snprintf(text, sizeof text, "%s", coh_last_error());
  return coh_fail(st, "%s: %s", what, text);
}

int cli_has_suffix(const char *path, const char *suffix) {
  size_t n = strlen(path), m = strlen(suffix);
  return n > m && strcasecmp(path + n - m, suffix) == 0;
}

coh_status cli_read_volume(const char *path, const char *option, cli_volume *v) {
  coh_array arr;
  memset(&arr, 0, sizeof arr);
  memset(v, 0, sizeof *v);
  if (!cli_has_suffix(path, ".npy"))
    return coh_fail(COH_ERROR_BAD_INPUT, "%s '%s': expected a finite number or a volume .npy file",
                    option, path);
  coh_status st = coh_npy_read_as(path, COH_DTYPE_F32, &arr);
  if (st != COH_SUCCESS) return cli_with_context(st, option);
  if (!(arr.ndim == 3 || (arr.ndim == 4 && arr.shape[3] == 3)) ||
      (arr.dtype != COH_DTYPE_F32 && arr.dtype != COH_DTYPE_F64)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "%s '%s': expected a float32 volume of shape (NZ,NY,NX) or (NZ,NY,NX,3), got %s "
                  "of rank %d",
                  option, path, coh_dtype_name(arr.dtype), arr.ndim);
    goto cleanup;
  }
  if (arr.shape[0] > (1u << 20) || arr.shape[1] > (1u << 20) || arr.shape[2] > (1u << 20)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s '%s': too large", option, path);
    goto cleanup;
  }
  v->nz = (int)arr.shape[0];
  v->ny = (int)arr.shape[1];
  v->nx = (int)arr.shape[2];
  v->channels = arr.ndim == 4 ? 3 : 1;
  const size_t n = (size_t)v->nx * v->ny * v->nz;
  v->data = malloc(n * v->channels * sizeof *v->data);
  if (!v->data) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "%s '%s': out of memory", option, path);
    goto cleanup;
  }
  for (size_t p = 0; p < n; p++)
    for (int c = 0; c < v->channels; c++) {
      const size_t q = p * v->channels + c;
      v->data[c * n + p] = arr.dtype == COH_DTYPE_F32 ? ((const float *)arr.data)[q]
                                                      : (float)((const double *)arr.data)[q];
    }
cleanup:
  coh_array_free(&arr);
  return st;
}
