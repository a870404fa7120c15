/* Internal: checkpoint streams of the inverse module (checkpoint.c). */
#ifndef COH_INVERSE_CHECKPOINT_H
#define COH_INVERSE_CHECKPOINT_H

#include <stddef.h>
#include <stdint.h>

#include "inverse/inverse_internal.h"
#include "io/atomic_file.h"

struct coh_ckpt_writer {
  coh_atomic_file file;
  uint64_t hash;
};
struct coh_ckpt_reader {
  const char *path;
  unsigned char *data;
  size_t size, at; /* size: without the trailing checksum */
};

coh_status coh_ckpt_open(coh_ckpt_writer *w, const char *path);
/* Appends the checksum and renames the file into place (aborts on failure). */
coh_status coh_ckpt_commit(coh_ckpt_writer *w);
void coh_ckpt_abort(coh_ckpt_writer *w);
/* Reads a whole checkpoint and verifies its checksum. */
coh_status coh_ckpt_read(coh_ckpt_reader *r, const char *path);
void coh_ckpt_close(coh_ckpt_reader *r);

#endif
