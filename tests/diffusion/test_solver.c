/* The multigrid solver on the back end named by $COH_DEVICE against references that are not the
 * code itself: a manufactured solution (observed order of accuracy), the closed-form 1D slab, the
 * dipole of Jensen et al. 2001; properties needing no reference (reciprocity, linearity, warm
 * start, batching); convergence on high-contrast, thin and non-power-of-two grids; OpenCL
 * against cpu-ref; bad input. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "test_random.h"
#include "coh/context.h"
#include "coh/diffusion.h"

static const double C_GROENHUIS = 2.6; /* close to C(1.3); any C > 0 serves the tests */

static float *falloc(size_t n) { return calloc(n, sizeof(float)); }

static double half(int i, int n) { return (i == 0 || i == n - 1) ? 0.5 : 1.0; }

/* Homogeneous material: kappa = 1/(3(sa + ss)), mu = sa. */
static void homogeneous(size_t n, double sa, double ss, float *kappa, float *mu) {
  for (size_t p = 0; p < n; p++) {
    kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
    mu[p] = (float)sa;
  }
}

/* Solves one right-hand side; returns the report (and checks the call). */
static coh_diffusion_report solve(coh_diffusion_plan *plan, const float *b, float *phi,
                                  coh_diffusion_solver solver, double tol) {
  coh_diffusion_report rep;
  memset(&rep, 0, sizeof rep);
  coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
  o.solver = solver;
  o.tol = tol;
  CHECK_OK(coh_diffusion_plan_solve(plan, 1, b, phi, &o, &rep));
  return rep;
}

/* ---- manufactured solution ---- */

typedef struct box {
  double X, Y, Z;
} box;

static double ms_phi(double x, double y, double z, const box *b) {
  return 1.0 + 0.5 * cos(M_PI * x / b->X + 0.3) * cos(M_PI * y / b->Y) * cos(0.7 * M_PI * z / b->Z);
}

static void ms_grad(double x, double y, double z, const box *b, double g[3], double *lap) {
  const double ax = M_PI / b->X, ay = M_PI / b->Y, az = 0.7 * M_PI / b->Z;
  const double cx = cos(ax * x + 0.3), sx = sin(ax * x + 0.3), cy = cos(ay * y), sy = sin(ay * y),
               cz = cos(az * z), sz = sin(az * z);
  g[0] = -0.5 * ax * sx * cy * cz;
  g[1] = -0.5 * ay * cx * sy * cz;
  g[2] = -0.5 * az * cx * cy * sz;
  *lap = -0.5 * (ax * ax + ay * ay + az * az) * cx * cy * cz;
}

static double ms_kappa(double x, double y, double z) {
  return 0.2 * (1.0 + 0.3 * sin(x + 2.0 * y + 0.5 * z));
}

static void ms_kappa_grad(double x, double y, double z, double g[3]) {
  const double c = 0.2 * 0.3 * cos(x + 2.0 * y + 0.5 * z);
  g[0] = c;
  g[1] = 2.0 * c;
  g[2] = 0.5 * c;
}

static double ms_mu(double x) { return 0.5 * (1.0 + 0.2 * x); }

/* Max nodal error of the discrete solution on an n^3-type grid (interior and boundary nodes
 * apart). The data are sampled at the nodes, as the scheme's right-hand side is defined
 * (include/coh/diffusion.h): b_p = s(x_p) V_p + sum over the dual cell's boundary faces of
 * a_f q_f(x_p) / (2C), with q_f = phi + 2 C kappa dphi/dn for that face's outward normal. */
static void ms_errors(coh_ctx *ctx, int nx, int ny, int nz, const box *bx, double *e_in,
                      double *e_bd) {
  const coh_grid g = {nx, ny, nz, bx->X / (nx - 1), bx->Y / (ny - 1), bx->Z / (nz - 1)};
  const size_t n = coh_grid_nodes(&g);
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n);
  const double C = C_GROENHUIS;
  size_t p = 0;
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, p++) {
        const double x = i * g.hx, y = j * g.hy, z = k * g.hz;
        double gp[3], lap, gk[3];
        ms_grad(x, y, z, bx, gp, &lap);
        ms_kappa_grad(x, y, z, gk);
        const double kap = ms_kappa(x, y, z), m = ms_mu(x), f = ms_phi(x, y, z, bx);
        const double s = -(gk[0] * gp[0] + gk[1] * gp[1] + gk[2] * gp[2]) - kap * lap + m * f;
        kappa[p] = (float)kap;
        mu[p] = (float)m;
        const double ex = g.hx * half(i, nx), ey = g.hy * half(j, ny), ez = g.hz * half(k, nz);
        double rhs = s * ex * ey * ez;
        const int at[3] = {i, j, k}, len[3] = {nx, ny, nz};
        const double area[3] = {ey * ez, ex * ez, ex * ey};
        for (int a = 0; a < 3; a++)
          for (int side = -1; side <= 1; side += 2) {
            if (!((side < 0 && at[a] == 0) || (side > 0 && at[a] == len[a] - 1))) continue;
            const double q = f + 2.0 * C * kap * side * gp[a]; /* dphi/dn = side * dphi/dx_a */
            rhs += area[a] * q / (2.0 * C);
          }
        b[p] = (float)rhs;
      }
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C, 1, kappa, mu, &plan));
  *e_in = *e_bd = NAN;
  if (plan) {
    coh_diffusion_report rep = solve(plan, b, phi, COH_DIFFUSION_PCG, 1e-9);
    CHECK(rep.converged, "manufactured %dx%dx%d: residual %g", nx, ny, nz, rep.residual);
    double ein = 0.0, ebd = 0.0;
    p = 0;
    for (int k = 0; k < nz; k++)
      for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++, p++) {
          const double e = fabs(phi[p] - ms_phi(i * g.hx, j * g.hy, k * g.hz, bx));
          const int boundary =
              i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
          if (boundary && e > ebd) ebd = e;
          if (!boundary && e > ein) ein = e;
        }
    *e_in = ein;
    *e_bd = ebd;
  }
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
}

static void test_manufactured(coh_ctx *ctx) {
  const box bx = {1.0, 0.8, 0.6};
  double ci, cb, fi, fb;
  /* (The max-norm order reaches 2 from below: 1.71 for 11 -> 21 nodes, 1.78 for 21 -> 41, 1.90
   * for 41 -> 81 on this solution.) */
  ms_errors(ctx, 41, 33, 25, &bx, &ci, &cb);
  ms_errors(ctx, 81, 65, 49, &bx, &fi, &fb);
  const double oi = log(ci / fi) / log(2.0), ob = log(cb / fb) / log(2.0);
  printf("  manufactured: interior error %.3g -> %.3g (order %.2f), boundary %.3g -> %.3g (order "
         "%.2f)\n",
         ci, fi, oi, cb, fb, ob);
  CHECK(oi >= 1.8, "interior order %g < 1.8", oi);
  CHECK(ob >= 1.8, "boundary order %g < 1.8", ob);
}

/* ---- the 1D slab ---- */

