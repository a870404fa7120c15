/* coh polygrid solve: diffusion in an object's polygrid (a .pg file from `coh polygrid build`,
 * or built on the fly from a mesh) under a directional or point light, by the flat,
 * hierarchical or adaptive scheme, cold or warm; radiance as a coloured PLY and a camera image,
 * the solution as npy (docs/polygrid.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/cli_polygrid.h"
#include "coh/npy.h"

/* kappa, mu per node: constants, or trilinear samples of (NZ, NY, NX) float32 volumes spanning
 * the box lo..hi (the mesh's bounding box). */
/* Every voxel is checked, not only the interpolated node values: a negative or NaN voxel the
 * nodes happen to miss is still a wrong input. kappa must be > 0, mu >= 0. */
static coh_status check_voxels(const coh_array *a, const char *option, const char *path,
                               int zero_ok) {
  const float *v = a->data;
  const size_t n = coh_array_count(a), nx = a->shape[2], ny = a->shape[1];
  for (size_t i = 0; i < n; i++)
    if (!(isfinite(v[i]) && (zero_ok ? v[i] >= 0.0f : v[i] > 0.0f)))
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "--%s '%s': voxel [%zu, %zu, %zu] (z, y, x; flat index %zu) is %g; need a "
                      "finite value %s 0",
                      option, path, i / (nx * ny), i / nx % ny, i % nx, i, v[i],
                      zero_ok ? ">=" : ">");
  return COH_SUCCESS;
}

static coh_status sample_volume(const char *path, const char *option, int zero_ok,
                                const coh_polygrid *g, const double *lo, const double *hi,
                                float *out) {
  coh_array a;
  coh_status st = coh_npy_read_as(path, COH_DTYPE_F32, &a);
  if (st != COH_SUCCESS) return st;
  if (a.dtype != COH_DTYPE_F32 || a.ndim != 3) {
    coh_array_free(&a);
    return coh_fail(COH_ERROR_BAD_INPUT, "%s: need a float32 volume of shape (NZ, NY, NX)", path);
  }
  if ((st = check_voxels(&a, option, path, zero_ok)) != COH_SUCCESS) {
    coh_array_free(&a);
    return st;
  }
  const size_t nx = a.shape[2], ny = a.shape[1], nz = a.shape[0];
  const float *v = a.data;
  for (size_t p = 0; p < g->nodes; p++) {
    double x[3], f[3];
    size_t i0[3];
    const size_t n[3] = {nx, ny, nz};
    coh_polygrid_node_position(g, p, x);
    for (int k = 0; k < 3; k++) { /* voxel centres at lo + (i + 1/2) (hi - lo) / n */
      double t = (x[k] - lo[k]) / (hi[k] - lo[k]) * (double)n[k] - 0.5;
      t = t < 0.0 ? 0.0 : t > (double)n[k] - 1.0 ? (double)n[k] - 1.0 : t;
      i0[k] = (size_t)t < n[k] - 1 ? (size_t)t : (n[k] > 1 ? n[k] - 2 : 0);
      f[k] = n[k] > 1 ? t - (double)i0[k] : 0.0;
    }
    double s = 0.0;
    for (int c = 0; c < 8; c++) {
      const size_t di = c & 1, dj = c >> 1 & 1, dk = c >> 2 & 1;
      if ((di && nx < 2) || (dj && ny < 2) || (dk && nz < 2)) continue;
      const double w = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
      s += w * v[(i0[0] + di) + nx * ((i0[1] + dj) + ny * (i0[2] + dk))];
    }
    out[p] = (float)s;
  }
  coh_array_free(&a);
  return COH_SUCCESS;
}

