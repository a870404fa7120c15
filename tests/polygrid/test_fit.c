/* Polygrids fitted to meshes: a homogeneous sphere under uniform light against the closed-form
 * radial solution of the same Robin problem (the fitted grid converges, the axis-aligned one
 * does not); a box against the regular-grid solver; validity; both forms; the mesh light and its
 * shadows; the polygrid file; the variance descent against its objective measured independently
 * on the returned grid. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "coh/polygrid.h"
#include "test_meshes.h"

static const double C = 2.6;

/* phi(r) = A sinh(s r) / r with phi(a) + 2 C kappa phi'(a) = q, s = sqrt(mu / kappa). */
static double sphere_phi(double r, double a, double kappa, double mu, double q) {
  const double s = sqrt(mu / kappa);
  const double f = sinh(s * a) / a, df = s * cosh(s * a) / a - sinh(s * a) / (a * a);
  const double A = q / (f + 2.0 * C * kappa * df);
  return r < 1e-9 ? A * s : A * sinh(s * r) / r;
}

typedef struct sphere_result {
  double interior, boundary; /* relative L2 errors */
  double volume, area;       /* the discretisation's sums */
  size_t nodes;
  coh_polygrid_fit_report fit;
} sphere_result;

/* corrections: rounds of the deferred non-orthogonal correction (limited to 1 x the two-point
 * flux), each a warm solve with the source from the previous solution. */
static sphere_result sphere_case(coh_ctx *ctx, const coh_mesh *sphere, double cube, int res,
                                 double fit, int levels, int corrections) {
  sphere_result out;
  memset(&out, 0, sizeof out);
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_mesh(sphere, cube, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, res, &g));
  coh_polygrid_fit_options fo = coh_polygrid_fit_defaults();
  fo.first_layer = fit;
  if (fit > 0.0) CHECK_OK(coh_polygrid_fit_to_mesh(&g, sphere, &fo, &out.fit));
  const double sa = 0.5, ss = 5.0, kappa = 1.0 / (3.0 * (sa + ss)), q0 = 4.0;
  float *k = malloc(g.nodes * 4), *mu = malloc(g.nodes * 4), *q = malloc(g.boundary * 4);
  float *phi = calloc(g.nodes, 4), *phib = calloc(g.boundary, 4);
  for (size_t p = 0; p < g.nodes; p++) {
    k[p] = (float)kappa;
    mu[p] = (float)sa;
  }
  for (size_t b = 0; b < g.boundary; b++)
    q[b] = (float)q0;
  coh_polygrid_plan *plan = NULL;
  coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
  o.scheme = COH_POLYGRID_HIERARCHICAL;
  o.tol = 1e-8;
  o.coarse_tol = 1e-6;
  float *src = corrections ? calloc(g.nodes, 4) : NULL;
  CHECK_OK(
      coh_polygrid_plan_create(ctx, &g, levels, COH_POLYGRID_CONSERVATIVE, C, k, mu, src, &plan));
  if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi, phib, NULL));
  for (int it = 0; plan && it < corrections; it++) {
    CHECK_OK(coh_polygrid_cross_flux_source(&g, k, phi, phib, 1.0, src));
    CHECK_OK(coh_polygrid_plan_set_material(plan, k, mu, src));
    o.warm = 1;
    CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi, phib, NULL));
  }
  free(src);
  coh_polygrid_plan_info info;
  memset(&info, 0, sizeof info);
  if (plan) CHECK_OK(coh_polygrid_plan_get_info(plan, &info));
  out.volume = info.volume;
  out.area = info.surface_area;
  coh_polygrid_plan_destroy(&plan);
  double num = 0, den = 0, bnum = 0, bden = 0;
  for (size_t p = 0; p < g.nodes; p++) {
    double x[3];
    coh_polygrid_node_position(&g, p, x);
    const double e = sphere_phi(sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]), 1.0, kappa, sa, q0);
    num += (phi[p] - e) * (phi[p] - e);
    den += e * e;
  }
  const double eb = sphere_phi(1.0, 1.0, kappa, sa, q0);
  for (size_t b = 0; b < g.boundary; b++) {
    bnum += (phib[b] - eb) * (phib[b] - eb);
    bden += eb * eb;
  }
  out.interior = sqrt(num / den);
  out.boundary = sqrt(bnum / bden);
  out.nodes = g.nodes;
  free(k);
  free(mu);
  free(q);
  free(phi);
  free(phib);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  return out;
}

