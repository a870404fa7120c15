/* Internal: a small JSON reader for manifests (a cursor over the text; every error names the file
 * and byte offset). Strings may use the escapes \" \\ \/ only (file names). */
#ifndef COH_IO_JSON_READER_H
#define COH_IO_JSON_READER_H

#include "coh/status.h"

typedef struct coh_json_cursor {
  const char *begin, *p, *end, *file;
} coh_json_cursor;

void coh_json_skip_ws(coh_json_cursor *c);
/* COH_ERROR_BAD_INPUT "FILE: JSON error at byte N: what". */
coh_status coh_json_syntax(coh_json_cursor *c, const char *what);
/* Consumes ch (after white space) if it is next; 1 when it was. */
int coh_json_eat(coh_json_cursor *c, char ch);
coh_status coh_json_string(coh_json_cursor *c, char **out); /* copied; free() it */
coh_status coh_json_int(coh_json_cursor *c, int *out);
/* Skips any value (for keys a reader does not use). */
coh_status coh_json_skip(coh_json_cursor *c, int depth);

#endif
