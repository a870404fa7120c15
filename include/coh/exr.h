/* OpenEXR images through the OpenEXR Core C API: 1-4 channels, half or float, scanline or tiled
 * on reading. Channels map to the image as: 1 = Y (or the single channel present), 2 = Y,A,
 * 3 = R,G,B, 4 = R,G,B,A. Writes are atomic (temporary + rename). */
#ifndef COH_EXR_H
#define COH_EXR_H

#include "coh/array.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum coh_exr_pixel { COH_EXR_HALF, COH_EXR_FLOAT } coh_exr_pixel;

COH_API coh_status coh_exr_read(const char *path, coh_image *out);
COH_API coh_status coh_exr_write(const char *path, const coh_image *img, coh_exr_pixel pixel_type);

#ifdef __cplusplus
}
#endif
#endif
