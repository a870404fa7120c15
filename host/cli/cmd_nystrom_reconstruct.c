/* coh nystrom reconstruct and relight: T block by block to a .npy stream (in core or out of core,
 * with errors against a truth file on the fly), and b = T l without forming T. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "cli/cmd_nystrom.h"

/* ---- reconstruct ---------------------------------------------------------------------------- */

/* Rows of the result compared with a truth file on the fly (eq. 5.10 needs the sample sets). */
typedef struct sink_state {
  coh_nystrom_npy_writer *writer;
  coh_nystrom_npy_reader *truth;
  int row0, col0, width, channels;
  const unsigned char *row_sampled, *col_sampled;
  float *truth_rows;
  int truth_capacity;
  double num, den, unum, uden;
} sink_state;

static coh_status sink_rows(void *user, int row0, int count, const float *src) {
  sink_state *s = user;
  coh_status st = s->writer ? coh_nystrom_npy_write_rows(s->writer, row0, count, src) : COH_SUCCESS;
  if (st != COH_SUCCESS || !s->truth) return st;
  int tm, tn, tch;
  coh_nystrom_npy_shape(s->truth, &tm, &tn, &tch);
  if (count > s->truth_capacity) {
    free(s->truth_rows);
    s->truth_rows = malloc(sizeof(float) * (size_t)count * (size_t)tn * (size_t)tch);
    s->truth_capacity = s->truth_rows ? count : 0;
    if (!s->truth_rows) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory (truth rows)");
  }
  st = coh_nystrom_npy_read_rows(s->truth, s->row0 + row0, count, s->truth_rows);
  if (st != COH_SUCCESS) return st;
  const size_t nch = (size_t)s->channels;
  for (int i = 0; i < count; i++) {
    const int gi = s->row0 + row0 + i;
    for (int j = 0; j < s->width; j++)
      for (size_t ch = 0; ch < nch; ch++) {
        const double t = s->truth_rows[((size_t)i * (size_t)tn + (size_t)(s->col0 + j)) * nch + ch];
        const double d = src[((size_t)i * (size_t)s->width + (size_t)j) * nch + ch] - t;
        s->num += d * d;
        s->den += t * t;
        if (!s->row_sampled[gi] && !s->col_sampled[s->col0 + j]) {
          s->unum += d * d;
          s->uden += t * t;
        }
      }
  }
  return COH_SUCCESS;
}

