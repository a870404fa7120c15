/* Nonlinear conjugate gradients (Polak-Ribiere with the max(beta, 0) reset) and a golden-section
 * line search, as Table 6.1 of the thesis; generic (parameters in, an objective-and-gradient
 * callback, box bounds), so that any module with a differentiable objective can use it.
 *
 * The whole state of a run is the public struct coh_ncg_state: a caller that saves it (and what
 * its callback keeps, if anything) between iterations can resume a run and continue bit-identical
 * to an uninterrupted one; every operation here is deterministic.
 *
 * One iteration t, from x_t with f_t and gradient g_t:
 *   p_t = -g_t with the components that push against an active bound zeroed (projected);
 *   d_t = p_t + beta d_{t-1}, beta = max(p_t.(p_t - p_{t-1}) / (p_{t-1}.p_{t-1}), 0)
 *         (beta = 0 on the first iteration, after a restart, or when d_t is not a descent
 *         direction);
 *   alpha = a golden-section minimiser of f(proj(x_t + alpha d_t)) over alpha > 0: a bracket is
 *           found from a trial step (expanding by the golden ratio while f falls, shrinking while
 *           f(trial) >= f_t), then narrowed by golden sections until its width is below
 *           line_tolerance * alpha or the evaluation budget is spent; the lowest point evaluated
 *           is taken;
 *   x_{t+1} = proj(x_t + alpha d_t), then f and g there (one gradient call).
 * A line search that finds no decrease restarts along p_t; if that fails too the run stops. */
#ifndef COH_OPTIMIZE_H
#define COH_OPTIMIZE_H

#include <stddef.h>

#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* f(x), and the gradient into grad when grad is not NULL. A non-success status stops the run
 * with that status. A non-finite f is treated as +infinity (a step too far). */
typedef coh_status (*coh_objective_fn)(void *user, const double *x, double *f, double *grad);

typedef struct coh_ncg_options {
  int max_iterations;          /* stop after this many iterations; default 100 */
  double f_target;             /* stop once f < f_target; default 0 (never) */
  double initial_step;         /* the first trial step moves the parameter that moves most by this
                                  much; default 0.1 */
  double line_tolerance;       /* relative bracket width that ends a line search; default 0.1 */
  int max_line_evaluations;    /* per line search, bracketing included; default 12 */
  const double *lower, *upper; /* box bounds (n values each) or NULL for none */
} coh_ncg_options;
COH_API coh_ncg_options coh_ncg_defaults(void);

typedef enum coh_ncg_stop {
  COH_NCG_RUNNING = 0,
  COH_NCG_TARGET_REACHED, /* f < f_target */
  COH_NCG_MAX_ITERATIONS,
  COH_NCG_NO_PROGRESS, /* no decrease along the steepest-descent direction either */
} coh_ncg_stop;
COH_API const char *coh_ncg_stop_name(coh_ncg_stop stop);

typedef struct coh_ncg_state {
  size_t n;
  double *x;      /* x_t */
  double *grad;   /* g_t */
  double *p_prev; /* p_{t-1} (the projected steepest-descent direction of the last iteration) */
  double *d_prev; /* d_{t-1} */
  double f;       /* f_t */
  double f_initial;
  double step;      /* the last accepted alpha (the next trial step); 0 before the first */
  int iteration;    /* iterations done */
  int evaluations;  /* objective calls, gradient calls included */
  int gradients;    /* calls with a gradient */
  int restarts;     /* iterations that fell back to steepest descent */
  int has_previous; /* p_prev and d_prev are set */
  int stop;         /* coh_ncg_stop */
} coh_ncg_state;

/* Allocates the state for n parameters, projects x0 onto the bounds, and evaluates f and g there
 * (one gradient call). On failure the state is freed. */
COH_API coh_status coh_ncg_start(coh_ncg_state *state, size_t n, const double *x0,
                                 const coh_ncg_options *options, coh_objective_fn fn, void *user);
/* Allocates the arrays of a state for n parameters (zeroed), for a caller restoring a saved one. */
COH_API coh_status coh_ncg_alloc(coh_ncg_state *state, size_t n);
/* One iteration; sets state->stop when the run is over (then it does nothing more). */
COH_API coh_status coh_ncg_iterate(coh_ncg_state *state, const coh_ncg_options *options,
                                   coh_objective_fn fn, void *user);
COH_API void coh_ncg_free(coh_ncg_state *state);

#ifdef __cplusplus
}
#endif
#endif