static void test_slab(coh_ctx *ctx) {
  const double sa = 0.1, ss = 1.0, L = 4.0, W = 36.0, C = C_GROENHUIS;
  const double kap = 1.0 / (3.0 * (sa + ss)), sig = sqrt(sa / kap);
  const coh_grid g = {25, 25, 81, W / 24, W / 24, L / 80};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n), *light = falloc(nf);
  homogeneous(n, sa, ss, kappa, mu);
  for (size_t m = 0; m < nf; m++)
    light[m] = 1.0f;
  CHECK(W * sig >= 20.0, "slab width %g is %g / sigma_tr", W, W * sig);
  CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C, COH_DIFFUSION_FRONT, light, b));
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C, 1, kappa, mu, &plan));
  if (plan) {
    coh_diffusion_report rep = solve(plan, b, phi, COH_DIFFUSION_PCG, 1e-9);
    CHECK(rep.converged, "slab: residual %g after %d", rep.residual, rep.cycles);
    /* -kappa phi'' + mu phi = 0; phi - 2 C kappa phi' = q at z = 0, phi + 2 C kappa phi' = 0 at
     * z = L: phi = A e^{-sig z} + B e^{sig z}. */
    const double fdr = (C - 1.0) / (C + 1.0), q = 4.0 / (1.0 - fdr), t = 2.0 * C * kap * sig;
    const double a11 = 1.0 + t, a12 = 1.0 - t, a21 = exp(-sig * L) * (1.0 - t),
                 a22 = exp(sig * L) * (1.0 + t), det = a11 * a22 - a12 * a21;
    const double A = q * a22 / det, B = -q * a21 / det;
    double worst = 0.0, peak = 0.0;
    for (int k = 0; k < g.nz; k++) {
      const double z = k * g.hz, exact = A * exp(-sig * z) + B * exp(sig * z);
      const double v =
          phi[(size_t)(g.nx / 2) + (size_t)g.nx * ((size_t)(g.ny / 2) + (size_t)g.ny * k)];
      worst = fmax(worst, fabs(v - exact));
      peak = fmax(peak, fabs(exact));
    }
    printf("  slab %dx%dx%d (%g/sigma wide): centre column max |phi - phi_1D| / max phi_1D = "
           "%.3g, %d PCG iterations\n",
           g.nx, g.ny, g.nz, W * sig, worst / peak, rep.cycles);
    CHECK(worst / peak <= 1e-3, "slab: relative error %g > 1e-3", worst / peak);
  }
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(light);
}

/* ---- the dipole of Jensen et al. 2001 ---- */

/* Exitance of a unit isotropic source at depth zr under a half-space with the extrapolated
 * boundary of the same C: (1/4pi) [zr (s dr + 1) e^{-s dr} / dr^3 + zv (s dv + 1) e^{-s dv} /
 * dv^3], zv = zr + 4 C D. (Jensen's R_d is this times the albedo, for unit incident flux.) */
static double dipole(double r, double zr, double D, double C, double s) {
  const double zv = zr + 4.0 * C * D, dr = sqrt(r * r + zr * zr), dv = sqrt(r * r + zv * zv);
  return (zr * (s * dr + 1.0) * exp(-s * dr) / (dr * dr * dr) +
          zv * (s * dv + 1.0) * exp(-s * dv) / (dv * dv * dv)) /
         (4.0 * M_PI);
}

/* The dipole solves the extrapolated-boundary problem, which matches the Robin condition only when
 * the fluence is nearly linear over the extrapolation distance 2 C D, i.e. for albedos near 1: at
 * albedo 0.95 the exact Robin total is already 5% below the dipole's, at 0.98 about 2%. The grid
 * needs no fine spacing for the far field and the total (h = 1 mm and 0.5 mm agree to 0.1%). */
static void test_dipole(coh_ctx *ctx) {
  const double sa = 0.02, ss = 0.98, C = C_GROENHUIS, h = 1.0;
  const double st = sa + ss, D = 1.0 / (3.0 * st), s = sqrt(sa / D), zr = 1.0 / st;
  const coh_grid g = {81, 81, 31, h, h, h}; /* 80 x 80 x 30 mm: the far field ends 8 mm inside */
  const size_t n = coh_grid_nodes(&g);
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n),
        *exitance = falloc((size_t)g.nx * g.ny);
  homogeneous(n, sa, ss, kappa, mu);
  const double cx = 0.5 * (g.nx - 1) * h, cy = 0.5 * (g.ny - 1) * h;
  CHECK_OK(coh_diffusion_rhs_point(&g, cx, cy, zr, 1.0, b));
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C, 1, kappa, mu, &plan));
  if (plan) {
    coh_diffusion_report rep = solve(plan, b, phi, COH_DIFFUSION_PCG, 1e-8);
    CHECK(rep.converged, "dipole: residual %g", rep.residual);
    CHECK_OK(coh_diffusion_face_outputs(ctx, &g, C, 1.0, COH_DIFFUSION_FRONT, phi, NULL, NULL,
                                        exitance));
    double worst = 0.0, total = 0.0;
    for (int j = 0; j < g.ny; j++)
      for (int i = 0; i < g.nx; i++)
        total += exitance[(size_t)i + (size_t)g.nx * j] * h * half(i, g.nx) * h * half(j, g.ny);
    const int i0 = (g.nx - 1) / 2, j0 = (g.ny - 1) / 2;
    int samples = 0;
    for (int i = i0; i < g.nx; i++) {
      const double r = (i - i0) * h;
      if (r < 3.0 / s || r > 8.0 / s) continue;
      const double J = exitance[(size_t)i + (size_t)g.nx * j0], R = dipole(r, zr, D, C, s);
      worst = fmax(worst, fabs(J - R) / R);
      samples++;
    }
    const double total_dipole = 0.5 * (exp(-s * zr) + exp(-s * (zr + 4.0 * C * D)));
    const double total_err = fabs(total - total_dipole) / total_dipole;
    printf("  dipole: far field r in [%.2f, %.2f] mm (%d nodes): worst |J - R_d| / R_d = %.3g; "
           "total exitance %.5f vs %.5f (%.3g)\n",
           3.0 / s, 8.0 / s, samples, worst, total, total_dipole, total_err);
    CHECK(samples >= 10, "only %d far-field samples", samples);
    CHECK(worst <= 0.10, "dipole far field: %g > 10%%", worst);
    CHECK(total_err <= 0.05, "dipole total: %g > 5%%", total_err);
  }
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(exitance);
}

/* ---- properties ---- */

static void random_material(const coh_grid *g, uint32_t seed, float *kappa, float *mu) {
  const size_t n = coh_grid_nodes(g);
  size_t p = 0;
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++, p++) {
        const size_t block = (size_t)(i / 4) + 64 * ((size_t)(j / 4) + 64 * (size_t)(k / 3));
        const double ss = 1.0 + 9.0 * test_uniform(seed, block),
                     sa = 0.01 + 0.2 * test_uniform(seed + 1, p);
        kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
        mu[p] = (float)sa;
      }
  (void)n;
}

/* R_d(x_i, x_o) for unit incident flux at front-face nodes: eq. 8.10 is the radiance output with
 * F_t = 1 and the point light map. */
