/* The op inverse.gradient: per-node sums of the adjoint gradient (kernels/inverse_gradient.cl). */
#include "core/error.h"
#include "inverse/inverse_internal.h"

static const coh_arg_kind gradient_sig[] = {
    COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_BUFFER, COH_ARG_I32,
    COH_ARG_I32,    COH_ARG_I32,    COH_ARG_F64,    COH_ARG_F64,    COH_ARG_F64};
static const coh_op gradient_op = {.name = "inverse.gradient",
                                   .program = "inverse_gradient.cl",
                                   .kernel = "coh_inverse_gradient",
                                   .arg_count = sizeof gradient_sig / sizeof gradient_sig[0],
                                   .signature = gradient_sig,
                                   .reference = coh_inverse_gradient_ref,
                                   .needs_fp64 = 1};

static size_t round_up(size_t n, size_t m) { return (n + m - 1) / m * m; }

coh_status coh_inverse_gradient_enqueue(coh_ctx *ctx, const coh_grid *g, coh_buffer *kappa,
                                        coh_buffer *phi, coh_buffer *psi, coh_buffer *gk,
                                        coh_buffer *gm) {
  const size_t n = coh_grid_nodes(g);
  if (coh_buffer_size(kappa) < n * sizeof(float) || coh_buffer_size(phi) < n * sizeof(double) ||
      coh_buffer_size(psi) < n * sizeof(double) || coh_buffer_size(gk) < n * sizeof(double) ||
      coh_buffer_size(gm) < n * sizeof(double))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "inverse gradient: a buffer is smaller than the %dx%dx%d grid", g->nx, g->ny,
                    g->nz);
  const coh_arg args[] = {COH_ARG_BUF(kappa),    COH_ARG_BUF(phi),     COH_ARG_BUF(psi),
                          COH_ARG_BUF(gk),       COH_ARG_BUF(gm),      COH_ARG_INT(g->nx),
                          COH_ARG_INT(g->ny),    COH_ARG_INT(g->nz),   COH_ARG_DOUBLE(g->hx),
                          COH_ARG_DOUBLE(g->hy), COH_ARG_DOUBLE(g->hz)};
  const coh_range range = {
      .dims = 3,
      .global = {round_up((size_t)g->nx, 16), round_up((size_t)g->ny, 4), (size_t)g->nz},
      .local = {16, 4, 1}};
  /* bytes: kappa, phi, psi read; gk, gm read and written */
  return coh_op_enqueue(ctx, &gradient_op, args, &range, n * (4 + 8 + 8 + 32), 0, NULL, NULL);
}
