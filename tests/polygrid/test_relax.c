/* Polygrid relaxation on axis-aligned polycubes: against the regular-grid multigrid solver (an
 * independent discretisation: vertex-centred, solved 4x finer and interpolated at the cell
 * centres) — the polygrid converges to it at second order; OpenCL against cpu-ref; the layout's
 * boundary nodes (one interior link each, on the surface). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/diffusion.h"
#include "coh/polygrid.h"
#include "test_random.h"

static const double SA = 0.1, SS = 1.0, C = 2.6;

/* One solve through a plan: levels, scheme, the reference radiance (may be NULL) and target. */
static coh_polygrid_solve_report solve(coh_ctx *ctx, const coh_polygrid *g, int levels,
                                       coh_polygrid_scheme scheme, const double *depths,
                                       const float *kappa, const float *mu, const float *src,
                                       const float *q, double tol, const float *reference,
                                       double target, int warm, float *phi, float *phib) {
  coh_polygrid_plan *plan = NULL;
  coh_polygrid_solve_report r;
  memset(&r, 0, sizeof r);
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = scheme;
  o.depths = depths;
  o.max_sweeps = 400000;
  o.tol = tol;
  o.reference = reference;
  o.error_target = target;
  o.warm = warm;
  CHECK_OK(coh_polygrid_plan_create(ctx, g, levels, COH_POLYGRID_CONSERVATIVE, C, kappa, mu, src,
                                    &plan));
  if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi, phib, &r));
  coh_polygrid_plan_destroy(&plan);
  return r;
}

/* q on the boundary nodes facing -z at z = 0 (the lit face): 4 L_i / (1 - F_dr), L_i = 1. */
static void front_light(const coh_polygrid *g, float *q) {
  const double fdr = (C - 1.0) / (C + 1.0);
  for (size_t b = 0; b < g->boundary; b++) {
    double x[3];
    coh_polygrid_boundary_position(g, b, x, NULL);
    q[b] = fabs(x[2] - g->origin[2]) < 1e-9 ? (float)(4.0 / (1.0 - fdr)) : 0.0f;
  }
}

/* The material: homogeneous, or (hetero) sigma_s' varying smoothly along x and z. */
static double sigma_s_at(const double *x, int hetero) {
  return hetero ? SS * (1.0 + 0.6 * sin(2.5 * x[0]) * cos(1.5 * x[2])) : SS;
}

/* The regular-grid solution of the box [0, L] (origin 0) at spacing hf, trilinear at xyz. */
typedef struct reference {
  coh_grid g;
  float *phi;
} reference;

static void solve_reference(coh_ctx *ctx, const double L[3], double hf, int hetero, reference *r) {
  r->g = (coh_grid){(int)lround(L[0] / hf) + 1,
                    (int)lround(L[1] / hf) + 1,
                    (int)lround(L[2] / hf) + 1,
                    hf,
                    hf,
                    hf};
  const size_t n = coh_grid_nodes(&r->g), nf = (size_t)r->g.nx * r->g.ny;
  float *kappa = malloc(n * sizeof *kappa), *mu = malloc(n * sizeof *mu);
  float *b = calloc(n, sizeof *b), *light = malloc(nf * sizeof *light);
  r->phi = calloc(n, sizeof *r->phi);
  for (size_t p = 0; p < n; p++) {
    const size_t i = p % (size_t)r->g.nx, j = p / (size_t)r->g.nx % (size_t)r->g.ny,
                 k = p / ((size_t)r->g.nx * r->g.ny);
    const double x[3] = {i * hf, j * hf, k * hf};
    kappa[p] = (float)(1.0 / (3.0 * (SA + sigma_s_at(x, hetero))));
    mu[p] = (float)SA;
  }
  for (size_t p = 0; p < nf; p++)
    light[p] = 1.0f;
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_rhs_light(ctx, &r->g, C, COH_DIFFUSION_FRONT, light, b));
  CHECK_OK(coh_diffusion_plan_create(ctx, &r->g, C, 1, kappa, mu, &plan));
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  o.tol = 1e-9;
  if (plan) CHECK_OK(coh_diffusion_plan_solve(plan, 1, b, r->phi, &o, NULL));
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(light);
}

