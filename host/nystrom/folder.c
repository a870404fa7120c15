/* Sampled columns and rows as a folder of images with a JSON manifest (docs/nystrom.md):
 *
 *   { "pixels": [W, H], "lights": [W, H],
 *     "columns": [{"index": 17, "image": "col_0017.exr"}, ...],
 *     "rows":    [{"index": 300, "image": "row_0300.exr"}, ...] }
 *
 * A column image (one per lit point j) is W x H on the pixel grid: its pixels are T[:, j]. A row
 * image is on the light grid: T[i, :]. Without "rows" the sampling is reciprocal (pixels and
 * lights the same points). Images are read with OpenImageIO (EXR linear; 8-bit files decoded
 * from sRGB); 1 channel, or RGB (alpha dropped), fixed by the first image. The folder is also a
 * sampler for the adaptive driver (coh_nystrom_folder_fetch). */
#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coh/image.h"
#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "io/json_reader.h"
#include "io/read_file.h"

typedef struct entry {
  int index;
  char *path;
} entry;

struct coh_nystrom_folder {
  coh_nystrom_folder_info info;
  entry *cols, *rows;
  int *col_index, *row_index;
  unsigned flags; /* image read flags for the channel count */
};

static coh_status read_pair(coh_json_cursor *c, int v[2]) {
  if (!coh_json_eat(c, '[')) return coh_json_syntax(c, "expected [W, H]");
  coh_status st = coh_json_int(c, &v[0]);
  if (st == COH_SUCCESS && !coh_json_eat(c, ',')) st = coh_json_syntax(c, "expected [W, H]");
  if (st == COH_SUCCESS) st = coh_json_int(c, &v[1]);
  if (st == COH_SUCCESS && !coh_json_eat(c, ']')) st = coh_json_syntax(c, "expected [W, H]");
  return st;
}

/* [{"index": I, "image": "name"}, ...] with paths made relative to dir. */
static coh_status read_entries(coh_json_cursor *c, const char *dir, entry **out, int *count) {
  if (!coh_json_eat(c, '[')) return coh_json_syntax(c, "expected a list of {\"index\", \"image\"}");
  int cap = 0, n = 0;
  entry *list = NULL;
  coh_status st = COH_SUCCESS;
  if (!coh_json_eat(c, ']')) do {
      if (!coh_json_eat(c, '{')) {
        st = coh_json_syntax(c, "expected {\"index\": I, \"image\": \"file\"}");
        break;
      }
      if (n == cap) {
        cap = cap ? 2 * cap : 16;
        entry *grown = realloc(list, (size_t)cap * sizeof *list);
        if (!grown) {
          st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of memory reading %s", c->file);
          break;
        }
        list = grown;
      }
      entry *e = &list[n++];
      e->index = -1;
      e->path = NULL;
      do {
        char *key = NULL;
        if ((st = coh_json_string(c, &key)) != COH_SUCCESS) break;
        if (!coh_json_eat(c, ':')) st = coh_json_syntax(c, "expected ':'");
        if (st == COH_SUCCESS && !strcmp(key, "index")) {
          st = coh_json_int(c, &e->index);
        } else if (st == COH_SUCCESS && !strcmp(key, "image")) {
          char *name = NULL;
          st = coh_json_string(c, &name);
          if (st == COH_SUCCESS) {
            size_t len = strlen(dir) + strlen(name) + 2;
            free(e->path);
            e->path = coh_malloc(len, "an image path");
            if (e->path) snprintf(e->path, len, "%s/%s", dir, name);
            if (!e->path) st = COH_ERROR_OUT_OF_MEMORY;
          }
          free(name);
        } else if (st == COH_SUCCESS) {
          st = coh_json_skip(c, 1);
        }
        free(key);
      } while (st == COH_SUCCESS && coh_json_eat(c, ','));
      if (st == COH_SUCCESS && !coh_json_eat(c, '}')) st = coh_json_syntax(c, "expected '}'");
      if (st == COH_SUCCESS && (e->index < 0 || !e->path))
        st = coh_fail(COH_ERROR_BAD_INPUT, "%s: entry %d needs an \"index\" >= 0 and an \"image\"",
                      c->file, n - 1);
    } while (st == COH_SUCCESS && coh_json_eat(c, ','));
  if (st == COH_SUCCESS && !coh_json_eat(c, ']')) st = coh_json_syntax(c, "expected ',' or ']'");
  if (st != COH_SUCCESS) {
    for (int i = 0; i < n; i++)
      free(list[i].path);
    free(list);
    return st;
  }
  *out = list;
  *count = n;
  return COH_SUCCESS;
}

