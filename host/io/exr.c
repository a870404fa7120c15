/* OpenEXR through the OpenEXR Core C API (OpenEXRCore): no C++ and no global state.
 *
 * Reading: the first part of the file, scanline or tiled (level 0 of a tiled file), channels of
 * any stored type (half, float, uint) converted to float by the library's unpacker. The image
 * covers the data window: pixel (0, 0) is the data window's minimum corner, whatever the display
 * window says. Channels are chosen by name:
 *   R,G,B(,A) -> 3 (4) channels;  Y(,A) -> 1 (2) channels;  exactly one channel of any name -> 1.
 * Any other set (e.g. extra layers, R,G only, subsampled chroma) is COH_ERROR_UNSUPPORTED, naming
 * the channels found, rather than silently dropping data.
 *
 * Before the image is allocated, the header's claims are checked against the file (check_chunks):
 * the chunk count against the bytes its offset table and chunk headers need, every chunk of level
 * 0 against the file's end, their compressed sizes against the file size (so that no byte is
 * counted twice), and the pixel bytes against the most the compressed bytes can decode to with the
 * file's compression (max_expansion). A header that claims more than its file can hold is
 * COH_ERROR_BAD_INPUT, naming the claimed and available sizes, before anything large is allocated.
 *
 * Writing: one scanline part, ZIP compression, channels named as above, half or float.
 *
 * The library reports through a per-context error callback; ours collects the text into a
 * thread-local buffer (the callback runs on the calling thread) so that nothing reaches stderr
 * and the message ends up in the engine's last-error text. */
#include "coh/exr.h"

#include <errno.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <openexr.h>

#include "../core/alloc.h"
#include "../core/error.h"
#include "atomic_file.h"

/* ---- error collection ---------------------------------------------------------------------- */

static _Thread_local char exr_messages[1024];

static void reset_messages(void) { exr_messages[0] = '\0'; }

/* Appends every message since the last reset: the first usually names the root cause, later ones
 * add context. */
static void collect_error(exr_const_context_t ctxt, exr_result_t code, const char *msg) {
  (void)ctxt;
  size_t used = strlen(exr_messages);
  if (used + 4 >= sizeof exr_messages) return;
  snprintf(exr_messages + used, sizeof exr_messages - used, "%s%s (%s)", used ? "; " : "",
           msg ? msg : "", exr_get_error_code_as_string(code));
}

static exr_context_initializer_t make_initializer(void) {
  /* Same values as EXR_DEFAULT_CONTEXT_INITIALIZER, spelled out to stay clear of
   * -Wmissing-field-initializers. */
  exr_context_initializer_t init;
  memset(&init, 0, sizeof init);
  init.size = sizeof init;
  init.error_handler_fn = collect_error;
  init.zip_level = -2;
  init.dwa_quality = -1.f;
  return init;
}

static coh_status status_for(exr_result_t rv, int writing) {
  switch (rv) {
  case EXR_ERR_OUT_OF_MEMORY: return COH_ERROR_OUT_OF_MEMORY;
  case EXR_ERR_FILE_ACCESS:
  case EXR_ERR_WRITE_IO: return COH_ERROR_IO;
  case EXR_ERR_FEATURE_NOT_IMPLEMENTED: return COH_ERROR_UNSUPPORTED;
  /* A short read is almost always a truncated file rather than a failing disk. */
  case EXR_ERR_READ_IO: return COH_ERROR_BAD_INPUT;
  default: break;
  }
  /* Anything else while reading is a malformed file; while writing it is our own misuse. */
  return writing ? COH_ERROR_INTERNAL : COH_ERROR_BAD_INPUT;
}

static coh_status exr_failure(exr_result_t rv, int writing, const char *path, const char *what) {
  const char *detail = exr_messages[0] ? exr_messages : exr_get_default_error_message(rv);
  return coh_fail(status_for(rv, writing), "%s EXR '%s': %s: %s", writing ? "writing" : "reading",
                  path, what, detail);
}

/* ---- reading ------------------------------------------------------------------------------- */

/* The library's own open error for a missing file is terse; check first for a clear message. The
 * size is what the header's claims are checked against. */
