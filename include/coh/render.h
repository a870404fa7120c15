/* A small viewer for coloured triangle meshes (docs/render.md): a camera, a parser for camera
 * specs given on a command line, a scanline z-buffer rasteriser with perspective-correct Gouraud
 * colours and watertight (top-left) coverage, and per-vertex colours from scattered coloured
 * samples with normals. Host only: it shows results, it computes none. Lengths are in the mesh's
 * own units. */
#ifndef COH_RENDER_H
#define COH_RENDER_H

#include <stddef.h>

#include "coh/array.h"
#include "coh/mesh.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The largest image side coh_render_mesh accepts. */
#define COH_RENDER_MAX_SIDE 16384

typedef enum coh_render_projection {
  COH_RENDER_PERSPECTIVE = 0,
  COH_RENDER_ORTHOGRAPHIC = 1,
} coh_render_projection;

/* A pinhole (or orthographic) camera looking from eye at target; up need not be orthogonal to
 * the view direction, only not parallel to it. The image plane is centred on the view axis; rows
 * run top to bottom, pixel (i, j) has its centre at (i + 0.5, j + 0.5). */
typedef struct coh_render_camera {
  double eye[3], target[3], up[3];
  coh_render_projection projection;
  double fov_y_deg;   /* perspective: vertical field of view in degrees, in (0, 180) */
  double view_height; /* orthographic: height of the view in mesh units, > 0 */
  double near_clip;   /* distance of the near plane along the view axis; 0: 1e-3 |target-eye| */
  int width, height;  /* pixels, 1 .. COH_RENDER_MAX_SIDE */
} coh_render_camera;

typedef enum coh_render_back_faces {
  COH_RENDER_CULL_BACK = 0, /* skip triangles seen from behind (closed, outward-facing meshes) */
  COH_RENDER_TWO_SIDED = 1, /* draw them too */
} coh_render_back_faces;

/* Zero-initialised options are the defaults: black background, back faces culled, colours as
 * given (they are radiance), no diagnostics. */
typedef struct coh_render_options {
  float background[3];
  coh_render_back_faces back_faces;
  /* Headlight shading: colour *= (1 - headlight) + headlight * |cos| of the angle between the
   * face normal and the direction from the vertex to the eye, interpolated like the colours. 0
   * (default) shows the colours as they are. */
  double headlight;
  /* Optional diagnostic outputs, width*height each, NULL for none. triangle_ids: the index of
   * the triangle seen at each pixel, -1 for background. fragment_counts: how many triangle
   * fragments covered each pixel centre before the depth test (overdraw; 1 per pixel on a
   * watertight surface seen face-on). */
  int *triangle_ids;
  unsigned *fragment_counts;
} coh_render_options;

/* COH_ERROR_INVALID_ARGUMENT naming the bad field when the camera cannot be used. */
COH_API coh_status coh_render_camera_check(const coh_render_camera *cam);

/* Places cam's eye and target so that the whole mesh is in view, seen from direction dir (from
 * the object towards the eye; need not be unit). Keeps cam's projection, fov_y_deg, up and size;
 * an orthographic camera also gets view_height. The frame holds the bounding sphere of the
 * vertices about their bounding-box centre, with a 5% margin. */
COH_API coh_status coh_render_camera_frame(const coh_mesh *mesh, const double dir[3],
                                           coh_render_camera *cam);

/* Parses a camera spec of comma-separated parts (docs/render.md):
 *   eye:X,Y,Z,at:X,Y,Z[,up:X,Y,Z][,fov:D | ,ortho:H]
 *   auto:DX,DY,DZ[,up:X,Y,Z][,fov:D | ,ortho | ,ortho:H]     (frames mesh; needs mesh)
 * Defaults: perspective, fov 40 degrees, up +y (+z when the view is along y). width, height:
 * the image size. COH_ERROR_BAD_INPUT naming the bad part on malformed specs. */
COH_API coh_status coh_render_camera_parse(const char *spec, const coh_mesh *mesh, int width,
                                           int height, coh_render_camera *out);

/* Renders mesh with colours vertex_rgb (3 linear floats per vertex, any finite values; NULL:
 * mesh->colors, else white) into out, allocated here as a width x height RGB image of linear
 * radiance (free with coh_image_free). opt may be NULL for the defaults. */
COH_API coh_status coh_render_mesh(const coh_mesh *mesh, const float *vertex_rgb,
                                   const coh_render_camera *cam, const coh_render_options *opt,
                                   coh_image *out);

/* Tone mapping for viewing: multiplies the colour channels (not alpha) by 2^stops. Clamping and
 * the sRGB encoding happen in coh_image_write for PNG/JPEG; EXR stays linear. */
COH_API void coh_render_expose(coh_image *img, double stops);

/* Per-vertex values from scattered samples (e.g. polygrid boundary nodes on the surface): each
 * vertex takes the inverse-distance-weighted mean, w = 1/(d^2 + eps^2) with eps = 1e-6 of the
 * samples' bounding-box diagonal, of its k nearest samples whose normal agrees with the vertex
 * normal (dot > 0; area-weighted face normals; a vertex without triangles agrees with all). When
 * no sample at all agrees, the k nearest regardless of normal. positions, normals: 3 floats per
 * sample (normals need not be unit); values: `channels` floats per sample; vertex_values:
 * `channels` floats per mesh vertex, written here. 1 <= k <= 64, 1 <= channels <= 16. */
COH_API coh_status coh_render_vertex_colors_from_points(const coh_mesh *mesh, size_t sample_count,
                                                        const float *positions,
                                                        const float *normals, const float *values,
                                                        int channels, int k, float *vertex_values);

#ifdef __cplusplus
}
#endif
#endif