static coh_status parse(coh_json_cursor *c, const char *dir, coh_nystrom_folder *f,
                        int *have_rows) {
  int pixels[2] = {0, 0}, lights[2] = {0, 0};
  coh_status st = COH_SUCCESS;
  if (!coh_json_eat(c, '{')) return coh_json_syntax(c, "the manifest must be a JSON object");
  if (!coh_json_eat(c, '}')) do {
      char *key = NULL;
      if ((st = coh_json_string(c, &key)) != COH_SUCCESS) return st;
      if (!coh_json_eat(c, ':')) st = coh_json_syntax(c, "expected ':'");
      if (st == COH_SUCCESS) {
        if (!strcmp(key, "pixels"))
          st = read_pair(c, pixels);
        else if (!strcmp(key, "lights"))
          st = read_pair(c, lights);
        else if (!strcmp(key, "columns"))
          st = read_entries(c, dir, &f->cols, &f->info.c);
        else if (!strcmp(key, "rows")) {
          st = read_entries(c, dir, &f->rows, &f->info.r);
          *have_rows = 1;
        } else
          st = coh_json_skip(c, 1);
      }
      free(key);
    } while (st == COH_SUCCESS && coh_json_eat(c, ','));
  if (st == COH_SUCCESS && !coh_json_eat(c, '}')) st = coh_json_syntax(c, "expected ',' or '}'");
  if (st != COH_SUCCESS) return st;
  if (pixels[0] < 1 || pixels[1] < 1 || lights[0] < 1 || lights[1] < 1)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "%s: \"pixels\": [W, H] and \"lights\": [W, H] are required (positive)",
                    c->file);
  f->info.pixel_w = pixels[0];
  f->info.pixel_h = pixels[1];
  f->info.light_w = lights[0];
  f->info.light_h = lights[1];
  f->info.m = pixels[0] * pixels[1];
  f->info.n = lights[0] * lights[1];
  if (f->info.c < 1) return coh_fail(COH_ERROR_BAD_INPUT, "%s: no \"columns\"", c->file);
  if (*have_rows && f->info.r < 1)
    return coh_fail(COH_ERROR_BAD_INPUT, "%s: empty \"rows\"", c->file);
  if (!*have_rows && f->info.m != f->info.n)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "%s: no \"rows\" means reciprocal sampling, which needs pixels == lights",
                    c->file);
  return COH_SUCCESS;
}

/* ---- the folder -------------------------------------------------------------------------------
 */

void coh_nystrom_folder_close(coh_nystrom_folder **pf) {
  if (!pf || !*pf) return;
  coh_nystrom_folder *f = *pf;
  for (int i = 0; f->cols && i < f->info.c; i++)
    free(f->cols[i].path);
  for (int i = 0; f->rows && i < f->info.r; i++)
    free(f->rows[i].path);
  free(f->cols);
  free(f->rows);
  free(f->col_index);
  free(f->row_index);
  free(f);
  *pf = NULL;
}

static coh_status read_image(const coh_nystrom_folder *f, const char *path, int w, int h,
                             coh_image *img) {
  coh_status st = coh_image_read(path, img, f->flags);
  if (st != COH_SUCCESS) return st;
  if (img->width != w || img->height != h) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s is %dx%d; the manifest's grid is %dx%d", path,
                  img->width, img->height, w, h);
    coh_image_free(img);
  }
  return st;
}

