/* Kernel Nyström reconstruction of light transport matrices (thesis ch.5).
 *
 * T is m x n (m pixels, n lights; b = T l). From c sampled columns C = T[:, J] (m x c), r sampled
 * rows R = T[I, :] (r x n) and their intersection A = T[I, J] = C[I, :] (r x c) the method picks a
 * light transport kernel f(x) = x^gamma from A (eq. 5.7-5.9), reconstructs the kernel matrix
 * K = f(T) ~ f(C) f(A)^+ f(R) (eq. 5.3 for these shapes) and returns T = f^-1(K) elementwise.
 * See docs/nystrom.md for every rule stated here (normalisation, bins, floor, truncation).
 *
 * Layout: C order everywhere; with channels = 3 (RGB) the channel is the fastest index:
 * columns[(i * c + j) * channels + ch], rows[(i * n + j) * channels + ch], and each channel is its
 * own matrix with its own gamma. Indices are 0-based.
 *
 * Plans (FFTW style): coh_nystrom_plan_create does everything that depends only on the samples
 * (kernel estimation, the truncated pseudo-inverse of f(A), the factor from R), then the plan
 * serves any number of block, selection, streaming and relighting requests. */
#ifndef COH_NYSTROM_H
#define COH_NYSTROM_H

#include <stddef.h>
#include <stdint.h>

#include "coh/context.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COH_NYSTROM_MAX_CHANNELS 3

/* ---- kernel estimation (eq. 5.7-5.9) ----------------------------------------------------------
 */

typedef struct coh_nystrom_estimate_options {
  int bins;             /* histogram bins of p(x) over [0, 1]; default 1000 */
  double x_floor;       /* 1/f'(x) is evaluated at max(bin centre, x_floor); default 1e-3 */
  double gamma_min;     /* search interval, default [1e-3, 1e3] (thesis), searched in log(gamma) */
  double gamma_max;     /*   */
  double log_tolerance; /* golden section stops when the log(gamma) bracket is narrower; 1e-4 */
} coh_nystrom_estimate_options;

typedef struct coh_nystrom_kernel_fit {
  double gamma;        /* the minimiser of g found */
  double rank_factor;  /* e_r = ||f(A)||_* / ||f(A)||_2 at gamma (eq. 5.7) */
  double slope_factor; /* e_s = int 1/f'(x) p(x) dx at gamma (eq. 5.8) */
  double objective;    /* g = e_r e_s (eq. 5.9) */
  int rank95;          /* singular values of f(A) holding 95% of sum sigma^2 (thesis 5.4.1) */
  int evaluations;     /* objective evaluations (one SVD each) */
} coh_nystrom_kernel_fit;

COH_API void coh_nystrom_estimate_defaults(coh_nystrom_estimate_options *options);

/* e_r and e_s of f(x) = x^gamma on the block a (r x c x channels, channel `channel`). Entries are
 * clamped at 0 and normalised by the block's largest entry (x = a_ij / max a). options may be
 * NULL (defaults). COH_ERROR_BAD_INPUT for NaN/Inf entries or an all-zero block. */
COH_API coh_status coh_nystrom_objective(const float *a, int r, int c, int channels, int channel,
                                         double gamma, const coh_nystrom_estimate_options *options,
                                         double *rank_factor, double *slope_factor);

/* Golden-section search of g(gamma) in log space over [gamma_min, gamma_max] (eq. 5.9). */
COH_API coh_status coh_nystrom_estimate_kernel(const float *a, int r, int c, int channels,
                                               int channel,
                                               const coh_nystrom_estimate_options *options,
                                               coh_nystrom_kernel_fit *fit);

/* Singular values (descending) of a rows x cols matrix (float, C order, leading dimension ld), in
 * double through LAPACK; sigma holds min(rows, cols) values. */
COH_API coh_status coh_nystrom_singular_values(const float *a, int rows, int cols, size_t ld,
                                               double *sigma);
/* Smallest k with sigma_1^2 + ... + sigma_k^2 >= energy * sum sigma^2 (energy in (0, 1]). */
COH_API int coh_nystrom_rank_at_energy(const double *sigma, int count, double energy);

/* ---- samples ------------------------------------------------------------------------------------
 */

/* Reads rows [row0, row0 + count) of the sampled columns C (count x c x channels floats). Used for
 * out-of-core plans: the plan calls it for the rows of A at creation and for every row block
 * later. Must be safe to call repeatedly and in any order. */
