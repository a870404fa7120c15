/* Outputs verified and never left half-written (issue 25 items 1, 3, 6): the atomic file's size
 * and read-back checks, temporaries removed by SIGINT/SIGTERM/SIGHUP (and an embedding program's
 * own handler left alone), multi-file outputs all or nothing, and OpenImageIO loaded only when an
 * image is first written. */
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "coh/coh.h"
#include "io/atomic_file.h"

static char dir[256];

/* Entries of a folder (hidden ones included), "." and ".." not counted. */
static int entries(const char *path) {
  DIR *d = opendir(path);
  if (!d) return -1;
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d)) != NULL)
    n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
  closedir(d);
  return n;
}

static void empty_folder(const char *path) {
  DIR *d = opendir(path);
  if (!d) return;
  struct dirent *e;
  char p[1024];
  while ((e = readdir(d)) != NULL) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    snprintf(p, sizeof p, "%s/%s", path, e->d_name);
    struct stat sb;
    if (lstat(p, &sb) == 0 && S_ISDIR(sb.st_mode)) {
      empty_folder(p);
      rmdir(p);
    } else {
      unlink(p);
    }
  }
  closedir(d);
}

static int exists(const char *path) {
  struct stat sb;
  return stat(path, &sb) == 0;
}

static int loaded(const char *library) {
  FILE *f = fopen("/proc/self/maps", "r");
  if (!f) return -1;
  char line[1024];
  int found = 0;
  while (!found && fgets(line, sizeof line, f))
    found = strstr(line, library) != NULL;
  fclose(f);
  return found;
}

static coh_status refuse(const char *tmp_path, const void *context) {
  (void)tmp_path;
  (void)context;
  return coh_fail(COH_ERROR_IO, "the test's verify refuses it");
}

static coh_status accept(const char *tmp_path, const void *context) {
  (void)context;
  return exists(tmp_path) ? COH_SUCCESS : coh_fail(COH_ERROR_INTERNAL, "no temporary to verify");
}

static void test_commit_checks(void) {
  char path[512];
  snprintf(path, sizeof path, "%s/out.bin", dir);
  coh_atomic_file f;
  /* Fewer bytes on disk than the writer says: what a PNG writer ignoring ENOSPC leaves. */
  CHECK_OK(coh_atomic_open(&f, path));
  fwrite("0123456789", 1, 10, f.fp);
  f.expected_size = 11;
  CHECK_FAILS_WITH(coh_atomic_commit(&f), COH_ERROR_IO);
  CHECK(strstr(coh_last_error(), "10 of 11 bytes") != NULL, "%s", coh_last_error());
  CHECK(entries(dir) == 0, "a short write left %d entries", entries(dir));
  /* An empty result is never renamed into place. */
  CHECK_OK(coh_atomic_open_path(&f, path));
  CHECK_FAILS_WITH(coh_atomic_commit(&f), COH_ERROR_IO);
  CHECK(entries(dir) == 0, "an empty write left %d entries", entries(dir));
  /* The read-back check decides. */
  CHECK_OK(coh_atomic_open(&f, path));
  fwrite("x", 1, 1, f.fp);
  f.verify = refuse;
  CHECK_FAILS_WITH(coh_atomic_commit(&f), COH_ERROR_IO);
  CHECK(strstr(coh_last_error(), "refuses") != NULL, "%s", coh_last_error());
  CHECK(entries(dir) == 0, "a refused write left %d entries", entries(dir));
  CHECK_OK(coh_atomic_open(&f, path));
  fwrite("xy", 1, 2, f.fp);
  f.expected_size = 2;
  f.verify = accept;
  CHECK_OK(coh_atomic_commit(&f));
  CHECK(exists(path) && entries(dir) == 1, "the verified output is not alone in place");
  unlink(path);
}

static void ignore_signal(int sig) { (void)sig; }

/* In a child: a temporary (or a staging folder with a file in it) being written when `sig`
 * arrives. Returns the child's wait status. own_handler: the child installs its handler first. */
