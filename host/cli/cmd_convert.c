#include <ctype.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli/cli.h"
#include "core/error.h"

typedef enum file_kind { KIND_NPY, KIND_EXR, KIND_LDR } file_kind;

static int kind_of(const char *path, file_kind *kind) {
  const char *dot = strrchr(path, '.');
  if (!dot) return 0;
  if (!strcasecmp(dot, ".npy"))
    *kind = KIND_NPY;
  else if (!strcasecmp(dot, ".exr"))
    *kind = KIND_EXR;
  else if (!strcasecmp(dot, ".png") || !strcasecmp(dot, ".jpg") || !strcasecmp(dot, ".jpeg") ||
           !strcasecmp(dot, ".tif") || !strcasecmp(dot, ".tiff"))
    *kind = KIND_LDR;
  else
    return 0;
  return 1;
}

static double element(const coh_array *a, size_t i) {
  switch (a->dtype) {
  case COH_DTYPE_F32: return ((const float *)a->data)[i];
  case COH_DTYPE_F64: return ((const double *)a->data)[i];
  case COH_DTYPE_U8: return ((const unsigned char *)a->data)[i] / 255.0; /* 8-bit codes */
  case COH_DTYPE_I32: return ((const int *)a->data)[i];
  default: return 0; /* the other dtypes are converted to float64 on reading */
  }
  return 0;
}

/* --slice AXIS=K of a volume (nz, ny, nx) or (nz, ny, nx, C) into a float32 array. */
static coh_status slice_volume(const coh_array *v, const char *spec, coh_array *out) {
  char axis = (char)tolower((unsigned char)spec[0]);
  long k = -1;
  if ((axis != 'x' && axis != 'y' && axis != 'z') || spec[1] != '=' ||
      !cli_integer(spec + 2, 0, LONG_MAX, &k))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--slice '%s': expected z=K, y=K or x=K", spec);
  if (v->ndim != 3 && v->ndim != 4)
    return coh_fail(
        COH_ERROR_BAD_INPUT,
        "--slice needs a volume of shape (nz, ny, nx) or (nz, ny, nx, C); this array has rank %d",
        v->ndim);
  size_t nz = v->shape[0], ny = v->shape[1], nx = v->shape[2], nc = v->ndim == 4 ? v->shape[3] : 1;
  size_t extent = axis == 'z' ? nz : axis == 'y' ? ny : nx;
  if (k < 0 || (size_t)k >= extent)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--slice %c=%ld is outside 0..%zu", axis, k,
                    extent - 1);
  size_t rows = axis == 'z' ? ny : nz, cols = axis == 'x' ? ny : nx;
  size_t shape[3] = {rows, cols, nc};
  coh_status st = coh_array_alloc(out, COH_DTYPE_F32, nc > 1 ? 3 : 2, shape);
  if (st != COH_SUCCESS) return st;
  float *dst = out->data;
  for (size_t r = 0; r < rows; r++)
    for (size_t c = 0; c < cols; c++) {
      size_t z = axis == 'z' ? (size_t)k : r, y = axis == 'y' ? (size_t)k : axis == 'z' ? r : c;
      size_t x = axis == 'x' ? (size_t)k : c;
      for (size_t ch = 0; ch < nc; ch++)
        dst[(r * cols + c) * nc + ch] = (float)element(v, ((z * ny + y) * nx + x) * nc + ch);
    }
  return COH_SUCCESS;
}

/* An array of shape (H, W) or (H, W, C<=4) as an image. */
static coh_status array_to_image(const coh_array *a, coh_image *img) {
  size_t channels = a->ndim == 3 ? a->shape[2] : 1;
  if (a->ndim != 2 && !(a->ndim == 3 && channels >= 1 && channels <= 4))
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "an image needs an array of shape (H, W) or (H, W, C) with C <= 4; for a "
                    "volume give --slice z=K");
  if (a->shape[0] > 1 << 20 || a->shape[1] > 1 << 20)
    return coh_fail(COH_ERROR_BAD_INPUT, "array of %zu x %zu is too large for an image",
                    a->shape[0], a->shape[1]);
  coh_status st = coh_image_alloc(img, (int)a->shape[1], (int)a->shape[0], (int)channels);
  if (st != COH_SUCCESS) return st;
  size_t n = coh_array_count(a);
  for (size_t i = 0; i < n; i++)
    img->pixels[i] = (float)element(a, i);
  return COH_SUCCESS;
}

