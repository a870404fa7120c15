#include "coh/output_dir.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "temp_registry.h"

struct coh_output_dir {
  char *target;  /* the folder asked for */
  char *staging; /* where the files are written */
  int target_existed;
  int signal_slot;
};

static void remove_staging(const char *staging) {
  DIR *dir = opendir(staging);
  if (dir) {
    size_t n = strlen(staging) + 2 + sizeof(((struct dirent *)0)->d_name);
    char *path = malloc(n);
    struct dirent *e;
    while (path && (e = readdir(dir)) != NULL) {
      if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
      snprintf(path, n, "%s/%s", staging, e->d_name);
      (void)unlink(path);
    }
    free(path);
    closedir(dir);
  }
  (void)rmdir(staging);
}

static void destroy(coh_output_dir **pd) {
  coh_output_dir *d = *pd;
  coh_temp_unregister(d->signal_slot);
  free(d->target);
  free(d->staging);
  free(d);
  *pd = NULL;
}

coh_status coh_output_dir_open(const char *dir, coh_output_dir **out) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_output_dir_open: no output");
  *out = NULL;
  if (!dir || !*dir) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_output_dir_open: no folder");
  struct stat sb;
  int existed = stat(dir, &sb) == 0;
  if (existed && !S_ISDIR(sb.st_mode))
    return coh_fail(COH_ERROR_IO, "output folder '%s' exists and is not a folder", dir);
  if (!existed && errno != ENOENT)
    return coh_fail(COH_ERROR_IO, "output folder '%s': %s", dir, strerror(errno));
  coh_output_dir *d = coh_calloc(1, sizeof *d, "an output folder");
  if (!d) return COH_ERROR_OUT_OF_MEMORY;
  d->signal_slot = -1;
  d->target_existed = existed;
  d->target = coh_strdup(dir);
  size_t n = strlen(dir) + 32;
  d->staging = coh_malloc(n, "a staging folder name");
  if (!d->target || !d->staging) {
    destroy(&d);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  size_t len = strlen(dir);
  while (len > 1 && dir[len - 1] == '/') /* "out/" names "out" */
    len--;
  if (existed) {
    snprintf(d->staging, n, "%.*s/.coh-staging.XXXXXX", (int)len, dir);
  } else {
    size_t base_at = len;
    while (base_at > 0 && dir[base_at - 1] != '/')
      base_at--;
    const char *base = dir + base_at;
    snprintf(d->staging, n, "%.*s.%.*s.XXXXXX", (int)(base - dir), dir,
             (int)(len - (size_t)(base - dir)), base);
  }
  if (!mkdtemp(d->staging)) {
    coh_status st =
        coh_fail(COH_ERROR_IO, "cannot create the output folder '%s': %s", dir, strerror(errno));
    destroy(&d);
    return st;
  }
  (void)chmod(d->staging, 0777 & ~(mode_t)022); /* mkdtemp makes 0700; outputs are shared */
  d->signal_slot = coh_temp_register(d->staging, 1);
  *out = d;
  return COH_SUCCESS;
}

const char *coh_output_dir_path(const coh_output_dir *d) { return d ? d->staging : NULL; }

/* Into an existing folder: one rename per file. */
static coh_status move_files_in(const coh_output_dir *d) {
  DIR *dir = opendir(d->staging);
  if (!dir)
    return coh_fail(COH_ERROR_IO, "output folder '%s': cannot list the staging folder: %s",
                    d->target, strerror(errno));
  coh_status st = COH_SUCCESS;
  size_t n = strlen(d->staging) + strlen(d->target) + 512;
  char *from = coh_malloc(n, "a file name"), *to = coh_malloc(n, "a file name");
  struct dirent *e;
  while (st == COH_SUCCESS && from && to && (e = readdir(dir)) != NULL) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    snprintf(from, n, "%s/%s", d->staging, e->d_name);
    snprintf(to, n, "%s/%s", d->target, e->d_name);
    if (rename(from, to) != 0)
      st = coh_fail(COH_ERROR_IO, "cannot move '%s' into place: %s", to, strerror(errno));
  }
  if (!from || !to) st = COH_ERROR_OUT_OF_MEMORY;
  free(from);
  free(to);
  closedir(dir);
  return st;
}

coh_status coh_output_dir_commit(coh_output_dir **pd) {
  if (!pd || !*pd) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_output_dir_commit: no folder");
  coh_output_dir *d = *pd;
  coh_status st = COH_SUCCESS;
  if (!d->target_existed) {
    if (rename(d->staging, d->target) != 0)
      st = coh_fail(COH_ERROR_IO, "cannot move the output folder '%s' into place: %s", d->target,
                    strerror(errno));
  } else {
    st = move_files_in(d);
  }
  if (st != COH_SUCCESS || d->target_existed) remove_staging(d->staging);
  destroy(pd);
  return st;
}

void coh_output_dir_abort(coh_output_dir **pd) {
  if (!pd || !*pd) return;
  remove_staging((*pd)->staging);
  destroy(pd);
}

coh_status coh_output_dir_finish(coh_output_dir **pd, coh_status st) {
  if (!pd || !*pd) return st;
  if (st == COH_SUCCESS) return coh_output_dir_commit(pd);
  coh_output_dir_abort(pd);
  return st;
}
