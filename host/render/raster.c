/* The rasteriser: triangles to camera space, clipped against the near plane and a guard band,
 * projected and snapped to 1/256 pixel, then scanned row by row with integer edge functions and
 * the top-left rule (so that triangles sharing an edge cover each pixel centre exactly once), a
 * z-buffer, and perspective-correct barycentric interpolation of the vertex colours.
 *
 * Why fixed point: with floating-point edge functions the two triangles of a shared edge round
 * differently, and pixel centres on or near the edge (or near a vertex shared by a fan) can be
 * covered twice or not at all. Integer edge functions of the same snapped vertices are exact, and
 * the top-left rule settles the exact ties. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "render/render_internal.h"
#include "core/vec3.h"

#define SUBPIXEL_BITS 8
#define SUBPIXEL (1 << SUBPIXEL_BITS)
/* Clipped polygons: a triangle clipped by the 5 planes has at most 3 + 5 vertices. */
#define CLIP_PLANES 5
#define CLIP_MAX (3 + CLIP_PLANES)

typedef struct cvert {
  double p[3];   /* camera coordinates */
  double rgb[3]; /* colour (headlight already applied) */
} cvert;

typedef struct svert {
  int64_t x, y;  /* snapped screen position, 1/SUBPIXEL pixel */
  double z, q;   /* camera depth; q = 1/z (perspective) or 1 (orthographic) */
  double rgb[3]; /* colour */
} svert;

typedef struct raster {
  int w, h, persp, two_sided;
  double k; /* pixels per unit at depth 1 (perspective) or per unit (orthographic) */
  double plane[CLIP_PLANES][4]; /* inside: a x + b y + c z + d >= 0 */
  int64_t limit;                /* |snapped coordinate| bound (guard band), subpixels */
  float *rgb;                   /* w*h*3 */
  float *depth;                 /* w*h */
  int *ids;
  unsigned *counts;
} raster;

static double plane_eval(const double *pl, const double *p) {
  return pl[0] * p[0] + pl[1] * p[1] + pl[2] * p[2] + pl[3];
}

/* Lexicographic order of positions: the clip point of an edge is computed from its endpoints in
 * this order, so that the two triangles sharing the edge get the bit-identical point. */
static int before(const cvert *a, const cvert *b) {
  for (int i = 0; i < 3; i++)
    if (a->p[i] != b->p[i]) return a->p[i] < b->p[i];
  return 0;
}

static cvert clip_point(const double *pl, const cvert *a, const cvert *b) {
  if (before(b, a)) {
    const cvert *t = a;
    a = b;
    b = t;
  }
  double da = plane_eval(pl, a->p), db = plane_eval(pl, b->p);
  double t = da / (da - db);
  cvert r;
  for (int i = 0; i < 3; i++) {
    r.p[i] = a->p[i] + t * (b->p[i] - a->p[i]);
    r.rgb[i] = a->rgb[i] + t * (b->rgb[i] - a->rgb[i]);
  }
  return r;
}

/* Sutherland-Hodgman against one plane; returns the new vertex count. */
static int clip_polygon(const double *pl, const cvert *in, int n, cvert *out) {
  int m = 0;
  for (int i = 0; i < n; i++) {
    const cvert *a = &in[i], *b = &in[(i + 1) % n];
    int ia = plane_eval(pl, a->p) >= 0.0, ib = plane_eval(pl, b->p) >= 0.0;
    if (ia) out[m++] = *a;
    if (ia != ib) out[m++] = clip_point(pl, a, b);
  }
  return m;
}

static svert project(const raster *r, const cvert *c) {
  svert s;
  double z = c->p[2];
  double f = r->persp ? r->k / z : r->k;
  double sx = 0.5 * r->w + c->p[0] * f, sy = 0.5 * r->h - c->p[1] * f;
  double lim = (double)r->limit;
  /* The clip keeps points inside the guard band up to rounding; the clamp only absorbs that. */
  sx = fmin(fmax(sx * SUBPIXEL, -lim), lim);
  sy = fmin(fmax(sy * SUBPIXEL, -lim), lim);
  s.x = (int64_t)llrint(sx);
  s.y = (int64_t)llrint(sy);
  s.z = z;
  s.q = r->persp ? 1.0 / z : 1.0;
  memcpy(s.rgb, c->rgb, sizeof s.rgb);
  return s;
}

