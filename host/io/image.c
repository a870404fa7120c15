/* Images: the policy on top of the OpenImageIO shim (image_oiio.cpp) and the EXR module.
 *
 * Reading: OpenEXR files (by their magic number, or a .exr name) go to coh_exr_read, so that EXR
 * channel mapping and errors are the same whichever entry point is used; everything else goes
 * through OpenImageIO. Integer files of up to 16 bits are taken to be sRGB-encoded and decoded
 * to linear (alpha excepted) unless COH_IMAGE_KEEP_ENCODING is given or OpenImageIO reports a
 * linear colour space; a "GammaX" colour space is decoded with that power instead. Channels are
 * positional, as in exr.h: 1 = Y, 2 = Y,A, 3 = R,G,B, 4 = R,G,B,A.
 *
 * A header's size is checked against its file before the image is allocated: a PNG's whole data
 * (check_png), a JPEG's or TIFF's pixel count against what its size can hold (max_pixels), an
 * EXR's chunks in exr.c. Claims beyond that are COH_ERROR_BAD_INPUT naming both sizes.
 *
 * Writing, by extension (case-insensitive): png/jpg/jpeg 8-bit and tif/tiff 16-bit, sRGB-encoded
 * (unless KEEP_ENCODING) and clamped to [0,1], alpha stored straight; exr half. JPEG drops alpha.
 * OpenImageIO encodes into memory and the bytes are written here to a temporary beside the
 * target, renamed into place only after the size on disk, the fsync and (PNG) the whole file read
 * back (check_png) or (JPEG) its start and end markers are found right. OpenImageIO (a module
 * loaded on first use, image_module.h) is not loaded for EXR. */
#include "coh/image.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <zlib.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "atomic_file.h"
#include "image_module.h"
#include "coh/exr.h"

/* ---- transfer functions -------------------------------------------------------------------- */

/* IEC 61966-2-1. Computed in double so that 8- and 16-bit codes survive decode + encode. */
float coh_srgb_to_linear(float v) {
  double x = v;
  return (float)(x <= 0.04045 ? x / 12.92 : pow((x + 0.055) / 1.055, 2.4));
}

float coh_linear_to_srgb(float v) {
  double x = v;
  return (float)(x <= 0.0031308 ? x * 12.92 : 1.055 * pow(x, 1.0 / 2.4) - 0.055);
}

/* ---- helpers ------------------------------------------------------------------------------- */

#define KNOWN_FLAGS (COH_IMAGE_KEEP_ENCODING | COH_IMAGE_AS_GREY | COH_IMAGE_AS_RGB)

static const char *extension(const char *path) {
  const char *slash = strrchr(path, '/');
  const char *base = slash ? slash + 1 : path;
  const char *dot = strrchr(base, '.');
  return dot && dot != base ? dot + 1 : "";
}

static int is_alpha(int channels, int c) {
  return (channels == 2 || channels == 4) && c == channels - 1;
}

static int has_valid_shape(const coh_image *img) {
  return img && img->pixels && img->width > 0 && img->height > 0 && img->channels >= 1 &&
         img->channels <= 4;
}

typedef enum file_kind { KIND_OTHER, KIND_EXR, KIND_PNG, KIND_JPEG } file_kind;

/* Opens the file once to give missing or unreadable files a clear COH_ERROR_IO, and looks at the
 * magic number so that an EXR is recognised whatever it is called. */
static coh_status sniff(const char *path, file_kind *kind, uint64_t *size) {
  struct stat sb;
  if (stat(path, &sb) != 0)
    return coh_fail(COH_ERROR_IO, "reading image '%s': %s", path, strerror(errno));
  if (S_ISDIR(sb.st_mode)) return coh_fail(COH_ERROR_IO, "reading image '%s': is a folder", path);
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "reading image '%s': %s", path, strerror(errno));
  unsigned char magic[4] = {0};
  size_t got = fread(magic, 1, sizeof magic, fp);
  int err = ferror(fp) ? errno : 0;
  fclose(fp);
  if (err) return coh_fail(COH_ERROR_IO, "reading image '%s': %s", path, strerror(err));
  /* Also spares OpenImageIO's format probes, which read uninitialised bytes on empty files. */
  if (got == 0) return coh_fail(COH_ERROR_BAD_INPUT, "reading image '%s': the file is empty", path);
  static const unsigned char exr_magic[4] = {0x76, 0x2f, 0x31, 0x01};
  static const unsigned char png_magic[4] = {0x89, 'P', 'N', 'G'};
  *kind = KIND_OTHER;
  *size = (uint64_t)sb.st_size;
  if ((got == 4 && !memcmp(magic, exr_magic, 4)) || !strcasecmp(extension(path), "exr"))
    *kind = KIND_EXR;
  else if (got == 4 && !memcmp(magic, png_magic, 4))
    *kind = KIND_PNG;
  else if (got >= 3 && magic[0] == 0xff && magic[1] == 0xd8 && magic[2] == 0xff)
    *kind = KIND_JPEG;
  return COH_SUCCESS;
}