static coh_status check_readable(const char *path, uint64_t *size) {
  struct stat st;
  if (stat(path, &st) != 0)
    return coh_fail(COH_ERROR_IO, "reading EXR '%s': %s", path, strerror(errno));
  if (S_ISDIR(st.st_mode)) return coh_fail(COH_ERROR_IO, "reading EXR '%s': is a folder", path);
  FILE *fp = fopen(path, "rb");
  if (!fp) return coh_fail(COH_ERROR_IO, "reading EXR '%s': %s", path, strerror(errno));
  fclose(fp);
  *size = st.st_size > 0 ? (uint64_t)st.st_size : 0;
  return COH_SUCCESS;
}

/* Maps image channel -> index in the file's (alphabetically sorted) channel list. */
static coh_status choose_channels(const exr_attr_chlist_t *list, const char *path, int *channels,
                                  int map[4]) {
  int r = -1, g = -1, b = -1, a = -1, y = -1;
  for (int i = 0; i < list->num_channels; i++) {
    const char *name = list->entries[i].name.str;
    if (!strcmp(name, "R"))
      r = i;
    else if (!strcmp(name, "G"))
      g = i;
    else if (!strcmp(name, "B"))
      b = i;
    else if (!strcmp(name, "A"))
      a = i;
    else if (!strcmp(name, "Y"))
      y = i;
  }
  int n = list->num_channels;
  if (r >= 0 && g >= 0 && b >= 0 && n == 3 + (a >= 0)) {
    map[0] = r, map[1] = g, map[2] = b, map[3] = a;
    *channels = a >= 0 ? 4 : 3;
  } else if (y >= 0 && n == 1 + (a >= 0)) {
    map[0] = y, map[1] = a;
    *channels = a >= 0 ? 2 : 1;
  } else if (n == 1) {
    map[0] = 0;
    *channels = 1;
  } else {
    char names[256] = "";
    size_t used = 0;
    for (int i = 0; i < n && used + 2 < sizeof names; i++)
      used += (size_t)snprintf(names + used, sizeof names - used, "%s%s", i ? "," : "",
                               list->entries[i].name.str);
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "reading EXR '%s': channels {%s}: want Y, Y+A, R+G+B, R+G+B+A or one channel",
                    path, names[0] ? names : "none");
  }
  for (int c = 0; c < *channels; c++) {
    const exr_attr_chlist_entry_t *e = &list->entries[map[c]];
    if (e->x_sampling != 1 || e->y_sampling != 1)
      return coh_fail(COH_ERROR_UNSUPPORTED,
                      "reading EXR '%s': channel '%s' is subsampled (%d x %d)", path, e->name.str,
                      e->x_sampling, e->y_sampling);
  }
  return COH_SUCCESS;
}

typedef struct read_job {
  exr_context_t ctx;
  exr_decode_pipeline_t dec;
  int dec_ready;
  const char *path;
  coh_image *img; /* allocated only once check_chunks has passed */
  const int *map;
  int min_x, min_y;      /* data window origin */
  int width, height;     /* data window size */
  uint64_t pixel_bytes;  /* bytes of one pixel as stored, all channels (2 per half, 4 otherwise) */
  uint64_t file_size;    /* what every claim is checked against */
  uint64_t packed_total; /* check_chunks' sums over level 0 */
  uint64_t decoded_total;
} read_job;

/* Called once per chunk of level 0 with the chunk's top-left pixel relative to the data window. */
typedef coh_status (*chunk_visitor)(read_job *job, const exr_chunk_info_t *cinfo, int x0, int y0);

/* IEEE 754 binary16 -> binary32, including subnormals, infinities and NaN. */
static float half_to_float(uint16_t h) {
  uint32_t sign = (uint32_t)(h & 0x8000u) << 16, exp = (h >> 10) & 0x1fu, man = h & 0x3ffu, bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (man << 13);
  } else if (exp != 0) {
    bits = sign | ((exp + 112u) << 23) | (man << 13);
  } else if (man == 0) {
    bits = sign;
  } else { /* subnormal: normalise */
    exp = 113;
    while (!(man & 0x400u))
      man <<= 1, exp--;
    bits = sign | (exp << 23) | ((man & 0x3ffu) << 13);
  }
  float f;
  memcpy(&f, &bits, sizeof f);
  return f;
}

