/* coh nystrom: what the verbs share: option parsing, index picking, files, the sampled inputs
 * (npy, streamed npy, or an image folder), kernel and plan options, plan reports. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "cli/cmd_nystrom.h"

/* Prefixes the last error with what and where (the library's own helper is internal). */
static coh_status fail_in(coh_status st, const char *what, const char *path) {
  char text[1024];
  snprintf(text, sizeof text, "%s", coh_last_error());
  return coh_fail(st, "%s '%s': %s", what, path, text);
}

/* ---- small parsers -------------------------------------------------------------------------- */

coh_status nys_cli_int(const char *option, const char *text, int lo, int hi, int *out) {
  long v = 0;
  if (!cli_integer(text, lo, hi, &v))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--%s '%s': expected an integer in [%d, %d]",
                    option, text, lo, hi);
  *out = (int)v;
  return COH_SUCCESS;
}

coh_status nys_cli_double(const char *option, const char *text, double lo, double hi, double *out) {
  double v = 0;
  if (!cli_numbers(text, ',', &v, 1, 0) || v < lo || v > hi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--%s '%s': expected a number in [%g, %g]", option,
                    text, lo, hi);
  *out = v;
  return COH_SUCCESS;
}

coh_status nys_cli_grid(const char *option, const char *text, int *w, int *h) {
  char *end;
  long a = strtol(text, &end, 10), b = 0;
  if (end != text && (*end == 'x' || *end == 'X')) {
    const char *q = end + 1;
    b = strtol(q, &end, 10);
    if (end == q) b = 0;
  }
  if (*end || a < 1 || b < 1 || a > 65536 || b > 65536)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--%s '%s': expected WxH, e.g. 64x48", option,
                    text);
  *w = (int)a;
  *h = (int)b;
  return COH_SUCCESS;
}

/* "a:b" -> [a, b) inside [0, limit). */
coh_status nys_cli_span(const char *option, const char *text, int limit, int *start, int *count) {
  char *end;
  long a = strtol(text, &end, 10), b = -1;
  if (end != text && *end == ':') {
    const char *q = end + 1;
    b = strtol(q, &end, 10);
    if (end == q) b = -1;
  }
  if (*end || a < 0 || b <= a || b > limit)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--%s '%s': expected START:END with 0 <= START < END <= %d", option, text,
                    limit);
  *start = (int)a;
  *count = (int)(b - a);
  return COH_SUCCESS;
}

/* ---- files ---------------------------------------------------------------------------------- */

coh_status nys_cli_write_f32(const char *path, const float *data, size_t d0, size_t d1, size_t d2) {
  coh_array a = {COH_DTYPE_F32, d2 > 1 ? 3 : 2, {d0, d1, d2}, (void *)data};
  return coh_npy_write(path, &a);
}

coh_status nys_cli_write_i32(const char *path, const int *data, size_t count) {
  coh_array a = {COH_DTYPE_I32, 1, {count}, (void *)data};
  return coh_npy_write(path, &a);
}

coh_status nys_cli_make_dir(const char *path) {
  if (mkdir(path, 0777) == 0 || errno == EEXIST) return COH_SUCCESS;
  return coh_fail(COH_ERROR_IO, "cannot create the folder '%s': %s", path, strerror(errno));
}

/* A float32 or float64 matrix (rows, cols) or (rows, cols, 1|3) as float32 data. */
static coh_status load_matrix(const char *path, const char *what, coh_array *a, int *rows,
                              int *cols, int *channels) {
  coh_status st = coh_npy_read_as(path, COH_DTYPE_F32, a);
  if (st != COH_SUCCESS) return fail_in(st, what, path);
  const size_t ch = a->ndim == 3 ? a->shape[2] : 1;
  if ((a->ndim != 2 && a->ndim != 3) || (ch != 1 && ch != 3) || a->shape[0] < 1 ||
      a->shape[1] < 1 || a->shape[0] > 1u << 30 || a->shape[1] > 1u << 30) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "%s '%s': shape of rank %d; a matrix (rows, cols) or (rows, cols, 1|3) is "
                  "needed",
                  what, path, a->ndim);
    coh_array_free(a);
    return st;
  }
  if (a->dtype == COH_DTYPE_F64) {
    size_t n = coh_array_count(a);
    float *f = malloc(n * sizeof(float));
    if (!f) {
      coh_array_free(a);
      return coh_fail(COH_ERROR_OUT_OF_MEMORY, "%s '%s': out of memory", what, path);
    }
    for (size_t i = 0; i < n; i++)
      f[i] = (float)((const double *)a->data)[i];
    free(a->data);
    a->data = f;
    a->dtype = COH_DTYPE_F32;
  } else if (a->dtype != COH_DTYPE_F32) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s '%s': dtype %s; float32 or float64 is needed", what,
                  path, coh_dtype_name(a->dtype));
    coh_array_free(a);
    return st;
  }
  *rows = (int)a->shape[0];
  *cols = (int)a->shape[1];
  *channels = (int)ch;
  return COH_SUCCESS;
}

