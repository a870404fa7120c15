#include "coh/array.h"

#include <stdlib.h>
#include <string.h>

#include "alloc.h"
#include "error.h"

size_t coh_dtype_size(coh_dtype dtype) {
  switch (dtype) {
  case COH_DTYPE_F32: return 4;
  case COH_DTYPE_F64: return 8;
  case COH_DTYPE_U8: return 1;
  case COH_DTYPE_I32: return 4;
  case COH_DTYPE_BOOL: return 1;
  case COH_DTYPE_I16: return 2;
  case COH_DTYPE_I64: return 8;
  case COH_DTYPE_F16: return 2;
  }
  return 0;
}

const char *coh_dtype_name(coh_dtype dtype) {
  switch (dtype) {
  case COH_DTYPE_F32: return "float32";
  case COH_DTYPE_F64: return "float64";
  case COH_DTYPE_U8: return "uint8";
  case COH_DTYPE_I32: return "int32";
  case COH_DTYPE_BOOL: return "bool";
  case COH_DTYPE_I16: return "int16";
  case COH_DTYPE_I64: return "int64";
  case COH_DTYPE_F16: return "float16";
  }
  return "unknown";
}

size_t coh_array_count(const coh_array *a) {
  size_t n = 1;
  for (int i = 0; i < a->ndim; i++)
    n *= a->shape[i];
  return n;
}

int coh_array_alloc(coh_array *a, coh_dtype dtype, int ndim, const size_t *shape) {
  memset(a, 0, sizeof *a);
  if (ndim < 0 || ndim > COH_MAX_DIMS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "array rank %d outside 0..%d", ndim, COH_MAX_DIMS);
  size_t count = 1;
  for (int i = 0; i < ndim; i++)
    if (!coh_mul_size(count, shape[i], &count)) return COH_ERROR_OUT_OF_MEMORY;
  void *data = coh_calloc(count, coh_dtype_size(dtype), "an array");
  if (!data) return COH_ERROR_OUT_OF_MEMORY;
  a->dtype = dtype;
  a->ndim = ndim;
  for (int i = 0; i < ndim; i++)
    a->shape[i] = shape[i];
  a->data = data;
  return COH_SUCCESS;
}

void coh_array_free(coh_array *a) {
  if (!a) return;
  free(a->data);
  memset(a, 0, sizeof *a);
}

int coh_image_alloc(coh_image *img, int width, int height, int channels) {
  memset(img, 0, sizeof *img);
  if (width <= 0 || height <= 0 || channels < 1 || channels > 4)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "image %dx%d with %d channels is not allowed",
                    width, height, channels);
  float *p =
      coh_calloc((size_t)width * (size_t)height, (size_t)channels * sizeof(float), "an image");
  if (!p) return COH_ERROR_OUT_OF_MEMORY;
  img->width = width;
  img->height = height;
  img->channels = channels;
  img->pixels = p;
  return COH_SUCCESS;
}

void coh_image_free(coh_image *img) {
  if (!img) return;
  free(img->pixels);
  memset(img, 0, sizeof *img);
}