static void test_reciprocity_linearity(coh_ctx *ctx) {
  const coh_grid g = {23, 19, 9, 0.3, 0.3, 0.2};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n);
  random_material(&g, 5, kappa, mu);
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &plan));
  const double pts[3][2] = {{1.2, 0.9}, {5.1, 3.9}, {3.3, 4.5}};
  float *light[3], *b = falloc(3 * n), *phi = falloc(3 * n), *rad[3];
  int ni[3], nj[3];
  for (int a = 0; a < 3; a++) {
    light[a] = falloc(nf);
    rad[a] = falloc(nf);
    CHECK_OK(coh_diffusion_light_point(&g, pts[a][0], pts[a][1], light[a], &ni[a], &nj[a]));
    CHECK_OK(
        coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light[a], b + a * n));
  }
  if (plan) {
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = COH_DIFFUSION_PCG;
    o.tol = 1e-9;
    coh_diffusion_report rep[3];
    CHECK_OK(coh_diffusion_plan_solve(plan, 3, b, phi, &o, rep)); /* a batch of three */
    for (int a = 0; a < 3; a++) {
      CHECK(rep[a].converged, "reciprocity solve %d: %g", a, rep[a].residual);
      CHECK_OK(coh_diffusion_face_outputs(ctx, &g, C_GROENHUIS, 1.0, COH_DIFFUSION_FRONT,
                                          phi + a * n, light[a], rad[a], NULL));
    }
    double worst = 0.0;
    for (int a = 0; a < 3; a++)
      for (int c = a + 1; c < 3; c++) {
        const double rac = rad[a][(size_t)ni[c] + (size_t)g.nx * nj[c]];
        const double rca = rad[c][(size_t)ni[a] + (size_t)g.nx * nj[a]];
        worst = fmax(worst, fabs(rac - rca) / fmax(fabs(rac), fabs(rca)));
      }
    printf("  reciprocity: worst |R_d(i,o) - R_d(o,i)| / R_d = %.3g (3 pairs)\n", worst);
    CHECK(worst <= 1e-5, "reciprocity %g", worst);

    /* Linearity in L_i: phi(0.7 L0 - 0.4 L1 + L2)... with the L_i >= 0 the API asks for, a
     * positive combination; and the batch equals one-by-one solves. */
    float *lc = falloc(nf), *bc = falloc(n), *pc = falloc(n), *p1 = falloc(n);
    for (size_t m = 0; m < nf; m++)
      lc[m] = 0.7f * light[0][m] + 0.4f * light[1][m] + 1.5f * light[2][m];
    CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, lc, bc));
    coh_diffusion_report r1 = solve(plan, bc, pc, COH_DIFFUSION_VCYCLE, 1e-9);
    CHECK(r1.converged, "linearity solve: %g", r1.residual);
    double diff = 0.0, norm = 0.0;
    for (size_t p = 0; p < n; p++) {
      const double want = 0.7 * phi[p] + 0.4 * phi[n + p] + 1.5 * phi[2 * n + p];
      diff += (pc[p] - want) * (pc[p] - want);
      norm += want * want;
    }
    printf("  linearity: |phi(sum a L) - sum a phi(L)| / |.| = %.3g\n", sqrt(diff / norm));
    CHECK(sqrt(diff / norm) <= 1e-6, "linearity %g", sqrt(diff / norm));
    coh_diffusion_report r2 = solve(plan, b + n, p1, COH_DIFFUSION_PCG, 1e-9);
    double bd = 0.0;
    for (size_t p = 0; p < n; p++)
      bd = fmax(bd, fabs(p1[p] - phi[n + p]) / fabs(phi[n + p]));
    CHECK(r2.converged && bd <= 1e-6, "batch vs single solve: %g", bd);
    free(lc);
    free(bc);
    free(pc);
    free(p1);
  }
  coh_diffusion_plan_destroy(&plan);
  for (int a = 0; a < 3; a++) {
    free(light[a]);
    free(rad[a]);
  }
  free(kappa);
  free(mu);
  free(b);
  free(phi);
}

/* Warm start: from the converged phi the solve needs no or few cycles, and fewer than cold. */
static void test_warm_start(coh_ctx *ctx) {
  const coh_grid g = {31, 27, 15, 0.2, 0.2, 0.2};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n), *light = falloc(nf);
  random_material(&g, 9, kappa, mu);
  CHECK_OK(coh_diffusion_light_spot(&g, 3.0, 2.6, 1.5, light));
  CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_BACK, light, b));
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &plan));
  if (plan) {
    coh_diffusion_report cold = solve(plan, b, phi, COH_DIFFUSION_VCYCLE, 1e-6);
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.warm_start = 1;
    coh_diffusion_report warm;
    CHECK_OK(coh_diffusion_plan_solve(plan, 1, b, phi, &o, &warm));
    printf("  warm start: cold %d cycles (%.3g), warm %d cycles (initial residual %.3g)\n",
           cold.cycles, cold.residual, warm.cycles, warm.residuals[0]);
    CHECK(cold.converged && warm.converged, "warm start did not converge");
    CHECK(warm.cycles <= 1 && warm.cycles < cold.cycles, "warm %d vs cold %d cycles", warm.cycles,
          cold.cycles);
    CHECK(warm.residuals[0] < 1e-4, "warm initial residual %g", warm.residuals[0]);
    /* The FMG start (which ends with an interpolation, before any finest-level smoothing) keeps
     * the V-cycles ahead of the cold start: after every number of cycles, a lower residual. */
    coh_diffusion_report fmg = solve(plan, b, phi, COH_DIFFUSION_FMG, 1e-6);
    printf("  FMG: residual %.3g after the start, %d V-cycles to %.3g\n", fmg.residuals[0],
           fmg.cycles, fmg.residual);
    int ahead = fmg.converged && fmg.cycles <= cold.cycles;
    for (int k = 0; ahead && k <= fmg.cycles; k++)
      ahead = fmg.residuals[k] < cold.residuals[k];
    CHECK(ahead, "FMG: start residual %g, %d cycles to %g (cold %d cycles to %g)", fmg.residuals[0],
          fmg.cycles, fmg.residual, cold.cycles, cold.residual);
    /* A material update in place solves exactly as a plan created with that material, and bad
     * material is refused by the update as by create. */
    float *kappa2 = falloc(n), *mu2 = falloc(n), *phi2 = falloc(n);
    random_material(&g, 10, kappa2, mu2);
    coh_diffusion_plan *fresh = NULL;
    CHECK_OK(coh_diffusion_plan_set_material(plan, kappa2, mu2));
    CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa2, mu2, &fresh));
    if (fresh) {
      coh_diffusion_report ru = solve(plan, b, phi, COH_DIFFUSION_PCG, 1e-6);
      coh_diffusion_report rf = solve(fresh, b, phi2, COH_DIFFUSION_PCG, 1e-6);
      CHECK(ru.converged && ru.cycles == rf.cycles && !memcmp(phi, phi2, n * sizeof *phi),
            "updated plan: %d cycles, fresh plan: %d cycles, phi %s", ru.cycles, rf.cycles,
            memcmp(phi, phi2, n * sizeof *phi) ? "differs" : "equal");
    }
    mu2[7] = -1.0f;
    CHECK_FAILS_WITH(coh_diffusion_plan_set_material(plan, kappa2, mu2), COH_ERROR_BAD_INPUT);
    coh_diffusion_plan_destroy(&fresh);
    free(kappa2);
    free(mu2);
    free(phi2);
  }
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(light);
}

/* Convergence on awkward grids: each case's levels, and PCG to 1e-6 with a bounded factor. */
typedef struct grid_case {
  const char *name;
  coh_grid g;
  int material; /* 0 random blocks, 1 inclusion 1:1000, 2 layers 1:1000, 3 checkerboard of 8^3
                 * blocks 1:1000, 4 random 8^3 blocks 1:1000 */
  double max_factor;
} grid_case;

static void contrast_material(const coh_grid *g, int kind, float *kappa, float *mu) {
  size_t p = 0;
  if (kind >= 3) { /* 8^3-node blocks with kappa exactly 1:1000 */
    for (int k = 0; k < g->nz; k++)
      for (int j = 0; j < g->ny; j++)
        for (int i = 0; i < g->nx; i++, p++) {
          const int bi = i / 8, bj = j / 8, bk = k / 8;
          const int low = kind == 3
                              ? (bi + bj + bk) % 2 == 1
                              : test_uniform(77, (size_t)bi + 64 * ((size_t)bj + 64 * bk)) < 0.5;
          const double sa = 0.05, k_high = 1.0 / (3.0 * (sa + 1.0));
          kappa[p] = (float)(low ? k_high / 1000.0 : k_high);
          mu[p] = (float)sa;
        }
    return;
  }
  for (int k = 0; k < g->nz; k++)
    for (int j = 0; j < g->ny; j++)
      for (int i = 0; i < g->nx; i++, p++) {
        const double dx = i - 0.5 * g->nx, dy = j - 0.55 * g->ny, dz = k - 0.4 * g->nz;
        const int inside = kind == 1 ? dx * dx + dy * dy + dz * dz < 0.06 * g->nx * g->nx
                                     : ((k * 6) / g->nz) % 2 == 1;
        const double ss = inside ? 1000.0 : 1.0, sa = 0.05;
        kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
        mu[p] = (float)sa;
      }
}

