/* Internal to host/render: the camera's orthonormal frame, shared by the parser and the
 * rasteriser, and the mesh check shared by the rasteriser and the colour transfer. */
#ifndef COH_RENDER_INTERNAL_H
#define COH_RENDER_INTERNAL_H

#include "coh/render.h"

/* The view frame: fwd from eye towards target, right = fwd x up, up' = right x fwd (unit). A
 * point p has camera coordinates (dot(p-eye, right), dot(p-eye, up'), dot(p-eye, fwd)). */
typedef struct render_frame {
  double right[3], up[3], fwd[3];
} render_frame;

/* 0 when eye == target or up is parallel to the view direction (or not finite). */
int render_frame_of(const coh_render_camera *cam, render_frame *f);

/* Positions and triangles present, every triangle's vertices in range, every position finite;
 * messages start with `what` (mesh_check.c). */
coh_status render_check_mesh(const coh_mesh *mesh, const char *what);

#endif
