/* Internal: the kernel Nyström plan, its ops and the helpers the module's files share. */
#ifndef COH_NYSTROM_INTERNAL_H
#define COH_NYSTROM_INTERNAL_H

#include <stddef.h>

#include "coh/nystrom.h"
#include "coh/selftest.h"
#include "runtime/op.h"

/* kernel modes of the map ops */
#define NYS_MODE_POWER 1
#define NYS_MODE_IDENTITY 0

/* Device results of the map ops against their double references, |y - y_ref| / max(eps |y_ref|,
 * FLT_MIN): the kernel's power function is within about 2 + exponent/2 ulp (its comment), the
 * forward map's input rounding adds exponent/2; results below FLT_MIN may flush to 0. */
#define NYS_MAP_TOL_ULP(exponent) (24.0 + 2.0 * (exponent))

typedef struct nys_channel {
  double gamma;           /* the kernel's gamma (1 for identity) */
  double gamma_objective; /* eq. 5.9's minimiser (0 when gamma was fixed) */
  double scale;           /* largest sampled entry: data are divided by it before f */
  int k;                  /* kept rank */
  float *m;               /* c x k: V_k Sigma_k^-1/2 */
  float *rf;              /* k x n: Sigma_k^-1/2 U_k^T f(R) */
  double e_r, e_s, g;
  int rank95;
  double rcond, cv_error;
} nys_channel;

struct coh_nystrom_plan {
  coh_ctx *ctx;
  coh_nystrom_options opt;
  coh_nystrom_gemm route; /* resolved: HOST_BLAS or CLBLAST */
  int m, n, c, r, channels, reciprocal;
  const float *columns; /* caller's, or NULL with a reader */
  coh_nystrom_row_reader reader;
  void *reader_user;
  int *col_index; /* copies */
  int *row_index;
  nys_channel ch[COH_NYSTROM_MAX_CHANNELS];
  coh_nystrom_plan_info info;
};

/* plan.c: rows [row0, row0+count) of C (count x c x channels): a pointer into the caller's
 * columns, or tmp filled by the reader. */
coh_status nys_column_rows(const coh_nystrom_plan *plan, int row0, int count, float *tmp,
                           const float **rows);

/* truncation.c: the relative threshold of f(A)^+ by held-out sampled rows (see there). */
#define NYS_RCOND_FALLBACK 1e-3 /* when nothing can be held out (r < 2, every column sampled) */
typedef struct nys_cv_input {
  int r, c, nv;      /* sampled rows, sampled columns, validation columns (unsampled) */
  const double *fa;  /* r x c: f(A) */
  const double *frv; /* r x nv: f(R) on the validation columns */
  const double *tv;  /* r x nv: R there, clamped at 0 (the T domain) */
  double gamma, scale;
  int power;
} nys_cv_input;
/* The folds' work arrays, sized for r x c sampled and nv validation columns: made once and reused
 * by every nys_choose_rcond of that shape (the held-out gamma search calls it per gamma). */
typedef struct nys_cv_scratch nys_cv_scratch;
coh_status nys_cv_scratch_create(int r, int c, int nv, nys_cv_scratch **scratch);
void nys_cv_scratch_destroy(nys_cv_scratch **scratch); /* accepts NULL */
coh_status nys_choose_rcond(const nys_cv_input *in, nys_cv_scratch *scratch, double *rcond,
                            double *cv_error);

/* kernel_estimate.c */
coh_status nys_estimate_resolve(const coh_nystrom_estimate_options *in,
                                coh_nystrom_estimate_options *out);
coh_status nys_svd_values(double *a, int rows, int cols, double *sigma); /* a is overwritten */

/* map_ops.c: the two ops of kernels/nystrom_map.cl.
 * forward: dst[e] = f(max(src[e * channels + channel], 0) * inv_scale), e < count
 * inverse: dst[e * channels + channel] = scale * f^-1(src[e]), e < count; f^-1(v) = max(v, 0)^(1/g)
 *          in power mode, v in identity mode. */
coh_status nys_forward_enqueue(coh_ctx *ctx, coh_buffer *src, coh_buffer *dst, size_t count,
                               int channels, int channel, int mode, float gamma, float inv_scale,
                               cl_uint wait_count, const cl_event *wait_list);
coh_status nys_inverse_enqueue(coh_ctx *ctx, coh_buffer *src, coh_buffer *dst, size_t count,
                               int channels, int channel, int mode, float inv_gamma, float scale,
                               cl_uint wait_count, const cl_event *wait_list);
coh_status nys_forward_ref(const coh_arg *args, const coh_range *range);
coh_status nys_inverse_ref(const coh_arg *args, const coh_range *range);

/* gemm.c: C (M x N) = A (M x K) B (K x N), row major, through the plan's route. An operand is a
 * device buffer (with a float offset) or host memory (host-BLAS route only). */
typedef struct nys_operand {
  coh_buffer *buf;
  float *host;
  size_t offset; /* floats */
} nys_operand;
coh_status nys_gemm(coh_ctx *ctx, coh_nystrom_gemm route, int M, int N, int K, nys_operand a,
                    nys_operand b, nys_operand c, cl_event *done);
const char *nys_route_name(coh_nystrom_gemm route);
coh_status nys_route_resolve(coh_ctx *ctx, coh_nystrom_gemm requested, coh_nystrom_gemm *route);
/* A buffer the host can map cheaply (CL_MEM_ALLOC_HOST_PTR on OpenCL). */
coh_status nys_host_buffer(coh_ctx *ctx, size_t bytes, coh_buffer **buf);
/* Before any BLAS or LAPACK call: COH_ERROR_OUT_OF_MEMORY naming `what` when the address-space
 * limit cannot hold OpenBLAS's work buffers (one thread is used when only one fits). */
coh_status nys_blas_ready(const char *what);

#endif
