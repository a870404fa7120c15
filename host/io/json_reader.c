/* The JSON cursor of io/json_reader.h. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "io/json_reader.h"

void coh_json_skip_ws(coh_json_cursor *c) {
  while (c->p < c->end && isspace((unsigned char)*c->p))
    c->p++;
}

coh_status coh_json_syntax(coh_json_cursor *c, const char *what) {
  return coh_fail(COH_ERROR_BAD_INPUT, "%s: JSON error at byte %ld: %s", c->file,
                  (long)(c->p - c->begin), what);
}

int coh_json_eat(coh_json_cursor *c, char ch) {
  coh_json_skip_ws(c);
  if (c->p < c->end && *c->p == ch) {
    c->p++;
    return 1;
  }
  return 0;
}

/* A string without escapes other than \" \\ \/ (file names), copied. */
coh_status coh_json_string(coh_json_cursor *c, char **out) {
  coh_json_skip_ws(c);
  if (c->p >= c->end || *c->p != '"') return coh_json_syntax(c, "expected a string");
  const char *s = ++c->p;
  size_t n = 0;
  char *buf = coh_malloc((size_t)(c->end - s) + 1, "a JSON string");
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  while (c->p < c->end && *c->p != '"') {
    if (*c->p == '\\' && c->p + 1 < c->end && strchr("\"\\/", c->p[1])) c->p++;
    buf[n++] = *c->p++;
  }
  if (c->p >= c->end) {
    free(buf);
    return coh_json_syntax(c, "unterminated string");
  }
  c->p++;
  buf[n] = '\0';
  *out = buf;
  return COH_SUCCESS;
}

coh_status coh_json_int(coh_json_cursor *c, int *out) {
  coh_json_skip_ws(c);
  char *end;
  errno = 0;
  long v = strtol(c->p, &end, 10);
  if (end == c->p || errno || v < -2147483647L || v > 2147483647L || *end == '.' || *end == 'e')
    return coh_json_syntax(c, "expected an integer");
  c->p = end;
  *out = (int)v;
  return COH_SUCCESS;
}

/* Skips any JSON value (for keys the manifest does not use). */
coh_status coh_json_skip(coh_json_cursor *c, int depth) {
  coh_json_skip_ws(c);
  if (depth > 32) return coh_json_syntax(c, "nesting too deep");
  if (c->p >= c->end) return coh_json_syntax(c, "unexpected end");
  char *s = NULL;
  coh_status st = COH_SUCCESS;
  if (*c->p == '"') {
    st = coh_json_string(c, &s);
    free(s);
    return st;
  }
  if (*c->p == '{' || *c->p == '[') {
    const char close = *c->p == '{' ? '}' : ']';
    const int object = *c->p == '{';
    c->p++;
    if (coh_json_eat(c, close)) return COH_SUCCESS;
    do {
      if (object) {
        if ((st = coh_json_string(c, &s)) != COH_SUCCESS) return st;
        free(s);
        if (!coh_json_eat(c, ':')) return coh_json_syntax(c, "expected ':'");
      }
      if ((st = coh_json_skip(c, depth + 1)) != COH_SUCCESS) return st;
    } while (coh_json_eat(c, ','));
    return coh_json_eat(c, close) ? COH_SUCCESS
                                  : coh_json_syntax(c, "expected ',' or a closing bracket");
  }
  while (c->p < c->end && (isalnum((unsigned char)*c->p) || strchr("+-.", *c->p)))
    c->p++; /* number, true, false, null */
  return COH_SUCCESS;
}
