/* coh polygrid: polygrids in object volumes (thesis §6.4; docs/polygrid.md):
 *   polycube: a closed mesh voxelised at a cube size keeping its topology, its report and
 *             boundary surface as PLY;
 *   build:    the polycube's polygrid fitted to the mesh, checked, saved (a .pg file);
 *   solve:    diffusion under a directional or point light (host/cli/cmd_polygrid_solve.c). */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli/cli.h"
#include "cli/cli_polygrid.h"

static int polycube(int argc, char **argv) {
  const char *mesh = NULL, *cube = NULL, *unit = NULL, *out_ply = NULL;
  int json = 0;
  const cli_option options[] = {
      {"mesh", "FILE", &mesh, NULL, "closed triangle mesh (OBJ, OFF, PLY, STL, ...)"},
      {"cube-size", "S|auto", &cube, NULL,
       "cube edge in mesh units; auto: the size `build` would choose (default R and budget)"},
      {"unit-mm", "K", &unit, NULL, "a mesh unit is K mm (default 1)"},
      {"out-ply", "FILE.ply", &out_ply, NULL, "the polycube's boundary surface"},
      {"json", NULL, NULL, &json, "print the report as one JSON object"},
      {0}};
  const cli_command cmd = {"polygrid polycube",
                           "--mesh FILE --cube-size S|auto [options]",
                           "Voxelise a closed mesh into a polycube that keeps its topology "
                           "(thesis §6.4.1, Fig. 6.5a)",
                           "Cube centres inside the mesh (ray parity on three axes, majority) "
                           "and every cube the surface\ntouches; then the outside ones carved "
                           "away while the topology holds (thin parts stay a cube\nthick). The "
                           "boundary surface must have the mesh's Euler characteristic and "
                           "component\ncount, else exit 2 asking for a smaller cube size. "
                           "Pinched vertices are split first.",
                           options,
                           0,
                           0};
  int n = 0;
  const int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  double size = 0.0, k = 1.0;
  const int automatic = cube && !strcmp(cube, "auto");
  if (!mesh || !cube || (!automatic && (!cli_numbers(cube, ',', &size, 1, 0) || !(size > 0.0)))) {
    fprintf(stderr,
            "coh polygrid polycube: --mesh FILE and --cube-size S > 0 or auto are required\n");
    return 2;
  }
  if (unit && (!cli_numbers(unit, ',', &k, 1, 0) || !(k > 0.0))) {
    fprintf(stderr, "coh polygrid polycube: --unit-mm '%s': expected a number > 0\n", unit);
    return 2;
  }
  coh_mesh m;
  coh_polycube p;
  coh_polycube_topology t;
  memset(&p, 0, sizeof p);
  coh_mesh_pinch_report pinches;
  memset(&pinches, 0, sizeof pinches);
  coh_status st;
  if (automatic) { /* the build's choice; its grid is not needed here */
    const coh_polygrid_build_options bo = coh_polygrid_build_defaults();
    cli_polygrid_built b;
    st = cli_polygrid_build_mesh(mesh, 1.0, "auto", &bo, &b);
    if (st != COH_SUCCESS) return cli_report("polygrid polycube", st);
    coh_polygrid_free(&b.grid);
    m = b.mesh;
    p = b.polycube;
    pinches = b.pinches;
    size = b.report.cube_size;
  } else {
    st = coh_mesh_read(mesh, 1.0, &m);
    if (st != COH_SUCCESS) return cli_report("polygrid polycube", st);
    st = coh_mesh_require_closed(&m, mesh);
    if (st == COH_SUCCESS) st = coh_mesh_split_pinches(&m, &pinches);
    if (st == COH_SUCCESS) st = coh_polycube_from_mesh(&m, size, &p);
  }
  if (st == COH_SUCCESS) st = coh_polycube_topology_check(&p, &t);
  if (st == COH_SUCCESS && out_ply) {
    coh_mesh surface;
    st = coh_polycube_surface(&p, &surface);
    if (st == COH_SUCCESS) st = coh_mesh_write_ply(out_ply, &surface);
    coh_mesh_free(&surface);
  }
  if (st == COH_SUCCESS && json)
    printf("{\"cubes\": %zu, \"added_cubes\": %zu, \"thickened_parts\": %zu, "
           "\"mended_cubes\": %zu, \"pinches_split\": %zu, \"lattice\": [%d, %d, %d], "
           "\"cube_size\": %g, \"cube_mm\": %g, \"components\": %zu, \"euler_characteristic\": "
           "%ld, \"genus\": %ld, \"boundary_faces\": %zu}\n",
           p.cubes, p.added_cubes, p.thickened_parts, p.mended_cubes, pinches.split_vertices, p.nx,
           p.ny, p.nz, size, size * k, t.components, t.euler_characteristic, t.genus, t.faces);
  else if (st == COH_SUCCESS)
    printf("polycube of %s: %zu cubes of %g (%g mm) on a %dx%dx%d lattice, %zu beyond the "
           "centre-inside set in %zu thickened part(s) (%zu mended contacts), %zu pinched "
           "vertex(es) split; %zu component(s), genus %ld (Euler characteristic %ld)\n",
           mesh, p.cubes, size, size * k, p.nx, p.ny, p.nz, p.added_cubes, p.thickened_parts,
           p.mended_cubes, pinches.split_vertices, t.components, t.genus, t.euler_characteristic);
  coh_polycube_free(&p);
  coh_mesh_free(&m);
  return st == COH_SUCCESS ? 0 : cli_report("polygrid polycube", st);
}

