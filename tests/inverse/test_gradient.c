/* The adjoint gradient of the inverse-diffusion objective against central finite differences on
 * random directions (the exact gradient of the discrete objective, so they must agree to the
 * differencing error), the homogeneous objective likewise, store vs recompute modes, and the
 * OpenCL path against cpu-ref. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/inverse.h"
#include "test_random.h"

static const double C_TEST = 2.6;

typedef struct setup {
  coh_grid g;
  size_t n, nf;
  int M;
  float *light, *radiance, *mask;
  double *x; /* the point of the check: the truth perturbed */
} setup;

/* A random heterogeneous truth, measurements under 2 x 2 region lights, and a perturbed x. */
static void make_setup(coh_ctx *ctx, coh_diffusion_face lit, setup *s) {
  s->g = (coh_grid){9, 8, 5, 0.3, 0.3, 0.25};
  s->n = coh_grid_nodes(&s->g);
  s->nf = (size_t)s->g.nx * s->g.ny;
  s->M = 4;
  float *sa = calloc(s->n, sizeof *sa), *ss = calloc(s->n, sizeof *ss);
  float *kappa = calloc(s->n, sizeof *kappa), *mu = calloc(s->n, sizeof *mu);
  s->light = calloc((size_t)s->M * s->nf, sizeof *s->light);
  s->radiance = calloc((size_t)s->M * s->nf, sizeof *s->radiance);
  s->mask = calloc((size_t)s->M * s->nf, sizeof *s->mask);
  s->x = calloc(2 * s->n, sizeof *s->x);
  test_fill(sa, s->n, 1, 0.02, 0.2);
  test_fill(ss, s->n, 2, 0.5, 3.0);
  double *xt = calloc(2 * s->n, sizeof *xt);
  coh_inverse_parameters(s->n, sa, ss, xt);
  coh_inverse_material(s->n, xt, kappa, mu);
  CHECK_OK(coh_inverse_region_lights(&s->g, 2, s->light));
  CHECK_OK(
      coh_inverse_render(ctx, &s->g, C_TEST, 1.0, lit, kappa, mu, s->M, s->light, s->radiance));
  for (size_t q = 0; q < (size_t)s->M * s->nf; q++) /* front-lit: directly lit pixels masked */
    s->mask[q] = lit == COH_DIFFUSION_FRONT && s->light[q] > 0.0f ? 0.0f : 1.0f;
  for (size_t q = 0; q < 2 * s->n; q++)
    s->x[q] = xt[q] + 0.4 * (test_uniform(3, q) - 0.5);
  free(sa);
  free(ss);
  free(kappa);
  free(mu);
  free(xt);
}

static void free_setup(setup *s) {
  free(s->light);
  free(s->radiance);
  free(s->mask);
  free(s->x);
}

static coh_inverse_problem *make_problem(coh_ctx *ctx, const setup *s, coh_diffusion_face lit,
                                         int store) {
  const coh_inverse_data d = {s->g, C_TEST, lit, s->M, s->light, s->radiance, s->mask};
  coh_inverse_options o = coh_inverse_defaults();
  o.tol = 1e-12;
  o.lambda = 1e-3; /* large enough that the regulariser's gradient counts in the check */
  o.store_fields = store;
  coh_inverse_problem *p = NULL;
  CHECK_OK(coh_inverse_problem_create(ctx, &d, &o, &p));
  return p;
}

