/* Internal: OFF and PLY headers checked before Assimp reads the file (found by fuzz/fuzz_mesh):
 * its importers reserve memory for the counts a header claims (a corrupt count in a small file
 * asked for gigabytes), and its binary PLY reader crashed on a header without end_header. */
#ifndef COH_IO_MESH_COUNTS_H
#define COH_IO_MESH_COUNTS_H

#include <stdint.h>
#include <stdio.h>

#include "coh/status.h"

/* COH_ERROR_BAD_INPUT naming the file and what is wrong when an OFF or PLY header claims more
 * elements than file_size bytes can hold (at least one byte each), a PLY header is malformed
 * (no end_header, unknown keyword or type) or binary PLY data is shorter than its header says.
 * Other formats pass. fp is read from its start. */
coh_status coh_mesh_check_counts(FILE *fp, const char *path, uint64_t file_size);

#endif
