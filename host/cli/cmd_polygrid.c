/* coh polygrid: polygrids in object volumes (thesis §6.4; docs/polygrid.md). Built so far:
 *   polycube: a closed mesh voxelised at a cube size keeping its topology, its report and
 *             boundary surface as PLY;
 *   solve:    diffusion on the polycube's (axis-aligned) polygrid under a directional light,
 *             coarse to fine, with the boundary radiance as a coloured PLY and a top-view PNG. */
#include <math.h>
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

/* Radiance colour: a warm ramp of L / L_max. */
static void ramp(double v, float *rgb) {
  v = v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
  rgb[0] = (float)fmin(1.0, 1.6 * v + 0.05);
  rgb[1] = (float)fmin(1.0, fmax(0.0, 1.6 * v - 0.35));
  rgb[2] = (float)fmin(1.0, fmax(0.0, 2.2 * v - 1.2));
}

/* Each boundary node as a square of side h in its face plane, coloured by its radiance. */
static coh_status write_radiance_ply(const char *path, const coh_polygrid *g, const float *rad,
                                     double peak) {
  coh_mesh m;
  memset(&m, 0, sizeof m);
  m.vertex_count = 4 * g->boundary;
  m.triangle_count = 2 * g->boundary;
  m.positions = malloc(3 * m.vertex_count * sizeof(float));
  m.colors = malloc(3 * m.vertex_count * sizeof(float));
  m.triangles = malloc(3 * m.triangle_count * sizeof(unsigned));
  if (!m.positions || !m.colors || !m.triangles) {
    coh_mesh_free(&m);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid: the radiance mesh");
  }
  for (size_t b = 0; b < g->boundary; b++) {
    double x[3], c[3];
    size_t cell = 0;
    coh_polygrid_boundary_position(g, b, x, &cell);
    coh_polygrid_node_position(g, cell, c);
    int a = 0; /* the face's normal axis and side */
    for (int k = 1; k < 3; k++)
      if (fabs(x[k] - c[k]) > fabs(x[a] - c[a])) a = k;
    const int up = x[a] > c[a], u = (a + 1) % 3, v = (a + 2) % 3;
    const double du[4] = {-0.5, 0.5, 0.5, -0.5}, dv[4] = {-0.5, -0.5, 0.5, 0.5};
    float rgb[3];
    ramp(peak > 0.0 ? rad[b] / peak : 0.0, rgb);
    for (int q = 0; q < 4; q++) {
      const int k = up ? q : 3 - q; /* counter-clockwise seen from outside */
      float *p = m.positions + 3 * (4 * b + (size_t)q);
      p[a] = (float)x[a];
      p[u] = (float)(x[u] + du[k] * g->h);
      p[v] = (float)(x[v] + dv[k] * g->h);
      memcpy(m.colors + 3 * (4 * b + (size_t)q), rgb, sizeof rgb);
    }
    const unsigned o = (unsigned)(4 * b), t[6] = {o, o + 1, o + 2, o, o + 2, o + 3};
    memcpy(m.triangles + 6 * b, t, sizeof t);
  }
  coh_status st = coh_mesh_write_ply(path, &m);
  coh_mesh_free(&m);
  return st;
}

/* A view from +z: the radiance of the upward faces, one pixel per boundary node, magnified. */
static coh_status write_top_view(const char *path, const coh_polygrid *g, const coh_polycube *pc,
                                 const float *rad, double peak) {
  const int w = pc->nx * g->res, hgt = pc->ny * g->res, s = w < 400 ? 400 / w + 1 : 1;
  coh_image img;
  coh_status st = coh_image_alloc(&img, w * s, hgt * s, 3);
  if (st != COH_SUCCESS) return st;
  memset(img.pixels, 0, (size_t)w * s * hgt * s * 3 * sizeof(float));
  float *top = calloc((size_t)w * hgt, sizeof *top);
  int *seen = calloc((size_t)w * hgt, sizeof *seen);
  if (!top || !seen) st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid: the image");
  for (size_t b = 0; st == COH_SUCCESS && b < g->boundary; b++) {
    double x[3], c[3];
    size_t cell = 0;
    coh_polygrid_boundary_position(g, b, x, &cell);
    coh_polygrid_node_position(g, cell, c);
    if (!(x[2] - c[2] > 0.25 * g->h)) continue; /* upward faces only */
    const int i = (int)floor((x[0] - pc->origin[0]) / g->h),
              j = (int)floor((x[1] - pc->origin[1]) / g->h);
    if (i < 0 || j < 0 || i >= w || j >= hgt) continue;
    const size_t at = (size_t)i + (size_t)w * (size_t)(hgt - 1 - j); /* +y up in the picture */
    if (!seen[at] || x[2] > top[at]) {
      seen[at] = 1;
      top[at] = (float)x[2];
      float rgb[3];
      ramp(peak > 0.0 ? rad[b] / peak : 0.0, rgb);
      for (int dy = 0; dy < s; dy++)
        for (int dx = 0; dx < s; dx++) {
          const size_t px = ((at / (size_t)w) * (size_t)s + (size_t)dy) * (size_t)(w * s) +
                            (at % (size_t)w) * (size_t)s + (size_t)dx;
          memcpy(img.pixels + 3 * px, rgb, sizeof rgb);
        }
    }
  }
  if (st == COH_SUCCESS) st = coh_image_write(path, &img, 0);
  coh_image_free(&img);
  free(top);
  free(seen);
  return st;
}

