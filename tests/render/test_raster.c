/* The rasteriser against closed forms: coverage of pixel centres (exact classification and the
 * analytic area), watertight shared edges and fans (every pixel covered exactly once, also under
 * perspective with near-plane and guard-band clipping), the depth test, Gouraud colours (linear
 * in screen space for an orthographic camera, perspective-correct on a slanted quad), back faces,
 * the headlight, auto framing, determinism and bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "render/render_testlib.h"
#include "test_random.h"

#define W 64
#define H 64

/* A value on the 1/256-pixel grid, so the rasteriser's snap leaves it exact. */
static double snap(double v) { return round(v * 256.0) / 256.0; }

static coh_render_options defaults(void) {
  coh_render_options o;
  memset(&o, 0, sizeof o);
  return o;
}

static coh_render_options with_background(float r, float g, float b) {
  coh_render_options o = defaults();
  o.background[0] = r;
  o.background[1] = g;
  o.background[2] = b;
  return o;
}

typedef struct render_out {
  coh_image img;
  int ids[W * H];
  unsigned counts[W * H];
} render_out;

static int render(const test_mesh *t, const coh_render_camera *cam, coh_render_options opt,
                  render_out *out) {
  opt.triangle_ids = out->ids;
  opt.fragment_counts = out->counts;
  return coh_render_mesh(&t->m, NULL, cam, &opt, &out->img);
}

/* Edge function of a->b at p in pixel coordinates (exact for 1/256-grid inputs in double). */
static double edge_fn(const double *x, const double *y, int a, int b, double px, double py) {
  return (x[b] - x[a]) * (py - y[a]) - (y[b] - y[a]) * (px - x[a]);
}

/* +1 strictly inside, -1 strictly outside, 0 on an edge (either winding). */
static int classify(const double *x, const double *y, double px, double py) {
  double e0 = edge_fn(x, y, 1, 2, px, py), e1 = edge_fn(x, y, 2, 0, px, py),
         e2 = edge_fn(x, y, 0, 1, px, py);
  if ((e0 > 0 && e1 > 0 && e2 > 0) || (e0 < 0 && e1 < 0 && e2 < 0)) return 1;
  if ((e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0)) return 0;
  return -1;
}

static void test_single_triangle_coverage(void) {
  const coh_render_camera cam = pixel_camera(W, H);
  int worst_rows_ok = 1;
  for (int trial = 0; trial < 40; trial++) {
    double x[3], y[3];
    for (int k = 0; k < 3; k++) {
      x[k] = snap(2.0 + 60.0 * test_uniform(11, (size_t)(6 * trial + 2 * k)));
      y[k] = snap(2.0 + 60.0 * test_uniform(11, (size_t)(6 * trial + 2 * k + 1)));
    }
    double area = 0.5 * fabs((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]));
    if (area < 1.0) continue;
    test_mesh t = {0};
    tm_screen_triangle(&t, W, H, x, y, 0.0);
    render_out *o = calloc(1, sizeof *o);
    CHECK_OK(render(&t, &cam, defaults(), o));
    long covered = 0, wrong = 0;
    for (int j = 0; j < H; j++)
      for (int i = 0; i < W; i++) {
        int c = classify(x, y, i + 0.5, j + 0.5), drawn = o->ids[j * W + i] == 0;
        covered += drawn;
        if ((c > 0 && !drawn) || (c < 0 && drawn)) wrong++;
      }
    CHECK(wrong == 0, "trial %d: %ld pixel centres misclassified", trial, wrong);
    /* Each pixel row holds the exact span up to one pixel. */
    double rows = ceil(fmax(y[0], fmax(y[1], y[2]))) - floor(fmin(y[0], fmin(y[1], y[2])));
    if (fabs((double)covered - area) > rows) worst_rows_ok = 0;
    CHECK(fabs((double)covered - area) <= rows, "trial %d: %ld pixels for area %.2f (%g rows)",
          trial, covered, area, rows);
    coh_image_free(&o->img);
    free(o);
    tm_free(&t);
  }
  CHECK(worst_rows_ok);
}

/* A pixel-aligned square split along its diagonal (which passes through pixel centres): the
 * top-left rule gives exactly side^2 pixels, each once. */