static void test_grids(coh_ctx *ctx) {
  const grid_case cases[] = {
      {"72x72x10 hz=0.1hx", {72, 72, 10, 1.0, 1.0, 0.1}, 0, 0.2},
      {"130x53x37", {130, 53, 37, 0.05, 0.05, 0.05}, 0, 0.2},
      {"97x61x33", {97, 61, 33, 0.05, 0.05, 0.05}, 0, 0.2},
      {"49^3 inclusion 1:1000", {49, 49, 49, 0.05, 0.05, 0.05}, 1, 0.3},
      {"49^3 layers 1:1000", {49, 49, 49, 0.05, 0.05, 0.05}, 2, 0.3},
      /* Isolated high-kappa blocks: near-null modes that only operator-dependent interpolation
       * represents on the coarse levels (trilinear P: factors 0.66 and 0.64). */
      {"32^3 checkerboard 1:1000", {32, 32, 32, 0.05, 0.05, 0.05}, 3, 0.3},
      {"40^3 random blocks 1:1000", {40, 40, 40, 0.05, 0.05, 0.05}, 4, 0.3},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    const coh_grid *g = &cases[c].g;
    const size_t n = coh_grid_nodes(g), nf = (size_t)g->nx * g->ny;
    float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n),
          *light = falloc(nf);
    if (cases[c].material == 0)
      random_material(g, 17 + (uint32_t)c, kappa, mu);
    else
      contrast_material(g, cases[c].material, kappa, mu);
    CHECK_OK(coh_diffusion_light_spot(g, 0.4 * (g->nx - 1) * g->hx, 0.5 * (g->ny - 1) * g->hy,
                                      0.25 * (g->nx - 1) * g->hx, light));
    CHECK_OK(coh_diffusion_rhs_light(ctx, g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b));
    coh_diffusion_plan *plan = NULL;
    CHECK_OK(coh_diffusion_plan_create(ctx, g, C_GROENHUIS, 1, kappa, mu, &plan));
    if (plan) {
      coh_diffusion_plan_info info;
      CHECK_OK(coh_diffusion_plan_get_info(plan, &info));
      coh_diffusion_report rep = solve(plan, b, phi, COH_DIFFUSION_PCG, 1e-6);
      printf("  %-24s %d levels (coarsest %dx%dx%d), PCG %2d iterations, factor %.3f, residual "
             "%.2g\n",
             cases[c].name, info.levels, info.dims[info.levels - 1][0],
             info.dims[info.levels - 1][1], info.dims[info.levels - 1][2], rep.cycles,
             rep.convergence_factor, rep.residual);
      CHECK(rep.converged, "%s: residual %g", cases[c].name, rep.residual);
      CHECK(rep.convergence_factor <= cases[c].max_factor, "%s: factor %g > %g", cases[c].name,
            rep.convergence_factor, cases[c].max_factor);
      /* PCG from the full-multigrid start (the default solver): the same answer, in no more
       * iterations than from zero on these grids */
      float *phi_fmg = falloc(n);
      coh_diffusion_report fmg = solve(plan, b, phi_fmg, COH_DIFFUSION_FMG_PCG, 1e-6);
      double diff = 0.0, norm = 0.0;
      for (size_t p = 0; p < n; p++) {
        diff += ((double)phi_fmg[p] - phi[p]) * ((double)phi_fmg[p] - phi[p]);
        norm += (double)phi[p] * phi[p];
      }
      printf("  %-24s FMG + PCG %2d iterations, factor %.3f, residual %.2g, "
             "|phi - phi_pcg| / |phi| = %.2g\n",
             cases[c].name, fmg.cycles, fmg.convergence_factor, fmg.residual, sqrt(diff / norm));
      CHECK(fmg.converged && fmg.cycles <= rep.cycles && sqrt(diff / norm) <= 1e-5,
            "%s: FMG + PCG %d iterations (PCG %d), residual %g, difference %g", cases[c].name,
            fmg.cycles, rep.cycles, fmg.residual, sqrt(diff / norm));
      free(phi_fmg);
      CHECK(info.dims[info.levels - 1][0] * info.dims[info.levels - 1][1] *
                    info.dims[info.levels - 1][2] <=
                256,
            "%s: coarsest level too large", cases[c].name);
      if (c == 0) /* the thin slab: z alone is halved first */
        CHECK(info.coarsened[1][2] && !info.coarsened[1][0] && !info.coarsened[1][1],
              "thin slab: level 1 coarsened %d%d%d", info.coarsened[1][0], info.coarsened[1][1],
              info.coarsened[1][2]);
    }
    coh_diffusion_plan_destroy(&plan);
    free(kappa);
    free(mu);
    free(b);
    free(phi);
    free(light);
  }
}

/* v rounded to float (through memory: the rounding must not be folded away). */
static double to_float(double v) {
  volatile float f = (float)v;
  return f;
}

/* The exported matrix against the discretisation of docs/diffusion-operator.md evaluated here in
 * double (dual-cell cross-sections, harmonic face kappa, Robin and absorption excess): the plan
 * computes the links in float, so each is within a few float roundings of the exact one; the
 * excess is computed in double and rounded once. On an anisotropic grid with a 1:1000 jump. */
static void test_stencil(coh_ctx *ctx) {
  const coh_grid g = {13, 9, 7, 0.3, 0.2, 0.1};
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  const size_t n = coh_grid_nodes(&g);
  float *kappa = falloc(n), *mu = falloc(n), *S = falloc(4 * n);
  for (size_t p = 0; p < n; p++) {
    const double ss = (p % (size_t)nx) > 6 ? 1000.0 : 1.0 + 4.0 * test_uniform(41, p),
                 sa = 0.01 + 0.2 * test_uniform(42, p);
    kappa[p] = (float)(1.0 / (3.0 * (sa + ss)));
    mu[p] = (float)sa;
  }
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &plan));
  if (plan) CHECK_OK(coh_diffusion_plan_get_stencil(plan, 0, S));
  double worst_link = 0.0, worst_excess = 0.0;
  /* the plan's float spacing and 1/(2C) */
  const double h[3] = {to_float(g.hx), to_float(g.hy), to_float(g.hz)},
               inv_2c = to_float(0.5 / C_GROENHUIS);
  size_t p = 0;
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, p++) {
        const int at[3] = {i, j, k}, len[3] = {nx, ny, nz};
        const size_t stride[3] = {1, (size_t)nx, (size_t)nx * ny};
        const double e[3] = {h[0] * half(i, nx), h[1] * half(j, ny), h[2] * half(k, nz)};
        const double area[3] = {e[1] * e[2], e[0] * e[2], e[0] * e[1]};
        double face = 0.0;
        for (int a = 0; a < 3; a++) {
          face += area[a] * ((at[a] == 0) + (at[a] == len[a] - 1));
          double want = 0.0;
          if (at[a] + 1 < len[a]) {
            const double k1 = kappa[p], k2 = kappa[p + stride[a]];
            want = area[a] / h[a] * 2.0 * k1 * k2 / (k1 + k2);
          }
          const double got = S[a * n + p];
          const double err = want == 0.0 ? fabs(got) : fabs(got - want) / want;
          if (!(err <= worst_link)) worst_link = err;
        }
        const double want = face * inv_2c + mu[p] * e[0] * e[1] * e[2];
        const double err = fabs(S[3 * n + p] - want) / want;
        if (!(err <= worst_excess)) worst_excess = err;
      }
  printf("  stencil 13x9x7: links within %.2g, excess within %.2g of the double formula\n",
         worst_link, worst_excess);
  /* A float link takes 6 roundings of 2^-24 (the factor's two, a b, a + b, the quotient, the
   * product): at most 3 float epsilons (2^-23); the excess one rounding of a double. */
  CHECK(worst_link <= 4.0 * 0x1p-23, "links: %g relative from the formula", worst_link);
  CHECK(worst_excess <= 0x1p-24 * 1.0001, "excess: %g relative from the formula", worst_excess);
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(S);
}

/* The memory target on the benchmark's size: at most 48 device bytes per unknown for one
 * channel, hierarchy and the double finest level included, for V-cycles (the plan as created) and
 * for PCG (which adds its search direction, one float vector, on first use). */
