/* The candidate file: computed once per exemplar set, loaded by every synthesis.
 *
 * Layout (little-endian), version 2:
 *   "COHSOLID", u32 version, u32 flags (1 shared, 2 stack, 4 feature),
 *   u32 levels, channels, color_channels, strip_s, keep, k2, k3, d2 (finest level), d2_coarse,
 *   probe_size, beta_milli (reuse penalty beta * 1000; 0: no weights), u32 width[3], height[3],
 *   then for each level d (finest first) and each stored exemplar e (1 when shared, else 3),
 *   with D = d2 at d = 0 and d2_coarse elsewhere:
 *     u32 w, h, step, mult, qstep, i32 qlo[D], u8 pix[w*h*channels], i16 basis[D*25*channels],
 *     u8 codes[w*h*D], u32 cand2[w*h*k2], u32 cand3[w*h*k3*2], u8 n3[w*h],
 *     u16 weight[w*h] (only when beta_milli > 0),
 *   u64 FNV-1a of every byte before it.
 * Version 1 (one d2 for all levels, no weights) is refused with a request to recompute.
 * Loading checks the magic, version, size and checksum, then every field and every index. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "io/atomic_file.h"
#include "solid/solid_internal.h"

#define FILE_VERSION 2u
#define HEAD_FIELDS 11
static const char magic[8] = {'C', 'O', 'H', 'S', 'O', 'L', 'I', 'D'};

static int has_weights(const coh_solid_cands *c) { return c->reuse_beta > 0.0f; }

static uint32_t beta_milli(const coh_solid_cands *c) {
  return (uint32_t)(c->reuse_beta * 1000.0f + 0.5f);
}

static size_t level_bytes(const coh_solid_cands *c, const solid_level *lv) {
  const size_t n = (size_t)lv->w * (size_t)lv->h, d2 = (size_t)lv->d2;
  return 5 * 4 + d2 * 4 + n * (size_t)c->channels +
         d2 * SOLID_N * SOLID_N * (size_t)c->channels * 2 + n * d2 + n * (size_t)c->k2 * 4 +
         n * (size_t)c->k3 * 8 + n + (has_weights(c) ? n * 2 : 0);
}

size_t solid_cands_file_bytes(const coh_solid_cands *c) {
  size_t b = 8 + 4 + 4 + HEAD_FIELDS * 4 + 6 * 4;
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++)
      b += level_bytes(c, &c->level[d][e]);
  return b + 8;
}

static uint64_t fnv1a(const uint8_t *p, size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; i++) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

/* ---- writing ------------------------------------------------------------------------------- */

typedef struct writer {
  uint8_t *p;
} writer;

static void put_u32(writer *w, uint32_t v) {
  for (int i = 0; i < 4; i++)
    *w->p++ = (uint8_t)(v >> (8 * i));
}
static void put_bytes(writer *w, const void *src, size_t n) {
  memcpy(w->p, src, n);
  w->p += n;
}

