/* Measurement manifests (docs/inverse.md):
 *
 *   { "setup": "back" | "front",
 *     "measurements": [ {"light": "light_00.npy", "radiance": "radiance_00.exr",
 *                        "mask": "mask_00.npy"}, ... ] }
 *
 * Paths are relative to the manifest's folder. A map is an npy array (ny, nx) or (ny, nx, C) of
 * float32/float64, or an image OpenImageIO reads (EXR linear; 8-bit files decoded from sRGB);
 * pixel (x, y) is node (i, j) of the face. "mask" is optional (default: every pixel valid; in the
 * front setup the directly lit pixels, light > 0, are always excluded). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coh/image.h"
#include "coh/npy.h"
#include "core/alloc.h"
#include "core/error.h"
#include "inverse/inverse_internal.h"
#include "io/atomic_file.h"
#include "io/json_reader.h"
#include "io/read_file.h"

typedef struct entry {
  char *light, *radiance, *mask;
} entry;

static int has_suffix(const char *s, const char *suffix) {
  const size_t n = strlen(s), m = strlen(suffix);
  return n >= m && !strcmp(s + n - m, suffix);
}

/* A map as (ny, nx, channels) floats, channel fastest. */
typedef struct map {
  int nx, ny, channels;
  float *v;
} map;

static coh_status read_map(const char *path, map *out) {
  memset(out, 0, sizeof *out);
  coh_status st = COH_SUCCESS;
  if (has_suffix(path, ".npy")) {
    coh_array a;
    memset(&a, 0, sizeof a);
    if ((st = coh_npy_read_as(path, COH_DTYPE_F32, &a)) != COH_SUCCESS) return st;
    if ((a.ndim != 2 && a.ndim != 3) || (a.ndim == 3 && (a.shape[2] < 1 || a.shape[2] > 4)) ||
        (a.dtype != COH_DTYPE_F32 && a.dtype != COH_DTYPE_F64)) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "%s: a map must be float32 or float64 of shape (ny, nx) or (ny, nx, C) with C "
                    "<= 4; this is %s with %d dimensions",
                    path, coh_dtype_name(a.dtype), a.ndim);
    } else {
      out->ny = (int)a.shape[0];
      out->nx = (int)a.shape[1];
      out->channels = a.ndim == 3 ? (int)a.shape[2] : 1;
      const size_t count = coh_array_count(&a);
      out->v = coh_malloc(count * sizeof *out->v, "a map");
      if (!out->v) st = COH_ERROR_OUT_OF_MEMORY;
      for (size_t q = 0; out->v && q < count; q++)
        out->v[q] = a.dtype == COH_DTYPE_F32 ? ((const float *)a.data)[q]
                                             : (float)((const double *)a.data)[q];
    }
    coh_array_free(&a);
    return st;
  }
  coh_image img;
  if ((st = coh_image_read(path, &img, 0)) != COH_SUCCESS) return st;
  out->nx = img.width;
  out->ny = img.height;
  out->channels = img.channels;
  out->v = img.pixels; /* taken over */
  return COH_SUCCESS;
}

static coh_status check_map(const char *path, const map *m, int nx, int ny, int *channels,
                            int want_one) {
  if (m->nx != nx || m->ny != ny)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s is %dx%d; the grid's front face is %dx%d nodes", path,
                    m->nx, m->ny, nx, ny);
  if (want_one && m->channels != 1)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s: a mask has one channel, this has %d", path,
                    m->channels);
  if (channels && *channels && m->channels != 1 && m->channels != *channels)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s has %d channels where the others have %d", path,
                    m->channels, *channels);
  if (channels && !*channels) *channels = m->channels;
  for (size_t q = 0; q < (size_t)nx * ny * m->channels; q++)
    if (!isfinite(m->v[q]))
      return coh_fail(COH_ERROR_BAD_INPUT, "%s: pixel (%zu, %zu) is %g", path,
                      q / m->channels % (size_t)nx, q / m->channels / (size_t)nx, (double)m->v[q]);
  return COH_SUCCESS;
}