int nys_cmd_reconstruct(int argc, char **argv) {
  nys_cli_inputs in;
  memset(&in, 0, sizeof in);
  nys_cli_plan_args pa;
  memset(&pa, 0, sizeof pa);
  const char *out = NULL, *device = NULL, *mem_limit = NULL, *rows_span = NULL, *cols_span = NULL,
             *truth = NULL;
  int json = 0, force = 0, profile = 0;
  cli_option o[32];
  int k = 0;
  nys_cli_input_options(o, &k, &in);
  nys_cli_plan_option_list(o, &k, &pa);
  o[k++] = (cli_option){"out", "T.npy", &out, NULL, "the result (float32 .npy), streamed"};
  o[k++] = (cli_option){"row-span", "A:B", &rows_span, NULL, "only rows A..B-1"};
  o[k++] = (cli_option){"col-span", "A:B", &cols_span, NULL, "only columns A..B-1"};
  o[k++] = (cli_option){"mem-limit", "MB", &mem_limit, NULL,
                        "host memory bound: columns stay on disk and blocks shrink to fit"};
  o[k++] = (cli_option){"force", NULL, NULL, &force, "write a result larger than 4 GiB"};
  o[k++] = (cli_option){"truth", "T.npy", &truth, NULL,
                        "full matrix to report the relative errors against (read by rows)"};
  o[k++] = (cli_option){"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"};
  o[k++] = (cli_option){"profile", NULL, NULL, &profile, "per-op timing table at the end"};
  o[k++] = (cli_option){"json", NULL, NULL, &json, "print JSON"};
  o[k] = (cli_option){0};
  const cli_command cmd = {
      "nystrom reconstruct",
      "--columns C.npy --col-index CI.npy (--rows R.npy --row-index RI.npy | --reciprocal) "
      "--out T.npy [options]",
      "Reconstruct T ~ f^-1(f(C) f(A)^+ f(R)) (thesis ch.5) block by block on the device and "
      "stream it to a .npy file; nothing of T is held beyond a few row blocks.",
      "With --mem-limit MB the columns are read from disk by row blocks when they do not fit, "
      "and the block rows are chosen so that the engine's own buffers stay within MB (peak RSS: "
      "MB plus the process's libraries, docs/nystrom.md). The result is bit-identical to an "
      "in-core run with the same --block-rows.",
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  rc = 0;
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = NULL;
  coh_nystrom_plan *plan = NULL;
  sink_state sink;
  memset(&sink, 0, sizeof sink);
  unsigned char *row_mask = NULL, *col_mask = NULL;
  coh_nystrom_options opt;
  double limit_mb = 0;
  COH_TRY(st, nys_cli_plan_options(&pa, &opt));
  if (!out && !truth) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--out T.npy is required (or --truth to compare)");
    goto cleanup;
  }
  if (mem_limit) COH_TRY(st, nys_cli_double("mem-limit", mem_limit, 0.001, 1e9, &limit_mb));
  /* Columns on disk when, with the rows and a plan of full rank, they would take more than half
   * of the bound (decided on the files' sizes, before anything is read). */
  int stream = 0;
  if (mem_limit) {
    struct stat cs, rs;
    const double cbytes = in.columns && stat(in.columns, &cs) == 0 ? (double)cs.st_size : 0;
    const double rbytes = in.rows && stat(in.rows, &rs) == 0 ? (double)rs.st_size : 0;
    const double plan_guess = 3.0 * rbytes; /* Rf (k <= r rows) on the host and the device */
    stream = cbytes > 0.5 * (limit_mb * 1048576 - rbytes - plan_guess);
  }
  COH_TRY(st, nys_cli_inputs_load(&in, stream));
  int row0 = 0, nrows = in.s.m, col0 = 0, ncols = in.s.n;
  if (rows_span) COH_TRY(st, nys_cli_span("row-span", rows_span, in.s.m, &row0, &nrows));
  if (cols_span) COH_TRY(st, nys_cli_span("col-span", cols_span, in.s.n, &col0, &ncols));
  const double out_bytes = 4.0 * nrows * (double)ncols * in.s.channels;
  if (out && out_bytes > NYS_CLI_FORCE_BYTES && !force) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "the result would take %.2f GiB (over 4 GiB); pass --force to write it, or "
                  "--row-span/--col-span for a block",
                  out_bytes / 1073741824.0);
    goto cleanup;
  }
  if ((rc = cli_open_context("nystrom reconstruct", device, profile, &ctx))) goto done;
  COH_TRY(st, coh_nystrom_plan_create(ctx, &in.s, &opt, &plan));
  const coh_nystrom_plan_info *info = coh_nystrom_plan_get_info(plan);
  nys_cli_notice_negatives(info);
  int block_rows = opt.block_rows;
  if (mem_limit && !block_rows) {
    const double resident = (double)info->resident_bytes * 2 +
                            coh_array_count(&in.rows_array) * 4.0 +
                            (stream ? 0 : coh_array_count(&in.cols_array) * 4.0);
    const double per_row = (double)coh_nystrom_bytes_per_block_row(plan, ncols, stream);
    const double room = limit_mb * 1048576 - resident;
    if (room < per_row) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--mem-limit %g MB is too small: the plan and the samples held in memory take "
                    "%.1f MB and one block row %.3f MB",
                    limit_mb, resident / 1048576, per_row / 1048576);
      goto cleanup;
    }
    block_rows = room / per_row > info->block_rows ? info->block_rows : (int)(room / per_row);
  }
  sink.row0 = row0;
  sink.col0 = col0;
  sink.width = ncols;
  sink.channels = in.s.channels;
  if (truth) {
    int tm, tn, tch;
    COH_TRY(st, coh_nystrom_npy_open(truth, &sink.truth));
    coh_nystrom_npy_shape(sink.truth, &tm, &tn, &tch);
    if (tm != in.s.m || tn != in.s.n || tch != in.s.channels) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "--truth '%s' is %d x %d x %d, the samples say %d x %d x %d", truth, tm, tn,
                    tch, in.s.m, in.s.n, in.s.channels);
      goto cleanup;
    }
    row_mask = calloc((size_t)in.s.m, 1);
    col_mask = calloc((size_t)in.s.n, 1);
    if (!row_mask || !col_mask) {
      st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory");
      goto cleanup;
    }
    const int *ri = in.reciprocal ? in.s.col_index : in.s.row_index;
    for (int i = 0; i < info->r; i++)
      row_mask[ri[i]] = 1;
    for (int j = 0; j < in.s.c; j++)
      col_mask[in.s.col_index[j]] = 1;
    sink.row_sampled = row_mask;
    sink.col_sampled = col_mask;
  }
  if (out) COH_TRY(st, coh_nystrom_npy_create(out, nrows, ncols, in.s.channels, &sink.writer));
  coh_nystrom_stats stats;
  COH_TRY(st, coh_nystrom_reconstruct_stream(plan, row0, nrows, col0, ncols, block_rows, sink_rows,
                                             &sink, &stats));
  if (sink.writer) COH_TRY(st, coh_nystrom_npy_commit(&sink.writer));
  const double gflops = stats.gemm_seconds > 0 ? stats.gemm_flops / stats.gemm_seconds / 1e9 : 0;
  const double err = sink.den > 0 ? sqrt(sink.num / sink.den) : NAN;
  const double uerr = sink.uden > 0 ? sqrt(sink.unum / sink.uden) : NAN;
  if (json) {
    printf("{");
    nys_cli_json_plan(stdout, info);
    printf(", \"rows\": %d, \"cols\": %d, \"row0\": %d, \"col0\": %d, \"out_of_core\": %s, "
           "\"block_rows\": %d, \"blocks\": %zu, \"seconds\": %.6f, \"gemm_seconds\": %.6f, "
           "\"map_seconds\": %.6f, \"io_seconds\": %.6f, \"gflops\": %.4f, \"rows_per_second\": "
           "%.2f, \"peak_rss_mb\": %.2f, \"device\": ",
           nrows, ncols, row0, col0, stream ? "true" : "false",
           block_rows ? block_rows : info->block_rows, stats.blocks, stats.seconds,
           stats.gemm_seconds, stats.map_seconds, stats.io_seconds, gflops,
           stats.seconds > 0 ? nrows / stats.seconds : 0, nys_cli_peak_rss_mb());
    cli_json_string(stdout, coh_ctx_device(ctx)->id);
    if (truth) {
      printf(isfinite(err) ? ", \"relative_error\": %.9g" : ", \"relative_error\": null", err);
      printf(isfinite(uerr) ? ", \"unsampled_error\": %.9g" : ", \"unsampled_error\": null", uerr);
    }
    printf("}\n");
  } else {
    nys_cli_print_plan(info);
    printf("reconstructed %d x %d on %s in %.3f s (%zu blocks of %d rows%s): GEMM %.3f s "
           "(%.2f GFLOP/s), inverse map %.3f s, I/O %.3f s; peak RSS %.1f MB\n",
           nrows, ncols, coh_ctx_device(ctx)->id, stats.seconds, stats.blocks,
           block_rows ? block_rows : info->block_rows, stream ? ", columns streamed" : "",
           stats.gemm_seconds, gflops, stats.map_seconds, stats.io_seconds, nys_cli_peak_rss_mb());
    if (truth)
      printf("relative error %.4f%% (all entries), %.4f%% (unsampled block, eq. 5.10)\n", 100 * err,
             100 * uerr);
  }