coh_status coh_solid_cands_save(const coh_solid_cands *c, const char *path) {
  if (!c || !path) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cands save: NULL argument");
  coh_status st = COH_SUCCESS;
  const size_t total = solid_cands_file_bytes(c);
  uint8_t *buf = coh_malloc(total, "candidate file image");
  coh_atomic_file f = {0};
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  writer w = {buf};
  put_bytes(&w, magic, 8);
  put_u32(&w, FILE_VERSION);
  put_u32(&w, (uint32_t)(c->shared | c->stack << 1 | c->feature << 2));
  const int head[HEAD_FIELDS] = {
      c->levels, c->channels, c->color_channels, c->strip_s,    c->keep,           c->k2,
      c->k3,     c->d2,       c->d2_coarse,      c->probe_size, (int)beta_milli(c)};
  for (int i = 0; i < HEAD_FIELDS; i++)
    put_u32(&w, (uint32_t)head[i]);
  for (int e = 0; e < 3; e++)
    put_u32(&w, (uint32_t)c->width[e]);
  for (int e = 0; e < 3; e++)
    put_u32(&w, (uint32_t)c->height[e]);
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++) {
      const solid_level *lv = &c->level[d][e];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      put_u32(&w, (uint32_t)lv->w);
      put_u32(&w, (uint32_t)lv->h);
      put_u32(&w, (uint32_t)lv->step);
      put_u32(&w, (uint32_t)lv->mult);
      put_u32(&w, (uint32_t)lv->qstep);
      for (int k = 0; k < lv->d2; k++)
        put_u32(&w, (uint32_t)lv->qlo[k]);
      put_bytes(&w, lv->pix, n * (size_t)c->channels);
      const size_t nb = (size_t)lv->d2 * SOLID_N * SOLID_N * (size_t)c->channels;
      for (size_t i = 0; i < nb; i++) {
        uint16_t v = (uint16_t)lv->basis[i];
        *w.p++ = (uint8_t)v;
        *w.p++ = (uint8_t)(v >> 8);
      }
      put_bytes(&w, lv->codes, n * (size_t)lv->d2);
      for (size_t i = 0; i < n * (size_t)c->k2; i++)
        put_u32(&w, lv->cand2[i]);
      for (size_t i = 0; i < n * (size_t)c->k3 * 2; i++)
        put_u32(&w, lv->cand3[i]);
      put_bytes(&w, lv->n3, n);
      if (has_weights(c))
        for (size_t i = 0; i < n; i++) {
          *w.p++ = (uint8_t)lv->weight[i];
          *w.p++ = (uint8_t)(lv->weight[i] >> 8);
        }
    }
  uint64_t h = fnv1a(buf, (size_t)(w.p - buf));
  put_u32(&w, (uint32_t)h);
  put_u32(&w, (uint32_t)(h >> 32));
  if ((size_t)(w.p - buf) != total) {
    st = coh_fail(COH_ERROR_INTERNAL, "solid cands save: wrote %zu of %zu bytes",
                  (size_t)(w.p - buf), total);
    goto cleanup;
  }
  COH_TRY(st, coh_atomic_open(&f, path));
  if (fwrite(buf, 1, total, f.fp) != total) {
    st = coh_fail(COH_ERROR_IO, "writing candidate file '%s': %s", path, strerror(errno));
    coh_atomic_abort(&f);
    goto cleanup;
  }
  st = coh_atomic_commit(&f);
cleanup:
  free(buf);
  return st;
}

/* ---- reading ------------------------------------------------------------------------------- */

typedef struct reader {
  const uint8_t *p, *end;
  const char *path;
} reader;

static coh_status need(reader *r, size_t n, const char *what) {
  if ((size_t)(r->end - r->p) < n)
    return coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': truncated in %s", r->path, what);
  return COH_SUCCESS;
}

static uint32_t get_u32(reader *r) {
  uint32_t v = 0;
  for (int i = 0; i < 4; i++)
    v |= (uint32_t)r->p[i] << (8 * i);
  r->p += 4;
  return v;
}

static coh_status bad(const char *path, const char *fmt_field, long value, const char *expect) {
  return coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': %s = %ld (%s)", path, fmt_field, value,
                  expect);
}

