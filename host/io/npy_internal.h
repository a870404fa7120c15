/* Internal: the one .npy header reader and the payload transforms, shared by coh_npy_read /
 * coh_npy_read_as (host/io/npy.c) and the row-streaming reader (host/nystrom/stream_npy.c), so
 * that every input accepts the same files with the same messages. */
#ifndef COH_IO_NPY_INTERNAL_H
#define COH_IO_NPY_INTERNAL_H

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "coh/array.h"
#include "coh/status.h"

#define NPY_MAGIC "\x93NUMPY"
#define NPY_MAGIC_LEN 6

static inline int coh_npy_host_little(void) {
  const uint16_t one = 1;
  unsigned char first;
  memcpy(&first, &one, 1);
  return first == 1;
}

/* What a file's preamble and header say, checked against the file's size. */
typedef struct coh_npy_layout {
  int version;       /* 1, 2 or 3 */
  coh_dtype dtype;   /* the element type stored in the file */
  int swap;          /* the payload's byte order is not the host's */
  int fortran_order; /* first index varies fastest on disk */
  int ndim;
  size_t shape[COH_MAX_DIMS];
  size_t count;         /* product of shape */
  size_t data_bytes;    /* count * item size; the file holds at least this after the header */
  uint64_t data_offset; /* where the payload starts */
} coh_npy_layout;

/* Reads and checks the preamble and header of fp (a regular file), leaving fp at the payload.
 * Errors name the field and what was found, not the path (callers add it). */
coh_status coh_npy_read_layout(FILE *fp, coh_npy_layout *out);

/* fread of exactly n bytes; a short read names `what` (the file shrank, or an I/O error). */
coh_status coh_npy_read_exact(FILE *fp, void *buf, size_t n, const char *what);

/* Puts count items of item bytes into host order (item 2, 4 or 8; 1 is left alone). */
void coh_npy_swap_bytes(void *data, size_t count, size_t item);

/* Copies a Fortran-order payload of the given shape into C order (dst must not overlap src). */
void coh_npy_fortran_to_c(const void *src, void *dst, int ndim, const size_t *shape, size_t item);

/* Where the count converted elements sit, to name the first bad one as numpy indexes it:
 * element `first + i` in C order of an array of this shape. */
typedef struct coh_npy_frame {
  int ndim;
  const size_t *shape;
  size_t first;
} coh_npy_frame;

/* Converts count host-order elements to `to` (COH_DTYPE_F32, F64 or I32). Floats that overflow
 * float32, and for int32 any value out of range, not integral or NaN, fail with
 * COH_ERROR_BAD_INPUT naming the first such element; NaN and Inf stay themselves in floats.
 * Integers beyond 2^24 (float32) or 2^53 (float64) round to nearest, as numpy's astype does. */
coh_status coh_npy_convert(const void *src, coh_dtype from, void *dst, coh_dtype to, size_t count,
                           const coh_npy_frame *frame);

#endif
