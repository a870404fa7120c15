/* Internal: the polygrid relaxation ops (kernels/polygrid_relax.cl, twins in relax_ref.c) and
 * the packing arithmetic they share. */
#ifndef COH_POLYGRID_INTERNAL_H
#define COH_POLYGRID_INTERNAL_H

#include "coh/polygrid.h"
#include "runtime/op.h"

/* The local cell (within its block) of entry f = u + R v of face d (axis d/2, side d%2); u, v run
 * along the other two axes in increasing order. Same arithmetic as the kernel. */
static inline size_t coh_polygrid_face_cell(int R, int d, int f) {
  const int a = d / 2, u = f % R, v = f / R, side = d % 2 ? R - 1 : 0;
  int loc[3];
  loc[a] = side;
  loc[a == 0 ? 1 : 0] = u;
  loc[a == 2 ? 1 : 2] = v;
  return (size_t)loc[0] + (size_t)R * ((size_t)loc[1] + (size_t)R * (size_t)loc[2]);
}

coh_status coh_polygrid_relax_interior_ref(const coh_arg *args, const coh_range *range);
coh_status coh_polygrid_relax_boundary_ref(const coh_arg *args, const coh_range *range);

#endif