static double sample(const reference *r, const double *x) {
  double f[3], v = 0.0;
  int i0[3];
  const int n[3] = {r->g.nx, r->g.ny, r->g.nz};
  for (int a = 0; a < 3; a++) {
    const double t = x[a] / r->g.hx;
    i0[a] = (int)floor(t);
    if (i0[a] > n[a] - 2) i0[a] = n[a] - 2;
    f[a] = t - i0[a];
  }
  for (int c = 0; c < 8; c++) {
    const int di = c & 1, dj = c >> 1 & 1, dk = c >> 2 & 1;
    const double w = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
    v += w * r->phi[(size_t)(i0[0] + di) +
                    (size_t)n[0] * ((size_t)(i0[1] + dj) + (size_t)n[1] * (size_t)(i0[2] + dk))];
  }
  return v;
}

/* Relative L2 difference between the polygrid (res per cube) and the reference. */
static double box_error(coh_ctx *ctx, const int *cubes, size_t count, double size, int res,
                        int hetero, coh_polygrid_form form, const reference *ref, int *sweeps) {
  const double origin[3] = {0, 0, 0};
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_list(cubes, count, size, origin, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, res, &g));
  float *kappa = malloc(g.nodes * sizeof *kappa), *mu = malloc(g.nodes * sizeof *mu);
  float *phi = calloc(g.nodes, sizeof *phi), *phib = calloc(g.boundary, sizeof *phib);
  float *q = malloc(g.boundary * sizeof *q);
  for (size_t p = 0; p < g.nodes; p++) {
    double x[3];
    coh_polygrid_node_position(&g, p, x);
    kappa[p] = (float)(1.0 / (3.0 * (SA + sigma_s_at(x, hetero))));
    mu[p] = (float)SA;
  }
  front_light(&g, q);
  coh_polygrid_plan *plan = NULL;
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = COH_POLYGRID_HIERARCHICAL; /* the converged answer is the same, sooner */
  o.tol = 1e-9;
  o.coarse_tol = 1e-7;
  coh_polygrid_solve_report rep;
  memset(&rep, 0, sizeof rep);
  CHECK_OK(coh_polygrid_plan_create(ctx, &g, 3, form, C, kappa, mu, NULL, &plan));
  if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi, phib, &rep));
  coh_polygrid_plan_destroy(&plan);
  double num = 0.0, den = 0.0;
  for (size_t p = 0; p < g.nodes; p++) {
    double x[3];
    coh_polygrid_node_position(&g, p, x);
    const double r = sample(ref, x);
    num += (phi[p] - r) * (phi[p] - r);
    den += r * r;
  }
  *sweeps = rep.sweeps[rep.levels - 1];
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  free(kappa);
  free(mu);
  free(phi);
  free(phib);
  free(q);
  return sqrt(num / den);
}

static void test_against_regular(coh_ctx *ctx) {
  const int one[3] = {0, 0, 0}, two[6] = {0, 0, 0, 1, 0, 0};
  const double size = 1.0;
  struct {
    const char *name;
    const int *cubes;
    size_t count;
    double L[3];
    int hetero;
    coh_polygrid_form form;
  } cases[4] = {{"one cube 1 mm", one, 1, {1, 1, 1}, 0, COH_POLYGRID_CONSERVATIVE},
                {"one cube, phi' form", one, 1, {1, 1, 1}, 0, COH_POLYGRID_PHI_PRIME},
                {"one cube, hetero", one, 1, {1, 1, 1}, 1, COH_POLYGRID_CONSERVATIVE},
                {"two cubes 2x1x1 mm", two, 2, {2, 1, 1}, 0, COH_POLYGRID_CONSERVATIVE}};
  for (int c = 0; c < 4; c++) {
    reference ref;
    solve_reference(ctx, cases[c].L, size / 32.0, cases[c].hetero, &ref);
    int s8 = 0, s16 = 0;
    const double e8 = box_error(ctx, cases[c].cubes, cases[c].count, size, 8, cases[c].hetero,
                                cases[c].form, &ref, &s8);
    const double e16 = box_error(ctx, cases[c].cubes, cases[c].count, size, 16, cases[c].hetero,
                                 cases[c].form, &ref, &s16);
    const double order = log(e8 / e16) / log(2.0);
    printf("  %-20s vs regular grid (h/4, interpolated): R 8 %.3e, R 16 %.3e (%d finest "
           "sweeps), order %.2f\n",
           cases[c].name, e8, e16, s16, order);
    CHECK(e16 < 1e-3 && order > 1.6, "%s: errors %g, %g, order %g", cases[c].name, e8, e16, order);
    free(ref.phi);
  }
}