/* The neighbour of node p across its cell face d (-x, +x, -y, +y, -z, +z) from the documented
 * packing alone (node b R^3 + z R^2 + y R + x, blocks joined by g->neighbour); -1 at the
 * surface (a boundary node). */
static long node_neighbour(const coh_polygrid *g, size_t p, int d) {
  const size_t R = (size_t)g->res, R3 = R * R * R, b = p / R3, r = p % R3;
  long c[3] = {(long)(r % R), (long)(r / R % R), (long)(r / (R * R))};
  const int axis = d / 2;
  c[axis] += d % 2 ? 1 : -1;
  size_t block = b;
  if (c[axis] < 0 || c[axis] >= (long)R) {
    const int nb = g->neighbour[6 * b + (size_t)d];
    if (nb < 0) return -1;
    block = (size_t)nb;
    c[axis] = c[axis] < 0 ? (long)R - 1 : 0;
  }
  return (long)(block * R3 + (size_t)c[2] * R * R + (size_t)c[1] * R + (size_t)c[0]);
}

/* The fit's placement objective measured on the grid it returns: the sum, over the nodes whose
 * six neighbours are all interior (those step 4 moves), of the variance of their link lengths. */
static double measured_variance(const coh_polygrid *g) {
  double total = 0.0;
  for (size_t p = 0; p < g->nodes; p++) {
    double len[6], mean = 0.0, var = 0.0;
    int d = 0;
    for (; d < 6; d++) {
      const long q = node_neighbour(g, p, d);
      if (q < 0) break;
      double e2 = 0.0;
      for (int a = 0; a < 3; a++) {
        const double e =
            (double)g->position[3 * p + (size_t)a] - g->position[3 * (size_t)q + (size_t)a];
        e2 += e * e;
      }
      len[d] = sqrt(e2);
      mean += len[d] / 6.0;
    }
    if (d < 6) continue;
    for (d = 0; d < 6; d++)
      var += (len[d] - mean) * (len[d] - mean) / 6.0;
    total += var;
  }
  return total;
}

/* Step 4's descent on a fitted torus: without it (0 iterations) the objective is the smoothed
 * placement's; with it, the same starting value and a real decrease; the value reported is the
 * one measured here on the returned grid where no repair moved nodes afterwards, and the grid
 * returned after the descent is less varied than the one returned without it. */
static void test_variance_descent(void) {
  coh_mesh torus;
  uv_mesh(1.0, 0.6, 96, 48, &torus);
  coh_polycube pc;
  CHECK_OK(coh_polycube_from_mesh(&torus, 0.2, &pc));
  coh_polygrid_fit_report rep[2];
  double measured[2] = {0.0, 0.0};
  for (int run = 0; run < 2; run++) {
    coh_polygrid g;
    CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
    coh_polygrid_fit_options fo = coh_polygrid_fit_defaults();
    if (run == 0) fo.variance_iterations = 0;
    memset(&rep[run], 0, sizeof rep[run]);
    CHECK_OK(coh_polygrid_fit_to_mesh(&g, &torus, &fo, &rep[run]));
    if (g.position) measured[run] = measured_variance(&g);
    coh_polygrid_free(&g);
  }
  printf("  torus R 4, variance descent: reported %.4e -> %.4e (0 steps: %.4e); measured on the "
         "returned grids %.4e (0 steps: %.4e); inverted before repair %zu (0 steps: %zu)\n",
         rep[1].variance_before, rep[1].variance_after, rep[0].variance_after, measured[1],
         measured[0], rep[1].inverted_before_repair, rep[0].inverted_before_repair);
  CHECK(rep[0].variance_after == rep[0].variance_before && rep[0].variance_before > 0.0,
        "0 steps changed the objective: %g -> %g", rep[0].variance_before, rep[0].variance_after);
  CHECK(rep[1].variance_before == rep[0].variance_before, "the descent starts elsewhere: %g vs %g",
        rep[1].variance_before, rep[0].variance_before);
  CHECK(rep[1].variance_after < 0.7 * rep[1].variance_before, "the descent hardly helps: %g -> %g",
        rep[1].variance_before, rep[1].variance_after);
  for (int run = 0; run < 2; run++)
    if (rep[run].inverted_before_repair == 0) /* float positions: rounding only */
      CHECK(fabs(measured[run] - rep[run].variance_after) <= 1e-4 * rep[run].variance_after,
            "run %d: reported %.6e, measured %.6e", run, rep[run].variance_after, measured[run]);
  /* The descent's steps invert cells (none without them), and their repair gives back most of
   * the gain on this torus (1.52 -> 0.62 reported, 1.46 on the returned grid): the returned grid
   * is still the less varied, which is all this asserts. */
  CHECK(measured[1] < measured[0], "the returned grids: %g with the descent, %g without",
        measured[1], measured[0]);
  coh_polycube_free(&pc);
  coh_mesh_free(&torus);
}