static coh_status image_to_array(const coh_image *img, coh_array *a) {
  size_t shape[3] = {(size_t)img->height, (size_t)img->width, (size_t)img->channels};
  coh_status st = coh_array_alloc(a, COH_DTYPE_F32, img->channels > 1 ? 3 : 2, shape);
  if (st == COH_SUCCESS) memcpy(a->data, img->pixels, coh_array_count(a) * sizeof(float));
  return st;
}

/* Scales colour by 2^stops; a finite value that the scale takes past `limit` (the largest value the
 * output holds: float's, or half's for a half EXR) is refused rather than written as inf. */
static coh_status apply_exposure(coh_image *img, double stops, double limit) {
  const double scale = pow(2.0, stops);
  if (!(scale > 0.0 && isfinite(scale)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--exposure %g: 2^%g is not a usable scale", stops,
                    stops);
  const int colour = img->channels == 2 || img->channels == 4 ? img->channels - 1 : img->channels;
  const size_t n = (size_t)img->width * (size_t)img->height;
  for (size_t p = 0; p < n; p++)
    for (int c = 0; c < colour; c++) {
      float *v = &img->pixels[p * (size_t)img->channels + (size_t)c];
      const double scaled = *v * scale;
      if (isfinite(*v) && !(fabs(scaled) <= limit))
        return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                        "--exposure %g: pixel (%zu, %zu) channel %d becomes %g, beyond the "
                        "output's largest value %g%s",
                        stops, p % (size_t)img->width, p / (size_t)img->width, c, scaled, limit,
                        limit < FLT_MAX ? " (half EXR; --float holds more)" : "");
      *v = (float)scaled;
    }
  return COH_SUCCESS;
}

/* 8-bit and 16-bit images have no code for NaN or inf: name the first rather than write 0. */
static coh_status require_finite(const coh_image *img, const char *in, const char *out) {
  const size_t n = (size_t)img->width * (size_t)img->height * (size_t)img->channels;
  for (size_t i = 0; i < n; i++)
    if (!isfinite(img->pixels[i])) {
      const size_t p = i / (size_t)img->channels;
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "'%s': pixel (%zu, %zu) channel %zu is %g, which '%s' cannot hold (write "
                      ".exr or .npy)",
                      in, p % (size_t)img->width, p / (size_t)img->width, i % (size_t)img->channels,
                      img->pixels[i], out);
    }
  return COH_SUCCESS;
}

typedef struct convert_args {
  const char *in, *out, *slice, *exposure;
  int no_srgb, exr_float;
} convert_args;