/* ---- PNG pre-check -------------------------------------------------------------------------- */

/* OpenImageIO 2.4's PNG reader leaves libpng's default error handler in place, which prints
 * ("libpng error: ...") on truncated or damaged files, and the image is allocated from the IHDR
 * before any pixel data is read. So the whole file is checked first: the chunk structure, every
 * CRC, the IHDR fields, and the IDAT data, inflated here (counting the bytes, keeping none) to
 * exactly the size the IHDR implies. A file that fails any of these is COH_ERROR_BAD_INPUT (a size
 * over libpng's limits COH_ERROR_UNSUPPORTED) and never reaches libpng, so a header claiming more
 * pixels than its data holds allocates nothing. A good file is inflated twice: the check took 13%
 * of coh_image_read's time on a 2048x2048 RGB PNG (inflation only; no unfiltering or conversion).
 */

typedef struct png_scan {
  uint32_t width, height;
  int color_type;
  uint64_t expected; /* bytes the IDAT data must inflate to */
  uint64_t inflated; /* bytes it has inflated to so far */
  z_stream zs;
  int zs_ready, stream_end, seen_plte, seen_idat, after_idat;
  int unsupported; /* the problem is a limit of libpng's, not damage */
  char problem[256];
} png_scan;

/* PNG_USER_WIDTH_MAX and PNG_USER_HEIGHT_MAX in libpng 1.6's default build. */
#define PNG_SIZE_LIMIT 1000000

/* Filtered bytes of a (sub)image: one filter byte and the packed samples per row. Sizes are at most
 * PNG_SIZE_LIMIT and pixels 64 bits here, so this stays below 2^43. */
static uint64_t png_image_bytes(uint64_t w, uint64_t h, int bits_per_pixel) {
  if (w == 0 || h == 0) return 0;
  return h * (1 + (w * (uint64_t)bits_per_pixel + 7) / 8);
}

static int set_problem(png_scan *scan, const char *fmt, ...) COH_PRINTF(2, 3);
static int set_problem(png_scan *scan, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(scan->problem, sizeof scan->problem, fmt, ap);
  va_end(ap);
  return 0;
}

/* Returns 0 (with scan->problem set) for an IHDR that libpng would refuse. */
static int parse_ihdr(png_scan *scan, const unsigned char d[13]) {
  scan->width = (uint32_t)d[0] << 24 | (uint32_t)d[1] << 16 | (uint32_t)d[2] << 8 | d[3];
  scan->height = (uint32_t)d[4] << 24 | (uint32_t)d[5] << 16 | (uint32_t)d[6] << 8 | d[7];
  int depth = d[8], type = d[9], interlace = d[12];
  scan->color_type = type;
  if (scan->width == 0 || scan->height == 0 || scan->width > 0x7fffffffu ||
      scan->height > 0x7fffffffu)
    return set_problem(scan, "PNG size %" PRIu32 "x%" PRIu32 " is invalid", scan->width,
                       scan->height);
  /* Samples per pixel by colour type, and the bit depths each allows (PNG spec, table 11.1). */
  int samples = type == 0 ? 1 : type == 2 ? 3 : type == 3 ? 1 : type == 4 ? 2 : type == 6 ? 4 : 0;
  int depth_ok = type == 0   ? (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)
                 : type == 3 ? (depth == 1 || depth == 2 || depth == 4 || depth == 8)
                             : (depth == 8 || depth == 16);
  if (samples == 0 || !depth_ok)
    return set_problem(scan, "PNG colour type %d with bit depth %d is invalid", type, depth);
  if (d[10] != 0 || d[11] != 0 || interlace > 1)
    return set_problem(scan, "PNG compression, filter or interlace method is invalid");
  /* libpng refuses (and prints) sizes over its default user limits, which OpenImageIO 2.4 keeps. */
  if (scan->width > PNG_SIZE_LIMIT || scan->height > PNG_SIZE_LIMIT) {
    scan->unsupported = 1;
    return set_problem(scan, "PNG size %" PRIu32 "x%" PRIu32 " exceeds libpng's limit of %d",
                       scan->width, scan->height, PNG_SIZE_LIMIT);
  }
  int bpp = samples * depth;
  if (!interlace) {
    scan->expected = png_image_bytes(scan->width, scan->height, bpp);
  } else {
    /* Adam7: seven sub-images; an empty one has no rows and no filter bytes. */
    static const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1};
    static const int dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
    scan->expected = 0;
    for (int p = 0; p < 7; p++) {
      uint64_t pw = scan->width > (uint32_t)x0[p] ? (scan->width - x0[p] + dx[p] - 1) / dx[p] : 0;
      uint64_t ph = scan->height > (uint32_t)y0[p] ? (scan->height - y0[p] + dy[p] - 1) / dy[p] : 0;
      scan->expected += png_image_bytes(pw, ph, bpp);
    }
  }
  return 1;
}

