#include "atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "temp_registry.h"

/* The process umask without changing it (umask() would race with other threads): Linux reports
 * it in /proc/self/status; 022 where that is unavailable. */
static mode_t current_umask(void) {
  mode_t mask = 022;
  FILE *f = fopen("/proc/self/status", "r");
  if (!f) return mask;
  char line[256];
  while (fgets(line, sizeof line, f))
    if (strncmp(line, "Umask:", 6) == 0) {
      mask = (mode_t)strtoul(line + 6, NULL, 8);
      break;
    }
  fclose(f);
  return mask;
}

/* Empty, and registered nowhere (slot 0 is a real slot). */
static void reset(coh_atomic_file *f) {
  memset(f, 0, sizeof *f);
  f->signal_slot = -1;
}

static coh_status make_temporary(coh_atomic_file *f, const char *path, int keep_open) {
  reset(f);
  const char *slash = strrchr(path, '/');
  const char *base = slash ? slash + 1 : path;
  const char *dot = strrchr(base, '.');
  size_t dir_len = (size_t)(base - path);
  size_t ext_len = dot ? strlen(dot) : 0;
  if (*base == '\0')
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "output path '%s' names a folder", path);
  size_t n = strlen(path) + 16;
  char *tmp = coh_malloc(n, "a temporary file name");
  if (!tmp) return COH_ERROR_OUT_OF_MEMORY;
  /* dir/.base.XXXXXX.ext */
  snprintf(tmp, n, "%.*s.%.*s.XXXXXX%s", (int)dir_len, path, (int)(strlen(base) - ext_len), base,
           dot ? dot : "");
  int fd = mkstemps(tmp, (int)ext_len);
  if (fd < 0) {
    coh_status st = coh_fail(COH_ERROR_IO, "cannot create a temporary file for '%s': %s", path,
                             strerror(errno));
    free(tmp);
    return st;
  }
  /* mkstemps creates 0600; outputs get the usual 0666 & ~umask, as fopen would give. A failure
   * only leaves the permissions narrower, so it is not an error. */
  (void)fchmod(fd, 0666 & ~current_umask());
  f->tmp_path = tmp;
  f->signal_slot = coh_temp_register(tmp, 0);
  f->target_path = coh_strdup(path);
  if (!f->target_path) {
    close(fd);
    coh_atomic_abort(f);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  if (keep_open) {
    f->fp = fdopen(fd, "wb");
    if (!f->fp) {
      close(fd);
      coh_atomic_abort(f);
      return coh_fail(COH_ERROR_IO, "cannot open '%s' for writing: %s", path, strerror(errno));
    }
  } else {
    close(fd);
  }
  return COH_SUCCESS;
}

coh_status coh_atomic_open(coh_atomic_file *f, const char *path) {
  return make_temporary(f, path, 1);
}

coh_status coh_atomic_open_path(coh_atomic_file *f, const char *path) {
  return make_temporary(f, path, 0);
}

/* Flushes and closes our own stream. ferror() may have been set by a write long before, when errno
 * has since been overwritten, so the reason comes from a call made here or says that it is not
 * known; never from a stale errno. Returns 0 or sets *why. */
static int finish_stream(FILE *fp, char *why, size_t why_size) {
  int err = 0;
  int earlier = ferror(fp);
  errno = 0;
  if (fflush(fp) != 0)
    err = errno ? errno : EIO;
  else if (fsync(fileno(fp)) != 0)
    err = errno;
  if (fclose(fp) != 0 && !err) err = errno ? errno : EIO;
  if (err)
    snprintf(why, why_size, "%s", strerror(err));
  else if (earlier)
    snprintf(why, why_size, "an earlier write to it failed");
  return err || earlier;
}

/* Libraries write by name and close the file themselves (OpenEXRCore, OpenImageIO), so their data
 * may still sit in the page cache: reopen it and sync before the rename makes it the output. */