int cli_polygrid_solve(int argc, char **argv) {
  const char *pg = NULL, *mesh_path = NULL, *cube = NULL, *res_s = NULL, *levels_s = NULL,
             *sa_s = NULL, *ss_s = NULL, *kappa_s = NULL, *mu_s = NULL, *light_s = NULL,
             *scheme_s = NULL, *depths_s = NULL, *form_s = NULL, *tol_s = NULL, *warm = NULL,
             *reference = NULL, *save = NULL, *out_ply = NULL, *out_image = NULL, *camera = NULL,
             *size_s = NULL, *device = NULL, *C_s = NULL, *unit = NULL, *max_s = NULL;
  int json = 0, half = 0;
  const cli_option options[] = {
      {"polygrid", "FILE.pg", &pg, NULL, "a polygrid from `coh polygrid build`"},
      {"mesh", "FILE", &mesh_path, NULL, "or: a closed mesh, its polygrid built here"},
      {"cube-size", "S|auto", &cube, NULL,
       "with --mesh: polycube cube edge in mesh units (default auto, as in build)"},
      {"res", "R", &res_s, NULL, "cells per cube edge (with --mesh; default 8)"},
      {"max-nodes", "N", &max_s, NULL, "with --mesh: node budget (default 250000)"},
      {"unit-mm", "K", &unit, NULL, "with --mesh: a mesh unit is K mm (default 1)"},
      {"levels", "L", &levels_s, NULL, "hierarchy levels (default: as many as R allows, <= 3)"},
      {"sigma-a", "V", &sa_s, NULL, "absorption per mesh unit (default 0.1)"},
      {"sigma-s", "V", &ss_s, NULL, "reduced scattering per mesh unit (default 1)"},
      {"kappa", "K.npy", &kappa_s, NULL, "or: kappa volume (NZ,NY,NX) over the mesh's box"},
      {"mu", "MU.npy", &mu_s, NULL, "and mu volume (with --kappa)"},
      {"C", "VALUE", &C_s, NULL, "boundary constant (default C(1.3) of the Groenhuis F_dr)"},
      {"light", "dir:X,Y,Z[,E]|point:X,Y,Z[,I]", &light_s, NULL,
       "directional (travelling along X,Y,Z, irradiance E) or point light (intensity I)"},
      {"scheme", "flat|hier|adaptive", &scheme_s, NULL, "solver scheme (default hier)"},
      {"depths", "D1[,D2..]|auto", &depths_s, NULL,
       "adaptive: fix nodes below D (per level, finest first); auto (the default): the most "
       "fixed nodes whose converged error against --reference, or a converged solve made "
       "first, is below the target"},
      {"form", "conservative|phi-prime", &form_s, NULL, "equation form (default conservative)"},
      {"half", NULL, NULL, &half,
       "store the coefficients as 16-bit halves (the thesis' precision)"},
      {"tol", "E", &tol_s, NULL, "with --reference: stop at error <= E, else change per sweep"},
      {"warm", "FILE.npy", &warm, NULL, "start from a saved solution (the previous frame)"},
      {"reference", "FILE.npy", &reference, NULL, "a converged solution: report the error"},
      {"save-solution", "FILE.npy", &save, NULL, "save phi, phi_b and the radiance"},
      {"out-ply", "FILE.ply", &out_ply, NULL, "the object with its radiance as vertex colours"},
      {"out-image", "FILE.png|.exr", &out_image, NULL, "the lit object from --camera"},
      {"camera", "SPEC", &camera, NULL,
       "eye:X,Y,Z,at:X,Y,Z[,fov:D] or auto:DX,DY,DZ (docs/render.md)"},
      {"size", "WxH", &size_s, NULL, "image size (default 640x480)"},
      {"device", "D", &device, NULL, "cl:N, cl:TEXT or cpu-ref"},
      {"json", NULL, NULL, &json, "print the report as one JSON object"},
      {0}};
  const cli_command cmd = {
      "polygrid solve",
      "(--polygrid FILE.pg | --mesh FILE [--cube-size S|auto]) --light dir:X,Y,Z|point:X,Y,Z "
      "[options]",
      "Subsurface scattering in an object's polygrid (thesis §6.4.2-6.4.3)",
      "The light's incident radiance on the boundary nodes (shadowed by the mesh), the diffusion\n"
      "equation relaxed coarse to fine, the radiance out. --save-solution FILE and --reference\n"
      "FILE use npy float32: phi (nodes), phi_b and L (boundary nodes).",
      options,
      0,
      0};
  int npos = 0;
  int rc = cli_parse(&cmd, argc, argv, NULL, &npos);
  if (rc >= 0) return rc;
  rc = 0;
  double size = 0.0, sa = 0.1, ss = 1.0, C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS), k = 1.0;
  double lv[4] = {0, 0, 0, 1}, tol = -1.0, depths[8] = {0};
  long res = 8, levels = 0, wh[2] = {640, 480}, max_nodes = 0;
  int ndepths = 0;
  cli_polygrid_job job;
  memset(&job, 0, sizeof job);
  job.solve = coh_polygrid_solve_defaults();
  job.solve.scheme = COH_POLYGRID_HIERARCHICAL;
  int nl = 0;
  const int is_point = light_s && !strncmp(light_s, "point:", 6);
  if (light_s && (is_point || !strncmp(light_s, "dir:", 4))) {
    nl = 3;
    if (!cli_numbers(light_s + (is_point ? 6 : 4), ',', lv, 4, 0) &&
        !cli_numbers(light_s + (is_point ? 6 : 4), ',', lv, 3, 0))
      nl = 0;
  }
  double whd[2] = {640, 480};
  if (size_s && !(cli_numbers(size_s, 'x', whd, 2, 0) && whd[0] == floor(whd[0]) &&
                  whd[1] == floor(whd[1]) && whd[0] <= 8192 && whd[1] <= 8192))
    whd[0] = 0;                    /* refused below */
  wh[0] = (long)fmax(whd[0], 0.0); /* in 0..8192 here: the casts are defined */
  wh[1] = (long)fmax(whd[1], 0.0);
  /* --scheme adaptive alone: the depths by the thesis' rule (--depths auto) */
  int auto_depths =
      depths_s ? !strcmp(depths_s, "auto") : scheme_s && !strcmp(scheme_s, "adaptive");
  if (depths_s && !auto_depths) {
    for (ndepths = 7; ndepths > 0 && !cli_numbers(depths_s, ',', depths, ndepths, 0); ndepths--)
      ;
    for (int d = 0; d < ndepths; d++)
      if (!(depths[d] > 0.0)) ndepths = 0; /* a depth is a distance: refused below */
  }
  const int ok =
      (!!pg != !!mesh_path) &&
      (!cube || !strcmp(cube, "auto") || (cli_numbers(cube, ',', &size, 1, 0) && size > 0.0)) &&
      (!max_s || cli_integer(max_s, 64, 1L << 30, &max_nodes)) && nl &&
      (is_point || lv[0] != 0.0 || lv[1] != 0.0 || lv[2] != 0.0) && lv[3] >= 0.0 &&
      (!res_s || cli_integer(res_s, 2, 256, &res)) &&
      (!levels_s || cli_integer(levels_s, 1, 8, &levels)) &&
      (!sa_s || (cli_numbers(sa_s, ',', &sa, 1, 0) && sa >= 0.0)) &&
      (!ss_s || (cli_numbers(ss_s, ',', &ss, 1, 0) && ss >= 0.0 && sa + ss > 0.0)) &&
      (!kappa_s == !mu_s) && (!C_s || (cli_numbers(C_s, ',', &C, 1, 0) && C > 0.0)) &&
      (!unit || (cli_numbers(unit, ',', &k, 1, 0) && k > 0.0)) &&
      (!tol_s || (cli_numbers(tol_s, ',', &tol, 1, 0) && tol > 0.0)) &&
      (!depths_s || auto_depths || ndepths > 0) && wh[0] >= 16 && wh[1] >= 16 && wh[0] <= 8192 &&
      wh[1] <= 8192;
  if (!ok) {
    fprintf(stderr,
            "coh polygrid solve: needs --polygrid FILE.pg or --mesh FILE (--cube-size auto or S > "
            "0, --max-nodes 64..2^30), and "
            "--light dir:X,Y,Z[,E] (non-zero) or point:X,Y,Z[,I]; --res 2..256, --levels 1..8, "
            "--sigma-a, --sigma-s >= 0, --kappa with --mu, --C > 0, --unit-mm > 0, --tol > 0, "
            "--depths D[,D..] (each > 0) or auto, "
            "--size WxH (16..8192) (coh polygrid solve --help)\n");
    return 2;
  }
  if (scheme_s) {
    const char *names[] = {"flat", "hier", "adaptive"};
    int s = -1;
    for (int k = 0; k < 3; k++)
      if (!strcmp(scheme_s, names[k])) s = k;
    if (s < 0) {
      fprintf(stderr, "coh polygrid solve: --scheme '%s': flat, hier or adaptive\n", scheme_s);
      return 2;
    }
    job.solve.scheme = (coh_polygrid_scheme)s;
  }
  if (auto_depths && job.solve.scheme != COH_POLYGRID_ADAPTIVE) {
    fprintf(stderr, "coh polygrid solve: --depths auto needs --scheme adaptive\n");
    return 2;
  }
  if (auto_depths && levels_s && levels < 2) {
    fprintf(stderr, "coh polygrid solve: --depths auto needs a hierarchy (--levels >= 2)\n");
    return 2;
  }
  if (form_s && strcmp(form_s, "conservative") && strcmp(form_s, "phi-prime")) {
    fprintf(stderr, "coh polygrid solve: --form '%s': conservative or phi-prime\n", form_s);
    return 2;
  }
  coh_mesh m;
  coh_polycube pc;
  coh_polygrid g;
  memset(&m, 0, sizeof m);
  memset(&pc, 0, sizeof pc);
  memset(&g, 0, sizeof g);
  coh_ctx *ctx = NULL;
  float *kappa = NULL, *mu = NULL;
  coh_status st = COH_SUCCESS;
  if (pg) { /* an axis-aligned grid (from a list of cubes) keeps its polycube for the light */
    st = coh_polygrid_load(pg, &g, &m);
    if (st == COH_SUCCESS && !g.position)
      st = coh_polycube_from_list(g.cube_ijk, g.cubes, g.cube_size, g.origin, &pc);
  } else {
    coh_polygrid_build_options bo = coh_polygrid_build_defaults();
    bo.res = (int)res;
    if (max_nodes) bo.max_nodes = (size_t)max_nodes;
    cli_polygrid_built b;
    st = cli_polygrid_build_mesh(mesh_path, k, cube, &bo, &b);
    if (st == COH_SUCCESS) { /* the built parts are moved into the locals freed below */
      m = b.mesh;
      pc = b.polycube;
      g = b.grid;
      if (!json) cli_polygrid_print_build(stdout, &b, 0);
    }
  }
  if (st != COH_SUCCESS) goto done;
  if (!levels)
    while (levels < 3 && g.res % (1L << levels) == 0 && (g.res >> levels) >= 2)
      levels++;
  if (g.res % (1L << (levels - 1)) || (levels > 1 && (g.res >> (levels - 1)) < 2)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "--levels %ld: R = %d is not divisible by 2^%ld", levels,
                  g.res, levels - 1);
    goto done;
  }
  kappa = malloc(g.nodes * sizeof(float));
  mu = malloc(g.nodes * sizeof(float));
  if (!kappa || !mu) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid solve: %zu nodes", g.nodes);
    goto done;
  }
  if (kappa_s) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    if (!m.vertex_count) {
      st = coh_fail(COH_ERROR_BAD_INPUT, "--kappa: volumes span the mesh's box; %s has no mesh",
                    pg ? pg : "the grid");
      goto done;
    }
    for (size_t v = 0; v < m.vertex_count; v++)
      for (int a = 0; a < 3; a++) {
        lo[a] = fmin(lo[a], m.positions[3 * v + (size_t)a]);
        hi[a] = fmax(hi[a], m.positions[3 * v + (size_t)a]);
      }
    st = sample_volume(kappa_s, "kappa", 0, &g, lo, hi, kappa);
    if (st == COH_SUCCESS) st = sample_volume(mu_s, "mu", 1, &g, lo, hi, mu);
    if (st != COH_SUCCESS) goto done;
  } else {
    for (size_t p = 0; p < g.nodes; p++) {
      kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
      mu[p] = (float)sa;
    }
  }
  if ((rc = cli_open_context("polygrid solve", device, 0, &ctx)) != 0) goto done;
  job.grid = &g;
  job.polycube = pc.occupied ? &pc : NULL;
  job.mesh = g.position ? &m : NULL;
  job.kappa = kappa;
  job.mu = mu;
  job.C = C;
  job.light.point = is_point;
  memcpy(job.light.vector, lv, 3 * sizeof(double));
  job.light.power = lv[3];
  job.form =
      form_s && !strcmp(form_s, "phi-prime") ? COH_POLYGRID_PHI_PRIME : COH_POLYGRID_CONSERVATIVE;
  job.levels = (int)levels;
  job.half = half;
  job.solve.depths = depths;
  job.depth_count = ndepths;
  job.auto_depths = auto_depths;
  if (tol > 0.0) {
    if (reference)
      job.solve.error_target = tol;
    else
      job.solve.tol = tol;
  }
  job.warm = warm;
  job.reference = reference;
  job.save_solution = save;
  job.out_ply = out_ply;
  job.out_image = out_image;
  job.camera = camera;
  job.width = (int)wh[0];
  job.height = (int)wh[1];
  st = cli_polygrid_run(ctx, &job, json ? stdout : NULL);
done:
  free(kappa);
  free(mu);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_mesh_free(&m);
  coh_ctx_destroy(&ctx);
  if (rc) return rc;
  return st == COH_SUCCESS ? 0 : cli_report("polygrid solve", st);
}
