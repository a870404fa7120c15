/* Camera specs: the good forms give the stated camera (defaults included), the bad ones
 * COH_ERROR_BAD_INPUT with a message naming the bad part. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "render/render_testlib.h"

static int near3(const double *a, double x, double y, double z) {
  return fabs(a[0] - x) < 1e-12 && fabs(a[1] - y) < 1e-12 && fabs(a[2] - z) < 1e-12;
}

static void test_good(const coh_mesh *mesh) {
  coh_render_camera c;
  CHECK_OK(coh_render_camera_parse("eye:0,0,5,at:0,0,0", NULL, 64, 48, &c));
  CHECK(near3(c.eye, 0, 0, 5) && near3(c.target, 0, 0, 0) && near3(c.up, 0, 1, 0));
  CHECK(c.projection == COH_RENDER_PERSPECTIVE && c.fov_y_deg == 40.0 && c.width == 64 &&
        c.height == 48 && c.near_clip == 0.0);
  CHECK_OK(coh_render_camera_parse("eye:0,5,0,at:0,0,0", NULL, 64, 48, &c));
  CHECK(near3(c.up, 0, 0, 1), "looking along y: up defaults to +z, got %g %g %g", c.up[0], c.up[1],
        c.up[2]);
  CHECK_OK(coh_render_camera_parse("eye:1.5,-2,3e1,at:0.25,0,-1,up:0,0,1,fov:60", NULL, 8, 8, &c));
  CHECK(near3(c.eye, 1.5, -2, 30) && near3(c.target, 0.25, 0, -1) && near3(c.up, 0, 0, 1) &&
        c.fov_y_deg == 60.0);
  CHECK_OK(coh_render_camera_parse("at:0,0,0,ortho:2.5,eye:0,0,5", NULL, 8, 8, &c));
  CHECK(c.projection == COH_RENDER_ORTHOGRAPHIC && c.view_height == 2.5 && near3(c.eye, 0, 0, 5),
        "parts in any order");
  /* auto: the eye lies on the ray from the bounding-box centre along the direction. */
  const double centre[3] = {1.0, 2.0, -3.0};
  CHECK_OK(coh_render_camera_parse("auto:0,0,1", mesh, 64, 64, &c));
  CHECK(near3(c.target, centre[0], centre[1], centre[2]) && fabs(c.eye[0] - 1.0) < 1e-9 &&
            fabs(c.eye[1] - 2.0) < 1e-9 && c.eye[2] > -3.0 + 1.5,
        "auto eye %g %g %g", c.eye[0], c.eye[1], c.eye[2]);
  /* The sphere (radius 1.5, plus 5%) just fits the 40-degree view: distance r / sin(20 deg). */
  double dist = c.eye[2] + 3.0;
  CHECK(fabs(dist - 1.5 * 1.05 / sin(20.0 * M_PI / 180.0)) < 1e-4, "auto distance %g", dist);
  CHECK_OK(coh_render_camera_parse("auto:1,1,1,ortho", mesh, 100, 50, &c));
  CHECK(c.projection == COH_RENDER_ORTHOGRAPHIC && fabs(c.view_height - 2 * 1.5 * 1.05) < 1e-4,
        "wide image: the view height holds the sphere (%g)", c.view_height);
  CHECK(fabs((c.eye[0] - c.target[0]) - (c.eye[2] - c.target[2])) < 1e-9 &&
        fabs((c.eye[1] - c.target[1]) - (c.eye[2] - c.target[2])) < 1e-9);
  CHECK_OK(coh_render_camera_parse("auto:1,1,1,ortho", mesh, 50, 100, &c));
  CHECK(fabs(c.view_height - 4 * 1.5 * 1.05) < 1e-4, "tall image: doubled (%g)", c.view_height);
  CHECK_OK(coh_render_camera_parse("auto:0,-1,0,ortho:7", mesh, 50, 100, &c));
  CHECK(c.view_height == 7.0 && near3(c.up, 0, 0, 1) && c.eye[1] < 2.0);
  CHECK_OK(coh_render_camera_parse("auto:0,0,-1,up:1,0,0,fov:20", mesh, 50, 100, &c));
  CHECK(near3(c.up, 1, 0, 0) && c.fov_y_deg == 20.0 && c.eye[2] < -3.0);
}

