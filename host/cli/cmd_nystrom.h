/* coh nystrom: what the verbs in cmd_nystrom.c and cmd_nystrom_experiment.c share. */
#ifndef COH_CLI_CMD_NYSTROM_H
#define COH_CLI_CMD_NYSTROM_H

#include <stdio.h>

#include "cli/cli.h"
#include "coh/nystrom.h"
#include "core/error.h" /* COH_TRY (a macro; the library's helpers stay internal) */

/* Parsing of option values; each sets the last error naming the option on failure. */
coh_status nys_cli_int(const char *option, const char *text, int lo, int hi, int *out);
coh_status nys_cli_double(const char *option, const char *text, double lo, double hi, double *out);
coh_status nys_cli_grid(const char *option, const char *text, int *w, int *h);

/* Writes a float32 array of shape (d0, d1[, d2]) (d2 <= 1 drops the axis) or int32 (d0). */
coh_status nys_cli_write_f32(const char *path, const float *data, size_t d0, size_t d1, size_t d2);
coh_status nys_cli_write_i32(const char *path, const int *data, size_t count);
/* mkdir -p for one level; fine when it exists. */
coh_status nys_cli_make_dir(const char *path);

/* The samples of a synthetic generator at random indices (rows at the column indices when
 * reciprocal). Free the arrays with free(). */
typedef struct nys_cli_sampled {
  int m, n, channels, c, r;
  int *ci, *ri;
  float *cols, *rows;
} nys_cli_sampled;
coh_status nys_cli_sample(const coh_nystrom_synthetic *gen, int c, int r, int reciprocal,
                          unsigned seed, nys_cli_sampled *out);
/* --pattern cvt|random|colocated|spread (NULL: cvt, the least error measured on the noise-free
 * transports of docs/nystrom.md's "Results", though spread was lower with 2% noise, 3.20% against
 * 3.22%: docs/defaults.md, note N2. random is the thesis' validation protocol), and the samples of
 * a generator so placed (coh_nystrom_pick_samples). */
coh_status nys_cli_pattern_parse(const char *text, coh_nystrom_pattern *out);
/* --gamma's rule words into *rule: NULL, "auto" or "heldout" (the default), "objective" (eq. 5.9,
 * the thesis' rule). Returns 0 when text is none of them (a number). */
int nys_cli_gamma_rule(const char *text, coh_nystrom_gamma_rule *rule);
coh_status nys_cli_sample_pattern(const coh_nystrom_synthetic *gen, int c, int r, int reciprocal,
                                  coh_nystrom_pattern pattern, unsigned seed, nys_cli_sampled *out);
void nys_cli_sampled_free(nys_cli_sampled *s);
coh_nystrom_samples nys_cli_samples_of(const nys_cli_sampled *s, int reciprocal);

/* Writes an m x channels vector (m = w h) as an image (EXR float, PNG/JPEG 8-bit sRGB) with the
 * brightness scaled by 2^exposure. */
coh_status nys_cli_write_image(const char *path, const float *values, int w, int h, int channels,
                               size_t stride, double exposure);

/* Results above this need --force (the 4 GiB). */
#define NYS_CLI_FORCE_BYTES ((double)4 * 1024 * 1024 * 1024)

coh_status nys_cli_span(const char *option, const char *text, int limit, int *start, int *count);

/* The sampled inputs of estimate/reconstruct/relight: .npy files (columns optionally streamed),
 * or a folder of images with a manifest. */
typedef struct nys_cli_inputs {
  const char *columns, *col_index, *rows, *row_index, *folder;
  int reciprocal;
  /* loaded */
  coh_array cols_array, rows_array;
  float *folder_cols, *folder_rows;
  coh_nystrom_npy_reader *reader;
  int *ci, *ri;
  coh_nystrom_samples s;
} nys_cli_inputs;
void nys_cli_input_options(cli_option *o, int *k, nys_cli_inputs *in);
coh_status nys_cli_inputs_load(nys_cli_inputs *in, int stream_columns);
void nys_cli_inputs_free(nys_cli_inputs *in);

/* Kernel and plan options (--kernel, --gamma, --rcond, --gemm, --negative, --bins, ...). */
typedef struct nys_cli_plan_args {
  const char *kernel, *gamma, *rcond, *gemm, *negative, *bins, *x_floor, *block_rows;
} nys_cli_plan_args;
void nys_cli_plan_option_list(cli_option *o, int *k, nys_cli_plan_args *a);
coh_status nys_cli_plan_options(const nys_cli_plan_args *a, coh_nystrom_options *o);

/* Reports: JSON fields of a plan, the text summary, the negatives notice (stderr), peak RSS. */
void nys_cli_json_doubles(FILE *f, const char *key, const double *v, int channels);
void nys_cli_json_ints(FILE *f, const char *key, const int *v, int channels);
void nys_cli_json_plan(FILE *f, const coh_nystrom_plan_info *in);
void nys_cli_print_plan(const coh_nystrom_plan_info *in);
void nys_cli_notice_negatives(const coh_nystrom_plan_info *in);
double nys_cli_peak_rss_mb(void);

int nys_cmd_reconstruct(int argc, char **argv);
int nys_cmd_relight(int argc, char **argv);
int nys_cmd_experiment(int argc, char **argv);
int nys_cmd_demo(int argc, char **argv);

#endif
