/* coh diffuse: right-hand sides, the solve, the output files and the report. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/cmd_diffuse.h"
#include "coh/output_dir.h"
#include "core/error.h" /* COH_TRY only */

static double now_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int has_suffix(const char *path, const char *suffix) {
  size_t n = strlen(path), m = strlen(suffix);
  return n > m && strcasecmp(path + n - m, suffix) == 0;
}

/* A float32 npy of the given shape from channel-planar data (channels last on disk). */
static coh_status write_planar(const char *path, const float *data, int channels, int ndim,
                               const size_t *shape) {
  coh_array arr;
  memset(&arr, 0, sizeof arr);
  size_t full[4] = {shape[0], shape[1], shape[2], 3};
  const int rank = ndim + (channels == 3);
  coh_status st = coh_array_alloc(&arr, COH_DTYPE_F32, rank, full);
  if (st != COH_SUCCESS) return st;
  size_t n = 1;
  for (int d = 0; d < ndim; d++)
    n *= shape[d];
  float *out = arr.data;
  for (size_t p = 0; p < n; p++)
    for (int c = 0; c < channels; c++)
      out[p * channels + c] = data[c * n + p];
  st = coh_npy_write(path, &arr);
  coh_array_free(&arr);
  return st;
}

/* A face map (channels planar (ny, nx) maps) as npy, EXR (raw) or PNG/TIFF (scaled by the max). */
static coh_status write_map(const char *path, const float *maps, int channels, int nx, int ny) {
  const size_t m = (size_t)nx * ny, shape[3] = {(size_t)ny, (size_t)nx, 1};
  if (has_suffix(path, ".npy")) return write_planar(path, maps, channels, 2, shape);
  coh_image img;
  coh_status st = coh_image_alloc(&img, nx, ny, channels);
  if (st != COH_SUCCESS) return st;
  double peak = 0.0;
  for (size_t q = 0; q < m * channels; q++)
    peak = fmax(peak, maps[q]);
  const int exr = has_suffix(path, ".exr");
  const double scale = exr || peak <= 0.0 ? 1.0 : 1.0 / peak;
  for (size_t q = 0; q < m; q++)
    for (int c = 0; c < channels; c++)
      img.pixels[q * channels + c] = (float)(fmax(0.0, maps[c * m + q]) * scale);
  st = exr ? coh_exr_write(path, &img, COH_EXR_FLOAT) : coh_image_write(path, &img, 0);
  coh_image_free(&img);
  return st;
}

static void print_residuals(FILE *out, const coh_diffusion_report *r) {
  fputc('[', out);
  for (int c = 0; c < r->history; c++)
    fprintf(out, "%s%.6g", c ? ", " : "", r->residuals[c]);
  fputc(']', out);
}

static const char *solver_name(coh_diffusion_solver s) {
  return s == COH_DIFFUSION_FMG_PCG ? "fmg-pcg"
         : s == COH_DIFFUSION_PCG   ? "pcg"
         : s == COH_DIFFUSION_FMG   ? "fmg"
                                    : "vcycle";
}

