/* The demo's polygrid part: a translucent genus-3 object — a slab with two holes, one of them
 * crossed by a bar half a cube thick, its polycube surface refined and smoothed (Taubin's
 * lambda|mu filter, which rounds without shrinking) — built (the bar kept by the
 * topology-keeping polycube), fitted, lit from one side, rendered. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/cli_polygrid.h"

/* Taubin smoothing of a closed mesh: alternate steps of +lambda and mu towards the mean of the
 * edge neighbours. */
static coh_status smooth_mesh(coh_mesh *m, int iterations) {
  const size_t nv = m->vertex_count, nt = m->triangle_count;
  size_t *start = calloc(nv + 1, sizeof *start);
  unsigned *adj = malloc(6 * nt * sizeof *adj);
  double *mean = malloc(3 * nv * sizeof *mean);
  if (!start || !adj || !mean) {
    free(start);
    free(adj);
    free(mean);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo: smoothing");
  }
  for (size_t t = 0; t < nt; t++) /* each triangle gives each corner two neighbours */
    for (int k = 0; k < 3; k++)
      start[m->triangles[3 * t + (size_t)k] + 1] += 2;
  for (size_t v = 0; v < nv; v++)
    start[v + 1] += start[v];
  size_t *fill = malloc(nv * sizeof *fill);
  if (!fill) {
    free(start);
    free(adj);
    free(mean);
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo: smoothing");
  }
  memcpy(fill, start, nv * sizeof *fill);
  for (size_t t = 0; t < nt; t++)
    for (int k = 0; k < 3; k++) {
      const unsigned v = m->triangles[3 * t + (size_t)k];
      adj[fill[v]++] = m->triangles[3 * t + (size_t)((k + 1) % 3)];
      adj[fill[v]++] = m->triangles[3 * t + (size_t)((k + 2) % 3)];
    }
  for (int it = 0; it < 2 * iterations; it++) {
    const double f = it % 2 ? -0.53 : 0.5;
    for (size_t v = 0; v < nv; v++) {
      double s[3] = {0, 0, 0};
      const size_t c = start[v + 1] - start[v];
      for (size_t e = start[v]; e < start[v + 1]; e++)
        for (int a = 0; a < 3; a++)
          s[a] += m->positions[3 * (size_t)adj[e] + (size_t)a];
      for (int a = 0; a < 3; a++)
        mean[3 * v + (size_t)a] = c ? s[a] / (double)c : m->positions[3 * v + (size_t)a];
    }
    for (size_t v = 0; v < nv; v++)
      for (int a = 0; a < 3; a++) {
        float *p = m->positions + 3 * v + (size_t)a;
        *p = (float)(*p + f * (mean[3 * v + (size_t)a] - *p));
      }
  }
  free(start);
  free(adj);
  free(mean);
  free(fill);
  return COH_SUCCESS;
}

/* A 10 x 6 x 2 mm slab with two 2 x 2 mm holes, the first crossed along x by a bar 0.5 x 0.5 mm
 * (thinner than the 1 mm cubes), as a smooth closed mesh. */
static coh_status genus3_mesh(coh_mesh *out) {
  int *ijk = malloc(3 * 40 * 24 * 8 * sizeof *ijk), n = 0;
  if (!ijk) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo: the mesh");
  for (int k = 0; k < 8; k++) /* quarter-mm cubes */
    for (int j = 0; j < 24; j++)
      for (int i = 0; i < 40; i++) {
        const int hole = j >= 8 && j < 16 && ((i >= 8 && i < 16) || (i >= 24 && i < 32));
        const int bar = i >= 8 && i < 16 && j >= 11 && j < 13 && k >= 3 && k < 5;
        if (hole && !bar) continue;
        ijk[3 * n] = i;
        ijk[3 * n + 1] = j;
        ijk[3 * n + 2] = k;
        n++;
      }
  const double origin[3] = {0, 0, 0};
  coh_polycube fine;
  coh_status st = coh_polycube_from_list(ijk, (size_t)n, 0.25, origin, &fine);
  free(ijk);
  if (st == COH_SUCCESS) st = coh_polycube_surface(&fine, out);
  coh_polycube_free(&fine);
  if (st == COH_SUCCESS) st = smooth_mesh(out, 30);
  return st;
}

