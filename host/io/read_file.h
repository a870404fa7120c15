/* Internal: a whole file into memory (manifests, checkpoints), with a size bound. */
#ifndef COH_IO_READ_FILE_H
#define COH_IO_READ_FILE_H

#include <stddef.h>

#include "coh/status.h"

/* Reads path (at most max_bytes) into a NUL-terminated buffer the caller frees; errors name the
 * file, prefixed by `what` when not NULL ("checkpoint F: ..."). */
coh_status coh_read_file(const char *path, long max_bytes, const char *what, char **data,
                         size_t *size);

#endif
