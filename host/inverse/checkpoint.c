/* Checkpoint streams (docs/inverse.md): the writer goes to a temporary file renamed into place on
 * commit (so killing the process at any moment leaves the previous checkpoint intact), and a
 * trailing FNV-1a checksum over every byte lets the reader refuse a damaged file. The problem's
 * part: its best point, the fields kept for it and the adjoint fields (the warm starts a resumed
 * run needs to continue bit-identical). */
#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "inverse/checkpoint.h"
#include "io/read_file.h"

static uint64_t fnv(uint64_t h, const void *data, size_t bytes) {
  const unsigned char *b = data;
  for (size_t i = 0; i < bytes; i++) {
    h ^= b[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}
#define FNV_START 0xcbf29ce484222325ULL

coh_status coh_ckpt_open(coh_ckpt_writer *w, const char *path) {
  memset(w, 0, sizeof *w);
  w->hash = FNV_START;
  return coh_atomic_open(&w->file, path);
}

coh_status coh_ckpt_put(coh_ckpt_writer *w, const void *data, size_t bytes) {
  if (bytes == 0) return COH_SUCCESS;
  w->hash = fnv(w->hash, data, bytes);
  if (fwrite(data, 1, bytes, w->file.fp) != bytes)
    return coh_fail(COH_ERROR_IO, "%s: write failed: %s", w->file.target_path, strerror(errno));
  return COH_SUCCESS;
}

coh_status coh_ckpt_commit(coh_ckpt_writer *w) {
  const uint64_t h = w->hash;
  coh_status st = coh_ckpt_put(w, &h, sizeof h);
  if (st != COH_SUCCESS) {
    coh_atomic_abort(&w->file);
    return st;
  }
  return coh_atomic_commit(&w->file);
}

void coh_ckpt_abort(coh_ckpt_writer *w) { coh_atomic_abort(&w->file); }

coh_status coh_ckpt_read(coh_ckpt_reader *r, const char *path) {
  memset(r, 0, sizeof *r);
  r->path = path;
  char *data = NULL;
  size_t size = 0;
  coh_status st = coh_read_file(path, LONG_MAX - 1, "checkpoint", &data, &size);
  if (st != COH_SUCCESS) return st;
  r->data = (unsigned char *)data;
  if (size < sizeof(uint64_t)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "checkpoint %s: unreadable or too short (%zu bytes) to hold its checksum", path,
                  size);
  } else {
    r->size = size - sizeof(uint64_t);
    uint64_t stored;
    memcpy(&stored, r->data + r->size, sizeof stored);
    if (fnv(FNV_START, r->data, r->size) != stored)
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "checkpoint %s: checksum mismatch: the file is damaged or not a checkpoint",
                    path);
  }
  if (st != COH_SUCCESS) coh_ckpt_close(r);
  return st;
}

coh_status coh_ckpt_get(coh_ckpt_reader *r, void *data, size_t bytes, const char *what) {
  if (bytes > r->size - r->at)
    return coh_fail(COH_ERROR_BAD_INPUT, "checkpoint %s: ends inside %s (byte %zu of %zu)", r->path,
                    what, r->at, r->size);
  memcpy(data, r->data + r->at, bytes);
  r->at += bytes;
  return COH_SUCCESS;
}

void coh_ckpt_close(coh_ckpt_reader *r) {
  free(r->data);
  r->data = NULL;
}

uint64_t coh_inverse_problem_fingerprint(const coh_inverse_problem *p) {
  const size_t mf = (size_t)p->M * p->nf;
  uint64_t h = FNV_START;
  const int ints[6] = {p->grid.nx, p->grid.ny, p->grid.nz, p->M, (int)p->lit, p->opt.store_fields};
  const double reals[7] = {p->grid.hx,    p->grid.hy, p->grid.hz, p->C,
                           p->opt.lambda, p->opt.tol, p->opt.ft};
  h = fnv(h, ints, sizeof ints);
  h = fnv(h, reals, sizeof reals);
  h = fnv(h, p->measured, mf * sizeof(float));
  h = fnv(h, p->weight, mf * sizeof(float));
  return fnv(h, p->lit_rhs, mf * sizeof(float));
}