int cli_polygrid_demo(coh_ctx *ctx, const char *out_dir) {
  char ply[4096], png[4096];
  snprintf(ply, sizeof ply, "%s/polygrid_radiance.ply", out_dir);
  snprintf(png, sizeof png, "%s/polygrid_genus3.png", out_dir);
  printf("\n== polygrid: a translucent genus-3 slab (10 x 6 x 2 mm, two holes, a 0.5 mm bar "
         "across one), sigma_a 0.1, sigma_s' 1 per mm, lit from one side (-x), low; polycube "
         "at --cube-size auto (it keeps the bar), fitted\n  ");
  fflush(stdout);
  coh_mesh mesh;
  coh_polycube pc;
  coh_polygrid g;
  memset(&pc, 0, sizeof pc);
  memset(&g, 0, sizeof g);
  float *kappa = NULL, *mu = NULL;
  coh_status st = genus3_mesh(&mesh);
  if (st != COH_SUCCESS) return st;
  coh_polygrid_build_options bo = coh_polygrid_build_defaults();
  coh_polygrid_build_report br;
  st = coh_polygrid_build(&mesh, &bo, &pc, &g, &br);
  coh_polycube_topology t;
  if (st == COH_SUCCESS) st = coh_polycube_topology_check(&pc, &t);
  if (st == COH_SUCCESS)
    printf("cube size chosen: %.3g mm (the largest of %d tried keeping genus 3), R %d: %zu "
           "cubes, genus %ld, %zu beyond the centre-inside set in %zu thickened part(s)\n  ",
           br.cube_size, br.sizes_tried, br.res, pc.cubes, t.genus, pc.added_cubes,
           pc.thickened_parts);
  if (st == COH_SUCCESS) {
    kappa = malloc(g.nodes * sizeof(float));
    mu = malloc(g.nodes * sizeof(float));
    if (!kappa || !mu) st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "demo: %zu nodes", g.nodes);
  }
  if (st == COH_SUCCESS) {
    for (size_t p = 0; p < g.nodes; p++) {
      kappa[p] = (float)(1.0 / (3.0 * (0.1 + 1.0)));
      mu[p] = 0.1f;
    }
    cli_polygrid_job job;
    memset(&job, 0, sizeof job);
    job.grid = &g;
    job.polycube = &pc;
    job.mesh = &mesh;
    job.kappa = kappa;
    job.mu = mu;
    job.C = coh_boundary_constant(1.3, COH_FDR_GROENHUIS);
    job.light = (coh_polygrid_light){0, {1.0, 0.4, -0.08}, 1.0}; /* low, from -x */
    job.form = COH_POLYGRID_CONSERVATIVE;
    while (job.levels < 3 && g.res % (1 << job.levels) == 0 && (g.res >> job.levels) >= 2)
      job.levels++; /* as many as R allows */
    job.solve = coh_polygrid_solve_defaults();
    job.solve.scheme = COH_POLYGRID_HIERARCHICAL;
    job.solve.tol = job.solve.coarse_tol = 1e-5; /* a picture, not a benchmark */
    job.out_ply = ply;
    job.out_image = png;
    job.camera = "auto:-0.55,-0.8,0.6";
    job.width = 720;
    job.height = 480;
    st = cli_polygrid_run(ctx, &job, stdout);
  }
  free(kappa);
  free(mu);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_mesh_free(&mesh);
  if (st == COH_SUCCESS)
    printf("  %s: the lit object (radiance, camera view)\n  %s: its radiance as vertex colours\n",
           png, ply);
  return st;
}