/* The same torus wound inside out: named as such, not blamed on the cube size. */
static void test_inside_out(void) {
  coh_mesh torus;
  uv_mesh(1.0, 0.6, 48, 24, &torus);
  coh_polycube pc;
  CHECK_OK(coh_polycube_from_mesh(&torus, 0.2, &pc));
  coh_polygrid g;
  CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
  CHECK_OK(coh_polygrid_fit_to_mesh(&g, &torus, NULL, NULL));
  coh_polygrid_free(&g);
  for (size_t t = 0; t < torus.triangle_count; t++) { /* swap two corners: the winding flips */
    const unsigned a = torus.triangles[3 * t + 1];
    torus.triangles[3 * t + 1] = torus.triangles[3 * t + 2];
    torus.triangles[3 * t + 2] = a;
  }
  CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
  CHECK_FAILS_WITH(coh_polygrid_fit_to_mesh(&g, &torus, NULL, NULL), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "inside out") != NULL && !strstr(coh_last_error(), "cube size"),
        "message: %s", coh_last_error());
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_mesh_free(&torus);
}

static void test_sphere(coh_ctx *ctx) {
  coh_mesh sphere;
  uv_mesh(1.0, 0.0, 128, 64, &sphere);
  const sphere_result a4 = sphere_case(ctx, &sphere, 0.25, 4, 0, 2, 0);
  const sphere_result f4 = sphere_case(ctx, &sphere, 0.25, 4, 0.1, 2, 0);
  const sphere_result f8 = sphere_case(ctx, &sphere, 0.25, 8, 0.1, 3, 0);
  printf("  sphere r 1 (sigma_a 0.5, sigma_s' 5), uniform light, vs the closed form: axis-aligned "
         "R 4: interior %.3e, boundary %.3e; fitted R 4: %.3e, %.3e; fitted R 8 (%zu nodes): "
         "%.3e, %.3e\n",
         a4.interior, a4.boundary, f4.interior, f4.boundary, f8.nodes, f8.interior, f8.boundary);
  printf("  fit R 8: spacing %.4f, d %.4f, %zu first-layer nodes, variance %.3e -> %.3e, %zu "
         "inverted before repair, max aspect %.2f, min weight ratio %.3e, %.2f s\n",
         f8.fit.boundary_spacing, f8.fit.first_layer, f8.fit.first_layer_nodes,
         f8.fit.variance_before, f8.fit.variance_after, f8.fit.inverted_before_repair,
         f8.fit.validity.max_aspect, f8.fit.validity.min_weight_ratio, f8.fit.seconds);
  CHECK(f4.interior < 0.9 * a4.interior && f4.boundary < 0.9 * a4.boundary,
        "fitting does not help: %g, %g vs %g, %g", f4.interior, f4.boundary, a4.interior,
        a4.boundary);
  CHECK(f8.interior < 0.9 * f4.interior && f8.boundary < 0.9 * f4.boundary,
        "fitted sphere does not converge: R 4 %g/%g, R 8 %g/%g", f4.interior, f4.boundary,
        f8.interior, f8.boundary);
  CHECK(f8.fit.variance_after < 0.7 * f8.fit.variance_before, "the descent hardly helps: %g -> %g",
        f8.fit.variance_before, f8.fit.variance_after);
  /* the cells fill the sphere and the boundary nodes cover its surface (the UV mesh is 0.2%
     inside the sphere); the polycube's own are 4% and 55% over */
  printf("  volume / surface: axis-aligned R 4 %.4f / %.3f, fitted R 4 %.4f / %.3f, fitted R 8 "
         "%.4f / %.3f (sphere %.4f / %.3f)\n",
         a4.volume, a4.area, f4.volume, f4.area, f8.volume, f8.area, 4.0 * M_PI / 3.0, 4.0 * M_PI);
  CHECK(fabs(f8.volume / (4.0 * M_PI / 3.0) - 1.0) < 0.01 &&
            fabs(f8.area / (4.0 * M_PI) - 1.0) < 0.03,
        "fitted volume %g, area %g", f8.volume, f8.area);
  CHECK(f8.fit.validity.inverted == 0 && f8.fit.validity.inward_boundary == 0 &&
            f8.fit.validity.min_weight_ratio > 0.0,
        "invalid fit");
  /* the deferred non-orthogonal correction (experimental, limited): 10 rounds at R 4 */
  const sphere_result c4 = sphere_case(ctx, &sphere, 0.25, 4, 0.1, 2, 10);
  printf("  fitted R 4 with 10 rounds of the limited cross-flux correction: interior %.3e, "
         "boundary %.3e (without: %.3e, %.3e)\n",
         c4.interior, c4.boundary, f4.interior, f4.boundary);
  CHECK(c4.interior < 0.8 * f4.interior && c4.boundary < 0.8 * f4.boundary,
        "the correction does not help: %g/%g against %g/%g", c4.interior, c4.boundary, f4.interior,
        f4.boundary);
  coh_mesh_free(&sphere);
}

