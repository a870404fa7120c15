/* Images and EXR: round trips through every writer, EXR layouts written directly with the
 * OpenEXR Core API (tiled, offset data window, uint and arbitrary channels), PNG layouts built here
 * with zlib (every colour type, bit depth and interlacing), the sRGB functions, malformed input and
 * headers claiming more than their files hold, and syncing of outputs. Everything happens in a
 * fresh mkdtemp folder, removed at the end. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <openexr.h>
#include <zlib.h>

#include "check.h"
#include "coh/exr.h"
#include "coh/image.h"

static char tmpdir[256];

static const char *tmp_path(const char *name) {
  static char buf[4][512];
  static int next;
  char *p = buf[next++ % 4];
  snprintf(p, sizeof buf[0], "%s/%s", tmpdir, name);
  return p;
}

static void write_bytes(const char *path, const void *data, size_t n) {
  FILE *fp = fopen(path, "wb");
  if (!fp) return;
  if (n) fwrite(data, 1, n, fp);
  fclose(fp);
}

static long file_size(const char *path) {
  struct stat sb;
  return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

/* Names in tmpdir that look like leftover temporaries (".name.XXXXXX.ext"). */
static int count_temporaries(void) {
  int n = 0;
  DIR *d = opendir(tmpdir);
  if (!d) return -1;
  for (struct dirent *e; (e = readdir(d));)
    if (e->d_name[0] == '.' && strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
  closedir(d);
  return n;
}

static void remove_tmpdir(void) {
  DIR *d = opendir(tmpdir);
  if (!d) return;
  for (struct dirent *e; (e = readdir(d));) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    const char *p = tmp_path(e->d_name);
    if (unlink(p) != 0) rmdir(p);
  }
  closedir(d);
  rmdir(tmpdir);
}

/* Deterministic values over [-2, 50): negative, fractional and > 1, all half-normal or zero. */
static float test_value(int x, int y, int c) {
  unsigned h = (unsigned)x * 73856093u ^ (unsigned)y * 19349663u ^ (unsigned)c * 83492791u;
  h = h * 2654435761u;
  float v = (float)(h >> 8) / (float)(1u << 24) * 52.f - 2.f;
  return (x + y + c) % 11 == 0 ? 0.f : v;
}

static int make_image(coh_image *img, int w, int h, int nc) {
  if (coh_image_alloc(img, w, h, nc) != COH_SUCCESS) return 0;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      for (int c = 0; c < nc; c++)
        img->pixels[((size_t)y * w + x) * nc + c] = test_value(x, y, c);
  return 1;
}

static int same_shape(const coh_image *a, const coh_image *b) {
  return a->width == b->width && a->height == b->height && a->channels == b->channels &&
         a->pixels && b->pixels;
}

static double max_rel_error(const coh_image *a, const coh_image *b) {
  double worst = 0;
  size_t n = (size_t)a->width * a->height * a->channels;
  for (size_t i = 0; i < n; i++) {
    double ref = fabs(a->pixels[i]);
    double err = fabs((double)a->pixels[i] - b->pixels[i]) / (ref > 1e-3 ? ref : 1e-3);
    if (err > worst) worst = err;
  }
  return worst;
}

/* ---- EXR round trips ----------------------------------------------------------------------- */

static void test_exr_round_trips(void) {
  const int sizes[][2] = {{37, 23}, {1, 1}, {5, 40}, {64, 17}};
  for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
    for (int nc = 1; nc <= 4; nc++) {
      coh_image img = {0}, half = {0}, full = {0};
      CHECK(make_image(&img, sizes[s][0], sizes[s][1], nc), "unexpected");
      const char *ph = tmp_path("rt_half.exr"), *pf = tmp_path("rt_float.exr");
      CHECK_OK(coh_exr_write(ph, &img, COH_EXR_HALF));
      CHECK_OK(coh_exr_write(pf, &img, COH_EXR_FLOAT));
      CHECK_OK(coh_exr_read(ph, &half));
      CHECK_OK(coh_exr_read(pf, &full));
      CHECK(same_shape(&img, &half), "half %dx%d c%d", sizes[s][0], sizes[s][1], nc);
      CHECK(same_shape(&img, &full), "float %dx%d c%d", sizes[s][0], sizes[s][1], nc);
      if (same_shape(&img, &half)) {
        double e = max_rel_error(&img, &half);
        CHECK(e <= 1e-3, "half %dx%d c%d: relative error %g", sizes[s][0], sizes[s][1], nc, e);
      }
      if (same_shape(&img, &full))
        CHECK(!memcmp(img.pixels, full.pixels, (size_t)img.width * img.height * nc * sizeof(float)),
              "float %dx%d c%d not exact", sizes[s][0], sizes[s][1], nc);
      /* The generic reader routes EXR to the same code and applies no transfer function. */
      coh_image via = {0};
      CHECK_OK(coh_image_read(pf, &via, 0));
      CHECK(same_shape(&img, &via) &&
                !memcmp(img.pixels, via.pixels, (size_t)img.width * img.height * nc * 4),
            "coh_image_read of EXR differs");
      coh_image_free(&via);
      coh_image_free(&img);
      coh_image_free(&half);
      coh_image_free(&full);
    }
  }
  /* coh_image_write picks EXR (half) by extension, and the magic number wins over the name. */
  coh_image img = {0}, back = {0};
  CHECK(make_image(&img, 9, 7, 3), "unexpected");
  CHECK_OK(coh_image_write(tmp_path("by_ext.EXR"), &img, 0));
  CHECK(rename(tmp_path("by_ext.EXR"), tmp_path("by_ext.bin")) == 0, "unexpected");
  CHECK_OK(coh_image_read(tmp_path("by_ext.bin"), &back, 0));
  CHECK(same_shape(&img, &back) && max_rel_error(&img, &back) <= 1e-3, "unexpected");
  coh_image_free(&back);
  CHECK_OK(coh_image_read(tmp_path("by_ext.bin"), &back, COH_IMAGE_AS_GREY));
  CHECK(back.channels == 1 && back.width == 9, "unexpected");
  if (back.pixels) {
    float want = 0.2126f * img.pixels[3 * 10] + 0.7152f * img.pixels[3 * 10 + 1] +
                 0.0722f * img.pixels[3 * 10 + 2];
    CHECK(fabsf(back.pixels[10] - want) <= 2e-3f * (fabsf(want) + 1e-3f), "%g vs %g",
          back.pixels[10], want);
  }
  coh_image_free(&back);
  coh_image_free(&img);
}

/* Many tiny images whose chunks compress to about their raw size: OpenEXRCore 3.1 mis-stores a
 * chunk that compresses to exactly its raw size (see compress_or_store in exr.c). */
static void test_exr_small_chunks(void) {
  uint32_t state = 12345;
  int bad = 0, runs = 0;
  for (int w = 1; w <= 12; w++) {
    for (int nc = 1; nc <= 4; nc++) {
      for (int rep = 0; rep < 6; rep++) {
        coh_image img = {0}, back = {0};
        if (coh_image_alloc(&img, w, 1 + rep % 3, nc) != COH_SUCCESS) continue;
        size_t n = (size_t)img.width * img.height * nc;
        for (size_t i = 0; i < n; i++) {
          state ^= state << 13, state ^= state >> 17, state ^= state << 5;
          /* A few distinct values per image: somewhat, but not very, compressible. */
          img.pixels[i] = (float)(state % (unsigned)(2 + rep * 5)) * 0.25f + (float)(i % 3);
        }
        const char *path = tmp_path("small.exr");
        runs++;
        if (coh_exr_write(path, &img, rep % 2 ? COH_EXR_HALF : COH_EXR_FLOAT) != COH_SUCCESS ||
            coh_exr_read(path, &back) != COH_SUCCESS || !same_shape(&img, &back) ||
            memcmp(img.pixels, back.pixels, n * sizeof(float)) != 0)
          bad++;
        coh_image_free(&img);
        coh_image_free(&back);
      }
    }
  }
  CHECK(bad == 0, "%d of %d tiny EXR round trips differ", bad, runs);
}

/* ---- EXR layouts written directly with the Core API ------------------------------------------ */

typedef struct custom_exr {
  int tiled;
  int min_x, min_y, width, height;
  int nc;
  const char *names[5];
  exr_pixel_type_t types[5];
  exr_compression_t compression; /* EXR_COMPRESSION_NONE (0) unless set */
} custom_exr;