coh_status coh_nystrom_folder_open(const char *dir, coh_nystrom_folder **out) {
  if (!dir || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "folder: NULL argument");
  *out = NULL;
  char path[4096];
  snprintf(path, sizeof path, "%s/manifest.json", dir);
  char *text = NULL;
  size_t size = 0;
  coh_status st = coh_read_file(path, 64L << 20, NULL, &text, &size);
  if (st != COH_SUCCESS) return st;
  coh_nystrom_folder *f = coh_calloc(1, sizeof *f, "a sample folder");
  if (!f) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  coh_json_cursor c = {text, text, text + size, path};
  int have_rows = 0;
  COH_TRY(st, parse(&c, dir, f, &have_rows));
  f->col_index = coh_malloc((size_t)f->info.c * sizeof(int), "column indices");
  f->row_index = have_rows ? coh_malloc((size_t)f->info.r * sizeof(int), "row indices") : NULL;
  if (!f->col_index || (have_rows && !f->row_index)) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (int j = 0; j < f->info.c; j++) {
    f->col_index[j] = f->cols[j].index;
    if (f->cols[j].index >= f->info.n) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s: column index %d is outside the %d lights", path,
                    f->cols[j].index, f->info.n);
      goto cleanup;
    }
  }
  for (int i = 0; i < f->info.r; i++) {
    f->row_index[i] = f->rows[i].index;
    if (f->rows[i].index >= f->info.m) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s: row index %d is outside the %d pixels", path,
                    f->rows[i].index, f->info.m);
      goto cleanup;
    }
  }
  f->info.col_index = f->col_index;
  f->info.row_index = f->row_index;
  /* The first image fixes the channels: grey stays grey, colour becomes RGB. */
  coh_image first;
  COH_TRY(st, coh_image_read(f->cols[0].path, &first, 0));
  f->info.channels = first.channels >= 3 ? 3 : 1;
  f->flags = f->info.channels == 3 ? COH_IMAGE_AS_RGB : COH_IMAGE_AS_GREY;
  coh_image_free(&first);
cleanup:
  free(text);
  if (st != COH_SUCCESS) {
    coh_nystrom_folder_close(&f);
    return st;
  }
  *out = f;
  return COH_SUCCESS;
}

const coh_nystrom_folder_info *coh_nystrom_folder_get_info(const coh_nystrom_folder *f) {
  return f ? &f->info : NULL;
}

static const entry *find(const entry *list, int count, int index) {
  for (int i = 0; i < count; i++)
    if (list[i].index == index) return &list[i];
  return NULL;
}

coh_status coh_nystrom_folder_fetch(void *user, const int *cols, int nc, float *col_data,
                                    const int *rows, int nr, float *row_data) {
  const coh_nystrom_folder *f = user;
  if (!f) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "folder fetch: NULL folder");
  const size_t nch = (size_t)f->info.channels;
  for (int j = 0; j < nc; j++) {
    const entry *e = find(f->cols, f->info.c, cols[j]);
    if (!e)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "the folder has no image for column %d", cols[j]);
    coh_image img;
    coh_status st = read_image(f, e->path, f->info.pixel_w, f->info.pixel_h, &img);
    if (st != COH_SUCCESS) return st;
    for (size_t i = 0; i < (size_t)f->info.m; i++)
      for (size_t ch = 0; ch < nch; ch++)
        col_data[(i * (size_t)nc + (size_t)j) * nch + ch] = img.pixels[i * nch + ch];
    coh_image_free(&img);
  }
  for (int i = 0; i < nr; i++) {
    const entry *e = f->rows ? find(f->rows, f->info.r, rows[i]) : NULL;
    if (!e)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "the folder has no image for row %d", rows[i]);
    coh_image img;
    coh_status st = read_image(f, e->path, f->info.light_w, f->info.light_h, &img);
    if (st != COH_SUCCESS) return st;
    memcpy(row_data + (size_t)i * (size_t)f->info.n * nch, img.pixels,
           (size_t)f->info.n * nch * sizeof(float));
    coh_image_free(&img);
  }
  return COH_SUCCESS;
}