static void test_memory(coh_ctx *ctx) {
  const coh_grid g = {128, 128, 128, 1.0 / 128, 1.0 / 128, 1.0 / 128};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n), *light = falloc(nf);
  random_material(&g, 5, kappa, mu);
  for (size_t q = 0; q < nf; q++)
    light[q] = 1.0f;
  CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b));
  coh_diffusion_plan *plan = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &plan));
  if (plan) {
    coh_diffusion_plan_info v, pcg;
    CHECK_OK(coh_diffusion_plan_get_info(plan, &v));
    coh_diffusion_report rep;
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = COH_DIFFUSION_PCG;
    o.max_cycles = 1;
    CHECK_OK(coh_diffusion_plan_solve(plan, 1, b, phi, &o, &rep));
    CHECK_OK(coh_diffusion_plan_get_info(plan, &pcg));
    printf("  memory 128^3: %.2f device bytes per unknown (V-cycles), %.2f (PCG)\n",
           v.bytes_per_unknown, pcg.bytes_per_unknown);
    CHECK(v.bytes_per_unknown <= 48.0, "V-cycle plan: %.2f bytes per unknown > 48",
          v.bytes_per_unknown);
    CHECK(pcg.bytes_per_unknown <= 48.0, "PCG plan: %.2f bytes per unknown > 48",
          pcg.bytes_per_unknown);
    /* PCG's p: one padded float vector (pads are under 5% at this size). */
    const double p = pcg.bytes_per_unknown - v.bytes_per_unknown;
    CHECK(p >= 4.0 && p <= 4.2, "PCG added %.3f bytes per unknown, not one float vector", p);
  }
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(light);
}

/* OpenCL against cpu-ref on an odd-size heterogeneous RGB volume (on cpu-ref: against itself). */
static void test_backends_agree(coh_ctx *ctx) {
  const coh_grid g = {31, 23, 17, 0.1, 0.1, 0.1};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(3 * n), *mu = falloc(3 * n), *b = falloc(3 * n), *pd = falloc(3 * n),
        *pr = falloc(3 * n), *light = falloc(nf);
  for (int c = 0; c < 3; c++)
    random_material(&g, 40 + (uint32_t)c, kappa + c * n, mu + c * n);
  CHECK_OK(coh_diffusion_light_spot(&g, 1.5, 1.1, 0.8, light));
  for (int c = 0; c < 3; c++)
    CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b + c * n));
  coh_ctx *ref = NULL;
  coh_diffusion_plan *pdev = NULL, *pref = NULL;
  CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 3, kappa, mu, &pdev));
  if (ref) CHECK_OK(coh_diffusion_plan_create(ref, &g, C_GROENHUIS, 3, kappa, mu, &pref));
  if (pdev && pref) {
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = COH_DIFFUSION_PCG;
    coh_diffusion_report rd[3], rr[3];
    CHECK_OK(coh_diffusion_plan_solve(pdev, 1, b, pd, &o, rd));
    CHECK_OK(coh_diffusion_plan_solve(pref, 1, b, pr, &o, rr));
    double diff = 0.0, norm = 0.0;
    for (size_t p = 0; p < 3 * n; p++) {
      diff += ((double)pd[p] - pr[p]) * ((double)pd[p] - pr[p]);
      norm += (double)pr[p] * pr[p];
    }
    printf("  %s vs cpu-ref, %dx%dx%d RGB: |phi - phi_ref| / |phi_ref| = %.3g (residuals %.2g, "
           "%.2g, %.2g)\n",
           coh_ctx_device(ctx)->id, g.nx, g.ny, g.nz, sqrt(diff / norm), rd[0].residual,
           rd[1].residual, rd[2].residual);
    CHECK(sqrt(diff / norm) <= 1e-4, "back ends differ by %g", sqrt(diff / norm));
    for (int c = 0; c < 3; c++)
      CHECK(rd[c].converged && rr[c].converged, "channel %d did not converge", c);
  }
  coh_diffusion_plan_destroy(&pdev);
  coh_diffusion_plan_destroy(&pref);
  coh_ctx_destroy(&ref);
  free(kappa);
  free(mu);
  free(b);
  free(pd);
  free(pr);
  free(light);
}

/* The float-float plan (for devices without fp64, forced here) against the double one on the same
 * back end: both to 1e-10 on a heterogeneous odd-size grid, the same solution to float rounding,
 * the same convergence; the buffer form matches its host form; phi_double is refused. */
static void test_float_float(coh_ctx *ctx) {
  const coh_grid g = {29, 23, 19, 0.1, 0.1, 0.1};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *pd = falloc(n), *pf = falloc(n),
        *pb = falloc(n), *light = falloc(nf);
  random_material(&g, 77, kappa, mu);
  CHECK_OK(coh_diffusion_light_spot(&g, 1.2, 1.0, 0.7, light));
  CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b));
  coh_diffusion_plan *pdbl = NULL, *pff = NULL;
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  po.precision = COH_DIFFUSION_FLOAT_FLOAT;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &pdbl));
  CHECK_OK(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &pff));
  if (pdbl && pff) {
    coh_diffusion_plan_info id, iff;
    CHECK_OK(coh_diffusion_plan_get_info(pdbl, &id));
    CHECK_OK(coh_diffusion_plan_get_info(pff, &iff));
    CHECK(id.precision == COH_DIFFUSION_DOUBLE && iff.precision == COH_DIFFUSION_FLOAT_FLOAT,
          "precisions %d and %d", (int)id.precision, (int)iff.precision);
    CHECK(iff.device_bytes < id.device_bytes, "float-float plan %zu bytes, double %zu",
          iff.device_bytes, id.device_bytes);
    const coh_diffusion_solver solvers[2] = {COH_DIFFUSION_PCG, COH_DIFFUSION_VCYCLE};
    for (int s = 0; s < 2; s++) {
      coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
      o.solver = solvers[s];
      o.tol = 1e-10;
      coh_diffusion_report rd, rf;
      CHECK_OK(coh_diffusion_plan_solve(pdbl, 1, b, pd, &o, &rd));
      CHECK_OK(coh_diffusion_plan_solve(pff, 1, b, pf, &o, &rf));
      double diff = 0.0, peak = 0.0;
      for (size_t p = 0; p < n; p++) {
        diff = fmax(diff, fabs((double)pf[p] - pd[p]));
        peak = fmax(peak, fabs((double)pd[p]));
      }
      printf("  float-float %s: %d cycles to %.2g (factor %.3f), double %d to %.2g (%.3f); "
             "|phi_ff - phi_d|_inf / |phi_d|_inf = %.2g\n",
             s ? "V-cycle" : "PCG", rf.cycles, rf.residual, rf.convergence_factor, rd.cycles,
             rd.residual, rd.convergence_factor, diff / peak);
      CHECK(rd.converged && rf.converged, "to 1e-10: double %g, float-float %g", rd.residual,
            rf.residual);
      CHECK(diff <= 4.0 * FLT_EPSILON * peak, "float-float vs double phi: %g of the peak",
            diff / peak);
      CHECK(rf.cycles <= rd.cycles + 1, "float-float took %d cycles, double %d", rf.cycles,
            rd.cycles);
    }
    /* Far from 1 (b scaled by 1e-24 and 1e20: float-float sums of squares would leave the float
     * range) the host form solves b rescaled by a power of two: the same phi, scaled. */
    {
      const double scales[2] = {1e-24, 1e20};
      float *bs = falloc(n), *ps = falloc(n);
      for (int k = 0; k < 2 && bs && ps; k++) {
        for (size_t p = 0; p < n; p++)
          bs[p] = (float)(b[p] * scales[k]);
        coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
        o.tol = 1e-8;
        coh_diffusion_report rs, rd;
        CHECK_OK(coh_diffusion_plan_solve(pff, 1, bs, ps, &o, &rs));
        CHECK_OK(coh_diffusion_plan_solve(pdbl, 1, b, pd, &o, &rd));
        double diff = 0.0, peak = 0.0;
        for (size_t p = 0; p < n; p++) {
          diff = fmax(diff, fabs((double)ps[p] / scales[k] - pd[p]));
          peak = fmax(peak, fabs((double)pd[p]));
        }
        printf("  float-float, b x %g: %d cycles to %.2g, |phi/s - phi_1| / |phi_1| = %.2g\n",
               scales[k], rs.cycles, rs.residual, diff / peak);
        CHECK(rs.converged && rs.cycles == rd.cycles && diff <= 1e-6 * peak,
              "float-float with b x %g: converged %d in %d cycles (unscaled %d), error %g",
              scales[k], rs.converged, rs.cycles, rd.cycles, diff / peak);
      }
      free(bs);
      free(ps);
    }
    /* The buffer form of the float-float plan: the host form's answer. */
    coh_buffer *bb = NULL, *bphi = NULL;
    CHECK_OK(coh_buffer_create(ctx, n * sizeof(float), &bb));
    CHECK_OK(coh_buffer_create(ctx, n * sizeof(double), &bphi));
    if (bb && bphi) {
      CHECK_OK(coh_buffer_write(ctx, bb, 0, n * sizeof(float), b));
      coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
      o.solver = COH_DIFFUSION_VCYCLE; /* pf is the V-cycle's */
      o.tol = 1e-10;
      coh_diffusion_report rep;
      CHECK_OK(coh_diffusion_plan_solve_buffers(pff, 0, bb, bphi, &o, &rep));
      CHECK_OK(coh_buffer_read(ctx, bphi, 0, n * sizeof(float), pb));
      CHECK(rep.converged && !memcmp(pb, pf, n * sizeof *pb),
            "float-float buffer form differs from the host form");
      o.phi_double = 1;
      CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(pff, 0, bb, bphi, &o, &rep),
                       COH_ERROR_UNSUPPORTED);
      /* it rescales b on the device too: b x 1e-24 and x 1e20 give phi scaled alike (the
       * review's probe: 2^59 broke PCG down and 2^-48 "converged" at residual 0 before) */
      o.phi_double = 0;
      float *far = falloc(n), *back = falloc(n);
      const double scales[2] = {1e-24, 1e20};
      for (int k = 0; k < 2 && far && back; k++) {
        for (size_t p = 0; p < n; p++)
          far[p] = (float)(b[p] * scales[k]);
        CHECK_OK(coh_buffer_write(ctx, bb, 0, n * sizeof(float), far));
        CHECK_OK(coh_diffusion_plan_solve_buffers(pff, 0, bb, bphi, &o, &rep));
        CHECK_OK(coh_buffer_read(ctx, bphi, 0, n * sizeof(float), back));
        double diff = 0.0, peak = 0.0;
        for (size_t p = 0; p < n; p++) {
          diff = fmax(diff, fabs((double)back[p] / scales[k] - pf[p]));
          peak = fmax(peak, fabs((double)pf[p]));
        }
        CHECK(rep.converged && diff <= 1e-6 * peak,
              "float-float buffer form, b x %g: converged %d, error %g", scales[k], rep.converged,
              diff / peak);
      }
      if (far) {
        far[3] = INFINITY;
        CHECK_OK(coh_buffer_write(ctx, bb, 0, n * sizeof(float), far));
        CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(pff, 0, bb, bphi, &o, &rep),
                         COH_ERROR_BAD_INPUT);
      }
      free(far);
      free(back);
    }
    coh_buffer_destroy(&bb);
    coh_buffer_destroy(&bphi);
  }
  po.precision = (coh_diffusion_precision)7;
  coh_diffusion_plan *bad = NULL;
  CHECK_FAILS_WITH(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &bad),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_diffusion_plan_destroy(&pdbl);
  coh_diffusion_plan_destroy(&pff);
  free(kappa);
  free(mu);
  free(b);
  free(pd);
  free(pf);
  free(pb);
  free(light);
}

