/* The row-block pipeline of kernel Nyström: for each block of b rows of C and each channel,
 *   forward op   f(C_blk)                        (b x c, de-interleaved, clamped, scaled)
 *   GEMM 1       G = f(C_blk) M                  (b x c x k)
 *   GEMM 2       K_blk = G Rf[:, cols]           (b x k x width)
 *   inverse op   T_blk = scale f^-1(K_blk)       (on the GEMM output block while it is in cache)
 *   [relight]    B_blk = T_blk L                 (b x width x q)
 * then the block goes to the caller and is dropped. Every step finishes before the next is timed,
 * so GEMM and map times are separate; block boundaries depend only on the request, so a streamed
 * (out-of-core) request gives the same bits as an in-core one with the same block rows. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "nystrom/nystrom_internal.h"

typedef struct exec {
  coh_nystrom_plan *p;
  coh_ctx *ctx;
  int clblast;
  int width, b, q;
  coh_buffer *cblk, *fc, *g, *kb, *out, *tb, *bb;
  coh_buffer *mdev[COH_NYSTROM_MAX_CHANNELS], *rfdev[COH_NYSTROM_MAX_CHANNELS],
      *ldev[COH_NYSTROM_MAX_CHANNELS];
  float *rf[COH_NYSTROM_MAX_CHANNELS]; /* k x width, packed (or the plan's own) */
  int rf_owned[COH_NYSTROM_MAX_CHANNELS];
  float *l[COH_NYSTROM_MAX_CHANNELS]; /* width x q (relight) */
  float *g_host, *bb_host, *rows_host, *result_host;
  coh_nystrom_stats st;
} exec;

static void exec_free(exec *e) {
  coh_buffer **bufs[] = {&e->cblk, &e->fc, &e->g, &e->kb, &e->out, &e->tb, &e->bb};
  for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++)
    coh_buffer_destroy(bufs[i]);
  for (int ch = 0; ch < COH_NYSTROM_MAX_CHANNELS; ch++) {
    coh_buffer_destroy(&e->mdev[ch]);
    coh_buffer_destroy(&e->rfdev[ch]);
    coh_buffer_destroy(&e->ldev[ch]);
    if (e->rf_owned[ch]) free(e->rf[ch]);
    free(e->l[ch]);
  }
  free(e->g_host);
  free(e->bb_host);
  free(e->rows_host);
  free(e->result_host);
}

static coh_status upload(coh_ctx *ctx, const float *src, size_t floats, coh_buffer **buf) {
  coh_status st = coh_buffer_create(ctx, floats * sizeof(float), buf);
  if (st == COH_SUCCESS) st = coh_buffer_write(ctx, *buf, 0, floats * sizeof(float), src);
  return st;
}

static int max_rank(const coh_nystrom_plan *p) {
  int k = 1;
  for (int ch = 0; ch < p->channels; ch++)
    if (p->ch[ch].k > k) k = p->ch[ch].k;
  return k;
}

/* Rf columns for the request: [col0, col0+width) or the list cols. */
static coh_status pack_rf(exec *e, int col0, const int *cols) {
  coh_nystrom_plan *p = e->p;
  for (int ch = 0; ch < p->channels; ch++) {
    const nys_channel *c = &p->ch[ch];
    if (!cols && col0 == 0 && e->width == p->n) {
      e->rf[ch] = c->rf;
      continue;
    }
    e->rf[ch] = coh_malloc((size_t)c->k * (size_t)e->width * sizeof(float), "columns of Rf");
    if (!e->rf[ch]) return COH_ERROR_OUT_OF_MEMORY;
    e->rf_owned[ch] = 1;
    for (int l = 0; l < c->k; l++)
      for (int j = 0; j < e->width; j++)
        e->rf[ch][(size_t)l * (size_t)e->width + (size_t)j] =
            c->rf[(size_t)l * (size_t)p->n + (size_t)(cols ? cols[j] : col0 + j)];
  }
  return COH_SUCCESS;
}