static int interrupted_child(int sig, int folder, int own_handler) {
  pid_t pid = fork();
  if (pid == 0) {
    if (own_handler) {
      struct sigaction sa;
      memset(&sa, 0, sizeof sa);
      sa.sa_handler = ignore_signal;
      sigemptyset(&sa.sa_mask);
      sigaction(sig, &sa, NULL);
    }
    char path[512];
    coh_atomic_file f;
    coh_output_dir *staged = NULL;
    if (folder) {
      snprintf(path, sizeof path, "%s/set", dir);
      if (coh_output_dir_open(path, &staged) != COH_SUCCESS) _exit(10);
      snprintf(path, sizeof path, "%s/a.bin", coh_output_dir_path(staged));
      FILE *fp = fopen(path, "wb");
      if (!fp) _exit(11);
      fputs("partial", fp);
      fclose(fp);
    } else {
      snprintf(path, sizeof path, "%s/T.npy", dir);
      if (coh_atomic_open(&f, path) != COH_SUCCESS) _exit(12);
      fputs("partial", f.fp);
      fflush(f.fp);
    }
    raise(sig);
    _exit(own_handler ? 0 : 13); /* reached only when a handler returned */
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

static void test_signals(void) {
  const int sigs[3] = {SIGINT, SIGTERM, SIGHUP};
  for (int folder = 0; folder < 2; folder++)
    for (int k = 0; k < 3; k++) {
      int status = interrupted_child(sigs[k], folder, 0);
      CHECK(WIFSIGNALED(status) && WTERMSIG(status) == sigs[k],
            "%s, signal %d: the child did not die of it (status 0x%x)", folder ? "folder" : "file",
            sigs[k], status);
      CHECK(entries(dir) == 0, "%s, signal %d: %d entries left", folder ? "folder" : "file",
            sigs[k], entries(dir));
      empty_folder(dir);
    }
  /* A program's own handler stays: the signal is its business, the temporary stays until it
   * aborts or commits. */
  int status = interrupted_child(SIGHUP, 0, 1);
  CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "own handler: status 0x%x", status);
  CHECK(entries(dir) == 1, "own handler: %d entries (the live temporary expected)", entries(dir));
  empty_folder(dir);
}

static coh_status write_file(const char *folder, const char *name) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", folder, name);
  coh_atomic_file f;
  coh_status st = coh_atomic_open(&f, path);
  if (st != COH_SUCCESS) return st;
  fputs(name, f.fp);
  return coh_atomic_commit(&f);
}

static void test_output_dir(void) {
  char target[512], path[600];
  coh_output_dir *d = NULL;
  /* A new folder: appears whole, in one rename. */
  snprintf(target, sizeof target, "%s/new", dir);
  CHECK_OK(coh_output_dir_open(target, &d));
  CHECK(!exists(target), "the target exists before the commit");
  CHECK_OK(write_file(coh_output_dir_path(d), "a.txt"));
  CHECK_OK(write_file(coh_output_dir_path(d), "b.txt"));
  CHECK_OK(coh_output_dir_finish(&d, COH_SUCCESS));
  CHECK(d == NULL && entries(target) == 2 && entries(dir) == 1, "new: %d files, %d entries",
        entries(target), entries(dir));
  /* An existing folder keeps its other files; files of the same name are replaced. */
  CHECK_OK(coh_output_dir_open(target, &d));
  CHECK_OK(write_file(coh_output_dir_path(d), "b.txt"));
  CHECK_OK(write_file(coh_output_dir_path(d), "c.txt"));
  CHECK_OK(coh_output_dir_commit(&d));
  CHECK(entries(target) == 3, "existing: %d entries (a, b, c expected)", entries(target));
  /* A failure part-way: nothing new anywhere. */
  CHECK_OK(coh_output_dir_open(target, &d));
  CHECK_OK(write_file(coh_output_dir_path(d), "d.txt"));
  CHECK(coh_output_dir_finish(&d, COH_ERROR_IO) == COH_ERROR_IO && d == NULL, "finish(error)");
  snprintf(path, sizeof path, "%s/d.txt", target);
  CHECK(!exists(path) && entries(target) == 3, "an aborted set left files: %d", entries(target));
  snprintf(target, sizeof target, "%s/other", dir);
  CHECK_OK(coh_output_dir_open(target, &d));
  CHECK_OK(write_file(coh_output_dir_path(d), "a.txt"));
  coh_output_dir_abort(&d);
  CHECK(!exists(target) && entries(dir) == 1, "an aborted new folder left %d entries",
        entries(dir));
  /* A file where the folder should be. */
  snprintf(target, sizeof target, "%s/new/a.txt", dir);
  CHECK_FAILS_WITH(coh_output_dir_open(target, &d), COH_ERROR_IO);
  empty_folder(dir);
}