/* Inflates a piece of IDAT data, counting the output. Returns 0 (with scan->problem) on damage. */
static int inflate_idat(png_scan *scan, const unsigned char *data, size_t n) {
  unsigned char sink[16384];
  if (!scan->zs_ready) {
    memset(&scan->zs, 0, sizeof scan->zs);
    if (inflateInit(&scan->zs) != Z_OK)
      return set_problem(scan, "cannot start zlib to check the PNG image data");
    scan->zs_ready = 1;
  }
  if (scan->stream_end) return 1; /* libpng ignores what follows the stream; so do we */
  scan->zs.next_in = (unsigned char *)data;
  scan->zs.avail_in = (uInt)n;
  while (scan->zs.avail_in > 0 && !scan->stream_end) {
    scan->zs.next_out = sink;
    scan->zs.avail_out = sizeof sink;
    int rc = inflate(&scan->zs, Z_NO_FLUSH);
    scan->inflated += sizeof sink - scan->zs.avail_out;
    if (rc == Z_STREAM_END)
      scan->stream_end = 1;
    else if (rc != Z_OK)
      return set_problem(scan, "damaged PNG image data (zlib: %s)",
                         scan->zs.msg ? scan->zs.msg : "invalid stream");
    if (scan->inflated > scan->expected)
      return set_problem(scan,
                         "the %" PRIu32 "x%" PRIu32 " PNG header implies %" PRIu64
                         " bytes of image data, but the IDAT data inflates to more",
                         scan->width, scan->height, scan->expected);
  }
  return 1;
}

/* Chunk rules libpng enforces by printing an error. Returns 0 (with scan->problem) to refuse. */
static int check_chunk_order(png_scan *scan, const unsigned char type[4], uint32_t len) {
  int idat = !memcmp(type, "IDAT", 4);
  if (idat && scan->after_idat)
    return set_problem(scan, "damaged PNG (IDAT chunks are not consecutive)");
  if (!idat && scan->seen_idat) scan->after_idat = 1;
  if (idat && scan->color_type == 3 && !scan->seen_plte)
    return set_problem(scan, "damaged PNG (palette image without a PLTE chunk before IDAT)");
  if (!memcmp(type, "PLTE", 4)) {
    if (scan->color_type == 3 && (len == 0 || len % 3 != 0 || len > 3 * 256))
      return set_problem(scan, "damaged PNG (PLTE chunk of %" PRIu32 " bytes)", len);
    scan->seen_plte = 1;
  }
  if (idat) scan->seen_idat = 1;
  return 1;
}