/* Sampled values that are all zero carry no light: the reconstruction would be an all-zero T
 * with a held-out error of 0/0, so they are refused as input. */
static coh_status require_some_light(const coh_array *a, const char *what, const char *path) {
  const float *v = a->data;
  const size_t n = coh_array_count(a);
  for (size_t i = 0; i < n; i++)
    if (v[i] != 0.0f) return COH_SUCCESS;
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "%s '%s': all %zu entries are 0: no light to reconstruct from", what, path, n);
}

/* An index vector of any integer dtype, or floats holding integers (checked by the reader). */
static coh_status load_index(const char *path, const char *what, int **idx, int *count) {
  coh_array a;
  memset(&a, 0, sizeof a);
  coh_status st = coh_npy_read_as(path, COH_DTYPE_I32, &a);
  if (st != COH_SUCCESS) return fail_in(st, what, path);
  const size_t n = coh_array_count(&a);
  if (!(a.ndim == 1 || (a.ndim == 2 && (a.shape[0] == 1 || a.shape[1] == 1))) || n < 1 ||
      n > 1u << 30) {
    coh_array_free(&a);
    return coh_fail(COH_ERROR_BAD_INPUT, "%s '%s': expected a vector of indices", what, path);
  }
  int *v = malloc(sizeof(int) * n);
  if (!v) {
    coh_array_free(&a);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "%s: out of memory", what);
  }
  memcpy(v, a.data, sizeof(int) * n); /* read as int32: integral and in range, or refused */
  coh_array_free(&a);
  *idx = v;
  *count = (int)n;
  return COH_SUCCESS;
}

coh_status nys_cli_write_image(const char *path, const float *values, int w, int h, int channels,
                               size_t stride, double exposure) {
  coh_image img;
  coh_status st = coh_image_alloc(&img, w, h, channels);
  if (st != COH_SUCCESS) return st;
  const float scale = (float)pow(2.0, exposure);
  for (size_t p = 0; p < (size_t)w * (size_t)h; p++)
    for (int c = 0; c < channels; c++)
      img.pixels[p * (size_t)channels + (size_t)c] = scale * values[p * stride + (size_t)c];
  const char *dot = strrchr(path, '.');
  if (dot && !strcasecmp(dot, ".exr"))
    st = coh_exr_write(path, &img, COH_EXR_FLOAT);
  else
    st = coh_image_write(path, &img, 0);
  coh_image_free(&img);
  return st;
}

/* ---- synthetic samples ---------------------------------------------------------------------- */

void nys_cli_sampled_free(nys_cli_sampled *s) {
  free(s->ci);
  free(s->ri);
  free(s->cols);
  free(s->rows);
  memset(s, 0, sizeof *s);
}

coh_status nys_cli_pattern_parse(const char *text, coh_nystrom_pattern *out) {
  if (!text || !strcmp(text, "cvt"))
    *out = COH_NYSTROM_PATTERN_CVT;
  else if (!strcmp(text, "random"))
    *out = COH_NYSTROM_PATTERN_RANDOM;
  else if (!strcmp(text, "colocated"))
    *out = COH_NYSTROM_PATTERN_COLOCATED;
  else if (!strcmp(text, "spread"))
    *out = COH_NYSTROM_PATTERN_SPREAD;
  else
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--pattern '%s': cvt, random, colocated or spread",
                    text);
  return COH_SUCCESS;
}

int nys_cli_gamma_rule(const char *text, coh_nystrom_gamma_rule *rule) {
  if (!text || !strcmp(text, "auto") || !strcmp(text, "heldout"))
    *rule = COH_NYSTROM_GAMMA_HELDOUT;
  else if (!strcmp(text, "objective"))
    *rule = COH_NYSTROM_GAMMA_OBJECTIVE;
  else
    return 0;
  return 1;
}

