/* A whole file into memory (io/read_file.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "io/read_file.h"

coh_status coh_read_file(const char *path, long max_bytes, const char *what, char **data,
                         size_t *size) {
  *data = NULL;
  *size = 0;
  const char *pre = what ? what : "", *sep = what ? " " : "";
  FILE *fp = fopen(path, "rb");
  if (!fp)
    return coh_fail(COH_ERROR_IO, "%s%s%s: cannot open: %s", pre, sep, path, strerror(errno));
  const long n = fseek(fp, 0, SEEK_END) == 0 ? ftell(fp) : -1;
  coh_status st = COH_SUCCESS;
  char *buf = NULL;
  if (n < 0 || n > max_bytes || fseek(fp, 0, SEEK_SET) != 0)
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s%s%s: unreadable or larger than %ld bytes", pre, sep,
                  path, max_bytes);
  else if (!(buf = coh_malloc((size_t)n + 1, "a file's contents")))
    st = COH_ERROR_OUT_OF_MEMORY;
  else if (fread(buf, 1, (size_t)n, fp) != (size_t)n)
    st = coh_fail(COH_ERROR_IO, "%s%s%s: read failed", pre, sep, path);
  fclose(fp);
  if (st != COH_SUCCESS) {
    free(buf);
    return st;
  }
  buf[n] = '\0';
  *data = buf;
  *size = (size_t)n;
  return COH_SUCCESS;
}