static coh_status check_png(const char *path) {
  static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  uint32_t table[256];
  for (uint32_t n = 0; n < 256; n++) {
    uint32_t c = n;
    for (int k = 0; k < 8; k++)
      c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  coh_status st = COH_SUCCESS;
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "reading image '%s': %s", path, strerror(errno));
  unsigned char head[8], buf[65536];
  const char *problem = NULL;
  png_scan scan;
  memset(&scan, 0, sizeof scan);
  long chunks = 0;
  if (fread(head, 1, 8, fp) != 8 || memcmp(head, signature, 8) != 0) {
    problem = "bad PNG signature";
    goto cleanup;
  }
  for (;;) {
    if (fread(head, 1, 8, fp) != 8) {
      problem = "truncated PNG (no IEND chunk)";
      goto cleanup;
    }
    uint32_t len =
        (uint32_t)head[0] << 24 | (uint32_t)head[1] << 16 | (uint32_t)head[2] << 8 | head[3];
    if (len > 0x7fffffffu) {
      problem = "corrupt PNG chunk length";
      goto cleanup;
    }
    int ihdr = chunks++ == 0;
    if (ihdr && (memcmp(head + 4, "IHDR", 4) != 0 || len != 13)) {
      problem = "PNG does not start with an IHDR chunk";
      goto cleanup;
    }
    if (!ihdr && !check_chunk_order(&scan, head + 4, len)) {
      problem = scan.problem;
      goto cleanup;
    }
    int idat = !memcmp(head + 4, "IDAT", 4);
    uint32_t crc = 0xffffffffu;
    for (int i = 4; i < 8; i++)
      crc = table[(crc ^ head[i]) & 0xff] ^ (crc >> 8);
    for (uint32_t left = len; left > 0;) {
      size_t want = left < sizeof buf ? left : sizeof buf;
      if (fread(buf, 1, want, fp) != want) {
        problem = "truncated PNG";
        goto cleanup;
      }
      for (size_t i = 0; i < want; i++)
        crc = table[(crc ^ buf[i]) & 0xff] ^ (crc >> 8);
      /* IHDR is 13 bytes, so it arrives in one piece. The data is inflated before its CRC is
       * known; a damaged chunk is refused either way. */
      if ((ihdr && !parse_ihdr(&scan, buf)) || (idat && !inflate_idat(&scan, buf, want))) {
        problem = scan.problem;
        goto cleanup;
      }
      left -= (uint32_t)want;
    }
    unsigned char tail[4];
    if (fread(tail, 1, 4, fp) != 4) {
      problem = "truncated PNG";
      goto cleanup;
    }
    crc ^= 0xffffffffu;
    uint32_t stored =
        (uint32_t)tail[0] << 24 | (uint32_t)tail[1] << 16 | (uint32_t)tail[2] << 8 | tail[3];
    if (crc != stored) {
      problem = "damaged PNG (chunk CRC mismatch)";
      goto cleanup;
    }
    if (!memcmp(head + 4, "IEND", 4)) break;
  }
  if (!scan.seen_idat) {
    problem = "PNG has no image data (no IDAT chunk)";
  } else if (!scan.stream_end || scan.inflated != scan.expected) {
    set_problem(&scan,
                "the %" PRIu32 "x%" PRIu32 " PNG header implies %" PRIu64
                " bytes of image data, but the IDAT data inflates to %s%" PRIu64,
                scan.width, scan.height, scan.expected, scan.stream_end ? "" : "a truncated ",
                scan.inflated);
    problem = scan.problem;
  }

cleanup:
  if (ferror(fp))
    st = coh_fail(COH_ERROR_IO, "reading image '%s': %s", path, strerror(errno));
  else if (problem)
    st = coh_fail(scan.unsupported ? COH_ERROR_UNSUPPORTED : COH_ERROR_BAD_INPUT,
                  "reading image '%s': %s", path, problem);
  if (scan.zs_ready) inflateEnd(&scan.zs);
  fclose(fp);
  return st;
}

/* Does OpenImageIO's colour-space name say the samples are already linear? */
static int says_linear(const char *cs) {
  if (!strncasecmp(cs, "lin_", 4) || !strcasecmp(cs, "ACEScg") || !strcasecmp(cs, "ACES2065-1"))
    return 1;
  for (const char *p = cs; *p; p++)
    if (!strncasecmp(p, "linear", 6)) return 1;
  return 0;
}

/* Decodes the colour channels (not alpha) of an integer image to linear. */
static void decode_to_linear(coh_image *img, const char *color_space) {
  double gamma = 0; /* 0: sRGB */
  if (!strncasecmp(color_space, "Gamma", 5)) {
    char *end = NULL;
    double g = strtod(color_space + 5, &end);
    if (end != color_space + 5 && g > 0) gamma = g;
  }
  if (gamma > 0 && fabs(gamma - 1.0) < 1e-6) return;
  int nc = img->channels;
  size_t n = (size_t)img->width * (size_t)img->height;
  for (size_t i = 0; i < n; i++) {
    float *p = img->pixels + i * (size_t)nc;
    for (int c = 0; c < nc; c++) {
      if (is_alpha(nc, c)) continue;
      p[c] = gamma > 0 ? (float)pow(p[c] > 0 ? p[c] : 0.0, gamma) : coh_srgb_to_linear(p[c]);
    }
  }
}

