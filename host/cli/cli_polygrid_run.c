/* One polygrid solve with its outputs (host/cli/cli_polygrid.h): the light, the plan and scheme,
 * the solution file (npy float32 of nodes + 2 x boundary values: phi, phi_b, the boundary
 * radiance L), the coloured PLY and the camera image of the object's radiance. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/cli_polygrid.h"
#include "coh/image.h"
#include "coh/npy.h"
#include "coh/output_dir.h"
#include "coh/render.h"

/* A solution file's three parts, checked against the grid. */
static coh_status read_solution(const char *path, const coh_polygrid *g, coh_array *a) {
  coh_status st = coh_npy_read_as(path, COH_DTYPE_F32, a);
  if (st != COH_SUCCESS) return st;
  const size_t want = g->nodes + 2 * g->boundary;
  if (a->dtype != COH_DTYPE_F32 || a->ndim != 1 || a->shape[0] != want) {
    const size_t got = a->ndim == 1 ? a->shape[0] : 0;
    coh_array_free(a);
    return coh_fail(COH_ERROR_BAD_INPUT,
                    "%s: not a solution of this polygrid (need float32 of %zu values: %zu nodes "
                    "+ 2 x %zu boundary nodes; got %zu)",
                    path, want, g->nodes, g->boundary, got);
  }
  const float *v = a->data;
  for (size_t i = 0; i < want; i++)
    if (!isfinite(v[i])) { /* a NaN warm start would only show as a diverged solve */
      const float bad = v[i];
      coh_array_free(a);
      return coh_fail(COH_ERROR_BAD_INPUT, "%s: value %zu (%s %zu) is %g, not finite", path, i,
                      i < g->nodes ? "node" : "boundary entry", i < g->nodes ? i : i - g->nodes,
                      bad);
    }
  return COH_SUCCESS;
}

/* Radiance as a warm tint of L / peak (linear; the PNG writer encodes sRGB). */
static void tint(double v, float *rgb) {
  v = v < 0.0 ? 0.0 : v;
  rgb[0] = (float)v;
  rgb[1] = (float)(0.82 * v);
  rgb[2] = (float)(0.66 * v);
}

static coh_status write_outputs(const cli_polygrid_job *job, const float *rad, double peak) {
  const coh_polygrid *g = job->grid;
  coh_mesh surface, shown;
  memset(&surface, 0, sizeof surface);
  coh_status st = COH_SUCCESS;
  if (!job->mesh && (st = coh_polycube_surface(job->polycube, &surface)) != COH_SUCCESS) return st;
  shown = job->mesh ? *job->mesh : surface;
  const size_t nb = g->boundary, nv = shown.vertex_count;
  float *pos = malloc(3 * (nb + 1) * sizeof(float)), *nrm = malloc(3 * (nb + 1) * sizeof(float));
  float *val = malloc(3 * (nb + 1) * sizeof(float)), *rgb = malloc(3 * (nv + 1) * sizeof(float));
  if (!pos || !nrm || !val || !rgb) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid: the output colours");
    goto done;
  }
  coh_polygrid_boundary_points(g, pos, nrm);
  for (size_t k = 0; k < nb; k++)
    tint(peak > 0.0 ? rad[k] / peak : 0.0, val + 3 * k);
  st = coh_render_vertex_colors_from_points(&shown, nb, pos, nrm, val, 3, 4, rgb);
  if (st == COH_SUCCESS && job->out_ply) {
    coh_mesh coloured = shown;
    float *clamped = malloc(3 * (nv + 1) * sizeof(float));
    if (!clamped) {
      st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid: the PLY colours");
      goto done;
    }
    for (size_t k = 0; k < 3 * nv; k++)
      clamped[k] = rgb[k] > 1.0f ? 1.0f : rgb[k];
    coloured.colors = clamped;
    st = coh_mesh_write_ply(job->out_ply, &coloured);
    free(clamped);
  }
  if (st == COH_SUCCESS && job->out_image) {
    coh_render_camera cam;
    coh_image img;
    memset(&img, 0, sizeof img);
    st = coh_render_camera_parse(job->camera ? job->camera : "auto:-0.5,-1,1.2", &shown, job->width,
                                 job->height, &cam);
    if (st == COH_SUCCESS) {
      coh_render_options ro;
      memset(&ro, 0, sizeof ro);
      ro.background[0] = ro.background[1] = ro.background[2] = 0.02f;
      st = coh_render_mesh(&shown, rgb, &cam, &ro, &img);
    }
    if (st == COH_SUCCESS) st = coh_image_write(job->out_image, &img, 0);
    coh_image_free(&img);
  }
done:
  free(pos);
  free(nrm);
  free(val);
  free(rgb);
  coh_mesh_free(&surface);
  return st;
}

