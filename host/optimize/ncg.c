/* Polak-Ribiere nonlinear CG with a golden-section line search (include/coh/optimize.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coh/optimize.h"
#include "core/alloc.h"
#include "core/error.h"

#define GOLD 0.3819660112501051 /* 2 - golden ratio: the golden section of a unit interval */
#define GROW 1.618033988749895  /* the golden ratio: bracket expansion */

coh_ncg_options coh_ncg_defaults(void) {
  coh_ncg_options o;
  memset(&o, 0, sizeof o);
  o.max_iterations = 100;
  o.f_target = 0.0;
  o.initial_step = 0.1;
  o.line_tolerance = 0.1;
  o.max_line_evaluations = 12;
  return o;
}

const char *coh_ncg_stop_name(coh_ncg_stop stop) {
  switch (stop) {
  case COH_NCG_RUNNING: return "running";
  case COH_NCG_TARGET_REACHED: return "target reached";
  case COH_NCG_MAX_ITERATIONS: return "max iterations";
  case COH_NCG_NO_PROGRESS: return "no progress";
  }
  return "unknown";
}

coh_status coh_ncg_alloc(coh_ncg_state *s, size_t n) {
  memset(s, 0, sizeof *s);
  if (n == 0) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "ncg: no parameters");
  s->n = n;
  s->x = coh_calloc(n, sizeof *s->x, "the optimiser's parameters");
  s->grad = coh_calloc(n, sizeof *s->grad, "the optimiser's gradient");
  s->p_prev = coh_calloc(n, sizeof *s->p_prev, "the optimiser's previous descent direction");
  s->d_prev = coh_calloc(n, sizeof *s->d_prev, "the optimiser's previous search direction");
  if (s->x && s->grad && s->p_prev && s->d_prev) return COH_SUCCESS;
  coh_ncg_free(s);
  return COH_ERROR_OUT_OF_MEMORY;
}

void coh_ncg_free(coh_ncg_state *s) {
  if (!s) return;
  free(s->x);
  free(s->grad);
  free(s->p_prev);
  free(s->d_prev);
  memset(s, 0, sizeof *s);
}

static double clamp(double v, const coh_ncg_options *o, size_t i) {
  if (o->lower && v < o->lower[i]) v = o->lower[i];
  if (o->upper && v > o->upper[i]) v = o->upper[i];
  return v;
}

static coh_status call(coh_ncg_state *s, coh_objective_fn fn, void *user, const double *x,
                       double *f, double *grad) {
  coh_status st = fn(user, x, f, grad);
  s->evaluations++;
  if (grad) s->gradients++;
  if (st == COH_SUCCESS && !isfinite(*f)) *f = INFINITY;
  if (st == COH_SUCCESS && grad)
    for (size_t i = 0; i < s->n; i++)
      if (!isfinite(grad[i]))
        return coh_fail(COH_ERROR_INTERNAL, "ncg: the gradient is %g at parameter %zu", grad[i], i);
  return st;
}

coh_status coh_ncg_start(coh_ncg_state *s, size_t n, const double *x0,
                         const coh_ncg_options *options, coh_objective_fn fn, void *user) {
  if (!s || !x0 || !fn) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "ncg: NULL argument");
  const coh_ncg_options o = options ? *options : coh_ncg_defaults();
  coh_status st = coh_ncg_alloc(s, n);
  if (st != COH_SUCCESS) return st;
  for (size_t i = 0; i < n; i++)
    s->x[i] = clamp(x0[i], &o, i);
  st = call(s, fn, user, s->x, &s->f, s->grad);
  if (st == COH_SUCCESS && !isfinite(s->f))
    st = coh_fail(COH_ERROR_BAD_INPUT, "ncg: the objective is not finite at the start");
  if (st != COH_SUCCESS) {
    coh_ncg_free(s);
    return st;
  }
  s->f_initial = s->f;
  return COH_SUCCESS;
}

/* The line search's work: x(alpha) = proj(x + alpha d) into trial, f there. */
typedef struct line {
  coh_ncg_state *s;
  const coh_ncg_options *o;
  coh_objective_fn fn;
  void *user;
  const double *d;
  double *trial;
  int evaluations;
  double best_alpha, best_f;
} line;

static coh_status at(line *ln, double alpha, double *f) {
  for (size_t i = 0; i < ln->s->n; i++)
    ln->trial[i] = clamp(ln->s->x[i] + alpha * ln->d[i], ln->o, i);
  coh_status st = call(ln->s, ln->fn, ln->user, ln->trial, f, NULL);
  ln->evaluations++;
  if (st == COH_SUCCESS && *f < ln->best_f) {
    ln->best_f = *f;
    ln->best_alpha = alpha;
  }
  return st;
}

