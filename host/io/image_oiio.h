/* Internal: the extern "C" shim over OpenImageIO (image_oiio.cpp), used by image.c. It reads raw
 * pixels to float with a little metadata and encodes raw pixels from float, in a chosen sample
 * type, into memory; all policy (sRGB, channels, formats, status codes, files) lives in image.c.
 *
 * The shim is built as its own module, libcoh_oiio.so, which libcoh loads with dlopen on first
 * image use (image_module.c): OpenImageIO brings some 260 shared libraries whose initialisers
 * crash under tight address-space limits, so jobs without images never load them. The module
 * exports one symbol, COH_OIIO_ENTRY, returning its function table. */
#ifndef COH_IO_IMAGE_OIIO_H
#define COH_IO_IMAGE_OIIO_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum {
  COH_OIIO_OK = 0,
  COH_OIIO_OPEN_FAILED = 1,  /* no reader accepts the file, or its header is unreadable */
  COH_OIIO_READ_FAILED = 2,  /* the header was fine but the pixels could not be decoded */
  COH_OIIO_NO_WRITER = 3,    /* no writer for the file name's extension */
  COH_OIIO_WRITE_FAILED = 4, /* the writer refused the spec or failed encoding */
  COH_OIIO_NO_MEMORY = 5,
  COH_OIIO_INTERNAL = 6, /* an unexpected exception */
};

enum { COH_OIIO_UINT8 = 0, COH_OIIO_UINT16 = 1, COH_OIIO_HALF = 2, COH_OIIO_FLOAT = 3 };

typedef struct coh_oiio_info {
  int width, height, depth, channels;
  int alpha_channel;    /* -1 when none */
  int bits;             /* bits per stored sample (8, 16, 32, ...) */
  int is_float;         /* samples are floating point (half, float, double) */
  char color_space[64]; /* the "oiio:ColorSpace" attribute, "" when absent */
  char format_name[32]; /* OpenImageIO's name for the format ("png", "tiff", ...) */
  int tiff_compression; /* a TIFF's Compression tag (1 none, 5 LZW, ...); 0 for other formats */
} coh_oiio_info;

typedef struct coh_oiio_input coh_oiio_input;

/* Bumped whenever the table changes, so that a stale module is refused rather than misused. */
#define COH_OIIO_ABI 1
#define COH_OIIO_ENTRY "coh_oiio_module_api"

typedef struct coh_oiio_api {
  int abi;
  int (*open)(const char *path, coh_oiio_input **handle, coh_oiio_info *info, char *err,
              size_t err_size);
  int (*read)(coh_oiio_input *handle, float *pixels, char *err, size_t err_size);
  void (*close)(coh_oiio_input *handle);
  /* Encodes in the format that `name`'s extension selects; *bytes is malloc'ed (free() it).
   * Nothing touches the disk, so a codec never sees a failed write. */
  int (*encode)(const char *name, int width, int height, int channels, int alpha_channel,
                int sample_type, const char *color_space, const float *pixels,
                unsigned char **bytes, size_t *size, char *err, size_t err_size);
  /* Writes the file itself (TIFF, whose writer into memory is broken in OpenImageIO 2.4). */
  int (*write)(const char *path, int width, int height, int channels, int alpha_channel,
               int sample_type, const char *color_space, const float *pixels, char *err,
               size_t err_size);
  /* Encodes a 1x1 PNG: run once in a child process to see that the libraries load and work. */
  int (*probe)(void);
} coh_oiio_api;

typedef const coh_oiio_api *(*coh_oiio_entry_fn)(void);

#ifdef __cplusplus
}
#endif
#endif
