/* The coarsest level's exact solve: the level's matrix assembled densely in double on the host,
 * inverted by Cholesky (it is SPD: a Galerkin product of an SPD matrix), uploaded as doubles
 * (floats in a float-float plan). A few hundred unknowns at most (COH_MG_COARSEST_NODES), so n^3
 * work is negligible. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "diffusion/multigrid_internal.h"

/* The finest level (4 padded link planes) as a dense matrix. */
static void assemble7(const coh_mg_dims *lv, const float *L, double *M) {
  const int nx = lv->n[0], ny = lv->n[1], nz = lv->n[2];
  const size_t n = coh_mg_nodes(lv), pad = (size_t)coh_mg_pad(lv), plane = coh_mg_padded(lv);
  const size_t stride[3] = {1, (size_t)nx, (size_t)nx * ny};
  size_t p = 0;
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, p++) {
        const int at[3] = {i, j, k}, len[3] = {nx, ny, nz};
        M[p * n + p] += L[3 * plane + pad + p];
        for (int a = 0; a < 3; a++) {
          if (at[a] + 1 >= len[a]) continue;
          const size_t q = p + stride[a];
          const double g = L[a * plane + pad + p];
          M[p * n + q] -= g;
          M[q * n + p] -= g;
          M[p * n + p] += g;
          M[q * n + q] += g;
        }
      }
}

/* A 27-point level (a coarse stencil: 13 padded bfloat16 planes of upper entries and the row
 * sum) as a dense matrix. */
static void assemble27(const coh_mg_dims *lv, const void *A, double *M) {
  const int nx = lv->n[0], ny = lv->n[1], nz = lv->n[2];
  const size_t n = coh_mg_nodes(lv), pad = (size_t)coh_mg_pad(lv), plane = coh_mg_padded(lv);
  size_t p = 0;
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, p++)
        for (int t = 14; t < 27; t++) {
          const int dx = t % 3 - 1, dy = (t / 3) % 3 - 1, dz = t / 9 - 1;
          if (i + dx < 0 || i + dx >= nx || j + dy < 0 || j + dy >= ny || k + dz >= nz) continue;
          const size_t q =
              (size_t)(i + dx) + (size_t)nx * ((size_t)(j + dy) + (size_t)ny * (k + dz));
          const double a = coh_mg_a27(A, plane, t - 14, pad + p);
          M[p * n + q] = a;
          M[q * n + p] = a;
        }
  for (p = 0; p < n; p++) {
    double off = 0.0;
    for (size_t q = 0; q < n; q++)
      if (q != p) off += M[p * n + q];
    M[p * n + p] = coh_mg_a27(A, plane, 13, pad + p) - off;
  }
}

/* In place: M (SPD, n x n) becomes M^-1. Returns 0 when M is not positive definite. */
static int invert_spd(double *M, size_t n, double *work) {
  /* Cholesky M = L L^T into the lower triangle of work. */
  double *L = work;
  memset(L, 0, n * n * sizeof *L);
  for (size_t j = 0; j < n; j++) {
    double d = M[j * n + j];
    for (size_t k = 0; k < j; k++)
      d -= L[j * n + k] * L[j * n + k];
    if (!(d > 0.0)) return 0;
    d = sqrt(d);
    L[j * n + j] = d;
    for (size_t i = j + 1; i < n; i++) {
      double s = M[i * n + j];
      for (size_t k = 0; k < j; k++)
        s -= L[i * n + k] * L[j * n + k];
      L[i * n + j] = s / d;
    }
  }
  /* L^-1 (lower) into the upper triangle's mirror: Linv stored in M's lower triangle. */
  memset(M, 0, n * n * sizeof *M);
  for (size_t j = 0; j < n; j++) {
    M[j * n + j] = 1.0 / L[j * n + j];
    for (size_t i = j + 1; i < n; i++) {
      double s = 0.0;
      for (size_t k = j; k < i; k++)
        s -= L[i * n + k] * M[k * n + j];
      M[i * n + j] = s / L[i * n + i];
    }
  }
  /* M^-1 = L^-T L^-1: (i, j) = sum_{k >= max(i,j)} Linv[k][i] Linv[k][j]. */
  for (size_t i = 0; i < n; i++)
    for (size_t j = 0; j <= i; j++) {
      double s = 0.0;
      for (size_t k = i; k < n; k++)
        s += M[k * n + i] * M[k * n + j];
      work[i * n + j] = s;
      work[j * n + i] = s;
    }
  memcpy(M, work, n * n * sizeof *M);
  return 1;
}

coh_status coh_mg_coarsest_inverse(coh_diffusion_plan *plan, int c, coh_buffer *links) {
  coh_status st = COH_SUCCESS;
  const int L = plan->levels - 1;
  const coh_mg_dims *lv = &plan->level[L];
  const size_t n = coh_mg_nodes(lv), bytes = L == 0 ? 4 * coh_mg_padded(lv) * sizeof(float)
                                                    : coh_mg_stencil27_bytes(coh_mg_padded(lv));
  double *M = NULL, *work = NULL;
  float *A = NULL;
  if (n > 4096)
    return coh_fail(COH_ERROR_UNSUPPORTED,
                    "diffusion plan: the coarsest level %dx%dx%d is too large for a dense solve",
                    lv->n[0], lv->n[1], lv->n[2]);
  M = coh_calloc(n * n, sizeof *M, "the coarsest level's matrix");
  work = coh_calloc(n * n, sizeof *work, "the coarsest level's factor");
  A = coh_malloc(bytes, "the coarsest level's stencil");
  if (!M || !work || !A) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st,
          coh_buffer_read(plan->ctx, L == 0 ? links : plan->channel[c].stencil[L], 0, bytes, A));
  if (L == 0)
    assemble7(lv, A, M);
  else
    assemble27(lv, A, M);
  if (!invert_spd(M, n, work)) {
    st = coh_fail(COH_ERROR_INTERNAL,
                  "diffusion plan: the coarsest level (%dx%dx%d, channel %d) is not positive "
                  "definite",
                  lv->n[0], lv->n[1], lv->n[2], c);
    goto cleanup;
  }
  const size_t entry = coh_mg_inverse_entry_bytes(plan->wide);
  if (entry == sizeof(float)) { /* float-float plans: the inverse in float, in place */
    float *Mf = (float *)work;
    for (size_t i = 0; i < n * n; i++)
      Mf[i] = (float)M[i];
    memcpy(M, Mf, n * n * sizeof *Mf);
  }
  if (!plan->channel[c].inverse) /* kept across coh_diffusion_plan_set_material */
    COH_TRY(st, coh_mg_plan_buffer(plan, n * n * entry, &plan->channel[c].inverse));
  COH_TRY(st, coh_buffer_write(plan->ctx, plan->channel[c].inverse, 0, n * n * entry, M));
cleanup:
  free(M);
  free(work);
  free(A);
  return st;
}
