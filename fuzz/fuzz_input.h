/* The fuzz input as a file: the engine's readers take paths, so each harness writes the bytes to
 * a per-process temporary (in /dev/shm when there is one) and reads it back through the reader. */
#ifndef COH_FUZZ_INPUT_H
#define COH_FUZZ_INPUT_H

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* A folder of this process's own, created once: "/dev/shm/coh-fuzz-PID" or under $TMPDIR. */
static const char *fuzz_dir(void) {
  static char dir[512];
  if (dir[0]) return dir;
  const char *base = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : getenv("TMPDIR");
  snprintf(dir, sizeof dir, "%s/coh-fuzz-%ld", base ? base : "/tmp", (long)getpid());
  if (mkdir(dir, 0700) != 0 && errno != EEXIST)
    abort(); /* a harness with nowhere to write cannot run */
  return dir;
}

/* Writes data to fuzz_dir()/NAME and returns that path (static storage). */
static const char *fuzz_file(const char *name, const uint8_t *data, size_t size) {
  static char path[600];
  snprintf(path, sizeof path, "%s/%s", fuzz_dir(), name);
  FILE *fp = fopen(path, "wb");
  if (!fp || (size && fwrite(data, 1, size, fp) != size) || fclose(fp) != 0) abort();
  return path;
}

#endif