/* Solves on a polycube and writes the outputs; shared by `solve` and the demo. */
static coh_status solve_polycube(coh_ctx *ctx, const coh_polycube *pc, int res, int levels,
                                 double sa, double ss, double C, const double dir[3],
                                 const char *out_ply, const char *out_image, FILE *json) {
  coh_polygrid g;
  coh_status st = coh_polygrid_from_polycube(pc, res, &g);
  if (st != COH_SUCCESS) return st;
  const size_t n = g.nodes, nb = g.boundary;
  float *kappa = malloc(n * sizeof(float)), *mu = malloc(n * sizeof(float));
  float *q = malloc(nb * sizeof(float)), *rad = malloc(nb * sizeof(float));
  float *phi = calloc(n, sizeof(float)), *phib = calloc(nb, sizeof(float));
  coh_polygrid_solve_report rep;
  memset(&rep, 0, sizeof rep);
  if (!kappa || !mu || !q || !rad || !phi || !phib) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid solve: %zu nodes", n);
  } else {
    for (size_t p = 0; p < n; p++) {
      kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
      mu[p] = (float)sa;
    }
    coh_polygrid_directional_light(&g, pc, C, dir, 1.0, q);
    coh_polygrid_plan *plan = NULL;
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.scheme = levels > 1 ? COH_POLYGRID_HIERARCHICAL : COH_POLYGRID_FLAT;
    st = coh_polygrid_plan_create(ctx, &g, levels, COH_POLYGRID_CONSERVATIVE, C, kappa, mu, NULL,
                                  &plan);
    if (st == COH_SUCCESS) st = coh_polygrid_plan_solve(plan, q, &o, phi, phib, &rep);
    coh_polygrid_plan_destroy(&plan);
  }
  double peak = 0.0;
  if (st == COH_SUCCESS) {
    coh_polygrid_radiance(&g, C, 1.0, phib, q, rad);
    for (size_t b = 0; b < nb; b++)
      peak = fmax(peak, rad[b]);
  }
  if (st == COH_SUCCESS && out_ply) st = write_radiance_ply(out_ply, &g, rad, peak);
  if (st == COH_SUCCESS && out_image) st = write_top_view(out_image, &g, pc, rad, peak);
  if (st == COH_SUCCESS && json) {
    fprintf(json,
            "{\"cubes\": %zu, \"res\": %d, \"nodes\": %zu, \"boundary_nodes\": %zu, "
            "\"levels\": %d, \"iterations\": [",
            g.cubes, res, n, nb, rep.levels);
    for (int l = 0; l < rep.levels; l++)
      fprintf(json, "%s%d", l ? ", " : "", rep.sweeps[l]);
    fprintf(json, "], \"node_updates\": %.0f, \"seconds\": %.3f, \"radiance_max\": %.6g}\n",
            rep.node_updates, rep.seconds, peak);
  }
  free(kappa);
  free(mu);
  free(q);
  free(rad);
  free(phi);
  free(phib);
  coh_polygrid_free(&g);
  return st;
}