/* Golden-section search along d from the state's x; best_alpha stays 0 without a decrease. */
static coh_status search(line *ln, double guess) {
  const double f0 = ln->s->f;
  const int budget = ln->o->max_line_evaluations;
  coh_status st;
  double a = 0.0, fa = f0, b = guess, fb, c;
  ln->best_alpha = 0.0;
  ln->best_f = f0;
  if ((st = at(ln, b, &fb)) != COH_SUCCESS) return st;
  if (fb >= fa) { /* too far: shrink towards 0 until f falls */
    c = b;
    while (fb >= fa) {
      if (ln->evaluations >= budget) return COH_SUCCESS; /* no decrease found */
      b = GOLD * c;
      if ((st = at(ln, b, &fb)) != COH_SUCCESS) return st;
      if (fb >= fa) c = b;
    }
  } else { /* expand while f keeps falling */
    double fc;
    c = b + GROW * (b - a);
    if ((st = at(ln, c, &fc)) != COH_SUCCESS) return st;
    while (fc < fb && ln->evaluations < budget) {
      a = b;
      fa = fb;
      b = c;
      fb = fc;
      c = b + GROW * (b - a);
      if ((st = at(ln, c, &fc)) != COH_SUCCESS) return st;
    }
  }
  /* a < b < c with f(b) below both ends (or the budget is spent): golden sections. */
  while (c - a > ln->o->line_tolerance * b && ln->evaluations < budget) {
    const double x = (c - b > b - a) ? b + GOLD * (c - b) : b - GOLD * (b - a);
    double fx;
    if ((st = at(ln, x, &fx)) != COH_SUCCESS) return st;
    if (fx < fb) {
      if (x > b)
        a = b;
      else
        c = b;
      b = x;
      fb = fx;
    } else if (x > b) {
      c = x;
    } else {
      a = x;
    }
  }
  return COH_SUCCESS;
}

static double dot(const double *a, const double *b, size_t n) {
  double s = 0.0;
  for (size_t i = 0; i < n; i++)
    s += a[i] * b[i];
  return s;
}

coh_status coh_ncg_iterate(coh_ncg_state *s, const coh_ncg_options *options, coh_objective_fn fn,
                           void *user) {
  if (!s || !s->x || !fn) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "ncg: NULL argument");
  const coh_ncg_options o = options ? *options : coh_ncg_defaults();
  if (s->stop != COH_NCG_RUNNING) return COH_SUCCESS;
  if (s->f < o.f_target) {
    s->stop = COH_NCG_TARGET_REACHED;
    return COH_SUCCESS;
  }
  if (s->iteration >= o.max_iterations) {
    s->stop = COH_NCG_MAX_ITERATIONS;
    return COH_SUCCESS;
  }
  const size_t n = s->n;
  coh_status st = COH_SUCCESS;
  double *p = coh_calloc(n, sizeof *p, "the descent direction");
  double *d = coh_calloc(n, sizeof *d, "the search direction");
  double *trial = coh_calloc(n, sizeof *trial, "the line search's point");
  if (!p || !d || !trial) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  for (size_t i = 0; i < n; i++) { /* projected steepest descent */
    p[i] = -s->grad[i];
    if ((o.lower && s->x[i] <= o.lower[i] && p[i] < 0.0) ||
        (o.upper && s->x[i] >= o.upper[i] && p[i] > 0.0))
      p[i] = 0.0;
  }
  double beta = 0.0;
  if (s->has_previous) {
    const double pp = dot(s->p_prev, s->p_prev, n);
    if (pp > 0.0) beta = fmax((dot(p, p, n) - dot(p, s->p_prev, n)) / pp, 0.0);
  }
  for (size_t i = 0; i < n; i++)
    d[i] = p[i] + beta * s->d_prev[i];
  if (beta > 0.0 && dot(d, p, n) <= 0.0) { /* not a descent direction: restart */
    memcpy(d, p, n * sizeof *d);
    beta = 0.0;
  }
  for (int attempt = 0; attempt < 2; attempt++) {
    double dmax = 0.0;
    for (size_t i = 0; i < n; i++)
      dmax = fmax(dmax, fabs(d[i]));
    if (dmax == 0.0) break; /* a stationary point (within the bounds) */
    const double guess = s->step > 0.0 ? s->step : o.initial_step / dmax;
    line ln = {s, &o, fn, user, d, trial, 0, 0.0, s->f};
    COH_TRY(st, search(&ln, guess));
    if (ln.best_alpha > 0.0) {
      for (size_t i = 0; i < n; i++)
        s->x[i] = clamp(s->x[i] + ln.best_alpha * d[i], &o, i);
      s->step = ln.best_alpha;
      COH_TRY(st, call(s, fn, user, s->x, &s->f, s->grad));
      memcpy(s->p_prev, p, n * sizeof *p);
      memcpy(s->d_prev, d, n * sizeof *d);
      s->has_previous = 1;
      s->iteration++;
      goto cleanup;
    }
    if (beta == 0.0 && attempt == 0 && s->step == 0.0) break;
    /* No decrease: retry along steepest descent from the initial step. */
    memcpy(d, p, n * sizeof *d);
    beta = 0.0;
    s->step = 0.0;
    s->restarts++;
  }
  s->stop = COH_NCG_NO_PROGRESS;
cleanup:
  free(p);
  free(d);
  free(trial);
  return st;
}