/* When non-zero, write_custom gives every sample this value instead of custom_value's. */
static float custom_flat;

static void quiet(exr_const_context_t c, exr_result_t code, const char *msg) {
  (void)c, (void)code, (void)msg;
}

/* Value of channel c at data-window pixel (x, y): small integers, exact in every type. */
static float custom_value(int x, int y, int c) { return (float)((x * 7 + y * 13 + c * 29) % 1000); }

/* Stores a chunk raw when compression does not shrink it (see compress_or_store in exr.c:
 * OpenEXRCore 3.1 keeps equal-sized compressed chunks, which readers take for raw ones). */
typedef struct hook {
  exr_result_t (*inner)(exr_encode_pipeline_t *);
} hook;

static exr_result_t store_if_not_smaller(exr_encode_pipeline_t *enc) {
  exr_result_t rv = ((const hook *)enc->encoding_user_data)->inner(enc);
  if (rv == EXR_ERR_SUCCESS && enc->compressed_buffer != enc->packed_buffer &&
      enc->compressed_bytes >= enc->packed_bytes) {
    memcpy(enc->compressed_buffer, enc->packed_buffer, enc->packed_bytes);
    enc->compressed_bytes = enc->packed_bytes;
  }
  return rv;
}

/* Writes the layout with planar buffers; returns 1 on success. */
static int write_custom(const char *path, const custom_exr *d) {
  exr_context_initializer_t init;
  memset(&init, 0, sizeof init);
  init.size = sizeof init;
  init.error_handler_fn = quiet;
  init.zip_level = -2;
  init.dwa_quality = -1.f;
  exr_context_t ctx = NULL;
  int part = 0, ok = 0;
  size_t n = (size_t)d->width * d->height;
  void *planes[5] = {0};
  exr_encode_pipeline_t enc;
  memset(&enc, 0, sizeof enc);
  int enc_ready = 0;
  hook zip = {NULL};
  for (int c = 0; c < d->nc; c++) {
    planes[c] = malloc(n * 4);
    if (!planes[c]) goto done;
    for (int y = 0; y < d->height; y++)
      for (int x = 0; x < d->width; x++) {
        float v = custom_flat != 0.f ? custom_flat : custom_value(x, y, c);
        if (d->types[c] == EXR_PIXEL_UINT)
          ((uint32_t *)planes[c])[(size_t)y * d->width + x] = (uint32_t)v;
        else
          ((float *)planes[c])[(size_t)y * d->width + x] = v;
      }
  }
  if (exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init)) goto done;
  if (exr_add_part(ctx, NULL, d->tiled ? EXR_STORAGE_TILED : EXR_STORAGE_SCANLINE, &part))
    goto done;
  exr_attr_box2i_t dw;
  dw.min.x = d->min_x, dw.min.y = d->min_y;
  dw.max.x = d->min_x + d->width - 1, dw.max.y = d->min_y + d->height - 1;
  exr_attr_v2f_t center;
  center.x = 0.f, center.y = 0.f;
  if (exr_initialize_required_attr(ctx, part, &dw, &dw, 1.f, &center, 1.f,
                                   EXR_LINEORDER_INCREASING_Y, d->compression))
    goto done;
  if (d->tiled &&
      exr_set_tile_descriptor(ctx, part, 16, 8, EXR_TILE_ONE_LEVEL, EXR_TILE_ROUND_DOWN))
    goto done;
  for (int c = 0; c < d->nc; c++)
    if (exr_add_channel(ctx, part, d->names[c], d->types[c], EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1))
      goto done;
  if (exr_write_header(ctx)) goto done;
  int32_t lines = 0;
  int nx = 1, ny = 1, tw = d->width, th = d->height;
  if (d->tiled) {
    tw = 16, th = 8;
    nx = (d->width + tw - 1) / tw, ny = (d->height + th - 1) / th;
  } else {
    if (exr_get_scanlines_per_chunk(ctx, part, &lines)) goto done;
    ny = (d->height + lines - 1) / lines;
  }
  for (int ty = 0; ty < ny; ty++) {
    for (int tx = 0; tx < nx; tx++) {
      exr_chunk_info_t cinfo;
      int x0 = d->tiled ? tx * tw : 0, y0 = d->tiled ? ty * th : ty * lines;
      exr_result_t rv = d->tiled ? exr_write_tile_chunk_info(ctx, part, tx, ty, 0, 0, &cinfo)
                                 : exr_write_scanline_chunk_info(ctx, part, d->min_y + y0, &cinfo);
      if (rv) goto done;
      rv = enc_ready ? exr_encoding_update(ctx, part, &cinfo, &enc)
                     : exr_encoding_initialize(ctx, part, &cinfo, &enc);
      if (rv) goto done;
      enc_ready = 1;
      for (int i = 0; i < enc.channel_count; i++) {
        int c = 0;
        while (c < d->nc && strcmp(enc.channels[i].channel_name, d->names[c]))
          c++;
        if (c == d->nc) goto done;
        enc.channels[i].encode_from_ptr =
            (const uint8_t *)planes[c] + ((size_t)y0 * d->width + x0) * 4;
        enc.channels[i].user_pixel_stride = 4;
        enc.channels[i].user_line_stride = d->width * 4;
        enc.channels[i].user_data_type =
            d->types[c] == EXR_PIXEL_UINT ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT;
        enc.channels[i].user_bytes_per_element = 4;
      }
      if (exr_encoding_choose_default_routines(ctx, part, &enc)) goto done;
      if (enc.compress_fn) {
        zip.inner = enc.compress_fn;
        enc.encoding_user_data = &zip;
        enc.compress_fn = store_if_not_smaller;
      }
      if (exr_encoding_run(ctx, part, &enc)) goto done;
    }
  }
  ok = 1;
done:
  if (enc_ready) exr_encoding_destroy(ctx, &enc);
  if (ctx && exr_finish(&ctx)) ok = 0;
  for (int c = 0; c < 5; c++)
    free(planes[c]);
  return ok;
}

/* Reads back and checks image channel c against file channel order[c]. */
static void check_custom(const char *label, const custom_exr *d, int want_nc, const int *order) {
  const char *path = tmp_path("custom.exr");
  CHECK(write_custom(path, d), "%s: writing with the Core API failed", label);
  coh_image img = {0};
  CHECK_OK(coh_exr_read(path, &img));
  CHECK(img.width == d->width && img.height == d->height && img.channels == want_nc,
        "%s: got %dx%d c%d", label, img.width, img.height, img.channels);
  if (img.pixels && img.width == d->width && img.height == d->height && img.channels == want_nc) {
    int bad = 0;
    for (int y = 0; y < d->height; y++)
      for (int x = 0; x < d->width; x++)
        for (int c = 0; c < want_nc; c++)
          bad +=
              img.pixels[((size_t)y * d->width + x) * want_nc + c] != custom_value(x, y, order[c]);
    CHECK(bad == 0, "%s: %d samples differ", label, bad);
  }
  coh_image_free(&img);
}