static void report_json(const diffuse_problem *pb, coh_ctx *ctx,
                        const coh_diffusion_plan_info *info, const coh_diffusion_report *rep,
                        double plan_wall, const size_t clamped[2]) {
  const coh_diffusion_report *r = &rep[0];
  double seconds = 0.0;
  int cycles = 0, converged = 1;
  for (int c = 0; c < pb->channels; c++) {
    seconds += rep[c].seconds;
    cycles = rep[c].cycles > cycles ? rep[c].cycles : cycles;
    converged &= rep[c].converged;
  }
  printf("{\"device\": ");
  cli_json_string(stdout, coh_ctx_device(ctx)->id);
  printf(", \"device_name\": ");
  cli_json_string(stdout, coh_ctx_device(ctx)->name);
  printf(", \"grid\": [%d, %d, %d], \"spacing\": [%.9g, %.9g, %.9g], \"unknowns\": %zu, "
         "\"channels\": %d, \"centering\": \"vertex\", \"C\": %.9g, \"C_from\": ",
         pb->grid.nx, pb->grid.ny, pb->grid.nz, pb->grid.hx, pb->grid.hy, pb->grid.hz,
         coh_grid_nodes(&pb->grid), pb->channels, pb->C);
  cli_json_string(stdout, pb->C_source);
  printf(", \"solver\": \"%s\", \"precision\": \"%s\", \"tol\": %.3g, \"converged\": %s, "
         "\"cycles\": %d, \"residuals\": ",
         solver_name(pb->options.solver),
         info->precision == COH_DIFFUSION_FLOAT_FLOAT ? "float-float" : "double", pb->options.tol,
         converged ? "true" : "false", cycles);
  print_residuals(stdout, r);
  printf(
      ", \"residual\": %.6g, \"convergence_factor\": %.6g, \"smoothing\": {\"pre\": %d, "
      "\"post\": %d}, \"seconds\": %.6f, \"setup_seconds\": %.6f, \"build_seconds\": %.6f, "
      "\"plan_seconds\": %.6f, \"device_bytes\": %zu, \"bytes_per_unknown\": %.2f, \"levels\": [",
      r->residual, r->convergence_factor, r->pre_smooth, r->post_smooth, seconds,
      info->setup_seconds, info->build_seconds, plan_wall, info->device_bytes,
      info->bytes_per_unknown);
  for (int l = 0; l < info->levels; l++)
    printf("%s[%d, %d, %d]", l ? ", " : "", info->dims[l][0], info->dims[l][1], info->dims[l][2]);
  printf("], \"injection\": \"%s\", \"radiance_clamped\": %zu, \"exitance_clamped\": %zu",
         coh_diffusion_injection_name(pb->injection), clamped[0], clamped[1]);
  printf(", \"per_channel\": [");
  for (int c = 0; c < pb->channels; c++) {
    printf("%s{\"cycles\": %d, \"residual\": %.6g, \"convergence_factor\": %.6g, \"seconds\": "
           "%.6f, \"residuals\": ",
           c ? ", " : "", rep[c].cycles, rep[c].residual, rep[c].convergence_factor,
           rep[c].seconds);
    print_residuals(stdout, &rep[c]);
    printf("}");
  }
  printf("]}\n");
}

static void report_text(const diffuse_problem *pb, coh_ctx *ctx,
                        const coh_diffusion_plan_info *info, const coh_diffusion_report *rep,
                        const size_t clamped[2]) {
  printf(
      "coh diffuse on %s: %dx%dx%d nodes, spacing %g x %g x %g mm, %d channel%s, C = %.6g (%s)\n",
      coh_ctx_device(ctx)->id, pb->grid.nx, pb->grid.ny, pb->grid.nz, pb->grid.hx, pb->grid.hy,
      pb->grid.hz, pb->channels, pb->channels == 1 ? "" : "s", pb->C, pb->C_source);
  printf("  light injection: %s; negative outputs clamped to 0: %zu radiance, %zu exitance\n",
         coh_diffusion_injection_name(pb->injection), clamped[0], clamped[1]);
  printf("  levels:");
  for (int l = 0; l < info->levels; l++)
    printf(" %dx%dx%d", info->dims[l][0], info->dims[l][1], info->dims[l][2]);
  printf("\n  plan: build %.3f s, setup %.3f s, %.1f device bytes per unknown, phi in %s\n",
         info->build_seconds, info->setup_seconds, info->bytes_per_unknown,
         info->precision == COH_DIFFUSION_FLOAT_FLOAT ? "float-float" : "double");
  for (int c = 0; c < pb->channels; c++) {
    const coh_diffusion_report *r = &rep[c];
    printf("  channel %d: %s V(%d,%d), %d cycles, residual %.3g%s, factor %.3f, %.3f s\n", c,
           solver_name(pb->options.solver), r->pre_smooth, r->post_smooth, r->cycles, r->residual,
           r->converged ? "" : " (NOT converged)", r->convergence_factor, r->seconds);
    printf("    cycle  ||b-A phi||/||b||  factor\n");
    for (int k = 0; k < r->history; k++)
      printf("    %5d  %16.3e  %6.3f\n", k, r->residuals[k],
             k ? r->residuals[k] / r->residuals[k - 1] : 0.0);
  }
}

/* Rows (r_mm, R_d, J) along +x from (i0, j0) on the out-face maps (channels planar). */
static coh_status write_rd(const char *path, const diffuse_problem *pb, const float *rad,
                           const float *exitance, int i0, int j0) {
  const int rows = pb->grid.nx - i0, cols = 1 + 2 * pb->channels;
  const size_t m = (size_t)pb->grid.nx * pb->grid.ny;
  coh_array arr;
  memset(&arr, 0, sizeof arr);
  const size_t shape[2] = {(size_t)rows, (size_t)cols};
  coh_status st = coh_array_alloc(&arr, COH_DTYPE_F32, 2, shape);
  if (st != COH_SUCCESS) return st;
  float *o = arr.data;
  for (int r = 0; r < rows; r++) {
    const size_t q = (size_t)(i0 + r) + (size_t)pb->grid.nx * j0;
    o[r * cols] = (float)(r * pb->grid.hx);
    for (int c = 0; c < pb->channels; c++) {
      o[r * cols + 1 + c] = rad[c * m + q];
      o[r * cols + 1 + pb->channels + c] = exitance[c * m + q];
    }
  }
  st = coh_npy_write(path, &arr);
  coh_array_free(&arr);
  return st;
}

