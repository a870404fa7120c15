/* Internal to the CLI: one polygrid solve with its outputs, shared by `coh polygrid solve` and
 * the demo (host/cli/cli_polygrid_run.c). */
#ifndef COH_CLI_POLYGRID_H
#define COH_CLI_POLYGRID_H

#include <stdio.h>

#include "coh/polygrid.h"

typedef struct cli_polygrid_job {
  const coh_polygrid *grid;     /* fitted or axis-aligned */
  const coh_polycube *polycube; /* for the axis-aligned light's shadows; may be NULL if fitted */
  const coh_mesh *mesh;    /* the object (fitted grids), NULL: the polycube's surface is shown */
  const float *kappa, *mu; /* per finest node */
  double C;
  coh_polygrid_light light;
  coh_polygrid_form form;
  int levels;
  int half; /* coefficients as 16-bit halves */
  coh_polygrid_solve_options solve;
  int depth_count; /* of solve.depths, for the report */
  int auto_depths; /* choose the depths from the reference (coh_polygrid_choose_depths) */
  const char *warm, *reference, *save_solution; /* solution files (npy), may be NULL */
  const char *out_ply, *out_image, *camera;
  int width, height;
} cli_polygrid_job;

/* A mesh read for a polygrid (unit_mm applied), its pinched vertices split, and its polygrid
 * built (coh_polygrid_build; cube_size "auto" or a number in mesh units, NULL: auto). */
typedef struct cli_polygrid_built {
  coh_mesh mesh;
  coh_polycube polycube;
  coh_polygrid grid;
  coh_mesh_pinch_report pinches;
  coh_polygrid_build_report report;
} cli_polygrid_built;
coh_status cli_polygrid_build_mesh(const char *path, double unit_mm, const char *cube_size,
                                   const coh_polygrid_build_options *opt, cli_polygrid_built *out);
void cli_polygrid_built_free(cli_polygrid_built *b);
/* The build's report: a JSON fragment (no braces) or a sentence. */
void cli_polygrid_print_build(FILE *out, const cli_polygrid_built *b, int json);

/* Light, solve, outputs; the JSON report to json (may be NULL). */
coh_status cli_polygrid_run(coh_ctx *ctx, const cli_polygrid_job *job, FILE *json);

#endif
