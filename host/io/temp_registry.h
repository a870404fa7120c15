/* Internal: the temporaries of the writes in progress, removed when the process is killed by
 * SIGINT, SIGTERM or SIGHUP, so that an interrupted run leaves no ".name.XXXXXX" behind.
 *
 * A fixed table (no allocation, lock-free slots) that the signal handler can walk safely. The
 * handler is installed on first use, only for signals whose action is still the default one (an
 * embedding program's own handlers are left alone); it removes the registered paths (a staging
 * folder with the files in it), restores the default action and re-raises, so the process still
 * ends by that signal. A path that does not fit a slot is simply not protected. */
#ifndef COH_IO_TEMP_REGISTRY_H
#define COH_IO_TEMP_REGISTRY_H

/* Returns the slot (>= 0) or -1 when the table is full or the path too long. */
int coh_temp_register(const char *path, int is_folder);
/* Forgets a slot; -1 is accepted and ignored. */
void coh_temp_unregister(int slot);

#endif