static void test_backends(coh_ctx *ctx) {
  if (coh_ctx_backend(ctx) == COH_BACKEND_CPU_REF) return;
  coh_ctx *ref = NULL;
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  const int L[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0}; /* an L of three cubes: cross-block links */
  const double origin[3] = {0.5, -1, 2};
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_list(L, 3, 0.7, origin, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, 6, &g));
  float *kappa = malloc(g.nodes * 4), *mu = malloc(g.nodes * 4), *src = malloc(g.nodes * 4);
  float *q = malloc(g.boundary * 4), *phi[2], *phib[2];
  test_fill(kappa, g.nodes, 1, 0.01, 0.5);
  test_fill(mu, g.nodes, 2, 0.0, 0.3);
  test_fill(src, g.nodes, 3, 0.0, 1.0);
  test_fill(q, g.boundary, 4, 0.0, 3.0);
  for (int k = 0; k < 2; k++) {
    phi[k] = calloc(g.nodes, 4);
    phib[k] = calloc(g.boundary, 4);
    coh_polygrid_plan *plan = NULL;
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.max_sweeps = 50;
    o.tol = 0.0;
    CHECK_OK(coh_polygrid_plan_create(k ? ref : ctx, &g, 1, COH_POLYGRID_CONSERVATIVE, C, kappa, mu,
                                      src, &plan));
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi[k], phib[k], NULL));
    coh_polygrid_plan_destroy(&plan);
  }
  double worst = 0.0, scale = 0.0;
  for (size_t p = 0; p < g.nodes; p++) {
    worst = fmax(worst, fabs((double)phi[0][p] - phi[1][p]));
    scale = fmax(scale, fabs((double)phi[1][p]));
  }
  for (size_t b = 0; b < g.boundary; b++)
    worst = fmax(worst, fabs((double)phib[0][b] - phib[1][b]));
  printf("  OpenCL vs cpu-ref, 50 sweeps on a heterogeneous L of 3 cubes: %.2e of max |phi|\n",
         worst / scale);
  CHECK(worst <= 1e-5 * scale, "backends differ by %g", worst / scale);
  for (int k = 0; k < 2; k++) {
    free(phi[k]);
    free(phib[k]);
  }
  free(kappa);
  free(mu);
  free(src);
  free(q);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_ctx_destroy(&ref);
}

/* Coefficients stored as halves: OpenCL against cpu-ref on the same halves, and the converged
 * answer against the float plan's (the halves perturb the operator by about 2^-11). */
static void test_half(coh_ctx *ctx) {
  const int L[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0};
  const double origin[3] = {0.5, -1, 2};
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_list(L, 3, 0.7, origin, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, 8, &g));
  float *kappa = malloc(g.nodes * 4), *mu = malloc(g.nodes * 4), *q = malloc(g.boundary * 4);
  test_fill(kappa, g.nodes, 1, 0.01, 0.5);
  test_fill(mu, g.nodes, 2, 0.0, 0.3);
  test_fill(q, g.boundary, 4, 0.0, 3.0);
  coh_ctx *ref = NULL;
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  float *phi[3], *phib[3];
  size_t bytes[3] = {0, 0, 0};
  for (int k = 0; k < 3; k++) { /* float on ctx, halves on ctx, halves on cpu-ref */
    phi[k] = calloc(g.nodes, 4);
    phib[k] = calloc(g.boundary, 4);
    const coh_polygrid_plan_options po = {2, COH_POLYGRID_CONSERVATIVE, C, k > 0};
    coh_polygrid_plan *plan = NULL;
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.scheme = COH_POLYGRID_HIERARCHICAL;
    o.tol = 1e-9;
    if (k == 2) { /* a fixed number of sweeps: the device and the twin step alike */
      o.scheme = COH_POLYGRID_FLAT;
      o.max_sweeps = 40;
      o.tol = 0.0;
    }
    CHECK_OK(coh_polygrid_plan_create_with(k == 2 ? ref : ctx, &g, &po, kappa, mu, NULL, &plan));
    coh_polygrid_plan_info info;
    memset(&info, 0, sizeof info);
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi[k], phib[k], NULL));
    if (plan) CHECK_OK(coh_polygrid_plan_get_info(plan, &info));
    bytes[k] = info.device_bytes;
    coh_polygrid_plan_destroy(&plan);
  }
  /* the same 40 sweeps with halves on ctx, for the comparison with cpu-ref */
  float *phi40 = calloc(g.nodes, 4), *phib40 = calloc(g.boundary, 4);
  {
    const coh_polygrid_plan_options po = {2, COH_POLYGRID_CONSERVATIVE, C, 1};
    coh_polygrid_plan *plan = NULL;
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.max_sweeps = 40;
    o.tol = 0.0;
    CHECK_OK(coh_polygrid_plan_create_with(ctx, &g, &po, kappa, mu, NULL, &plan));
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi40, phib40, NULL));
    coh_polygrid_plan_destroy(&plan);
  }
  double dh = 0.0, dref = 0.0, scale = 0.0;
  for (size_t p = 0; p < g.nodes; p++) {
    dh = fmax(dh, fabs((double)phi[0][p] - phi[1][p]));
    dref = fmax(dref, fabs((double)phi40[p] - phi[2][p]));
    scale = fmax(scale, fabs((double)phi[0][p]));
  }
  printf("  halves: converged phi within %.2e of the float plan's (max |phi|), 40 sweeps on "
         "%s against cpu-ref %.2e; device bytes %zu against %zu\n",
         dh / scale, coh_ctx_device(ctx)->id, dref / scale, bytes[1], bytes[0]);
  CHECK(dh <= 5e-3 * scale && dref <= 1e-5 * scale && bytes[1] < bytes[0],
        "halves: %g from float, %g from cpu-ref", dh / scale, dref / scale);
  for (int k = 0; k < 3; k++) {
    free(phi[k]);
    free(phib[k]);
  }
  free(phi40);
  free(phib40);
  free(kappa);
  free(mu);
  free(q);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_ctx_destroy(&ref);
}