/* Outputs at separate paths (coh_output_set): none in place before finish, all after a success,
 * none after a failure (an older file of the same name kept), and sets do not nest. */
static void test_output_set(void) {
  char sub[512], path[600];
  snprintf(sub, sizeof sub, "%s/sub", dir);
  CHECK(mkdir(sub, 0777) == 0, "mkdir %s", sub);
  CHECK_OK(coh_output_set_begin());
  CHECK_FAILS_WITH(coh_output_set_begin(), COH_ERROR_INVALID_ARGUMENT);
  CHECK_OK(write_file(dir, "a.txt"));
  CHECK_OK(write_file(sub, "b.txt"));
  snprintf(path, sizeof path, "%s/a.txt", dir);
  CHECK(!exists(path) && entries(dir) == 2 && entries(sub) == 1,
        "before finish: a.txt %d, %d and %d entries (the temporaries)", exists(path), entries(dir),
        entries(sub));
  CHECK_OK(coh_output_set_finish(COH_SUCCESS));
  snprintf(path, sizeof path, "%s/b.txt", sub);
  CHECK(exists(path) && entries(dir) == 2 && entries(sub) == 1, "after finish: %d, %d entries",
        entries(dir), entries(sub));
  /* A failure after the first write: neither output, the old a.txt untouched. */
  CHECK_OK(coh_output_set_begin());
  CHECK_OK(write_file(dir, "a.txt"));
  CHECK_OK(write_file(sub, "c.txt"));
  CHECK(coh_output_set_finish(COH_ERROR_IO) == COH_ERROR_IO, "finish(error) keeps the status");
  snprintf(path, sizeof path, "%s/c.txt", sub);
  CHECK(!exists(path) && entries(dir) == 2 && entries(sub) == 1, "a failed set left %d, %d entries",
        entries(dir), entries(sub));
  CHECK(coh_output_set_finish(COH_ERROR_BAD_INPUT) == COH_ERROR_BAD_INPUT, "finish without a set");
  empty_folder(dir);
}

/* OpenImageIO (~260 libraries) is loaded on the first PNG write, not before. */
static void test_lazy_codecs(void) {
  CHECK(loaded("libOpenImageIO") == 0, "OpenImageIO is loaded before any image is written");
  char path[512];
  snprintf(path, sizeof path, "%s/x.exr", dir);
  coh_image img;
  CHECK_OK(coh_image_alloc(&img, 8, 4, 3));
  for (int i = 0; i < 8 * 4 * 3; i++)
    img.pixels[i] = (float)i / 96.0f;
  CHECK_OK(coh_image_write(path, &img, 0));
  CHECK(loaded("libOpenImageIO") == 0, "writing EXR loaded OpenImageIO");
  snprintf(path, sizeof path, "%s/x.png", dir);
  CHECK_OK(coh_image_write(path, &img, 0));
  CHECK(loaded("libOpenImageIO") == 1, "writing PNG did not load OpenImageIO");
  coh_image back;
  CHECK_OK(coh_image_read(path, &back, 0));
  CHECK(back.width == 8 && back.height == 4 && back.channels == 3, "PNG read back %dx%d c%d",
        back.width, back.height, back.channels);
  coh_image_free(&back);
  coh_image_free(&img);
  empty_folder(dir);
}

int main(void) {
  snprintf(dir, sizeof dir, "/tmp/coh-writes-XXXXXX");
  if (!mkdtemp(dir)) return check_skip("writes", "cannot make a scratch folder");
  test_lazy_codecs(); /* first: nothing may have loaded the codecs yet */
  test_commit_checks();
  test_signals();
  test_output_dir();
  test_output_set();
  empty_folder(dir);
  rmdir(dir);
  return check_finish("writes");
}