static coh_status parse_entry(coh_json_cursor *c, const char *dir, entry *e) {
  coh_status st = COH_SUCCESS;
  if (!coh_json_eat(c, '{')) return coh_json_syntax(c, "expected {\"light\", \"radiance\"}");
  if (!coh_json_eat(c, '}')) do {
      char *key = NULL, *name = NULL;
      if ((st = coh_json_string(c, &key)) != COH_SUCCESS) return st;
      if (!coh_json_eat(c, ':')) st = coh_json_syntax(c, "expected ':'");
      char **slot = !strcmp(key, "light")      ? &e->light
                    : !strcmp(key, "radiance") ? &e->radiance
                    : !strcmp(key, "mask")     ? &e->mask
                                               : NULL;
      if (st == COH_SUCCESS && slot) {
        st = coh_json_string(c, &name);
        if (st == COH_SUCCESS) {
          const size_t len = strlen(dir) + strlen(name) + 2;
          free(*slot);
          *slot = coh_malloc(len, "a path");
          if (*slot)
            snprintf(*slot, len, "%s/%s", dir, name);
          else
            st = COH_ERROR_OUT_OF_MEMORY;
        }
      } else if (st == COH_SUCCESS) {
        st = coh_json_skip(c, 1);
      }
      free(key);
      free(name);
    } while (st == COH_SUCCESS && coh_json_eat(c, ','));
  if (st == COH_SUCCESS && !coh_json_eat(c, '}')) st = coh_json_syntax(c, "expected '}'");
  return st;
}

static coh_status parse(coh_json_cursor *c, const char *dir, coh_diffusion_face *lit, entry **list,
                        int *count) {
  coh_status st = COH_SUCCESS;
  int have_setup = 0, cap = 0;
  if (!coh_json_eat(c, '{')) return coh_json_syntax(c, "the manifest must be a JSON object");
  if (!coh_json_eat(c, '}')) do {
      char *key = NULL;
      if ((st = coh_json_string(c, &key)) != COH_SUCCESS) return st;
      if (!coh_json_eat(c, ':')) st = coh_json_syntax(c, "expected ':'");
      if (st == COH_SUCCESS && !strcmp(key, "setup")) {
        char *v = NULL;
        st = coh_json_string(c, &v);
        if (st == COH_SUCCESS && strcmp(v, "front") && strcmp(v, "back"))
          st = coh_fail(COH_ERROR_BAD_INPUT, "%s: \"setup\" is \"%s\": front or back", c->file, v);
        if (st == COH_SUCCESS) *lit = !strcmp(v, "back") ? COH_DIFFUSION_BACK : COH_DIFFUSION_FRONT;
        have_setup = 1;
        free(v);
      } else if (st == COH_SUCCESS && !strcmp(key, "measurements")) {
        int empty = 0;
        if (!coh_json_eat(c, '[')) st = coh_json_syntax(c, "expected a list of measurements");
        if (st == COH_SUCCESS && !(empty = coh_json_eat(c, ']'))) do {
            if (*count == cap) {
              cap = cap ? 2 * cap : 16;
              entry *grown = realloc(*list, (size_t)cap * sizeof **list);
              if (!grown) {
                st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory reading %s", c->file);
                break;
              }
              *list = grown;
            }
            entry *e = &(*list)[(*count)++];
            memset(e, 0, sizeof *e);
            st = parse_entry(c, dir, e);
            if (st == COH_SUCCESS && (!e->light || !e->radiance))
              st = coh_fail(COH_ERROR_BAD_INPUT,
                            "%s: measurement %d needs \"light\" and \"radiance\"", c->file,
                            *count - 1);
          } while (st == COH_SUCCESS && coh_json_eat(c, ','));
        if (st == COH_SUCCESS && !empty && !coh_json_eat(c, ']'))
          st = coh_json_syntax(c, "expected ']'");
      } else if (st == COH_SUCCESS) {
        st = coh_json_skip(c, 1);
      }
      free(key);
    } while (st == COH_SUCCESS && coh_json_eat(c, ','));
  if (st == COH_SUCCESS && !coh_json_eat(c, '}')) st = coh_json_syntax(c, "expected ',' or '}'");
  if (st == COH_SUCCESS && !have_setup)
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: \"setup\": \"front\" or \"back\" is required", c->file);
  if (st == COH_SUCCESS && *count == 0)
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: no \"measurements\"", c->file);
  return st;
}