static void test_exr_layouts(void) {
  /* Tiled, odd size (partial edge tiles), offset data window, RGBA given out of order. */
  custom_exr tiled = {1,
                      -5,
                      12,
                      37,
                      23,
                      4,
                      {"A", "B", "G", "R"},
                      {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_FLOAT, EXR_PIXEL_HALF},
                      EXR_COMPRESSION_ZIP};
  check_custom("tiled RGBA", &tiled, 4, (const int[]){3, 2, 1, 0});
  custom_exr tiled_y = {1, 0, 0, 40, 9, 1, {"Y"}, {EXR_PIXEL_FLOAT}, EXR_COMPRESSION_ZIP};
  check_custom("tiled Y", &tiled_y, 1, (const int[]){0});
  /* Scanline with a data window away from the origin, uint channels, Y + A. */
  custom_exr ya = {
      0, 100, -30, 19, 41, 2, {"Y", "A"}, {EXR_PIXEL_UINT, EXR_PIXEL_HALF}, EXR_COMPRESSION_ZIP};
  check_custom("offset Y,A uint", &ya, 2, (const int[]){0, 1});
  /* A single channel of any name. */
  custom_exr depth = {0, 0, 0, 13, 5, 1, {"Z"}, {EXR_PIXEL_FLOAT}, EXR_COMPRESSION_ZIP};
  check_custom("single Z", &depth, 1, (const int[]){0});
  custom_exr rgb = {0,
                    3,
                    3,
                    8,
                    33,
                    3,
                    {"R", "G", "B"},
                    {EXR_PIXEL_UINT, EXR_PIXEL_HALF, EXR_PIXEL_FLOAT},
                    EXR_COMPRESSION_ZIP};
  check_custom("mixed RGB", &rgb, 3, (const int[]){0, 1, 2});
  /* All-half RGBA and RGB scanlines: the library's own fast unpackers for these swap channels. */
  custom_exr rgba_half = {0,
                          0,
                          0,
                          21,
                          19,
                          4,
                          {"R", "G", "B", "A"},
                          {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF},
                          EXR_COMPRESSION_ZIP};
  check_custom("half RGBA", &rgba_half, 4, (const int[]){0, 1, 2, 3});
  custom_exr rgb_half = {0,
                         0,
                         0,
                         21,
                         19,
                         3,
                         {"R", "G", "B"},
                         {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF},
                         EXR_COMPRESSION_ZIP};
  check_custom("half RGB", &rgb_half, 3, (const int[]){0, 1, 2});
  custom_exr ya_float = {
      1, 0, 0, 33, 17, 2, {"A", "Y"}, {EXR_PIXEL_FLOAT, EXR_PIXEL_FLOAT}, EXR_COMPRESSION_ZIP};
  check_custom("tiled float Y,A", &ya_float, 2, (const int[]){1, 0});
  /* Other compressions, including none: a lone float channel is then read straight into place. */
  const exr_compression_t comps[] = {EXR_COMPRESSION_NONE, EXR_COMPRESSION_RLE,
                                     EXR_COMPRESSION_ZIPS, EXR_COMPRESSION_PIZ,
                                     EXR_COMPRESSION_PXR24};
  for (size_t i = 0; i < sizeof comps / sizeof comps[0]; i++) {
    custom_exr lone = {0, 2, 3, 23, 35, 1, {"Y"}, {EXR_PIXEL_FLOAT}, comps[i]};
    check_custom("compressed Y", &lone, 1, (const int[]){0});
    custom_exr four = {i % 2,
                       0,
                       0,
                       23,
                       35,
                       4,
                       {"R", "G", "B", "A"},
                       {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF},
                       comps[i]};
    check_custom("compressed RGBA", &four, 4, (const int[]){0, 1, 2, 3});
  }

  /* Channel sets with no mapping are refused, naming what was found. */
  custom_exr rg = {
      0, 0, 0, 4, 4, 2, {"R", "G"}, {EXR_PIXEL_HALF, EXR_PIXEL_HALF}, EXR_COMPRESSION_ZIP};
  CHECK(write_custom(tmp_path("rg.exr"), &rg), "unexpected");
  coh_image img = {0};
  CHECK_FAILS_WITH(coh_exr_read(tmp_path("rg.exr"), &img), COH_ERROR_UNSUPPORTED);
  CHECK(strstr(coh_last_error(), "G,R") != NULL, "%s", coh_last_error());
  CHECK(img.pixels == NULL, "unexpected");
  custom_exr five = {
      0,
      0,
      0,
      4,
      4,
      5,
      {"R", "G", "B", "A", "Z"},
      {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_FLOAT},
      EXR_COMPRESSION_ZIP};
  CHECK(write_custom(tmp_path("five.exr"), &five), "unexpected");
  CHECK_FAILS_WITH(coh_image_read(tmp_path("five.exr"), &img, 0), COH_ERROR_UNSUPPORTED);
}

/* ---- 8/16-bit formats ---------------------------------------------------------------------- */

/* An image whose encoded codes are known exactly: code(x, y, c) over 0..maxcode. */
static unsigned code_at(int i, int c, unsigned maxcode) {
  unsigned k = (unsigned)i * 2654435761u >> 7;
  return c == 0 ? (unsigned)i % (maxcode + 1) : (k + (unsigned)c * 977u) % (maxcode + 1);
}

static int make_coded(coh_image *img, int w, int h, int nc, unsigned maxcode) {
  if (coh_image_alloc(img, w, h, nc) != COH_SUCCESS) return 0;
  for (int i = 0; i < w * h; i++)
    for (int c = 0; c < nc; c++) {
      float e = (float)code_at(i, c, maxcode) / (float)maxcode;
      int alpha = (nc == 2 || nc == 4) && c == nc - 1;
      img->pixels[(size_t)i * nc + c] = alpha ? e : coh_srgb_to_linear(e);
    }
  return 1;
}

/* Checks that the file holds exactly the codes of make_coded. */
static int codes_match(const coh_image *kept, int nc, unsigned maxcode) {
  int bad = 0;
  for (int i = 0; i < kept->width * kept->height; i++)
    for (int c = 0; c < nc; c++) {
      double v = kept->pixels[(size_t)i * nc + c] * (double)maxcode;
      if (fabs(v - code_at(i, c, maxcode)) > 1e-2) bad++;
    }
  return bad;
}

static void test_integer_round_trip(const char *name, int w, int h, int nc, unsigned maxcode) {
  coh_image img = {0}, kept = {0}, lin = {0}, kept2 = {0};
  CHECK(make_coded(&img, w, h, nc, maxcode), "unexpected");
  const char *path = tmp_path(name);
  CHECK_OK(coh_image_write(path, &img, 0));
  CHECK_OK(coh_image_read(path, &kept, COH_IMAGE_KEEP_ENCODING));
  CHECK(same_shape(&img, &kept), "%s: shape %dx%d c%d", name, kept.width, kept.height,
        kept.channels);
  if (same_shape(&img, &kept))
    CHECK(codes_match(&kept, nc, maxcode) == 0, "%s: codes differ", name);
  /* Decoding returns the linear values written, and writing them again gives the same codes. */
  CHECK_OK(coh_image_read(path, &lin, 0));
  if (same_shape(&img, &lin)) {
    double worst = 0;
    for (size_t i = 0; i < (size_t)w * h * nc; i++) {
      double e = fabs((double)lin.pixels[i] - img.pixels[i]);
      if (e > worst) worst = e;
    }
    CHECK(worst < 1e-6, "%s: decoded values differ by %g", name, worst);
    CHECK_OK(coh_image_write(path, &lin, 0));
    CHECK_OK(coh_image_read(path, &kept2, COH_IMAGE_KEEP_ENCODING));
    if (same_shape(&img, &kept2))
      CHECK(codes_match(&kept2, nc, maxcode) == 0, "%s: codes differ after a second trip", name);
  }
  coh_image_free(&img);
  coh_image_free(&kept);
  coh_image_free(&lin);
  coh_image_free(&kept2);
}