/* Our own unpack step, in place of the library's. OpenEXRCore 3.1's specialised routines for
 * four half channels interleaved into float output swap the channels (R<->A, G<->B): found by
 * this module's tests. The decompressed chunk holds, per line, each channel's samples in turn,
 * little-endian (the file's byte order). */
static exr_result_t unpack_to_float(exr_decode_pipeline_t *dec) {
  const uint8_t *src = dec->unpacked_buffer;
  uint64_t need = 0;
  for (int c = 0; c < dec->channel_count; c++)
    need += (uint64_t)dec->channels[c].width * (uint64_t)dec->channels[c].bytes_per_element;
  need *= (uint64_t)(dec->chunk.height > 0 ? dec->chunk.height : 0);
  if (!src || need > dec->chunk.unpacked_size) return EXR_ERR_CORRUPT_CHUNK;
  for (int y = 0; y < dec->chunk.height; y++) {
    for (int c = 0; c < dec->channel_count; c++) {
      const exr_coding_channel_info_t *ch = &dec->channels[c];
      size_t row_bytes = (size_t)ch->width * (size_t)ch->bytes_per_element;
      if (ch->decode_to_ptr) {
        uint8_t *dst = ch->decode_to_ptr + (size_t)y * (size_t)ch->user_line_stride;
        for (int x = 0; x < ch->width; x++) {
          const uint8_t *b = src + (size_t)x * (size_t)ch->bytes_per_element;
          float v;
          if (ch->data_type == EXR_PIXEL_HALF) {
            v = half_to_float((uint16_t)(b[0] | b[1] << 8));
          } else {
            uint32_t u =
                (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
            if (ch->data_type == EXR_PIXEL_FLOAT)
              memcpy(&v, &u, sizeof v);
            else
              v = (float)u;
          }
          memcpy(dst + (size_t)x * (size_t)ch->user_pixel_stride, &v, sizeof v);
        }
      }
      src += row_bytes;
    }
  }
  return EXR_ERR_SUCCESS;
}

static coh_status check_placement(const read_job *job, const exr_chunk_info_t *cinfo, int x0,
                                  int y0) {
  if (x0 < 0 || y0 < 0 || cinfo->width <= 0 || cinfo->height <= 0 ||
      cinfo->width > job->width - x0 || cinfo->height > job->height - y0)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': chunk %d (%dx%d at %d,%d) lies outside the data window",
                    job->path, cinfo->idx, cinfo->width, cinfo->height, x0, y0);
  return COH_SUCCESS;
}

/* check_chunks' visitor: the chunk's data must lie inside the file; adds up what it claims. */
static coh_status tally_chunk(read_job *job, const exr_chunk_info_t *cinfo, int x0, int y0) {
  coh_status st = check_placement(job, cinfo, x0, y0);
  if (st != COH_SUCCESS) return st;
  if (cinfo->packed_size > job->file_size ||
      cinfo->data_offset > job->file_size - cinfo->packed_size)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': chunk %d claims %llu bytes at offset %llu, past the end of "
                    "the %llu-byte file",
                    job->path, cinfo->idx, (unsigned long long)cinfo->packed_size,
                    (unsigned long long)cinfo->data_offset, (unsigned long long)job->file_size);
  job->packed_total += cinfo->packed_size;
  job->decoded_total += (uint64_t)cinfo->width * (uint64_t)cinfo->height * job->pixel_bytes;
  return COH_SUCCESS;
}