/* Every boundary node sits h/2 outside its cell's centre, across a face with no cube behind. */
static void test_layout(void) {
  const int L[9] = {0, 0, 0, 1, 0, 0, 1, 1, 0};
  const double origin[3] = {0, 0, 0};
  coh_polycube pc;
  coh_polygrid g;
  coh_polycube_topology t;
  CHECK_OK(coh_polycube_from_list(L, 3, 1.0, origin, &pc));
  CHECK_OK(coh_polycube_topology_check(&pc, &t));
  CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
  CHECK(g.nodes == 3 * 64 && g.boundary == t.faces * 16, "%zu nodes, %zu boundary (faces %zu)",
        g.nodes, g.boundary, t.faces);
  int bad = 0;
  for (size_t b = 0; b < g.boundary; b++) {
    double xb[3], xc[3];
    size_t cell = 0;
    coh_polygrid_boundary_position(&g, b, xb, &cell);
    coh_polygrid_node_position(&g, cell, xc);
    double d = 0.0;
    for (int a = 0; a < 3; a++)
      d += fabs(xb[a] - xc[a]);
    /* the point just beyond the boundary node must be outside every cube */
    double out[3];
    for (int a = 0; a < 3; a++)
      out[a] = xc[a] + 2.0 * (xb[a] - xc[a]);
    const int i = (int)floor(out[0]), j = (int)floor(out[1]), k = (int)floor(out[2]);
    int inside = 0;
    for (int c = 0; c < 3; c++)
      inside |= L[3 * c] == i && L[3 * c + 1] == j && L[3 * c + 2] == k;
    bad += fabs(d - 0.5 * g.h) > 1e-12 || inside;
  }
  CHECK(bad == 0, "%d boundary nodes not on the surface at h/2 from their one interior node", bad);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
}

/* A slab of 5 x 3 cubes with two holes (genus 2); returns the cube count. */
static int genus2_slab(int *ijk) {
  int n = 0;
  for (int j = 0; j < 3; j++)
    for (int i = 0; i < 5; i++)
      if (!(j == 1 && (i == 1 || i == 3))) {
        ijk[3 * n] = i;
        ijk[3 * n + 1] = j;
        ijk[3 * n + 2] = 0;
        n++;
      }
  return n;
}

/* Hierarchical against flat on a genus-2 polycube: both stop at 0.5% error against the converged
 * flat solution; the hierarchy needs fewer node updates (§6.4.3, Fig. 6.13). */