typedef coh_status (*coh_nystrom_row_reader)(void *user, int row0, int count, float *dst);
/* Receives consecutive row blocks of a result (count x width x channels floats, row0 ascending). */
typedef coh_status (*coh_nystrom_row_writer)(void *user, int row0, int count, const float *src);

typedef struct coh_nystrom_samples {
  int m, n;     /* T is m x n */
  int channels; /* 1 or 3 */
  int c;        /* sampled columns */
  const int *col_index;
  const float *columns; /* m x c x channels; NULL when column_reader is given */
  coh_nystrom_row_reader column_reader;
  void *column_reader_user;
  /* Sampled rows. Reciprocity (m == n, pixels and lights are the same surface points, T
   * symmetric): leave rows and row_index NULL and r = 0; the plan takes I = J and R = C^T. */
  int r;
  const int *row_index;
  const float *rows; /* r x n x channels */
} coh_nystrom_samples;

/* ---- plans --------------------------------------------------------------------------------------
 */

typedef enum coh_nystrom_kernel {
  COH_NYSTROM_KERNEL_POWER = 0,    /* f(x) = x^gamma: kernel Nyström */
  COH_NYSTROM_KERNEL_IDENTITY = 1, /* f(x) = x: plain Nyström, T ~ C A^+ R, no output clamp */
} coh_nystrom_kernel;

typedef enum coh_nystrom_gemm {
  COH_NYSTROM_GEMM_AUTO = 0,      /* host BLAS on cpu-ref and CPU OpenCL devices, else CLBlast */
  COH_NYSTROM_GEMM_HOST_BLAS = 1, /* OpenBLAS sgemm on host memory (mapped buffers on OpenCL) */
  COH_NYSTROM_GEMM_CLBLAST = 2,   /* CLBlastSgemm on the context's queue (OpenCL only) */
} coh_nystrom_gemm;

typedef enum coh_nystrom_negatives {
  COH_NYSTROM_NEGATIVE_CLAMP = 0,  /* sampled entries < 0 become 0 and are counted */
  COH_NYSTROM_NEGATIVE_REFUSE = 1, /* COH_ERROR_BAD_INPUT naming the first one */
} coh_nystrom_negatives;

/* How an estimated gamma is chosen (a fixed gamma[ch] > 0 overrides both). The default is the one
 * that measured better (docs/defaults.md, note N1; docs/nystrom.md, "Results" and "Defaults"). */
typedef enum coh_nystrom_gamma_rule {
  /* eq. 5.9's minimiser or a gamma of the grid 10^-3 .. 1 (quarter decades), whichever predicts
   * held-out sampled rows best (the held-out folds of the truncation choice); needs r >= 2 and
   * unsampled columns, else falls back to eq. 5.9. The default: below eq. 5.9's error on every
   * noise-free transport of docs/nystrom.md's "Results" (50 spread samples; with 2% noise eq. 5.9
   * was lower, 3.16% against 3.20%); tests/nystrom/test_defaults.c checks that its error is at
   * most 1.02x eq. 5.9's */
  COH_NYSTROM_GAMMA_HELDOUT = 0,
  COH_NYSTROM_GAMMA_OBJECTIVE = 1, /* eq. 5.9: golden-section minimum of g = e_r e_s (the thesis) */
} coh_nystrom_gamma_rule;

typedef struct coh_nystrom_options {
  coh_nystrom_kernel kernel;
  double gamma[COH_NYSTROM_MAX_CHANNELS]; /* > 0: fixed gamma; 0: estimated per channel */
  /* Singular values of f(A) at or below rcond * sigma_max are dropped. 0 (the default): chosen
   * per channel by holding out sampled rows (docs/nystrom.md), which also estimates the error. */
  double rcond;
  coh_nystrom_estimate_options estimate;
  coh_nystrom_gemm gemm;
  coh_nystrom_negatives negatives;
  int block_rows;     /* rows per block; 0: block_bytes / (4 * output width), at least 1 */
  size_t block_bytes; /* output bytes per channel per block when block_rows is 0; default 2 MiB */
  coh_nystrom_gamma_rule gamma_rule;
} coh_nystrom_options;

COH_API void coh_nystrom_options_default(coh_nystrom_options *options);

typedef struct coh_nystrom_plan coh_nystrom_plan;