static void test_integer_formats(void) {
  test_integer_round_trip("grey.png", 16, 16, 1, 255); /* all 256 codes */
  test_integer_round_trip("rgb.png", 37, 23, 3, 255);
  test_integer_round_trip("ya.png", 17, 15, 2, 255);
  test_integer_round_trip("rgba.png", 16, 16, 4, 255); /* alpha 0 keeps its colour: straight */
  test_integer_round_trip("grey.tif", 37, 23, 1, 65535);
  test_integer_round_trip("rgb.tiff", 41, 29, 3, 65535);
  test_integer_round_trip("rgba.TIF", 13, 11, 4, 65535);

  /* KEEP_ENCODING on writing stores the values as they are. */
  coh_image img = {0}, back = {0};
  CHECK(coh_image_alloc(&img, 3, 2, 1) == COH_SUCCESS, "unexpected");
  for (int i = 0; i < 6; i++)
    img.pixels[i] = (float)(i * 51) / 255.f;
  CHECK_OK(coh_image_write(tmp_path("keep.png"), &img, COH_IMAGE_KEEP_ENCODING));
  CHECK_OK(coh_image_read(tmp_path("keep.png"), &back, COH_IMAGE_KEEP_ENCODING));
  CHECK(same_shape(&img, &back) && fabsf(back.pixels[5] - 1.f) < 1e-6f &&
            fabsf(back.pixels[1] - 51.f / 255.f) < 1e-6f,
        "unexpected");
  coh_image_free(&back);
  /* Out-of-range and NaN values clamp. */
  img.pixels[0] = -3.f, img.pixels[1] = 7.f, img.pixels[2] = NAN;
  CHECK_OK(coh_image_write(tmp_path("clamp.png"), &img, 0));
  CHECK_OK(coh_image_read(tmp_path("clamp.png"), &back, COH_IMAGE_KEEP_ENCODING));
  CHECK(back.pixels && back.pixels[0] == 0.f && back.pixels[1] == 1.f && back.pixels[2] == 0.f,
        "unexpected");
  coh_image_free(&back);
  coh_image_free(&img);

  /* Channel conversion on reading. */
  CHECK(make_coded(&img, 8, 4, 4, 255), "unexpected");
  CHECK_OK(coh_image_write(tmp_path("conv.png"), &img, 0));
  CHECK_OK(coh_image_read(tmp_path("conv.png"), &back, COH_IMAGE_AS_GREY));
  CHECK(back.channels == 1 && back.width == 8 && back.height == 4, "unexpected");
  if (back.pixels) {
    const float *p = img.pixels + 4 * 5;
    float want = 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2];
    CHECK(fabsf(back.pixels[5] - want) < 1e-5f, "%g vs %g", back.pixels[5], want);
  }
  coh_image_free(&back);
  CHECK_OK(coh_image_read(tmp_path("conv.png"), &back, COH_IMAGE_AS_RGB));
  CHECK(back.channels == 3 && back.pixels &&
            fabsf(back.pixels[3 * 6 + 1] - img.pixels[4 * 6 + 1]) < 1e-6f,
        "unexpected");
  coh_image_free(&back);
  CHECK_OK(coh_image_read(tmp_path("grey.png"), &back, COH_IMAGE_AS_RGB));
  CHECK(back.channels == 3 && back.pixels && back.pixels[3 * 7] == back.pixels[3 * 7 + 2],
        "unexpected");
  coh_image_free(&back);
  CHECK_FAILS_WITH(
      coh_image_read(tmp_path("conv.png"), &back, COH_IMAGE_AS_GREY | COH_IMAGE_AS_RGB),
      COH_ERROR_INVALID_ARGUMENT);
  coh_image_free(&img);
}

static void test_jpeg(void) {
  for (int nc = 1; nc <= 4; nc++) {
    coh_image img = {0}, back = {0};
    CHECK(coh_image_alloc(&img, 37, 23, nc) == COH_SUCCESS, "unexpected");
    for (int y = 0; y < 23; y++)
      for (int x = 0; x < 37; x++)
        for (int c = 0; c < nc; c++)
          img.pixels[((size_t)y * 37 + x) * nc + c] =
              coh_srgb_to_linear((float)(x * 5 + y * 3 + c * 40) / 300.f);
    const char *path = tmp_path(nc % 2 ? "smooth.jpg" : "smooth.jpeg");
    CHECK_OK(coh_image_write(path, &img, 0));
    CHECK_OK(coh_image_read(path, &back, 0));
    int want_nc = nc == 2 || nc == 4 ? nc - 1 : nc; /* alpha dropped */
    CHECK(back.width == 37 && back.height == 23 && back.channels == want_nc, "c%d -> %d", nc,
          back.channels);
    if (back.pixels && back.channels == want_nc) {
      double sum = 0;
      for (int i = 0; i < 37 * 23; i++)
        for (int c = 0; c < want_nc; c++)
          sum += fabs(coh_linear_to_srgb(back.pixels[(size_t)i * want_nc + c]) -
                      coh_linear_to_srgb(img.pixels[(size_t)i * nc + c]));
      double mean = sum / (37.0 * 23 * want_nc);
      CHECK(mean < 0.02, "JPEG c%d mean error %g (encoded)", nc, mean);
    }
    coh_image_free(&img);
    coh_image_free(&back);
  }
}

/* ---- sRGB ---------------------------------------------------------------------------------- */

static void test_srgb(void) {
  CHECK(coh_srgb_to_linear(0.f) == 0.f, "unexpected");
  CHECK(fabsf(coh_srgb_to_linear(1.f) - 1.f) < 1e-6f, "unexpected");
  CHECK(fabsf(coh_linear_to_srgb(1.f) - 1.f) < 1e-6f, "unexpected");
  CHECK(fabsf(coh_srgb_to_linear(0.04045f) - 0.04045f / 12.92f) < 1e-7f, "unexpected");
  CHECK(fabsf(coh_srgb_to_linear(0.02f) - 0.02f / 12.92f) < 1e-8f, "unexpected");
  CHECK(fabsf(coh_srgb_to_linear(0.5f) - 0.2140411f) < 1e-6f, "%.7f", coh_srgb_to_linear(0.5f));
  CHECK(fabsf(coh_linear_to_srgb(0.18f) - 0.4613561f) < 1e-6f, "%.7f", coh_linear_to_srgb(0.18f));
  CHECK(fabsf(coh_linear_to_srgb(0.0031308f) - 0.04045f) < 1e-6f, "unexpected");
  CHECK(fabsf(coh_linear_to_srgb(0.001f) - 0.01292f) < 1e-7f, "unexpected");
  /* Continuous at the breakpoints and inverse of each other. */
  CHECK(fabsf(coh_linear_to_srgb(0.0031308f) - coh_linear_to_srgb(0.00313081f)) < 1e-6f,
        "unexpected");
  double worst = 0;
  for (int i = 0; i <= 1000; i++) {
    float v = (float)i / 1000.f;
    double e1 = fabs(coh_linear_to_srgb(coh_srgb_to_linear(v)) - v);
    double e2 = fabs(coh_srgb_to_linear(coh_linear_to_srgb(v)) - v);
    if (e1 > worst) worst = e1;
    if (e2 > worst) worst = e2;
  }
  CHECK(worst < 1e-6, "worst inverse error %g", worst);
  for (int k = 0; k < 256; k++) {
    float e = coh_linear_to_srgb(coh_srgb_to_linear((float)k / 255.f)) * 255.f;
    CHECK(fabsf(e - (float)k) < 1e-3f, "code %d -> %g", k, e);
  }
}

/* ---- headers that claim more than their files hold ------------------------------------------ */

static unsigned char *read_all(const char *path, size_t *n) {
  long size = file_size(path);
  *n = 0;
  unsigned char *b = size > 0 ? malloc((size_t)size) : NULL;
  FILE *fp = b ? fopen(path, "rb") : NULL;
  if (fp && fread(b, 1, (size_t)size, fp) == (size_t)size) *n = (size_t)size;
  if (fp) fclose(fp);
  if (*n == 0) {
    free(b);
    return NULL;
  }
  return b;
}

/* A read with stderr sent to a file, so that a test can see whether anything was printed. */
typedef struct quiet_read {
  coh_status st;
  char error[1024];
  long printed; /* bytes written to stderr; -1 when the capture could not be set up */
  int left_empty;
} quiet_read;

static quiet_read read_quietly(const char *path, int exr_api) {
  quiet_read r;
  memset(&r, 0, sizeof r);
  char capture[600];
  snprintf(capture, sizeof capture, "%s", tmp_path("stderr.txt"));
  fflush(stderr);
  int saved = dup(2);
  int fd = open(capture, O_WRONLY | O_CREAT | O_TRUNC, 0600);
  if (saved < 0 || fd < 0 || dup2(fd, 2) < 0) {
    r.printed = -1;
    if (fd >= 0) close(fd);
    if (saved >= 0) close(saved);
    return r;
  }
  close(fd);
  coh_image img;
  img.pixels = (float *)&img; /* must be reset even on failure */
  coh_clear_error();
  r.st = exr_api ? coh_exr_read(path, &img) : coh_image_read(path, &img, 0);
  snprintf(r.error, sizeof r.error, "%s", coh_last_error());
  r.left_empty = img.pixels == NULL && img.width == 0 && img.height == 0;
  if (r.st == COH_SUCCESS) coh_image_free(&img);
  fflush(stderr);
  dup2(saved, 2);
  close(saved);
  r.printed = file_size(capture);
  unlink(capture);
  return r;
}

/* The read must fail with `want`, name the file (and `fragment`, when given), print nothing and
 * leave the output empty. */