/* Decodes one chunk whose top-left pixel, relative to the data window, is (x0, y0). */
static coh_status decode_chunk(read_job *job, const exr_chunk_info_t *cinfo, int x0, int y0) {
  coh_image *img = job->img;
  coh_status placed = check_placement(job, cinfo, x0, y0);
  if (placed != COH_SUCCESS) return placed;
  exr_result_t rv;
  if (!job->dec_ready) {
    rv = exr_decoding_initialize(job->ctx, 0, cinfo, &job->dec);
    if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "starting to decode");
    job->dec_ready = 1;
  } else {
    rv = exr_decoding_update(job->ctx, 0, cinfo, &job->dec);
    if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "decoding");
  }
  const exr_attr_chlist_t *list = NULL;
  rv = exr_get_channels(job->ctx, 0, &list);
  if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "listing channels");
  /* Interleave straight into the image: one pointer per wanted channel, the rest skipped. */
  int nc = img->channels;
  for (int i = 0; i < job->dec.channel_count; i++)
    job->dec.channels[i].decode_to_ptr = NULL;
  for (int c = 0; c < nc; c++) {
    const char *want = list->entries[job->map[c]].name.str;
    for (int i = 0; i < job->dec.channel_count; i++) {
      exr_coding_channel_info_t *ch = &job->dec.channels[i];
      if (strcmp(ch->channel_name, want) != 0) continue;
      if (ch->width != cinfo->width || ch->height != cinfo->height)
        return coh_fail(COH_ERROR_BAD_INPUT, "reading EXR '%s': channel '%s' has an odd chunk size",
                        job->path, want);
      float *dst = img->pixels + ((size_t)y0 * (size_t)img->width + (size_t)x0) * (size_t)nc + c;
      ch->decode_to_ptr = (uint8_t *)dst;
      ch->user_pixel_stride = (int32_t)(nc * (int)sizeof(float));
      ch->user_line_stride = (int32_t)((size_t)img->width * (size_t)nc * sizeof(float));
      ch->user_data_type = EXR_PIXEL_FLOAT;
      ch->user_bytes_per_element = (int16_t)sizeof(float);
    }
  }
  /* Re-chosen per chunk, since the choice depends on the pointers. The library's reader and
   * decompressor are kept; its unpacker is replaced (see unpack_to_float) except where it reads
   * uncompressed samples straight into place and has no unpack step. */
  rv = exr_decoding_choose_default_routines(job->ctx, 0, &job->dec);
  if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "choosing a decoder");
  if (job->dec.unpack_and_convert_fn) job->dec.unpack_and_convert_fn = unpack_to_float;
  rv = exr_decoding_run(job->ctx, 0, &job->dec);
  if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "decoding pixels");
  return COH_SUCCESS;
}

static coh_status walk_scanlines(read_job *job, chunk_visitor visit) {
  int32_t lines = 0;
  exr_result_t rv = exr_get_scanlines_per_chunk(job->ctx, 0, &lines);
  if (rv != EXR_ERR_SUCCESS || lines <= 0)
    return exr_failure(rv != EXR_ERR_SUCCESS ? rv : EXR_ERR_INVALID_ATTR, 0, job->path,
                       "querying scanlines per chunk");
  /* int64 so that a data window near INT_MAX cannot overflow the loop counter. */
  for (int64_t y = job->min_y; y < (int64_t)job->min_y + job->height; y += lines) {
    exr_chunk_info_t cinfo;
    rv = exr_read_scanline_chunk_info(job->ctx, 0, (int)y, &cinfo);
    if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "locating scanlines");
    coh_status st = visit(job, &cinfo, cinfo.start_x - job->min_x, cinfo.start_y - job->min_y);
    if (st != COH_SUCCESS) return st;
  }
  return COH_SUCCESS;
}

static coh_status walk_tiles(read_job *job, chunk_visitor visit) {
  int32_t tw = 0, th = 0, lw = 0, lh = 0;
  exr_result_t rv = exr_get_tile_sizes(job->ctx, 0, 0, 0, &tw, &th);
  if (rv == EXR_ERR_SUCCESS) rv = exr_get_level_sizes(job->ctx, 0, 0, 0, &lw, &lh);
  if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "querying tile sizes");
  if (tw <= 0 || th <= 0 || lw != job->width || lh != job->height)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': tiles %dx%d over %dx%d do not fit the data window %dx%d",
                    job->path, tw, th, lw, lh, job->width, job->height);
  int nx = (int)(((int64_t)lw + tw - 1) / tw), ny = (int)(((int64_t)lh + th - 1) / th);
  for (int ty = 0; ty < ny; ty++) {
    for (int tx = 0; tx < nx; tx++) {
      exr_chunk_info_t cinfo;
      rv = exr_read_tile_chunk_info(job->ctx, 0, tx, ty, 0, 0, &cinfo);
      if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "locating a tile");
      /* Tile positions are computed here from the tile grid, not taken from the chunk. */
      coh_status st = visit(job, &cinfo, tx * tw, ty * th);
      if (st != COH_SUCCESS) return st;
    }
  }
  return COH_SUCCESS;
}