/* "i j k": three decimal integers in 0..4095 (the polycube's lattice limit) and nothing else;
 * parsed with strtol, as sscanf's %d has no defined result past INT_MAX. */
static int cube_line(const char *text, int c[3]) {
  const char *p = text;
  for (int a = 0; a < 3; a++) {
    p += strspn(p, " \t");
    if (!isdigit((unsigned char)*p)) return 0;
    char *end = NULL;
    errno = 0;
    const long v = strtol(p, &end, 10);
    if (errno || v > 4095 || (*end && !strchr(" \t\r\n", *end))) return 0;
    c[a] = (int)v;
    p = end;
  }
  return !p[strspn(p, " \t\r\n")];
}

/* An explicit polycube: "i j k" per line (integers >= 0; '#' starts a comment). */
static coh_status read_cube_list(const char *path, double size, const double origin[3],
                                 coh_polycube *out) {
  FILE *fp = fopen(path, "r");
  if (!fp) return coh_fail(COH_ERROR_IO, "%s: cannot open the cube list", path);
  size_t count = 0, cap = 0, line = 0;
  int *ijk = NULL;
  char buf[256];
  coh_status st = COH_SUCCESS;
  while (st == COH_SUCCESS && fgets(buf, sizeof buf, fp)) {
    line++;
    char *hash = strchr(buf, '#');
    if (hash) *hash = '\0';
    if (!buf[strspn(buf, " \t\r\n")]) continue; /* blank */
    int c[3];
    if (!cube_line(buf, c)) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "%s line %zu: expected three integers i j k in 0..4095",
                    path, line);
      break;
    }
    if (count == cap) {
      cap = cap ? 2 * cap : 64;
      int *grown = realloc(ijk, 3 * cap * sizeof *ijk);
      if (!grown) {
        st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "%s: %zu cubes", path, count);
        break;
      }
      ijk = grown;
    }
    memcpy(ijk + 3 * count++, c, sizeof c);
  }
  fclose(fp);
  if (st == COH_SUCCESS && !count)
    st = coh_fail(COH_ERROR_BAD_INPUT, "%s: no cubes in the list", path);
  if (st == COH_SUCCESS) {
    st = coh_polycube_from_list(ijk, count, size, origin, out);
    if (st != COH_SUCCESS) st = cli_with_context(COH_ERROR_BAD_INPUT, path);
  }
  free(ijk);
  return st;
}

/* Whether two paths name one existing file (the same inode), so an output would replace an input.
 */
