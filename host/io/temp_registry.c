#include "temp_registry.h"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>
#include <string.h>
#include <sys/syscall.h>
#include <unistd.h>

enum { SLOT_FREE = 0, SLOT_FILLING = 1, SLOT_READY = 2 };
#define TEMP_SLOTS 64
#define TEMP_PATH_MAX 1024

typedef struct temp_slot {
  atomic_int state;
  int is_folder;
  char path[TEMP_PATH_MAX];
} temp_slot;

static temp_slot slots[TEMP_SLOTS];
static const int cleanup_signals[] = {SIGINT, SIGTERM, SIGHUP};

/* The files of a staging folder (no subfolders are made there): getdents64 and unlinkat are plain
 * system calls, safe in a signal handler, unlike opendir/readdir. */
static void remove_folder(const char *path) {
  int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    char buf[4096];
    long n;
    while ((n = syscall(SYS_getdents64, fd, buf, sizeof buf)) > 0)
      for (long at = 0; at < n;) {
        /* struct linux_dirent64: ino (8), off (8), reclen (2), type (1), name */
        unsigned short reclen;
        memcpy(&reclen, buf + at + 16, sizeof reclen);
        const char *name = buf + at + 19;
        if (strcmp(name, ".") != 0 && strcmp(name, "..") != 0) (void)unlinkat(fd, name, 0);
        at += reclen;
      }
    close(fd);
  }
  (void)rmdir(path);
}

static void remove_registered(int sig) {
  for (int i = 0; i < TEMP_SLOTS; i++) {
    if (atomic_load(&slots[i].state) != SLOT_READY) continue;
    if (slots[i].is_folder)
      remove_folder(slots[i].path);
    else
      (void)unlink(slots[i].path);
  }
  struct sigaction dfl;
  memset(&dfl, 0, sizeof dfl);
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  (void)sigaction(sig, &dfl, NULL);
  (void)raise(sig); /* delivered when the handler returns, with the default action */
}

static void install_handlers(void) {
  for (size_t k = 0; k < sizeof cleanup_signals / sizeof cleanup_signals[0]; k++) {
    struct sigaction old;
    if (sigaction(cleanup_signals[k], NULL, &old) != 0) continue;
    if ((old.sa_flags & SA_SIGINFO) || old.sa_handler != SIG_DFL) continue;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = remove_registered;
    sigfillset(&sa.sa_mask); /* no second signal while the table is walked */
    (void)sigaction(cleanup_signals[k], &sa, NULL);
  }
}

int coh_temp_register(const char *path, int is_folder) {
  static pthread_once_t once = PTHREAD_ONCE_INIT;
  (void)pthread_once(&once, install_handlers);
  size_t len = strlen(path);
  if (len >= TEMP_PATH_MAX) return -1;
  for (int i = 0; i < TEMP_SLOTS; i++) {
    int expected = SLOT_FREE;
    if (!atomic_compare_exchange_strong(&slots[i].state, &expected, SLOT_FILLING)) continue;
    memcpy(slots[i].path, path, len + 1);
    slots[i].is_folder = is_folder;
    atomic_store(&slots[i].state, SLOT_READY);
    return i;
  }
  return -1;
}

void coh_temp_unregister(int slot) {
  if (slot >= 0 && slot < TEMP_SLOTS) atomic_store(&slots[slot].state, SLOT_FREE);
}
