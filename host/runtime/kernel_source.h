/* Internal: kernel sources read from a folder ($COH_KERNEL_DIR) the way the build embeds them:
 * `#include "x.cl"` lines are replaced by the file's text (each file once), with #line markers so
 * that build logs point at the right file and line. No -I option is needed (PoCL passes quoted
 * -I paths through literally). */
#ifndef COH_RUNTIME_KERNEL_SOURCE_H
#define COH_RUNTIME_KERNEL_SOURCE_H

#include "coh/status.h"

/* *out: a malloc'ed NUL-terminated source; the caller frees it. */
coh_status coh_kernel_source_load(const char *dir, const char *file_name, char **out);

#endif