static void check_refused(const char *path, int exr_api, coh_status want, const char *fragment) {
  quiet_read r = read_quietly(path, exr_api);
  const char *name = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
  CHECK(r.st == want, "%s: %s (wanted %s): %s", name, coh_status_name(r.st), coh_status_name(want),
        r.error);
  CHECK(strstr(r.error, name) != NULL, "%s: the message does not name the file: %s", name, r.error);
  CHECK(!fragment || strstr(r.error, fragment) != NULL, "%s: the message lacks '%s': %s", name,
        fragment, r.error);
  CHECK(r.printed == 0, "%s: %ld bytes printed to stderr", name, r.printed);
  CHECK(r.left_empty, "%s: a refused read leaves an empty image", name);
}

static uint32_t get_le32(const unsigned char *b) {
  return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static void put_le32(unsigned char *b, uint32_t v) {
  for (int i = 0; i < 4; i++)
    b[i] = (unsigned char)(v >> 8 * i);
}

/* Walks a single-part EXR header: returns the offset of attribute `name`'s value (0 if absent),
 * and sets *end to the offset just past the header, where the chunk offset table starts. */
static size_t exr_attribute(const unsigned char *b, size_t n, const char *name, size_t *end) {
  size_t i = 8, found = 0;
  *end = 0;
  while (i < n && b[i] != 0) {
    size_t name_at = i;
    while (i < n && b[i])
      i++;
    i++;
    while (i < n && b[i])
      i++;
    i++;
    if (i + 4 > n) return 0;
    if (!strcmp((const char *)b + name_at, name)) found = i + 4;
    i += 4 + get_le32(b + i);
  }
  if (i < n) *end = i + 1;
  return found;
}

/* Copies `src` to `dst` with the data window set to width x height at the origin. */
static int patch_data_window(const char *src, const char *dst, int width, int height) {
  size_t n = 0, end = 0;
  unsigned char *b = read_all(src, &n);
  size_t at = b ? exr_attribute(b, n, "dataWindow", &end) : 0;
  if (at == 0 || at + 16 > n) {
    free(b);
    return 0;
  }
  put_le32(b + at, 0);
  put_le32(b + at + 4, 0);
  put_le32(b + at + 8, (uint32_t)(width - 1));
  put_le32(b + at + 12, (uint32_t)(height - 1));
  write_bytes(dst, b, n);
  free(b);
  return 1;
}

static void test_exr_claims(void) {
  coh_image img = {0};
  CHECK(make_image(&img, 8, 8, 3), "unexpected");
  /* Copies: tmp_path's buffers are reused. */
  char small[600], huge[600], wide[600], tiles[600], src[600];
  snprintf(small, sizeof small, "%s", tmp_path("small8.exr"));
  snprintf(huge, sizeof huge, "%s", tmp_path("claims_huge.exr"));
  snprintf(wide, sizeof wide, "%s", tmp_path("claims_wide.exr"));
  snprintf(tiles, sizeof tiles, "%s", tmp_path("claims_tiled.exr"));
  snprintf(src, sizeof src, "%s", tmp_path("claims_tiled_src.exr"));
  CHECK_OK(coh_exr_write(small, &img, COH_EXR_HALF));
  coh_image_free(&img);
  /* 10^12 pixels from a few hundred bytes: 62500 ZIP chunks need 1 MB of table and headers. */
  CHECK(patch_data_window(small, huge, 1000000, 1000000), "unexpected");
  check_refused(huge, 1, COH_ERROR_BAD_INPUT, "62500 chunks");
  check_refused(huge, 0, COH_ERROR_BAD_INPUT, "1000000x1000000");
  /* One chunk, but a million pixels wide: 48 MB cannot come from its few dozen ZIP bytes. */
  CHECK(patch_data_window(small, wide, 1000000, 8), "unexpected");
  check_refused(wide, 1, COH_ERROR_BAD_INPUT, "decode to at most");
  /* Compression patched to DWAA: OpenEXRCore 3.1 cannot decode it, and no expansion bound
   * guards it, so it is refused before allocating; later versions find the data damaged. */
  size_t n = 0, end = 0;
  unsigned char *b = read_all(small, &n);
  size_t at = b ? exr_attribute(b, n, "compression", &end) : 0;
  CHECK(at > 0 && b[at] == EXR_COMPRESSION_ZIP, "unexpected");
  if (at > 0) {
    b[at] = EXR_COMPRESSION_DWAA;
    write_bytes(tmp_path("claims_dwaa.exr"), b, n);
    int major = 0, minor = 0, patch = 0;
    exr_get_library_version(&major, &minor, &patch, NULL);
    if (major * 100 + minor < 302)
      check_refused(tmp_path("claims_dwaa.exr"), 1, COH_ERROR_UNSUPPORTED, "DWAA");
    else
      check_refused(tmp_path("claims_dwaa.exr"), 1, COH_ERROR_BAD_INPUT, NULL);
  }
  free(b);
  /* Tiled: 16x8 tiles over 4000x4000 are 125000 chunks. */
  custom_exr tiled = {1, 0, 0, 37, 23, 1, {"Y"}, {EXR_PIXEL_HALF}, EXR_COMPRESSION_ZIP};
  CHECK(write_custom(src, &tiled), "unexpected");
  CHECK(patch_data_window(src, tiles, 4000, 4000), "unexpected");
  check_refused(tiles, 1, COH_ERROR_BAD_INPUT, "125000 chunks");
  /* Uncompressed and cut short (OpenEXRCore 3.1 notices too; exr.c checks it either way). */
  custom_exr raw = {0, 0, 0, 23, 35, 1, {"Y"}, {EXR_PIXEL_FLOAT}, EXR_COMPRESSION_NONE};
  const char *whole = tmp_path("claims_raw_whole.exr");
  CHECK(write_custom(whole, &raw), "unexpected");
  b = read_all(whole, &n);
  if (b) {
    write_bytes(tmp_path("claims_raw_cut.exr"), b, n - 10);
    check_refused(tmp_path("claims_raw_cut.exr"), 1, COH_ERROR_BAD_INPUT, NULL);
  }
  free(b);
  /* Two ZIP chunks where the first claims the bytes of both: every chunk lies inside the file,
   * but together they claim more than it holds. */
  coh_image two = {0};
  CHECK(coh_image_alloc(&two, 64, 32, 3) == COH_SUCCESS, "unexpected");
  uint32_t state = 99;
  for (size_t i = 0; two.pixels && i < (size_t)64 * 32 * 3; i++) {
    state ^= state << 13, state ^= state >> 17, state ^= state << 5;
    two.pixels[i] = (float)(state % 16u); /* 4 bits in 16: ZIP shrinks it a few times */
  }
  const char *pair = tmp_path("claims_pair.exr");
  CHECK_OK(coh_exr_write(pair, &two, COH_EXR_HALF));
  coh_image_free(&two);
  b = read_all(pair, &n);
  if (b && exr_attribute(b, n, "dataWindow", &end) && end + 16 <= n) {
    uint32_t off0 = get_le32(b + end), off1 = get_le32(b + end + 8); /* low halves of u64 */
    uint32_t size1 = off1 + 8 <= n ? get_le32(b + off1 + 4) : 0;
    uint32_t merged = off1 + 8 + size1 - (off0 + 8);
    CHECK(off0 + 8 <= n && off1 > off0 && merged <= 16 * 64 * 6 && size1 > n / 3,
          "unexpected layout: chunks at %u and %u, %zu bytes", off0, off1, n);
    if (off0 + 8 <= n) put_le32(b + off0 + 4, merged);
    write_bytes(tmp_path("claims_overlap.exr"), b, n);
    check_refused(tmp_path("claims_overlap.exr"), 1, COH_ERROR_BAD_INPUT, "more than the");
  } else {
    CHECK(0, "cannot parse %s", pair);
  }
  free(b);
}

/* The most compressible images, in every compression OpenEXRCore 3.1 writes (not DWAA/DWAB): the
 * expansion bounds in exr.c must let them by. */
static void test_exr_flat_compressions(void) {
  for (int comp = EXR_COMPRESSION_NONE; comp <= EXR_COMPRESSION_B44A; comp++) {
    for (int tiled = 0; tiled <= 1; tiled++) {
      custom_exr d = {tiled,
                      0,
                      0,
                      256,
                      70, /* partial last chunk for every lines-per-chunk */
                      3,
                      {"B", "G", "R"},
                      {EXR_PIXEL_HALF, EXR_PIXEL_HALF, EXR_PIXEL_HALF},
                      (exr_compression_t)comp};
      const char *path = tmp_path("flat.exr");
      custom_flat = 3.f;
      CHECK(write_custom(path, &d), "compression %d tiled %d: writing failed", comp, tiled);
      custom_flat = 0.f;
      coh_image img = {0};
      coh_status st = coh_exr_read(path, &img);
      CHECK(st == COH_SUCCESS, "compression %d tiled %d (%ld bytes): %s", comp, tiled,
            file_size(path), coh_last_error());
      int bad = 0;
      for (size_t i = 0; img.pixels && i < (size_t)256 * 70 * 3; i++)
        bad += fabsf(img.pixels[i] - 3.f) > 1e-3f;
      CHECK(img.pixels == NULL || bad == 0, "compression %d: %d samples differ", comp, bad);
      coh_image_free(&img);
    }
  }
}

/* ---- PNG layouts and claims ---------------------------------------------------------------- */

typedef struct png_spec {
  int width, height, depth, type, interlace;
} png_spec;

static int png_samples(int type) {
  return type == 0 ? 1 : type == 2 ? 3 : type == 3 ? 1 : type == 4 ? 2 : 4;
}

/* Sample c of pixel (x, y), in 0 .. 2^depth - 1; a palette index for type 3. */
static unsigned png_sample(const png_spec *p, int x, int y, int c) {
  return (unsigned)(x * 5 + y * 11 + c * 3 + 1) * 997u % (1u << p->depth);
}

static unsigned char palette_entry(unsigned index, int c) {
  return (unsigned char)(c == 0 ? index : c == 1 ? 255 - index : (index * 7) & 255);
}

/* Appends filter-0 rows of the sub-image whose pixel (i, j) is image pixel (x0 + i dx, y0 + j dy).
 */
static size_t pack_rows(const png_spec *p, int x0, int y0, int dx, int dy, unsigned char *out) {
  int pw = p->width > x0 ? (p->width - x0 + dx - 1) / dx : 0;
  int ph = p->height > y0 ? (p->height - y0 + dy - 1) / dy : 0;
  if (pw == 0 || ph == 0) return 0;
  int ns = png_samples(p->type);
  size_t row = ((size_t)pw * ns * p->depth + 7) / 8, n = 0;
  for (int j = 0; j < ph; j++) {
    out[n++] = 0;
    memset(out + n, 0, row);
    size_t bit = 0;
    for (int i = 0; i < pw; i++) {
      for (int c = 0; c < ns; c++, bit += p->depth) {
        unsigned v = png_sample(p, x0 + i * dx, y0 + j * dy, c);
        unsigned char *o = out + n + bit / 8;
        if (p->depth == 16)
          o[0] = (unsigned char)(v >> 8), o[1] = (unsigned char)v;
        else
          o[0] |= (unsigned char)(v << (8 - p->depth - bit % 8));
      }
    }
    n += row;
  }
  return n;
}

static size_t put_chunk(unsigned char *out, const char *type, const unsigned char *data,
                        uint32_t len) {
  for (int i = 0; i < 4; i++)
    out[i] = (unsigned char)(len >> (24 - 8 * i));
  memcpy(out + 4, type, 4);
  if (len) memcpy(out + 8, data, len);
  uLong crc = crc32(0L, (const Bytef *)type, 4);
  if (len) crc = crc32(crc, data, len); /* crc32() with no data restarts at 0 */
  for (int i = 0; i < 4; i++)
    out[8 + len + i] = (unsigned char)(crc >> (24 - 8 * i));
  return 12 + len;
}

/* Writes the PNG of spec p with its filtered image data changed by `delta` bytes (dropped from the
 * end, or zeros added) and, when `flip` >= 0, that byte of the compressed data inverted; the CRCs
 * are always right. Returns 1 on success. */
static int write_png(const char *path, const png_spec *p, long delta, long flip) {
  size_t cap = (size_t)p->height * (1 + ((size_t)p->width * 64 + 7) / 8) * 2 + 64;
  unsigned char *raw = calloc(cap, 1);
  uLongf zcap = compressBound((uLong)cap);
  unsigned char *z = malloc(zcap), *file = malloc(zcap + 1024);
  int ok = 0;
  if (!raw || !z || !file) goto done;
  size_t n = 0;
  if (!p->interlace) {
    n = pack_rows(p, 0, 0, 1, 1, raw);
  } else {
    static const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1};
    static const int dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
    for (int k = 0; k < 7; k++)
      n += pack_rows(p, x0[k], y0[k], dx[k], dy[k], raw + n);
  }
  if (delta < 0 && (size_t)-delta > n) goto done;
  n = delta < 0 ? n - (size_t)-delta : n + (size_t)delta; /* added bytes are calloc's zeros */
  uLongf zn = zcap;
  if (compress2(z, &zn, raw, (uLong)n, 9) != Z_OK) goto done;
  if (flip >= 0 && (uLongf)flip < zn) z[flip] ^= 0xff;
  static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  unsigned char ihdr[13] = {0};
  for (int i = 0; i < 4; i++) {
    ihdr[i] = (unsigned char)((uint32_t)p->width >> (24 - 8 * i));
    ihdr[4 + i] = (unsigned char)((uint32_t)p->height >> (24 - 8 * i));
  }
  ihdr[8] = (unsigned char)p->depth, ihdr[9] = (unsigned char)p->type;
  ihdr[12] = (unsigned char)p->interlace;
  size_t at = 8;
  memcpy(file, signature, 8);
  at += put_chunk(file + at, "IHDR", ihdr, 13);
  if (p->type == 3) {
    unsigned char plte[768];
    for (unsigned i = 0; i < 256; i++)
      for (int c = 0; c < 3; c++)
        plte[3 * i + c] = palette_entry(i, c);
    at += put_chunk(file + at, "PLTE", plte, 768);
  }
  at += put_chunk(file + at, "IDAT", z, (uint32_t)zn);
  at += put_chunk(file + at, "IEND", NULL, 0);
  write_bytes(path, file, at);
  ok = 1;
done:
  free(raw);
  free(z);
  free(file);
  return ok;
}

