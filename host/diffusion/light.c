/* Right-hand sides (incident light on a face, volume and point sources), light maps, and the face
 * outputs (radiance, exitance) of include/coh/diffusion.h. The light and output formulas are the
 * ops diffusion.rhs_light and diffusion.face_outputs (kernels/diffusion_light.cl, twins in
 * light_ref.c); the sources are plain host loops. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "diffusion/light_internal.h"

static const coh_arg_kind rhs_light_sig[] = {COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_I32,
                                             COH_ARG_I32,    COH_ARG_I32,    COH_ARG_I32,
                                             COH_ARG_F32,    COH_ARG_F32,    COH_ARG_F32};
static const coh_op rhs_light_op = {.name = "diffusion.rhs_light",
                                    .program = "diffusion_light.cl",
                                    .kernel = "coh_diffusion_rhs_light",
                                    .arg_count = sizeof rhs_light_sig / sizeof rhs_light_sig[0],
                                    .signature = rhs_light_sig,
                                    .reference = coh_diffusion_rhs_light_ref,
                                    .needs_fp64 = 0};

static const coh_arg_kind outputs_sig[] = {COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER,
                                           COH_ARG_BUFFER, COH_ARG_I32,    COH_ARG_F32,
                                           COH_ARG_F32,    COH_ARG_F32,    COH_ARG_F32};
static const coh_op outputs_op = {.name = "diffusion.face_outputs",
                                  .program = "diffusion_light.cl",
                                  .kernel = "coh_diffusion_face_outputs",
                                  .arg_count = sizeof outputs_sig / sizeof outputs_sig[0],
                                  .signature = outputs_sig,
                                  .reference = coh_diffusion_face_outputs_ref,
                                  .needs_fp64 = 0};

static size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

static coh_status check_face(coh_diffusion_face face) {
  if (face != COH_DIFFUSION_FRONT && face != COH_DIFFUSION_BACK)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion: face %d is neither front nor back",
                    (int)face);
  return COH_SUCCESS;
}

coh_status coh_diffusion_light_scales(double C, coh_diffusion_light_coefficients *k) {
  if (!(isfinite(C) && C > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion: boundary constant C = %g: must be finite and > 0", C);
  const double fdr = (C - 1.0) / (C + 1.0);
  k->fdr = fdr;
  k->rhs = 2.0 / ((1.0 - fdr) * C); /* a_f q / (2C) per unit a_f L_i */
  k->rad_phi = (1.0 + 1.0 / C) / (4.0 * M_PI);
  k->rad_light = 4.0 / ((1.0 + fdr) * 4.0 * M_PI);
  k->exit_phi = 1.0 / (2.0 * C);
  k->exit_light = 1.0 / C;
  return COH_SUCCESS;
}

coh_status coh_diffusion_rhs_light_enqueue(coh_ctx *ctx, const coh_grid *grid, double C,
                                           coh_diffusion_face face, coh_buffer *light,
                                           coh_buffer *b) {
  coh_diffusion_light_coefficients k;
  coh_status st = coh_diffusion_light_scales(C, &k);
  if (st != COH_SUCCESS) return st;
  const coh_arg args[] = {
      COH_ARG_BUF(light),      COH_ARG_BUF(b),
      COH_ARG_INT(grid->nx),   COH_ARG_INT(grid->ny),
      COH_ARG_INT(grid->nz),   COH_ARG_INT(face == COH_DIFFUSION_BACK ? grid->nz - 1 : 0),
      COH_ARG_FLOAT(grid->hx), COH_ARG_FLOAT(grid->hy),
      COH_ARG_FLOAT(k.rhs)};
  const coh_range range = {
      .dims = 2,
      .global = {round_up((size_t)grid->nx, 16), round_up((size_t)grid->ny, 4), 1},
      .local = {16, 4, 1}};
  return coh_op_enqueue(ctx, &rhs_light_op, args, &range, (size_t)grid->nx * grid->ny * 12, 0, NULL,
                        NULL);
}

coh_status coh_diffusion_rhs_light(coh_ctx *ctx, const coh_grid *grid, double C,
                                   coh_diffusion_face face, const float *light, float *b) {
  coh_status st = COH_SUCCESS;
  coh_buffer *bl = NULL, *bb = NULL;
  COH_TRY(st, coh_grid_validate(grid));
  COH_TRY(st, check_face(face));
  if (!ctx || !light || !b) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion rhs_light: %s is NULL",
                  !ctx     ? "ctx"
                  : !light ? "light"
                           : "b");
    goto cleanup;
  }
  const size_t face_n = (size_t)grid->nx * grid->ny, n = coh_grid_nodes(grid);
  for (size_t m = 0; m < face_n; m++)
    if (!(isfinite(light[m]) && light[m] >= 0.0f)) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "diffusion rhs_light: L_i at pixel (x %zu, y %zu) is %g: must be finite and "
                    ">= 0",
                    m % (size_t)grid->nx, m / (size_t)grid->nx, (double)light[m]);
      goto cleanup;
    }
  COH_TRY(st, coh_buffer_create(ctx, face_n * sizeof(float), &bl));
  COH_TRY(st, coh_buffer_create(ctx, n * sizeof(float), &bb));
  COH_TRY(st, coh_buffer_write(ctx, bl, 0, face_n * sizeof(float), light));
  COH_TRY(st, coh_buffer_write(ctx, bb, 0, n * sizeof(float), b));
  COH_TRY(st, coh_diffusion_rhs_light_enqueue(ctx, grid, C, face, bl, bb));
  COH_TRY(st, coh_buffer_read(ctx, bb, 0, n * sizeof(float), b));