/* The most bytes that one byte of a chunk's compressed data can decode to with compression c, or 0
 * where no bound has been derived. Each bound follows from the smallest code of the format:
 *   RLE:   a 2-byte run record expands to at most 128 bytes.
 *   ZIP/ZIPS: deflate's smallest match (a 1-bit length code for 258 bytes plus a 1-bit distance
 *          code) gives 258 bytes per 2 bits: 1032 per byte. EXR's predictor keeps the size.
 *   PXR24: deflate, and the inflated data stores a float in 3 bytes: 1032 * 4 / 3.
 *   PIZ:   Huffman codes are >= 1 bit; the run code plus its 8-bit count repeats a 16-bit value at
 *          most 255 times: 510 bytes per 9 bits, under 454 per byte. The wavelet keeps the size.
 *   B44/B44A: a 4x4 block of halves (32 bytes) takes at least 3 bytes; other types are raw.
 * A chunk whose packed size equals its unpacked size is stored raw (ratio 1) with any of them.
 * DWAA/DWAB chain DCT, run-length and deflate stages; no bound is claimed for them, and only the
 * chunk-table and file-size checks apply (OpenEXRCore 3.1 cannot decode them at all: see
 * check_chunks). */
static uint64_t max_expansion(exr_compression_t c) {
  switch (c) {
  case EXR_COMPRESSION_NONE: return 1;
  case EXR_COMPRESSION_RLE: return 64;
  case EXR_COMPRESSION_ZIPS:
  case EXR_COMPRESSION_ZIP: return 1032;
  case EXR_COMPRESSION_PXR24: return 1376;
  case EXR_COMPRESSION_PIZ: return 454;
  case EXR_COMPRESSION_B44:
  case EXR_COMPRESSION_B44A: return 11;
  default: return 0;
  }
}

static const char *compression_name(exr_compression_t c) {
  static const char *const names[] = {"uncompressed", "RLE", "ZIPS", "ZIP",  "PIZ",
                                      "PXR24",        "B44", "B44A", "DWAA", "DWAB"};
  return (unsigned)c < sizeof names / sizeof names[0] ? names[c] : "unknown";
}

/* Checks what the header claims against the file before the image is allocated (see the top of
 * this file). The chunk count comes first: the library allocates the offset table from it when the
 * first chunk is located. */