static coh_status exec_init(exec *e, coh_nystrom_plan *p, int width, int block_rows, int col0,
                            const int *cols, const float *lights, int q) {
  memset(e, 0, sizeof *e);
  e->p = p;
  e->ctx = p->ctx;
  e->clblast = p->route == COH_NYSTROM_GEMM_CLBLAST;
  e->width = width;
  e->q = q;
  size_t b = block_rows > 0          ? (size_t)block_rows
             : p->opt.block_rows > 0 ? (size_t)p->opt.block_rows
                                     : p->opt.block_bytes / ((size_t)width * sizeof(float));
  if (b < 1) b = 1;
  if (b > (size_t)p->m) b = (size_t)p->m;
  e->b = (int)b;
  const size_t nch = (size_t)p->channels, bc = b * (size_t)p->c, bw = b * (size_t)width;
  const int kmax = max_rank(p);
  coh_status st = COH_SUCCESS;
  COH_TRY(st, pack_rf(e, col0, cols));
  COH_TRY(st, coh_buffer_create(e->ctx, bc * nch * sizeof(float), &e->cblk));
  COH_TRY(st, nys_host_buffer(e->ctx, bc * sizeof(float), &e->fc));
  COH_TRY(st, nys_host_buffer(e->ctx, bw * sizeof(float), &e->kb));
  if (q > 0) {
    COH_TRY(st, nys_host_buffer(e->ctx, bw * sizeof(float), &e->tb));
  } else if (nch > 1) {
    COH_TRY(st, nys_host_buffer(e->ctx, bw * nch * sizeof(float), &e->out));
  }
  if (e->clblast) {
    COH_TRY(st, coh_buffer_create(e->ctx, b * (size_t)kmax * sizeof(float), &e->g));
    if (q > 0) COH_TRY(st, coh_buffer_create(e->ctx, b * (size_t)q * sizeof(float), &e->bb));
    for (int ch = 0; ch < p->channels; ch++) {
      const nys_channel *c = &p->ch[ch];
      COH_TRY(st, upload(e->ctx, c->m, (size_t)p->c * (size_t)c->k, &e->mdev[ch]));
      COH_TRY(st, upload(e->ctx, e->rf[ch], (size_t)c->k * (size_t)width, &e->rfdev[ch]));
    }
  } else {
    e->g_host = coh_malloc(b * (size_t)kmax * sizeof(float), "a block of f(C) M");
    if (!e->g_host) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
  }
  if (q > 0) {
    e->bb_host = coh_malloc(b * (size_t)q * sizeof(float), "a block of relit pixels");
    if (!e->bb_host) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (int ch = 0; ch < p->channels; ch++) {
      e->l[ch] = coh_malloc((size_t)width * (size_t)q * sizeof(float), "one channel of lights");
      if (!e->l[ch]) {
        st = COH_ERROR_OUT_OF_MEMORY;
        goto cleanup;
      }
      for (size_t i = 0; i < (size_t)width * (size_t)q; i++)
        e->l[ch][i] = lights[i * nch + (size_t)ch];
      if (e->clblast)
        COH_TRY(st, upload(e->ctx, e->l[ch], (size_t)width * (size_t)q, &e->ldev[ch]));
    }
  }
  if (!p->columns || cols) {
    e->rows_host = coh_malloc(bc * nch * sizeof(float), "a block of sampled columns");
    if (!e->rows_host) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
  }
cleanup:
  return st;
}

static nys_operand on_buf(coh_buffer *b) { return (nys_operand){b, NULL, 0}; }
static nys_operand on_host(float *h) { return (nys_operand){NULL, h, 0}; }

/* Waits for a GEMM's completion event (host route: the unmaps) and releases it. */
static coh_status settle(cl_event *ev) {
  if (!*ev) return COH_SUCCESS;
  cl_int err = clWaitForEvents(1, ev);
  clReleaseEvent(*ev);
  *ev = NULL;
  return err == CL_SUCCESS ? COH_SUCCESS : coh_fail_cl(err, "waiting for a nystrom GEMM");
}

/* One channel of one block: forward, two GEMMs, inverse into dst (interleaved) or tb (relight),
 * then the relight GEMM into bb. */