/* AS_GREY (Rec.709 luminance, alpha dropped) and AS_RGB (grey replicated, alpha dropped). */
static coh_status convert_channels(coh_image *img, unsigned flags) {
  int nc = img->channels;
  int target = (flags & COH_IMAGE_AS_GREY) ? 1 : (flags & COH_IMAGE_AS_RGB) ? 3 : nc;
  if (target == nc) return COH_SUCCESS;
  coh_image dst;
  coh_status st = (coh_status)coh_image_alloc(&dst, img->width, img->height, target);
  if (st != COH_SUCCESS) return st;
  size_t n = (size_t)img->width * (size_t)img->height;
  for (size_t i = 0; i < n; i++) {
    const float *s = img->pixels + i * (size_t)nc;
    float *d = dst.pixels + i * (size_t)target;
    if (target == 1) {
      d[0] = nc >= 3 ? 0.2126f * s[0] + 0.7152f * s[1] + 0.0722f * s[2] : s[0];
    } else {
      d[0] = s[0];
      d[1] = nc >= 3 ? s[1] : s[0];
      d[2] = nc >= 3 ? s[2] : s[0];
    }
  }
  coh_image_free(img);
  *img = dst;
  return COH_SUCCESS;
}

/* ---- reading ------------------------------------------------------------------------------- */

/* ---- sizes a file cannot hold (JPEG, TIFF) ------------------------------------------------- */

/* The frame (SOFn) marker of a JPEG, or 0 when none comes before the first scan. */
static int jpeg_frame_marker(const char *path) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return 0;
  int marker = 0;
  if (fgetc(fp) != 0xff || fgetc(fp) != 0xd8) goto done;
  for (;;) {
    int c = fgetc(fp);
    if (c != 0xff) goto done;
    while (c == 0xff) /* fill bytes */
      c = fgetc(fp);
    if (c == EOF || c == 0xda || c == 0xd9) goto done;   /* scan or end: no frame header */
    if (c == 0x01 || (c >= 0xd0 && c <= 0xd7)) continue; /* markers without a length */
    int hi = fgetc(fp), lo = fgetc(fp);
    if (hi == EOF || lo == EOF || (hi << 8 | lo) < 2) goto done;
    if (c >= 0xc0 && c <= 0xcf && c != 0xc4 && c != 0xc8 && c != 0xcc) {
      marker = c;
      goto done;
    }
    if (fseek(fp, (hi << 8 | lo) - 2, SEEK_CUR) != 0) goto done;
  }
done:
  fclose(fp);
  return marker;
}

/* Whether a JPEG's scan data reaches its end-of-image marker. libjpeg fills what a truncated file
 * lacks with grey and only warns, so a cut file would read as a whole image. Inside entropy-coded
 * data 0xFF is followed by 0x00 or a restart marker only, so the first FF D9 after the first scan
 * header is the end of the image (a thumbnail's own EOI sits before it, in APP1). */
static int jpeg_reaches_end(const char *path) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return 1; /* the reader reports what it cannot open */
  int found = 1;     /* files that are not JPEG structure are left to the decoder's checks */
  if (fgetc(fp) != 0xff || fgetc(fp) != 0xd8) goto done;
  for (;;) {
    int c = fgetc(fp);
    if (c != 0xff) goto done;
    while (c == 0xff)
      c = fgetc(fp);
    if (c == EOF) {
      found = 0;
      goto done;
    }
    if (c == 0xd9) goto done;
    if (c == 0x01 || (c >= 0xd0 && c <= 0xd7)) continue;
    int hi = fgetc(fp), lo = fgetc(fp);
    if (hi == EOF || lo == EOF || (hi << 8 | lo) < 2 || fseek(fp, (hi << 8 | lo) - 2, SEEK_CUR)) {
      found = 0;
      goto done;
    }
    if (c == 0xda) break; /* the first scan's data follows */
  }
  found = 0;
  for (int prev = 0, c; !found && (c = fgetc(fp)) != EOF; prev = c)
    found = prev == 0xff && c == 0xd9;
done:
  fclose(fp);
  return found;
}

/* The most pixels a valid file of this size can hold, from the fewest bits it spends per pixel; 0
 * where no bound is claimed. *codec names what the bound rests on.
 *   JPEG, Huffman-coded (SOF0-SOF3): every 8x8 block of the most finely sampled component costs at
 *     least one bit (a >= 1-bit DC code in a progressive first scan, two codes in a sequential
 *     one): 512 pixels per byte. Arithmetic-coded frames can go below a bit a block: no bound.
 *   TIFF: at least one bit per pixel once decoded, times the codec's expansion limit: none 1,
 *     PackBits 64 (a 2-byte run record gives at most 128 bytes), Deflate 1032 (258 bytes per 2-bit
 *     match), LZW 4551 (a code of >= 9 bits yields at most one string of libtiff's 5119-entry
 *     table). JPEG-in-TIFF, CCITT, LZMA, ZSTD and the rest: no bound.
 * Other formats: no bound. */
