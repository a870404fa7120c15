/* A generated exemplar for tests, self-checks and the demo (no files needed): toroidal cells
 * (Worley) with dark mortar between them and a per-cell tint, like stones or cobbles. */
#include <math.h>
#include <string.h>

#include "core/error.h"
#include "solid/solid_internal.h"

static double unit(uint32_t seed, uint32_t i, uint32_t k) {
  return (double)(solid_hash32(solid_hash32(seed ^ i * 0x9e3779b9u) + k) >> 8) / 16777216.0;
}

coh_status coh_solid_example_exemplar(int width, int height, int channels, uint32_t seed,
                                      coh_image *out) {
  if (!out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "example exemplar: out is NULL");
  memset(out, 0, sizeof *out);
  if (width < 1 || height < 1 || width > 4096 || height > 4096 || (channels != 1 && channels != 3))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "example exemplar: %dx%d with %d channels", width,
                    height, channels);
  coh_status st = (coh_status)coh_image_alloc(out, width, height, channels);
  if (st != COH_SUCCESS) return st;
  const int cells = (width * height) / 160 + 2;
  for (int y = 0; y < height; y++)
    for (int x = 0; x < width; x++) {
      double d1 = 1e30, d2 = 1e30;
      int best = 0;
      for (int c = 0; c < cells; c++) {
        double cx = unit(seed, (uint32_t)c, 0) * width, cy = unit(seed, (uint32_t)c, 1) * height;
        double dx = fabs(x + 0.5 - cx), dy = fabs(y + 0.5 - cy);
        dx = fmin(dx, width - dx);
        dy = fmin(dy, height - dy);
        double d = sqrt(dx * dx + dy * dy);
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = c;
        } else if (d < d2) {
          d2 = d;
        }
      }
      double edge = fmin(1.0, (d2 - d1) / 2.5); /* 0 on the border between two cells */
      double grain = 0.06 * (unit(seed ^ 0x55u, (uint32_t)(x + width * y), 2) - 0.5);
      for (int k = 0; k < channels; k++) {
        double tint = 0.45 + 0.35 * unit(seed, (uint32_t)best, 3 + (uint32_t)k);
        double v = 0.12 + edge * (tint - 0.12) + grain;
        out->pixels[((size_t)x + (size_t)width * (size_t)y) * (size_t)channels + (size_t)k] =
            (float)(v < 0   ? 0
                    : v > 1 ? 1
                            : v);
      }
    }
  return COH_SUCCESS;
}
