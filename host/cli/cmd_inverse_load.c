/* coh inverse: parsing and checking every input, and the synthetic measurements. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli/cli.h"
#include "cli/cmd_inverse.h"
#include "core/error.h" /* COH_TRY only: the CLI links the public library */
#include "core/hash.h"

static coh_status bad(const char *option, const char *value, const char *want) {
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "%s '%s': %s", option, value ? value : "", want);
}

/* An optional positive (or >= 0 with zero_ok) number. */
static coh_status number(const char *s, const char *option, int zero_ok, double *out) {
  if (!s) return COH_SUCCESS;
  double v;
  if (!cli_numbers(s, ',', &v, 1, 0) || !(zero_ok ? v >= 0.0 : v > 0.0))
    return bad(option, s, zero_ok ? "expected a number >= 0" : "expected a number > 0");
  *out = v;
  return COH_SUCCESS;
}

static coh_status integer(const char *s, const char *option, long lo, long hi, int *out) {
  if (!s) return COH_SUCCESS;
  long v;
  if (!cli_integer(s, lo, hi, &v)) {
    char want[96];
    snprintf(want, sizeof want, "expected an integer in [%ld, %ld]", lo, hi);
    return bad(option, s, want);
  }
  *out = (int)v;
  return COH_SUCCESS;
}

static coh_status load_grid(const inverse_args *a, inverse_experiment *e) {
  double d[3], h[3] = {0.25, 0.25, 0.25};
  const char *dims = a->synthetic ? a->synthetic : a->grid;
  const char sep = a->synthetic ? 'x' : ',';
  if (!dims)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--manifest needs --grid NX,NY,NZ (and --spacing): the measured volume's grid");
  if (!cli_numbers(dims, sep, d, 3, 0))
    return bad(a->synthetic ? "--synthetic" : "--grid", dims,
               a->synthetic ? "expected NXxNYxNZ" : "expected NX,NY,NZ");
  if (a->manifest && !a->spacing)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--manifest needs --spacing H (mm)");
  if (a->spacing && (!cli_numbers(a->spacing, ',', h, 3, 1) || !(h[0] > 0 && h[1] > 0 && h[2] > 0)))
    return bad("--spacing", a->spacing, "expected H or HX,HY,HZ in mm, > 0");
  for (int i = 0; i < 3; i++)
    if (d[i] != floor(d[i]) || d[i] < 2 || d[i] > 4096)
      return bad(a->synthetic ? "--synthetic" : "--grid", dims, "node counts are integers 2..4096");
  e->grid = (coh_grid){(int)d[0], (int)d[1], (int)d[2], h[0], h[1], h[2]};
  return coh_grid_validate(&e->grid);
}

static coh_status load_truth(const inverse_args *a, inverse_experiment *e) {
  const size_t n = coh_grid_nodes(&e->grid);
  e->truth_kappa = malloc(n * sizeof(float));
  e->truth_mu = malloc(n * sizeof(float));
  if (!e->truth_kappa || !e->truth_mu) return coh_fail(COH_ERROR_OUT_OF_MEMORY, "truth volume");
  if (!a->truth_kappa && !a->truth_mu) {
    float *sa = malloc(n * sizeof *sa), *ss = malloc(n * sizeof *ss);
    double *x = malloc(2 * n * sizeof *x);
    if (sa && ss && x) {
      coh_inverse_synthetic_volume(&e->grid, sa, ss);
      coh_inverse_parameters(n, sa, ss, x);
      coh_inverse_material(n, x, e->truth_kappa, e->truth_mu);
    }
    free(sa);
    free(ss);
    free(x);
    return sa && ss && x ? COH_SUCCESS : coh_fail(COH_ERROR_OUT_OF_MEMORY, "truth volume");
  }
  if (!a->truth_kappa || !a->truth_mu)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--truth-kappa and --truth-mu go together");
  const char *files[2] = {a->truth_kappa, a->truth_mu}, *names[2] = {"--truth-kappa", "--truth-mu"};
  float *dst[2] = {e->truth_kappa, e->truth_mu};
  for (int f = 0; f < 2; f++) {
    cli_volume v;
    coh_status st = cli_read_volume(files[f], names[f], &v);
    if (st != COH_SUCCESS) return st;
    if (v.nx != e->grid.nx || v.ny != e->grid.ny || v.nz != e->grid.nz || v.channels != 1) {
      st = coh_fail(COH_ERROR_BAD_INPUT,
                    "%s '%s' is %dx%dx%d with %d channel(s); --synthetic asks %dx%dx%d, one "
                    "channel",
                    names[f], files[f], v.nx, v.ny, v.nz, v.channels, e->grid.nx, e->grid.ny,
                    e->grid.nz);
      free(v.data);
      return st;
    }
    memcpy(dst[f], v.data, n * sizeof(float));
    free(v.data);
  }
  for (size_t p = 0; p < n; p++) {
    const float k = e->truth_kappa[p], m = e->truth_mu[p];
    if (!(k > 0.0f && m >= 0.0f && isfinite(k) && isfinite(m)) ||
        (m > 0.0f && k > 1.0f / (3.0f * m)))
      return coh_fail(COH_ERROR_BAD_INPUT,
                      "truth volume node %zu: kappa %g, mu %g (need kappa > 0, mu >= 0, kappa <= "
                      "1/(3 mu))",
                      p, (double)k, (double)m);
  }
  return COH_SUCCESS;
}

