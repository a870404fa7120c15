/* coh diffuse: parsing and checking every input before anything is solved. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli/cli.h"
#include "cli/cmd_diffuse.h"
#include "core/error.h" /* COH_TRY only: the CLI links the public library */

/* Comma-separated finite numbers: exactly `want` of them (or 1..want when flexible). */
static int parse_numbers(const char *s, double *v, int want, int flexible, int *count) {
  int n = 0;
  const char *p = s;
  while (*p) {
    if (n == want) return 0;
    const char *end = NULL;
    double x = 0;
    if (!cli_decimal(p, &end, &x)) return 0;
    v[n++] = x;
    if (*end == ',') {
      p = end + 1;
      if (!*p) return 0;
    } else if (*end) {
      return 0;
    } else {
      p = end;
    }
  }
  if (count) *count = n;
  return flexible ? n >= 1 : n == want;
}

static int is_number(const char *s) {
  double v;
  return parse_numbers(s, &v, 1, 0, NULL);
}

/* A material input: VALUE (every node, every channel) or FILE; checked against the grid. */
typedef struct field {
  const char *spec, *option;
  double value; /* when is_value */
  int is_value;
  cli_volume vol;
} field;

static coh_status field_load(field *f, coh_grid *g, int *grid_known) {
  if (!f->spec) return COH_SUCCESS;
  if (is_number(f->spec)) {
    f->is_value = 1;
    f->value = strtod(f->spec, NULL);
    return COH_SUCCESS;
  }
  coh_status st = cli_read_volume(f->spec, f->option, &f->vol);
  if (st != COH_SUCCESS) return st;
  if (!*grid_known) {
    g->nx = f->vol.nx;
    g->ny = f->vol.ny;
    g->nz = f->vol.nz;
    *grid_known = 1;
  } else if (f->vol.nx != g->nx || f->vol.ny != g->ny || f->vol.nz != g->nz) {
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "%s '%s': shape (%d,%d,%d) does not match the grid %dx%dx%d (NX,NY,NZ) taken "
                    "from --grid or an earlier volume",
                    f->option, f->spec, f->vol.nz, f->vol.ny, f->vol.nx, g->nx, g->ny, g->nz);
  }
  return COH_SUCCESS;
}

static float field_at(const field *f, int c, size_t p, size_t n) {
  if (f->is_value) return (float)f->value;
  return f->vol.data[(f->vol.channels == 3 ? c : 0) * n + p];
}

static coh_status bad_value(const field *f, const coh_grid *g, size_t p, int c, double v,
                            const char *want) {
  const int i = (int)(p % (size_t)g->nx), j = (int)(p / (size_t)g->nx % (size_t)g->ny),
            k = (int)(p / ((size_t)g->nx * g->ny));
  if (f->is_value) return coh_fail(COH_ERROR_BAD_INPUT, "%s %g: must be %s", f->option, v, want);
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "%s '%s': value %g at node (x %d, y %d, z %d) channel %d: "
                  "must be %s",
                  f->option, f->spec, v, i, j, k, c, want);
}

static coh_status parse_face(const char *s, const char *option, coh_diffusion_face *face) {
  if (!s || !strcmp(s, "front"))
    *face = COH_DIFFUSION_FRONT;
  else if (!strcmp(s, "back"))
    *face = COH_DIFFUSION_BACK;
  else
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s '%s': expected front or back", option, s);
  return COH_SUCCESS;
}