/* The candidates of an automatic depth choice, as `, "depth_choice": {...}`. */
static void json_depth_choice(FILE *json, const coh_polygrid_depth_report *r) {
  const int n = r->levels - 1;
  fprintf(json,
          ", \"depth_choice\": {\"rule\": \"most fixed nodes with floor < error_target\", "
          "\"error_target\": %.6g, \"chosen\": %ld, \"sweeps\": %.0f, \"seconds\": %.4f, "
          "\"candidates\": [",
          r->error_target, r->chosen, r->sweeps, r->seconds);
  for (size_t k = 0; k < r->count; k++) {
    const coh_polygrid_depth_candidate *c = &r->candidates[k];
    fprintf(json, "%s{\"depths\": [", k ? ", " : "");
    for (int l = 0; l < n; l++)
      fprintf(json, "%s%.17g", l ? ", " : "", c->depths[l]); /* all digits, as the solve's */
    fprintf(json, "], \"steps\": [");
    for (int l = 0; l < n; l++)
      fprintf(json, "%s%d", l ? ", " : "", c->steps[l]);
    fprintf(json, "], \"fixed\": [");
    for (int l = 0; l < n; l++)
      fprintf(json, "%s%zu", l ? ", " : "", c->fixed[l]);
    fprintf(json, "], \"floor\": %.6g, \"converged\": %s}", c->floor,
            c->converged ? "true" : "false");
  }
  fprintf(json, "]}");
}

/* The reference the depth rule needs when none is given: the radiance of a hierarchical solve
 * converged to a change per sweep of 1e-9 (the benchmark's flat references use the same). */
static coh_status converged_radiance(coh_polygrid_plan *plan, const coh_polygrid *g, double C,
                                     const float *q, float **out) {
  float *phi = calloc(g->nodes ? g->nodes : 1, sizeof *phi);
  float *phib = calloc(g->boundary ? g->boundary : 1, sizeof *phib);
  *out = malloc((g->boundary ? g->boundary : 1) * sizeof **out);
  coh_status st =
      phi && phib && *out ? COH_SUCCESS : coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid reference");
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = COH_POLYGRID_HIERARCHICAL;
  o.tol = 1e-9;
  o.coarse_tol = 1e-7;
  if (st == COH_SUCCESS) st = coh_polygrid_plan_solve(plan, q, &o, phi, phib, NULL);
  if (st == COH_SUCCESS) coh_polygrid_radiance(g, C, 1.0, phib, q, *out);
  free(phi);
  free(phib);
  if (st != COH_SUCCESS) {
    free(*out);
    *out = NULL;
  }
  return st;
}

