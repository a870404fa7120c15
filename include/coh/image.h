/* Images through OpenImageIO: PNG, JPEG, TIFF, EXR (and what else OpenImageIO reads), to linear
 * float grey or RGB. 8-bit (and 16-bit) sRGB-encoded files are decoded to linear unless
 * COH_IMAGE_KEEP_ENCODING is given, and encoded back on writing integer formats.
 * Writes are atomic (temporary + rename). */
#ifndef COH_IMAGE_H
#define COH_IMAGE_H

#include "coh/array.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
  COH_IMAGE_KEEP_ENCODING = 1 << 0, /* no sRGB decode on read / encode on write */
  COH_IMAGE_AS_GREY = 1 << 1,       /* read: convert to one channel (Rec.709 luminance) */
  COH_IMAGE_AS_RGB = 1 << 2, /* read: convert to three channels (grey replicated, alpha dropped) */
};

/* Reads any format OpenImageIO knows; channels as stored (1-4) unless AS_GREY or AS_RGB. */
COH_API coh_status coh_image_read(const char *path, coh_image *out, unsigned flags);
/* Format from the extension. PNG/JPEG: 8-bit, values clamped to [0,1] after sRGB encoding;
 * TIFF: 16-bit; EXR: half. JPEG drops alpha. */
COH_API coh_status coh_image_write(const char *path, const coh_image *img, unsigned flags);

/* sRGB transfer functions (IEC 61966-2-1), exposed for the CLI and tests. */
COH_API float coh_srgb_to_linear(float v);
COH_API float coh_linear_to_srgb(float v);

#ifdef __cplusplus
}
#endif
#endif