typedef struct coh_nystrom_plan_info {
  int m, n, r, c, channels, reciprocal;
  coh_nystrom_kernel kernel;
  double gamma[COH_NYSTROM_MAX_CHANNELS];
  double objective_gamma[COH_NYSTROM_MAX_CHANNELS]; /* eq. 5.9's minimiser; 0 if gamma was fixed */
  double rank_factor[COH_NYSTROM_MAX_CHANNELS];     /* e_r of f(A) at gamma */
  double slope_factor[COH_NYSTROM_MAX_CHANNELS];    /* e_s at gamma */
  double objective[COH_NYSTROM_MAX_CHANNELS];
  int rank_kept[COH_NYSTROM_MAX_CHANNELS]; /* singular values of f(A) kept by rcond */
  int rank95[COH_NYSTROM_MAX_CHANNELS];
  double rcond[COH_NYSTROM_MAX_CHANNELS];    /* the truncation used */
  double cv_error[COH_NYSTROM_MAX_CHANNELS]; /* held-out relative error (NaN if not chosen so) */
  double scale[COH_NYSTROM_MAX_CHANNELS];    /* largest sampled entry: data are divided by it */
  size_t negatives_clamped;                  /* sampled entries < 0 set to 0 (C, R and A) */
  double most_negative;                      /* the smallest of them (0 when none) */
  double a_mismatch;      /* max |C[I,:] - R[:,J]| / scale over channels (0 when reciprocal) */
  const char *gemm_route; /* "host-blas" or "clblast" */
  int block_rows;         /* for full-width requests */
  size_t resident_bytes;  /* host bytes the plan holds (factors, A) */
  double plan_seconds;
} coh_nystrom_plan_info;

/* Validates the samples (shapes, indices in range and not duplicated, NaN/Inf refused, negatives
 * per options) and builds the plan on ctx. The plan refers to samples->columns (or the reader)
 * until destroyed; rows are not kept. options may be NULL (defaults). */
COH_API coh_status coh_nystrom_plan_create(coh_ctx *ctx, const coh_nystrom_samples *samples,
                                           const coh_nystrom_options *options,
                                           coh_nystrom_plan **plan);
COH_API void coh_nystrom_plan_destroy(coh_nystrom_plan **plan);
COH_API const coh_nystrom_plan_info *coh_nystrom_plan_get_info(const coh_nystrom_plan *plan);

/* Timings of one request. GEMM and inverse map are timed separately (host wall clock around each,
 * with the device finished), io is reading C blocks and handing result blocks to the writer. */
typedef struct coh_nystrom_stats {
  double seconds, gemm_seconds, map_seconds, io_seconds;
  double gemm_flops; /* 2 b k (c + width) per block and channel */
  size_t rows, blocks;
} coh_nystrom_stats;

/* Rows [row0, row0+nrows) x columns [col0, col0+ncols) of T into out (nrows x ncols x channels). */
COH_API coh_status coh_nystrom_reconstruct_block(coh_nystrom_plan *plan, int row0, int nrows,
                                                 int col0, int ncols, float *out,
                                                 coh_nystrom_stats *stats);
/* T[rows, cols] for index lists (any order, repeats allowed) into out (nr x nc x channels). */
COH_API coh_status coh_nystrom_reconstruct_selection(coh_nystrom_plan *plan, const int *rows,
                                                     int nr, const int *cols, int nc, float *out,
                                                     coh_nystrom_stats *stats);
/* T[row0:row0+nrows, col0:col0+ncols] in blocks of block_rows rows (0: the plan's), handed to
 * writer in order with row numbers counted from row0 (the writer's first block is row 0). Only a
 * few blocks are held at a time (docs/nystrom.md gives the bytes per row). */
COH_API coh_status coh_nystrom_reconstruct_stream(coh_nystrom_plan *plan, int row0, int nrows,
                                                  int col0, int ncols, int block_rows,
                                                  coh_nystrom_row_writer writer, void *user,
                                                  coh_nystrom_stats *stats);
/* Host bytes one block row of a request costs on ctx's device type (buffers of host-memory
 * devices counted), for choosing block_rows under a memory bound. */
COH_API size_t coh_nystrom_bytes_per_block_row(const coh_nystrom_plan *plan, int ncols,
                                               int streamed_columns);
/* B = T L for q light vectors without forming T: lights is n x q x channels, out m x q x channels
 * (each channel of B from the same channel of T and L). Row blocks of T are reconstructed on the
 * device, multiplied by L and dropped. */
COH_API coh_status coh_nystrom_relight(coh_nystrom_plan *plan, const float *lights, int q,
                                       int block_rows, float *out, coh_nystrom_stats *stats);

/* ---- errors (thesis 5.4.1) ----------------------------------------------------------------------
 */

