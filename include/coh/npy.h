/* NumPy .npy files: float32, float64, uint8, int32; C order; any rank up to COH_MAX_DIMS.
 * Format versions 1.0, 2.0 and 3.0 are read; 1.0 is written (2.0 when the header needs it).
 * Big-endian payloads are byte-swapped on reading. Writes are atomic (temporary + rename). */
#ifndef COH_NPY_H
#define COH_NPY_H

#include "coh/array.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Errors (COH_ERROR_BAD_INPUT unless noted), each naming the file and what was found: bad magic,
 * unsupported version, malformed header dictionary, unsupported dtype (COH_ERROR_UNSUPPORTED),
 * Fortran order (COH_ERROR_UNSUPPORTED), a header claiming sizes that overflow or exceed the
 * file, a truncated payload; COH_ERROR_IO when the file cannot be opened or read. */
COH_API coh_status coh_npy_read(const char *path, coh_array *out);
COH_API coh_status coh_npy_write(const char *path, const coh_array *array);

#ifdef __cplusplus
}
#endif
#endif
