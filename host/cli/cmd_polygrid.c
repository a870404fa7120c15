/* coh polygrid: polygrids in object volumes (thesis §6.4; docs/polygrid.md). Built so far: the
 * polycube step — a closed mesh voxelised at a cube size keeping its topology, or a list of
 * cubes — with its topology report and boundary surface as PLY. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"

static int polycube(int argc, char **argv) {
  const char *mesh = NULL, *cube = NULL, *unit = NULL, *out_ply = NULL;
  int json = 0;
  const cli_option options[] = {
      {"mesh", "FILE", &mesh, NULL, "closed triangle mesh (OBJ, OFF, PLY, STL, ...)"},
      {"cube-size", "S", &cube, NULL, "cube edge in mesh units"},
      {"unit-mm", "K", &unit, NULL, "a mesh unit is K mm (default 1)"},
      {"out-ply", "FILE.ply", &out_ply, NULL, "the polycube's boundary surface"},
      {"json", NULL, NULL, &json, "print the report as one JSON object"},
      {0}};
  const cli_command cmd = {"polygrid polycube",
                           "--mesh FILE --cube-size S [options]",
                           "Voxelise a closed mesh into a polycube that keeps its topology "
                           "(thesis §6.4.1, Fig. 6.5a)",
                           "Cube centres inside the mesh (ray parity on three axes, majority) "
                           "form the polycube; cubes meeting\nonly at an edge or corner are "
                           "mended; the boundary surface must have the mesh's Euler\n"
                           "characteristic and component count, else exit 2 asking for a "
                           "smaller cube size.",
                           options,
                           0,
                           0};
  int n = 0;
  const int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  double size = 0.0, k = 1.0;
  if (!mesh || !cube || !cli_numbers(cube, ',', &size, 1, 0) || !(size > 0.0)) {
    fprintf(stderr, "coh polygrid polycube: --mesh FILE and --cube-size S > 0 are required\n");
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
  coh_status st = coh_mesh_read(mesh, 1.0, &m);
  if (st != COH_SUCCESS) return cli_report("polygrid polycube", st);
  st = coh_polycube_from_mesh(&m, size, &p);
  if (st == COH_SUCCESS) st = coh_polycube_topology_check(&p, &t);
  if (st == COH_SUCCESS && out_ply) {
    coh_mesh surface;
    st = coh_polycube_surface(&p, &surface);
    if (st == COH_SUCCESS) st = coh_mesh_write_ply(out_ply, &surface);
    coh_mesh_free(&surface);
  }
  if (st == COH_SUCCESS && json)
    printf("{\"cubes\": %zu, \"added_cubes\": %zu, \"lattice\": [%d, %d, %d], \"cube_size\": %g, "
           "\"cube_mm\": %g, \"components\": %zu, \"euler_characteristic\": %ld, \"genus\": %ld, "
           "\"boundary_faces\": %zu}\n",
           p.cubes, p.added_cubes, p.nx, p.ny, p.nz, size, size * k, t.components,
           t.euler_characteristic, t.genus, t.faces);
  else if (st == COH_SUCCESS)
    printf("polycube of %s: %zu cubes of %g (%g mm) on a %dx%dx%d lattice, %zu added to mend "
           "contacts; %zu component(s), genus %ld (Euler characteristic %ld)\n",
           mesh, p.cubes, size, size * k, p.nx, p.ny, p.nz, p.added_cubes, t.components, t.genus,
           t.euler_characteristic);
  coh_polycube_free(&p);
  coh_mesh_free(&m);
  return st == COH_SUCCESS ? 0 : cli_report("polygrid polycube", st);
}

int cmd_polygrid(int argc, char **argv) {
  if (argc >= 1 && !strcmp(argv[0], "polycube")) return polycube(argc - 1, argv + 1);
  FILE *out = argc >= 1 && (!strcmp(argv[0], "--help") || !strcmp(argv[0], "-h")) ? stdout : stderr;
  fprintf(out, "usage: coh polygrid polycube --mesh FILE --cube-size S [--out-ply F] [--json]\n\n"
               "Polygrids in object volumes (thesis §6.4). Built so far: the polycube step;\n"
               "the grids, packing and relaxation are to come (docs/polygrid.md).\n");
  return out == stdout ? 0 : 2;
}