static coh_status block_channel(exec *e, int rows, int ch) {
  coh_nystrom_plan *p = e->p;
  const nys_channel *c = &p->ch[ch];
  const int mode = p->opt.kernel == COH_NYSTROM_KERNEL_POWER ? NYS_MODE_POWER : NYS_MODE_IDENTITY;
  const size_t bc = (size_t)rows * (size_t)p->c, bw = (size_t)rows * (size_t)e->width;
  coh_status st = COH_SUCCESS;
  cl_event done = NULL;
  double t = coh_now_seconds();
  COH_TRY(st, nys_forward_enqueue(e->ctx, e->cblk, e->fc, bc, p->channels, ch, mode,
                                  (float)c->gamma, (float)(1.0 / c->scale), 0, NULL));
  COH_TRY(st, coh_ctx_finish(e->ctx));
  double t1 = coh_now_seconds();
  e->st.map_seconds += t1 - t;

  const nys_operand g = e->clblast ? on_buf(e->g) : on_host(e->g_host);
  const nys_operand m = e->clblast ? on_buf(e->mdev[ch]) : on_host(c->m);
  const nys_operand rf = e->clblast ? on_buf(e->rfdev[ch]) : on_host(e->rf[ch]);
  COH_TRY(st, nys_gemm(e->ctx, p->route, rows, c->k, p->c, on_buf(e->fc), m, g, NULL));
  COH_TRY(st, nys_gemm(e->ctx, p->route, rows, e->width, c->k, g, rf, on_buf(e->kb), &done));
  COH_TRY(st, settle(&done));
  double t2 = coh_now_seconds();
  e->st.gemm_seconds += t2 - t1;
  e->st.gemm_flops += 2.0 * rows * c->k * ((double)p->c + e->width);

  coh_buffer *dst = e->q > 0 ? e->tb : e->out ? e->out : e->kb;
  COH_TRY(st,
          nys_inverse_enqueue(e->ctx, e->kb, dst, bw, e->q > 0 ? 1 : p->channels, e->q > 0 ? 0 : ch,
                              mode, (float)(1.0 / c->gamma), (float)c->scale, 0, NULL));
  COH_TRY(st, coh_ctx_finish(e->ctx));
  double t3 = coh_now_seconds();
  e->st.map_seconds += t3 - t2;
  if (e->q > 0) {
    const nys_operand l = e->clblast ? on_buf(e->ldev[ch]) : on_host(e->l[ch]);
    const nys_operand bb = e->clblast ? on_buf(e->bb) : on_host(e->bb_host);
    COH_TRY(st, nys_gemm(e->ctx, p->route, rows, e->q, e->width, on_buf(e->tb), l, bb, &done));
    COH_TRY(st, settle(&done));
    e->st.gemm_seconds += coh_now_seconds() - t3;
    e->st.gemm_flops += 2.0 * rows * (double)e->width * e->q;
    if (e->clblast)
      COH_TRY(st, coh_buffer_read(e->ctx, e->bb, 0, (size_t)rows * (size_t)e->q * sizeof(float),
                                  e->bb_host));
  }
cleanup:
  if (done) {
    clWaitForEvents(1, &done);
    clReleaseEvent(done);
  }
  return st;
}

/* Source rows for a block: a range of C, or a gathered list. */
static coh_status block_source(exec *e, int row0, const int *row_list, int rows,
                               const float **src) {
  coh_nystrom_plan *p = e->p;
  if (!row_list) return nys_column_rows(p, row0, rows, e->rows_host, src);
  const size_t row_floats = (size_t)p->c * (size_t)p->channels;
  for (int i = 0; i < rows; i++) {
    const float *v;
    coh_status st = nys_column_rows(p, row_list[row0 + i], 1,
                                    p->columns ? NULL : e->rows_host + (size_t)i * row_floats, &v);
    if (st != COH_SUCCESS) return st;
    if (p->columns) memcpy(e->rows_host + (size_t)i * row_floats, v, row_floats * sizeof(float));
  }
  *src = e->rows_host;
  return COH_SUCCESS;
}

typedef struct sink {
  float *dense; /* rows x width x channels in request order, or NULL */
  coh_nystrom_row_writer writer;
  void *user;
  float *relit; /* m x q x channels (relight) */
} sink;

/* Hands the block's result to the sink: from the device buffer into dense memory, or through a
 * host copy to the writer. */