static coh_status read_level(reader *r, coh_solid_cands *c, int d, int e) {
  coh_status st;
  solid_level *lv = &c->level[d][e];
  char field[64];
  snprintf(field, sizeof field, "level %d exemplar %d header", d, e);
  lv->d2 = d == 0 ? c->d2 : c->d2_coarse;
  const size_t d2 = (size_t)lv->d2;
  if ((st = need(r, 20 + 4 * d2, field)) != COH_SUCCESS) return st;
  lv->w = (int)get_u32(r);
  lv->h = (int)get_u32(r);
  lv->step = (int)get_u32(r);
  lv->mult = (int)get_u32(r);
  lv->qstep = (int32_t)get_u32(r);
  for (int k = 0; k < lv->d2; k++)
    lv->qlo[k] = (int32_t)get_u32(r);
  const int sub = c->stack ? 1 : 1 << d;
  const int we = c->width[e] / sub, he = c->height[e] / sub;
  if (lv->w != we || lv->h != he) {
    snprintf(field, sizeof field, "level %d exemplar %d size", d, e);
    return coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': %s %dx%d (expected %dx%d)", r->path,
                    field, lv->w, lv->h, we, he);
  }
  if (lv->step != (c->stack ? 1 << d : 1) || lv->mult != (c->stack ? 1 : 2))
    return coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': level %d step %d / mult %d", r->path,
                    d, lv->step, lv->mult);
  /* below 2^23 so that 256 quantisation steps fit the kernels' int arithmetic */
  if (lv->qstep < 1 || lv->qstep >= (1 << 23))
    return bad(r->path, "qstep", lv->qstep, "from 1 to 2^23 - 1");
  const size_t n = (size_t)lv->w * (size_t)lv->h;
  const size_t nb = d2 * SOLID_N * SOLID_N * (size_t)c->channels;
  snprintf(field, sizeof field, "level %d exemplar %d arrays", d, e);
  if ((st = need(r,
                 n * (size_t)c->channels + nb * 2 + n * d2 + n * (size_t)c->k2 * 4 +
                     n * (size_t)c->k3 * 8 + n + (has_weights(c) ? 2 * n : 0),
                 field)) != COH_SUCCESS)
    return st;
  lv->pix = coh_malloc(n * (size_t)c->channels, "exemplar level");
  lv->basis = coh_malloc(nb * sizeof(int16_t), "PCA basis");
  lv->codes = coh_malloc(n * d2, "PCA codes");
  lv->cand2 = coh_malloc(n * (size_t)c->k2 * sizeof(uint32_t), "2D candidates");
  lv->cand3 = coh_malloc(n * (size_t)c->k3 * 2 * sizeof(uint32_t), "3D candidates");
  lv->n3 = coh_malloc(n, "3D candidate counts");
  if (!lv->pix || !lv->basis || !lv->codes || !lv->cand2 || !lv->cand3 || !lv->n3)
    return COH_ERROR_OUT_OF_MEMORY;
  memcpy(lv->pix, r->p, n * (size_t)c->channels);
  r->p += n * (size_t)c->channels;
  for (size_t i = 0; i < nb; i++) {
    lv->basis[i] = (int16_t)(uint16_t)(r->p[0] | r->p[1] << 8);
    r->p += 2;
  }
  memcpy(lv->codes, r->p, n * d2);
  r->p += n * d2;
  for (size_t i = 0; i < n * (size_t)c->k2; i++) {
    lv->cand2[i] = get_u32(r);
    if (lv->cand2[i] >= n)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "candidate file '%s': level %d exemplar %d: 2D candidate %zu of pixel %zu is "
                      "%u, outside the %zu pixels",
                      r->path, d, e, i % (size_t)c->k2, i / (size_t)c->k2, lv->cand2[i], n);
  }
  for (size_t i = 0; i < n * (size_t)c->k3 * 2; i++)
    lv->cand3[i] = get_u32(r);
  memcpy(lv->n3, r->p, n);
  r->p += n;
  for (size_t p = 0; p < n; p++)
    if (lv->n3[p] < 1 || lv->n3[p] > c->k3)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "candidate file '%s': level %d exemplar %d pixel %zu keeps %d candidates "
                      "(1 to %d)",
                      r->path, d, e, p, lv->n3[p], c->k3);
  if (!has_weights(c)) return COH_SUCCESS;
  lv->weight = coh_malloc(n * sizeof(uint16_t), "reuse weights");
  if (!lv->weight) return COH_ERROR_OUT_OF_MEMORY;
  for (size_t p = 0; p < n; p++, r->p += 2) {
    lv->weight[p] = (uint16_t)(r->p[0] | r->p[1] << 8);
    if (lv->weight[p] < SOLID_WEIGHT_ONE || lv->weight[p] > SOLID_WEIGHT_MAX)
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "candidate file '%s': level %d exemplar %d pixel %zu has reuse weight %d "
                      "(%d to %d)",
                      r->path, d, e, p, lv->weight[p], SOLID_WEIGHT_ONE, SOLID_WEIGHT_MAX);
  }
  return COH_SUCCESS;
}