void coh_inverse_measurements_free(coh_inverse_measurements *m) {
  if (!m) return;
  free(m->light);
  free(m->radiance);
  free(m->mask);
  memset(m, 0, sizeof *m);
}

/* Map channel c (or its only channel) into planar out[nf]. */
static void take(const map *m, int c, float *out) {
  const size_t nf = (size_t)m->nx * m->ny;
  const int cc = m->channels == 1 ? 0 : c;
  for (size_t q = 0; q < nf; q++)
    out[q] = m->v[q * m->channels + cc];
}

coh_status coh_inverse_manifest_read(const char *path, int nx, int ny,
                                     coh_inverse_measurements *out) {
  if (!path || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "manifest: NULL argument");
  memset(out, 0, sizeof *out);
  char *text = NULL, *dir = NULL;
  size_t size = 0;
  entry *list = NULL;
  int count = 0, channels = 0;
  map *maps = NULL; /* 3 per measurement: light, radiance, mask */
  coh_status st = coh_read_file(path, 16L << 20, NULL, &text, &size);
  if (st != COH_SUCCESS) return st;
  dir = coh_malloc(strlen(path) + 2, "a folder name");
  if (!dir) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  strcpy(dir, path);
  char *slash = strrchr(dir, '/');
  if (slash)
    *slash = '\0';
  else
    strcpy(dir, ".");
  coh_json_cursor c = {text, text, text + size, path};
  COH_TRY(st, parse(&c, dir, &out->lit_face, &list, &count));
  maps = coh_calloc((size_t)count * 3, sizeof *maps, "the maps");
  if (!maps) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int m = 0; m < count; m++) {
    int light_channels = 0;
    COH_TRY(st, read_map(list[m].light, &maps[3 * m]));
    COH_TRY(st, check_map(list[m].light, &maps[3 * m], nx, ny, &light_channels, 0));
    COH_TRY(st, read_map(list[m].radiance, &maps[3 * m + 1]));
    COH_TRY(st, check_map(list[m].radiance, &maps[3 * m + 1], nx, ny, &channels, 0));
    if (light_channels != 1 && light_channels != maps[3 * m + 1].channels) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s has %d channels and %s %d: light needs 1 or the same",
                    list[m].light, light_channels, list[m].radiance, maps[3 * m + 1].channels);
      goto cleanup;
    }
    for (size_t q = 0; q < (size_t)nx * ny * light_channels; q++)
      if (maps[3 * m].v[q] < 0.0f) {
        st = coh_fail(COH_ERROR_BAD_INPUT, "%s: negative light %g", list[m].light,
                      (double)maps[3 * m].v[q]);
        goto cleanup;
      }
    if (list[m].mask) {
      COH_TRY(st, read_map(list[m].mask, &maps[3 * m + 2]));
      COH_TRY(st, check_map(list[m].mask, &maps[3 * m + 2], nx, ny, NULL, 1));
    }
  }
  const size_t nf = (size_t)nx * ny, per = (size_t)count * nf;
  out->count = count;
  out->channels = channels;
  out->nx = nx;
  out->ny = ny;
  out->light = coh_malloc((size_t)channels * per * sizeof(float), "the light maps");
  out->radiance = coh_malloc((size_t)channels * per * sizeof(float), "the radiance maps");
  out->mask = coh_malloc(per * sizeof(float), "the masks");
  if (!out->light || !out->radiance || !out->mask) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int ch = 0; ch < channels; ch++)
    for (int m = 0; m < count; m++) {
      take(&maps[3 * m], ch, out->light + (size_t)ch * per + (size_t)m * nf);
      take(&maps[3 * m + 1], ch, out->radiance + (size_t)ch * per + (size_t)m * nf);
    }
  for (int m = 0; m < count; m++) {
    float *w = out->mask + (size_t)m * nf;
    if (maps[3 * m + 2].v)
      take(&maps[3 * m + 2], 0, w);
    else
      for (size_t q = 0; q < nf; q++)
        w[q] = 1.0f;
    for (size_t q = 0; q < nf; q++) {
      if (w[q] < 0.0f || w[q] > 1.0f) {
        st = coh_fail(COH_ERROR_BAD_INPUT, "%s: mask value %g outside [0, 1]", list[m].mask,
                      (double)w[q]);
        goto cleanup;
      }
      if (out->lit_face == COH_DIFFUSION_FRONT && out->light[(size_t)m * nf + q] > 0.0f)
        w[q] = 0.0f; /* directly lit: not multiple scattering alone */
    }
  }