static coh_status load_light(const diffuse_args *a, diffuse_problem *pb) {
  const coh_grid *g = &pb->grid;
  const size_t m = (size_t)g->nx * g->ny;
  const char *spec = a->light ? a->light : a->source ? "none" : "uniform";
  if (!strcmp(spec, "none")) return COH_SUCCESS;
  pb->light = calloc(m, sizeof *pb->light);
  if (!pb->light) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "--light: out of memory");
  double v[3];
  coh_status st = COH_SUCCESS;
  if (!strcmp(spec, "uniform")) {
    for (size_t q = 0; q < m; q++)
      pb->light[q] = 1.0f;
  } else if (!strncmp(spec, "spot:", 5)) {
    if (!parse_numbers(spec + 5, v, 3, 0, NULL) || !(v[2] > 0.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "--light '%s': expected spot:X,Y,R with a radius R > 0 (mm)", spec);
    st = coh_diffusion_light_spot(g, v[0], v[1], v[2], pb->light);
  } else if (!strncmp(spec, "point:", 6)) {
    if (!parse_numbers(spec + 6, v, 2, 0, NULL))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--light '%s': expected point:X,Y (mm)", spec);
    st = coh_diffusion_light_point(g, v[0], v[1], pb->light, &pb->point_i, &pb->point_j);
    pb->point_light = 1;
  } else {
    /* A map: npy (NY, NX) or an image NX wide and NY high. */
    coh_image img;
    memset(&img, 0, sizeof img);
    if (cli_has_suffix(spec, ".npy")) {
      coh_array arr;
      memset(&arr, 0, sizeof arr);
      st = coh_npy_read_as(spec, COH_DTYPE_F32, &arr);
      if (st != COH_SUCCESS) return cli_with_context(st, "--light");
      if (arr.ndim != 2 || arr.shape[0] != (size_t)g->ny || arr.shape[1] != (size_t)g->nx ||
          (arr.dtype != COH_DTYPE_F32 && arr.dtype != COH_DTYPE_F64)) {
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "--light '%s': expected a float map of shape (NY,NX) = (%d,%d)", spec, g->ny,
                      g->nx);
      } else {
        for (size_t q = 0; q < m; q++)
          pb->light[q] = arr.dtype == COH_DTYPE_F32 ? ((const float *)arr.data)[q]
                                                    : (float)((const double *)arr.data)[q];
      }
      coh_array_free(&arr);
    } else {
      st = cli_has_suffix(spec, ".exr") ? coh_exr_read(spec, &img)
                                        : coh_image_read(spec, &img, COH_IMAGE_AS_GREY);
      if (st != COH_SUCCESS)
        return cli_with_context(st, "--light (not uniform, spot:, point:, none or a readable map)");
      if (img.width != g->nx || img.height != g->ny)
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "--light '%s': the image is %dx%d, the face is %dx%d (NX x NY)", spec,
                      img.width, img.height, g->nx, g->ny);
      for (size_t q = 0; st == COH_SUCCESS && q < m; q++)
        pb->light[q] = img.pixels[q * img.channels]; /* grey, or the first channel of EXR */
      coh_image_free(&img);
    }
    for (size_t q = 0; st == COH_SUCCESS && q < m; q++)
      if (!(isfinite(pb->light[q]) && pb->light[q] >= 0.0f))
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "--light '%s': L_i at (x %zu, y %zu) is %g: must be "
                      "finite and >= 0",
                      spec, q % (size_t)g->nx, q / (size_t)g->nx, (double)pb->light[q]);
  }
  if (st != COH_SUCCESS) return cli_with_context(st, "--light");
  return COH_SUCCESS;
}

static coh_status load_source(const diffuse_args *a, diffuse_problem *pb, int grid_known) {
  if (!a->source) return COH_SUCCESS;
  double v[4];
  int count = 0;
  if (!strncmp(a->source, "point:", 6)) {
    if (!parse_numbers(a->source + 6, v, 4, 1, &count) || count < 3)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "--source '%s': expected point:X,Y,Z[,P] (mm, power P > 0)", a->source);
    pb->point_source = 1;
    pb->source_xyz[0] = v[0];
    pb->source_xyz[1] = v[1];
    pb->source_xyz[2] = v[2];
    pb->source_power = count == 4 ? v[3] : 1.0;
    if (!(pb->source_power > 0.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--source '%s': power must be > 0", a->source);
    /* Inside the domain? The library decides; try it on a scratch right-hand side. */
    float *scratch = calloc(coh_grid_nodes(&pb->grid), sizeof *scratch);
    if (!scratch) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "--source: out of memory");
    coh_status st = coh_diffusion_rhs_point(&pb->grid, v[0], v[1], v[2], 1.0, scratch);
    free(scratch);
    return st == COH_SUCCESS ? st : cli_with_context(st, "--source");
  }
  cli_volume vol;
  coh_status st = cli_read_volume(a->source, "--source", &vol);
  if (st != COH_SUCCESS) return st;
  (void)grid_known;
  if (vol.nx != pb->grid.nx || vol.ny != pb->grid.ny || vol.nz != pb->grid.nz ||
      (vol.channels == 3 && pb->channels == 1)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "--source '%s': shape (%d,%d,%d%s) does not match the grid %dx%dx%d with %d "
                  "channel(s)",
                  a->source, vol.nz, vol.ny, vol.nx, vol.channels == 3 ? ",3" : "", pb->grid.nx,
                  pb->grid.ny, pb->grid.nz, pb->channels);
    free(vol.data);
    return st;
  }
  const size_t n = coh_grid_nodes(&pb->grid);
  pb->density = malloc(n * pb->channels * sizeof *pb->density);
  if (!pb->density) {
    free(vol.data);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "--source: out of memory");
  }
  for (int c = 0; c < pb->channels; c++)
    for (size_t p = 0; p < n; p++) {
      const float d = vol.data[(vol.channels == 3 ? c : 0) * n + p];
      if (!(isfinite(d) && d >= 0.0f)) {
        st = coh_fail(COH_ERROR_BAD_INPUT,
                      "--source '%s': density %g at index %zu: must be "
                      "finite and >= 0",
                      a->source, (double)d, p);
        free(vol.data);
        return st;
      }
      pb->density[c * n + p] = d;
    }
  free(vol.data);
  return COH_SUCCESS;
}

