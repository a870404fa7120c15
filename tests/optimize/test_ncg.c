/* The generic optimiser: Rosenbrock's valley (the minimum (1, 1) is known in closed form), a
 * bounded quadratic (the minimiser is the target clamped to the box), and resumption: a run
 * stopped, copied and continued equals an uninterrupted one bit for bit. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/optimize.h"

static coh_status rosenbrock(void *user, const double *x, double *f, double *g) {
  (void)user;
  const double a = 1.0 - x[0], b = x[1] - x[0] * x[0];
  *f = a * a + 100.0 * b * b;
  if (g) {
    g[0] = -2.0 * a - 400.0 * x[0] * b;
    g[1] = 200.0 * b;
  }
  return COH_SUCCESS;
}

/* sum c_i (x_i - t_i)^2 with condition number 1000 */
#define QN 20
static coh_status quadratic(void *user, const double *x, double *f, double *g) {
  const double *t = user;
  *f = 0.0;
  for (int i = 0; i < QN; i++) {
    const double c = pow(1000.0, (double)i / (QN - 1)), d = x[i] - t[i];
    *f += c * d * d;
    if (g) g[i] = 2.0 * c * d;
  }
  return COH_SUCCESS;
}

static coh_status failing(void *user, const double *x, double *f, double *g) {
  (void)user;
  *f = x[0] * x[0];
  if (g) g[0] = 2.0 * x[0];
  return x[0] < 0.5 ? coh_fail(COH_ERROR_IO, "the callback failed on purpose") : COH_SUCCESS;
}

static void test_rosenbrock(void) {
  coh_ncg_state s;
  coh_ncg_options o = coh_ncg_defaults();
  o.max_iterations = 500;
  o.f_target = 1e-10;
  o.line_tolerance = 1e-3;
  o.max_line_evaluations = 40;
  const double x0[2] = {-1.2, 1.0};
  CHECK_OK(coh_ncg_start(&s, 2, x0, &o, rosenbrock, NULL));
  while (s.stop == COH_NCG_RUNNING)
    CHECK_OK(coh_ncg_iterate(&s, &o, rosenbrock, NULL));
  printf("rosenbrock: %s after %d iterations, %d evaluations: x = (%.8f, %.8f), f = %.3g\n",
         coh_ncg_stop_name(s.stop), s.iteration, s.evaluations, s.x[0], s.x[1], s.f);
  CHECK(s.stop == COH_NCG_TARGET_REACHED, "stopped: %s", coh_ncg_stop_name(s.stop));
  CHECK(fabs(s.x[0] - 1.0) < 1e-4 && fabs(s.x[1] - 1.0) < 2e-4, "x = (%g, %g)", s.x[0], s.x[1]);
  coh_ncg_free(&s);
}

static void test_bounded(void) {
  double t[QN], lo[QN], hi[QN], x0[QN];
  for (int i = 0; i < QN; i++) {
    t[i] = sin(1.0 + i);
    lo[i] = -0.5;
    hi[i] = 0.6;
    x0[i] = 0.0;
  }
  coh_ncg_options o = coh_ncg_defaults();
  o.lower = lo;
  o.upper = hi;
  o.max_iterations = 200;
  o.line_tolerance = 1e-3;
  o.max_line_evaluations = 40;
  coh_ncg_state s;
  CHECK_OK(coh_ncg_start(&s, QN, x0, &o, quadratic, t));
  while (s.stop == COH_NCG_RUNNING)
    CHECK_OK(coh_ncg_iterate(&s, &o, quadratic, t));
  double worst = 0.0;
  for (int i = 0; i < QN; i++)
    worst = fmax(worst, fabs(s.x[i] - fmin(fmax(t[i], lo[i]), hi[i])));
  printf("bounded quadratic: %s after %d iterations, |x - clamp(t)| <= %.2g\n",
         coh_ncg_stop_name(s.stop), s.iteration, worst);
  CHECK(worst < 1e-5, "bounded minimiser off by %g", worst);
  for (int i = 0; i < QN; i++)
    CHECK(s.x[i] >= lo[i] && s.x[i] <= hi[i], "x[%d] = %g outside the box", i, s.x[i]);
  coh_ncg_free(&s);
}

/* A state copied after 7 iterations and continued equals the uninterrupted run. */
static void test_resume(void) {
  double t[QN], x0[QN];
  for (int i = 0; i < QN; i++) {
    t[i] = cos(2.0 * i);
    x0[i] = 1.0;
  }
  coh_ncg_options o = coh_ncg_defaults();
  o.max_iterations = 15;
  coh_ncg_state a, b;
  CHECK_OK(coh_ncg_start(&a, QN, x0, &o, quadratic, t));
  for (int k = 0; k < 7; k++)
    CHECK_OK(coh_ncg_iterate(&a, &o, quadratic, t));
  /* the saved state: scalars and arrays, as a checkpoint holds them */
  CHECK_OK(coh_ncg_alloc(&b, QN));
  double *keep[4] = {b.x, b.grad, b.p_prev, b.d_prev};
  b = a;
  b.x = keep[0];
  b.grad = keep[1];
  b.p_prev = keep[2];
  b.d_prev = keep[3];
  memcpy(b.x, a.x, sizeof(double) * QN);
  memcpy(b.grad, a.grad, sizeof(double) * QN);
  memcpy(b.p_prev, a.p_prev, sizeof(double) * QN);
  memcpy(b.d_prev, a.d_prev, sizeof(double) * QN);
  while (a.stop == COH_NCG_RUNNING)
    CHECK_OK(coh_ncg_iterate(&a, &o, quadratic, t));
  while (b.stop == COH_NCG_RUNNING)
    CHECK_OK(coh_ncg_iterate(&b, &o, quadratic, t));
  CHECK(a.iteration == b.iteration && a.f == b.f && !memcmp(a.x, b.x, sizeof(double) * QN),
        "resumed run differs: f %.17g vs %.17g", a.f, b.f);
  CHECK(a.f < 1e-2 * a.f_initial, "15 iterations only reached f = %g from %g", a.f, a.f_initial);
  coh_ncg_free(&a);
  coh_ncg_free(&b);
}

static void test_errors(void) {
  coh_ncg_state s;
  const double x0[1] = {2.0};
  coh_ncg_options o = coh_ncg_defaults();
  o.initial_step = 10.0; /* the first trial step lands where the callback fails */
  CHECK_OK(coh_ncg_start(&s, 1, x0, &o, failing, NULL));
  CHECK_FAILS_WITH(coh_ncg_iterate(&s, &o, failing, NULL), COH_ERROR_IO);
  coh_ncg_free(&s);
  CHECK_FAILS_WITH(coh_ncg_start(&s, 0, x0, &o, failing, NULL), COH_ERROR_INVALID_ARGUMENT);
}

int main(void) {
  test_rosenbrock();
  test_bounded();
  test_resume();
  test_errors();
  return check_finish("test_ncg");
}