static int64_t floor_div(int64_t a, int64_t b) { /* b > 0 */
  int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

/* Top-left rule for an edge a->b of a triangle wound clockwise on screen (y down): top edges run
 * in +x, left edges run up (-y). Pixel centres exactly on such an edge are inside. */
static int top_left(const svert *a, const svert *b) {
  int64_t dx = b->x - a->x, dy = b->y - a->y;
  return dy < 0 || (dy == 0 && dx > 0);
}

static int64_t edge(const svert *a, const svert *b, int64_t px, int64_t py) {
  return (b->x - a->x) * (py - a->y) - (b->y - a->y) * (px - a->x);
}

static void draw_triangle(raster *r, svert v0, svert v1, svert v2, int id) {
  int64_t area = edge(&v0, &v1, v2.x, v2.y);
  if (area == 0) return;
  /* area < 0: counter-clockwise on screen, i.e. seen from the front (counter-clockwise from
   * outside in the mesh). Rewind back faces, when drawn, to the same orientation. */
  if (area > 0 && !r->two_sided) return;
  if (area < 0) {
    svert t = v1;
    v1 = v2;
    v2 = t;
    area = -area;
  }
  const svert *v[3] = {&v0, &v1, &v2};
  int64_t lo_x = v0.x, hi_x = v0.x, lo_y = v0.y, hi_y = v0.y;
  for (int i = 1; i < 3; i++) {
    lo_x = v[i]->x < lo_x ? v[i]->x : lo_x;
    hi_x = v[i]->x > hi_x ? v[i]->x : hi_x;
    lo_y = v[i]->y < lo_y ? v[i]->y : lo_y;
    hi_y = v[i]->y > hi_y ? v[i]->y : hi_y;
  }
  /* Pixel i has its centre at i*SUBPIXEL + SUBPIXEL/2. */
  const int64_t half = SUBPIXEL / 2;
  int64_t i0 = -floor_div(-(lo_x - half), SUBPIXEL), i1 = floor_div(hi_x - half, SUBPIXEL);
  int64_t j0 = -floor_div(-(lo_y - half), SUBPIXEL), j1 = floor_div(hi_y - half, SUBPIXEL);
  if (i0 < 0) i0 = 0;
  if (j0 < 0) j0 = 0;
  if (i1 > r->w - 1) i1 = r->w - 1;
  if (j1 > r->h - 1) j1 = r->h - 1;
  if (i0 > i1 || j0 > j1) return;
  /* Edge e is opposite vertex e; its value at a point is area * (barycentric weight of e). A
   * pixel is inside when every e >= bias (0 on top-left edges, 1 elsewhere: integers). */
  const svert *ea[3] = {&v1, &v2, &v0}, *eb[3] = {&v2, &v0, &v1};
  int64_t bias[3], step_x[3], row[3];
  const int64_t px0 = i0 * SUBPIXEL + half, py0 = j0 * SUBPIXEL + half;
  for (int e = 0; e < 3; e++) {
    bias[e] = top_left(ea[e], eb[e]) ? 0 : 1;
    step_x[e] = -(eb[e]->y - ea[e]->y) * SUBPIXEL;
    row[e] = edge(ea[e], eb[e], px0, py0);
  }
  const double inv_area = 1.0 / (double)area;
  for (int64_t j = j0; j <= j1; j++) {
    int64_t e0 = row[0], e1 = row[1], e2 = row[2];
    for (int64_t i = i0; i <= i1; i++, e0 += step_x[0], e1 += step_x[1], e2 += step_x[2]) {
      if (e0 < bias[0] || e1 < bias[1] || e2 < bias[2]) continue;
      size_t p = (size_t)j * (size_t)r->w + (size_t)i;
      if (r->counts) r->counts[p]++;
      /* Perspective-correct: weights linear in screen space times 1/z, renormalised. */
      double w0 = (double)e0 * inv_area * v0.q, w1 = (double)e1 * inv_area * v1.q,
             w2 = (double)e2 * inv_area * v2.q;
      double s = w0 + w1 + w2;
      double z = r->persp ? 1.0 / s
                          : ((double)e0 * v0.z + (double)e1 * v1.z + (double)e2 * v2.z) * inv_area;
      if (!(z < (double)r->depth[p])) continue;
      r->depth[p] = (float)z;
      for (int c = 0; c < 3; c++)
        r->rgb[3 * p + (size_t)c] = (float)((w0 * v0.rgb[c] + w1 * v1.rgb[c] + w2 * v2.rgb[c]) / s);
      if (r->ids) r->ids[p] = id;
    }
    for (int e = 0; e < 3; e++)
      row[e] += (eb[e]->x - ea[e]->x) * SUBPIXEL;
  }
}

static void setup_planes(raster *r, double near) {
  /* Guard band: G pixels beyond each image border. Snapped coordinates stay below
   * (max side + 2G) * SUBPIXEL < 2^25, so edge functions (products of two differences) fit. */
  const double g = 2.0 * (r->w > r->h ? r->w : r->h);
  const double hx = 0.5 * r->w + g, hy = 0.5 * r->h + g;
  r->limit = (int64_t)((hx + 0.5 * r->w + 1.0) * SUBPIXEL);
  if ((int64_t)((hy + 0.5 * r->h + 1.0) * SUBPIXEL) > r->limit)
    r->limit = (int64_t)((hy + 0.5 * r->h + 1.0) * SUBPIXEL);
  const double pl[CLIP_PLANES][4] = {
      {0, 0, 1, -near},
      /* screen x >= -g:  w/2 + x k/z >= -g  <=>  k x + (w/2 + g) z >= 0 (perspective) */
      {r->k, 0, r->persp ? hx : 0, r->persp ? 0 : hx},
      {-r->k, 0, r->persp ? hx : 0, r->persp ? 0 : hx},
      {0, -r->k, r->persp ? hy : 0, r->persp ? 0 : hy},
      {0, r->k, r->persp ? hy : 0, r->persp ? 0 : hy},
  };
  memcpy(r->plane, pl, sizeof pl);
}

static coh_status check_inputs(const coh_mesh *mesh, const float *rgb) {
  coh_status st = render_check_mesh(mesh, "render");
  if (st != COH_SUCCESS) return st;
  for (size_t i = 0; rgb && i < 3 * mesh->vertex_count; i++)
    if (!isfinite(rgb[i]))
      return coh_fail(COH_ERROR_BAD_INPUT, "render: vertex %zu has a non-finite colour", i / 3);
  return COH_SUCCESS;
}

/* Every vertex to camera coordinates once per frame (cam: 3 doubles a vertex), with the clip
 * planes it is outside of (bit pl of outside[v]); triangles then only gather their corners. */
static void vertices_to_camera(const coh_mesh *mesh, const coh_render_camera *cam,
                               const render_frame *f, const raster *r, double *cam_pos,
                               unsigned char *outside) {
  for (size_t v = 0; v < mesh->vertex_count; v++) {
    const float *p = mesh->positions + 3 * v;
    const double d[3] = {p[0] - cam->eye[0], p[1] - cam->eye[1], p[2] - cam->eye[2]};
    double *c = cam_pos + 3 * v;
    c[0] = vec3_dot(d, f->right);
    c[1] = vec3_dot(d, f->up);
    c[2] = vec3_dot(d, f->fwd);
    unsigned char bits = 0;
    for (int pl = 0; pl < CLIP_PLANES; pl++)
      if (!(plane_eval(r->plane[pl], c) >= 0.0)) bits |= (unsigned char)(1u << pl);
    outside[v] = bits;
  }
}

/* Headlight factors at the three corners: |cos| between the face normal and the direction from
 * each corner to the eye (camera coordinates), so that coplanar neighbours shade continuously. */
static void headlight_shade(cvert *c, int persp, double headlight) {
  double a[3], b[3], n[3];
  for (int i = 0; i < 3; i++) {
    a[i] = c[1].p[i] - c[0].p[i];
    b[i] = c[2].p[i] - c[0].p[i];
  }
  vec3_cross(a, b, n);
  const double nn = sqrt(vec3_dot(n, n));
  for (int k = 0; k < 3; k++) {
    double e[3] = {0.0, 0.0, -1.0};
    if (persp)
      for (int i = 0; i < 3; i++)
        e[i] = -c[k].p[i];
    const double ee = sqrt(vec3_dot(e, e));
    const double cosine = nn > 0.0 && ee > 0.0 ? fabs(vec3_dot(n, e)) / (nn * ee) : 0.0;
    const double shade = 1.0 - headlight + headlight * cosine;
    for (int i = 0; i < 3; i++)
      c[k].rgb[i] *= shade;
  }
}

coh_status coh_render_mesh(const coh_mesh *mesh, const float *vertex_rgb,
                           const coh_render_camera *cam, const coh_render_options *opt,
                           coh_image *out) {
  if (!mesh || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: NULL mesh or image");
  memset(out, 0, sizeof *out);
  const coh_render_options defaults = {{0.0f, 0.0f, 0.0f}, COH_RENDER_CULL_BACK, 0.0, NULL, NULL};
  if (!opt) opt = &defaults;
  coh_status st = coh_render_camera_check(cam);
  if (st != COH_SUCCESS) return st;
  if (!(opt->headlight >= 0.0 && opt->headlight <= 1.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: headlight %g outside [0, 1]",
                    opt->headlight);
  for (int c = 0; c < 3; c++)
    if (!isfinite(opt->background[c]))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: background colour must be finite");
  if (opt->triangle_ids && mesh->triangle_count > (size_t)INT32_MAX)
    return coh_fail(COH_ERROR_UNSUPPORTED, "render: triangle ids need fewer than 2^31 triangles");
  const float *colors = vertex_rgb ? vertex_rgb : mesh->colors;
  st = check_inputs(mesh, colors);
  if (st != COH_SUCCESS) return st;
  render_frame f;
  render_frame_of(cam, &f); /* checked above */
  raster r;
  memset(&r, 0, sizeof r);
  r.w = cam->width;
  r.h = cam->height;
  r.persp = cam->projection == COH_RENDER_PERSPECTIVE;
  r.two_sided = opt->back_faces == COH_RENDER_TWO_SIDED;
  r.k = r.persp ? 0.5 * r.h / tan(0.5 * cam->fov_y_deg * M_PI / 180.0) : r.h / cam->view_height;
  double dist = 0.0;
  for (int i = 0; i < 3; i++)
    dist += (cam->target[i] - cam->eye[i]) * (cam->target[i] - cam->eye[i]);
  setup_planes(&r, cam->near_clip > 0.0 ? cam->near_clip : 1e-3 * sqrt(dist));
  const size_t pixels = (size_t)r.w * (size_t)r.h;
  double *cam_pos = NULL;
  unsigned char *outside = NULL;
  COH_TRY(st, coh_image_alloc(out, r.w, r.h, 3));
  r.rgb = out->pixels;
  r.depth = coh_malloc(pixels * sizeof(float), "render: depth buffer");
  cam_pos = coh_calloc(mesh->vertex_count, 3 * sizeof(double), "render: camera-space vertices");
  outside = coh_malloc(mesh->vertex_count, "render: vertex clip codes");
  if (!r.depth || !cam_pos || !outside) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t p = 0; p < pixels; p++) {
    r.depth[p] = INFINITY;
    memcpy(r.rgb + 3 * p, opt->background, 3 * sizeof(float));
  }
  r.ids = opt->triangle_ids;
  r.counts = opt->fragment_counts;
  if (r.ids)
    for (size_t p = 0; p < pixels; p++)
      r.ids[p] = -1;
  if (r.counts) memset(r.counts, 0, pixels * sizeof(unsigned));
  vertices_to_camera(mesh, cam, &f, &r, cam_pos, outside);
  for (size_t t = 0; t < mesh->triangle_count; t++) {
    cvert poly[CLIP_MAX], tmp[CLIP_MAX];
    unsigned outside_all = (1u << CLIP_PLANES) - 1, outside_any = 0;
    for (int k = 0; k < 3; k++) {
      unsigned v = mesh->triangles[3 * t + (size_t)k];
      memcpy(poly[k].p, cam_pos + 3 * (size_t)v, sizeof poly[k].p);
      for (int c = 0; c < 3; c++)
        poly[k].rgb[c] = colors ? colors[3 * (size_t)v + (size_t)c] : 1.0;
      outside_all &= outside[v];
      outside_any |= outside[v];
    }
    if (outside_all) continue; /* every corner outside one plane */
    const int clipped = outside_any != 0;
    if (opt->headlight > 0.0) headlight_shade(poly, r.persp, opt->headlight);
    int n = 3;
    if (clipped)
      for (int pl = 0; pl < CLIP_PLANES && n >= 3; pl++) {
        n = clip_polygon(r.plane[pl], poly, n, tmp);
        memcpy(poly, tmp, (size_t)n * sizeof(cvert));
      }
    if (n < 3) continue;
    svert s[CLIP_MAX];
    for (int k = 0; k < n; k++)
      s[k] = project(&r, &poly[k]);
    for (int k = 1; k + 1 < n; k++)
      draw_triangle(&r, s[0], s[k], s[k + 1], (int)t);
  }
cleanup:
  free(r.depth);
  free(cam_pos);
  free(outside);
  if (st != COH_SUCCESS) coh_image_free(out);
  return st;
}

void coh_render_expose(coh_image *img, double stops) {
  if (!img || !img->pixels) return;
  const float scale = (float)pow(2.0, stops);
  const int colour = img->channels == 2 || img->channels == 4 ? img->channels - 1 : img->channels;
  const size_t n = (size_t)img->width * (size_t)img->height;
  for (size_t p = 0; p < n; p++)
    for (int c = 0; c < colour; c++)
      img->pixels[p * (size_t)img->channels + (size_t)c] *= scale;
}