/* Central differences of f along v against grad . v; returns the worst relative disagreement. */
static double fd_check(coh_objective_fn fn, void *p, const double *x, const double *grad, size_t n,
                       int directions, double delta, const char *what) {
  double *v = calloc(n, sizeof *v), *xp = calloc(n, sizeof *xp);
  double worst = 0.0;
  for (int d = 0; d < directions; d++) {
    double norm = 0.0, gv = 0.0;
    for (size_t q = 0; q < n; q++) {
      v[q] = test_uniform(100 + d, q) - 0.5;
      norm += v[q] * v[q];
    }
    norm = sqrt(norm);
    for (size_t q = 0; q < n; q++) {
      v[q] /= norm;
      gv += grad[q] * v[q];
    }
    double fp = 0.0, fm = 0.0;
    for (size_t q = 0; q < n; q++)
      xp[q] = x[q] + delta * v[q];
    CHECK_OK(fn(p, xp, &fp, NULL));
    for (size_t q = 0; q < n; q++)
      xp[q] = x[q] - delta * v[q];
    CHECK_OK(fn(p, xp, &fm, NULL));
    const double fd = (fp - fm) / (2.0 * delta), rel = fabs(fd - gv) / fabs(gv);
    printf("  %s direction %d: grad.v %.9e, central difference %.9e, relative %.2e\n", what, d, gv,
           fd, rel);
    worst = fmax(worst, rel);
  }
  free(v);
  free(xp);
  return worst;
}

static int on_cpu_ref(coh_ctx *ctx) { return coh_ctx_backend(ctx) == COH_BACKEND_CPU_REF; }

static void test_fd(coh_ctx *ctx, coh_diffusion_face lit) {
  setup s;
  make_setup(ctx, lit, &s);
  coh_inverse_problem *p = make_problem(ctx, &s, lit, 1);
  const double limit = on_cpu_ref(ctx) ? 1e-3 : 1e-2;
  const char *name = lit == COH_DIFFUSION_FRONT ? "front-lit" : "back-lit";
  if (p) {
    const size_t n = coh_inverse_parameter_count(p);
    double *grad = calloc(n, sizeof *grad), f = 0.0;
    CHECK_OK(coh_inverse_objective(p, s.x, &f, grad));
    printf("%s: f = %.6e at the perturbed point\n", name, f);
    CHECK(f > 0.0 && isfinite(f), "f = %g", f);
    /* delta along a unit direction over 2 * 360 parameters moves each by ~0.004: small enough
     * that the O(delta^2) error is ~2e-5, large enough against kappa's float rounding (6e-8). */
    const double worst = fd_check(coh_inverse_objective, p, s.x, grad, n, 3, 0.1, name);
    CHECK(worst <= limit, "%s: adjoint gradient vs central differences %.3g > %.g", name, worst,
          limit);

    /* The homogeneous objective (2 unknowns) is the same objective with tied parameters. */
    double x2[2] = {log(0.05), log(1.5)}, g2[2];
    CHECK_OK(coh_inverse_objective_homogeneous(p, x2, &f, g2));
    const double w2 = fd_check(coh_inverse_objective_homogeneous, p, x2, g2, 2, 2, 1e-4, "homog.");
    CHECK(w2 <= limit, "%s: homogeneous gradient vs central differences %.3g", name, w2);

    /* Recomputing the fields instead of storing them gives the same gradient (the solves differ
     * only in their warm starts). */
    coh_inverse_problem *r = make_problem(ctx, &s, lit, 0), *fresh = make_problem(ctx, &s, lit, 1);
    if (r && fresh) {
      double *g0 = calloc(n, sizeof *g0), f0 = 0.0, num = 0.0, den = 0.0;
      CHECK_OK(coh_inverse_objective(r, s.x, &f0, g0));
      CHECK_OK(coh_inverse_objective(fresh, s.x, &f, NULL)); /* the best point so far ... */
      CHECK_OK(coh_inverse_objective(fresh, s.x, &f, grad)); /* ... so its fields are reused */
      for (size_t q = 0; q < n; q++) {
        num += (g0[q] - grad[q]) * (g0[q] - grad[q]);
        den += grad[q] * grad[q];
      }
      printf("  store vs recompute: f %.12e / %.12e, gradient %.2e relative\n", f, f0,
             sqrt(num / den));
      CHECK(fabs(f - f0) <= 1e-9 * f && sqrt(num / den) <= 1e-7, "store vs recompute");
      coh_inverse_stats st;
      coh_inverse_get_stats(r, &st);
      CHECK(st.reused_fields == 0 && st.forward_solves == 2 * s.M, "recompute: %ld solves",
            st.forward_solves);
      coh_inverse_get_stats(fresh, &st);
      CHECK(st.reused_fields == 1 && st.forward_solves == s.M && st.adjoint_solves == s.M,
            "store: %ld reused, %ld forward and %ld adjoint solves", st.reused_fields,
            st.forward_solves, st.adjoint_solves);
      free(g0);
    }
    coh_inverse_problem_destroy(&r);
    coh_inverse_problem_destroy(&fresh);

    /* OpenCL against cpu-ref: the same gradient norm-wise. */
    if (!on_cpu_ref(ctx)) {
      coh_ctx *ref = NULL;
      CHECK_OK(coh_ctx_create(&ref, "cpu-ref"));
      coh_inverse_problem *q = ref ? make_problem(ref, &s, lit, 1) : NULL;
      if (q) {
        double *gr = calloc(n, sizeof *gr), fr = 0.0, num = 0.0, den = 0.0;
        CHECK_OK(coh_inverse_objective(q, s.x, &fr, gr));
        for (size_t k = 0; k < n; k++) {
          num += (gr[k] - grad[k]) * (gr[k] - grad[k]);
          den += gr[k] * gr[k];
        }
        printf("  OpenCL vs cpu-ref: f relative %.2e, gradient %.2e\n", fabs(f - fr) / fr,
               sqrt(num / den));
        CHECK(fabs(f - fr) <= 1e-4 * fr && sqrt(num / den) <= 1e-4, "OpenCL vs cpu-ref");
        free(gr);
      }
      coh_inverse_problem_destroy(&q);
      coh_ctx_destroy(&ref);
    }
    free(grad);
  }
  coh_inverse_problem_destroy(&p);
  free_setup(&s);
}