/* sqrt(sum (t - a)^2 / sum t^2) over count values; NaN when sum t^2 is 0. */
COH_API double coh_nystrom_relative_error(const float *truth, const float *approx, size_t count);
/* Eq. 5.10: the same over the unsampled block (rows not in row_index, columns not in col_index)
 * of m x n x channels matrices. */
COH_API double coh_nystrom_unsampled_error(const float *truth, const float *approx, int m, int n,
                                           int channels, const int *row_index, int r,
                                           const int *col_index, int c);

/* ---- streaming .npy (out of core) ---------------------------------------------------------------
 */

/* A float32 C-order .npy matrix of shape (rows, cols) or (rows, cols, channels), read by row
 * blocks without loading it. */
typedef struct coh_nystrom_npy_reader coh_nystrom_npy_reader;
COH_API coh_status coh_nystrom_npy_open(const char *path, coh_nystrom_npy_reader **reader);
COH_API void coh_nystrom_npy_shape(const coh_nystrom_npy_reader *reader, int *rows, int *cols,
                                   int *channels);
/* A coh_nystrom_row_reader: user is the reader. */
COH_API coh_status coh_nystrom_npy_read_rows(void *reader, int row0, int count, float *dst);
COH_API void coh_nystrom_npy_close(coh_nystrom_npy_reader **reader);

/* Writes a float32 .npy of shape (rows, cols[, channels]) block by block to a temporary file that
 * commit renames into place; abort (or destroy without commit) removes it. */
typedef struct coh_nystrom_npy_writer coh_nystrom_npy_writer;
COH_API coh_status coh_nystrom_npy_create(const char *path, int rows, int cols, int channels,
                                          coh_nystrom_npy_writer **writer);
/* A coh_nystrom_row_writer: user is the writer; blocks must arrive in row order. */
COH_API coh_status coh_nystrom_npy_write_rows(void *writer, int row0, int count, const float *src);
COH_API coh_status coh_nystrom_npy_commit(coh_nystrom_npy_writer **writer);
COH_API void coh_nystrom_npy_abort(coh_nystrom_npy_writer **writer);

/* ---- a folder of images with a JSON manifest
 * ----------------------------------------------------- */

/* DIR/manifest.json: {"pixels": [W, H], "lights": [W, H], "columns": [{"index": j, "image":
 * "file.exr"}, ...], "rows": [{"index": i, "image": "file.exr"}, ...]}. A column image (the object
 * lit at point j) is W x H on the pixel grid; a row image is on the light grid. No "rows":
 * reciprocal sampling. Images: EXR (linear) or anything OpenImageIO reads (8-bit decoded from
 * sRGB); grey, or RGB (alpha dropped), as the first image. */
typedef struct coh_nystrom_folder coh_nystrom_folder;
typedef struct coh_nystrom_folder_info {
  int m, n, channels;
  int pixel_w, pixel_h, light_w, light_h;
  int c, r;             /* images listed */
  const int *col_index; /* c indices in manifest order */
  const int *row_index; /* r indices, NULL when reciprocal */
} coh_nystrom_folder_info;
COH_API coh_status coh_nystrom_folder_open(const char *dir, coh_nystrom_folder **folder);
COH_API void coh_nystrom_folder_close(coh_nystrom_folder **folder);
COH_API const coh_nystrom_folder_info *
coh_nystrom_folder_get_info(const coh_nystrom_folder *folder);
/* A coh_nystrom_fetch_fn (user = the folder): loads the images of the given indices, which must be
 * listed in the manifest (use the info's indices as the adaptive driver's candidates). */
COH_API coh_status coh_nystrom_folder_fetch(void *folder, const int *cols, int nc, float *col_data,
                                            const int *rows, int nr, float *row_data);

/* ---- sampling patterns --------------------------------------------------------------------------
 */

/* Where c columns (lights on a light_w x light_h grid) and r rows (pixels on a pixel_w x pixel_h
 * grid) are sampled; both grids span the same rectangle, as in the synthetic generator:
 *   RANDOM     distinct lights and, independently, distinct pixels in seeded random orders (the
 *              thesis' validation, 5.4.1);
 *   COLOCATED  random lights; row s is the free pixel nearest light s (s < c; further rows random),
 *              so A = T[I, J] holds the transport's peaks on its diagonal, as reciprocal sampling;
 *   SPREAD     lights by farthest-point sampling from a seeded random start (every prefix is spread
 *              over the grid), rows colocated;
 *   CVT        the spread lights relaxed by Lloyd's iteration into a centroidal Voronoi
 *              tessellation of the light grid (each light at the centroid of the grid points
 *              nearest to it, snapped to a free grid point), listed in farthest-point order among
 *              themselves; rows colocated. Covers the grid more evenly than SPREAD (lower mean
 *              distance to the nearest sample); costs O(64 n c).
 * r = 0 (row_index NULL): columns only (reciprocal sampling). */