static void test_hierarchy(coh_ctx *ctx) {
  int ijk[3 * 15];
  const int n = genus2_slab(ijk);
  const double origin[3] = {0, 0, 0};
  const int R = 16;
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_list(ijk, (size_t)n, 1.0, origin, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, R, &g));
  float *kappa = malloc(g.nodes * 4), *mu = malloc(g.nodes * 4), *q = malloc(g.boundary * 4);
  float *ref = calloc(g.nodes, 4), *refb = calloc(g.boundary, 4);
  float *phi = calloc(g.nodes, 4), *phib = calloc(g.boundary, 4);
  for (size_t p = 0; p < g.nodes; p++) {
    double x[3];
    coh_polygrid_node_position(&g, p, x);
    kappa[p] = (float)(1.0 / (3.0 * (SA + SS * (1.0 + 0.5 * sin(2.0 * x[0])))));
    mu[p] = (float)SA;
  }
  for (size_t b = 0; b < g.boundary; b++) { /* light from -x, on the faces that see it */
    double x[3];
    coh_polygrid_boundary_position(&g, b, x, NULL);
    q[b] = x[0] < 0.5 ? 3.0f : 0.0f;
  }
  float *L0 = malloc(g.boundary * 4);
  solve(ctx, &g, 1, COH_POLYGRID_FLAT, NULL, kappa, mu, NULL, q, 1e-10, NULL, 0.0, 0, ref, refb);
  coh_polygrid_radiance(&g, C, 1.0, refb, q, L0);
  const coh_polygrid_solve_report flat =
      solve(ctx, &g, 1, COH_POLYGRID_FLAT, NULL, kappa, mu, NULL, q, 0.0, L0, 0.005, 0, phi, phib);
  const double flat_updates = flat.node_updates;
  const coh_polygrid_solve_report h = solve(ctx, &g, 3, COH_POLYGRID_HIERARCHICAL, NULL, kappa, mu,
                                            NULL, q, 0.0, L0, 0.005, 0, phi, phib);
  printf("  genus-2 polycube (13 cubes, R %d), to error 0.005 (Fig. 6.13): flat %d sweeps, %.3g "
         "node updates (error %.4f); hierarchical (3 levels, sweeps %d/%d/%d) %.3g node updates, "
         "error %.4f: %.2fx fewer\n",
         R, flat.sweeps[0], flat_updates, flat.error, h.sweeps[0], h.sweeps[1], h.sweeps[2],
         h.node_updates, h.error, flat_updates / h.node_updates);
  CHECK(h.error <= 0.005 && flat_updates > 2.0 * h.node_updates, "hierarchy: %g vs %g updates",
        h.node_updates, flat_updates);
  /* the adaptive scheme: below 0.25 mm (finest) and 0.5 mm (middle level) nodes keep the values
     prolonged from the coarser level */
  const double depths[2] = {0.25, 0.5};
  const coh_polygrid_solve_report a = solve(ctx, &g, 3, COH_POLYGRID_ADAPTIVE, depths, kappa, mu,
                                            NULL, q, 0.0, L0, 0.005, 0, phi, phib);
  printf("  adaptive (depths 0.25, 0.5 mm; active %zu/%zu/%zu of %zu/%zu/%zu): %.3g node updates, "
         "error %.4f: %.2fx fewer than hierarchical\n",
         a.active[0], a.active[1], a.active[2], a.nodes[0], a.nodes[1], a.nodes[2], a.node_updates,
         a.error, h.node_updates / a.node_updates);
  CHECK(a.error <= 0.005 && a.node_updates < flat_updates && a.active[2] < a.nodes[2],
        "adaptive: error %g, %g updates", a.error, a.node_updates);
  free(kappa);
  free(mu);
  free(q);
  free(ref);
  free(refb);
  free(L0);
  free(phi);
  free(phib);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
}

/* Frame coherence: a directional light turned by 2 degrees; the previous frame's solution as the
 * start against cold starts, each to 0.5% error against the new frame's converged solution. The
 * light's shadow test lights the outer faces that see it, not the holes' far walls. */
