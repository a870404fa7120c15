/* Status codes and the per-thread last-error text.
 *
 * OpenCL error codes keep their values (CL_INVALID_VALUE is -30 here too); the
 * engine's own codes live in a disjoint range starting at -4000, as CLBlast does
 * with its own range. */
#ifndef COH_STATUS_H
#define COH_STATUS_H

/* Marks the library's public functions; everything else in libcoh is hidden. */
#if defined(__GNUC__)
#define COH_API __attribute__((visibility("default")))
#else
#define COH_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum coh_status {
  COH_SUCCESS = 0,
  /* OpenCL codes (-1 .. -1999) pass through unchanged. */
  COH_ERROR_INVALID_ARGUMENT = -4001, /* a caller passed something the API forbids */
  COH_ERROR_BAD_INPUT = -4002,        /* malformed or inconsistent input data or file */
  COH_ERROR_IO = -4003,               /* a file could not be opened, read or written */
  COH_ERROR_OUT_OF_MEMORY = -4004,    /* host or device allocation failed or exceeds a limit */
  COH_ERROR_UNSUPPORTED = -4005,      /* valid but not supported (dtype, device feature, format) */
  COH_ERROR_NO_DEVICE = -4006,        /* the requested device does not exist */
  COH_ERROR_KERNEL_BUILD = -4007,     /* an OpenCL program failed to build; text has the log */
  COH_ERROR_NOT_FOUND = -4008,        /* a named op, kernel or resource is unknown */
  COH_ERROR_MISMATCH = -4009,         /* a self-check found results outside tolerance */
  COH_ERROR_INTERNAL = -4010,         /* an engine invariant failed: a bug, please report */
} coh_status;

/* "COH_ERROR_BAD_INPUT", "CL_OUT_OF_RESOURCES", ... ; never NULL. */
COH_API const char *coh_status_name(int status);

/* What failed, where and why, for the last failing call on this thread.
 * Empty string when nothing failed since coh_clear_error(). Never NULL. */
COH_API const char *coh_last_error(void);
COH_API void coh_clear_error(void);
/* Sets this thread's last-error text (printf format) and returns status: for callbacks that
 * report a failure back through the engine, and for programs built on it. */
COH_API coh_status coh_fail(coh_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* CLI exit code for a status: 0 success, 2 bad usage or bad input, 3 device or runtime failure. */
COH_API int coh_status_exit_code(int status);

#ifdef __cplusplus
}
#endif
#endif
