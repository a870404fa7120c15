/* Cameras: the view frame, the validity check, framing a mesh, and the spec parser. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/error.h"
#include "render/render_internal.h"
#include "core/vec3.h"

#define DEFAULT_FOV_DEG 40.0
#define FRAME_MARGIN 1.05
#define SPEC_MAX 512

int render_frame_of(const coh_render_camera *cam, render_frame *f) {
  for (int i = 0; i < 3; i++)
    f->fwd[i] = cam->target[i] - cam->eye[i];
  double up[3] = {cam->up[0], cam->up[1], cam->up[2]};
  if (!vec3_normalize(f->fwd) || !vec3_normalize(up)) return 0;
  vec3_cross(f->fwd, up, f->right);
  /* sin of the angle between up and the view direction: refuse nearly parallel ones. */
  if (sqrt(vec3_dot(f->right, f->right)) < 1e-6 || !vec3_normalize(f->right)) return 0;
  vec3_cross(f->right, f->fwd, f->up);
  return 1;
}

coh_status coh_render_camera_check(const coh_render_camera *cam) {
  if (!cam) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: no camera");
  for (int i = 0; i < 3; i++)
    if (!isfinite(cam->eye[i]) || !isfinite(cam->target[i]) || !isfinite(cam->up[i]))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render camera: eye, target, up must be finite");
  if (cam->width < 1 || cam->height < 1 || cam->width > COH_RENDER_MAX_SIDE ||
      cam->height > COH_RENDER_MAX_SIDE)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "render camera: image size %dx%d outside 1..%d on a side", cam->width,
                    cam->height, COH_RENDER_MAX_SIDE);
  if (cam->projection == COH_RENDER_PERSPECTIVE) {
    if (!(cam->fov_y_deg > 0.0 && cam->fov_y_deg < 180.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "render camera: field of view %g degrees outside (0, 180)", cam->fov_y_deg);
  } else if (cam->projection == COH_RENDER_ORTHOGRAPHIC) {
    if (!(cam->view_height > 0.0) || !isfinite(cam->view_height))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "render camera: orthographic view height %g must be > 0", cam->view_height);
  } else {
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render camera: unknown projection %d",
                    (int)cam->projection);
  }
  if (!(cam->near_clip >= 0.0) || !isfinite(cam->near_clip))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render camera: near_clip %g must be >= 0",
                    cam->near_clip);
  double d[3] = {cam->target[0] - cam->eye[0], cam->target[1] - cam->eye[1],
                 cam->target[2] - cam->eye[2]};
  if (!(vec3_dot(d, d) > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render camera: eye and target coincide");
  render_frame f;
  if (!render_frame_of(cam, &f))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "render camera: up (%g, %g, %g) is zero or parallel to the view direction",
                    cam->up[0], cam->up[1], cam->up[2]);
  return COH_SUCCESS;
}

/* +y, or +z when the view direction is within about 2.6 degrees of the y axis. */
static void default_up(const double *view_dir, double *up) {
  double v[3] = {view_dir[0], view_dir[1], view_dir[2]};
  int vertical = !vec3_normalize(v) || fabs(v[1]) > 0.999;
  up[0] = 0.0;
  up[1] = vertical ? 0.0 : 1.0;
  up[2] = vertical ? 1.0 : 0.0;
}