coh_status nys_cli_sample(const coh_nystrom_synthetic *gen, int c, int r, int reciprocal,
                          unsigned seed, nys_cli_sampled *out) {
  return nys_cli_sample_pattern(gen, c, r, reciprocal, COH_NYSTROM_PATTERN_RANDOM, seed, out);
}

coh_status nys_cli_sample_pattern(const coh_nystrom_synthetic *gen, int c, int r, int reciprocal,
                                  coh_nystrom_pattern pattern, unsigned seed,
                                  nys_cli_sampled *out) {
  memset(out, 0, sizeof *out);
  const coh_nystrom_synthetic_info *in = coh_nystrom_synthetic_get_info(gen);
  if (reciprocal && !in->symmetric)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--reciprocal needs a symmetric generator (pixels == lights)");
  if (c < 1 || c > in->n || (!reciprocal && (r < 1 || r > in->m)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "%d columns and %d rows of a %d x %d matrix: need 1..%d and 1..%d", c, r, in->m,
                    in->n, in->n, in->m);
  out->m = in->m;
  out->n = in->n;
  out->channels = in->channels;
  out->c = c;
  out->r = reciprocal ? 0 : r;
  const size_t nch = (size_t)in->channels;
  out->ci = malloc(sizeof(int) * (size_t)c);
  out->cols = malloc(sizeof(float) * (size_t)in->m * (size_t)c * nch);
  if (!reciprocal) {
    out->ri = malloc(sizeof(int) * (size_t)r);
    out->rows = malloc(sizeof(float) * (size_t)r * (size_t)in->n * nch);
  }
  coh_status st = COH_SUCCESS;
  if (!out->ci || !out->cols || (!reciprocal && (!out->ri || !out->rows))) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for %d samples", c);
  } else {
    st = coh_nystrom_pick_samples(in->pixel_w, in->pixel_h, in->light_w, in->light_h, pattern, seed,
                                  c, out->ci, out->r, out->ri);
    if (st == COH_SUCCESS) st = coh_nystrom_synthetic_columns(gen, out->ci, c, out->cols);
    if (st == COH_SUCCESS && !reciprocal)
      st = coh_nystrom_synthetic_rows(gen, out->ri, r, out->rows);
  }
  if (st != COH_SUCCESS) nys_cli_sampled_free(out);
  return st;
}

coh_nystrom_samples nys_cli_samples_of(const nys_cli_sampled *s, int reciprocal) {
  coh_nystrom_samples x = {s->m, s->n, s->channels, s->c, s->ci, s->cols,
                           NULL, NULL, 0,           NULL, NULL};
  if (!reciprocal) {
    x.r = s->r;
    x.row_index = s->ri;
    x.rows = s->rows;
  }
  return x;
}

/* ---- the inputs every estimate/reconstruct/relight takes
 * ------------------------------------ */

void nys_cli_inputs_free(nys_cli_inputs *in) {
  free(in->folder_cols);
  free(in->folder_rows);
  in->folder_cols = in->folder_rows = NULL;
  coh_array_free(&in->cols_array);
  coh_array_free(&in->rows_array);
  coh_nystrom_npy_close(&in->reader);
  free(in->ci);
  free(in->ri);
  in->ci = in->ri = NULL;
}

/* Every image a folder's manifest lists, as sampled columns and rows. */
static coh_status inputs_load_folder(nys_cli_inputs *in) {
  if (in->columns || in->col_index || in->rows || in->row_index || in->reciprocal)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--folder replaces --columns, --col-index, --rows, --row-index and "
                    "--reciprocal (the manifest says which)");
  coh_nystrom_folder *f = NULL;
  coh_status st = coh_nystrom_folder_open(in->folder, &f);
  if (st != COH_SUCCESS) return st;
  const coh_nystrom_folder_info *fi = coh_nystrom_folder_get_info(f);
  const size_t nch = (size_t)fi->channels;
  in->folder_cols = malloc(sizeof(float) * (size_t)fi->m * (size_t)fi->c * nch);
  in->folder_rows =
      fi->row_index ? malloc(sizeof(float) * (size_t)fi->r * (size_t)fi->n * nch) : NULL;
  in->ci = malloc(sizeof(int) * (size_t)fi->c);
  in->ri = fi->row_index ? malloc(sizeof(int) * (size_t)fi->r) : NULL;
  if (!in->folder_cols || !in->ci || (fi->row_index && (!in->folder_rows || !in->ri))) {
    coh_nystrom_folder_close(&f);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for the folder's images");
  }
  memcpy(in->ci, fi->col_index, sizeof(int) * (size_t)fi->c);
  if (in->ri) memcpy(in->ri, fi->row_index, sizeof(int) * (size_t)fi->r);
  in->reciprocal = !fi->row_index;
  st = coh_nystrom_folder_fetch(f, in->ci, fi->c, in->folder_cols, in->ri, in->ri ? fi->r : 0,
                                in->folder_rows);
  coh_nystrom_samples s = {
      fi->m, fi->n, fi->channels,       fi->c,  in->ci,         in->folder_cols,
      NULL,  NULL,  in->ri ? fi->r : 0, in->ri, in->folder_rows};
  in->s = s;
  coh_nystrom_folder_close(&f);
  return st;
}

