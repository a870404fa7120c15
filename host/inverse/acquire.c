/* The acquisition driver (§6.3.2): a homogeneous fit (two unknowns) from the user's start, then
 * Polak-Ribiere NLCG over every node, each stage stopping when the data term of f (normalised by
 * sum L^2, the regulariser left out: coh_inverse_last_misfit) < epsilon, at its iteration limit,
 * or when the NLCG makes no progress; checkpoints of the whole state (optimiser, problem fields,
 * report) so that --resume continues bit-identical. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "inverse/checkpoint.h"

#define MAGIC "COHINVC1"

coh_inverse_acquire_options coh_inverse_acquire_defaults(void) {
  coh_inverse_acquire_options o;
  memset(&o, 0, sizeof o);
  o.sigma_a0 = 0.05;
  o.sigma_s0 = 1.0;
  o.homogeneous_iterations = 30;
  o.max_iterations = 200;
  o.epsilon = 1e-4;
  o.sigma_a_range[0] = 1e-5;
  o.sigma_a_range[1] = 10.0;
  o.sigma_s_range[0] = 1e-3;
  o.sigma_s_range[1] = 1e3;
  o.checkpoint_every = 5;
  return o;
}

typedef struct run {
  coh_inverse_problem *p;
  const coh_inverse_acquire_options *o;
  int stage;
  coh_ncg_state s;
  coh_ncg_options ncg;
  double *lower, *upper; /* 2n bounds (the homogeneous stage uses the first of each half) */
  double lo2[2], hi2[2];
  coh_inverse_report rep;
  double seconds_before; /* of the earlier sessions of a resumed run */
  double t0;
} run;

static coh_status save(run *r) {
  coh_ckpt_writer w;
  coh_status st = coh_ckpt_open(&w, r->o->checkpoint);
  if (st != COH_SUCCESS) return st;
  const uint64_t fp = coh_inverse_problem_fingerprint(r->p);
  r->rep.seconds = r->seconds_before + (coh_now_seconds() - r->t0);
  COH_TRY(st, coh_ckpt_put(&w, MAGIC, 8));
  COH_TRY(st, coh_ckpt_put(&w, &fp, sizeof fp));
  COH_TRY(st, coh_ckpt_put(&w, &r->stage, sizeof r->stage));
  COH_TRY(st, coh_ckpt_put(&w, &r->rep, sizeof r->rep));
  /* the optimiser: scalars (the struct, pointers meaningless on reload) and its arrays */
  COH_TRY(st, coh_ckpt_put(&w, &r->s, sizeof r->s));
  COH_TRY(st, coh_ckpt_put(&w, r->s.x, r->s.n * sizeof(double)));
  COH_TRY(st, coh_ckpt_put(&w, r->s.grad, r->s.n * sizeof(double)));
  COH_TRY(st, coh_ckpt_put(&w, r->s.p_prev, r->s.n * sizeof(double)));
  COH_TRY(st, coh_ckpt_put(&w, r->s.d_prev, r->s.n * sizeof(double)));
  COH_TRY(st, coh_inverse_problem_save(r->p, &w));
  return coh_ckpt_commit(&w);
cleanup:
  coh_ckpt_abort(&w);
  return st;
}