static uint64_t max_pixels(const char *path, file_kind kind, const coh_oiio_info *info,
                           uint64_t file_size, const char **codec) {
  if (kind == KIND_JPEG) {
    int sof = jpeg_frame_marker(path);
    *codec = "Huffman-coded JPEG";
    return sof >= 0xc0 && sof <= 0xc3 ? 512 * file_size : 0;
  }
  if (strcmp(info->format_name, "tiff") != 0) return 0;
  uint64_t ratio = 0;
  switch (info->tiff_compression) {
  case 1: ratio = 1, *codec = "uncompressed TIFF"; break;
  case 32773: ratio = 64, *codec = "PackBits TIFF"; break;
  case 8:
  case 32946: ratio = 1032, *codec = "Deflate TIFF"; break;
  case 5: ratio = 4551, *codec = "LZW TIFF"; break;
  default: return 0;
  }
  return 8 * ratio * file_size;
}

static coh_status read_with_oiio(const char *path, file_kind kind, uint64_t file_size,
                                 coh_image *img, unsigned flags) {
  coh_status st = COH_SUCCESS;
  coh_oiio_input *in = NULL;
  coh_oiio_info info;
  char err[1024] = "";
  const coh_oiio_api *oiio = NULL;
  st = coh_oiio_module(&oiio);
  if (st != COH_SUCCESS) return coh_fail_context(st, "reading image '%s'", path);
  int rc = oiio->open(path, &in, &info, err, sizeof err);
  if (rc != COH_OIIO_OK) {
    /* The file exists and is readable (sniff checked), so a refusal means the content. */
    st = coh_fail(rc == COH_OIIO_NO_MEMORY ? COH_ERROR_OUT_OF_MEMORY : COH_ERROR_BAD_INPUT,
                  "reading image '%s': not a readable image: %s", path, err);
    goto cleanup;
  }
  /* OpenImageIO has dozens of readers and tries them all on an unknown content (found by
   * fuzz/fuzz_image: its camera-RAW reader took a damaged file for an 8 GB image); the engine
   * takes these three (EXR goes through OpenEXR). */
  if (strcmp(info.format_name, "png") != 0 && strcmp(info.format_name, "jpeg") != 0 &&
      strcmp(info.format_name, "tiff") != 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "reading image '%s': OpenImageIO reads it as '%s'; images are PNG, JPEG, TIFF or "
                  "EXR",
                  path, info.format_name);
    goto cleanup;
  }
  if (info.depth > 1) {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "reading image '%s': volume images are not supported",
                  path);
    goto cleanup;
  }
  if (info.channels < 1 || info.channels > 4) {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "reading image '%s': %d channels; 1-4 are supported", path,
                  info.channels);
    goto cleanup;
  }
  if (info.width <= 0 || info.height <= 0) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "reading image '%s': empty image (%dx%d)", path, info.width,
                  info.height);
    goto cleanup;
  }
  const char *codec = "";
  uint64_t most = max_pixels(path, kind, &info, file_size, &codec);
  uint64_t pixels = (uint64_t)info.width * (uint64_t)info.height;
  if (most > 0 && pixels > most) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "reading image '%s': the header claims %dx%d pixels, but a %" PRIu64
                  "-byte %s holds at most %" PRIu64,
                  path, info.width, info.height, file_size, codec, most);
    goto cleanup;
  }
  if (kind == KIND_JPEG && !jpeg_reaches_end(path)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "reading image '%s': truncated JPEG (its %dx%d scan data end before the "
                  "end-of-image marker, after %" PRIu64 " bytes)",
                  path, info.width, info.height, file_size);
    goto cleanup;
  }
  COH_TRY(st, coh_image_alloc(img, info.width, info.height, info.channels));
  rc = oiio->read(in, img->pixels, err, sizeof err);
  if (rc != COH_OIIO_OK) {
    st = coh_fail(rc == COH_OIIO_NO_MEMORY ? COH_ERROR_OUT_OF_MEMORY : COH_ERROR_BAD_INPUT,
                  "reading image '%s': decoding %s pixels failed: %s", path, info.format_name, err);
    goto cleanup;
  }
  if (!(flags & COH_IMAGE_KEEP_ENCODING) && !info.is_float && info.bits <= 16 &&
      !says_linear(info.color_space))
    decode_to_linear(img, info.color_space);

cleanup:
  if (in) oiio->close(in);
  if (st != COH_SUCCESS) coh_image_free(img);
  return st;
}