static coh_status check_chunks(read_job *job, exr_storage_t storage) {
  int32_t count = 0;
  exr_compression_t comp = EXR_COMPRESSION_NONE;
  exr_result_t rv = exr_get_chunk_count(job->ctx, 0, &count);
  if (rv == EXR_ERR_SUCCESS) rv = exr_get_compression(job->ctx, 0, &comp);
  if (rv != EXR_ERR_SUCCESS) return exr_failure(rv, 0, job->path, "reading the chunk count");
  /* OpenEXRCore 3.1 has no DWA decoder ("not yet implemented in C"): say so before allocating,
   * since no expansion bound guards these. */
  int major = 0, minor = 0, patch = 0;
  exr_get_library_version(&major, &minor, &patch, NULL);
  if ((comp == EXR_COMPRESSION_DWAA || comp == EXR_COMPRESSION_DWAB) && major * 100 + minor < 302)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "reading EXR '%s': %s compression cannot be decoded by OpenEXRCore %d.%d.%d",
                    job->path, compression_name(comp), major, minor, patch);
  /* Every chunk has an 8-byte offset-table entry and a header: y and size (8 bytes) for
   * scanlines, tile coordinates, levels and size (20 bytes) for tiles. */
  uint64_t least = storage == EXR_STORAGE_TILED ? 28 : 16;
  if (count <= 0 || (uint64_t)count * least > job->file_size)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': the %dx%d data window needs %d chunks (at least %llu "
                    "bytes of chunk table and headers), but the file has %llu bytes",
                    job->path, job->width, job->height, (int)count,
                    (unsigned long long)((uint64_t)(count > 0 ? count : 0) * least),
                    (unsigned long long)job->file_size);
  job->packed_total = job->decoded_total = 0;
  coh_status st = storage == EXR_STORAGE_TILED ? walk_tiles(job, tally_chunk)
                                               : walk_scanlines(job, tally_chunk);
  if (st != COH_SUCCESS) return st;
  /* Chunks pointing at shared bytes would let a small file decode many times over. */
  if (job->packed_total > job->file_size)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': the chunks claim %llu bytes of data in all, more than the "
                    "%llu-byte file holds",
                    job->path, (unsigned long long)job->packed_total,
                    (unsigned long long)job->file_size);
  uint64_t ratio = max_expansion(comp);
  if (ratio > 0 && job->decoded_total / ratio > job->packed_total)
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "reading EXR '%s': the %dx%d data window claims %llu bytes of pixels, but the "
                    "file's %llu bytes of %s data decode to at most %llu",
                    job->path, job->width, job->height, (unsigned long long)job->decoded_total,
                    (unsigned long long)job->packed_total, compression_name(comp),
                    (unsigned long long)(job->packed_total * ratio));
  return COH_SUCCESS;
}

coh_status coh_exr_read(const char *path, coh_image *out) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_exr_read: no output image");
  memset(out, 0, sizeof *out);
  if (!path) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_exr_read: no path");

  coh_status st = COH_SUCCESS;
  coh_image img = {0};
  read_job job;
  memset(&job, 0, sizeof job);
  job.path = path;
  job.img = &img;
  exr_context_initializer_t init = make_initializer();
  exr_result_t rv;
  int map[4] = {-1, -1, -1, -1};
  job.map = map;

  COH_TRY(st, check_readable(path, &job.file_size));
  reset_messages();
  rv = exr_start_read(&job.ctx, path, &init);
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 0, path, "reading the header");
    goto cleanup;
  }
  exr_storage_t storage;
  rv = exr_get_storage(job.ctx, 0, &storage);
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 0, path, "reading the storage type");
    goto cleanup;
  }
  if (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED) {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "reading EXR '%s': deep images are not supported", path);
    goto cleanup;
  }
  exr_attr_box2i_t dw;
  const exr_attr_chlist_t *list = NULL;
  rv = exr_get_data_window(job.ctx, 0, &dw);
  if (rv == EXR_ERR_SUCCESS) rv = exr_get_channels(job.ctx, 0, &list);
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 0, path, "reading the header");
    goto cleanup;
  }
  int64_t w = (int64_t)dw.max.x - dw.min.x + 1, h = (int64_t)dw.max.y - dw.min.y + 1;
  if (w <= 0 || h <= 0 || w > INT_MAX || h > INT_MAX) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "reading EXR '%s': data window (%d,%d)-(%d,%d) is empty or too large", path,
                  dw.min.x, dw.min.y, dw.max.x, dw.max.y);
    goto cleanup;
  }
  int channels = 0;
  COH_TRY(st, choose_channels(list, path, &channels, map));
  /* The library takes the output line stride as an int32. */
  if ((uint64_t)w * (uint64_t)channels * sizeof(float) > INT32_MAX) {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "reading EXR '%s': %lld pixels per row is too wide", path,
                  (long long)w);
    goto cleanup;
  }
  job.min_x = dw.min.x;
  job.min_y = dw.min.y;
  job.width = (int)w;
  job.height = (int)h;
  /* choose_channels took every channel, each at full resolution. */
  for (int i = 0; i < list->num_channels; i++)
    job.pixel_bytes += list->entries[i].pixel_type == EXR_PIXEL_HALF ? 2 : 4;
  COH_TRY(st, check_chunks(&job, storage));
  COH_TRY(st, coh_image_alloc(&img, (int)w, (int)h, channels));
  COH_TRY(st, storage == EXR_STORAGE_TILED ? walk_tiles(&job, decode_chunk)
                                           : walk_scanlines(&job, decode_chunk));
  *out = img;
  img.pixels = NULL;