/* On an axis-aligned grid every link is normal to its face: the cross-flux correction of any
 * field is zero (up to rounding), whatever the field. */
static void test_cross_flux_orthogonal(void) {
  coh_mesh sphere;
  uv_mesh(1.0, 0.0, 48, 24, &sphere);
  coh_polycube pc;
  coh_polygrid g;
  CHECK_OK(coh_polycube_from_mesh(&sphere, 0.5, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
  float *k = malloc(g.nodes * 4), *phi = malloc(g.nodes * 4), *phib = malloc(g.boundary * 4),
        *src = malloc(g.nodes * 4);
  for (size_t p = 0; p < g.nodes; p++) {
    double x[3];
    coh_polygrid_node_position(&g, p, x);
    k[p] = (float)(0.05 + 0.02 * x[0]);
    phi[p] = (float)(1.0 + x[0] * x[0] + 0.5 * x[1] * x[2]);
  }
  for (size_t b = 0; b < g.boundary; b++) {
    double x[3];
    coh_polygrid_boundary_position(&g, b, x, NULL);
    phib[b] = (float)(1.0 + x[0] * x[0] + 0.5 * x[1] * x[2]);
  }
  CHECK_OK(coh_polygrid_cross_flux_source(&g, k, phi, phib, 1e30, src));
  double worst = 0.0;
  for (size_t p = 0; p < g.nodes; p++)
    worst = fmax(worst, fabs(src[p]));
  printf("  cross-flux source on the axis-aligned grid: largest |s| %.2e\n", worst);
  CHECK(worst < 1e-5, "axis-aligned cross flux %g", worst);
  free(k);
  free(phi);
  free(phib);
  free(src);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_mesh_free(&sphere);
}

/* A fitted torus: the two forms agree on homogeneous material; the file round-trips exactly and
 * refuses damaged copies; the mesh light lights only what faces it and is not shadowed. */
static void test_forms_file_light(coh_ctx *ctx) {
  coh_mesh torus, back;
  uv_mesh(1.0, 0.6, 96, 48, &torus);
  coh_polycube pc;
  coh_polygrid g, h;
  CHECK_OK(coh_polycube_from_mesh(&torus, 0.2, &pc));
  CHECK_OK(coh_polygrid_from_polycube(&pc, 4, &g));
  coh_polygrid_fit_report rep;
  CHECK_OK(coh_polygrid_fit_to_mesh(&g, &torus, NULL, &rep));
  /* a light from above (travelling along -z): lit nodes face up; the hole's inner walls that
     face up-and-inwards are lit, nothing facing down is */
  const coh_polygrid_light sun = {0, {0.0, 0.0, -1.0}, 1.0};
  float *q = malloc(g.boundary * 4);
  CHECK_OK(coh_polygrid_mesh_light(&g, &torus, C, &sun, q));
  size_t lit = 0, wrong = 0;
  for (size_t b = 0; b < g.boundary; b++) {
    lit += q[b] > 0.0f;
    wrong += q[b] > 0.0f && g.boundary_normal[3 * b + 2] <= 0.0f;
  }
  /* a point light at the torus' centre sees only the inner walls */
  const coh_polygrid_light bulb = {1, {0.0, 0.0, 0.0}, 1.0};
  float *qp = malloc(g.boundary * 4);
  CHECK_OK(coh_polygrid_mesh_light(&g, &torus, C, &bulb, qp));
  size_t inner = 0, outer_lit = 0;
  for (size_t b = 0; b < g.boundary; b++) {
    const float *x = g.boundary_position + 3 * b;
    const double r = sqrt((double)x[0] * x[0] + (double)x[1] * x[1]);
    inner += qp[b] > 0.0f;
    outer_lit += qp[b] > 0.0f && r > 1.0;
  }
  printf("  torus R 1 r 0.6, cubes 0.2, R 4: %zu boundary nodes; sun from above lights %zu "
         "(%zu facing down); a bulb at the centre lights %zu (%zu beyond the tube's centre "
         "circle)\n",
         g.boundary, lit, wrong, inner, outer_lit);
  CHECK(lit > g.boundary / 4 && lit < g.boundary * 3 / 4 && wrong == 0, "sun: %zu lit, %zu wrong",
        lit, wrong);
  CHECK(inner > 0 && outer_lit == 0, "bulb: %zu lit, %zu outside", inner, outer_lit);
  /* both forms on homogeneous material */
  float *k = malloc(g.nodes * 4), *mu = malloc(g.nodes * 4), *phi[2], *phib[2];
  for (size_t p = 0; p < g.nodes; p++) {
    k[p] = 0.06f;
    mu[p] = 0.3f;
  }
  for (int f = 0; f < 2; f++) {
    phi[f] = calloc(g.nodes, 4);
    phib[f] = calloc(g.boundary, 4);
    coh_polygrid_plan *plan = NULL;
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.scheme = COH_POLYGRID_HIERARCHICAL;
    o.tol = 1e-9;
    CHECK_OK(coh_polygrid_plan_create(
        ctx, &g, 2, f ? COH_POLYGRID_PHI_PRIME : COH_POLYGRID_CONSERVATIVE, C, k, mu, NULL, &plan));
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, phi[f], phib[f], NULL));
    coh_polygrid_plan_destroy(&plan);
  }
  double diff = 0.0, scale = 0.0;
  for (size_t p = 0; p < g.nodes; p++) {
    diff = fmax(diff, fabs((double)phi[0][p] - phi[1][p]));
    scale = fmax(scale, fabs((double)phi[0][p]));
  }
  printf("  homogeneous torus: conservative and phi' forms differ by %.2e of max phi\n",
         diff / scale);
  CHECK(scale > 0.0 && diff <= 1e-4 * scale, "forms differ by %g", diff / scale);
  /* on the fitted grid, under the sun: the hierarchy and the adaptive scheme reach the converged
     flat answer's radiance within error 0.005 with fewer node updates than flat */
  {
    float *L0 = malloc(g.boundary * 4), *ph = calloc(g.nodes, 4), *pb = calloc(g.boundary, 4);
    coh_polygrid_plan *plan = NULL;
    CHECK_OK(
        coh_polygrid_plan_create(ctx, &g, 2, COH_POLYGRID_CONSERVATIVE, C, k, mu, NULL, &plan));
    coh_polygrid_solve_options o = coh_polygrid_solve_defaults();
    o.tol = 1e-9;
    coh_polygrid_solve_report flat, hier, adapt;
    memset(&flat, 0, sizeof flat);
    memset(&hier, 0, sizeof hier);
    memset(&adapt, 0, sizeof adapt);
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, ph, pb, NULL));
    coh_polygrid_radiance(&g, C, 1.0, pb, q, L0);
    o.reference = L0;
    o.error_target = 0.005;
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, ph, pb, &flat));
    o.scheme = COH_POLYGRID_HIERARCHICAL;
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, ph, pb, &hier));
    const double depths[1] = {0.1};
    o.scheme = COH_POLYGRID_ADAPTIVE;
    o.depths = depths;
    if (plan) CHECK_OK(coh_polygrid_plan_solve(plan, q, &o, ph, pb, &adapt));
    coh_polygrid_plan_destroy(&plan);
    printf("  fitted torus to error 0.005: flat %.3g node updates (error %.2e), hierarchical %.3g "
           "(%.2e), adaptive below 0.1 %.3g (%.2e)\n",
           flat.node_updates, flat.error, hier.node_updates, hier.error, adapt.node_updates,
           adapt.error);
    CHECK(flat.error <= 0.005 && hier.error <= 0.005 && adapt.error <= 0.005 &&
              hier.node_updates < flat.node_updates && adapt.node_updates < flat.node_updates,
          "schemes on the fitted torus");
    free(L0);
    free(ph);
    free(pb);
  }
  /* the file */
  char path[] = "/tmp/coh_test_pgXXXXXX";
  const int fd = mkstemp(path);
  CHECK(fd >= 0, "mkstemp");
  if (fd >= 0) close(fd);
  CHECK_OK(coh_polygrid_save(path, &g, &torus));
  CHECK_OK(coh_polygrid_load(path, &h, &back));
  int same =
      h.nodes == g.nodes && h.boundary == g.boundary && back.triangle_count == torus.triangle_count;
  for (size_t i = 0; same && i < 3 * g.nodes; i++)
    same = h.position[i] == g.position[i];
  for (size_t i = 0; same && i < 3 * g.boundary; i++)
    same = h.boundary_position[i] == g.boundary_position[i] &&
           h.boundary_normal[i] == g.boundary_normal[i];
  CHECK(same, "the polygrid file does not round-trip");
  coh_polygrid_free(&h);
  coh_mesh_free(&back);
  FILE *fp = fopen(path, "r+b"); /* truncated, then a bad magic */
  if (fp) {
    fseek(fp, 0, SEEK_END);
    const long size = ftell(fp);
    fclose(fp);
    CHECK(truncate(path, size - 5) == 0, "truncate");
    CHECK_FAILS_WITH(coh_polygrid_load(path, &h, &back), COH_ERROR_BAD_INPUT);
    fp = fopen(path, "r+b");
    if (fp) {
      fputc('X', fp);
      fclose(fp);
    }
    CHECK_FAILS_WITH(coh_polygrid_load(path, &h, NULL), COH_ERROR_BAD_INPUT);
  }
  /* A header claiming 2^31 - 1 cubes is checked against the file's size before 25.7 GB are
   * asked for (was exit 3, out of memory). */
  CHECK_OK(coh_polygrid_save(path, &g, &torus));
  fp = fopen(path, "r+b");
  if (fp) {
    const int32_t huge = INT32_MAX;
    fseek(fp, 12, SEEK_SET); /* magic (8 bytes), R (4), the cube count */
    fwrite(&huge, sizeof huge, 1, fp);
    fclose(fp);
    CHECK_FAILS_WITH(coh_polygrid_load(path, &h, &back), COH_ERROR_BAD_INPUT);
    CHECK(strstr(coh_last_error(), "the header's counts need") != NULL, "message: %s",
          coh_last_error());
  }
  unlink(path);
  for (int f = 0; f < 2; f++) {
    free(phi[f]);
    free(phib[f]);
  }
  free(k);
  free(mu);
  free(q);
  free(qp);
  coh_polygrid_free(&g);
  coh_polycube_free(&pc);
  coh_mesh_free(&torus);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_polygrid_fit", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_polygrid_fit");
  test_forms_file_light(ctx);
  test_variance_descent();
  test_inside_out();
  test_cross_flux_orthogonal();
  test_sphere(ctx);
  coh_ctx_destroy(&ctx);
  return check_finish("test_polygrid_fit");
}