/* Loads the inputs; with stream_columns the columns stay on disk (float32 only). */
coh_status nys_cli_inputs_load(nys_cli_inputs *in, int stream_columns) {
  if (in->folder) return inputs_load_folder(in);
  if (!in->columns || !in->col_index)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--columns and --col-index (or --folder) are required");
  if (in->reciprocal == !!(in->rows || in->row_index))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    in->reciprocal ? "--reciprocal takes the rows from the columns: drop --rows "
                                     "and --row-index"
                                   : "give --rows and --row-index, or --reciprocal");
  if (!in->reciprocal && (!in->rows || !in->row_index))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--rows and --row-index go together");
  coh_status st;
  int m = 0, c = 0, ch = 0, r = 0, n = 0, rch = 0, nci = 0, nri = 0;
  if (stream_columns) {
    st = coh_nystrom_npy_open(in->columns, &in->reader);
    if (st != COH_SUCCESS) return st;
    coh_nystrom_npy_shape(in->reader, &m, &c, &ch);
  } else {
    st = load_matrix(in->columns, "--columns", &in->cols_array, &m, &c, &ch);
    if (st == COH_SUCCESS) st = require_some_light(&in->cols_array, "--columns", in->columns);
    if (st != COH_SUCCESS) return st;
  }
  if ((st = load_index(in->col_index, "--col-index", &in->ci, &nci)) != COH_SUCCESS) return st;
  if (nci != c)
    return coh_fail(COH_ERROR_BAD_INPUT, "--columns '%s' holds %d columns, --col-index '%s' %d",
                    in->columns, c, in->col_index, nci);
  if (in->reciprocal) {
    n = m;
  } else {
    if ((st = load_matrix(in->rows, "--rows", &in->rows_array, &r, &n, &rch)) != COH_SUCCESS ||
        (st = require_some_light(&in->rows_array, "--rows", in->rows)) != COH_SUCCESS)
      return st;
    if ((st = load_index(in->row_index, "--row-index", &in->ri, &nri)) != COH_SUCCESS) return st;
    if (nri != r)
      return coh_fail(COH_ERROR_BAD_INPUT, "--rows '%s' holds %d rows, --row-index '%s' %d",
                      in->rows, r, in->row_index, nri);
    if (rch != ch)
      return coh_fail(COH_ERROR_BAD_INPUT, "--columns has %d channels, --rows %d", ch, rch);
  }
  coh_nystrom_samples s = {m,
                           n,
                           ch,
                           c,
                           in->ci,
                           in->cols_array.data,
                           NULL,
                           NULL,
                           in->reciprocal ? 0 : r,
                           in->ri,
                           in->rows_array.data};
  if (stream_columns) {
    s.columns = NULL;
    s.column_reader = coh_nystrom_npy_read_rows;
    s.column_reader_user = in->reader;
  }
  in->s = s;
  return COH_SUCCESS;
}

void nys_cli_input_options(cli_option *o, int *k, nys_cli_inputs *in) {
  o[(*k)++] = (cli_option){"columns", "C.npy", &in->columns, NULL,
                           "sampled columns T[:, J]: (m, c) or (m, c, 3) float32/64"};
  o[(*k)++] = (cli_option){"col-index", "CI.npy", &in->col_index, NULL,
                           "their column indices J (int32, or integral floats)"};
  o[(*k)++] =
      (cli_option){"rows", "R.npy", &in->rows, NULL, "sampled rows T[I, :]: (r, n) or (r, n, 3)"};
  o[(*k)++] = (cli_option){"row-index", "RI.npy", &in->row_index, NULL, "their row indices I"};
  o[(*k)++] = (cli_option){"reciprocal", NULL, NULL, &in->reciprocal,
                           "rows = columns^T at the same indices (T symmetric, m == n)"};
  o[(*k)++] = (cli_option){"folder", "DIR", &in->folder, NULL,
                           "instead: images listed by DIR/manifest.json (docs/nystrom.md)"};
}

