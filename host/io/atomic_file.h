/* Internal: every output goes to a temporary file in the target's folder and is renamed into
 * place on success, so a failed or interrupted write never leaves a truncated result.
 *
 *   coh_atomic_file f;
 *   COH_TRY(st, coh_atomic_open(&f, path));      // f.fp is open for writing at f.tmp_path
 *   ... fwrite(..., f.fp) ...                     // or hand f.tmp_path to a library writer
 *   st = coh_atomic_commit(&f);                   // flush, fsync, close, rename; aborts on failure
 *   on any earlier failure: coh_atomic_abort(&f); // close and unlink the temporary
 *
 * Commit syncs the data before the rename, also for a temporary that a library wrote and closed by
 * name (f.fp NULL: it is reopened to fsync it), then syncs the folder (best effort) so that the
 * rename itself lasts. Any write error on f.fp is sticky and reported by commit.
 *
 * Before the rename, commit checks what was written: the stream's error state and the fsync result,
 * the file's size against f.expected_size (when not 0), and f.verify (when set), which reads the
 * temporary back, e.g. the whole structure of a PNG. Any failure is COH_ERROR_IO naming the target,
 * and the temporary is removed.
 *
 * The temporary keeps the target's extension (".name.XXXXXX.exr") so that libraries which pick a
 * format from the file name write the right one. It is registered (temp_registry.h) until commit or
 * abort, so that SIGINT/SIGTERM/SIGHUP remove it. */
#ifndef COH_IO_ATOMIC_FILE_H
#define COH_IO_ATOMIC_FILE_H

#include <stdint.h>
#include <stdio.h>

#include "coh/status.h"

typedef struct coh_atomic_file {
  char *target_path;
  char *tmp_path;
  FILE *fp;               /* NULL when opened with coh_atomic_open_path() */
  uint64_t expected_size; /* bytes the finished temporary must hold; 0: not checked */
  /* Reads the finished temporary back; returns COH_SUCCESS or fails naming what is wrong. */
  coh_status (*verify)(const char *tmp_path, const void *context);
  const void *verify_context;
  int signal_slot; /* in temp_registry.c; -1 when not registered */
} coh_atomic_file;

coh_status coh_atomic_open(coh_atomic_file *f, const char *path);
/* Creates the (empty) temporary but leaves it closed, for libraries that open by name. */
coh_status coh_atomic_open_path(coh_atomic_file *f, const char *path);
coh_status coh_atomic_commit(coh_atomic_file *f);
void coh_atomic_abort(coh_atomic_file *f);
/* In output_set.c: when a set is open on this thread, takes over f's verified temporary (1). */
int coh_output_set_hold(coh_atomic_file *f);

#endif
