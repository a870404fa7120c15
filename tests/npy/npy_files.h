/* Scratch files for the npy tests: a fresh temporary folder, paths in it, and .npy files written
 * byte by byte (so the reader is checked against bytes made without it). */
#ifndef COH_TESTS_NPY_FILES_H
#define COH_TESTS_NPY_FILES_H

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char tmp_root[1024];

/* Makes tmp_root, a new folder under $TMPDIR (or /tmp) named after the test; 0 on failure. */
static inline int make_tmp_root(const char *name) {
  const char *base = getenv("TMPDIR");
  snprintf(tmp_root, sizeof tmp_root, "%s/coh-%s-XXXXXX", base && *base ? base : "/tmp", name);
  if (mkdtemp(tmp_root)) return 1;
  perror("mkdtemp");
  return 0;
}

static inline const char *path_of(const char *name) {
  static char buf[4][4200]; /* a few live at once, e.g. two paths in one check */
  static int next;
  char *p = buf[next++ % 4];
  if (snprintf(p, sizeof buf[0], "%s/%s", tmp_root, name) >= (int)sizeof buf[0]) {
    fprintf(stderr, "path too long: %s/%s\n", tmp_root, name);
    exit(1);
  }
  return p;
}

static inline void write_raw(const char *name, const void *bytes, size_t n) {
  FILE *fp = fopen(path_of(name), "wb");
  if (!fp) {
    perror(name);
    exit(1);
  }
  if (n) fwrite(bytes, 1, n, fp);
  fclose(fp);
}

/* Writes magic, the given version, the header text as given (no padding added), then data. */
static inline void write_npy(const char *name, int major, int minor, const char *header,
                             const void *data, size_t data_len) {
  size_t hlen = strlen(header), len_bytes = major == 1 ? 2 : 4;
  size_t n = 8 + len_bytes + hlen + data_len;
  unsigned char *buf = malloc(n);
  memcpy(buf, "\x93NUMPY", 6);
  buf[6] = (unsigned char)major;
  buf[7] = (unsigned char)minor;
  for (size_t i = 0; i < len_bytes; i++)
    buf[8 + i] = (unsigned char)(hlen >> (8 * i));
  memcpy(buf + 8 + len_bytes, header, hlen);
  if (data_len) memcpy(buf + 8 + len_bytes + hlen, data, data_len);
  write_raw(name, buf, n);
  free(buf);
}

static inline void remove_tree(const char *path) {
  struct stat sb;
  if (lstat(path, &sb) != 0) return;
  if (S_ISDIR(sb.st_mode)) {
    DIR *d = opendir(path);
    struct dirent *e;
    while (d && (e = readdir(d))) {
      if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
      char child[4200];
      if (snprintf(child, sizeof child, "%s/%s", path, e->d_name) >= (int)sizeof child) continue;
      remove_tree(child);
    }
    if (d) closedir(d);
    rmdir(path);
  } else {
    unlink(path);
  }
}

static inline int host_little(void) {
  const unsigned short one = 1;
  unsigned char b;
  memcpy(&b, &one, 1);
  return b == 1;
}

#endif