typedef enum coh_nystrom_pattern {
  COH_NYSTROM_PATTERN_RANDOM,
  COH_NYSTROM_PATTERN_COLOCATED,
  COH_NYSTROM_PATTERN_SPREAD,
  COH_NYSTROM_PATTERN_CVT
} coh_nystrom_pattern;
COH_API coh_status coh_nystrom_pick_samples(int pixel_w, int pixel_h, int light_w, int light_h,
                                            coh_nystrom_pattern pattern, uint32_t seed, int c,
                                            int *col_index, int r, int *row_index);
COH_API const char *coh_nystrom_pattern_name(coh_nystrom_pattern pattern);

/* ---- synthetic transport ------------------------------------------------------------------------
 */

/* Generators of full transport matrices whose entries are closed forms of (i, j), so sampled
 * columns, rows and the full matrix agree exactly. SPEC is KIND:key=value,...
 *   dipole:pixels=64x64,lights=32x32,spacing=0.25,sigma_a=0.01,sigma_s=1.0,eta=1.3,
 *          texture=0.3,hetero=0.0,noise=0,mnoise=0,seed=1
 *     T_ij = t(x_i) t(y_j) R_d(|x_i - y_j|) with the dipole R_d of Jensen et al. 2001 between a
 *     pixel grid and a light grid over the same square (pixel spacing in mm); t a smooth texture
 *     of the given contrast; hetero varies sigma_a in space (pair value: mean of both ends);
 *     sigma_a=a/b/c gives RGB. Symmetric when the two grids are equal.
 *   lowrank:m=1024,n=1024,k=8,p=2,noise=0,mnoise=0,seed=1
 *     T = (U V^T)^p elementwise with U, V uniform in [0, 1] (rank of f(T) at gamma = 1/p: k).
 *   noise: additive, standard deviation relative to the largest entry (may make entries < 0);
 *   mnoise: multiplicative, T_ij (1 + mnoise z_ij). z is a hash of (seed, i, j), symmetric when T
 *   is. */
typedef struct coh_nystrom_synthetic coh_nystrom_synthetic;
typedef struct coh_nystrom_synthetic_info {
  int m, n, channels, symmetric;
  int pixel_w, pixel_h, light_w, light_h;    /* grids (lowrank: m x 1 and n x 1) */
  double sigma_tr[COH_NYSTROM_MAX_CHANNELS]; /* dipole: effective transport coefficient, 1/mm */
  double spacing_mm;                         /* dipole: pixel spacing */
  double max_entry;                          /* largest noise-free entry (noise scale) */
} coh_nystrom_synthetic_info;

COH_API coh_status coh_nystrom_synthetic_create(const char *spec, coh_nystrom_synthetic **gen);
COH_API void coh_nystrom_synthetic_destroy(coh_nystrom_synthetic **gen);
COH_API const coh_nystrom_synthetic_info *
coh_nystrom_synthetic_get_info(const coh_nystrom_synthetic *gen);
/* T[row0:row0+nrows, col0:col0+ncols] into out (nrows x ncols x channels). */
COH_API coh_status coh_nystrom_synthetic_block(const coh_nystrom_synthetic *gen, int row0,
                                               int nrows, int col0, int ncols, float *out);
/* T[:, idx] into out (m x count x channels) and T[idx, :] into out (count x n x channels). */
COH_API coh_status coh_nystrom_synthetic_columns(const coh_nystrom_synthetic *gen, const int *idx,
                                                 int count, float *out);
COH_API coh_status coh_nystrom_synthetic_rows(const coh_nystrom_synthetic *gen, const int *idx,
                                              int count, float *out);

/* ---- adaptive sampling (Fig. 5.2) ---------------------------------------------------------------
 */

/* Fills col_data (m x nc x channels) with T[:, cols] and row_data (nr x n x channels) with
 * T[rows, :]. nr is 0 (rows NULL) in reciprocal mode. */
typedef coh_status (*coh_nystrom_fetch_fn)(void *user, const int *cols, int nc, float *col_data,
                                           const int *rows, int nr, float *row_data);

