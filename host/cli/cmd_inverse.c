/* coh inverse: acquire kappa, mu volumes from front-face measurements (thesis §6.3; the library's
 * include/coh/inverse.h, docs/inverse.md) — from a manifest of measured maps, or as a synthetic
 * experiment that renders measurements of a known volume and reports the BSSRDF error E of the
 * recovery. Every input is checked before the first solve (exit 2 naming the option or file). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/cmd_inverse.h"

static const char details[] =
    "Synthetic: --synthetic NXxNYxNZ renders --lights N (N x N separately lit regions of the lit\n"
    "face) of the built-in volume (or --truth-kappa/--truth-mu FILES), with --noise S (relative\n"
    "Gaussian, seed --seed), then recovers it and reports E = sum (R'_d - R_d)^2 / sum R_d^2 over\n"
    "front-face pairs x_i != x_j (unit point lights at about --e-sources lattice nodes, every\n"
    "receiver). Front lighting excludes the directly lit pixels, so it needs N >= 2.\n"
    "Measured: --manifest FILE (JSON: setup, measurements with light, radiance, mask maps; see\n"
    "docs/inverse.md) with --grid and --spacing; RGB maps are solved channel by channel.\n"
    "The objective is normalised by sum L^2; the run stops when its data term (the regulariser\n"
    "left out) falls below --epsilon (the thesis' 1e-4) or after --max-iter NLCG iterations.\n"
    "--checkpoint FILE saves the whole state every --checkpoint-every iterations (atomically);\n"
    "--resume continues it bit-identically.";

int cmd_inverse(int argc, char **argv) {
  inverse_args a;
  memset(&a, 0, sizeof a);
  const cli_option options[] = {
      {"manifest", "FILE", &a.manifest, NULL, "measurements (JSON manifest)"},
      {"grid", "NX,NY,NZ", &a.grid, NULL, "node counts (with --manifest)"},
      {"spacing", "H|HX,HY,HZ", &a.spacing, NULL, "node spacing in mm (synthetic default 0.25)"},
      {"synthetic", "NXxNYxNZ", &a.synthetic, NULL, "run a synthetic experiment on this grid"},
      {"lights", "N|NxN", &a.lights, NULL, "lit regions per axis (synthetic; default 4)"},
      {"setup", "front|back", &a.setup, NULL, "lighting setup (synthetic; default back)"},
      {"noise", "S", &a.noise, NULL, "relative Gaussian noise on the measurements (default 0)"},
      {"seed", "S", &a.seed, NULL, "seed of the noise (default 1)"},
      {"truth-kappa", "FILE", &a.truth_kappa, NULL, "truth kappa volume (synthetic)"},
      {"truth-mu", "FILE", &a.truth_mu, NULL, "truth mu volume (synthetic)"},
      {"eta", "E", &a.eta, NULL, "refractive index for C (default 1.3)"},
      {"C", "VALUE", &a.C, NULL, "boundary constant C, overriding --eta"},
      {"lambda", "L", &a.lambda, NULL, "regulariser weight (default 1e-5)"},
      {"epsilon", "E", &a.epsilon, NULL, "stop when the data term < E (default 1e-4)"},
      {"max-iter", "N", &a.max_iter, NULL, "NLCG iterations (default 200)"},
      {"homogeneous-iter", "N", &a.homogeneous_iter, NULL, "homogeneous fit iterations (30)"},
      {"sigma-a0", "V", &a.sigma_a0, NULL, "homogeneous start sigma_a, 1/mm (default 0.05)"},
      {"sigma-s0", "V", &a.sigma_s0, NULL, "homogeneous start sigma_s', 1/mm (default 1)"},
      {"tol", "T", &a.tol, NULL, "relative residual of every solve (default 1e-6)"},
      {"recompute", NULL, NULL, &a.recompute, "keep no forward fields (less memory, slower)"},
      {"checkpoint", "FILE", &a.checkpoint, NULL, "write the run's state here"},
      {"checkpoint-every", "K", &a.checkpoint_every, NULL, "iterations between checkpoints (5)"},
      {"resume", NULL, NULL, &a.resume, "continue from --checkpoint"},
      {"e-sources", "K", &a.e_sources, NULL, "source points of E (default 64)"},
      {"track-e", "K", &a.track_e, NULL, "compute E every K iterations (synthetic)"},
      {"out-kappa", "FILE.npy", &a.out_kappa, NULL, "recovered kappa volume"},
      {"out-mu", "FILE.npy", &a.out_mu, NULL, "recovered mu volume"},
      {"out-measurements", "DIR", &a.out_measurements, NULL, "save the synthetic measurements"},
      {"out-picture", "FILE.png", &a.out_picture, NULL, "truth / homogeneous / recovered slices"},
      {"device", "D", &a.device, NULL, "cl:N, cl:TEXT or cpu-ref"},
      {"json", NULL, NULL, &a.json, "print the report as one JSON object"},
      {"quiet", NULL, NULL, &a.quiet, "no per-iteration progress on stderr"},
      {0}};
  const cli_command cmd = {"inverse",
                           "(--synthetic NXxNYxNZ | --manifest FILE --grid NX,NY,NZ --spacing H) "
                           "[options]",
                           "Acquire heterogeneous kappa, mu volumes from surface measurements "
                           "(inverse diffusion with adjoint gradients)",
                           details,
                           options,
                           0,
                           0};
  int n = 0;
  int rc = cli_parse(&cmd, argc, argv, NULL, &n);
  if (rc >= 0) return rc;
  inverse_experiment e;
  coh_status st = inverse_load(&a, &e);
  if (st != COH_SUCCESS) {
    inverse_free(&e);
    return cli_report("inverse", st);
  }
  coh_ctx *ctx = NULL;
  rc = cli_open_context("inverse", a.device, 0, &ctx);
  if (rc == 0) {
    st = inverse_prepare(ctx, &a, &e);
    if (st == COH_SUCCESS) st = inverse_run(ctx, &a, &e);
    rc = st == COH_SUCCESS ? 0 : cli_report("inverse", st);
  }
  inverse_free(&e);
  coh_ctx_destroy(&ctx);
  return rc;
}

int cli_inverse_demo(coh_ctx *ctx, const char *out_dir) {
  char picture[4096], kappa[4096], mu[4096];
  snprintf(picture, sizeof picture, "%s/inverse_material.png", out_dir);
  snprintf(kappa, sizeof kappa, "%s/inverse_kappa.npy", out_dir);
  snprintf(mu, sizeof mu, "%s/inverse_mu.npy", out_dir);
  inverse_args a;
  memset(&a, 0, sizeof a);
  a.synthetic = "40x40x8";
  a.spacing = "0.45";
  a.lights = "3";
  a.setup = "back";
  a.max_iter = "30";
  a.epsilon = "1e-5";
  a.track_e = "5";
  a.out_picture = picture;
  a.out_kappa = kappa;
  a.out_mu = mu;
  a.log = stdout;
  printf("\n== inverse diffusion: a 40x40x8 volume (18 x 18 x 3.2 mm) recovered from 9 back-lit "
         "images\n   (homogeneous fit, then adjoint-gradient NLCG; E: the BSSRDF error)\n");
  fflush(stdout);
  inverse_experiment e;
  coh_status st = inverse_load(&a, &e);
  if (st == COH_SUCCESS) st = inverse_prepare(ctx, &a, &e);
  if (st == COH_SUCCESS) st = inverse_run(ctx, &a, &e);
  inverse_free(&e);
  if (st == COH_SUCCESS)
    printf("  %s: front-layer sigma_s' (top) and sigma_a (bottom): truth | homogeneous fit | "
           "recovered\n  %s, %s: the recovered volumes\n",
           picture, kappa, mu);
  return st;
}