static void test_shared_edge(void) {
  const coh_render_camera cam = pixel_camera(W, H);
  const double lo = 4.5, hi = 60.5; /* 56 pixels a side */
  test_mesh t = {0};
  const double x1[3] = {lo, hi, hi}, y1[3] = {lo, lo, hi};
  const double x2[3] = {lo, hi, lo}, y2[3] = {lo, hi, hi};
  tm_screen_triangle(&t, W, H, x1, y1, 0.0);
  tm_screen_triangle(&t, W, H, x2, y2, 0.0);
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, defaults(), o));
  long total = 0, twice = 0, gaps = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      unsigned n = o->counts[j * W + i];
      total += n;
      twice += n > 1;
      int inside = i + 0.5 >= lo && i + 0.5 < hi && j + 0.5 >= lo && j + 0.5 < hi;
      gaps += inside && n == 0;
    }
  CHECK(twice == 0 && gaps == 0, "%ld pixels drawn twice, %ld gaps", twice, gaps);
  CHECK(total == 56 * 56, "%ld fragments for a 56x56 square", total);
  coh_image_free(&o->img);
  free(o);
  tm_free(&t);
}

/* A fan of thin triangles about a centre on a pixel centre, and a jittered triangulated grid that
 * overhangs the image: no pixel drawn twice; every pixel inside covered. */
static void test_fan_and_grid(void) {
  const coh_render_camera cam = pixel_camera(W, H);
  test_mesh t = {0};
  const int spokes = 23;
  const double cx = 32.5, cy = 31.5, r = 27.0;
  for (int s = 0; s < spokes; s++) {
    double a0 = 2 * M_PI * s / spokes, a1 = 2 * M_PI * (s + 1) / spokes;
    double x[3] = {cx, snap(cx + r * cos(a0)), snap(cx + r * cos(a1))};
    double y[3] = {cy, snap(cy + r * sin(a0)), snap(cy + r * sin(a1))};
    tm_screen_triangle(&t, W, H, x, y, 0.0);
  }
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, defaults(), o));
  long twice = 0, gaps = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      double d = hypot(i + 0.5 - cx, j + 0.5 - cy);
      twice += o->counts[j * W + i] > 1;
      gaps += d < r * cos(M_PI / spokes) - 0.01 && o->counts[j * W + i] == 0;
    }
  CHECK(twice == 0 && gaps == 0, "fan: %ld pixels drawn twice, %ld gaps", twice, gaps);
  coh_image_free(&o->img);
  tm_free(&t);

  /* Jittered 9x9 vertex grid from -8 to 72 pixels, random diagonals. */
  const int n = 9;
  size_t v[9][9];
  for (int j = 0; j < n; j++)
    for (int i = 0; i < n; i++) {
      double jx = (i == 0 || i == n - 1) ? 0 : 3.0 * (test_uniform(21, (size_t)(j * n + i)) - 0.5);
      double jy = (j == 0 || j == n - 1) ? 0 : 3.0 * (test_uniform(22, (size_t)(j * n + i)) - 0.5);
      double sx = -8.0 + 10.0 * i + jx, sy = -8.0 + 10.0 * j + jy;
      v[j][i] = tm_vertex(&t, world_x(W, sx), world_y(H, sy), 0.0, NULL);
    }
  for (int j = 0; j + 1 < n; j++)
    for (int i = 0; i + 1 < n; i++) {
      /* (i,j) (i+1,j+1) (i+1,j) runs counter-clockwise on screen: front faces. */
      if (test_uniform(23, (size_t)(j * n + i)) < 0.5) {
        tm_triangle(&t, v[j][i], v[j + 1][i + 1], v[j][i + 1]);
        tm_triangle(&t, v[j][i], v[j + 1][i], v[j + 1][i + 1]);
      } else {
        tm_triangle(&t, v[j][i], v[j + 1][i], v[j][i + 1]);
        tm_triangle(&t, v[j][i + 1], v[j + 1][i], v[j + 1][i + 1]);
      }
    }
  CHECK_OK(render(&t, &cam, defaults(), o));
  long not_once = 0;
  for (int p = 0; p < W * H; p++)
    not_once += o->counts[p] != 1;
  CHECK(not_once == 0, "grid: %ld pixels not covered exactly once", not_once);
  coh_image_free(&o->img);
  free(o);
  tm_free(&t);
}

/* A jittered ground plane y = -1 from z = +20 (behind the eye) to z = -200, seen in perspective:
 * triangles cross the near plane and the guard band, yet every pixel whose ray meets the plane
 * well inside the mesh is covered exactly once, and no pixel twice. */
