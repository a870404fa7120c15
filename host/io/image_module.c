/* dladdr is a GNU extension. */
#define _GNU_SOURCE
#include "image_module.h"

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../core/error.h"

#define MODULE_NAME "libcoh_oiio.so"

#ifndef COH_OIIO_BUILD_DIR
#define COH_OIIO_BUILD_DIR ""
#endif

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static const coh_oiio_api *loaded_api;
static coh_status load_status;
static char load_message[4096 + 1024]; /* holds a whole path */

static void set_outcome(coh_status st, const char *fmt, const char *a, const char *b) {
  load_status = st;
  snprintf(load_message, sizeof load_message, fmt, a, b);
}

/* The module's path, or "" with load_message set. */
static void find_module(char *path, size_t size) {
  const char *env = getenv("COH_OIIO_MODULE");
  if (env && *env) {
    snprintf(path, size, "%s", env);
    if (access(path, R_OK) == 0) return;
    set_outcome(COH_ERROR_UNSUPPORTED,
                "image support is not available: COH_OIIO_MODULE names '%s', which cannot be "
                "read%s",
                env, "");
    path[0] = '\0';
    return;
  }
  char beside[4096] = "";
  Dl_info info;
  if (dladdr((void *)&coh_oiio_module, &info) && info.dli_fname) {
    const char *slash = strrchr(info.dli_fname, '/');
    if (slash)
      snprintf(beside, sizeof beside, "%.*s", (int)(slash - info.dli_fname), info.dli_fname);
  }
  const char *dirs[2] = {beside, COH_OIIO_BUILD_DIR};
  for (int i = 0; i < 2; i++) {
    if (!dirs[i][0]) continue;
    snprintf(path, size, "%s/%s", dirs[i], MODULE_NAME);
    if (access(path, R_OK) == 0) return;
  }
  set_outcome(COH_ERROR_UNSUPPORTED,
              "image support (PNG/JPEG/TIFF through OpenImageIO) is not available: " MODULE_NAME
              " is neither in '%s' nor in '%s' (set COH_OIIO_MODULE to its path)",
              beside[0] ? beside : "(unknown)", COH_OIIO_BUILD_DIR);
  path[0] = '\0';
}

/* The smaller of the finite address-space and data limits, in bytes; 0 when both are infinite. */
static unsigned long long memory_limit(void) {
  unsigned long long limit = 0;
  const int which[2] = {RLIMIT_AS, RLIMIT_DATA};
  for (int i = 0; i < 2; i++) {
    struct rlimit rl;
    if (getrlimit(which[i], &rl) == 0 && rl.rlim_cur != RLIM_INFINITY &&
        (limit == 0 || (unsigned long long)rl.rlim_cur < limit))
      limit = (unsigned long long)rl.rlim_cur;
  }
  return limit;
}

static const coh_oiio_api *open_module(const char *path) {
  void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL); /* never closed: OpenImageIO stays loaded */
  if (!handle) return NULL;
  coh_oiio_entry_fn entry = (coh_oiio_entry_fn)dlsym(handle, COH_OIIO_ENTRY);
  const coh_oiio_api *api = entry ? entry() : NULL;
  return api && api->abi == COH_OIIO_ABI ? api : NULL;
}

/* 1 when loading and using the module in a child process kills it; the child's exit code tells
 * nothing else worth keeping (the parent's own dlopen reports a refusal in words). */
static int crashes_in_child(const char *path, int *sig) {
  pid_t pid = fork();
  if (pid < 0) return 0; /* cannot tell: go on and load it here */
  if (pid == 0) {
    /* What dies here may print (std::terminate's "terminate called ..."): the caller reports. */
    int null_fd = open("/dev/null", O_WRONLY);
    if (null_fd >= 0) (void)dup2(null_fd, 2);
    const coh_oiio_api *api = open_module(path);
    _exit(api && api->probe() == COH_OIIO_OK ? 0 : 1);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 0;
  *sig = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return *sig != 0;
}

static void load(void) {
  char path[4096];
  find_module(path, sizeof path);
  if (!path[0]) return;
  unsigned long long limit = memory_limit();
  int sig = 0;
  if (limit && crashes_in_child(path, &sig)) {
    load_status = COH_ERROR_OUT_OF_MEMORY;
    snprintf(load_message, sizeof load_message,
             "image support cannot start: loading %s (OpenImageIO and its libraries) dies of "
             "signal %d under this process's memory limit of %llu MiB (ulimit -v/-d); it needs "
             "about 700 MiB",
             path, sig, limit >> 20);
    return;
  }
  dlerror();
  loaded_api = open_module(path);
  if (!loaded_api) {
    const char *why = dlerror();
    set_outcome(limit ? COH_ERROR_OUT_OF_MEMORY : COH_ERROR_UNSUPPORTED,
                "image support is not available: cannot load %s: %s", path,
                why ? why : "not a coh OpenImageIO module of this version");
    return;
  }
  load_status = COH_SUCCESS;
}

coh_status coh_oiio_module(const coh_oiio_api **api) {
  (void)pthread_once(&load_once, load);
  *api = loaded_api;
  if (loaded_api) return COH_SUCCESS;
  return coh_fail(load_status, "%s", load_message);
}