coh_status cli_polygrid_run(coh_ctx *ctx, const cli_polygrid_job *job, FILE *json) {
  const coh_polygrid *g = job->grid;
  const size_t n = g->nodes, nb = g->boundary;
  coh_status st = COH_SUCCESS;
  coh_polygrid_plan *plan = NULL;
  coh_array warm, ref;
  memset(&warm, 0, sizeof warm);
  memset(&ref, 0, sizeof ref);
  float *q = calloc(nb + 1, sizeof(float)), *rad = calloc(nb + 1, sizeof(float));
  float *phi = calloc(n, sizeof(float)), *phib = calloc(nb + 1, sizeof(float));
  float *L0 = NULL;
  coh_polygrid_solve_report rep;
  memset(&rep, 0, sizeof rep);
  coh_polygrid_plan_info info;
  memset(&info, 0, sizeof info);
  coh_polygrid_depth_report choice;
  memset(&choice, 0, sizeof choice);
  if (!q || !rad || !phi || !phib) {
    st = coh_fail(COH_ERROR_OUT_OF_MEMORY, "polygrid solve: %zu nodes", n);
    goto done;
  }
  if (g->position) {
    st = coh_polygrid_mesh_light(g, job->mesh, job->C, &job->light, q);
  } else if (job->light.point) {
    st = coh_fail(COH_ERROR_INVALID_ARGUMENT,
                  "polygrid solve: point lights need a grid fitted to the mesh");
  } else {
    coh_polygrid_directional_light(g, job->polycube, job->C, job->light.vector, job->light.power,
                                   q);
  }
  if (st != COH_SUCCESS) goto done;
  coh_polygrid_solve_options o = job->solve;
  if (job->warm) {
    if ((st = read_solution(job->warm, g, &warm)) != COH_SUCCESS) goto done;
    memcpy(phi, warm.data, n * sizeof(float));
    memcpy(phib, (float *)warm.data + n, nb * sizeof(float));
    o.warm = 1;
  }
  if (job->reference) {
    if ((st = read_solution(job->reference, g, &ref)) != COH_SUCCESS) goto done;
    L0 = (float *)ref.data + n + nb;
    o.reference = L0;
  }
  const coh_polygrid_plan_options po = {job->levels, job->form, job->C, job->half};
  st = coh_polygrid_plan_create_with(ctx, g, &po, job->kappa, job->mu, NULL, &plan);
  double chosen[8] = {0};
  int depth_count = job->depth_count;
  float *own_reference = NULL;
  if (st == COH_SUCCESS && job->auto_depths && !L0) /* no reference given: a converged solve */
    st = converged_radiance(plan, g, job->C, q, &own_reference);
  if (st == COH_SUCCESS && job->auto_depths) { /* before the solve, from the reference alone */
    coh_polygrid_depth_options dopt = coh_polygrid_depth_defaults();
    dopt.error_target = o.error_target;
    st = coh_polygrid_choose_depths(plan, q, L0 ? L0 : own_reference, &dopt, chosen, &choice);
    o.depths = chosen;
    depth_count = job->levels - 1;
  }
  free(own_reference);
  if (st == COH_SUCCESS) st = coh_polygrid_plan_solve(plan, q, &o, phi, phib, &rep);
  if (st == COH_SUCCESS) st = coh_polygrid_plan_get_info(plan, &info);
  coh_polygrid_plan_destroy(&plan);
  if (st != COH_SUCCESS) goto done;
  coh_polygrid_radiance(g, job->C, 1.0, phib, q, rad);
  double peak = 0.0;
  for (size_t b = 0; b < nb; b++)
    peak = fmax(peak, rad[b]);
  if ((st = coh_output_set_begin()) != COH_SUCCESS) goto done; /* every output or none */
  if (job->save_solution) {
    coh_array out;
    const size_t shape[1] = {n + 2 * nb};
    if (coh_array_alloc(&out, COH_DTYPE_F32, 1, shape) != 0) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto done;
    }
    memcpy(out.data, phi, n * sizeof(float));
    memcpy((float *)out.data + n, phib, nb * sizeof(float));
    memcpy((float *)out.data + n + nb, rad, nb * sizeof(float));
    st = coh_npy_write(job->save_solution, &out);
    coh_array_free(&out);
    if (st != COH_SUCCESS) goto done;
  }
  if (job->out_ply || job->out_image) st = write_outputs(job, rad, peak);
  st = coh_output_set_finish(st);
  if (st == COH_SUCCESS && json) {
    static const char *schemes[] = {"flat", "hier", "adaptive"};
    fprintf(
        json,
        "{\"cubes\": %zu, \"res\": %d, \"fitted\": %s, \"nodes\": %zu, \"boundary_nodes\": "
        "%zu, \"form\": \"%s\", \"half\": %s, \"scheme\": \"%s\", \"warm\": %s, \"levels\": %d, "
        "\"iterations\": [",
        g->cubes, g->res, g->position ? "true" : "false", n, nb,
        job->form == COH_POLYGRID_PHI_PRIME ? "phi-prime" : "conservative",
        job->half ? "true" : "false", schemes[job->solve.scheme], o.warm ? "true" : "false",
        rep.levels);
    for (int l = 0; l < rep.levels; l++)
      fprintf(json, "%s%d", l ? ", " : "", rep.sweeps[l]);
    fprintf(json, "], \"depths\": [");
    for (int l = 0; job->solve.scheme == COH_POLYGRID_ADAPTIVE && l < depth_count; l++)
      /* all digits: h/2 + k h printed to 6 and given back as --depths could fall more than
         1e-6 h below the layer at that depth and fix it */
      fprintf(json, "%s%.17g", l ? ", " : "", o.depths[l]);
    fprintf(json, "]");
    if (job->auto_depths) {
      json_depth_choice(json, &choice);
      fprintf(json, ", \"depth_reference\": \"%s\"", job->reference ? "given" : "computed");
    }
    fprintf(json, ", \"active_nodes\": [");
    for (int l = 0; l < rep.levels; l++)
      fprintf(json, "%s%zu", l ? ", " : "", rep.active[l]);
    fprintf(json,
            "], \"node_updates\": %.0f, \"prolonged_nodes\": %.0f, \"seconds\": %.4f, "
            "\"prolong_seconds\": %.4f, \"device_bytes\": %zu, \"bytes_per_node\": %.1f, "
            "\"radiance_max\": %.6g",
            rep.node_updates, rep.prolonged, rep.seconds, rep.prolong_seconds, info.device_bytes,
            info.bytes_per_node, peak);
    if (job->reference)
      fprintf(json, ", \"error\": %.6g, \"relative_l2\": %.6g", rep.error, rep.relative_l2);
    fprintf(json, "}\n");
  }
done:
  st = coh_output_set_finish(st); /* after a failure: removes what the set holds */
  coh_polygrid_depth_report_free(&choice);
  coh_array_free(&warm);
  coh_array_free(&ref);
  free(q);
  free(rad);
  free(phi);
  free(phib);
  return st;
}