static void test_perspective_watertight(void) {
  coh_render_camera cam;
  memset(&cam, 0, sizeof cam);
  cam.target[2] = -1.0;
  cam.up[1] = 1.0;
  cam.fov_y_deg = 70.0;
  cam.width = W;
  cam.height = H;
  test_mesh t = {0};
  const int n = 21;
  size_t v[21][21];
  for (int j = 0; j < n; j++)
    for (int i = 0; i < n; i++) {
      double x = -100.0 + 10.0 * i, z = 20.0 - 11.0 * j;
      if (i > 0 && i < n - 1 && j > 0 && j < n - 1) {
        x += 4.0 * (test_uniform(31, (size_t)(j * n + i)) - 0.5);
        z += 4.0 * (test_uniform(32, (size_t)(j * n + i)) - 0.5);
      }
      v[j][i] = tm_vertex(&t, x, -1.0, z, NULL);
    }
  for (int j = 0; j + 1 < n; j++)
    for (int i = 0; i + 1 < n; i++) {
      /* Facing +y: seen from above, (x, z) -> (x+, z-) ... wound counter-clockwise about +y. */
      tm_triangle(&t, v[j][i], v[j][i + 1], v[j + 1][i + 1]);
      tm_triangle(&t, v[j][i], v[j + 1][i + 1], v[j + 1][i]);
    }
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, defaults(), o));
  const double k = 0.5 * H / tan(35.0 * M_PI / 180.0);
  long twice = 0, gaps = 0, inside = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      double dx = (i + 0.5 - 0.5 * W) / k, dy = (0.5 * H - (j + 0.5)) / k; /* dz = -1 */
      unsigned c = o->counts[j * W + i];
      twice += c > 1;
      if (dy < 0) {
        double s = -1.0 / dy, hx = s * dx, hz = -s;
        if (fabs(hx) < 90.0 && hz > -190.0) {
          inside++;
          gaps += c != 1;
        }
      }
    }
  CHECK(inside > W * H / 3, "only %ld pixels see the plane", inside);
  CHECK(twice == 0 && gaps == 0, "perspective plane: %ld drawn twice, %ld of %ld not once", twice,
        gaps, inside);
  coh_image_free(&o->img);
  free(o);
  tm_free(&t);
}

static void test_depth(void) {
  for (int persp = 0; persp < 2; persp++)
    for (int order = 0; order < 2; order++) {
      coh_render_camera cam = pixel_camera(W, H);
      if (persp) {
        cam.projection = COH_RENDER_PERSPECTIVE;
        cam.fov_y_deg = 2.0 * atan(0.5 * H / 10.0 / 1.0) * 180.0 / M_PI; /* ~ pixel scale at z=0 */
      }
      test_mesh t = {0};
      const double xa[3] = {5, 50, 10}, ya[3] = {5, 20, 55};   /* far: z = -2 */
      const double xb[3] = {20, 60, 30}, yb[3] = {10, 30, 60}; /* near: z = +2 */
      tm_screen_triangle(&t, W, H, order ? xb : xa, order ? yb : ya, order ? 2.0 : -2.0);
      tm_screen_triangle(&t, W, H, order ? xa : xb, order ? ya : yb, order ? -2.0 : 2.0);
      const int near_id = order ? 0 : 1;
      render_out *o = calloc(1, sizeof *o);
      CHECK_OK(render(&t, &cam, defaults(), o));
      long overlap = 0, wrong = 0;
      for (int p = 0; p < W * H; p++)
        if (o->counts[p] == 2) {
          overlap++;
          wrong += o->ids[p] != near_id;
        }
      CHECK(overlap > 100 && wrong == 0, "persp %d order %d: %ld overlapping, %ld show the far one",
            persp, order, overlap, wrong);
      coh_image_free(&o->img);
      free(o);
      tm_free(&t);
    }
}

static double field(int c, double x, double y, double z) {
  const double a[3][4] = {{0.3, 0.011, -0.007, 0.05}, {0.8, -0.004, 0.013, -0.1}, {2.5, 0, 0, 0.3}};
  return a[c][0] + a[c][1] * x + a[c][2] * y + a[c][3] * z;
}