static coh_status load(run *r) {
  coh_ckpt_reader rd;
  coh_status st = coh_ckpt_read(&rd, r->o->checkpoint);
  if (st != COH_SUCCESS) return st;
  char magic[8];
  uint64_t fp = 0;
  coh_ncg_state saved;
  COH_TRY(st, coh_ckpt_get(&rd, magic, 8, "the header"));
  if (memcmp(magic, MAGIC, 8)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "checkpoint %s: not an inverse-diffusion checkpoint (%s)",
                  rd.path, MAGIC);
    goto cleanup;
  }
  COH_TRY(st, coh_ckpt_get(&rd, &fp, sizeof fp, "the header"));
  if (fp != coh_inverse_problem_fingerprint(r->p)) {
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "checkpoint %s: written for other measurements, grid or options; refusing to "
                  "resume",
                  rd.path);
    goto cleanup;
  }
  COH_TRY(st, coh_ckpt_get(&rd, &r->stage, sizeof r->stage, "the header"));
  COH_TRY(st, coh_ckpt_get(&rd, &r->rep, sizeof r->rep, "the report"));
  COH_TRY(st, coh_ckpt_get(&rd, &saved, sizeof saved, "the optimiser"));
  const size_t n = coh_inverse_parameter_count(r->p);
  if ((r->stage != 0 && r->stage != 1) || saved.n != (r->stage ? n : 2)) {
    st = coh_fail(COH_ERROR_BAD_INPUT, "checkpoint %s: stage %d with %zu parameters", rd.path,
                  r->stage, saved.n);
    goto cleanup;
  }
  COH_TRY(st, coh_ncg_alloc(&r->s, saved.n));
  double *arrays[4] = {r->s.x, r->s.grad, r->s.p_prev, r->s.d_prev};
  r->s = saved;
  r->s.x = arrays[0];
  r->s.grad = arrays[1];
  r->s.p_prev = arrays[2];
  r->s.d_prev = arrays[3];
  for (int a = 0; a < 4; a++)
    COH_TRY(st, coh_ckpt_get(&rd, arrays[a], saved.n * sizeof(double), "the optimiser"));
  COH_TRY(st, coh_inverse_problem_load(r->p, &rd));
  if (rd.at != rd.size)
    st = coh_fail(COH_ERROR_BAD_INPUT, "checkpoint %s: %zu bytes left over", rd.path,
                  rd.size - rd.at);
  /* A run that stopped at its iteration limit continues under the new limit. */
  if (r->s.stop == COH_NCG_MAX_ITERATIONS) r->s.stop = COH_NCG_RUNNING;
  r->seconds_before = r->rep.seconds;
  r->rep.resumed = 1;
cleanup:
  coh_ckpt_close(&rd);
  return st;
}

static void progress(run *r, const double *x) {
  if (!r->o->progress) return;
  const coh_inverse_progress pr = {r->stage,
                                   r->s.iteration,
                                   r->s.f,
                                   coh_inverse_last_misfit(r->p),
                                   r->seconds_before + coh_now_seconds() - r->t0,
                                   x,
                                   r->rep.sigma_a_homogeneous,
                                   r->rep.sigma_s_homogeneous};
  r->o->progress(r->o->user, &pr);
}

static void expand(size_t n, const double *x2, double *x) {
  for (size_t q = 0; q < n; q++) {
    x[q] = x2[0];
    x[n + q] = x2[1];
  }
}

/* The optimiser's bounds and iteration limit of the current stage. */
static void set_stage(run *r) {
  r->ncg.lower = r->stage ? r->lower : r->lo2;
  r->ncg.upper = r->stage ? r->upper : r->hi2;
  r->ncg.max_iterations = r->stage ? r->o->max_iterations : r->o->homogeneous_iterations;
}

/* Iterates the current stage until it stops: the data-term stopping rule, progress, and a
 * checkpoint every checkpoint_every iterations (and when the stage ends, with save_at_end). x
 * receives the homogeneous stage's parameters expanded to every node. */
static coh_status iterate_stage(run *r, coh_objective_fn fn, double *x, int save_at_end) {
  const size_t nodes = coh_inverse_parameter_count(r->p) / 2;
  coh_status st = COH_SUCCESS;
  while (r->s.stop == COH_NCG_RUNNING && st == COH_SUCCESS) {
    const int before = r->s.iteration;
    if ((st = coh_ncg_iterate(&r->s, &r->ncg, fn, r->p)) != COH_SUCCESS) break;
    const int advanced = r->s.iteration > before;
    if (advanced && coh_inverse_last_misfit(r->p) < r->o->epsilon)
      r->s.stop = COH_NCG_TARGET_REACHED;
    if (r->stage == 0) expand(nodes, r->s.x, x);
    if (advanced) progress(r, r->stage == 0 ? x : r->s.x);
    const int ended = r->s.stop != COH_NCG_RUNNING;
    if (r->o->checkpoint && (ended ? save_at_end : r->s.iteration % r->o->checkpoint_every == 0))
      st = save(r);
  }
  return st;
}