/* 3D candidate indices point into the other exemplars: checked once all levels are read. */
static coh_status check_cand3(const coh_solid_cands *c, const char *path) {
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++) {
      const solid_level *lv = &c->level[d][e];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      const solid_level *B = solid_lv(c, d, (e + 1) % 3), *C = solid_lv(c, d, (e + 2) % 3);
      const uint32_t nB = (uint32_t)(B->w * B->h), nC = (uint32_t)(C->w * C->h);
      for (size_t i = 0; i < n * (size_t)c->k3; i++)
        if (lv->cand3[2 * i] >= nB || lv->cand3[2 * i + 1] >= nC)
          return coh_fail(COH_ERROR_BAD_INPUT,
                          "candidate file '%s': level %d exemplar %d: 3D candidate %zu of pixel "
                          "%zu is (%u, %u), outside the other exemplars (%u, %u pixels)",
                          path, d, e, i % (size_t)c->k3, i / (size_t)c->k3, lv->cand3[2 * i],
                          lv->cand3[2 * i + 1], nB, nC);
    }
  return COH_SUCCESS;
}

static coh_status read_all(const char *path, uint8_t **data, size_t *size) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "reading candidate file '%s': %s", path, strerror(errno));
  coh_status st = COH_SUCCESS;
  size_t cap = 1 << 16, n = 0;
  uint8_t *buf = coh_malloc(cap, "candidate file");
  if (!buf) {
    fclose(fp);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  for (;;) {
    if (n == cap) {
      if (cap > ((size_t)1 << 32)) {
        st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': larger than 4 GB", path);
        break;
      }
      uint8_t *nb = realloc(buf, cap * 2);
      if (!nb) {
        st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "reading candidate file '%s'", path);
        break;
      }
      buf = nb;
      cap *= 2;
    }
    size_t got = fread(buf + n, 1, cap - n, fp);
    n += got;
    if (got == 0) {
      if (ferror(fp)) st = coh_fail(COH_ERROR_IO, "reading candidate file '%s': read error", path);
      break;
    }
  }
  fclose(fp);
  if (st != COH_SUCCESS) {
    free(buf);
    return st;
  }
  *data = buf;
  *size = n;
  return COH_SUCCESS;
}