cleanup:
  if (st != COH_SUCCESS) rc = cli_report("nystrom reconstruct", st);
done:
  coh_nystrom_npy_abort(&sink.writer);
  coh_nystrom_npy_close(&sink.truth);
  free(sink.truth_rows);
  free(row_mask);
  free(col_mask);
  coh_nystrom_plan_destroy(&plan);
  coh_ctx_destroy(&ctx);
  nys_cli_inputs_free(&in);
  return rc;
}

/* ---- relight -------------------------------------------------------------------------------- */

static int is_image_path(const char *p) {
  const char *dot = strrchr(p, '.');
  return dot &&
         (!strcasecmp(dot, ".exr") || !strcasecmp(dot, ".png") || !strcasecmp(dot, ".jpg") ||
          !strcasecmp(dot, ".jpeg") || !strcasecmp(dot, ".tif") || !strcasecmp(dot, ".tiff"));
}

static coh_status square_grid(int count, const char *what, int *w, int *h) {
  int s = (int)llround(sqrt((double)count));
  if (s * s != count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%d %s are not a square grid; give --%s-grid WxH",
                    count, what, !strcmp(what, "pixels") ? "pixel" : "light");
  *w = *h = s;
  return COH_SUCCESS;
}

/* Lights as n x q x channels: an .npy (n,), (n, q) or (n, q, 3), or an image on the light grid. */
static coh_status load_lights(const char *path, int n, int channels, int lw, int lh, float **out,
                              int *q) {
  coh_status st;
  if (is_image_path(path)) {
    coh_image img;
    st = coh_image_read(path, &img, channels == 3 ? COH_IMAGE_AS_RGB : COH_IMAGE_AS_GREY);
    if (st != COH_SUCCESS) return st;
    if (img.width != lw || img.height != lh) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "--lights '%s' is %dx%d, the light grid %dx%d", path,
                    img.width, img.height, lw, lh);
      coh_image_free(&img);
      return st;
    }
    *out = img.pixels; /* n x channels: q = 1 */
    *q = 1;
    return COH_SUCCESS;
  }
  coh_array a;
  memset(&a, 0, sizeof a);
  if ((st = coh_npy_read_as(path, COH_DTYPE_F32, &a)) != COH_SUCCESS) return st;
  const size_t total = coh_array_count(&a);
  const int lch = a.ndim == 3 ? (int)a.shape[2] : 1;
  if (a.dtype != COH_DTYPE_F32 && a.dtype != COH_DTYPE_F64) {
    coh_array_free(&a);
    return coh_fail(COH_ERROR_BAD_INPUT, "--lights '%s': float32/64 data needed", path);
  }
  if (a.ndim < 1 || a.ndim > 3 || a.shape[0] != (size_t)n || (lch != 1 && lch != channels)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "--lights '%s': shape (%zu, ...) of rank %d; expected (%d,), (%d, q) or (%d, "
                  "q, %d)",
                  path, a.ndim ? a.shape[0] : 0, a.ndim, n, n, n, channels);
    coh_array_free(&a);
    return st;
  }
  *q = a.ndim == 1 ? 1 : (int)a.shape[1];
  float *l = malloc(sizeof(float) * (size_t)n * (size_t)*q * (size_t)channels);
  if (!l) {
    coh_array_free(&a);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for the lights");
  }
  for (size_t e = 0; e < (size_t)n * (size_t)*q; e++)
    for (int ch = 0; ch < channels; ch++) {
      size_t src = e * (size_t)lch + (size_t)(lch == 1 ? 0 : ch);
      l[e * (size_t)channels + (size_t)ch] = a.dtype == COH_DTYPE_F32
                                                 ? ((const float *)a.data)[src]
                                                 : (float)((const double *)a.data)[src];
    }
  (void)total;
  coh_array_free(&a);
  *out = l;
  return COH_SUCCESS;
}