static int solve(int argc, char **argv) {
  const char *mesh = NULL, *cube = NULL, *res_s = NULL, *levels_s = NULL, *sa_s = NULL,
             *ss_s = NULL, *light = NULL, *out_ply = NULL, *out_image = NULL, *device = NULL,
             *C_s = NULL;
  int json = 0;
  const cli_option options[] = {
      {"mesh", "FILE", &mesh, NULL, "closed triangle mesh"},
      {"cube-size", "S", &cube, NULL, "polycube cube edge in mesh units"},
      {"res", "R", &res_s, NULL, "cells per cube edge (default 8)"},
      {"levels", "L", &levels_s, NULL, "hierarchy levels (default: as many as R allows, <= 3)"},
      {"sigma-a", "V", &sa_s, NULL, "absorption per mesh unit (default 0.1)"},
      {"sigma-s", "V", &ss_s, NULL, "reduced scattering per mesh unit (default 1)"},
      {"C", "VALUE", &C_s, NULL, "boundary constant (default C(1.3) of the Groenhuis F_dr)"},
      {"light", "dir:X,Y,Z", &light, NULL, "a directional light travelling along X,Y,Z"},
      {"out-ply", "FILE.ply", &out_ply, NULL, "boundary radiance as a coloured surface"},
      {"out-image", "FILE.png", &out_image, NULL, "the upward faces seen from +z"},
      {"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"},
      {"json", NULL, NULL, &json, "print the report as one JSON object"},
      {0}};
  const cli_command cmd = {"polygrid solve",
                           "--mesh FILE --cube-size S --light dir:X,Y,Z [options]",
                           "Diffusion in the polycube of a mesh under a directional light "
                           "(axis-aligned polygrid, coarse to fine)",
                           "Not yet fitted to the mesh: the polygrid is the polycube's own "
                           "(docs/polygrid.md).",
                           options,
                           0,
                           0};
  int n = 0;
  int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  double size = 0.0, sa = 0.1, ss = 1.0, dir[3], C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
  long res = 8, levels = 0;
  const int ok = mesh && cube && cli_numbers(cube, ',', &size, 1, 0) && size > 0.0 && light &&
                 !strncmp(light, "dir:", 4) && cli_numbers(light + 4, ',', dir, 3, 0) &&
                 (dir[0] != 0.0 || dir[1] != 0.0 || dir[2] != 0.0) &&
                 (!res_s || cli_integer(res_s, 2, 256, &res)) &&
                 (!levels_s || cli_integer(levels_s, 1, 8, &levels)) &&
                 (!sa_s || (cli_numbers(sa_s, ',', &sa, 1, 0) && sa >= 0.0)) &&
                 (!ss_s || (cli_numbers(ss_s, ',', &ss, 1, 0) && ss >= 0.0 && sa + ss > 0.0)) &&
                 (!C_s || (cli_numbers(C_s, ',', &C, 1, 0) && C > 0.0));
  if (!ok) {
    fprintf(stderr, "coh polygrid solve: needs --mesh FILE --cube-size S > 0 --light dir:X,Y,Z "
                    "(non-zero); --res 2..256, --levels 1..8, --sigma-a, --sigma-s >= 0, --C > 0 "
                    "(coh polygrid solve --help)\n");
    return 2;
  }
  if (!levels)
    while (levels < 3 && res % (1L << levels) == 0 && (res >> levels) >= 2)
      levels++;
  coh_mesh m;
  coh_polycube pc;
  memset(&pc, 0, sizeof pc);
  coh_ctx *ctx = NULL;
  coh_status st = coh_mesh_read(mesh, 1.0, &m);
  if (st != COH_SUCCESS) return cli_report("polygrid solve", st);
  st = coh_polycube_from_mesh(&m, size, &pc);
  coh_mesh_free(&m);
  if (st == COH_SUCCESS && (rc = cli_open_context("polygrid solve", device, 0, &ctx)) != 0) {
    coh_polycube_free(&pc);
    return rc;
  }
  if (st == COH_SUCCESS)
    st = solve_polycube(ctx, &pc, (int)res, (int)levels, sa, ss, C, dir, out_ply, out_image,
                        json ? stdout : NULL);
  coh_polycube_free(&pc);
  coh_ctx_destroy(&ctx);
  return st == COH_SUCCESS ? 0 : cli_report("polygrid solve", st);
}

int cli_polygrid_demo(coh_ctx *ctx, const char *out_dir) {
  int ijk[3 * 15], n = 0; /* a slab of 5 x 3 cubes with two holes: genus 2 */
  for (int j = 0; j < 3; j++)
    for (int i = 0; i < 5; i++)
      if (!(j == 1 && (i == 1 || i == 3))) {
        ijk[3 * n] = i;
        ijk[3 * n + 1] = j;
        ijk[3 * n + 2] = 0;
        n++;
      }
  const double origin[3] = {0, 0, 0}, dir[3] = {0.6, 0.25, -0.75};
  char ply[4096], png[4096];
  snprintf(ply, sizeof ply, "%s/polygrid_radiance.ply", out_dir);
  snprintf(png, sizeof png, "%s/polygrid_top.png", out_dir);
  printf("\n== polygrid: a genus-2 polycube (13 cubes of 2 mm, 12^3 cells each), sigma_a 0.05, "
         "sigma_s' 1 per mm, lit from -x and above\n  ");
  fflush(stdout);
  coh_polycube pc;
  coh_status st = coh_polycube_from_list(ijk, (size_t)n, 2.0, origin, &pc);
  if (st == COH_SUCCESS)
    st = solve_polycube(ctx, &pc, 12, 3, 0.05, 1.0, coh_boundary_constant(1.3, COH_FDR_GROENHUIS),
                        dir, ply, png, stdout);
  coh_polycube_free(&pc);
  if (st == COH_SUCCESS)
    printf("  %s: the boundary radiance (coloured PLY)\n  %s: the upward faces seen from above\n",
           ply, png);
  return st;
}

int cmd_polygrid(int argc, char **argv) {
  if (argc >= 1 && !strcmp(argv[0], "solve")) return solve(argc - 1, argv + 1);
  if (argc >= 1 && !strcmp(argv[0], "polycube")) return polycube(argc - 1, argv + 1);
  FILE *out = argc >= 1 && (!strcmp(argv[0], "--help") || !strcmp(argv[0], "-h")) ? stdout : stderr;
  fprintf(out, "usage: coh polygrid polycube --mesh FILE --cube-size S [--out-ply F] [--json]\n"
               "       coh polygrid solve --mesh FILE --cube-size S --light dir:X,Y,Z [options]\n\n"
               "Polygrids in object volumes (thesis §6.4). Built so far: polycubes and the\n"
               "axis-aligned polygrid's solve; the mapping to the mesh is to come\n"
               "(docs/polygrid.md).\n");
  return out == stdout ? 0 : 2;
}