/* ---- kernel and plan options ---------------------------------------------------------------- */

void nys_cli_plan_option_list(cli_option *o, int *k, nys_cli_plan_args *a) {
  o[(*k)++] = (cli_option){"kernel", "power|identity", &a->kernel, NULL,
                           "f(x) = x^gamma (kernel Nystrom, default) or x (plain Nystrom)"};
  o[(*k)++] = (cli_option){"gamma", "heldout|objective|G[,G,G]", &a->gamma, NULL,
                           "heldout (default, also auto): eq. 5.9's or a grid gamma, whichever "
                           "predicts held-out sampled rows best; objective: eq. 5.9 (the thesis); "
                           "or fixed (one, or one per RGB channel)"};
  o[(*k)++] = (cli_option){"rcond", "auto|V", &a->rcond, NULL,
                           "pseudo-inverse truncation; auto: by held-out sampled rows"};
  o[(*k)++] = (cli_option){"gemm", "auto|host|clblast", &a->gemm, NULL,
                           "GEMM route (auto: host BLAS on CPU devices, CLBlast on GPUs)"};
  o[(*k)++] = (cli_option){"negative", "clamp|refuse", &a->negative, NULL,
                           "sampled entries < 0: set to 0 and count (default), or exit 2"};
  o[(*k)++] = (cli_option){"bins", "N", &a->bins, NULL, "histogram bins of e_s (default 1000)"};
  o[(*k)++] =
      (cli_option){"x-floor", "X", &a->x_floor, NULL, "floor on x in 1/f'(x) (default 1e-3)"};
  o[(*k)++] = (cli_option){"block-rows", "N", &a->block_rows, NULL,
                           "rows per GEMM block (default: 2 MiB of output per channel)"};
}

coh_status nys_cli_plan_options(const nys_cli_plan_args *a, coh_nystrom_options *o) {
  coh_nystrom_options_default(o);
  coh_status st = COH_SUCCESS;
  if (a->kernel) {
    if (!strcmp(a->kernel, "power"))
      o->kernel = COH_NYSTROM_KERNEL_POWER;
    else if (!strcmp(a->kernel, "identity"))
      o->kernel = COH_NYSTROM_KERNEL_IDENTITY;
    else
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--kernel '%s': power or identity", a->kernel);
  }
  if (!nys_cli_gamma_rule(a->gamma, &o->gamma_rule)) {
    char buf[128];
    snprintf(buf, sizeof buf, "%s", a->gamma);
    int n = 0;
    for (char *save = NULL, *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      if (n >= 3) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--gamma: at most 3 values");
      if ((st = nys_cli_double("gamma", t, 1e-6, 1e6, &o->gamma[n++])) != COH_SUCCESS) return st;
    }
    if (n == 1) o->gamma[1] = o->gamma[2] = o->gamma[0];
    if (n == 2) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--gamma: give 1 or 3 values");
  }
  if (a->rcond && strcmp(a->rcond, "auto") != 0 &&
      (st = nys_cli_double("rcond", a->rcond, 1e-12, 0.999, &o->rcond)) != COH_SUCCESS)
    return st;
  if (a->gemm) {
    if (!strcmp(a->gemm, "auto"))
      o->gemm = COH_NYSTROM_GEMM_AUTO;
    else if (!strcmp(a->gemm, "host"))
      o->gemm = COH_NYSTROM_GEMM_HOST_BLAS;
    else if (!strcmp(a->gemm, "clblast"))
      o->gemm = COH_NYSTROM_GEMM_CLBLAST;
    else
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--gemm '%s': auto, host or clblast", a->gemm);
  }
  if (a->negative) {
    if (!strcmp(a->negative, "clamp"))
      o->negatives = COH_NYSTROM_NEGATIVE_CLAMP;
    else if (!strcmp(a->negative, "refuse"))
      o->negatives = COH_NYSTROM_NEGATIVE_REFUSE;
    else
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--negative '%s': clamp or refuse", a->negative);
  }
  if (a->bins && (st = nys_cli_int("bins", a->bins, 1, 1000000, &o->estimate.bins)) != COH_SUCCESS)
    return st;
  if (a->x_floor &&
      (st = nys_cli_double("x-floor", a->x_floor, 1e-12, 0.5, &o->estimate.x_floor)) != COH_SUCCESS)
    return st;
  if (a->block_rows &&
      (st = nys_cli_int("block-rows", a->block_rows, 1, 1 << 30, &o->block_rows)) != COH_SUCCESS)
    return st;
  return COH_SUCCESS;
}