static coh_status block_sink(exec *e, const sink *s, int row0, int rows) {
  coh_nystrom_plan *p = e->p;
  const size_t nch = (size_t)p->channels;
  if (e->q > 0) return COH_SUCCESS; /* relight writes per channel in block_run */
  coh_buffer *res = e->out ? e->out : e->kb;
  const size_t floats = (size_t)rows * (size_t)e->width * nch;
  if (s->dense)
    return coh_buffer_read(e->ctx, res, 0, floats * sizeof(float),
                           s->dense + (size_t)row0 * (size_t)e->width * nch);
  if (!e->result_host) {
    e->result_host =
        coh_malloc((size_t)e->b * (size_t)e->width * nch * sizeof(float), "a block of the result");
    if (!e->result_host) return COH_ERROR_OUT_OF_MEMORY;
  }
  coh_status st = coh_buffer_read(e->ctx, res, 0, floats * sizeof(float), e->result_host);
  if (st == COH_SUCCESS) st = s->writer(s->user, row0, rows, e->result_host);
  if (st != COH_SUCCESS) coh_fail_context(st, "writing rows %d..%d", row0, row0 + rows - 1);
  return st;
}

static coh_status exec_run(exec *e, int row0, int nrows, const int *row_list, const sink *s) {
  coh_nystrom_plan *p = e->p;
  const size_t nch = (size_t)p->channels;
  coh_status st = COH_SUCCESS;
  for (int i0 = 0; i0 < nrows; i0 += e->b) {
    const int rows = nrows - i0 < e->b ? nrows - i0 : e->b;
    double t = coh_now_seconds();
    const float *src;
    COH_TRY(st, block_source(e, row_list ? i0 : row0 + i0, row_list, rows, &src));
    COH_TRY(st, coh_buffer_write(e->ctx, e->cblk, 0,
                                 (size_t)rows * (size_t)p->c * nch * sizeof(float), src));
    e->st.io_seconds += coh_now_seconds() - t;
    for (int ch = 0; ch < p->channels; ch++) {
      COH_TRY(st, block_channel(e, rows, ch));
      if (e->q > 0)
        for (int i = 0; i < rows; i++)
          for (int j = 0; j < e->q; j++)
            s->relit[((size_t)(row0 + i0 + i) * (size_t)e->q + (size_t)j) * nch + (size_t)ch] =
                e->bb_host[(size_t)i * (size_t)e->q + (size_t)j];
    }
    t = coh_now_seconds();
    COH_TRY(st, block_sink(e, s, i0, rows));
    e->st.io_seconds += coh_now_seconds() - t;
    e->st.rows += (size_t)rows;
    e->st.blocks++;
  }
cleanup:
  return st;
}

static coh_status check_plan(const coh_nystrom_plan *p, const char *what) {
  if (!p) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom %s: plan is NULL", what);
  return COH_SUCCESS;
}

static coh_status check_range(const char *what, int start, int count, int limit) {
  if (count < 1 || start < 0 || start > limit - count)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: %s %d..%d outside [0, %d)", what, start,
                    start + count - 1, limit);
  return COH_SUCCESS;
}

static coh_status finish(exec *e, coh_status st, double t0, coh_nystrom_stats *stats) {
  e->st.seconds = coh_now_seconds() - t0;
  if (stats) *stats = e->st;
  exec_free(e);
  return st;
}

coh_status coh_nystrom_reconstruct_block(coh_nystrom_plan *p, int row0, int nrows, int col0,
                                         int ncols, float *out, coh_nystrom_stats *stats) {
  const double t0 = coh_now_seconds();
  coh_status st = check_plan(p, "reconstruct_block");
  if (st == COH_SUCCESS) st = check_range("rows", row0, nrows, p->m);
  if (st == COH_SUCCESS) st = check_range("columns", col0, ncols, p->n);
  if (st == COH_SUCCESS && !out)
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom reconstruct_block: out is NULL");
  if (st != COH_SUCCESS) return st;
  exec e;
  st = exec_init(&e, p, ncols, 0, col0, NULL, NULL, 0);
  sink s = {out, NULL, NULL, NULL};
  if (st == COH_SUCCESS) st = exec_run(&e, row0, nrows, NULL, &s);
  return finish(&e, st, t0, stats);
}