static void test_bad_input(coh_ctx *ctx) {
  setup s;
  make_setup(ctx, COH_DIFFUSION_BACK, &s);
  coh_inverse_data d = {s.g, C_TEST, COH_DIFFUSION_BACK, s.M, s.light, s.radiance, s.mask};
  coh_inverse_problem *p = NULL;
  s.radiance[5] = NAN;
  CHECK_FAILS_WITH(coh_inverse_problem_create(ctx, &d, NULL, &p), COH_ERROR_BAD_INPUT);
  s.radiance[5] = 0.0f;
  s.light[3] = -1.0f;
  CHECK_FAILS_WITH(coh_inverse_problem_create(ctx, &d, NULL, &p), COH_ERROR_BAD_INPUT);
  s.light[3] = 0.0f;
  memset(s.mask, 0, (size_t)s.M * s.nf * sizeof *s.mask);
  CHECK_FAILS_WITH(coh_inverse_problem_create(ctx, &d, NULL, &p), COH_ERROR_BAD_INPUT);
  CHECK(p == NULL, "a refused problem was returned");
  free_setup(&s);
}

int main(void) {
  coh_ctx *ctx = NULL;
  coh_status st = coh_ctx_create(&ctx, getenv("COH_DEVICE"));
  if (st == COH_ERROR_NO_DEVICE) return check_skip("test_inverse_gradient", coh_last_error());
  CHECK_OK(st);
  if (!ctx) return check_finish("test_inverse_gradient");
  if (!coh_ctx_device(ctx)->fp64) {
    coh_ctx_destroy(&ctx);
    return check_skip("test_inverse_gradient", "the device has no fp64, which the solver needs");
  }
  printf("device: %s (%s)\n", coh_ctx_device(ctx)->name, coh_ctx_device(ctx)->id);
  test_fd(ctx, COH_DIFFUSION_BACK);
  test_fd(ctx, COH_DIFFUSION_FRONT);
  test_bad_input(ctx);
  coh_ctx_destroy(&ctx);
  return check_finish("test_inverse_gradient");
}