/* Orthographic: the colour at each pixel centre is the linear field at that point. */
static void test_ortho_colours(void) {
  const coh_render_camera cam = pixel_camera(W, H);
  test_mesh t = {0};
  const double sx[3] = {snap(3.3), snap(61.7), snap(20.1)},
               sy[3] = {snap(5.2), snap(27.9), snap(62.4)};
  tm_screen_triangle(&t, W, H, sx, sy, 0.0);
  for (size_t v = 0; v < 3; v++)
    for (int c = 0; c < 3; c++)
      t.m.colors[3 * v + (size_t)c] =
          (float)field(c, t.m.positions[3 * v], t.m.positions[3 * v + 1], 0.0);
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, with_background(0.25f, 0.5f, 0.75f), o));
  double worst = 0;
  long covered = 0, bg_wrong = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      const float *px = o->img.pixels + 3 * (j * W + i);
      if (o->ids[j * W + i] < 0) {
        bg_wrong += px[0] != 0.25f || px[1] != 0.5f || px[2] != 0.75f;
        continue;
      }
      covered++;
      for (int c = 0; c < 3; c++)
        worst = fmax(worst, fabs(px[c] - field(c, world_x(W, i + 0.5), world_y(H, j + 0.5), 0)));
    }
  CHECK(covered > 500 && worst < 2e-6, "%ld pixels, worst colour error %g", covered, worst);
  CHECK(bg_wrong == 0, "%ld background pixels not the background colour", bg_wrong);
  coh_image_free(&o->img);
  free(o);
  tm_free(&t);
}

/* A quad slanting away from a perspective camera at the origin looking down -z, coloured by the
 * world position: each pixel shows the field at the ray's hit point. Screen-affine interpolation
 * would be off by far more (checked, so the test can tell the two apart). */
static void test_perspective_colours(void) {
  coh_render_camera cam;
  memset(&cam, 0, sizeof cam);
  cam.target[2] = -1.0;
  cam.up[1] = 1.0;
  cam.fov_y_deg = 60.0;
  cam.width = W;
  cam.height = H;
  test_mesh t = {0};
  const double q[4][3] = {
      {-1.2, -1.0, -1.5}, {1.2, -1.0, -1.5}, {1.2, 1.0, -6.0}, {-1.2, 1.0, -6.0}};
  size_t v[4];
  for (int k = 0; k < 4; k++) {
    double rgb[3];
    for (int c = 0; c < 3; c++)
      rgb[c] = field(c, 100 * q[k][0], 100 * q[k][1], q[k][2]);
    v[k] = tm_vertex(&t, q[k][0], q[k][1], q[k][2], rgb);
  }
  tm_triangle(&t, v[0], v[1], v[2]);
  tm_triangle(&t, v[0], v[2], v[3]);
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, defaults(), o));
  /* The plane through the quad: n . p = d. */
  double e1[3], e2[3], n[3];
  for (int i = 0; i < 3; i++) {
    e1[i] = q[1][i] - q[0][i];
    e2[i] = q[3][i] - q[0][i];
  }
  n[0] = e1[1] * e2[2] - e1[2] * e2[1];
  n[1] = e1[2] * e2[0] - e1[0] * e2[2];
  n[2] = e1[0] * e2[1] - e1[1] * e2[0];
  const double d = n[0] * q[0][0] + n[1] * q[0][1] + n[2] * q[0][2];
  const double k = 0.5 * H / tan(30.0 * M_PI / 180.0);
  double worst = 0, affine_worst = 0;
  long covered = 0;
  for (int j = 0; j < H; j++)
    for (int i = 0; i < W; i++) {
      int id = o->ids[j * W + i];
      if (id < 0) continue;
      covered++;
      double r[3] = {(i + 0.5 - 0.5 * W) / k, (0.5 * H - (j + 0.5)) / k, -1.0};
      double s = d / (n[0] * r[0] + n[1] * r[1] + n[2] * r[2]);
      double hit[3] = {s * r[0], s * r[1], s * r[2]};
      /* Screen-affine interpolation over the drawn triangle, for comparison. */
      const unsigned *tri = t.m.triangles + 3 * id;
      double px[3], py[3];
      for (int c = 0; c < 3; c++) {
        const float *p = t.m.positions + 3 * tri[c];
        px[c] = 0.5 * W + k * p[0] / -p[2];
        py[c] = 0.5 * H - k * p[1] / -p[2];
      }
      double area = edge_fn(px, py, 0, 1, px[2], py[2]);
      double l0 = edge_fn(px, py, 1, 2, i + 0.5, j + 0.5) / area,
             l1 = edge_fn(px, py, 2, 0, i + 0.5, j + 0.5) / area, l2 = 1 - l0 - l1;
      for (int c = 0; c < 3; c++) {
        double want = field(c, 100 * hit[0], 100 * hit[1], hit[2]);
        worst = fmax(worst, fabs(o->img.pixels[3 * (j * W + i) + c] - want));
        double affine = l0 * t.m.colors[3 * tri[0] + c] + l1 * t.m.colors[3 * tri[1] + c] +
                        l2 * t.m.colors[3 * tri[2] + c];
        affine_worst = fmax(affine_worst, fabs(affine - want));
      }
    }
  CHECK(covered > 1000, "%ld pixels", covered);
  CHECK(worst < 2e-3, "perspective-correct colour off by %g", worst);
  CHECK(affine_worst > 20 * 2e-3, "screen-affine would be off by only %g", affine_worst);
  printf("perspective quad: %ld pixels, worst error %.2g (screen-affine: %.2g)\n", covered, worst,
         affine_worst);
  coh_image_free(&o->img);
  free(o);
  tm_free(&t);
}

