/* A minimal check harness: each test program runs many checks, prints the failing ones with the
 * engine's last-error text, and exits 0 (all passed), 1 (a check failed) or 77 (skipped; meson
 * counts it as skipped). */
#ifndef COH_TESTS_CHECK_H
#define COH_TESTS_CHECK_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "coh/status.h"

static int check_count, check_failed;

/* No format attribute on purpose: CHECK(cond) with no message passes an empty format. */
static inline void check_note(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
}

#define CHECK(cond, ...)                                                                           \
  do {                                                                                             \
    check_count++;                                                                                 \
    if (!(cond)) {                                                                                 \
      check_failed++;                                                                              \
      fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);                     \
      check_note("" __VA_ARGS__);                                                                  \
      fprintf(stderr, "\n");                                                                       \
    }                                                                                              \
  } while (0)

/* Expects a coh_status of COH_SUCCESS; prints the status name and last error otherwise. */
#define CHECK_OK(expr)                                                                             \
  do {                                                                                             \
    int check_st_ = (int)(expr);                                                                   \
    CHECK(check_st_ == COH_SUCCESS, "%s -> %s: %s", #expr, coh_status_name(check_st_),             \
          coh_last_error());                                                                       \
  } while (0)

/* Expects a specific failing status and a non-empty last-error text. */
#define CHECK_FAILS_WITH(expr, expected)                                                           \
  do {                                                                                             \
    coh_clear_error();                                                                             \
    int check_st_ = (int)(expr);                                                                   \
    CHECK(check_st_ == (int)(expected) && coh_last_error()[0] != '\0',                             \
          "%s -> %s (wanted %s), error text '%s'", #expr, coh_status_name(check_st_),              \
          coh_status_name(expected), coh_last_error());                                            \
  } while (0)

static inline int check_finish(const char *name) {
  printf("%s: %d checks, %d failed\n", name, check_count, check_failed);
  return check_failed ? 1 : 0;
}

static inline int check_skip(const char *name, const char *why) {
  printf("%s: skipped: %s\n", name, why);
  return 77;
}

#endif