static coh_status check_output(const char *path, const char *option, int image_ok) {
  if (!path) return COH_SUCCESS;
  if (cli_has_suffix(path, ".npy")) return COH_SUCCESS;
  if (image_ok && (cli_has_suffix(path, ".exr") || cli_has_suffix(path, ".png") ||
                   cli_has_suffix(path, ".tif") || cli_has_suffix(path, ".tiff")))
    return COH_SUCCESS;
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s '%s': the file name must end in %s", option, path,
                  image_ok ? ".npy, .exr, .png or .tif" : ".npy");
}

/* --inject: exponential (default: closest to a Monte Carlo reference), buried or boundary. */
static coh_status parse_injection(const char *text, coh_diffusion_injection *out) {
  const coh_diffusion_injection all[3] = {
      COH_DIFFUSION_INJECT_EXPONENTIAL, COH_DIFFUSION_INJECT_BURIED, COH_DIFFUSION_INJECT_BOUNDARY};
  for (int k = 0; k < 3; k++)
    if (!text || !strcmp(text, coh_diffusion_injection_name(all[k]))) {
      *out = all[k];
      return COH_SUCCESS;
    }
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--inject '%s': exponential, buried or boundary",
                  text);
}

static coh_status load_options(const diffuse_args *a, diffuse_problem *pb) {
  coh_diffusion_solve_options *o = &pb->options;
  *o = coh_diffusion_solve_defaults();
  const char *s = a->solver ? a->solver : "fmg-pcg";
  if (!strcmp(s, "vcycle"))
    o->solver = COH_DIFFUSION_VCYCLE;
  else if (!strcmp(s, "fmg"))
    o->solver = COH_DIFFUSION_FMG;
  else if (!strcmp(s, "pcg"))
    o->solver = COH_DIFFUSION_PCG;
  else if (!strcmp(s, "fmg-pcg"))
    o->solver = COH_DIFFUSION_FMG_PCG;
  else
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--solver '%s': expected vcycle, fmg, pcg or fmg-pcg", s);
  pb->plan_options = coh_diffusion_plan_defaults();
  const char *prec = a->precision ? a->precision : "auto";
  if (!strcmp(prec, "double"))
    pb->plan_options.precision = COH_DIFFUSION_DOUBLE;
  else if (!strcmp(prec, "float-float"))
    pb->plan_options.precision = COH_DIFFUSION_FLOAT_FLOAT;
  else if (strcmp(prec, "auto"))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--precision '%s': expected auto, double or float-float", prec);
  double v;
  if (a->tol) {
    if (!parse_numbers(a->tol, &v, 1, 0, NULL) || !(v > 0.0 && v < 1.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--tol '%s': expected a number in (0, 1)",
                      a->tol);
    o->tol = v;
  }
  if (a->max_cycles) {
    if (!parse_numbers(a->max_cycles, &v, 1, 0, NULL) || v != floor(v) || v < 1 ||
        v > COH_DIFFUSION_MAX_HISTORY)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--max-cycles '%s': expected 1..%d",
                      a->max_cycles, COH_DIFFUSION_MAX_HISTORY);
    o->max_cycles = (int)v;
  }
  coh_status st;
  if ((st = check_output(a->out_phi, "--out-phi", 0)) != COH_SUCCESS ||
      (st = check_output(a->out_rd, "--out-rd", 0)) != COH_SUCCESS ||
      (st = check_output(a->out_radiance, "--out-radiance", 1)) != COH_SUCCESS ||
      (st = check_output(a->out_exitance, "--out-exitance", 1)) != COH_SUCCESS)
    return st;
  return COH_SUCCESS;
}