static void expect_bad(const char *spec, const coh_mesh *mesh, int w, int h, const char *words) {
  coh_render_camera c;
  CHECK_FAILS_WITH(coh_render_camera_parse(spec, mesh, w, h, &c), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), words) != NULL, "'%s': message '%s' lacks '%s'", spec,
        coh_last_error(), words);
}

static void test_bad(const coh_mesh *mesh) {
  expect_bad("", NULL, 8, 8, "empty");
  expect_bad("eye:0,0", NULL, 8, 8, "'eye' needs 3");
  expect_bad("eye:0,0,5", NULL, 8, 8, "'at:X,Y,Z'");
  expect_bad("eye:0,0,5,at:0,0,x", NULL, 8, 8, "'at' has 'x'");
  expect_bad("eye:0,0,5,at:0,0,0,fov:200", NULL, 8, 8, "'fov:'");
  expect_bad("eye:0,0,5,at:0,0,0,fov:", NULL, 8, 8, "'fov' needs 1");
  expect_bad("eye:0,0,5,at:0,0,0,zoom:2", NULL, 8, 8, "unknown part 'zoom:2'");
  expect_bad("eye:0,0,5,at:0,0,0,7", NULL, 8, 8, "unexpected number '7'");
  expect_bad("eye:0,0,5,at:0,0,5", NULL, 8, 8, "same point");
  expect_bad("eye:0,0,5,at:0,0,0,up:0,0,2", NULL, 8, 8, "'up:'");
  expect_bad("eye:0,0,5,at:0,0,0,up:0,0,0", NULL, 8, 8, "'up:'");
  expect_bad("eye:0,0,5,at:0,0,0,ortho", NULL, 8, 8, "ortho:H");
  expect_bad("eye:0,0,5,at:0,0,0,ortho:-1", NULL, 8, 8, "'ortho:-1'");
  expect_bad("eye:0,0,5,at:0,0,0,fov:30,ortho:1", NULL, 8, 8, "exclude");
  expect_bad("eye:1,2,3,eye:1,2,3,at:0,0,0", NULL, 8, 8, "'eye' given twice");
  expect_bad("eye:1,inf,3,at:0,0,0", NULL, 8, 8, "'eye' has 'inf'");
  expect_bad("auto:0,0,0", mesh, 8, 8, "direction is zero");
  expect_bad("auto:0,0,1", NULL, 8, 8, "needs the mesh");
  expect_bad("auto:0,0,1,eye:1,2,3", mesh, 8, 8, "excludes");
  expect_bad("eye:0,0,5,at:0,0,0", NULL, 0, 8, "image size");
  expect_bad("eye:0,0,5,at:0,0,0", NULL, 8, COH_RENDER_MAX_SIDE + 1, "image size");
  /* The whole spec is quoted in the message. */
  expect_bad("eye:0,0,5,at:0,0,0,7", NULL, 8, 8, "camera 'eye:0,0,5,at:0,0,0,7'");
  char longspec[600];
  memset(longspec, '1', sizeof longspec - 1);
  longspec[sizeof longspec - 1] = '\0';
  expect_bad(longspec, NULL, 8, 8, "longer than");
  coh_mesh empty = {0};
  expect_bad("auto:0,0,1", &empty, 8, 8, "without vertices");
}

static void test_check(void) {
  coh_render_camera c = pixel_camera(8, 8);
  CHECK_OK(coh_render_camera_check(&c));
  c.view_height = 0;
  CHECK_FAILS_WITH(coh_render_camera_check(&c), COH_ERROR_INVALID_ARGUMENT);
  c = pixel_camera(8, 8);
  c.up[1] = 0;
  c.up[2] = 1; /* parallel to the view */
  CHECK_FAILS_WITH(coh_render_camera_check(&c), COH_ERROR_INVALID_ARGUMENT);
  c = pixel_camera(8, 8);
  c.near_clip = -1;
  CHECK_FAILS_WITH(coh_render_camera_check(&c), COH_ERROR_INVALID_ARGUMENT);
  c = pixel_camera(8, 8);
  c.projection = (coh_render_projection)7;
  CHECK_FAILS_WITH(coh_render_camera_check(&c), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_render_camera_check(NULL), COH_ERROR_INVALID_ARGUMENT);
}

int main(void) {
  test_mesh t = {0};
  const double centre[3] = {1.0, 2.0, -3.0};
  tm_sphere(&t, centre, 1.5, 8, 16); /* poles on z: the box centre is the sphere's */
  test_good(&t.m);
  test_bad(&t.m);
  test_check();
  tm_free(&t);
  return check_finish("test_camera");
}