static int sync_by_name(const char *tmp_path, char *why, size_t why_size) {
  int fd = open(tmp_path, O_RDONLY | O_CLOEXEC);
  int err = fd < 0 || fsync(fd) != 0 ? errno : 0;
  if (fd >= 0 && close(fd) != 0 && !err) err = errno;
  if (err) snprintf(why, why_size, "cannot sync it to disk: %s", strerror(err));
  return err != 0;
}

/* After the rename: sync the folder so that the new name survives a crash too. Best effort; the
 * output is complete and in place whatever this returns, and some file systems refuse it. */
static void sync_folder(const char *target_path) {
  const char *slash = strrchr(target_path, '/');
  char dir[4096];
  if (!slash)
    snprintf(dir, sizeof dir, ".");
  else if (slash == target_path)
    snprintf(dir, sizeof dir, "/");
  else if ((size_t)(slash - target_path) < sizeof dir)
    snprintf(dir, sizeof dir, "%.*s", (int)(slash - target_path), target_path);
  else
    return;
  int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)fsync(fd);
  close(fd);
}

/* The size on disk against what the writer says it wrote: a library that ignores a failed
 * write (OpenImageIO's PNG writer on a full disk) leaves a short file. */
static int check_size(const char *tmp_path, uint64_t expected, char *why, size_t why_size) {
  struct stat sb;
  if (stat(tmp_path, &sb) != 0) {
    snprintf(why, why_size, "cannot check its size: %s", strerror(errno));
    return 1;
  }
  if (expected != 0 && (uint64_t)sb.st_size != expected) {
    snprintf(why, why_size, "%llu of %llu bytes reached the disk", (unsigned long long)sb.st_size,
             (unsigned long long)expected);
    return 1;
  }
  if (sb.st_size == 0) {
    snprintf(why, why_size, "the file is empty");
    return 1;
  }
  return 0;
}

coh_status coh_atomic_commit(coh_atomic_file *f) {
  char why[256] = "";
  int bad;
  if (f->fp) {
    bad = finish_stream(f->fp, why, sizeof why);
    f->fp = NULL;
  } else {
    bad = sync_by_name(f->tmp_path, why, sizeof why);
  }
  if (!bad) bad = check_size(f->tmp_path, f->expected_size, why, sizeof why);
  if (bad) {
    coh_status st = coh_fail(COH_ERROR_IO, "writing '%s' failed: %s", f->target_path, why);
    coh_atomic_abort(f);
    return st;
  }
  if (f->verify) {
    coh_status st = f->verify(f->tmp_path, f->verify_context);
    if (st != COH_SUCCESS) {
      /* Out of memory while reading back is the system's failure, not the file's. */
      if (st == COH_ERROR_OUT_OF_MEMORY)
        st =
            coh_fail_context(st, "writing '%s': the read-back check could not run", f->target_path);
      else
        st = coh_fail_context(COH_ERROR_IO, "writing '%s' failed, what reached the disk is wrong",
                              f->target_path);
      coh_atomic_abort(f);
      return st;
    }
  }
  if (coh_output_set_hold(f)) { /* renamed with the rest of its set */
    reset(f);
    return COH_SUCCESS;
  }
  if (rename(f->tmp_path, f->target_path) != 0) {
    coh_status st = coh_fail(COH_ERROR_IO, "cannot move the finished output into place at '%s': %s",
                             f->target_path, strerror(errno));
    coh_atomic_abort(f);
    return st;
  }
  coh_temp_unregister(f->signal_slot);
  sync_folder(f->target_path);
  free(f->tmp_path);
  free(f->target_path);
  reset(f);
  return COH_SUCCESS;
}

void coh_atomic_abort(coh_atomic_file *f) {
  if (!f) return;
  if (f->fp) fclose(f->fp);
  if (f->tmp_path) {
    unlink(f->tmp_path);
    coh_temp_unregister(f->signal_slot);
  }
  free(f->tmp_path);
  free(f->target_path);
  reset(f);
}