static void test_back_faces_and_headlight(void) {
  const coh_render_camera cam = pixel_camera(W, H);
  test_mesh t = {0};
  const double x[3] = {10, 50, 20}, y[3] = {10, 20, 50};
  tm_screen_triangle(&t, W, H, x, y, 0.0);
  unsigned tmp = t.m.triangles[1]; /* make it face away */
  t.m.triangles[1] = t.m.triangles[2];
  t.m.triangles[2] = tmp;
  render_out *o = calloc(1, sizeof *o);
  CHECK_OK(render(&t, &cam, defaults(), o));
  long drawn = 0;
  for (int p = 0; p < W * H; p++)
    drawn += o->counts[p];
  CHECK(drawn == 0, "a back face drew %ld pixels", drawn);
  coh_image_free(&o->img);
  coh_render_options two = {{0}, COH_RENDER_TWO_SIDED, 0.0, NULL, NULL};
  CHECK_OK(render(&t, &cam, two, o));
  drawn = 0;
  for (int p = 0; p < W * H; p++)
    drawn += o->counts[p];
  CHECK(drawn > 500, "two-sided drew %ld pixels", drawn);
  coh_image_free(&o->img);
  tm_free(&t);

  /* A square tilted by 60 degrees about x under the orthographic camera: cos = 0.5. */
  const double c60 = 0.5, s60 = sqrt(3.0) / 2.0, rgb[3] = {0.8, 2.0, 0.1};
  size_t a = tm_vertex(&t, -10, -10 * c60, -10 * s60, rgb);
  size_t b = tm_vertex(&t, 10, -10 * c60, -10 * s60, rgb);
  size_t c = tm_vertex(&t, 10, 10 * c60, 10 * s60, rgb);
  size_t d = tm_vertex(&t, -10, 10 * c60, 10 * s60, rgb);
  tm_triangle(&t, a, b, c);
  tm_triangle(&t, a, c, d);
  for (int h = 0; h < 3; h++) {
    double f = 0.5 * h;
    coh_render_options opt = {{0}, COH_RENDER_CULL_BACK, f, NULL, NULL};
    CHECK_OK(render(&t, &cam, opt, o));
    const float *px = o->img.pixels + 3 * (32 * W + 32);
    for (int ch = 0; ch < 3; ch++)
      CHECK(fabs(px[ch] - rgb[ch] * (1 - f + f * 0.5)) < 1e-5, "headlight %g: %g, wanted %g", f,
            px[ch], rgb[ch] * (1 - f + f * 0.5));
    coh_image_free(&o->img);
  }
  free(o);
  tm_free(&t);
}

/* An auto camera from several directions keeps the whole sphere in view and fills most of it. */
static void test_auto_frame(void) {
  test_mesh t = {0};
  const double c[3] = {3.0, -2.0, 7.0};
  tm_sphere(&t, c, 2.0, 16, 32);
  const double dirs[3][3] = {{0, 0, 1}, {1, 2, -0.5}, {0, 1, 0}};
  for (int proj = 0; proj < 2; proj++)
    for (int k = 0; k < 3; k++) {
      coh_render_camera cam;
      memset(&cam, 0, sizeof cam);
      cam.projection = proj ? COH_RENDER_ORTHOGRAPHIC : COH_RENDER_PERSPECTIVE;
      cam.fov_y_deg = 45;
      cam.width = 96;
      cam.height = 48;
      cam.up[k == 2 ? 2 : 1] = 1.0;
      CHECK_OK(coh_render_camera_frame(&t.m, dirs[k], &cam));
      int *ids = malloc(96 * 48 * sizeof(int));
      coh_image img;
      coh_render_options opt = {{0}, COH_RENDER_CULL_BACK, 0.0, ids, NULL};
      CHECK_OK(coh_render_mesh(&t.m, NULL, &cam, &opt, &img));
      int border = 0, top = 48, bottom = -1;
      for (int j = 0; j < 48; j++)
        for (int i = 0; i < 96; i++)
          if (ids[j * 96 + i] >= 0) {
            border |= i == 0 || j == 0 || i == 95 || j == 47;
            top = j < top ? j : top;
            bottom = j > bottom ? j : bottom;
          }
      CHECK(!border && bottom - top + 1 > 0.8 * 48, "proj %d dir %d: border %d, rows %d..%d", proj,
            k, border, top, bottom);
      coh_image_free(&img);
      free(ids);
    }
  tm_free(&t);
}