static coh_status load_options(const inverse_args *a, inverse_experiment *e) {
  coh_status st = COH_SUCCESS;
  double eta = 1.3;
  e->options = coh_inverse_defaults();
  e->acquire = coh_inverse_acquire_defaults();
  COH_TRY(st, number(a->eta, "--eta", 0, &eta));
  e->C = coh_boundary_constant(eta, COH_FDR_GROENHUIS);
  COH_TRY(st, number(a->C, "--C", 0, &e->C));
  COH_TRY(st, number(a->lambda, "--lambda", 1, &e->options.lambda));
  COH_TRY(st, number(a->tol, "--tol", 0, &e->options.tol));
  if (e->options.tol >= 0.1) return bad("--tol", a->tol, "expected a relative residual < 0.1");
  e->options.store_fields = !a->recompute;
  COH_TRY(st, number(a->epsilon, "--epsilon", 1, &e->acquire.epsilon));
  COH_TRY(st, number(a->sigma_a0, "--sigma-a0", 0, &e->acquire.sigma_a0));
  COH_TRY(st, number(a->sigma_s0, "--sigma-s0", 0, &e->acquire.sigma_s0));
  COH_TRY(st, integer(a->max_iter, "--max-iter", 0, 100000, &e->acquire.max_iterations));
  COH_TRY(st, integer(a->homogeneous_iter, "--homogeneous-iter", 0, 10000,
                      &e->acquire.homogeneous_iterations));
  COH_TRY(st, integer(a->checkpoint_every, "--checkpoint-every", 1, 100000,
                      &e->acquire.checkpoint_every));
  e->acquire.checkpoint = a->checkpoint;
  e->acquire.resume = a->resume;
  if (a->resume && !a->checkpoint)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "--resume needs --checkpoint FILE");
  e->e_sources = 64;
  COH_TRY(st, integer(a->e_sources, "--e-sources", 1, 1 << 20, &e->e_sources));
  COH_TRY(st, integer(a->track_e, "--track-e", 1, 100000, &e->track_e));
  e->noise = 0.0;
  COH_TRY(st, number(a->noise, "--noise", 1, &e->noise));
  int seed = 1;
  COH_TRY(st, integer(a->seed, "--seed", 0, INT32_MAX, &seed));
  e->seed = (unsigned)seed;
cleanup:
  return st;
}