/* Every valid layout reads (libpng is the judge) to the samples it was built from, and its data
 * one byte short or long is refused before libpng sees it. */
static void test_png_layouts(void) {
  static const int depths[5][6] = {
      {0, 1, 2, 4, 8, 16}, {2, 8, 16}, {3, 1, 2, 4, 8}, {4, 8, 16}, {6, 8, 16}};
  static const int depth_count[5] = {5, 2, 4, 2, 2};
  static const int sizes[][2] = {{1, 1}, {3, 5}, {9, 2}, {37, 23}};
  int layouts = 0;
  for (int t = 0; t < 5; t++) {
    for (int k = 0; k < depth_count[t]; k++) {
      for (int il = 0; il <= 1; il++) {
        for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
          png_spec p = {sizes[s][0], sizes[s][1], depths[t][1 + k], depths[t][0], il};
          char label[96];
          snprintf(label, sizeof label, "type %d depth %d interlace %d %dx%d", p.type, p.depth, il,
                   p.width, p.height);
          const char *path = tmp_path("layout.png");
          CHECK(write_png(path, &p, 0, -1), "%s: building the file failed", label);
          coh_image img = {0};
          CHECK_OK(coh_image_read(path, &img, COH_IMAGE_KEEP_ENCODING));
          int nc = p.type == 3 ? 3 : png_samples(p.type);
          CHECK(img.width == p.width && img.height == p.height && img.channels == nc,
                "%s: got %dx%d c%d", label, img.width, img.height, img.channels);
          if (img.pixels && img.width == p.width && img.height == p.height && img.channels == nc) {
            int bad = 0;
            double max = (double)((1u << p.depth) - 1);
            for (int y = 0; y < p.height; y++)
              for (int x = 0; x < p.width; x++)
                for (int c = 0; c < nc; c++) {
                  double want = p.type == 3 ? palette_entry(png_sample(&p, x, y, 0), c) / 255.0
                                            : png_sample(&p, x, y, c) / max;
                  bad += fabs(img.pixels[((size_t)y * p.width + x) * nc + c] - want) > 1e-6;
                }
            CHECK(bad == 0, "%s: %d samples differ", label, bad);
          }
          coh_image_free(&img);
          CHECK(write_png(tmp_path("layout_short.png"), &p, -1, -1), "unexpected");
          check_refused(tmp_path("layout_short.png"), 0, COH_ERROR_BAD_INPUT, "inflates to");
          CHECK(write_png(tmp_path("layout_long.png"), &p, 1, -1), "unexpected");
          check_refused(tmp_path("layout_long.png"), 0, COH_ERROR_BAD_INPUT, "inflates to more");
          layouts++;
        }
      }
    }
  }
  CHECK(layouts == 120, "%d layouts", layouts);
}