coh_status coh_image_read(const char *path, coh_image *out, unsigned flags) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_image_read: no output image");
  memset(out, 0, sizeof *out);
  if (!path) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_image_read: no path");
  if ((flags & ~(unsigned)KNOWN_FLAGS) ||
      ((flags & COH_IMAGE_AS_GREY) && (flags & COH_IMAGE_AS_RGB)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "reading image '%s': bad flags 0x%x", path, flags);

  coh_status st = COH_SUCCESS;
  coh_image img = {0};
  file_kind kind = KIND_OTHER;
  uint64_t size = 0;
  COH_TRY(st, sniff(path, &kind, &size));
  if (kind == KIND_PNG) COH_TRY(st, check_png(path));
  /* EXR holds linear values already: no transfer function applies. */
  COH_TRY(st, kind == KIND_EXR ? coh_exr_read(path, &img)
                               : read_with_oiio(path, kind, size, &img, flags));
  COH_TRY(st, convert_channels(&img, flags));
  *out = img;
  img.pixels = NULL;

cleanup:
  coh_image_free(&img);
  return st;
}

/* ---- writing ------------------------------------------------------------------------------- */

static float clamp01(float v) { return v > 0.f ? (v < 1.f ? v : 1.f) : 0.f; /* NaN -> 0 */ }

/* JPEG_MAX_DIMENSION of libjpeg: larger sizes are an error there, which exits by default. */
#define JPEG_SIZE_LIMIT 65500

static coh_status verify_png(const char *tmp_path, const void *context) {
  (void)context;
  return check_png(tmp_path);
}

/* What an interrupted JPEG lacks: the end-of-image marker (and a start for an empty one). */
static coh_status verify_jpeg(const char *tmp_path, const void *context) {
  (void)context;
  unsigned char head[2] = {0}, tail[2] = {0};
  FILE *fp = fopen(tmp_path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "cannot read it back: %s", strerror(errno));
  int ok = fread(head, 1, 2, fp) == 2 && fseek(fp, -2, SEEK_END) == 0 && fread(tail, 1, 2, fp) == 2;
  fclose(fp);
  if (!ok || head[0] != 0xff || head[1] != 0xd8 || tail[0] != 0xff || tail[1] != 0xd9)
    return coh_fail(COH_ERROR_IO, "the JPEG has no start or end marker");
  return COH_SUCCESS;
}

/* The encoded bytes through the atomic file: every write, the flush, fsync and size checked. */
static coh_status write_encoded(const char *path, const unsigned char *bytes, size_t size, int jpeg,
                                int png) {
  coh_atomic_file f;
  coh_status st = coh_atomic_open(&f, path);
  if (st != COH_SUCCESS) return st;
  f.expected_size = size;
  f.verify = png ? verify_png : jpeg ? verify_jpeg : NULL;
  if (fwrite(bytes, 1, size, f.fp) != size) {
    st = coh_fail(COH_ERROR_IO, "writing '%s' failed: %s", path, strerror(errno));
    coh_atomic_abort(&f);
    return st;
  }
  return coh_atomic_commit(&f);
}

static coh_status oiio_write_failure(int rc, const char *path, const char *err) {
  return coh_fail(rc == COH_OIIO_NO_MEMORY   ? COH_ERROR_OUT_OF_MEMORY
                  : rc == COH_OIIO_NO_WRITER ? COH_ERROR_UNSUPPORTED
                                             : COH_ERROR_IO,
                  "writing image '%s': %s", path, err);
}

/* What a file written by name must read back as. */
typedef struct written_shape {
  const coh_oiio_api *oiio;
  int width, height, channels;
} written_shape;

static coh_status verify_shape(const char *tmp_path, const void *context) {
  const written_shape *want = context;
  coh_oiio_input *in = NULL;
  coh_oiio_info info;
  char err[1024] = "";
  coh_status st = COH_SUCCESS;
  if (want->oiio->open(tmp_path, &in, &info, err, sizeof err) != COH_OIIO_OK)
    st = coh_fail(COH_ERROR_IO, "it cannot be read back: %s", err);
  else if (info.width != want->width || info.height != want->height ||
           info.channels != want->channels)
    st =
        coh_fail(COH_ERROR_IO, "it reads back as %dx%d with %d channels, not %dx%d with %d",
                 info.width, info.height, info.channels, want->width, want->height, want->channels);
  if (in) want->oiio->close(in);
  return st;
}