coh_status coh_nystrom_reconstruct_selection(coh_nystrom_plan *p, const int *rows, int nr,
                                             const int *cols, int nc, float *out,
                                             coh_nystrom_stats *stats) {
  const double t0 = coh_now_seconds();
  coh_status st = check_plan(p, "reconstruct_selection");
  if (st != COH_SUCCESS) return st;
  if (!rows || !cols || !out || nr < 1 || nc < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "nystrom reconstruct_selection: %d rows and %d columns (rows, cols and out "
                    "must not be NULL)",
                    nr, nc);
  for (int i = 0; i < nr; i++)
    if (rows[i] < 0 || rows[i] >= p->m)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: requested row %d is outside [0, %d)",
                      rows[i], p->m);
  for (int j = 0; j < nc; j++)
    if (cols[j] < 0 || cols[j] >= p->n)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "nystrom: requested column %d is outside [0, %d)",
                      cols[j], p->n);
  exec e;
  st = exec_init(&e, p, nc, 0, 0, cols, NULL, 0);
  sink s = {out, NULL, NULL, NULL};
  if (st == COH_SUCCESS) st = exec_run(&e, 0, nr, rows, &s);
  return finish(&e, st, t0, stats);
}

coh_status coh_nystrom_reconstruct_stream(coh_nystrom_plan *p, int row0, int nrows, int col0,
                                          int ncols, int block_rows, coh_nystrom_row_writer writer,
                                          void *user, coh_nystrom_stats *stats) {
  const double t0 = coh_now_seconds();
  coh_status st = check_plan(p, "reconstruct_stream");
  if (st == COH_SUCCESS) st = check_range("rows", row0, nrows, p->m);
  if (st == COH_SUCCESS) st = check_range("columns", col0, ncols, p->n);
  if (st == COH_SUCCESS && (!writer || block_rows < 0))
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "nystrom reconstruct_stream: writer NULL or block_rows %d < 0", block_rows);
  if (st != COH_SUCCESS) return st;
  exec e;
  st = exec_init(&e, p, ncols, block_rows, col0, NULL, NULL, 0);
  sink s = {NULL, writer, user, NULL};
  if (st == COH_SUCCESS) st = exec_run(&e, row0, nrows, NULL, &s);
  return finish(&e, st, t0, stats);
}

size_t coh_nystrom_bytes_per_block_row(const coh_nystrom_plan *p, int ncols, int streamed_columns) {
  if (!p || ncols < 1) return 0;
  const size_t nch = (size_t)p->channels, w = (size_t)ncols, c = (size_t)p->c;
  const int host_memory = coh_ctx_backend(p->ctx) != COH_BACKEND_OPENCL ||
                          strcmp(coh_ctx_device(p->ctx)->type, "cpu") == 0;
  /* kb, out (RGB), and the writer's copy; the C block, f(C_blk), G. */
  size_t device = 4 * (w * (1 + (nch > 1 ? nch : 0)) + c * (nch + 1) + (size_t)max_rank(p));
  size_t host = 4 * (w * nch + (streamed_columns ? c * nch : 0));
  return host + (host_memory ? device : 0);
}

coh_status coh_nystrom_relight(coh_nystrom_plan *p, const float *lights, int q, int block_rows,
                               float *out, coh_nystrom_stats *stats) {
  const double t0 = coh_now_seconds();
  coh_status st = check_plan(p, "relight");
  if (st != COH_SUCCESS) return st;
  if (!lights || !out || q < 1 || block_rows < 0)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "nystrom relight: %d lights, block_rows %d (lights and out must not be NULL)",
                    q, block_rows);
  const size_t count = (size_t)p->n * (size_t)q * (size_t)p->channels;
  for (size_t i = 0; i < count; i++)
    if (!isfinite(lights[i]))
      return coh_fail(COH_ERROR_BAD_INPUT, "nystrom relight: light %zu, point %zu is %g",
                      (i / (size_t)p->channels) % (size_t)q, i / ((size_t)p->channels * (size_t)q),
                      (double)lights[i]);
  exec e;
  st = exec_init(&e, p, p->n, block_rows, 0, NULL, lights, q);
  sink s = {NULL, NULL, NULL, out};
  if (st == COH_SUCCESS) st = exec_run(&e, 0, p->m, NULL, &s);
  return finish(&e, st, t0, stats);
}