int nys_cmd_relight(int argc, char **argv) {
  nys_cli_inputs in;
  memset(&in, 0, sizeof in);
  nys_cli_plan_args pa;
  memset(&pa, 0, sizeof pa);
  const char *lights = NULL, *out = NULL, *device = NULL, *pgrid = NULL, *lgrid = NULL,
             *exposure = NULL;
  int json = 0, profile = 0;
  cli_option o[32];
  int k = 0;
  nys_cli_input_options(o, &k, &in);
  nys_cli_plan_option_list(o, &k, &pa);
  o[k++] = (cli_option){"lights", "L.npy|L.exr", &lights, NULL,
                        "light vectors (n,), (n, q) or (n, q, 3), or an image on the light grid"};
  o[k++] =
      (cli_option){"out", "B.npy|B.exr|B.png", &out, NULL,
                   "relit pixels: .npy (m, q[, 3]) or images on the pixel grid (_NNNN for q>1)"};
  o[k++] = (cli_option){"pixel-grid", "WxH", &pgrid, NULL, "pixel grid (default: square)"};
  o[k++] = (cli_option){"light-grid", "WxH", &lgrid, NULL, "light grid (default: square)"};
  o[k++] = (cli_option){"exposure", "STOPS", &exposure, NULL, "scale images by 2^STOPS"};
  o[k++] = (cli_option){"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"};
  o[k++] = (cli_option){"profile", NULL, NULL, &profile, "per-op timing table at the end"};
  o[k++] = (cli_option){"json", NULL, NULL, &json, "print JSON"};
  o[k] = (cli_option){0};
  const cli_command cmd = {
      "nystrom relight",
      "--columns C.npy --col-index CI.npy (--rows R.npy --row-index RI.npy | --reciprocal) "
      "--lights L.npy --out B.npy [options]",
      "Relight: b = T l for every light vector without forming T (row blocks reconstructed, "
      "multiplied, dropped).",
      NULL,
      o,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  rc = 0;
  coh_status st = COH_SUCCESS;
  coh_ctx *ctx = NULL;
  coh_nystrom_plan *plan = NULL;
  float *l = NULL, *b = NULL;
  int q = 0, pw = 0, ph = 0, lw = 0, lh = 0;
  double stops = 0;
  coh_nystrom_options opt;
  COH_TRY(st, nys_cli_plan_options(&pa, &opt));
  if (!lights || !out) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--lights and --out are required");
    goto cleanup;
  }
  if (exposure) COH_TRY(st, nys_cli_double("exposure", exposure, -64, 64, &stops));
  COH_TRY(st, nys_cli_inputs_load(&in, 0));
  if (pgrid) COH_TRY(st, nys_cli_grid("pixel-grid", pgrid, &pw, &ph));
  if (lgrid) COH_TRY(st, nys_cli_grid("light-grid", lgrid, &lw, &lh));
  if (is_image_path(lights) && !lgrid) COH_TRY(st, square_grid(in.s.n, "lights", &lw, &lh));
  if (is_image_path(out) && !pgrid) COH_TRY(st, square_grid(in.s.m, "pixels", &pw, &ph));
  if ((pgrid && pw * ph != in.s.m) || (lgrid && lw * lh != in.s.n)) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "grids %dx%d / %dx%d do not match T's %d x %d", pw,
                  ph, lw, lh, in.s.m, in.s.n);
    goto cleanup;
  }
  COH_TRY(st, load_lights(lights, in.s.n, in.s.channels, lw, lh, &l, &q));
  if ((rc = cli_open_context("nystrom relight", device, profile, &ctx))) goto done;
  COH_TRY(st, coh_nystrom_plan_create(ctx, &in.s, &opt, &plan));
  nys_cli_notice_negatives(coh_nystrom_plan_get_info(plan));
  b = malloc(sizeof(float) * (size_t)in.s.m * (size_t)q * (size_t)in.s.channels);
  if (!b) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory for the relit pixels");
    goto cleanup;
  }
  coh_nystrom_stats stats;
  COH_TRY(st, coh_nystrom_relight(plan, l, q, opt.block_rows, b, &stats));
  if (is_image_path(out)) {
    const char *dot = strrchr(out, '.');
    for (int j = 0; j < q; j++) {
      char path[4096];
      if (q == 1)
        snprintf(path, sizeof path, "%s", out);
      else
        snprintf(path, sizeof path, "%.*s_%04d%s", (int)(dot - out), out, j, dot);
      COH_TRY(st, nys_cli_write_image(path, b + (size_t)j * (size_t)in.s.channels, pw, ph,
                                      in.s.channels, (size_t)q * (size_t)in.s.channels, stops));
    }
  } else {
    COH_TRY(st, nys_cli_write_f32(out, b, (size_t)in.s.m, (size_t)q, (size_t)in.s.channels));
  }
  const coh_nystrom_plan_info *info = coh_nystrom_plan_get_info(plan);
  if (json) {
    printf("{");
    nys_cli_json_plan(stdout, info);
    printf(", \"lights\": %d, \"seconds\": %.6f, \"gemm_seconds\": %.6f, \"map_seconds\": %.6f, "
           "\"gflops\": %.4f, \"rows_per_second\": %.2f}\n",
           q, stats.seconds, stats.gemm_seconds, stats.map_seconds,
           stats.gemm_seconds > 0 ? stats.gemm_flops / stats.gemm_seconds / 1e9 : 0,
           stats.seconds > 0 ? in.s.m / stats.seconds : 0);
  } else {
    nys_cli_print_plan(info);
    printf("relit %d pixels under %d light%s in %.3f s (GEMM %.3f s, inverse map %.3f s)\n", in.s.m,
           q, q > 1 ? "s" : "", stats.seconds, stats.gemm_seconds, stats.map_seconds);
  }
cleanup:
  if (st != COH_SUCCESS) rc = cli_report("nystrom relight", st);
done:
  free(l);
  free(b);
  coh_nystrom_plan_destroy(&plan);
  coh_ctx_destroy(&ctx);
  nys_cli_inputs_free(&in);
  return rc;
}
