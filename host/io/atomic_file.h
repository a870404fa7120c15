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
 * The temporary keeps the target's extension (".name.XXXXXX.exr") so that libraries which pick a
 * format from the file name write the right one. */
#ifndef COH_IO_ATOMIC_FILE_H
#define COH_IO_ATOMIC_FILE_H

#include <stdio.h>

#include "coh/status.h"

typedef struct coh_atomic_file {
  char *target_path;
  char *tmp_path;
  FILE *fp; /* NULL when opened with coh_atomic_open_path() */
} coh_atomic_file;

coh_status coh_atomic_open(coh_atomic_file *f, const char *path);
/* Creates the (empty) temporary but leaves it closed, for libraries that open by name. */
coh_status coh_atomic_open_path(coh_atomic_file *f, const char *path);
coh_status coh_atomic_commit(coh_atomic_file *f);
void coh_atomic_abort(coh_atomic_file *f);

#endif