cleanup:
  for (int i = 0; maps && i < 3 * count; i++)
    free(maps[i].v);
  free(maps);
  for (int i = 0; i < count; i++) {
    free(list[i].light);
    free(list[i].radiance);
    free(list[i].mask);
  }
  free(list);
  free(dir);
  free(text);
  if (st != COH_SUCCESS) coh_inverse_measurements_free(out);
  return st;
}

static coh_status write_npy(const char *dir, const char *name, int m, const float *v, int nx,
                            int ny) {
  char path[4096];
  snprintf(path, sizeof path, "%s/%s_%03d.npy", dir, name, m);
  const size_t shape[2] = {(size_t)ny, (size_t)nx};
  coh_array a = {COH_DTYPE_F32, 2, {shape[0], shape[1]}, (void *)v};
  return coh_npy_write(path, &a);
}

coh_status coh_inverse_manifest_write(const char *dir, const coh_inverse_measurements *ms,
                                      int channel) {
  if (!dir || !ms || channel < 0 || channel >= ms->channels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "manifest write: bad argument");
  const size_t nf = (size_t)ms->nx * ms->ny, per = (size_t)ms->count * nf;
  coh_status st = COH_SUCCESS;
  for (int m = 0; m < ms->count && st == COH_SUCCESS; m++) {
    st = write_npy(dir, "light", m, ms->light + (size_t)channel * per + (size_t)m * nf, ms->nx,
                   ms->ny);
    if (st == COH_SUCCESS)
      st = write_npy(dir, "radiance", m, ms->radiance + (size_t)channel * per + (size_t)m * nf,
                     ms->nx, ms->ny);
    if (st == COH_SUCCESS)
      st = write_npy(dir, "mask", m, ms->mask + (size_t)m * nf, ms->nx, ms->ny);
  }
  if (st != COH_SUCCESS) return st;
  char path[4096];
  snprintf(path, sizeof path, "%s/manifest.json", dir);
  coh_atomic_file f;
  if ((st = coh_atomic_open(&f, path)) != COH_SUCCESS) return st;
  fprintf(f.fp, "{\"setup\": \"%s\", \"measurements\": [\n",
          ms->lit_face == COH_DIFFUSION_BACK ? "back" : "front");
  for (int m = 0; m < ms->count; m++)
    fprintf(f.fp,
            "  {\"light\": \"light_%03d.npy\", \"radiance\": \"radiance_%03d.npy\", \"mask\": "
            "\"mask_%03d.npy\"}%s\n",
            m, m, m, m + 1 < ms->count ? "," : "");
  fprintf(f.fp, "]}\n");
  return coh_atomic_commit(&f);
}