coh_status coh_render_camera_frame(const coh_mesh *mesh, const double dir[3],
                                   coh_render_camera *cam) {
  if (!mesh || !dir || !cam) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: frame: NULL");
  if (mesh->vertex_count == 0 || !mesh->positions)
    return coh_fail(COH_ERROR_BAD_INPUT, "render: cannot frame a mesh without vertices");
  double d[3] = {dir[0], dir[1], dir[2]};
  if (!vec3_normalize(d))
    return coh_fail(COH_ERROR_BAD_INPUT, "render: auto camera direction (%g, %g, %g) is zero",
                    dir[0], dir[1], dir[2]);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t v = 0; v < mesh->vertex_count; v++)
    for (int i = 0; i < 3; i++) {
      double p = mesh->positions[3 * v + (size_t)i];
      if (!isfinite(p))
        return coh_fail(COH_ERROR_BAD_INPUT, "render: vertex %zu has a non-finite position", v);
      lo[i] = fmin(lo[i], p);
      hi[i] = fmax(hi[i], p);
    }
  double c[3], r2 = 0.0;
  for (int i = 0; i < 3; i++)
    c[i] = 0.5 * (lo[i] + hi[i]);
  for (size_t v = 0; v < mesh->vertex_count; v++) {
    double e[3];
    for (int i = 0; i < 3; i++)
      e[i] = mesh->positions[3 * v + (size_t)i] - c[i];
    r2 = fmax(r2, vec3_dot(e, e));
  }
  double r = sqrt(r2) * FRAME_MARGIN;
  if (!(r > 0.0)) return coh_fail(COH_ERROR_BAD_INPUT, "render: the mesh is a single point");
  const double aspect = (double)cam->width / (double)(cam->height > 0 ? cam->height : 1);
  double dist;
  if (cam->projection == COH_RENDER_ORTHOGRAPHIC) {
    cam->view_height = 2.0 * r * fmax(1.0, 1.0 / aspect);
    dist = 3.0 * r;
  } else {
    if (!(cam->fov_y_deg > 0.0 && cam->fov_y_deg < 180.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "render: field of view %g degrees outside (0, 180)", cam->fov_y_deg);
    double t = tan(0.5 * cam->fov_y_deg * M_PI / 180.0);
    double half = fmin(atan(t), atan(t * aspect)); /* the narrower half-angle */
    dist = r / sin(half);
  }
  for (int i = 0; i < 3; i++) {
    cam->target[i] = c[i];
    cam->eye[i] = c[i] + dist * d[i];
  }
  return COH_SUCCESS;
}

/* ---- the spec parser ------------------------------------------------------------------------ */

typedef struct spec_part {
  const char *name;
  int count; /* numbers it takes; -1: ortho, 0 or 1 */
  double v[3];
  int given;
} spec_part;

enum { P_EYE, P_AT, P_UP, P_FOV, P_ORTHO, P_AUTO, P_COUNT };

static int parse_number(const char *s, double *out) {
  char *end;
  if (!*s) return 0;
  *out = strtod(s, &end);
  return *end == '\0' && isfinite(*out);
}

static coh_status bad(const char *spec, const char *fmt, ...) COH_PRINTF(2, 3);
static coh_status bad(const char *spec, const char *fmt, ...) {
  char what[SPEC_MAX + 128];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(what, sizeof what, fmt, ap);
  va_end(ap);
  return coh_fail(COH_ERROR_BAD_INPUT, "camera '%s': %s", spec, what);
}

/* Splits buf at commas in place; returns the token count, at most max. */
static int split(char *buf, char **tok, int max) {
  int n = 0;
  char *p = buf;
  while (n < max) {
    tok[n++] = p;
    char *c = strchr(p, ',');
    if (!c) break;
    *c = '\0';
    p = c + 1;
  }
  return n;
}

static coh_status parse_parts(const char *spec, char **tok, int ntok, spec_part *parts) {
  for (int t = 0; t < ntok;) {
    char *colon = strchr(tok[t], ':');
    if (colon) *colon = '\0';
    int p = 0;
    while (p < P_COUNT && strcmp(parts[p].name, tok[t]) != 0)
      p++;
    if (p == P_COUNT) {
      if (colon) *colon = ':';
      double x;
      if (parse_number(tok[t], &x))
        return bad(spec, "unexpected number '%s' (a part takes only its own count)", tok[t]);
      return bad(spec, "unknown part '%s' (expected eye:, at:, up:, fov:, ortho, auto:)", tok[t]);
    }
    spec_part *part = &parts[p];
    if (part->given) return bad(spec, "'%s' given twice", part->name);
    part->given = 1;
    const char *first = colon ? colon + 1 : NULL;
    t++;
    if (part->count < 0) { /* ortho or ortho:H */
      part->v[0] = 0.0;
      if (first && (!parse_number(first, &part->v[0]) || !(part->v[0] > 0.0)))
        return bad(spec, "'ortho:%s' is not a view height > 0", first);
      continue;
    }
    if (!first || !*first)
      return bad(spec, "'%s' needs %d number(s) after the colon", part->name, part->count);
    for (int k = 0; k < part->count; k++) {
      const char *s = k == 0 ? first : NULL;
      if (k > 0) {
        if (t >= ntok || strchr(tok[t], ':'))
          return bad(spec, "'%s' needs %d comma-separated numbers", part->name, part->count);
        s = tok[t++];
      }
      if (!parse_number(s, &part->v[k]))
        return bad(spec, "'%s' has '%s', which is not a finite number", part->name, s);
    }
  }
  return COH_SUCCESS;
}