int diffuse_run(coh_ctx *ctx, const diffuse_args *a, const diffuse_problem *pb) {
  coh_status st = COH_SUCCESS;
  const coh_grid *g = &pb->grid;
  const size_t n = coh_grid_nodes(g), m = (size_t)g->nx * g->ny;
  const int ch = pb->channels;
  coh_diffusion_plan *plan = NULL;
  coh_diffusion_report rep[3];
  coh_diffusion_plan_info info;
  float *b = calloc(n * ch, sizeof *b), *phi = calloc(n * ch, sizeof *phi);
  float *rad = calloc(m * ch, sizeof *rad), *exitance = calloc(m * ch, sizeof *exitance);
  if (!b || !phi || !rad || !exitance) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "out of host memory for %zu nodes", n);
    goto cleanup;
  }
  for (int c = 0; c < ch; c++) {
    if (pb->light)
      COH_TRY(st,
              coh_diffusion_rhs_inject(ctx, g, pb->C, pb->face, pb->injection, pb->kappa + c * n,
                                       pb->mu + c * n, pb->light, b + c * n));
    if (pb->point_source)
      COH_TRY(st, coh_diffusion_rhs_point(g, pb->source_xyz[0], pb->source_xyz[1],
                                          pb->source_xyz[2], pb->source_power, b + c * n));
    if (pb->density) COH_TRY(st, coh_diffusion_rhs_source(g, pb->density + c * n, b + c * n));
  }
  if (pb->warm) memcpy(phi, pb->warm, n * ch * sizeof *phi);
  const double t0 = now_seconds();
  COH_TRY(st, coh_diffusion_plan_create_with(ctx, g, pb->C, ch, pb->kappa, pb->mu,
                                             &pb->plan_options, &plan));
  const double plan_wall = now_seconds() - t0;
  COH_TRY(st, coh_diffusion_plan_solve(plan, 1, b, phi, &pb->options, rep));
  COH_TRY(st, coh_diffusion_plan_get_info(plan, &info));

  /* Face outputs: the light map counts only on the lit face and only where it is the boundary
   * source; what eq. 8.9 still makes negative is clamped and counted. */
  const float *light =
      pb->out_face == pb->face && pb->injection == COH_DIFFUSION_INJECT_BOUNDARY ? pb->light : NULL;
  for (int c = 0; c < ch; c++)
    COH_TRY(st, coh_diffusion_face_outputs(ctx, g, pb->C, 1.0, pb->out_face, phi + c * n, light,
                                           rad + c * m, exitance + c * m));
  const size_t clamped[2] = {coh_diffusion_clamp_negative(rad, m * ch),
                             coh_diffusion_clamp_negative(exitance, m * ch)};
  COH_TRY(st, coh_output_set_begin()); /* every output or none */
  if (a->out_phi) {
    const size_t shape[3] = {(size_t)g->nz, (size_t)g->ny, (size_t)g->nx};
    COH_TRY(st, write_planar(a->out_phi, phi, ch, 3, shape));
  }
  if (a->out_radiance) COH_TRY(st, write_map(a->out_radiance, rad, ch, g->nx, g->ny));
  if (a->out_exitance) COH_TRY(st, write_map(a->out_exitance, exitance, ch, g->nx, g->ny));
  if (a->out_rd) {
    int i0 = pb->point_i, j0 = pb->point_j;
    if (!pb->point_light) {
      i0 = (int)lround(pb->source_xyz[0] / g->hx);
      j0 = (int)lround(pb->source_xyz[1] / g->hy);
    }
    COH_TRY(st, write_rd(a->out_rd, pb, rad, exitance, i0, j0));
  }
  COH_TRY(st, coh_output_set_finish(st));
  if (a->json)
    report_json(pb, ctx, &info, rep, plan_wall, clamped);
  else
    report_text(pb, ctx, &info, rep, clamped);
cleanup:
  st = coh_output_set_finish(st); /* after a failure: removes what the set holds */
  coh_diffusion_plan_destroy(&plan);
  free(b);
  free(phi);
  free(rad);
  free(exitance);
  return st;
}