static void test_png_claims(void) {
  /* Valid CRCs everywhere; the header claims far more than the data holds. */
  png_spec huge = {1000000, 1000000, 8, 2, 0};
  png_spec small = {40, 40, 8, 2, 0};
  CHECK(write_png(tmp_path("claims_small.png"), &small, 0, -1), "unexpected");
  size_t n = 0;
  unsigned char *b = read_all(tmp_path("claims_small.png"), &n);
  /* The same 40x40 data under a 10^6 x 10^6 header (IHDR patched, CRC redone). */
  if (b && n > 33) {
    unsigned char ihdr[13];
    memcpy(ihdr, b + 16, 13);
    for (int i = 0; i < 4; i++)
      ihdr[i] = ihdr[4 + i] = (unsigned char)((uint32_t)huge.width >> (24 - 8 * i));
    put_chunk(b + 8, "IHDR", ihdr, 13);
    write_bytes(tmp_path("claims_huge.png"), b, n);
    check_refused(tmp_path("claims_huge.png"), 0, COH_ERROR_BAD_INPUT, "1000000x1000000");
    /* Twice the rows: libpng would allocate, then print "Not enough image data". */
    for (int i = 0; i < 4; i++)
      ihdr[i] = (unsigned char)(40u >> (24 - 8 * i)),
      ihdr[4 + i] = (unsigned char)(80u >> (24 - 8 * i));
    put_chunk(b + 8, "IHDR", ihdr, 13);
    write_bytes(tmp_path("claims_rows.png"), b, n);
    check_refused(tmp_path("claims_rows.png"), 0, COH_ERROR_BAD_INPUT, "implies 9680 bytes");
  } else {
    CHECK(0, "unexpected");
  }
  free(b);
  /* A damaged zlib stream inside a CRC-consistent IDAT: libpng would print its error. */
  CHECK(write_png(tmp_path("claims_zlib.png"), &small, 0, 40), "unexpected");
  check_refused(tmp_path("claims_zlib.png"), 0, COH_ERROR_BAD_INPUT, "zlib");
  /* Sizes over libpng's limits are refused as unsupported rather than printed about. */
  png_spec wide = {1000001, 1, 1, 0, 0};
  CHECK(write_png(tmp_path("claims_limit.png"), &wide, 0, -1), "unexpected");
  check_refused(tmp_path("claims_limit.png"), 0, COH_ERROR_UNSUPPORTED, "limit");
}

/* ---- JPEG and TIFF claims ------------------------------------------------------------------ */

static void test_jpeg_tiff_claims(void) {
  coh_image img = {0};
  CHECK(make_coded(&img, 5, 3, 1, 255), "unexpected");
  CHECK_OK(coh_image_write(tmp_path("claims_src.jpg"), &img, 0));
  CHECK_OK(coh_image_write(tmp_path("claims_src.tif"), &img, 0));
  coh_image_free(&img);
  size_t n = 0;
  /* JPEG: the frame header's size becomes 65000 x 65000 (libjpeg pads a short scan with grey). */
  unsigned char *b = read_all(tmp_path("claims_src.jpg"), &n);
  int patched = 0;
  for (size_t i = 2; b && i + 9 < n && b[i] == 0xff;) {
    int m = b[i + 1];
    if (m == 0xc0 || m == 0xc1 || m == 0xc2) {
      b[i + 5] = b[i + 7] = 65000 >> 8;
      b[i + 6] = b[i + 8] = 65000 & 255;
      patched = 1;
      break;
    }
    i += 2 + ((size_t)b[i + 2] << 8 | b[i + 3]);
  }
  CHECK(patched, "no frame header found");
  if (patched) {
    write_bytes(tmp_path("claims_huge.jpg"), b, n);
    check_refused(tmp_path("claims_huge.jpg"), 0, COH_ERROR_BAD_INPUT, "65000x65000");
  }
  free(b);
  /* TIFF: ImageWidth and ImageLength become 60000 (strips and their sizes unchanged). */
  b = read_all(tmp_path("claims_src.tif"), &n);
  patched = 0;
  if (b && n > 8 && b[0] == 'I' && b[1] == 'I') {
    uint32_t ifd = get_le32(b + 4);
    unsigned entries = ifd + 2 <= n ? (unsigned)(b[ifd] | b[ifd + 1] << 8) : 0;
    for (unsigned e = 0; e < entries && ifd + 2 + 12 * (e + 1) <= n; e++) {
      unsigned char *t = b + ifd + 2 + 12 * e;
      int tag = t[0] | t[1] << 8, type = t[2] | t[3] << 8;
      if (tag != 256 && tag != 257) continue;
      if (type == 3)
        t[8] = 60000 & 255, t[9] = 60000 >> 8;
      else
        put_le32(t + 8, 60000);
      patched++;
    }
  }
  CHECK(patched == 2, "ImageWidth/ImageLength not found");
  if (patched == 2) {
    write_bytes(tmp_path("claims_huge.tif"), b, n);
    check_refused(tmp_path("claims_huge.tif"), 0, COH_ERROR_BAD_INPUT, "60000x60000");
  }
  free(b);
  /* Flat images, as compressible as these writers make them, are not refused. */
  CHECK(coh_image_alloc(&img, 1024, 1024, 3) == COH_SUCCESS, "unexpected");
  for (size_t i = 0; img.pixels && i < (size_t)1024 * 1024 * 3; i++)
    img.pixels[i] = 0.25f;
  const char *flat[] = {"flat.jpg", "flat.tif", "flat.png"};
  for (int i = 0; i < 3; i++) {
    coh_image back = {0};
    CHECK_OK(coh_image_write(tmp_path(flat[i]), &img, 0));
    CHECK_OK(coh_image_read(tmp_path(flat[i]), &back, 0));
    CHECK(back.width == 1024 && back.height == 1024, "%s", flat[i]);
    coh_image_free(&back);
  }
  coh_image_free(&img);
}

/* ---- outputs are synced before they are renamed into place --------------------------------- */

/* The library's fsync calls resolve to this definition (the executable's symbol comes first), so
 * the test can count them (those of regular files: folders are synced too) and make them fail. */
static int fsync_calls, fsync_errno;

int fsync(int fd) {
  struct stat sb;
  if (fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode)) fsync_calls++;
  if (fsync_errno) {
    errno = fsync_errno;
    return -1;
  }
  return (int)syscall(SYS_fsync, fd);
}

static void test_outputs_synced(void) {
  coh_image img = {0}, back = {0};
  CHECK(make_coded(&img, 9, 7, 3, 255), "unexpected");
  /* Written by OpenEXRCore and OpenImageIO by name, then synced by coh_atomic_commit. */
  const char *names[] = {"sync.exr", "sync.png", "sync.tif", "sync.jpg"};
  for (int i = 0; i < 4; i++) {
    fsync_calls = 0;
    CHECK_OK(coh_image_write(tmp_path(names[i]), &img, 0));
    CHECK(fsync_calls >= 1, "%s: written without syncing the file", names[i]);
  }
  /* A failing sync fails the write and leaves the previous output as it was. */
  long before = file_size(tmp_path("sync.png"));
  coh_image other = {0};
  CHECK(make_coded(&other, 31, 17, 3, 255), "unexpected");
  fsync_errno = EIO;
  for (int i = 0; i < 4; i++) {
    CHECK_FAILS_WITH(coh_image_write(tmp_path(names[i]), &other, 0), COH_ERROR_IO);
    CHECK(strstr(coh_last_error(), strerror(EIO)) != NULL, "%s", coh_last_error());
  }
  CHECK_FAILS_WITH(coh_exr_write(tmp_path("sync.exr"), &other, COH_EXR_FLOAT), COH_ERROR_IO);
  fsync_errno = 0;
  CHECK(file_size(tmp_path("sync.png")) == before, "the old output changed");
  CHECK_OK(coh_image_read(tmp_path("sync.png"), &back, 0));
  CHECK(back.width == 9 && back.height == 7, "the old output was replaced: %dx%d", back.width,
        back.height);
  CHECK(count_temporaries() == 0, "%d temporaries left", count_temporaries());
  coh_image_free(&back);
  coh_image_free(&other);
  coh_image_free(&img);
}