void nys_cli_json_doubles(FILE *f, const char *key, const double *v, int channels) {
  fprintf(f, ", \"%s\": [", key);
  for (int ch = 0; ch < channels; ch++)
    fprintf(f, isfinite(v[ch]) ? "%s%.9g" : "%snull", ch ? ", " : "", v[ch]);
  fprintf(f, "]");
}

void nys_cli_json_ints(FILE *f, const char *key, const int *v, int channels) {
  fprintf(f, ", \"%s\": [", key);
  for (int ch = 0; ch < channels; ch++)
    fprintf(f, "%s%d", ch ? ", " : "", v[ch]);
  fprintf(f, "]");
}

void nys_cli_json_plan(FILE *f, const coh_nystrom_plan_info *in) {
  fprintf(f,
          "\"m\": %d, \"n\": %d, \"r\": %d, \"c\": %d, \"channels\": %d, \"reciprocal\": %s, "
          "\"kernel\": \"%s\"",
          in->m, in->n, in->r, in->c, in->channels, in->reciprocal ? "true" : "false",
          in->kernel == COH_NYSTROM_KERNEL_POWER ? "power" : "identity");
  nys_cli_json_doubles(f, "gamma", in->gamma, in->channels);
  nys_cli_json_doubles(f, "objective_gamma", in->objective_gamma, in->channels);
  nys_cli_json_doubles(f, "rank_factor", in->rank_factor, in->channels);
  nys_cli_json_doubles(f, "slope_factor", in->slope_factor, in->channels);
  nys_cli_json_doubles(f, "objective", in->objective, in->channels);
  nys_cli_json_ints(f, "rank_kept", in->rank_kept, in->channels);
  nys_cli_json_ints(f, "rank95", in->rank95, in->channels);
  nys_cli_json_doubles(f, "rcond", in->rcond, in->channels);
  nys_cli_json_doubles(f, "cv_error", in->cv_error, in->channels);
  nys_cli_json_doubles(f, "scale", in->scale, in->channels);
  fprintf(f,
          ", \"negatives_clamped\": %zu, \"most_negative\": %.9g, \"a_mismatch\": %.9g, "
          "\"gemm_route\": \"%s\", \"plan_seconds\": %.6f",
          in->negatives_clamped, in->most_negative, in->a_mismatch, in->gemm_route,
          in->plan_seconds);
}

void nys_cli_print_plan(const coh_nystrom_plan_info *in) {
  printf("T is %d x %d (%d channel%s), %d sampled columns, %d sampled rows%s, %s kernel\n", in->m,
         in->n, in->channels, in->channels > 1 ? "s" : "", in->c, in->r,
         in->reciprocal ? " (reciprocal)" : "",
         in->kernel == COH_NYSTROM_KERNEL_POWER ? "power" : "identity");
  for (int ch = 0; ch < in->channels; ch++)
    printf("  channel %d: gamma %.5g  e_r %.5g  e_s %.5g  g %.5g  rank kept %d (rcond %.2g), "
           "rank95 %d, held-out error %.3g%%\n",
           ch, in->gamma[ch], in->rank_factor[ch], in->slope_factor[ch], in->objective[ch],
           in->rank_kept[ch], in->rcond[ch], in->rank95[ch], 100 * in->cv_error[ch]);
}

void nys_cli_notice_negatives(const coh_nystrom_plan_info *in) {
  if (in->negatives_clamped)
    fprintf(stderr, "coh nystrom: %zu sampled entries < 0 clamped to 0 (lowest %g)\n",
            in->negatives_clamped, in->most_negative);
}

double nys_cli_peak_rss_mb(void) {
  struct rusage u;
  if (getrusage(RUSAGE_SELF, &u) != 0) return NAN;
  return (double)u.ru_maxrss / 1024.0; /* Linux: KiB */
}