static void test_determinism_and_bad_input(void) {
  test_mesh t = {0};
  const double c[3] = {0, 0, 0};
  tm_sphere(&t, c, 1.0, 12, 24);
  for (size_t v = 0; v < t.m.vertex_count; v++)
    for (int ch = 0; ch < 3; ch++)
      t.m.colors[3 * v + (size_t)ch] = (float)test_uniform(41 + (uint32_t)ch, v);
  coh_render_camera cam;
  CHECK_OK(coh_render_camera_parse("eye:0.3,2,2.5,at:0,0,0,fov:35", NULL, W, H, &cam));
  render_out *a = calloc(1, sizeof *a), *b = calloc(1, sizeof *b);
  CHECK_OK(render(&t, &cam, defaults(), a));
  CHECK_OK(render(&t, &cam, defaults(), b));
  CHECK(memcmp(a->img.pixels, b->img.pixels, 3 * W * H * sizeof(float)) == 0 &&
            memcmp(a->ids, b->ids, sizeof a->ids) == 0,
        "two renders differ");
  /* A closed sphere seen from outside: front faces only, no pixel twice. */
  long twice = 0, seen = 0;
  for (int p = 0; p < W * H; p++) {
    twice += a->counts[p] > 1;
    seen += a->counts[p] == 1;
  }
  CHECK(twice == 0 && seen > 500, "sphere: %ld pixels twice, %ld once", twice, seen);
  coh_image_free(&a->img);
  coh_image_free(&b->img);

  coh_image img;
  t.m.colors[5] = NAN;
  CHECK_FAILS_WITH(coh_render_mesh(&t.m, NULL, &cam, NULL, &img), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "vertex 1") != NULL, "%s", coh_last_error());
  t.m.colors[5] = 0.5f;
  t.m.triangles[7] = (unsigned)t.m.vertex_count;
  CHECK_FAILS_WITH(coh_render_mesh(&t.m, NULL, &cam, NULL, &img), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "triangle 2") != NULL, "%s", coh_last_error());
  t.m.triangles[7] = 0;
  coh_render_camera bad = cam;
  bad.fov_y_deg = 180;
  CHECK_FAILS_WITH(coh_render_mesh(&t.m, NULL, &bad, NULL, &img), COH_ERROR_INVALID_ARGUMENT);
  bad = cam;
  bad.width = 0;
  CHECK_FAILS_WITH(coh_render_mesh(&t.m, NULL, &bad, NULL, &img), COH_ERROR_INVALID_ARGUMENT);
  coh_render_options opt = {{0}, COH_RENDER_CULL_BACK, 1.5, NULL, NULL};
  CHECK_FAILS_WITH(coh_render_mesh(&t.m, NULL, &cam, &opt, &img), COH_ERROR_INVALID_ARGUMENT);
  CHECK(img.pixels == NULL, "a failed render left an image");
  /* An empty mesh is just background. */
  coh_mesh empty = {0};
  opt.headlight = 0;
  opt.background[1] = 0.5f;
  CHECK_OK(coh_render_mesh(&empty, NULL, &cam, &opt, &img));
  CHECK(img.pixels && img.pixels[1] == 0.5f && img.pixels[3 * W * H - 2] == 0.5f);
  coh_image_free(&img);
  free(a);
  free(b);
  tm_free(&t);
}

int main(void) {
  test_single_triangle_coverage();
  test_shared_edge();
  test_fan_and_grid();
  test_perspective_watertight();
  test_depth();
  test_ortho_colours();
  test_perspective_colours();
  test_back_faces_and_headlight();
  test_auto_frame();
  test_determinism_and_bad_input();
  return check_finish("test_raster");
}