cleanup:
  coh_buffer_destroy(&bl);
  coh_buffer_destroy(&bb);
  return st;
}

static double half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

coh_status coh_diffusion_rhs_source(const coh_grid *grid, const float *density, float *b) {
  coh_status st = coh_grid_validate(grid);
  if (st != COH_SUCCESS) return st;
  if (!density || !b)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion rhs_source: %s is NULL",
                    !density ? "density" : "b");
  size_t p = 0;
  for (int k = 0; k < grid->nz; k++)
    for (int j = 0; j < grid->ny; j++)
      for (int i = 0; i < grid->nx; i++, p++) {
        if (!isfinite(density[p]))
          return coh_fail(COH_ERROR_BAD_INPUT,
                          "diffusion rhs_source: the density at node (%d,%d,%d) is %g", i, j, k,
                          (double)density[p]);
        const double V = grid->hx * half(i, grid->nx) * grid->hy * half(j, grid->ny) * grid->hz *
                         half(k, grid->nz);
        b[p] = (float)((double)b[p] + density[p] * V);
      }
  return COH_SUCCESS;
}

/* The node interval containing coordinate x along an axis and the fraction past its start;
 * 0 when x lies outside [0, (n-1) h] (with a little slack for rounding). */
static int locate(double x, int n, double h, int *i0, double *t) {
  const double len = (n - 1) * h, slack = 1e-9 * (len > 0 ? len : 1.0);
  if (!(x >= -slack && x <= len + slack)) return 0;
  double u = x / h;
  if (u < 0) u = 0;
  if (u > n - 1) u = n - 1;
  int i = (int)floor(u);
  if (i >= n - 1) i = n - 2;
  *i0 = i;
  *t = u - i;
  return 1;
}

coh_status coh_diffusion_rhs_point(const coh_grid *grid, double x, double y, double z, double power,
                                   float *b) {
  coh_status st = coh_grid_validate(grid);
  if (st != COH_SUCCESS) return st;
  if (!b) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion rhs_point: b is NULL");
  if (!isfinite(power))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion rhs_point: power %g", power);
  int i, j, k;
  double tx, ty, tz;
  if (!locate(x, grid->nx, grid->hx, &i, &tx) || !locate(y, grid->ny, grid->hy, &j, &ty) ||
      !locate(z, grid->nz, grid->hz, &k, &tz))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion: point source at (%g, %g, %g) mm lies outside the domain [0, %g] x "
                    "[0, %g] x [0, %g] mm",
                    x, y, z, (grid->nx - 1) * grid->hx, (grid->ny - 1) * grid->hy,
                    (grid->nz - 1) * grid->hz);
  for (int c = 0; c < 2; c++)
    for (int bb = 0; bb < 2; bb++)
      for (int a = 0; a < 2; a++) {
        const double w = (a ? tx : 1 - tx) * (bb ? ty : 1 - ty) * (c ? tz : 1 - tz);
        const size_t p =
            (size_t)(i + a) + (size_t)grid->nx * ((size_t)(j + bb) + (size_t)grid->ny * (k + c));
        b[p] = (float)((double)b[p] + w * power);
      }
  return COH_SUCCESS;
}

static coh_status face_centre(const coh_grid *grid, double x, double y, const char *what) {
  const double X = (grid->nx - 1) * grid->hx, Y = (grid->ny - 1) * grid->hy;
  const double sx = 1e-9 * X, sy = 1e-9 * Y;
  if (!(x >= -sx && x <= X + sx && y >= -sy && y <= Y + sy))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "diffusion: %s at (%g, %g) mm lies outside the face [0, %g] x [0, %g] mm", what,
                    x, y, X, Y);
  return COH_SUCCESS;
}

