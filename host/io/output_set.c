/* Outputs at separate paths, all or nothing (coh/output_dir.h): while a set is open on a thread,
 * coh_atomic_commit verifies each temporary and hands it here instead of renaming it. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../core/error.h"
#include "atomic_file.h"
#include "coh/output_dir.h"
#include "temp_registry.h"

typedef struct held_output {
  char *tmp_path, *target_path;
  int signal_slot;
  struct held_output *next;
} held_output;

static _Thread_local int set_open;
static _Thread_local held_output *held; /* newest first */

coh_status coh_output_set_begin(void) {
  if (set_open)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_output_set_begin: a set is already open");
  set_open = 1;
  return COH_SUCCESS;
}

int coh_output_set_hold(coh_atomic_file *f) {
  if (!set_open) return 0;
  held_output *h = malloc(sizeof *h);
  if (!h) return 0; /* renamed at once: the set is then not all or nothing, but nothing is lost */
  h->tmp_path = f->tmp_path;
  h->target_path = f->target_path;
  h->signal_slot = f->signal_slot;
  h->next = held;
  held = h;
  return 1;
}

static void release(held_output *h) {
  coh_temp_unregister(h->signal_slot);
  free(h->tmp_path);
  free(h->target_path);
  free(h);
}

coh_status coh_output_set_finish(coh_status st) {
  if (!set_open) return st;
  set_open = 0;
  /* Oldest first, so that of two outputs to one path the later one stands, as without a set. */
  held_output *order = NULL;
  while (held) {
    held_output *h = held;
    held = h->next;
    h->next = order;
    order = h;
  }
  while (order) {
    held_output *h = order;
    order = h->next;
    if (st == COH_SUCCESS && rename(h->tmp_path, h->target_path) != 0)
      st = coh_fail(COH_ERROR_IO, "cannot move the finished output into place at '%s': %s",
                    h->target_path, strerror(errno));
    else if (st != COH_SUCCESS)
      (void)unlink(h->tmp_path);
    release(h);
  }
  return st;
}