static coh_status load_grid(const diffuse_args *a, coh_grid *g, int *known) {
  double v[3];
  int count = 0;
  if (a->grid) {
    if (!parse_numbers(a->grid, v, 3, 0, NULL))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--grid '%s': expected NX,NY,NZ", a->grid);
    for (int i = 0; i < 3; i++)
      if (v[i] != floor(v[i]) || v[i] < 1 || v[i] > (1 << 20))
        return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                        "--grid '%s': node counts must be whole numbers >= 2", a->grid);
    g->nx = (int)v[0];
    g->ny = (int)v[1];
    g->nz = (int)v[2];
    *known = 1;
  }
  g->hx = g->hy = g->hz = 1.0;
  if (a->spacing) {
    if (!parse_numbers(a->spacing, v, 3, 1, &count) || count == 2)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--spacing '%s': expected H or HX,HY,HZ (mm)",
                      a->spacing);
    g->hx = v[0];
    g->hy = count == 3 ? v[1] : v[0];
    g->hz = count == 3 ? v[2] : v[0];
    if (!(g->hx > 0 && g->hy > 0 && g->hz > 0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--spacing '%s': spacings must be > 0",
                      a->spacing);
  }
  return COH_SUCCESS;
}

int diffuse_load(const diffuse_args *a, diffuse_problem *pb) {
  coh_status st = COH_SUCCESS;
  int known = 0;
  field f[4] = {{a->sigma_a, "--sigma-a", 0, 0, {0}},
                {a->sigma_s, "--sigma-s", 0, 0, {0}},
                {a->kappa, "--kappa", 0, 0, {0}},
                {a->mu, "--mu", 0, 0, {0}}};
  const int optical = a->sigma_a || a->sigma_s;
  COH_TRY(st, load_grid(a, &pb->grid, &known));
  COH_TRY(st, load_options(a, pb));
  if (optical && (a->kappa || a->mu)) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "give the material as --sigma-a/--sigma-s or as --kappa/--mu, not both");
    goto cleanup;
  }
  if (optical ? !(a->sigma_a && a->sigma_s) : !(a->kappa && a->mu)) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "the material needs --sigma-a and --sigma-s, or --kappa and --mu");
    goto cleanup;
  }
  for (int i = 0; i < 4; i++)
    COH_TRY(st, field_load(&f[i], &pb->grid, &known));
  if (!known) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "--grid NX,NY,NZ is needed when no material volume gives the shape");
    goto cleanup;
  }
  COH_TRY(st, coh_grid_validate(&pb->grid));
  pb->channels = 1;
  for (int i = 0; i < 4; i++)
    if (f[i].spec && !f[i].is_value && f[i].vol.channels == 3) pb->channels = 3;

  const size_t n = coh_grid_nodes(&pb->grid);
  /* What the grid asks for, against the machine, before anything is allocated. Measured peak RSS
   * growth per node and channel (96^3 and 128^3): 24-25 bytes of host arrays beside an OpenCL
   * device's buffers (those are checked against the device when made), 84 in all on cpu-ref. */
  const char *bound = NULL, *device = a->device ? a->device : getenv("COH_DEVICE");
  const uint64_t available = coh_host_memory_available(&bound);
  const double per_node = 24.0 + (device && !strcmp(device, "cpu-ref") ? 60.0 : 0.0);
  const double wanted = per_node * (double)n * (double)pb->channels;
  if (bound && wanted > (double)available) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "the grid %dx%dx%d (%zu nodes, %d channel%s) needs about %.3g GB of host memory "
                  "for its fields, more than the %.3g GB that %s leaves",
                  pb->grid.nx, pb->grid.ny, pb->grid.nz, n, pb->channels,
                  pb->channels > 1 ? "s" : "", wanted / 1e9, (double)available / 1e9, bound);
    goto cleanup;
  }
  pb->kappa = malloc(n * pb->channels * sizeof *pb->kappa);
  pb->mu = malloc(n * pb->channels * sizeof *pb->mu);
  if (!pb->kappa || !pb->mu) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory for the material");
    goto cleanup;
  }
  for (int c = 0; c < pb->channels; c++)
    for (size_t p = 0; p < n; p++) {
      const float x = field_at(&f[optical ? 0 : 2], c, p, n),
                  y = field_at(&f[optical ? 1 : 3], c, p, n);
      if (!(isfinite(x) && x > 0.0f)) {
        st = bad_value(&f[optical ? 0 : 2], &pb->grid, p, c, x, "finite and > 0");
        goto cleanup;
      }
      if (!(isfinite(y) && y > 0.0f)) {
        st = bad_value(&f[optical ? 1 : 3], &pb->grid, p, c, y, "finite and > 0");
        goto cleanup;
      }
      if (optical) {
        pb->kappa[c * n + p] = (float)(1.0 / (3.0 * ((double)x + y)));
        pb->mu[c * n + p] = x;
      } else {
        if ((double)x > (1.0 + 1e-6) / (3.0 * y)) {
          st = bad_value(&f[2], &pb->grid, p, c, x,
                         "<= 1/(3 mu) (kappa = 1/(3(sigma_a+sigma_s')) with sigma_s' >= 0)");
          goto cleanup;
        }
        pb->kappa[c * n + p] = x;
        pb->mu[c * n + p] = y;
      }
    }

  /* The boundary constant. */
  double v;
  if (a->C) {
    if (!parse_numbers(a->C, &v, 1, 0, NULL) || !(v >= 1.0)) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--C '%s': expected a number >= 1 (C = (1+F_dr)/(1-F_dr))", a->C);
      goto cleanup;
    }
    pb->C = v;
    pb->C_source = "--C";
  } else {
    double eta = 1.3;
    if (a->eta && (!parse_numbers(a->eta, &eta, 1, 0, NULL) || !(eta >= 1.0))) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "--eta '%s': expected a refractive index >= 1",
                    a->eta);
      goto cleanup;
    }
    pb->C = coh_boundary_constant(eta, COH_FDR_GROENHUIS);
    if (!isfinite(pb->C)) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--eta %g: outside the range of the Groenhuis F_dr fit (give --C)", eta);
      goto cleanup;
    }
    pb->C_source = "eta (Groenhuis F_dr)";
  }
  COH_TRY(st, parse_face(a->face, "--face", &pb->face));
  COH_TRY(st, parse_face(a->out_face, "--out-face", &pb->out_face));
  COH_TRY(st, load_source(a, pb, known));
  COH_TRY(st, load_light(a, pb));
  COH_TRY(st, parse_injection(a->inject, &pb->injection));
  if (!pb->light && !pb->point_source && !pb->density) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "--light none with no --source: nothing to solve for (phi = 0)");
    goto cleanup;
  }
  if (a->out_rd && !pb->point_light && !pb->point_source) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "--out-rd needs a point light (--light point:X,Y) or a point source");
    goto cleanup;
  }
  if (a->warm) {
    cli_volume w;
    COH_TRY(st, cli_read_volume(a->warm, "--warm", &w));
    if (w.nx != pb->grid.nx || w.ny != pb->grid.ny || w.nz != pb->grid.nz ||
        w.channels != pb->channels) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "--warm '%s': shape (%d,%d,%d%s) does not match the solution's "
                    "(%d,%d,%d%s)",
                    a->warm, w.nz, w.ny, w.nx, w.channels == 3 ? ",3" : "", pb->grid.nz,
                    pb->grid.ny, pb->grid.nx, pb->channels == 3 ? ",3" : "");
      free(w.data);
      goto cleanup;
    }
    pb->warm = w.data;
    pb->options.warm_start = 1;
  }
cleanup:
  for (int i = 0; i < 4; i++)
    free(f[i].vol.data);
  return st;
}

void diffuse_free(diffuse_problem *pb) {
  free(pb->kappa);
  free(pb->mu);
  free(pb->light);
  free(pb->density);
  free(pb->warm);
  memset(pb, 0, sizeof *pb);
}