cleanup:
  if (job.dec_ready) exr_decoding_destroy(job.ctx, &job.dec);
  if (job.ctx) exr_finish(&job.ctx);
  coh_image_free(&img);
  return st;
}

/* ---- writing ------------------------------------------------------------------------------- */

static const char *const channel_names[4][4] = {
    {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};

/* OpenEXRCore 3.1 keeps a compressed chunk that is exactly as large as the raw one, but readers
 * (this library's and the C++ one) take a chunk whose size equals the raw size to be stored raw,
 * and would read the compressed bytes as pixels. The EXR convention is to store raw whenever
 * compression does not make the chunk smaller, so we wrap the library's compressor to do that. */
typedef struct compress_hook {
  exr_result_t (*inner)(exr_encode_pipeline_t *);
} compress_hook;

static exr_result_t compress_or_store(exr_encode_pipeline_t *enc) {
  const compress_hook *hook = enc->encoding_user_data;
  exr_result_t rv = hook->inner(enc);
  if (rv != EXR_ERR_SUCCESS || enc->compressed_buffer == enc->packed_buffer ||
      enc->compressed_bytes < enc->packed_bytes)
    return rv;
  if (!enc->compressed_buffer || enc->compressed_alloc_size < enc->packed_bytes)
    return EXR_ERR_OUT_OF_MEMORY;
  memcpy(enc->compressed_buffer, enc->packed_buffer, enc->packed_bytes);
  enc->compressed_bytes = enc->packed_bytes;
  return rv;
}

static coh_status write_pixels(exr_context_t ctx, const coh_image *img, const char *path) {
  coh_status st = COH_SUCCESS;
  exr_encode_pipeline_t enc;
  memset(&enc, 0, sizeof enc);
  int enc_ready = 0;
  compress_hook hook = {NULL};
  int nc = img->channels;
  int32_t lines = 0;
  exr_result_t rv = exr_get_scanlines_per_chunk(ctx, 0, &lines);
  if (rv != EXR_ERR_SUCCESS || lines <= 0) {
    st = exr_failure(rv != EXR_ERR_SUCCESS ? rv : EXR_ERR_UNKNOWN, 1, path,
                     "querying scanlines per chunk");
    goto cleanup;
  }
  for (int y = 0; y < img->height; y += lines) {
    exr_chunk_info_t cinfo;
    rv = exr_write_scanline_chunk_info(ctx, 0, y, &cinfo);
    if (rv != EXR_ERR_SUCCESS) {
      st = exr_failure(rv, 1, path, "preparing scanlines");
      goto cleanup;
    }
    rv = enc_ready ? exr_encoding_update(ctx, 0, &cinfo, &enc)
                   : exr_encoding_initialize(ctx, 0, &cinfo, &enc);
    if (rv != EXR_ERR_SUCCESS) {
      st = exr_failure(rv, 1, path, "starting to encode");
      goto cleanup;
    }
    enc_ready = 1;
    for (int i = 0; i < enc.channel_count; i++) {
      exr_coding_channel_info_t *ch = &enc.channels[i];
      int c = 0;
      while (c < nc && strcmp(ch->channel_name, channel_names[nc - 1][c]) != 0)
        c++;
      if (c == nc) {
        st = coh_fail(COH_ERROR_INTERNAL, "writing EXR '%s': unexpected channel '%s'", path,
                      ch->channel_name);
        goto cleanup;
      }
      const float *src = img->pixels + (size_t)y * (size_t)img->width * (size_t)nc + c;
      ch->encode_from_ptr = (const uint8_t *)src;
      ch->user_pixel_stride = (int32_t)(nc * (int)sizeof(float));
      ch->user_line_stride = (int32_t)((size_t)img->width * (size_t)nc * sizeof(float));
      ch->user_data_type = EXR_PIXEL_FLOAT;
      ch->user_bytes_per_element = (int16_t)sizeof(float);
    }
    rv = exr_encoding_choose_default_routines(ctx, 0, &enc);
    if (rv == EXR_ERR_SUCCESS && enc.compress_fn) {
      hook.inner = enc.compress_fn;
      enc.encoding_user_data = &hook;
      enc.compress_fn = compress_or_store;
    }
    if (rv == EXR_ERR_SUCCESS) rv = exr_encoding_run(ctx, 0, &enc);
    if (rv != EXR_ERR_SUCCESS) {
      st = exr_failure(rv, 1, path, "encoding pixels");
      goto cleanup;
    }
  }

cleanup:
  if (enc_ready) exr_encoding_destroy(ctx, &enc);
  return st;
}

/* The finished temporary read back before it is renamed: every chunk there and decodable, the
 * size and channels as written. */
static coh_status verify_written(const char *tmp_path, const void *context) {
  const coh_image *img = context;
  coh_image back;
  coh_status st = coh_exr_read(tmp_path, &back);
  if (st != COH_SUCCESS) return st;
  if (back.width != img->width || back.height != img->height || back.channels != img->channels)
    st = coh_fail(COH_ERROR_IO, "it reads back as %dx%d with %d channels, not %dx%d with %d",
                  back.width, back.height, back.channels, img->width, img->height, img->channels);
  coh_image_free(&back);
  return st;
}

coh_status coh_exr_write(const char *path, const coh_image *img, coh_exr_pixel pixel_type) {
  if (!path) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "coh_exr_write: no path");
  if (!img || !img->pixels || img->width <= 0 || img->height <= 0 || img->channels < 1 ||
      img->channels > 4)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "writing EXR '%s': the image must be non-empty with 1-4 channels", path);
  if (pixel_type != COH_EXR_HALF && pixel_type != COH_EXR_FLOAT)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing EXR '%s': unknown pixel type %d", path,
                    (int)pixel_type);
  /* The line stride passed to the library is an int32. */
  if ((size_t)img->width * (size_t)img->channels * sizeof(float) > INT32_MAX)
    return coh_fail(COH_ERROR_UNSUPPORTED, "writing EXR '%s': %d pixels per row is too wide", path,
                    img->width);

  coh_status st = COH_SUCCESS;
  coh_atomic_file f;
  int have_file = 0;
  exr_context_t ctx = NULL;
  exr_context_initializer_t init = make_initializer();
  exr_pixel_type_t ptype = pixel_type == COH_EXR_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
  exr_result_t rv;
  int part = 0;

  COH_TRY(st, coh_atomic_open_path(&f, path));
  have_file = 1;
  f.verify = verify_written;
  f.verify_context = img;
  reset_messages();
  rv = exr_start_write(&ctx, f.tmp_path, EXR_WRITE_FILE_DIRECTLY, &init);
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 1, path, "opening the file");
    goto cleanup;
  }
  rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part);
  if (rv == EXR_ERR_SUCCESS)
    rv = exr_initialize_required_attr_simple(ctx, part, img->width, img->height,
                                             EXR_COMPRESSION_ZIP);
  for (int c = 0; c < img->channels && rv == EXR_ERR_SUCCESS; c++)
    rv = exr_add_channel(ctx, part, channel_names[img->channels - 1][c], ptype,
                         EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
  if (rv == EXR_ERR_SUCCESS) rv = exr_write_header(ctx);
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 1, path, "writing the header");
    goto cleanup;
  }
  COH_TRY(st, write_pixels(ctx, img, path));
  /* Finishing writes the chunk offset table, so its failure is a failed write. */
  rv = exr_finish(&ctx);
  ctx = NULL;
  if (rv != EXR_ERR_SUCCESS) {
    st = exr_failure(rv, 1, path, "finishing the file");
    goto cleanup;
  }
  st = coh_atomic_commit(&f);
  have_file = 0;

cleanup:
  if (ctx) exr_finish(&ctx);
  if (have_file) coh_atomic_abort(&f);
  return st;
}