/* Batched right-hand sides (one kernel launch for several): the same phi bit for bit and the same
 * cycles as solving them one at a time, on every solver and both precisions; a zero b in the
 * batch gives phi = 0 in zero cycles; each right-hand side stops at its own convergence. */
static void test_batch(coh_ctx *ctx) {
  const coh_grid g = {23, 19, 13, 0.12, 0.12, 0.12};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  enum { COUNT = 5 };
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(COUNT * n), *p1 = falloc(COUNT * n),
        *pb = falloc(COUNT * n), *light = falloc(nf);
  random_material(&g, 91, kappa, mu);
  /* spots of growing radius (different convergence), one zero right-hand side, a point source */
  for (int r = 0; r < COUNT; r++) {
    if (r == 2) continue;
    CHECK_OK(coh_diffusion_light_spot(&g, 1.3, 1.1, 0.3 + 0.3 * r, light));
    CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b + r * n));
  }
  CHECK_OK(coh_diffusion_rhs_point(&g, 1.0, 1.0, 0.7, 1.0, b + 4 * n));
  const coh_diffusion_precision precisions[2] = {COH_DIFFUSION_DOUBLE, COH_DIFFUSION_FLOAT_FLOAT};
  for (int w = 0; w < 2; w++) {
    coh_diffusion_plan *single = NULL, *batched = NULL;
    coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
    po.precision = precisions[w];
    CHECK_OK(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &single));
    po.batch = 3; /* batches of 3 and 2 */
    CHECK_OK(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &batched));
    if (!single || !batched) {
      coh_diffusion_plan_destroy(&single);
      coh_diffusion_plan_destroy(&batched);
      continue;
    }
    coh_diffusion_plan_info info;
    CHECK_OK(coh_diffusion_plan_get_info(batched, &info));
    CHECK(info.batch == 3, "batch %d", info.batch);
    const coh_diffusion_solver solvers[4] = {COH_DIFFUSION_PCG, COH_DIFFUSION_VCYCLE,
                                             COH_DIFFUSION_FMG, COH_DIFFUSION_FMG_PCG};
    for (int s = 0; s < 4; s++) {
      coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
      o.solver = solvers[s];
      o.tol = 1e-8;
      coh_diffusion_report r1[COUNT], rb[COUNT];
      CHECK_OK(coh_diffusion_plan_solve(single, COUNT, b, p1, &o, r1));
      CHECK_OK(coh_diffusion_plan_solve(batched, COUNT, b, pb, &o, rb));
      int same = !memcmp(p1, pb, COUNT * n * sizeof *p1), cycles_same = 1, spread = 0;
      for (int r = 0; r < COUNT; r++) {
        cycles_same &=
            r1[r].cycles == rb[r].cycles && r1[r].residual == rb[r].residual && rb[r].converged;
        spread |= rb[r].cycles != rb[0].cycles && r != 2;
      }
      printf("  batch of 3 (%s, %s): cycles", w ? "float-float" : "double",
             s == 0   ? "PCG"
             : s == 1 ? "V-cycle"
             : s == 2 ? "FMG"
                      : "FMG + PCG");
      for (int r = 0; r < COUNT; r++)
        printf(" %d", rb[r].cycles);
      printf(", phi %s the single solves'\n", same ? "equals" : "DIFFERS FROM");
      CHECK(same, "batched phi differs from single solves (%s, solver %d)",
            w ? "float-float" : "double", s);
      CHECK(cycles_same, "batched cycles or residuals differ (%s, solver %d)",
            w ? "float-float" : "double", s);
      CHECK(rb[2].cycles == 0 && rb[2].converged && pb[2 * n + 7] == 0.0f,
            "zero b in a batch: %d cycles", rb[2].cycles);
      /* the V-cycles of these right-hand sides converge after 7 and 8 cycles: the 7 stop while
       * the others go on (PCG and FMG happen to take the same count for all) */
      CHECK(spread || s != 1,
            "every right-hand side took %d cycles: the test does not show each "
            "stopping on its own",
            rb[0].cycles);
    }
    /* the buffer form of the batch: the host form's phi and cycles, on the device's buffers */
    {
      coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
      o.tol = 1e-8;
      coh_diffusion_report rh[COUNT], rbuf[COUNT];
      CHECK_OK(coh_diffusion_plan_solve(batched, COUNT, b, pb, &o, rh));
      coh_buffer *bb = NULL, *bphi = NULL;
      float *back = falloc(COUNT * n);
      CHECK_OK(coh_buffer_create(ctx, COUNT * n * sizeof(float), &bb));
      CHECK_OK(coh_buffer_create(ctx, COUNT * n * sizeof(float), &bphi));
      if (bb && bphi && back) {
        CHECK_OK(coh_buffer_write(ctx, bb, 0, COUNT * n * sizeof(float), b));
        CHECK_OK(coh_diffusion_plan_solve_buffers_many(batched, 0, COUNT, bb, bphi, &o, rbuf));
        CHECK_OK(coh_buffer_read(ctx, bphi, 0, COUNT * n * sizeof(float), back));
        int same_cycles = 1;
        for (int r = 0; r < COUNT; r++)
          same_cycles &= rh[r].cycles == rbuf[r].cycles && rbuf[r].converged;
        CHECK(same_cycles && !memcmp(back, pb, COUNT * n * sizeof *back),
              "buffer form of the batch differs from the host form (%s)",
              w ? "float-float" : "double");
        CHECK_FAILS_WITH(
            coh_diffusion_plan_solve_buffers_many(batched, 0, COUNT + 1, bb, bphi, &o, rbuf),
            COH_ERROR_INVALID_ARGUMENT); /* the buffers hold COUNT volumes */
        /* the list form (each right-hand side in buffers of its own): the same phi */
        coh_buffer *lb[COUNT] = {NULL}, *lp[COUNT] = {NULL};
        int made = 1;
        for (int r = 0; r < COUNT; r++) {
          made &= coh_buffer_create(ctx, n * sizeof(float), &lb[r]) == COH_SUCCESS &&
                  coh_buffer_create(ctx, n * sizeof(float), &lp[r]) == COH_SUCCESS &&
                  coh_buffer_write(ctx, lb[r], 0, n * sizeof(float), b + r * n) == COH_SUCCESS;
        }
        CHECK(made, "list form: could not create its buffers");
        if (made) {
          CHECK_OK(coh_diffusion_plan_solve_buffer_list(batched, 0, COUNT, lb, lp, &o, rbuf));
          int same = 1;
          for (int r = 0; r < COUNT; r++) {
            CHECK_OK(coh_buffer_read(ctx, lp[r], 0, n * sizeof(float), back + r * n));
            same &= rbuf[r].cycles == rh[r].cycles;
          }
          CHECK(same && !memcmp(back, pb, COUNT * n * sizeof *back),
                "list form of the batch differs from the host form");
          if (w == 0) { /* the inverse problem's use: double iterates, warm (batches 3 + 2) */
            coh_buffer *ld[COUNT] = {NULL};
            int ok = 1;
            for (int r = 0; r < COUNT; r++)
              ok &= coh_buffer_create(ctx, n * sizeof(double), &ld[r]) == COH_SUCCESS;
            if (ok) {
              coh_diffusion_solve_options od = o;
              od.phi_double = 1;
              CHECK_OK(coh_diffusion_plan_solve_buffer_list(batched, 0, COUNT, lb, ld, &od, rbuf));
              od.warm_start = 1;
              CHECK_OK(coh_diffusion_plan_solve_buffer_list(batched, 0, COUNT, lb, ld, &od, rbuf));
              int warm = 1;
              for (int r = 0; r < COUNT; r++)
                warm &= rbuf[r].cycles == 0 && rbuf[r].converged;
              CHECK(warm, "list form, double iterates: the warm restart took cycles");
            }
            for (int r = 0; r < COUNT; r++)
              coh_buffer_destroy(&ld[r]);
          }
          coh_buffer *dup[COUNT];
          for (int r = 0; r < COUNT; r++)
            dup[r] = lp[0]; /* one phi for all: refused */
          CHECK_FAILS_WITH(
              coh_diffusion_plan_solve_buffer_list(batched, 0, COUNT, lb, dup, &o, rbuf),
              COH_ERROR_INVALID_ARGUMENT);
        }
        for (int r = 0; r < COUNT; r++) {
          coh_buffer_destroy(&lb[r]);
          coh_buffer_destroy(&lp[r]);
        }
        /* doubles out (the unrounded iterates), a double plan only */
        coh_buffer *dphi = NULL;
        double *pd = calloc(COUNT * n, sizeof *pd);
        CHECK_OK(coh_buffer_create(ctx, COUNT * n * sizeof(double), &dphi));
        o.phi_double = 1;
        if (w == 0 && dphi && pd) {
          CHECK_OK(coh_diffusion_plan_solve_buffers_many(batched, 0, COUNT, bb, dphi, &o, rbuf));
          CHECK_OK(coh_buffer_read(ctx, dphi, 0, COUNT * n * sizeof(double), pd));
          int rounded = 1;
          for (size_t q = 0; q < COUNT * n; q++)
            rounded &= (float)pd[q] == pb[q];
          CHECK(rounded, "the batch's double iterates do not round to the float phi");
        } else if (dphi) {
          CHECK_FAILS_WITH(
              coh_diffusion_plan_solve_buffers_many(batched, 0, COUNT, bb, dphi, &o, rbuf),
              COH_ERROR_UNSUPPORTED);
        }
        coh_buffer_destroy(&dphi);
        free(pd);
      }
      coh_buffer_destroy(&bb);
      coh_buffer_destroy(&bphi);
      free(back);
    }
    /* warm start from the batched solution: no cycles */
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.tol = 1e-8;
    o.warm_start = 1;
    coh_diffusion_report rw[COUNT];
    CHECK_OK(coh_diffusion_plan_solve(batched, COUNT, b, pb, &o, rw));
    int warm_ok = 1;
    for (int r = 0; r < COUNT; r++)
      warm_ok &= rw[r].cycles <= 1 && rw[r].converged;
    CHECK(warm_ok, "batched warm start took cycles");
    coh_diffusion_plan_destroy(&single);
    coh_diffusion_plan_destroy(&batched);
  }
  coh_diffusion_plan_options po = coh_diffusion_plan_defaults();
  coh_diffusion_plan *bad = NULL;
  po.batch = 0;
  CHECK_FAILS_WITH(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &bad),
                   COH_ERROR_INVALID_ARGUMENT);
  po.batch = 65;
  CHECK_FAILS_WITH(coh_diffusion_plan_create_with(ctx, &g, C_GROENHUIS, 1, kappa, mu, &po, &bad),
                   COH_ERROR_INVALID_ARGUMENT);
  free(kappa);
  free(mu);
  free(b);
  free(p1);
  free(pb);
  free(light);
}

