/* coh diffuse: solve the diffusion equation on a regular grid (include/coh/diffusion.h,
 * docs/diffusion-solver.md) and write fluence, face radiance, exitance and R_d profiles. Inputs
 * are parsed and checked before any solve; every problem is reported with exit code 2 naming the
 * option or file. Outputs are written atomically by the I/O module. */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli/cli.h"
#include "cli/cmd_diffuse.h"

static const char details[] =
    "Material: --sigma-a and --sigma-s (reduced scattering, 1/mm), each a VALUE or a FILE.npy, or\n"
    "--kappa FILE.npy --mu FILE.npy (kappa = 1/(3(sigma_a+sigma_s')) mm, mu = sigma_a 1/mm).\n"
    "Volumes are npy of shape (NZ,NY,NX) or (NZ,NY,NX,3) for RGB (any float or integer dtype,\n"
    "C or Fortran order, either byte order; read as float32); z = 0 is the front.\n"
    "Light L_i (irradiance transmitted into the medium) on the --face: uniform (1), spot:X,Y,R\n"
    "(1 inside the disc, mm), point:X,Y (unit flux into the nearest face node), none, or a FILE\n"
    "(npy, EXR or PNG map of shape (NY,NX)). It enters (--inject) as the collided beam below the\n"
    "face (default), as a buried source or (boundary) through phi + 2 C kappa dphi/dn =\n"
    "4 L_i/(1-F_dr); C = (1+F_dr)/(1-F_dr) from --eta (Groenhuis, C(1.3) = 2.60) or --C.\n"
    "Outputs on --out-face: radiance L_d = (1/4pi)[(1+1/C) phi - 4 L_i/(1+F_dr)] (eq. 8.9 with\n"
    "F_t = 1; L_i = 0 unless --inject boundary), exitance J = phi/(2C) - L_i/C, negative values\n"
    "clamped to 0 and counted in the report, as npy, EXR (raw\n"
    "values) or PNG (scaled by the map's maximum); --out-rd writes rows (r_mm, R_d, J) along +x\n"
    "from the point light or source on the out-face (RGB: r, R_d x3, J x3), R_d of eq. 8.10 for\n"
    "unit incident flux (unit power for a source).";

int cmd_diffuse(int argc, char **argv) {
  diffuse_args a;
  memset(&a, 0, sizeof a);
  const cli_option options[] = {
      {"grid", "NX,NY,NZ", &a.grid, NULL, "node counts (default: from the material files)"},
      {"spacing", "H|HX,HY,HZ", &a.spacing, NULL, "node spacing in mm (default 1)"},
      {"sigma-a", "V|FILE", &a.sigma_a, NULL, "absorption coefficient, 1/mm"},
      {"sigma-s", "V|FILE", &a.sigma_s, NULL, "reduced scattering coefficient, 1/mm"},
      {"kappa", "FILE", &a.kappa, NULL, "diffusion coefficient volume, mm (with --mu)"},
      {"mu", "FILE", &a.mu, NULL, "absorption volume, 1/mm (with --kappa)"},
      {"eta", "E", &a.eta, NULL, "refractive index for C (default 1.3)"},
      {"C", "VALUE", &a.C, NULL, "boundary constant C, overriding --eta"},
      {"light", "SPEC", &a.light, NULL, "uniform | spot:X,Y,R | point:X,Y | none | FILE"},
      {"inject", "MODE", &a.inject, NULL,
       "how the light enters: exponential (default: the collided beam, sigma_s' L_i "
       "exp(-sigma_t' z)), buried (the dipole's source at 1/sigma_t') or boundary (eq. 8.8)"},
      {"source", "SPEC", &a.source, NULL, "point:X,Y,Z[,P] | FILE.npy (density per mm^3)"},
      {"face", "front|back", &a.face, NULL, "the lit face (default front, z = 0)"},
      {"out-face", "front|back", &a.out_face, NULL, "the face of the outputs (default front)"},
      {"solver", "NAME", &a.solver, NULL,
       "vcycle | fmg | pcg | fmg-pcg (default fmg-pcg: PCG from the full-multigrid start)"},
      {"precision", "P", &a.precision, NULL,
       "auto | double | float-float: of phi and its residual (default auto: double where the "
       "device has fp64)"},
      {"tol", "T", &a.tol, NULL, "relative residual to reach (default 1e-6)"},
      {"max-cycles", "N", &a.max_cycles, NULL, "V-cycles or PCG iterations (default 100)"},
      {"warm", "FILE.npy", &a.warm, NULL, "initial phi (shape of --out-phi)"},
      {"out-phi", "FILE.npy", &a.out_phi, NULL, "fluence volume"},
      {"out-radiance", "FILE", &a.out_radiance, NULL, "radiance on the out-face (npy/EXR/PNG)"},
      {"out-exitance", "FILE", &a.out_exitance, NULL, "exitance on the out-face (npy/EXR/PNG)"},
      {"out-rd", "FILE.npy", &a.out_rd, NULL, "R_d profile rows (point light or source)"},
      {"device", "D", &a.device, NULL, "cl:N, cl:TEXT or cpu-ref"},
      {"json", NULL, NULL, &a.json, "print the report as one JSON object"},
      {"profile", NULL, NULL, &a.profile, "print a per-op timing table at the end"},
      {0}};
  const cli_command cmd = {"diffuse",
                           "[--grid NX,NY,NZ] (--sigma-a V --sigma-s V | --kappa F --mu F) "
                           "[options]",
                           "Solve the diffusion equation with Robin boundaries on a regular grid "
                           "(multigrid) and write fluence, radiance, exitance and R_d.",
                           details,
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;

  diffuse_problem pb;
  memset(&pb, 0, sizeof pb);
  coh_ctx *ctx = NULL;
  int st = diffuse_load(&a, &pb); /* every input checked here, before a device is opened */
  if (st != COH_SUCCESS) {
    rc = cli_report("diffuse", st);
    goto done;
  }
  if ((rc = cli_open_context("diffuse", a.device, a.profile, &ctx))) goto done;
  st = diffuse_run(ctx, &a, &pb);
  if (st != COH_SUCCESS) rc = cli_report("diffuse", st);
done:
  diffuse_free(&pb);
  coh_ctx_destroy(&ctx);
  return rc;
}