/* When the adaptive driver stops (docs/nystrom.md, "Adaptive sampling" and "Defaults"). */
typedef enum coh_nystrom_stop_rule {
  /* default: safety x the plan's held-out error (cv_error of the default plan on the samples so
   * far, largest over channels) < epsilon, an estimate of the eq. 5.10 error checked against the
   * true error on generated matrices (test_adaptive_stop() in tests/nystrom/test_defaults.c) */
  COH_NYSTROM_STOP_HELDOUT = 0,
  COH_NYSTROM_STOP_RANK_FACTOR = 1, /* the thesis' rule: e_r / min(r, c) < epsilon */
} coh_nystrom_stop_rule;

/* The held-out estimate's default safety factor: the largest true / held-out error ratio measured
 * over every step on the tuning matrices (0.585; the folds rebuild from 3/4 of the rows, so the
 * held-out error is pessimistic, at least 1.7x the true error there, and safety x it came out
 * 1.02-2.25x the true error; the tuning set: docs/nystrom.md, "Defaults"). */
#define COH_NYSTROM_STOP_SAFETY 0.6

typedef struct coh_nystrom_adaptive_options {
  int batch;      /* columns (and rows) per step; default 10 */
  double epsilon; /* the stop rule's threshold; default 0.05 (a 5% error under the held-out rule) */
  int max_samples; /* stop (not converged) when c reaches it; default 300 */
  int reciprocal;  /* rows are the columns' transposes (m == n); the sampler gives columns */
  uint32_t seed;   /* the random order of candidate indices */
  const int *col_candidates; /* indices the sampler can give (NULL: all n) */
  int col_candidate_count;
  const int *row_candidates; /* NULL: all m */
  int row_candidate_count;
  coh_nystrom_estimate_options estimate;
  /* Order of the draws: RANDOM (default) or a pattern of coh_nystrom_pick_samples on the grids
   * below (pixel_w pixel_h == m, light_w light_h == n; no candidate lists): SPREAD draws lights
   * by farthest-point order, so every batch fills the largest gaps; rows colocated. */
  coh_nystrom_pattern pattern;
  int pixel_w, pixel_h, light_w, light_h;
  coh_nystrom_stop_rule stop; /* default COH_NYSTROM_STOP_HELDOUT */
  double safety;              /* multiplies the held-out estimate; 0: COH_NYSTROM_STOP_SAFETY */
} coh_nystrom_adaptive_options;

typedef struct coh_nystrom_adaptive_step {
  int r, c;
  double gamma[COH_NYSTROM_MAX_CHANNELS];
  double rank_factor[COH_NYSTROM_MAX_CHANNELS];
  int rank95[COH_NYSTROM_MAX_CHANNELS];
  double ratio;    /* max over channels of e_r / min(r, c) */
  double cv_error; /* max over channels of the held-out error (NaN under the rank-factor rule,
                    * or when nothing could be held out) */
  double estimate; /* safety * cv_error: what the held-out rule compares with epsilon */
} coh_nystrom_adaptive_step;

typedef struct coh_nystrom_adaptive_result {
  int converged; /* the stop rule held */
  int exhausted; /* the candidates ran out first */
  int steps;
  coh_nystrom_adaptive_step *history; /* steps entries */
  int m, n, channels, c, r;
  int *col_index;
  float *columns; /* m x c x channels */
  int *row_index; /* NULL when reciprocal */
  float *rows;    /* r x n x channels, NULL when reciprocal */
} coh_nystrom_adaptive_result;

COH_API void coh_nystrom_adaptive_defaults(coh_nystrom_adaptive_options *options);
COH_API coh_status coh_nystrom_adaptive_run(int m, int n, int channels, coh_nystrom_fetch_fn fetch,
                                            void *user, const coh_nystrom_adaptive_options *options,
                                            coh_nystrom_adaptive_result *result);
/* The samples the run gathered, ready for coh_nystrom_plan_create. */
COH_API coh_nystrom_samples coh_nystrom_adaptive_samples(const coh_nystrom_adaptive_result *result);
COH_API void coh_nystrom_adaptive_free(coh_nystrom_adaptive_result *result);
/* A coh_nystrom_fetch_fn over a synthetic generator (user = the generator). */
COH_API coh_status coh_nystrom_synthetic_fetch(void *gen, const int *cols, int nc, float *col_data,
                                               const int *rows, int nr, float *row_data);

#ifdef __cplusplus
}
#endif
#endif