coh_status coh_diffusion_light_spot(const coh_grid *grid, double x, double y, double r,
                                    float *light) {
  coh_status st = coh_grid_validate(grid);
  if (st == COH_SUCCESS) st = face_centre(grid, x, y, "spot light");
  if (st != COH_SUCCESS) return st;
  if (!light || !(isfinite(r) && r > 0.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion spot light: %s",
                    !light ? "light is NULL" : "radius must be finite and > 0");
  for (int j = 0; j < grid->ny; j++)
    for (int i = 0; i < grid->nx; i++) {
      const double dx = i * grid->hx - x, dy = j * grid->hy - y;
      light[(size_t)i + (size_t)grid->nx * j] = dx * dx + dy * dy <= r * r ? 1.0f : 0.0f;
    }
  return COH_SUCCESS;
}

coh_status coh_diffusion_light_point(const coh_grid *grid, double x, double y, float *light,
                                     int *node_i, int *node_j) {
  coh_status st = coh_grid_validate(grid);
  if (st == COH_SUCCESS) st = face_centre(grid, x, y, "point light");
  if (st != COH_SUCCESS) return st;
  if (!light) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion point light: light is NULL");
  int i = (int)lround(x / grid->hx), j = (int)lround(y / grid->hy);
  i = i < 0 ? 0 : i >= grid->nx ? grid->nx - 1 : i;
  j = j < 0 ? 0 : j >= grid->ny ? grid->ny - 1 : j;
  memset(light, 0, (size_t)grid->nx * grid->ny * sizeof *light);
  const double area = grid->hx * half(i, grid->nx) * grid->hy * half(j, grid->ny);
  light[(size_t)i + (size_t)grid->nx * j] = (float)(1.0 / area);
  if (node_i) *node_i = i;
  if (node_j) *node_j = j;
  return COH_SUCCESS;
}

coh_status coh_diffusion_face_outputs_enqueue(coh_ctx *ctx, size_t count, double C, double ft,
                                              coh_buffer *phi, coh_buffer *light,
                                              coh_buffer *radiance, coh_buffer *exitance) {
  coh_diffusion_light_coefficients k;
  coh_status st = coh_diffusion_light_scales(C, &k);
  if (st != COH_SUCCESS) return st;
  const coh_arg args[] = {COH_ARG_BUF(phi),
                          COH_ARG_BUF(light),
                          COH_ARG_BUF(radiance),
                          COH_ARG_BUF(exitance),
                          COH_ARG_INT((int)count),
                          COH_ARG_FLOAT(ft * k.rad_phi),
                          COH_ARG_FLOAT(ft * k.rad_light),
                          COH_ARG_FLOAT(k.exit_phi),
                          COH_ARG_FLOAT(k.exit_light)};
  const coh_range range = {.dims = 1, .global = {round_up(count, 64), 1, 1}, .local = {64, 1, 1}};
  return coh_op_enqueue(ctx, &outputs_op, args, &range, count * 16, 0, NULL, NULL);
}

coh_status coh_diffusion_face_outputs(coh_ctx *ctx, const coh_grid *grid, double C, double ft,
                                      coh_diffusion_face face, const float *phi, const float *light,
                                      float *radiance, float *exitance) {
  coh_status st = COH_SUCCESS;
  coh_buffer *b[4] = {NULL, NULL, NULL, NULL};
  float *layer = NULL, *scratch = NULL;
  COH_TRY(st, coh_grid_validate(grid));
  COH_TRY(st, check_face(face));
  if (!ctx || !phi) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "diffusion face outputs: %s is NULL",
                  !ctx ? "ctx" : "phi");
    goto cleanup;
  }
  if (!(isfinite(ft) && ft >= 0.0 && ft <= 1.0)) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "diffusion face outputs: F_t = %g: a transmittance must be in [0, 1]", ft);
    goto cleanup;
  }
  const size_t m = (size_t)grid->nx * grid->ny, bytes = m * sizeof(float);
  const size_t k = face == COH_DIFFUSION_BACK ? (size_t)grid->nz - 1 : 0;
  layer = coh_calloc(m, sizeof *layer, "a face layer");
  scratch = coh_calloc(m, sizeof *scratch, "a face map");
  if (!layer || !scratch) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  memcpy(layer, phi + k * m, bytes);
  for (int i = 0; i < 4; i++)
    COH_TRY(st, coh_buffer_create(ctx, bytes, &b[i]));
  COH_TRY(st, coh_buffer_write(ctx, b[0], 0, bytes, layer));
  COH_TRY(st, coh_buffer_write(ctx, b[1], 0, bytes, light ? light : scratch)); /* scratch: 0 */
  COH_TRY(st, coh_diffusion_face_outputs_enqueue(ctx, m, C, ft, b[0], b[1], b[2], b[3]));
  COH_TRY(st, coh_buffer_read(ctx, b[2], 0, bytes, radiance ? radiance : scratch));
  COH_TRY(st, coh_buffer_read(ctx, b[3], 0, bytes, exitance ? exitance : scratch));
cleanup:
  for (int i = 0; i < 4; i++)
    coh_buffer_destroy(&b[i]);
  free(layer);
  free(scratch);
  return st;
}