/* The buffer form: the same solution as the host form, warm start, refusals. */
static void test_buffers(coh_ctx *ctx) {
  const coh_grid g = {27, 21, 11, 0.2, 0.2, 0.2};
  const size_t n = coh_grid_nodes(&g), nf = (size_t)g.nx * g.ny;
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n), *pb = falloc(n),
        *light = falloc(nf);
  random_material(&g, 77, kappa, mu);
  CHECK_OK(coh_diffusion_light_spot(&g, 2.6, 2.0, 1.2, light));
  CHECK_OK(coh_diffusion_rhs_light(ctx, &g, C_GROENHUIS, COH_DIFFUSION_FRONT, light, b));
  coh_diffusion_plan *plan = NULL;
  coh_buffer *bb = NULL, *bphi = NULL, *small = NULL;
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, C_GROENHUIS, 1, kappa, mu, &plan));
  CHECK_OK(coh_buffer_create(ctx, n * sizeof(float), &bb));
  CHECK_OK(coh_buffer_create(ctx, n * sizeof(float), &bphi));
  CHECK_OK(coh_buffer_create(ctx, (n - 1) * sizeof(float), &small));
  if (plan && bb && bphi && small) {
    coh_diffusion_report host_rep =
                             solve(plan, b, phi, coh_diffusion_solve_defaults().solver, 1e-8),
                         rep;
    CHECK_OK(coh_buffer_write(ctx, bb, 0, n * sizeof(float), b));
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.tol = 1e-8;
    CHECK_OK(coh_diffusion_plan_solve_buffers(plan, 0, bb, bphi, &o, &rep));
    CHECK_OK(coh_buffer_read(ctx, bphi, 0, n * sizeof(float), pb));
    double worst = 0.0;
    for (size_t p = 0; p < n; p++)
      worst = fmax(worst, fabs((double)pb[p] - phi[p]) / fabs(phi[p]));
    printf("  buffer form: %d iterations (host form %d), |phi - phi_host| / phi <= %.3g\n",
           rep.cycles, host_rep.cycles, worst);
    CHECK(rep.converged && rep.cycles == host_rep.cycles && worst <= 1e-6, "buffer form: %g",
          worst);
    o.warm_start = 1;
    CHECK_OK(coh_diffusion_plan_solve_buffers(plan, 0, bb, bphi, &o, &rep));
    CHECK(rep.cycles <= 1 && rep.converged, "buffer warm start took %d cycles", rep.cycles);
    CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(plan, 0, bb, small, &o, &rep),
                     COH_ERROR_INVALID_ARGUMENT);
    CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(plan, 1, bb, bphi, &o, &rep),
                     COH_ERROR_INVALID_ARGUMENT);
    CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(plan, 0, bb, bb, &o, &rep),
                     COH_ERROR_INVALID_ARGUMENT);
    /* A double phi is the unrounded iterate: to 1e-12, and a float phi needs only its rounding;
     * warm starts from it resume exactly where it stopped. */
    coh_buffer *dphi = NULL;
    double *pd = calloc(n, sizeof *pd);
    CHECK_OK(coh_buffer_create(ctx, n * sizeof(double), &dphi));
    o.warm_start = 0;
    o.phi_double = 1;
    o.tol = 1e-12;
    CHECK_OK(coh_diffusion_plan_solve_buffers(plan, 0, bb, dphi, &o, &rep));
    CHECK(rep.converged, "double phi: residual %g after %d iterations", rep.residual, rep.cycles);
    CHECK_OK(coh_buffer_read(ctx, dphi, 0, n * sizeof(double), pd));
    worst = 0.0;
    for (size_t p = 0; p < n; p++)
      worst = fmax(worst, fabs(pd[p] - phi[p]) / fabs(phi[p]));
    CHECK(worst <= 1e-6, "double phi vs float phi: %g", worst);
    o.warm_start = 1;
    CHECK_OK(coh_diffusion_plan_solve_buffers(plan, 0, bb, dphi, &o, &rep));
    CHECK(rep.cycles == 0 && rep.residual <= 1e-12, "double warm start: %d cycles, residual %g",
          rep.cycles, rep.residual);
    printf("  double phi: to %.2g, warm restart %d cycles\n", rep.residual, rep.cycles);
    CHECK_FAILS_WITH(coh_diffusion_plan_solve_buffers(plan, 0, bb, bphi, &o, &rep),
                     COH_ERROR_INVALID_ARGUMENT); /* a float-sized buffer */
    CHECK_FAILS_WITH(coh_diffusion_plan_solve(plan, 1, b, phi, &o, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    coh_buffer_destroy(&dphi);
    free(pd);
  }
  coh_buffer_destroy(&bb);
  coh_buffer_destroy(&bphi);
  coh_buffer_destroy(&small);
  coh_diffusion_plan_destroy(&plan);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
  free(pb);
  free(light);
}

