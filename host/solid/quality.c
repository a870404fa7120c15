/* The quality figure of §7.5.5: how far slices of a volume are from the exemplar, measured as
 * the distance of random 5x5 slice neighbourhoods (in each exemplar's own orientation) to their
 * nearest neighbourhood in that exemplar, found exhaustively. */
#include <float.h>
#include <math.h>

#include "core/error.h"
#include "solid/solid_internal.h"

coh_status coh_solid_slice_error(const coh_solid_cands *c, const float *volume,
                                 const int32_t size[3], int samples, uint32_t seed, double *error) {
  if (!c || !volume || !size || !error || samples < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid slice error: NULL argument or no samples");
  for (int a = 0; a < 3; a++)
    if (size[a] < SOLID_N)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "solid slice error: the volume needs at least 5 voxels per side (%d)",
                      size[a]);
  const int cc = c->color_channels, ch = c->channels;
  double total = 0.0;
  for (int s = 0; s < samples; s++) {
    int32_t v[3];
    for (int a = 0; a < 3; a++) {
      uint32_t h = solid_hash32(solid_hash32(seed ^ (uint32_t)s * 0x9e3779b9u) + (uint32_t)a);
      v[a] = SOLID_HALF + (int32_t)(h % (uint32_t)(size[a] - 2 * SOLID_HALF));
    }
    for (int e = 0; e < 3; e++) {
      float nb[SOLID_N * SOLID_N * 3];
      int i = 0;
      for (int dv = -SOLID_HALF; dv <= SOLID_HALF; dv++)
        for (int du = -SOLID_HALF; du <= SOLID_HALF; du++) {
          /* E_x (u, v) = (y, z), E_y = (z, x), E_z = (x, y) */
          const int o[3] = {e == 0   ? 0
                            : e == 1 ? dv
                                     : du,
                            e == 0   ? du
                            : e == 1 ? 0
                                     : dv,
                            e == 0   ? dv
                            : e == 1 ? du
                                     : 0};
          const size_t p =
              (size_t)(v[0] + o[0]) +
              (size_t)size[0] * ((size_t)(v[1] + o[1]) + (size_t)size[1] * (size_t)(v[2] + o[2]));
          for (int k = 0; k < cc; k++)
            nb[i++] = 255.0f * volume[p * (size_t)cc + (size_t)k];
        }
      const solid_level *lv = solid_lv(c, 0, e);
      double best = DBL_MAX;
      for (int y = 0; y < lv->h; y++)
        for (int x = 0; x < lv->w; x++) {
          double d = 0.0;
          int j = 0;
          for (int dv = -SOLID_HALF; dv <= SOLID_HALF && d < best; dv++)
            for (int du = -SOLID_HALF; du <= SOLID_HALF; du++) {
              const uint8_t *px = lv->pix + ((size_t)solid_mod(x + du, lv->w) +
                                             (size_t)lv->w * (size_t)solid_mod(y + dv, lv->h)) *
                                                (size_t)ch;
              for (int k = 0; k < cc; k++, j++) {
                double t = (double)px[k] - (double)nb[j];
                d += t * t;
              }
            }
          if (d < best) best = d;
        }
      total += sqrt(best / (SOLID_N * SOLID_N * cc));
    }
  }
  *error = total / (3.0 * samples);
  return COH_SUCCESS;
}
