/* A polygrid from a mesh file for the CLI (host/cli/cli_polygrid.h): read, pinches split, the
 * cube size chosen or given, fitted; and what the build did, for the reports. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/cli_polygrid.h"

void cli_polygrid_built_free(cli_polygrid_built *b) {
  coh_polygrid_free(&b->grid);
  coh_polycube_free(&b->polycube);
  coh_mesh_free(&b->mesh);
}

coh_status cli_polygrid_build_mesh(const char *path, double unit_mm, const char *cube_size,
                                   const coh_polygrid_build_options *opt, cli_polygrid_built *out) {
  memset(out, 0, sizeof *out);
  coh_polygrid_build_options o = *opt;
  double size = 0.0;
  if (cube_size && strcmp(cube_size, "auto")) {
    if (!cli_numbers(cube_size, ',', &size, 1, 0) || !(size > 0.0))
      return coh_fail(COH_ERROR_BAD_INPUT, "--cube-size '%s': expected auto or a number > 0",
                      cube_size);
  }
  o.cube_size = size * unit_mm;
  coh_status st = coh_mesh_read(path, unit_mm, &out->mesh);
  if (st == COH_SUCCESS) st = coh_mesh_require_closed(&out->mesh, path);
  if (st == COH_SUCCESS) st = coh_mesh_split_pinches(&out->mesh, &out->pinches);
  if (st == COH_SUCCESS)
    st = coh_polygrid_build(&out->mesh, &o, &out->polycube, &out->grid, &out->report);
  if (st != COH_SUCCESS) {
    st = cli_with_context(st, path);
    cli_polygrid_built_free(out);
  }
  return st;
}

void cli_polygrid_print_build(FILE *out, const cli_polygrid_built *b, int json) {
  const coh_polycube *p = &b->polycube;
  const coh_mesh_pinch_report *s = &b->pinches;
  if (json) {
    fprintf(out,
            "\"cube_size\": %.9g, \"res\": %d, \"sizes_tried\": %d, \"added_cubes\": %zu, "
            "\"thickened_parts\": %zu, \"mended_cubes\": %zu, \"pinches_split\": %zu, "
            "\"pinch_copies\": %zu, \"pinch_largest_move\": %.6g",
            b->report.cube_size, b->report.res, b->report.sizes_tried, p->added_cubes,
            p->thickened_parts, p->mended_cubes, s->split_vertices, s->added_vertices,
            s->largest_move);
    return;
  }
  fprintf(out,
          "cube size %.6g (%s), R %d: %zu cubes, %zu beyond the centre-inside set in %zu "
          "thickened part(s), %zu mended",
          b->report.cube_size, b->report.automatic ? "chosen" : "given", b->report.res, p->cubes,
          p->added_cubes, p->thickened_parts, p->mended_cubes);
  if (s->split_vertices)
    fprintf(out,
            "; split %zu pinched vertex(es) into %zu more (first: vertex %u at (%g, %g, %g); "
            "moved up to %.3g)",
            s->split_vertices, s->added_vertices, s->first, s->first_position[0],
            s->first_position[1], s->first_position[2], s->largest_move);
  fprintf(out, "\n");
}