static coh_status check_options(const coh_inverse_acquire_options *o) {
  const double *a = o->sigma_a_range, *s = o->sigma_s_range;
  if (!(o->sigma_a0 > 0.0 && o->sigma_s0 > 0.0 && isfinite(o->sigma_a0) && isfinite(o->sigma_s0)))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "inverse: the homogeneous start sigma_a = %g, sigma_s' = %g must be > 0",
                    o->sigma_a0, o->sigma_s0);
  if (!(a[0] > 0.0 && a[1] > a[0] && s[0] > 0.0 && s[1] > s[0]))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse: bounds [%g, %g] and [%g, %g]", a[0], a[1],
                    s[0], s[1]);
  if (o->homogeneous_iterations < 0 || o->max_iterations < 0 || o->checkpoint_every < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "inverse: iterations %d, %d and checkpoint interval %d",
                    o->homogeneous_iterations, o->max_iterations, o->checkpoint_every);
  if (o->resume && !o->checkpoint)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse: resume needs a checkpoint file");
  return COH_SUCCESS;
}

coh_status coh_inverse_acquire(coh_inverse_problem *p, const coh_inverse_acquire_options *options,
                               double *x, coh_inverse_report *report) {
  if (!p || !x) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "inverse acquire: NULL argument");
  const coh_inverse_acquire_options o = options ? *options : coh_inverse_acquire_defaults();
  coh_status st = check_options(&o);
  if (st != COH_SUCCESS) return st;
  const size_t n = coh_inverse_parameter_count(p), nodes = n / 2;
  run r;
  memset(&r, 0, sizeof r);
  r.p = p;
  r.o = &o;
  r.t0 = coh_now_seconds();
  r.ncg = coh_ncg_defaults(); /* the stopping rule is on the data term: below */
  r.lower = coh_malloc(n * sizeof *r.lower, "bounds");
  r.upper = coh_malloc(n * sizeof *r.upper, "bounds");
  if (!r.lower || !r.upper) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  r.lo2[0] = log(o.sigma_a_range[0]);
  r.hi2[0] = log(o.sigma_a_range[1]);
  r.lo2[1] = log(o.sigma_s_range[0]);
  r.hi2[1] = log(o.sigma_s_range[1]);
  expand(nodes, r.lo2, r.lower);
  expand(nodes, r.hi2, r.upper);
  if (o.resume) {
    COH_TRY(st, load(&r));
  } else {
    const double x2[2] = {log(o.sigma_a0), log(o.sigma_s0)};
    set_stage(&r);
    COH_TRY(st, coh_ncg_start(&r.s, 2, x2, &r.ncg, coh_inverse_objective_homogeneous, p));
    r.rep.objective_initial = r.s.f;
  }
  if (r.stage == 0) {
    set_stage(&r);
    COH_TRY(st, iterate_stage(&r, coh_inverse_objective_homogeneous, x, 0));
    r.rep.homogeneous_iterations = r.s.iteration;
    r.rep.objective_homogeneous = r.s.f;
    r.rep.sigma_a_homogeneous = exp(r.s.x[0]);
    r.rep.sigma_s_homogeneous = exp(r.s.x[1]);
    expand(nodes, r.s.x, x);
    coh_ncg_free(&r.s);
    r.stage = 1;
    set_stage(&r);
    COH_TRY(st, coh_ncg_start(&r.s, n, x, &r.ncg, coh_inverse_objective, p));
    if (o.checkpoint) COH_TRY(st, save(&r));
  }
  set_stage(&r);
  COH_TRY(st, iterate_stage(&r, coh_inverse_objective, x, 1));
  memcpy(x, r.s.x, n * sizeof *x);
  r.rep.iterations = r.s.iteration;
  r.rep.objective_final = r.s.f;
  r.rep.misfit_final = coh_inverse_last_misfit(p);
  r.rep.stop = r.s.stop;
  r.rep.seconds = r.seconds_before + (coh_now_seconds() - r.t0);
  coh_inverse_get_stats(p, &r.rep.stats);
  if (report) *report = r.rep;
cleanup:
  coh_ncg_free(&r.s);
  free(r.lower);
  free(r.upper);
  return st;
}