/* The fields of a set, through a host staging array. */
static coh_status put_set(coh_inverse_problem *p, coh_ckpt_writer *w, coh_buffer **set,
                          double *stage) {
  coh_status st = COH_SUCCESS;
  for (int m = 0; m < p->M && st == COH_SUCCESS; m++) {
    st = coh_buffer_read(p->ctx, set[m], 0, p->n * sizeof *stage, stage);
    if (st == COH_SUCCESS) st = coh_ckpt_put(w, stage, p->n * sizeof *stage);
  }
  return st;
}

static coh_status get_set(coh_inverse_problem *p, coh_ckpt_reader *r, coh_buffer **set,
                          double *stage, const char *what) {
  coh_status st = COH_SUCCESS;
  for (int m = 0; m < p->M && st == COH_SUCCESS; m++) {
    st = coh_ckpt_get(r, stage, p->n * sizeof *stage, what);
    if (st == COH_SUCCESS) st = coh_buffer_write(p->ctx, set[m], 0, p->n * sizeof *stage, stage);
  }
  return st;
}

coh_status coh_inverse_problem_save(coh_inverse_problem *p, coh_ckpt_writer *w) {
  coh_status st = COH_SUCCESS;
  double *stage = NULL;
  COH_TRY(st, coh_ckpt_put(w, &p->have_best, sizeof p->have_best));
  COH_TRY(st, coh_ckpt_put(w, &p->f_best, sizeof p->f_best));
  COH_TRY(st, coh_ckpt_put(w, &p->misfit_best, sizeof p->misfit_best));
  COH_TRY(st, coh_ckpt_put(w, &p->last_misfit, sizeof p->last_misfit));
  COH_TRY(st, coh_ckpt_put(w, &p->stats, sizeof p->stats));
  COH_TRY(st, coh_ckpt_put(w, p->x_best, 2 * p->n * sizeof *p->x_best));
  if (!p->opt.store_fields) goto cleanup; /* nothing kept: every solve starts cold */
  stage = coh_malloc(p->n * sizeof *stage, "a checkpoint staging array");
  if (!stage) return COH_ERROR_OUT_OF_MEMORY;
  COH_TRY(st, put_set(p, w, p->best, stage));
  COH_TRY(st, put_set(p, w, p->adj, stage));
cleanup:
  free(stage);
  return st;
}

coh_status coh_inverse_problem_load(coh_inverse_problem *p, coh_ckpt_reader *r) {
  coh_status st = COH_SUCCESS;
  double *stage = NULL;
  COH_TRY(st, coh_ckpt_get(r, &p->have_best, sizeof p->have_best, "the problem state"));
  COH_TRY(st, coh_ckpt_get(r, &p->f_best, sizeof p->f_best, "the problem state"));
  COH_TRY(st, coh_ckpt_get(r, &p->misfit_best, sizeof p->misfit_best, "the problem state"));
  COH_TRY(st, coh_ckpt_get(r, &p->last_misfit, sizeof p->last_misfit, "the problem state"));
  COH_TRY(st, coh_ckpt_get(r, &p->stats, sizeof p->stats, "the problem state"));
  COH_TRY(st, coh_ckpt_get(r, p->x_best, 2 * p->n * sizeof *p->x_best, "the best point"));
  if (!p->opt.store_fields) goto cleanup;
  stage = coh_malloc(p->n * sizeof *stage, "a checkpoint staging array");
  if (!stage) return COH_ERROR_OUT_OF_MEMORY;
  COH_TRY(st, get_set(p, r, p->best, stage, "the forward fields"));
  COH_TRY(st, get_set(p, r, p->adj, stage, "the adjoint fields"));
cleanup:
  free(stage);
  return st;
}