coh_status inverse_load(const inverse_args *a, inverse_experiment *e) {
  memset(e, 0, sizeof *e);
  coh_status st = COH_SUCCESS;
  if (!a->synthetic == !a->manifest)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "give either --synthetic NXxNYxNZ or --manifest FILE (coh inverse --help)");
  if (a->manifest && (a->lights || a->setup || a->noise || a->truth_kappa || a->truth_mu ||
                      a->out_measurements || a->track_e))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--lights, --setup, --noise, --truth-*, --track-e and --out-measurements are "
                    "for --synthetic runs");
  COH_TRY(st, load_grid(a, e));
  COH_TRY(st, load_options(a, e));
  if (a->manifest) {
    COH_TRY(st, coh_inverse_manifest_read(a->manifest, e->grid.nx, e->grid.ny, &e->ms));
    return COH_SUCCESS;
  }
  e->synthetic = 1;
  e->ms.lit_face = COH_DIFFUSION_BACK;
  if (a->setup && strcmp(a->setup, "back") && strcmp(a->setup, "front"))
    return bad("--setup", a->setup, "expected front or back");
  if (a->setup && !strcmp(a->setup, "front")) e->ms.lit_face = COH_DIFFUSION_FRONT;
  double l[2] = {4, 4};
  if (a->lights && !cli_numbers(a->lights, 'x', l, 2, 1))
    return bad("--lights", a->lights, "expected N or NxN");
  if (l[0] != l[1] || l[0] != floor(l[0]) || l[0] < 1 || l[0] > e->grid.nx || l[0] > e->grid.ny)
    return bad("--lights", a->lights, "expected N x N regions, 1 <= N <= the face's node counts");
  e->lights = (int)l[0];
  if (e->ms.lit_face == COH_DIFFUSION_FRONT && e->lights == 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "--setup front with --lights 1 lights the whole front face, leaving no pixel "
                    "that sees only multiple scattering: use --lights 2 or more, or --setup back");
  COH_TRY(st, load_truth(a, e));
cleanup:
  return st;
}

/* Counter-based standard normal noise (Box-Muller on two hashed uniforms). */
static double gaussian(unsigned seed, size_t i) {
  const double u1 = coh_hash_uniform(seed, 2 * (uint64_t)i) + 0.5 / 16777216.0;
  const double u2 = coh_hash_uniform(seed, 2 * (uint64_t)i + 1);
  return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

coh_status inverse_prepare(coh_ctx *ctx, const inverse_args *a, inverse_experiment *e) {
  if (!e->synthetic) return COH_SUCCESS;
  const size_t nf = (size_t)e->grid.nx * e->grid.ny;
  const int M = e->lights * e->lights;
  coh_inverse_measurements *ms = &e->ms;
  ms->count = M;
  ms->channels = 1;
  ms->nx = e->grid.nx;
  ms->ny = e->grid.ny;
  ms->light = malloc((size_t)M * nf * sizeof(float));
  ms->radiance = malloc((size_t)M * nf * sizeof(float));
  ms->mask = malloc((size_t)M * nf * sizeof(float));
  if (!ms->light || !ms->radiance || !ms->mask)
    return coh_fail(COH_ERROR_OUT_OF_MEMORY, "the synthetic measurements");
  coh_status st = coh_inverse_region_lights(&e->grid, e->lights, ms->light);
  if (st == COH_SUCCESS)
    st = coh_inverse_render(ctx, &e->grid, e->C, 1.0, ms->lit_face, e->truth_kappa, e->truth_mu, M,
                            ms->light, ms->radiance);
  if (st != COH_SUCCESS) return st;
  for (size_t q = 0; q < (size_t)M * nf; q++) {
    ms->mask[q] = ms->lit_face == COH_DIFFUSION_FRONT && ms->light[q] > 0.0f ? 0.0f : 1.0f;
    if (e->noise > 0.0) ms->radiance[q] *= (float)(1.0 + e->noise * gaussian(e->seed, q));
  }
  if (a->out_measurements) { /* created; all the maps and the manifest, or nothing */
    coh_output_dir *staged = NULL;
    st = coh_output_dir_open(a->out_measurements, &staged);
    if (st == COH_SUCCESS) st = coh_inverse_manifest_write(coh_output_dir_path(staged), ms, 0);
    st = coh_output_dir_finish(&staged, st);
  }
  return st;
}

void inverse_free(inverse_experiment *e) {
  free(e->truth_kappa);
  free(e->truth_mu);
  coh_inverse_measurements_free(&e->ms);
  memset(e, 0, sizeof *e);
}
