#include <errno.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli/cli.h"

void cli_print_help(const cli_command *cmd, FILE *out) {
  fprintf(out, "usage: coh %s %s\n\n%s\n", cmd->name, cmd->usage, cmd->summary);
  if (cmd->options && cmd->options[0].name) {
    fprintf(out, "\noptions:\n");
    for (const cli_option *o = cmd->options; o->name; o++) {
      char left[64];
      snprintf(left, sizeof left, "--%s%s%s", o->name, o->metavar ? " " : "",
               o->metavar ? o->metavar : "");
      fprintf(out, "  %-24s %s\n", left, o->help);
    }
  }
  fprintf(out, "  %-24s %s\n", "--help", "show this help and exit");
  if (cmd->details) fprintf(out, "\n%s\n", cmd->details);
}

static int usage_error(const cli_command *cmd, const char *what, const char *arg) {
  fprintf(stderr, "coh %s: %s%s%s\nusage: coh %s %s (coh %s --help for more)\n", cmd->name, what,
          arg ? " " : "", arg ? arg : "", cmd->name, cmd->usage, cmd->name);
  return 2;
}

int cli_parse(const cli_command *cmd, int argc, char **argv, const char **positional, int *count) {
  *count = 0;
  int options_done = 0;
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    if (options_done || a[0] != '-' || a[1] == '\0') {
      if (*count >= cmd->max_positional) return usage_error(cmd, "unexpected argument", a);
      positional[(*count)++] = a;
      continue;
    }
    if (strcmp(a, "--") == 0) {
      options_done = 1;
      continue;
    }
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      cli_print_help(cmd, stdout);
      return 0;
    }
    if (strncmp(a, "--", 2) != 0) return usage_error(cmd, "unknown option", a);
    const char *name = a + 2;
    const char *eq = strchr(name, '=');
    size_t len = eq ? (size_t)(eq - name) : strlen(name);
    const cli_option *o = cmd->options;
    for (; o && o->name; o++)
      if (strlen(o->name) == len && strncmp(o->name, name, len) == 0) break;
    if (!o || !o->name) return usage_error(cmd, "unknown option", a);
    if (o->flag) {
      if (eq) return usage_error(cmd, "this option takes no value:", a);
      *o->flag = 1;
    } else if (eq) {
      *o->value = eq + 1;
    } else {
      if (i + 1 >= argc) return usage_error(cmd, "missing value for", a);
      *o->value = argv[++i];
    }
  }
  if (*count < cmd->min_positional) return usage_error(cmd, "missing arguments", NULL);
  return -1;
}

int cli_report(const char *command, int status) {
  const char *text = coh_last_error();
  fprintf(stderr, "coh %s: %s: %s\n", command, coh_status_name(status),
          text[0] ? text : "(no details)");
  return coh_status_exit_code(status);
}

void cli_json_string(FILE *out, const char *s) {
  fputc('"', out);
  for (; *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\')
      fprintf(out, "\\%c", c);
    else if (c < 0x20)
      fprintf(out, "\\u%04x", c);
    else
      fputc(c, out);
  }
  fputc('"', out);
}

int cli_open_context(const char *command, const char *device, int profile, coh_ctx **ctx) {
  int st = coh_ctx_create(ctx, device);
  if (st != COH_SUCCESS) return cli_report(command, st);
  if (profile) coh_ctx_set_profiling(*ctx, 1);
  return 0;
}

void cli_text_open(cli_text *t) {
  t->data = NULL;
  t->size = 0;
  t->stream = open_memstream(&t->data, &t->size); /* keeps &t->data: t must stay put */
}

int cli_text_save(cli_text *t, const char *path) {
  int ok = t->stream && fflush(t->stream) == 0;
  if (t->stream) fclose(t->stream);
  t->stream = NULL;
  char tmp[4096];
  int n = snprintf(tmp, sizeof tmp, "%s.XXXXXX", path);
  int fd = ok && n > 0 && (size_t)n < sizeof tmp ? mkstemp(tmp) : -1;
  int st = COH_SUCCESS;
  if (!ok) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory building '%s'", path);
  } else if (fd < 0) {
    st = coh_fail(COH_ERROR_IO, "cannot create a temporary file for '%s': %s", path,
                  strerror(errno));
  } else {
    mode_t mask = umask(022); /* the program's own umask, read without keeping a change */
    umask(mask);
    int bad = fchmod(fd, 0666 & ~mask) != 0 || write(fd, t->data, t->size) != (ssize_t)t->size ||
              fsync(fd) != 0;
    bad |= close(fd) != 0;
    if (bad || rename(tmp, path) != 0) {
      st = coh_fail(COH_ERROR_IO, "cannot write '%s': %s", path, strerror(errno));
      unlink(tmp);
    }
  }
  free(t->data);
  t->data = NULL;
  return st;
}

/* strtod also reads hexadecimal ("0x40" is 64), "inf", "nan" and leading blanks: a number typed
 * by a user is accepted only when what strtod consumed is plain decimal. */
static int plain_decimal(const char *p, const char *end) {
  if (end == p) return 0;
  for (; p < end; p++)
    if (!strchr("0123456789+-.eE", *p)) return 0;
  return 1;
}

int cli_decimal(const char *s, const char **end, double *out) {
  char *stop = NULL;
  errno = 0;
  const double v = strtod(s, &stop);
  if (!plain_decimal(s, stop) || errno || !isfinite(v)) return 0;
  *end = stop;
  *out = v;
  return 1;
}

int cli_numbers(const char *s, char sep, double *out, int count, int repeat) {
  const char *p = s;
  int n = 0;
  if (!s || !*s) return 0;
  while (*p && n < count) {
    const char *end = NULL;
    if (!cli_decimal(p, &end, &out[n++])) return 0;
    p = end;
    if (*p == sep) {
      p++;
      if (!*p) return 0;
    } else if (*p) {
      return 0;
    }
  }
  if (*p) return 0;
  if (n == 1 && repeat)
    for (int i = 1; i < count; i++)
      out[i] = out[0];
  else if (n != count)
    return 0;
  return 1;
}

int cli_integer(const char *s, long lo, long hi, long *out) {
  char *end = NULL;
  errno = 0;
  const long v = s ? strtol(s, &end, 10) : 0;
  if (!s || !plain_decimal(s, end) || strpbrk(s, ".eE") || *end || errno || v < lo || v > hi)
    return 0;
  *out = v;
  return 1;
}