static void test_bad_input(coh_ctx *ctx) {
  const coh_grid g = {6, 5, 4, 0.5, 0.5, 0.5};
  const size_t n = coh_grid_nodes(&g);
  float *kappa = falloc(n), *mu = falloc(n), *b = falloc(n), *phi = falloc(n);
  homogeneous(n, 0.1, 1.0, kappa, mu);
  coh_diffusion_plan *plan = NULL;
  kappa[7] = 0.0f;
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &g, 2.6, 1, kappa, mu, &plan),
                   COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "kappa") && strstr(coh_last_error(), "(1,1,0)"),
        "'%s' should name kappa at (1,1,0)", coh_last_error());
  CHECK(plan == NULL, "a failed create leaves *plan NULL");
  kappa[7] = NAN;
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &g, 2.6, 1, kappa, mu, &plan),
                   COH_ERROR_BAD_INPUT);
  kappa[7] = 0.3f;
  mu[n - 1] = -1.0f;
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &g, 2.6, 1, kappa, mu, &plan),
                   COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "mu") != NULL, "'%s' should name mu", coh_last_error());
  mu[n - 1] = 0.1f;
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &g, 2.6, 2, kappa, mu, &plan),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &g, -1.0, 1, kappa, mu, &plan),
                   COH_ERROR_INVALID_ARGUMENT);
  coh_grid flat = g;
  flat.nz = 1;
  CHECK_FAILS_WITH(coh_diffusion_plan_create(ctx, &flat, 2.6, 1, kappa, mu, &plan),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_OK(coh_diffusion_plan_create(ctx, &g, 2.6, 1, kappa, mu, &plan));
  if (plan) {
    coh_diffusion_solve_options o = coh_diffusion_solve_defaults();
    o.solver = COH_DIFFUSION_PCG;
    o.pre_smooth = 1;
    o.post_smooth = 2;
    CHECK_FAILS_WITH(coh_diffusion_plan_solve(plan, 1, b, phi, &o, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    o = coh_diffusion_solve_defaults();
    o.tol = 1.5;
    CHECK_FAILS_WITH(coh_diffusion_plan_solve(plan, 1, b, phi, &o, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    o.tol = 1e-6;
    o.max_cycles = 0;
    CHECK_FAILS_WITH(coh_diffusion_plan_solve(plan, 1, b, phi, &o, NULL),
                     COH_ERROR_INVALID_ARGUMENT);
    b[3] = INFINITY;
    CHECK_FAILS_WITH(coh_diffusion_plan_solve(plan, 1, b, phi, NULL, NULL), COH_ERROR_BAD_INPUT);
    b[3] = 0.0f;
    /* b = 0 gives phi = 0 exactly, in zero cycles. */
    phi[2] = 5.0f;
    coh_diffusion_report rep;
    CHECK_OK(coh_diffusion_plan_solve(plan, 1, b, phi, NULL, &rep));
    CHECK(phi[2] == 0.0f && rep.cycles == 0 && rep.converged, "b = 0");
  }
  CHECK_FAILS_WITH(coh_diffusion_rhs_point(&g, 10.0, 0.5, 0.5, 1.0, b), COH_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(coh_last_error(), "outside") != NULL, "'%s'", coh_last_error());
  CHECK_FAILS_WITH(coh_diffusion_light_spot(&g, -1.0, 0.5, 0.5, b), COH_ERROR_INVALID_ARGUMENT);
  float *light = falloc((size_t)g.nx * g.ny);
  light[4] = -1.0f;
  CHECK_FAILS_WITH(coh_diffusion_rhs_light(ctx, &g, 2.6, COH_DIFFUSION_FRONT, light, b),
                   COH_ERROR_BAD_INPUT);
  free(light);
  coh_diffusion_plan_destroy(&plan);
  coh_diffusion_plan_destroy(&plan); /* NULL again: accepted */
  coh_diffusion_plan_destroy(NULL);
  free(kappa);
  free(mu);
  free(b);
  free(phi);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_solver", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_solver");
  if (!coh_ctx_device(ctx)->fp64) {
    coh_ctx_destroy(&ctx);
    return check_skip("test_solver", "the device has no fp64, which the solver needs");
  }
  printf("device: %s (%s)\n", coh_ctx_device(ctx)->name, coh_ctx_device(ctx)->id);
  test_manufactured(ctx);
  test_slab(ctx);
  test_dipole(ctx);
  test_reciprocity_linearity(ctx);
  test_warm_start(ctx);
  test_grids(ctx);
  test_stencil(ctx);
  test_memory(ctx);
  test_backends_agree(ctx);
  test_buffers(ctx);
  test_float_float(ctx);
  test_batch(ctx);
  test_bad_input(ctx);
  coh_ctx_destroy(&ctx);
  return check_finish("test_solver");
}
