/* Multi-file outputs, all or nothing: the files are written into a staging folder and moved into
 * place only when every one of them succeeded.
 *
 *   coh_output_dir *d;
 *   st = coh_output_dir_open("slices", &d);     // creates the staging folder
 *   ... coh_image_write(<coh_output_dir_path(d)>/z0000.png, ...) ...
 *   st = coh_output_dir_finish(&d, st);        // commit if st is COH_SUCCESS, else abort
 *
 * When the folder does not exist yet, the staging folder is its sibling ".name.XXXXXX" and commit
 * renames it into place (one atomic step). When it exists, staging is a hidden folder inside it and
 * commit moves each file in (a rename each, on the same file system), replacing files of the same
 * names and keeping the others. Abort, or SIGINT/SIGTERM/SIGHUP, removes the staging folder. */
#ifndef COH_OUTPUT_DIR_H
#define COH_OUTPUT_DIR_H

#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct coh_output_dir coh_output_dir;

COH_API coh_status coh_output_dir_open(const char *dir, coh_output_dir **out);
/* The staging folder to write the files into (flat: no subfolders). */
COH_API const char *coh_output_dir_path(const coh_output_dir *d);
/* Moves the files into place; on failure nothing new is left in the target folder when it did
 * not exist before. Frees *d and sets it to NULL in every case. */
COH_API coh_status coh_output_dir_commit(coh_output_dir **d);
/* Removes the staging folder and what is in it; accepts NULL and *d == NULL. */
COH_API void coh_output_dir_abort(coh_output_dir **d);
/* Commits when st is COH_SUCCESS (returning the commit's status), else aborts and returns st;
 * *d == NULL returns st. */
COH_API coh_status coh_output_dir_finish(coh_output_dir **d, coh_status st);

/* Outputs at separate paths, all or nothing (e.g. a volume, a map and a plot of one job):
 *
 *   COH_TRY(st, coh_output_set_begin());
 *   ... coh_npy_write(a, ...); coh_image_write(b, ...); ...
 *   st = coh_output_set_finish(st);            // all renamed into place if st is COH_SUCCESS
 *
 * Between the two calls on one thread, each writer still checks what it wrote but leaves its
 * temporary in place (protected from SIGINT/SIGTERM/SIGHUP as before); finish renames them all
 * when st is COH_SUCCESS and removes them otherwise, returning st or the first rename's failure.
 * Sets do not nest, and writes into a coh_output_dir do not belong in one. */
COH_API coh_status coh_output_set_begin(void);
COH_API coh_status coh_output_set_finish(coh_status st);

#ifdef __cplusplus
}
#endif
#endif
