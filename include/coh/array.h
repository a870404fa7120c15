/* Dense host arrays (C order) and images: the currency of the I/O modules. */
#ifndef COH_ARRAY_H
#define COH_ARRAY_H

#include <stddef.h>

#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COH_MAX_DIMS 8

/* F16 is stored as IEEE binary16 bit patterns (uint16_t); BOOL as bytes 0 or 1. New values are
 * appended, so the first four keep their numbers. */
typedef enum coh_dtype {
  COH_DTYPE_F32,
  COH_DTYPE_F64,
  COH_DTYPE_U8,
  COH_DTYPE_I32,
  COH_DTYPE_BOOL,
  COH_DTYPE_I16,
  COH_DTYPE_I64,
  COH_DTYPE_F16
} coh_dtype;

/* shape[0] varies slowest (C order). A volume is (nz, ny, nx) or (nz, ny, nx, 3). */
typedef struct coh_array {
  coh_dtype dtype;
  int ndim;
  size_t shape[COH_MAX_DIMS];
  void *data; /* owned; free with coh_array_free() */
} coh_array;

COH_API size_t coh_dtype_size(coh_dtype dtype);
COH_API const char *coh_dtype_name(coh_dtype dtype); /* numpy's names: "float32", "int16", ... */
COH_API size_t coh_array_count(const coh_array *a);  /* product of shape; 1 for ndim 0 */
/* Allocates zeroed data for the given shape; sets the last error on failure. */
COH_API int coh_array_alloc(coh_array *a, coh_dtype dtype, int ndim, const size_t *shape);
COH_API void coh_array_free(coh_array *a); /* frees data and zeroes *a; accepts a zeroed array */

/* An image: rows top to bottom, pixels interleaved, linear float values. */
typedef struct coh_image {
  int width, height, channels; /* channels 1..4 */
  float *pixels;               /* width*height*channels floats; owned */
} coh_image;

COH_API int coh_image_alloc(coh_image *img, int width, int height, int channels);
COH_API void coh_image_free(coh_image *img);

#ifdef __cplusplus
}
#endif
#endif
