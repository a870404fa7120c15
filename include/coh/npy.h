/* NumPy .npy files as numpy writes them: bool, uint8, int16, int32, int64, float16, float32 and
 * float64; either byte order; C or Fortran order; any rank up to COH_MAX_DIMS; format versions
 * 1.0, 2.0 and 3.0. Arrays come back in C order (shape[0] slowest) and host byte order; a
 * Fortran-order file is copied into C order once while reading (peak memory: twice the payload).
 * Writes are C order, version 1.0 (2.0 when the header needs it), atomic (temporary + rename). */
#ifndef COH_NPY_H
#define COH_NPY_H

#include "coh/array.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Reads the array in the file's own dtype. Errors (COH_ERROR_BAD_INPUT unless noted), each
 * naming the file and what was found: bad magic, unsupported version, malformed header
 * dictionary, unsupported dtype (complex, structured, object, strings: COH_ERROR_UNSUPPORTED), a
 * header claiming sizes that overflow or exceed the file, a truncated payload; COH_ERROR_IO when
 * the file cannot be opened or read. */
COH_API coh_status coh_npy_read(const char *path, coh_array *out);

/* Reads any supported dtype converted to `as`: COH_DTYPE_F32, COH_DTYPE_F64 (where floats are
 * expected) or COH_DTYPE_I32 (indices). A value the target cannot hold is COH_ERROR_BAD_INPUT
 * naming its index, e.g. "element (3, 1, 2) is 1e+300: beyond the float32 range": finite float64
 * beyond float32's range; for int32, integers out of range and floats that are NaN, Inf or not
 * integral. NaN and Inf stay NaN and Inf in float targets (callers check finiteness); integers
 * beyond 2^24 (float32) or 2^53 (float64) round to nearest, as numpy's astype does. */
COH_API coh_status coh_npy_read_as(const char *path, coh_dtype as, coh_array *out);

/* Converts an array read by coh_npy_read to `as`, with coh_npy_read_as's checks and messages;
 * out is a new array (in is left as it is). */
COH_API coh_status coh_array_convert(const coh_array *in, coh_dtype as, coh_array *out);

/* Writes any coh_dtype, C order, host byte order. */
COH_API coh_status coh_npy_write(const char *path, const coh_array *array);

#ifdef __cplusplus
}
#endif
#endif