/* ---- malformed input and failed writes ----------------------------------------------------- */

static void test_bad_input(void) {
  coh_image img = {0}, out = {0};
  /* A valid EXR, then truncated copies of it. */
  CHECK(make_image(&img, 37, 23, 3), "unexpected");
  const char *good = tmp_path("good.exr");
  CHECK_OK(coh_exr_write(good, &img, COH_EXR_FLOAT));
  long size = file_size(good);
  CHECK(size > 100, "unexpected");
  unsigned char *bytes = malloc((size_t)(size > 0 ? size : 1));
  FILE *fp = fopen(good, "rb");
  CHECK(fp && bytes && fread(bytes, 1, (size_t)size, fp) == (size_t)size, "unexpected");
  if (fp) fclose(fp);
  const long cuts[] = {2, 20, size / 2, size - 7};
  for (size_t i = 0; i < sizeof cuts / sizeof cuts[0] && bytes; i++) {
    write_bytes(tmp_path("cut.exr"), bytes, (size_t)cuts[i]);
    CHECK_FAILS_WITH(coh_exr_read(tmp_path("cut.exr"), &out), COH_ERROR_BAD_INPUT);
    CHECK(out.pixels == NULL, "unexpected");
    CHECK_FAILS_WITH(coh_image_read(tmp_path("cut.exr"), &out, 0), COH_ERROR_BAD_INPUT);
    CHECK(strstr(coh_last_error(), "cut.exr") != NULL, "%s", coh_last_error());
  }
  /* Garbage after the magic number; corrupt pixel data. */
  if (bytes) {
    unsigned char junk[300];
    memcpy(junk, bytes, 8);
    for (size_t i = 8; i < sizeof junk; i++)
      junk[i] = (unsigned char)(i * 37 + 11);
    write_bytes(tmp_path("junk.exr"), junk, sizeof junk);
    CHECK_FAILS_WITH(coh_exr_read(tmp_path("junk.exr"), &out), COH_ERROR_BAD_INPUT);
    for (long i = size - 200; i < size - 8; i++)
      bytes[i] ^= 0x5a;
    write_bytes(tmp_path("flipped.exr"), bytes, (size_t)size);
    coh_status st = coh_exr_read(tmp_path("flipped.exr"), &out);
    CHECK(st == COH_SUCCESS || st == COH_ERROR_BAD_INPUT, "%s", coh_status_name(st));
    coh_image_free(&out);
  }
  free(bytes);

  write_bytes(tmp_path("text.png"), "this is not a picture\n", 22);
  CHECK_FAILS_WITH(coh_image_read(tmp_path("text.png"), &out, 0), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "text.png") != NULL, "%s", coh_last_error());
  write_bytes(tmp_path("text.jpg"), "this is not a picture either\n", 29);
  CHECK_FAILS_WITH(coh_image_read(tmp_path("text.jpg"), &out, 0), COH_ERROR_BAD_INPUT);
  write_bytes(tmp_path("tiny.tif"), "II*", 3);
  CHECK_FAILS_WITH(coh_image_read(tmp_path("tiny.tif"), &out, 0), COH_ERROR_BAD_INPUT);
  write_bytes(tmp_path("empty.png"), "", 0);
  CHECK_FAILS_WITH(coh_image_read(tmp_path("empty.png"), &out, 0), COH_ERROR_BAD_INPUT);
  write_bytes(tmp_path("empty.exr"), "", 0);
  CHECK_FAILS_WITH(coh_exr_read(tmp_path("empty.exr"), &out), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_image_read(tmp_path("empty.exr"), &out, 0), COH_ERROR_BAD_INPUT);
  /* A PNG cut short: header fine, pixels missing. */
  coh_image small = {0};
  CHECK(make_coded(&small, 40, 40, 3, 255), "unexpected");
  CHECK_OK(coh_image_write(tmp_path("whole.png"), &small, 0));
  long psize = file_size(tmp_path("whole.png"));
  unsigned char *png = malloc((size_t)(psize > 0 ? psize : 1));
  fp = fopen(tmp_path("whole.png"), "rb");
  if (fp && png && fread(png, 1, (size_t)psize, fp) == (size_t)psize) {
    write_bytes(tmp_path("cut.png"), png, (size_t)psize / 2);
    CHECK_FAILS_WITH(coh_image_read(tmp_path("cut.png"), &out, 0), COH_ERROR_BAD_INPUT);
    png[psize / 2] ^= 0x10; /* one flipped bit inside the pixel data */
    write_bytes(tmp_path("flipped.png"), png, (size_t)psize);
    CHECK_FAILS_WITH(coh_image_read(tmp_path("flipped.png"), &out, 0), COH_ERROR_BAD_INPUT);
  }
  if (fp) fclose(fp);
  free(png);
  coh_image_free(&small);

  CHECK_FAILS_WITH(coh_image_read(tmp_path("missing.png"), &out, 0), COH_ERROR_IO);
  CHECK(strstr(coh_last_error(), "missing.png") != NULL, "%s", coh_last_error());
  CHECK_FAILS_WITH(coh_exr_read(tmp_path("missing.exr"), &out), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_image_read(tmpdir, &out, 0), COH_ERROR_IO);
  CHECK(out.pixels == NULL && out.width == 0, "unexpected");

  /* Bad arguments. */
  CHECK_FAILS_WITH(coh_image_write(tmp_path("x.bmpx"), &img, 0), COH_ERROR_UNSUPPORTED);
  CHECK_FAILS_WITH(coh_image_write(tmp_path("noext"), &img, 0), COH_ERROR_UNSUPPORTED);
  coh_image bad = img;
  bad.channels = 5;
  CHECK_FAILS_WITH(coh_image_write(tmp_path("x.png"), &bad, 0), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_exr_write(tmp_path("x.exr"), &bad, COH_EXR_HALF),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_exr_write(tmp_path("x.exr"), &img, (coh_exr_pixel)7),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_image_read(NULL, &out, 0), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_image_read(good, &out, 1u << 9), COH_ERROR_INVALID_ARGUMENT);

  /* Failed writes: into a missing folder, and onto a folder (fails at the final rename). Neither
   * may leave a temporary or a partial file behind. */
  const char *names[] = {"a.png", "a.jpg", "a.tif", "a.exr"};
  CHECK(mkdir(tmp_path("folder.png"), 0700) == 0, "unexpected");
  CHECK(mkdir(tmp_path("folder.exr"), 0700) == 0, "unexpected");
  for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
    char p[600];
    snprintf(p, sizeof p, "%s/no/such/dir/%s", tmpdir, names[i]);
    CHECK_FAILS_WITH(coh_image_write(p, &img, 0), COH_ERROR_IO);
  }
  CHECK_FAILS_WITH(coh_exr_write(tmp_path("no-dir/x.exr"), &img, COH_EXR_FLOAT), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_image_write(tmp_path("folder.png"), &img, 0), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_image_write(tmp_path("folder.exr"), &img, 0), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_exr_write(tmp_path("folder.exr"), &img, COH_EXR_HALF), COH_ERROR_IO);
  CHECK(count_temporaries() == 0, "%d temporaries left in %s", count_temporaries(), tmpdir);
  coh_image_free(&img);
}

int main(void) {
  snprintf(tmpdir, sizeof tmpdir, "%s/coh-image-XXXXXX",
           getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(tmpdir)) return check_skip("image", "cannot create a temporary folder");
  test_srgb();
  test_exr_round_trips();
  test_exr_small_chunks();
  test_exr_layouts();
  test_integer_formats();
  test_jpeg();
  test_bad_input();
  test_exr_claims();
  test_exr_flat_compressions();
  test_png_layouts();
  test_png_claims();
  test_jpeg_tiff_claims();
  test_outputs_synced();
  CHECK(count_temporaries() == 0, "temporaries left behind");
  remove_tmpdir();
  return check_finish("image");
}