coh_status coh_solid_cands_load(const char *path, coh_solid_cands **cands) {
  if (!path || !cands) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid cands load: NULL");
  *cands = NULL;
  coh_status st = COH_SUCCESS;
  uint8_t *data = NULL;
  size_t size = 0;
  coh_solid_cands *c = NULL;
  COH_TRY(st, read_all(path, &data, &size));
  if (size == 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': empty", path);
    goto cleanup;
  }
  if (size < 8 + 4 || memcmp(data, magic, 8) != 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': not a candidate file (bad magic)",
                  path);
    goto cleanup;
  }
  reader r = {data + 8, data + size, path};
  uint32_t version = get_u32(&r);
  if (version != FILE_VERSION) {
    st = coh_fail(COH_ERROR_UNSUPPORTED,
                  "candidate file '%s': version %u (this build reads version %u; recompute it "
                  "with coh solid precompute)",
                  path, version, FILE_VERSION);
    goto cleanup;
  }
  if (size < 8 + 4 + 4 + (HEAD_FIELDS + 6) * 4 + 8) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': truncated header (%zu bytes)", path,
                  size);
    goto cleanup;
  }
  uint64_t want = fnv1a(data, size - 8);
  uint64_t have = 0;
  for (int i = 0; i < 8; i++)
    have |= (uint64_t)data[size - 8 + (size_t)i] << (8 * i);
  if (want != have) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "candidate file '%s': checksum mismatch (truncated or corrupted file)", path);
    goto cleanup;
  }
  r.end = data + size - 8;
  c = coh_calloc(1, sizeof *c, "candidate set");
  if (!c) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  uint32_t flags = get_u32(&r);
  if (flags > 7) {
    st = bad(path, "flags", (long)flags, "0 to 7");
    goto cleanup;
  }
  c->shared = flags & 1;
  c->stack = (flags >> 1) & 1;
  c->feature = (flags >> 2) & 1;
  c->sets = c->shared ? 1 : 3;
  int beta = 0;
  int *head[HEAD_FIELDS] = {
      &c->levels, &c->channels, &c->color_channels, &c->strip_s,    &c->keep, &c->k2,
      &c->k3,     &c->d2,       &c->d2_coarse,      &c->probe_size, &beta};
  for (int i = 0; i < HEAD_FIELDS; i++)
    *head[i] = (int)get_u32(&r);
  if (beta < 0 || beta > 8000) {
    st = bad(path, "reuse beta (1/1000)", beta, "0 to 8000");
    goto cleanup;
  }
  c->reuse_beta = (float)beta / 1000.0f;
  for (int e = 0; e < 3; e++)
    c->width[e] = (int)get_u32(&r);
  for (int e = 0; e < 3; e++)
    c->height[e] = (int)get_u32(&r);
  if (c->levels < 1 || c->levels > COH_SOLID_MAX_LEVELS) {
    st = bad(path, "levels", c->levels, "1 to 6");
    goto cleanup;
  }
  if (c->color_channels != 1 && c->color_channels != 3) {
    st = bad(path, "color_channels", c->color_channels, "1 or 3");
    goto cleanup;
  }
  if (c->channels != c->color_channels + c->feature) {
    st = bad(path, "channels", c->channels, "colour channels + feature");
    goto cleanup;
  }
  if (c->k2 < 1 || c->k2 > SOLID_MAX_K2 || c->k3 < 1 || c->k3 > SOLID_MAX_K3 || c->d2 < 1 ||
      c->d2 > SOLID_MAX_D2 || c->d2_coarse < 1 || c->d2_coarse > SOLID_MAX_D2) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': k2 %d, k3 %d, d2 %d/%d out of range",
                  path, c->k2, c->k3, c->d2, c->d2_coarse);
    goto cleanup;
  }
  for (int e = 0; e < 3; e++) {
    const int need_px = 4 << (c->levels - 1);
    if (c->width[e] < need_px || c->height[e] < need_px || c->width[e] > COH_SOLID_MAX_EXEMPLAR ||
        c->height[e] > COH_SOLID_MAX_EXEMPLAR ||
        (!c->stack &&
         (c->width[e] % (1 << (c->levels - 1)) || c->height[e] % (1 << (c->levels - 1))))) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': exemplar %d size %dx%d invalid",
                    path, e, c->width[e], c->height[e]);
      goto cleanup;
    }
    if (c->shared && (c->width[e] != c->width[0] || c->height[e] != c->height[0])) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': shared exemplar sizes differ", path);
      goto cleanup;
    }
  }
  for (int d = 0; d < c->levels; d++)
    for (int e = 0; e < c->sets; e++)
      COH_TRY(st, read_level(&r, c, d, e));
  if (r.p != r.end) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "candidate file '%s': %zu bytes after the last level", path,
                  (size_t)(r.end - r.p));
    goto cleanup;
  }
  COH_TRY(st, check_cand3(c, path));
  *cands = c;
  c = NULL;
cleanup:
  free(data);
  coh_solid_cands_destroy(&c);
  return st;
}