static coh_status convert(const convert_args *args) {
  file_kind in_kind, out_kind;
  if (!kind_of(args->in, &in_kind))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "'%s': unknown file type (use .npy, .exr, .png, .jpg, .tif)", args->in);
  if (!kind_of(args->out, &out_kind))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "'%s': unknown file type (use .npy, .exr, .png, .jpg, .tif)", args->out);
  double stops = 0;
  if (args->exposure) {
    if (!cli_numbers(args->exposure, ',', &stops, 1, 0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--exposure '%s' is not a number of stops",
                      args->exposure);
  }
  if (args->slice && in_kind != KIND_NPY)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--slice applies to .npy volumes, not to '%s'",
                    args->in);
  unsigned flags = args->no_srgb ? COH_IMAGE_KEEP_ENCODING : 0;
  coh_array array = {0}, sliced = {0};
  coh_image img = {0};
  coh_status st = COH_SUCCESS;
  int u8_codes = 0;
  if (in_kind == KIND_NPY) {
    COH_TRY(st, coh_npy_read(args->in, &array));
    u8_codes = array.dtype == COH_DTYPE_U8;
    if (!u8_codes && array.dtype != COH_DTYPE_F32 && !(out_kind == KIND_NPY && !args->exposure)) {
      COH_TRY(st, coh_array_convert(&array, COH_DTYPE_F64, &sliced)); /* bool, int16, float16.. */
      coh_array_free(&array);
      array = sliced;
      sliced = (coh_array){0};
    }
    if (args->slice) {
      COH_TRY(st, slice_volume(&array, args->slice, &sliced));
      coh_array_free(&array);
      array = sliced;
      sliced = (coh_array){0};
    }
    if (out_kind == KIND_NPY && !args->exposure) {
      COH_TRY(st, coh_npy_write(args->out, &array));
      goto cleanup;
    }
    COH_TRY(st, array_to_image(&array, &img));
    coh_array_free(&array);
  } else {
    COH_TRY(st, coh_image_read(args->in, &img, flags));
  }
  if (args->exposure) {
    const int half = out_kind == KIND_EXR && !args->exr_float;
    COH_TRY(st, apply_exposure(&img, stops, half ? 65504.0 : FLT_MAX));
  }
  if (out_kind == KIND_LDR) COH_TRY(st, require_finite(&img, args->in, args->out));
  if (out_kind == KIND_NPY) {
    COH_TRY(st, image_to_array(&img, &array));
    COH_TRY(st, coh_npy_write(args->out, &array));
  } else if (out_kind == KIND_EXR) {
    COH_TRY(st, coh_exr_write(args->out, &img, args->exr_float ? COH_EXR_FLOAT : COH_EXR_HALF));
  } else {
    /* uint8 arrays hold 8-bit codes already: write them back without an sRGB encode. */
    COH_TRY(st, coh_image_write(args->out, &img, flags | (u8_codes ? COH_IMAGE_KEEP_ENCODING : 0)));
  }
cleanup:
  coh_array_free(&array);
  coh_array_free(&sliced);
  coh_image_free(&img);
  return st;
}

int cmd_convert(int argc, char **argv) {
  convert_args args = {0};
  const cli_option options[] = {
      {"slice", "AXIS=K", &args.slice, NULL,
       "a slice of a .npy volume (nz, ny, nx[, C]): z=K, y=K or x=K"},
      {"exposure", "E", &args.exposure, NULL, "scale colour by 2^E before writing (HDR to 8-bit)"},
      {"no-srgb", NULL, NULL, &args.no_srgb,
       "no sRGB decode on reading 8-bit files or encode on writing them"},
      {"float", NULL, NULL, &args.exr_float, "write EXR as 32-bit float (default: half)"},
      {0}};
  const cli_command cmd = {
      "convert",
      "IN OUT [--slice z=K] [--exposure E] [--no-srgb] [--float]",
      "Convert between .npy arrays, EXR and PNG/JPEG/TIFF images; the type follows the extension.",
      "Arrays: an image is (H, W) or (H, W, C) with C = 1..4, rows top to bottom; a volume is\n"
      "(nz, ny, nx) or (nz, ny, nx, C), x fastest, and needs --slice to become an image.\n"
      "Images are read to linear float (8-bit sRGB decoded); PNG/JPEG are written 8-bit sRGB,\n"
      "TIFF 16-bit, EXR half. uint8 arrays are taken as 8-bit codes (value/255): written back as\n"
      "the same codes to PNG/JPEG/TIFF, and as float32 value/255 to .npy and EXR.\n"
      "Outputs appear only when complete (written to a temporary file, then renamed).",
      options,
      2,
      2};
  const char *pos[2];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  args.in = pos[0];
  args.out = pos[1];
  int st = convert(&args);
  if (st != COH_SUCCESS) return cli_report("convert", st);
  return 0;
}