static int same_file(const char *a, const char *b) {
  struct stat sa, sb;
  return a && b && stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

/* The explicit polycube of --cubes, its grid, and (with --mesh) the fit to that mesh. */
static coh_status build_from_list(const char *cubes, const char *mesh_path, double unit_mm,
                                  double size, const double origin[3],
                                  const coh_polygrid_build_options *o, cli_polygrid_built *b) {
  memset(b, 0, sizeof *b);
  coh_status st = COH_SUCCESS;
  if (mesh_path) {
    st = coh_mesh_read(mesh_path, unit_mm, &b->mesh);
    if (st == COH_SUCCESS) st = coh_mesh_require_closed(&b->mesh, mesh_path);
  }
  if (st == COH_SUCCESS) st = read_cube_list(cubes, size, origin, &b->polycube);
  if (st == COH_SUCCESS) st = coh_polygrid_from_polycube(&b->polycube, o->res, &b->grid);
  if (st == COH_SUCCESS && mesh_path)
    st = coh_polygrid_fit_to_mesh(&b->grid, &b->mesh, &o->fit, &b->report.fit);
  b->report.cube_size = size;
  b->report.res = o->res;
  return st;
}

static int build(int argc, char **argv) {
  const char *mesh_path = NULL, *cubes = NULL, *origin_s = NULL, *cube = NULL, *res_s = NULL,
             *unit = NULL, *out = NULL, *first = NULL, *max_s = NULL;
  int json = 0;
  const cli_option options[] = {
      {"mesh", "FILE", &mesh_path, NULL, "closed triangle mesh (OBJ, OFF, PLY, STL, ...)"},
      {"cubes", "FILE", &cubes, NULL, "an explicit polycube: 'i j k' per line (else the mesh's)"},
      {"origin", "X,Y,Z", &origin_s, NULL, "with --cubes: the lattice origin (default 0,0,0)"},
      {"cube-size", "S|auto", &cube, NULL,
       "polycube cube edge in mesh units (default auto: the largest keeping the topology)"},
      {"res", "R", &res_s, NULL, "cells per cube edge (default 8; lowered to fit --max-nodes)"},
      {"max-nodes", "N", &max_s, NULL, "node budget (default 250000)"},
      {"unit-mm", "K", &unit, NULL, "a mesh unit is K mm (default 1)"},
      {"first-layer", "F", &first, NULL, "first interior layer at F x the boundary spacing (0.1)"},
      {"out", "FILE.pg", &out, NULL, "the polygrid file"},
      {"json", NULL, NULL, &json, "print the report as one JSON object"},
      {0}};
  const cli_command cmd = {
      "polygrid build",
      "(--mesh FILE | --cubes FILE [--mesh FILE]) [--cube-size S|auto] [--res R] --out FILE.pg",
      "Build a polygrid, fitted to a closed mesh (thesis §6.4.1, Fig. 6.5)",
      "The mesh's polycube (or an explicit list of cubes), R^3 cells per cube; with a mesh, "
      "boundary nodes\nprojected onto it and evened out, the first interior layer at d, the rest "
      "smoothed and\nvariance-minimised; inverted cells are repaired, and more than 1% invalid "
      "fails (exit 2).\nThe polycube keeps the mesh's topology (thin parts kept a cube thick); "
      "--cube-size auto\npicks the largest size that does and fits within --max-nodes. Pinched "
      "vertices (coincident\nvertices welded) are split. Without a mesh the grid stays "
      "axis-aligned.",
      options,
      0,
      0};
  int n = 0;
  const int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  double size = 0.0, k = 1.0, origin[3] = {0, 0, 0};
  long res = 8, max_nodes = 250000;
  coh_polygrid_build_options bo = coh_polygrid_build_defaults();
  if ((!mesh_path && !cubes) || !out ||
      (cubes && (!cube || !cli_numbers(cube, ',', &size, 1, 0) || !(size > 0.0))) ||
      (res_s && !cli_integer(res_s, 2, 256, &res)) ||
      (max_s && !cli_integer(max_s, 64, 1L << 30, &max_nodes)) ||
      (unit && (!cli_numbers(unit, ',', &k, 1, 0) || !(k > 0.0))) ||
      (origin_s && (!cubes || !cli_numbers(origin_s, ',', origin, 3, 0))) ||
      (first && (!cli_numbers(first, ',', &bo.fit.first_layer, 1, 0) ||
                 !(bo.fit.first_layer > 0.0) || !(bo.fit.first_layer < 1.0)))) {
    fprintf(stderr, "coh polygrid build: needs --mesh FILE and/or --cubes FILE (with --cube-size "
                    "S > 0), --out FILE.pg; --cube-size S|auto, --res 2..256, --max-nodes "
                    "64..2^30, --unit-mm > 0, --origin X,Y,Z (with --cubes), 0 < --first-layer "
                    "< 1\n");
    return 2;
  }
  if (same_file(out, mesh_path) || same_file(out, cubes)) {
    fprintf(stderr, "coh polygrid build: --out '%s' is the input %s: choose another path\n", out,
            same_file(out, mesh_path) ? "--mesh" : "--cubes");
    return 2;
  }
  bo.res = (int)res;
  bo.max_nodes = (size_t)max_nodes;
  cli_polygrid_built b;
  coh_status st;
  if (cubes) {
    for (int a = 0; a < 3; a++)
      origin[a] *= k;
    st = build_from_list(cubes, mesh_path, k, size * k, origin, &bo, &b);
  } else {
    st = cli_polygrid_build_mesh(mesh_path, k, cube, &bo, &b);
  }
  const coh_polygrid *g = &b.grid;
  const coh_polygrid_fit_report *fr = &b.report.fit;
  if (st == COH_SUCCESS) st = coh_polygrid_save(out, g, mesh_path ? &b.mesh : NULL);
  if (st == COH_SUCCESS && json) {
    printf("{\"cubes\": %zu, \"res\": %d, \"fitted\": %s, \"nodes\": %zu, \"boundary_nodes\": "
           "%zu, \"boundary_spacing\": %.6g, \"first_layer\": %.6g, \"even_iterations\": %d, "
           "\"variance_before\": %.6g, \"variance_after\": %.6g, \"inverted_before_repair\": "
           "%zu, \"inverted\": %zu, \"inward_boundary\": %zu, \"degenerate_links\": %zu, "
           "\"min_weight_ratio\": %.4g, \"max_aspect\": %.4g, \"seconds\": %.3f, ",
           g->cubes, g->res, mesh_path ? "true" : "false", g->nodes, g->boundary,
           fr->boundary_spacing, fr->first_layer, fr->even_iterations, fr->variance_before,
           fr->variance_after, fr->inverted_before_repair, fr->validity.inverted,
           fr->validity.inward_boundary, fr->validity.degenerate, fr->validity.min_weight_ratio,
           fr->validity.max_aspect, fr->seconds);
    if (!cubes) {
      cli_polygrid_print_build(stdout, &b, 1);
      coh_polycube_topology t;
      if (coh_polycube_topology_check(&b.polycube, &t) == COH_SUCCESS)
        printf(", \"components\": %zu, \"genus\": %ld, \"euler_characteristic\": %ld", t.components,
               t.genus, t.euler_characteristic);
    } else {
      printf("\"cube_size\": %.9g", size * k);
    }
    printf("}\n");
  } else if (st == COH_SUCCESS && mesh_path) {
    if (!cubes) cli_polygrid_print_build(stdout, &b, 0);
    printf("polygrid of %s: %zu cubes x %d^3 cells, %zu nodes + %zu boundary nodes; fitted in "
           "%.2f s (%zu inverted cells before repair, %zu left; smallest weight ratio %.3g) -> "
           "%s\n",
           mesh_path, g->cubes, g->res, g->nodes, g->boundary, fr->seconds,
           fr->inverted_before_repair, fr->validity.inverted, fr->validity.min_weight_ratio, out);
  } else if (st == COH_SUCCESS) {
    printf("polygrid of %s: %zu cubes x %d^3 cells, %zu nodes + %zu boundary nodes, "
           "axis-aligned -> %s\n",
           cubes, g->cubes, g->res, g->nodes, g->boundary, out);
  }
  cli_polygrid_built_free(&b);
  return st == COH_SUCCESS ? 0 : cli_report("polygrid build", st);
}

int cmd_polygrid(int argc, char **argv) {
  if (argc >= 1 && !strcmp(argv[0], "solve")) return cli_polygrid_solve(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "polycube")) return polycube(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "build")) return build(argc - 1, argv + 1);
  FILE *out = argc >= 1 && (!strcmp(argv[0], "--help") || !strcmp(argv[0], "-h")) ? stdout : stderr;
  if (argc >= 1 && out == stderr) fprintf(stderr, "coh polygrid: unknown command '%s'\n", argv[0]);
  fprintf(out, "usage: coh polygrid polycube --mesh FILE --cube-size S [--out-ply F] [--json]\n"
               "       coh polygrid build --mesh FILE | --cubes FILE --cube-size S [--res R] --out "
               "FILE.pg\n"
               "       coh polygrid solve --polygrid FILE.pg --light dir:X,Y,Z|point:X,Y,Z "
               "[options]\n\n"
               "Polygrids in object volumes (thesis §6.4; docs/polygrid.md); each has --help.\n");
  return out == stdout ? 0 : 2;
}
