/* The coh program: shared pieces of the subcommands. */
#ifndef COH_CLI_H
#define COH_CLI_H

#include <stdio.h>

#include "coh/coh.h"

/* One option: "--name VALUE" / "--name=VALUE" (value != NULL) or a flag "--name" (flag != NULL). */
typedef struct cli_option {
  const char *name; /* without the dashes */
  const char *metavar;
  const char **value;
  int *flag;
  const char *help;
} cli_option;

typedef struct cli_command {
  const char *name;
  const char *usage;   /* "IN OUT [options]" */
  const char *summary; /* one line */
  const char *details; /* paragraphs after the options, or NULL */
  const cli_option *options;
  int min_positional, max_positional;
} cli_command;

/* Parses argv (after the subcommand name). Returns -1 to go on, or an exit code: 0 after
 * printing --help, 2 after printing a usage error. */
int cli_parse(const cli_command *cmd, int argc, char **argv, const char **positional, int *count);
void cli_print_help(const cli_command *cmd, FILE *out);
/* Prints "coh CMD: STATUS_NAME: last error" on stderr and returns the exit code for status. */
int cli_report(const char *command, int status);
void cli_json_string(FILE *out, const char *s);
/* Applies --profile to ctx (COH_PROFILE works through the library itself). */
int cli_open_context(const char *command, const char *device, int profile, coh_ctx **ctx);

/* Text built in memory (fprintf to .stream) and saved atomically: a temporary file in the
 * target's folder, renamed into place, so that a failed run leaves no half-written output. */
typedef struct cli_text {
  FILE *stream;
  char *data;
  size_t size;
} cli_text;
void cli_text_open(cli_text *text);
/* Saves and frees the text; a coh_status, with the last-error text set on failure. */
int cli_text_save(cli_text *text, const char *path);

/* "A,B,C" (sep ','; or 'x' for "72x72x10"): count finite decimal numbers (no hexadecimal, inf
 * or nan), or one repeated when `repeat`; 1 when well formed. */
int cli_numbers(const char *s, char sep, double *out, int count, int repeat);
/* One finite decimal number at the start of s (no hexadecimal, inf, nan or leading blanks): 1,
 * with *end just past it. */
int cli_decimal(const char *s, const char **end, double *out);
/* A whole-string decimal integer in [lo, hi]; 1 when well formed. */
int cli_integer(const char *s, long lo, long hi, long *out);

/* A volume file: float32/64 npy of shape (nz, ny, nx) or (nz, ny, nx, 3), as planar channels
 * (data: malloc'd). Errors name the option and file. */
typedef struct cli_volume {
  int nx, ny, nz, channels;
  float *data;
} cli_volume;
coh_status cli_read_volume(const char *path, const char *option, cli_volume *v);
/* Case-insensitive: "x.NPY" has the suffix ".npy". */
int cli_has_suffix(const char *path, const char *suffix);
/* Prefixes the last error text with "what: " (the library's coh_fail_context is internal). */
coh_status cli_with_context(coh_status st, const char *what);

int cmd_info(int argc, char **argv);
int cmd_convert(int argc, char **argv);
int cmd_selftest(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_diffuse(int argc, char **argv);
int cmd_bench(int argc, char **argv);
/* coh demo's diffusion part (cmd_demo_diffusion.c): returns a coh_status. */
int cli_diffusion_demo(coh_ctx *ctx, const char *out_dir);
int cmd_nystrom(int argc, char **argv);
int cmd_solid(int argc, char **argv);
int cmd_inverse(int argc, char **argv);
int cmd_polygrid(int argc, char **argv);
int cmd_render(int argc, char **argv);
/* The demo's polygrid part (cli_polygrid_demo.c): returns a coh_status. */
int cli_polygrid_demo(coh_ctx *ctx, const char *out_dir);
/* coh polygrid solve (cmd_polygrid_solve.c). */
int cli_polygrid_solve(int argc, char **argv);
/* The demo's acquisition part (cmd_inverse.c): returns a coh_status. */
int cli_inverse_demo(coh_ctx *ctx, const char *out_dir);
/* The demo's solid-texture part (cmd_solid.c): outputs under out_dir; returns a coh_status. */
int cli_solid_demo(coh_ctx *ctx, const char *out_dir);
/* The demo's kernel Nystrom part (cmd_nystrom_experiment.c): out_dir/nystrom; a coh_status. */
int cli_nystrom_demo(coh_ctx *ctx, const char *out_dir);

#endif