coh_status coh_render_camera_parse(const char *spec, const coh_mesh *mesh, int width, int height,
                                   coh_render_camera *out) {
  if (!spec || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "render: camera spec: NULL");
  if (!*spec) return coh_fail(COH_ERROR_BAD_INPUT, "camera spec is empty");
  if (strlen(spec) >= SPEC_MAX)
    return coh_fail(COH_ERROR_BAD_INPUT, "camera spec is longer than %d characters", SPEC_MAX - 1);
  char buf[SPEC_MAX];
  char *tok[SPEC_MAX / 2 + 1];
  memcpy(buf, spec, strlen(spec) + 1);
  int ntok = split(buf, tok, SPEC_MAX / 2 + 1);
  spec_part parts[P_COUNT] = {{"eye", 3, {0}, 0}, {"at", 3, {0}, 0},     {"up", 3, {0}, 0},
                              {"fov", 1, {0}, 0}, {"ortho", -1, {0}, 0}, {"auto", 3, {0}, 0}};
  coh_status st = parse_parts(spec, tok, ntok, parts);
  if (st != COH_SUCCESS) return st;
  const int is_auto = parts[P_AUTO].given;
  if (is_auto && (parts[P_EYE].given || parts[P_AT].given))
    return bad(spec, "'auto:' excludes 'eye:' and 'at:'");
  if (!is_auto && !(parts[P_EYE].given && parts[P_AT].given))
    return bad(spec, "give both 'eye:X,Y,Z' and 'at:X,Y,Z', or 'auto:DX,DY,DZ'");
  if (parts[P_FOV].given && parts[P_ORTHO].given)
    return bad(spec, "'fov:' and 'ortho' exclude each other");
  if (!is_auto && parts[P_ORTHO].given && parts[P_ORTHO].v[0] == 0.0)
    return bad(spec, "'ortho' needs a view height (ortho:H) unless the camera is 'auto:'");
  if (parts[P_FOV].given && !(parts[P_FOV].v[0] > 0.0 && parts[P_FOV].v[0] < 180.0))
    return bad(spec, "'fov:' must lie in (0, 180) degrees");
  coh_render_camera cam;
  memset(&cam, 0, sizeof cam);
  cam.width = width;
  cam.height = height;
  cam.projection = parts[P_ORTHO].given ? COH_RENDER_ORTHOGRAPHIC : COH_RENDER_PERSPECTIVE;
  cam.fov_y_deg = parts[P_FOV].given ? parts[P_FOV].v[0] : DEFAULT_FOV_DEG;
  cam.view_height = parts[P_ORTHO].v[0];
  double view_dir[3];
  if (is_auto) {
    for (int i = 0; i < 3; i++)
      view_dir[i] = -parts[P_AUTO].v[i];
    if (!(vec3_dot(view_dir, view_dir) > 0.0)) return bad(spec, "'auto:' direction is zero");
  } else {
    for (int i = 0; i < 3; i++) {
      cam.eye[i] = parts[P_EYE].v[i];
      cam.target[i] = parts[P_AT].v[i];
      view_dir[i] = cam.target[i] - cam.eye[i];
    }
    if (!(vec3_dot(view_dir, view_dir) > 0.0))
      return bad(spec, "'eye:' and 'at:' are the same point");
  }
  if (parts[P_UP].given) {
    memcpy(cam.up, parts[P_UP].v, sizeof cam.up);
    double c[3], u[3] = {cam.up[0], cam.up[1], cam.up[2]},
                 v[3] = {view_dir[0], view_dir[1], view_dir[2]};
    if (!vec3_normalize(u) || !vec3_normalize(v) ||
        (vec3_cross(u, v, c), sqrt(vec3_dot(c, c)) < 1e-6))
      return bad(spec, "'up:' is zero or parallel to the view direction");
  } else {
    default_up(view_dir, cam.up);
  }
  if (is_auto) {
    if (!mesh) return bad(spec, "an 'auto:' camera needs the mesh to frame");
    const int keep_height = parts[P_ORTHO].v[0] > 0.0;
    const double height_given = cam.view_height;
    st = coh_render_camera_frame(mesh, parts[P_AUTO].v, &cam);
    if (st != COH_SUCCESS) return st;
    if (keep_height) cam.view_height = height_given;
  }
  st = coh_render_camera_check(&cam);
  if (st != COH_SUCCESS) return coh_fail_context(COH_ERROR_BAD_INPUT, "camera '%s'", spec);
  *out = cam;
  return COH_SUCCESS;
}
