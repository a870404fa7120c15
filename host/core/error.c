#include "error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define COH_ERROR_TEXT_MAX 16384 /* large enough for an OpenCL build log excerpt */

static _Thread_local char last_error[COH_ERROR_TEXT_MAX];

const char *coh_last_error(void) { return last_error; }

void coh_clear_error(void) { last_error[0] = '\0'; }

coh_status coh_fail(coh_status status, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(last_error, sizeof last_error, fmt, ap);
  va_end(ap);
  return status;
}

coh_status coh_fail_context(coh_status status, const char *fmt, ...) {
  char prefix[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(prefix, sizeof prefix, fmt, ap);
  va_end(ap);
  size_t plen = strlen(prefix);
  size_t olen = strlen(last_error);
  if (plen + 2 >= sizeof last_error) return status;
  if (plen + 2 + olen >= sizeof last_error) olen = sizeof last_error - plen - 3;
  memmove(last_error + plen + 2, last_error, olen);
  last_error[plen + 2 + olen] = '\0';
  memcpy(last_error, prefix, plen);
  last_error[plen] = ':';
  last_error[plen + 1] = ' ';
  return status;
}

coh_status coh_fail_cl(int cl_err, const char *what) {
  return coh_fail((coh_status)cl_err, "%s failed: %s (%d)", what, coh_status_name(cl_err), cl_err);
}
