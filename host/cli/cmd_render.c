/* coh render: a coloured mesh (e.g. the polygrid's radiance PLY) as an image from a camera
 * (docs/render.md). */
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"

typedef struct render_args {
  const char *mesh, *camera, *size, *out, *exposure, *background, *headlight;
  int two_sided;
} render_args;

static int usage(const char *what, const char *value) {
  fprintf(stderr, "coh render: %s%s%s%s\n", what, value ? " '" : "", value ? value : "",
          value ? "'" : "");
  return 2;
}

static int render(const render_args *a, int width, int height, double stops,
                  const coh_render_options *opt) {
  coh_mesh mesh;
  coh_render_camera cam;
  coh_image img = {0};
  coh_status st = coh_mesh_read(a->mesh, 1.0, &mesh);
  if (st != COH_SUCCESS) return cli_report("render", st);
  coh_render_options o = *opt;
  /* No colours: white, shaded by a headlight unless one was asked for, so the shape shows. */
  if (!mesh.colors && !a->headlight) o.headlight = 1.0;
  st = coh_render_camera_parse(a->camera, &mesh, width, height, &cam);
  if (st == COH_SUCCESS) st = coh_render_mesh(&mesh, NULL, &cam, &o, &img);
  if (st == COH_SUCCESS) {
    coh_render_expose(&img, stops);
    st = coh_image_write(a->out, &img, 0);
  }
  if (st == COH_SUCCESS)
    printf("rendered %zu triangles of %s to %s (%dx%d), %s camera at (%g, %g, %g) looking at "
           "(%g, %g, %g)%s\n",
           mesh.triangle_count, a->mesh, a->out, width, height,
           cam.projection == COH_RENDER_ORTHOGRAPHIC ? "orthographic" : "perspective", cam.eye[0],
           cam.eye[1], cam.eye[2], cam.target[0], cam.target[1], cam.target[2],
           mesh.colors ? "" : "; the mesh has no colours: white with a headlight");
  coh_image_free(&img);
  coh_mesh_free(&mesh);
  return st == COH_SUCCESS ? 0 : cli_report("render", st);
}

int cmd_render(int argc, char **argv) {
  render_args a = {0};
  const cli_option options[] = {
      {"mesh", "FILE", &a.mesh, NULL, "triangle mesh with vertex colours (PLY, OBJ, OFF, ...)"},
      {"camera", "SPEC", &a.camera, NULL,
       "eye:X,Y,Z,at:X,Y,Z[,up:..][,fov:D|,ortho:H] or "
       "auto:DX,DY,DZ[,...] (default auto:0,0,1)"},
      {"size", "WxH", &a.size, NULL, "image size in pixels (default 512x512)"},
      {"out", "IMG", &a.out, NULL, "output image: .png (8-bit sRGB) or .exr (linear half)"},
      {"exposure", "E", &a.exposure, NULL, "scale the colours by 2^E (default 0)"},
      {"background", "R,G,B", &a.background, NULL, "linear background colour (default 0,0,0)"},
      {"headlight", "F", &a.headlight, NULL,
       "shade by (1-F) + F*cos to the eye, F in [0,1] (default 0: colours as they are)"},
      {"two-sided", NULL, NULL, &a.two_sided, "draw back faces too (default: culled)"},
      {0}};
  const cli_command cmd = {
      "render",
      "--mesh FILE --out IMG [--camera SPEC] [--size WxH] [options]",
      "Render a mesh's vertex colours (linear radiance) from a camera, as PNG or EXR.",
      "A z-buffer rasteriser with perspective-correct (Gouraud) colours; camera specs and the\n"
      "sampling rules are in docs/render.md. An auto camera frames the whole mesh seen from\n"
      "direction D (object to eye). A mesh without colours is drawn white with a headlight.",
      options,
      0,
      0};
  int n = 0;
  const int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  if (!a.mesh || !a.out) return usage("--mesh FILE and --out IMG are required", NULL);
  if (!cli_has_suffix(a.out, ".png") && !cli_has_suffix(a.out, ".exr"))
    return usage("--out: expected a .png or .exr file, got", a.out);
  if (!a.camera) a.camera = "auto:0,0,1";
  double wh[2] = {512, 512}, stops = 0.0, bg[3] = {0, 0, 0}, headlight = 0.0;
  if (a.size && (!cli_numbers(a.size, 'x', wh, 2, 0) || wh[0] < 1 || wh[1] < 1 ||
                 wh[0] > COH_RENDER_MAX_SIDE || wh[1] > COH_RENDER_MAX_SIDE ||
                 wh[0] != (int)wh[0] || wh[1] != (int)wh[1]))
    return usage("--size: expected WxH, whole numbers in 1..16384, got", a.size);
  if (a.exposure && (!cli_numbers(a.exposure, ',', &stops, 1, 0) || stops < -64 || stops > 64))
    return usage("--exposure: expected a number of stops in [-64, 64], got", a.exposure);
  if (a.background && !cli_numbers(a.background, ',', bg, 3, 1))
    return usage("--background: expected R,G,B (or one grey value), got", a.background);
  if (a.headlight &&
      (!cli_numbers(a.headlight, ',', &headlight, 1, 0) || headlight < 0 || headlight > 1))
    return usage("--headlight: expected a number in [0, 1], got", a.headlight);
  coh_render_options opt;
  memset(&opt, 0, sizeof opt);
  for (int c = 0; c < 3; c++)
    opt.background[c] = (float)bg[c];
  opt.back_faces = a.two_sided ? COH_RENDER_TWO_SIDED : COH_RENDER_CULL_BACK;
  opt.headlight = headlight;
  return render(&a, (int)wh[0], (int)wh[1], stops, &opt);
}