static void test_frames(coh_ctx *ctx) {
  int ijk[3 * 15];
  const int n = genus2_slab(ijk);
  const double origin[3] = {0, 0, 0};
  const int R = 12;
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_list(ijk, (size_t)n, 1.0, origin, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, R, &g));
  const size_t N = g.nodes, NB = g.boundary;
  float *kappa = malloc(N * 4), *mu = malloc(N * 4), *q[2] = {malloc(NB * 4), malloc(NB * 4)};
  float *ref[2] = {calloc(N, 4), calloc(N, 4)}, *refb[2] = {calloc(NB, 4), calloc(NB, 4)};
  float *phi = calloc(N, 4), *phib = calloc(NB, 4);
  for (size_t p = 0; p < N; p++) {
    kappa[p] = (float)(1.0 / (3.0 * (SA + SS)));
    mu[p] = (float)SA;
  }
  for (int f = 0; f < 2; f++) {
    const double a = (30.0 + 2.0 * f) * M_PI / 180.0;
    const double dir[3] = {cos(a), 0.2, -sin(a)}; /* travelling towards +x, -z */
    coh_polygrid_directional_light(&g, &pc, C, dir, 1.0, q[f]);
    solve(ctx, &g, 1, COH_POLYGRID_FLAT, NULL, kappa, mu, NULL, q[f], 1e-10, NULL, 0.0, 0, ref[f],
          refb[f]);
  }
  /* the light reaches the -x and +z faces, never the -z face, and the hole walls facing +x are in
   * the shadow of the slab's own cubes only where a cube lies towards the light */
  int lit_minus_z = 0, lit_plus_x = 0;
  size_t lit = 0;
  for (size_t b = 0; b < NB; b++) {
    double x[3];
    size_t cell;
    coh_polygrid_boundary_position(&g, b, x, &cell);
    lit += q[0][b] > 0.0f;
    lit_minus_z += q[0][b] > 0.0f && fabs(x[2]) < 1e-9;
    lit_plus_x += q[0][b] > 0.0f && fabs(x[0] - 5.0) < 1e-9;
  }
  CHECK(lit > 0 && lit_minus_z == 0 && lit_plus_x == 0, "light: %zu lit, %d on -z, %d on +x", lit,
        lit_minus_z, lit_plus_x);
  float *L1 = malloc(NB * 4);
  coh_polygrid_radiance(&g, C, 1.0, refb[1], q[1], L1);
  const double target = 1e-4; /* a tight error: the warm start's gain shows at any target */
  const coh_polygrid_solve_report cold = solve(ctx, &g, 1, COH_POLYGRID_FLAT, NULL, kappa, mu, NULL,
                                               q[1], 0.0, L1, target, 0, phi, phib);
  memcpy(phi, ref[0], N * 4);
  memcpy(phib, refb[0], NB * 4);
  const coh_polygrid_solve_report warm = solve(ctx, &g, 1, COH_POLYGRID_FLAT, NULL, kappa, mu, NULL,
                                               q[1], 0.0, L1, target, 1, phi, phib);
  /* the hierarchy on one plan: frame 0 solved, then frame 1 cold and warm */
  coh_polygrid_plan *plan = NULL;
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = COH_POLYGRID_HIERARCHICAL;
  o.reference = L1;
  o.error_target = target;
  coh_polygrid_solve_report h, hw;
  memset(&h, 0, sizeof h);
  memset(&hw, 0, sizeof hw);
  CHECK_OK(
      coh_polygrid_plan_create(ctx, &g, 3, COH_POLYGRID_CONSERVATIVE, C, kappa, mu, NULL, &plan));
  if (plan) {
    CHECK_OK(coh_polygrid_plan_solve(plan, q[1], &o, phi, phib, &h));
    o.reference = NULL;
    CHECK_OK(coh_polygrid_plan_solve(plan, q[0], &o, phi, phib, NULL));
    o.reference = L1;
    o.warm = 1;
    CHECK_OK(coh_polygrid_plan_solve(plan, q[1], &o, phi, phib, &hw));
  }
  coh_polygrid_plan_destroy(&plan);
  printf("  frames, light turned by 2 deg, to error %.0e: cold flat %.3g node updates, warm flat "
         "%.3g (%.2fx fewer); cold hierarchical %.3g, warm hierarchical %.3g (%.2fx fewer, error "
         "%.2e)\n",
         target, cold.node_updates, warm.node_updates, cold.node_updates / warm.node_updates,
         h.node_updates, hw.node_updates, h.node_updates / hw.node_updates, hw.error);
  CHECK(warm.node_updates <= 0.5 * cold.node_updates && warm.error <= target,
        "warm start: %g node updates, cold %g", warm.node_updates, cold.node_updates);
  CHECK(hw.error <= target && hw.node_updates < h.node_updates,
        "warm hierarchy: %g node updates, cold %g", hw.node_updates, h.node_updates);
  free(L1);
  for (int f = 0; f < 2; f++) {
    free(q[f]);
    free(ref[f]);
    free(refb[f]);
  }
  free(kappa);
  free(mu);
  free(phi);
  free(phib);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_polygrid_relax", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_polygrid_relax");
  printf("device: %s\n", coh_ctx_device(ctx)->id);
  test_layout();
  test_backends(ctx);
  test_half(ctx);
  if (coh_ctx_device(ctx)->fp64) test_against_regular(ctx);
  test_hierarchy(ctx);
  test_frames(ctx);
  coh_ctx_destroy(&ctx);
  return check_finish("test_polygrid_relax");
}