/* TIFF: OpenImageIO writes the temporary itself; its header is read back before the rename. */
static coh_status write_by_name(const coh_oiio_api *oiio, const char *path, const coh_image *img,
                                int out_nc, int alpha, int sample_type, int encode,
                                const float *buf) {
  coh_atomic_file f;
  coh_status st = coh_atomic_open_path(&f, path);
  if (st != COH_SUCCESS) return st;
  written_shape want = {oiio, img->width, img->height, out_nc};
  f.verify = verify_shape;
  f.verify_context = &want;
  char err[1024] = "";
  errno = 0;
  int rc = oiio->write(f.tmp_path, img->width, img->height, out_nc, alpha, sample_type,
                       encode ? "sRGB" : NULL, buf, err, sizeof err);
  int why = errno;
  if (rc != COH_OIIO_OK) {
    /* libtiff's messages ("Write error at scanline 32") leave out the reason the system gave. */
    if (why == ENOSPC || why == EDQUOT || why == EIO || why == EFBIG) {
      size_t len = strlen(err);
      snprintf(err + len, sizeof err - len, " (%s)", strerror(why));
    }
    coh_atomic_abort(&f);
    return oiio_write_failure(rc, path, err);
  }
  return coh_atomic_commit(&f);
}

coh_status coh_image_write(const char *path, const coh_image *img, unsigned flags) {
  if (!path) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_image_write: no path");
  if (!has_valid_shape(img))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "writing image '%s': the image must be non-empty with 1-4 channels", path);
  if (flags & ~(unsigned)KNOWN_FLAGS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing image '%s': bad flags 0x%x", path, flags);
  /* AS_GREY / AS_RGB are reading flags and are ignored here. */

  const char *ext = extension(path);
  if (!strcasecmp(ext, "exr")) return coh_exr_write(path, img, COH_EXR_HALF);
  int jpeg = !strcasecmp(ext, "jpg") || !strcasecmp(ext, "jpeg");
  int png = !strcasecmp(ext, "png");
  int sample_type;
  if (jpeg || png)
    sample_type = COH_OIIO_UINT8;
  else if (!strcasecmp(ext, "tif") || !strcasecmp(ext, "tiff"))
    sample_type = COH_OIIO_UINT16;
  else
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "writing image '%s': unknown extension '%s' (use png, "
                    "jpg, jpeg, tif, tiff or exr)",
                    path, ext);
  if (jpeg && (img->width > JPEG_SIZE_LIMIT || img->height > JPEG_SIZE_LIMIT))
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "writing image '%s': %dx%d exceeds JPEG's limit of %d pixels a side", path,
                    img->width, img->height, JPEG_SIZE_LIMIT);
  const coh_oiio_api *oiio = NULL;
  coh_status st = coh_oiio_module(&oiio);
  if (st != COH_SUCCESS) return coh_fail_context(st, "writing image '%s'", path);

  unsigned char *bytes = NULL;
  size_t size = 0;
  char err[1024] = "";
  int nc = img->channels;
  int out_nc = jpeg && (nc == 2 || nc == 4) ? nc - 1 : nc;
  int encode = !(flags & COH_IMAGE_KEEP_ENCODING);
  size_t n = (size_t)img->width * (size_t)img->height;
  float *buf = coh_calloc(n, (size_t)out_nc * sizeof(float), "an encoded image");
  if (!buf) return COH_ERROR_OUT_OF_MEMORY;
  /* Integer formats: encode colour (never alpha), then clamp to what the codes can hold. */
  for (size_t i = 0; i < n; i++) {
    const float *s = img->pixels + i * (size_t)nc;
    float *d = buf + i * (size_t)out_nc;
    for (int c = 0; c < out_nc; c++)
      d[c] = clamp01(encode && !is_alpha(out_nc, c) ? coh_linear_to_srgb(s[c]) : s[c]);
  }
  int alpha = out_nc == 2 || out_nc == 4 ? out_nc - 1 : -1;
  int rc;
  if (jpeg || png) {
    /* The name only selects the format; the module never opens it. */
    rc = oiio->encode(path, img->width, img->height, out_nc, alpha, sample_type,
                      encode ? "sRGB" : NULL, buf, &bytes, &size, err, sizeof err);
  } else {
    rc = COH_OIIO_OK;
    st = write_by_name(oiio, path, img, out_nc, alpha, sample_type, encode, buf);
  }
  free(buf);
  if (rc != COH_OIIO_OK)
    st = oiio_write_failure(rc, path, err);
  else if (jpeg || png)
    st = write_encoded(path, bytes, size, jpeg, png);
  free(bytes);
  return st;
}
