/* Internal: what a candidate set holds, and the helpers shared by host/solid/ files.
 *
 * Levels are indexed finest first (d = 0 is the exemplar's resolution, d = levels-1 the start
 * level of synthesis). Every exemplar level is described by its image size (w, h), the step
 * between neighbourhood pixels (1 in a pyramid, 2^d in a Gaussian stack) and the multiplier of
 * coordinate inheritance into it (2 in a pyramid, 1 in a stack): a child inherits
 * (parent * mult + offset * step) mod size. Pixel coordinates are stored as indices u + w v. */
#ifndef COH_SOLID_INTERNAL_H
#define COH_SOLID_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "coh/solid.h"
#include "core/hash.h"

#define SOLID_N 5       /* neighbourhood and strip width */
#define SOLID_HALF 2    /* (SOLID_N - 1) / 2 */
#define SOLID_MAX_CH 4  /* colour channels + feature */
#define SOLID_MAX_D2 12 /* PCA dimensions per exemplar neighbourhood */
#define SOLID_MAX_K2 8
#define SOLID_MAX_K3 16
#define SOLID_BASIS_ONE 1024 /* fixed-point scale of the integer PCA basis */
/* Reuse weights: a candidate's code distance is multiplied by its pixel's weight, 64 = 1. The
 * cap keeps three weighted 12-dimensional distances (3 * 512 * 12 * 255^2 < 2^31) in int32. */
#define SOLID_WEIGHT_ONE 64
#define SOLID_WEIGHT_MAX 512

typedef struct solid_level {
  int w, h, step, mult;
  int d2;         /* PCA dimensions of this level's codes */
  uint8_t *pix;   /* w*h*channels, 8-bit */
  int16_t *basis; /* d2 * (25*channels): row k, slot (dv*5+du)*channels + c */
  int32_t qlo[SOLID_MAX_D2];
  int32_t qstep;    /* code = clamp((proj - qlo[k]) / qstep, 0, 255) */
  uint8_t *codes;   /* w*h*d2 */
  uint32_t *cand2;  /* w*h*k2 pixel indices in this exemplar (first: the pixel itself) */
  uint32_t *cand3;  /* w*h*k3*2: (s, t) pixel indices in E_(e+1), E_(e+2); padded with the last */
  uint8_t *n3;      /* w*h: candidates kept (1..k3) */
  uint32_t *cb3;    /* w*h*k3 crossbar errors (after pre-computation only; NULL when loaded) */
  uint16_t *weight; /* w*h reuse weights (SOLID_WEIGHT_ONE = 1), from the probe synthesis */
} solid_level;

struct coh_solid_cands {
  int shared; /* one image for the three directions: sets = 1 */
  int sets;   /* 1 or 3 */
  int stack;  /* Gaussian stack (else pyramid) */
  int feature;
  int levels;
  int channels;       /* stored channels: colour + feature */
  int color_channels; /* 1 or 3 */
  int strip_s, keep, k2, k3;
  int d2, d2_coarse; /* PCA dimensions at the finest level and at the coarser ones */
  float reuse_beta;  /* weight = 1 + beta * max(0, usage - 1); 0: no weights */
  int probe_size;    /* side of the probe volume that counted the usage */
  int no_filter;     /* pre-computation only: keep the k3 best crossbar triples unfiltered */
  int width[3], height[3];
  solid_level level[COH_SOLID_MAX_LEVELS][3]; /* [d][set] */
  /* pre-computation report (zero when loaded from a file) */
  double seconds[6];
  double mean_kept[COH_SOLID_MAX_LEVELS];
  int filter_iterations[COH_SOLID_MAX_LEVELS];
  double fallback_fraction[COH_SOLID_MAX_LEVELS];
};

/* The level of exemplar e (0..2) at depth d. */
static inline const solid_level *solid_lv(const coh_solid_cands *c, int d, int e) {
  return &c->level[d][c->shared ? 0 : e];
}

static inline int solid_mod(int a, int m) {
  int r = a % m;
  return r < 0 ? r + m : r;
}

static inline int32_t solid_floor_div(int32_t a, int32_t b) { /* b > 0 */
  int32_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

/* Pixel index of (u + du*step, v + dv*step) in a level, toroidally. */
static inline uint32_t solid_offset(const solid_level *lv, uint32_t idx, int du, int dv) {
  int u = (int)(idx % (uint32_t)lv->w), v = (int)(idx / (uint32_t)lv->w);
  u = solid_mod(u + du * lv->step, lv->w);
  v = solid_mod(v + dv * lv->step, lv->h);
  return (uint32_t)u + (uint32_t)lv->w * (uint32_t)v;
}

/* Counter-based hash (lowbias32, core/hash.h); the kernels use the same. */
static inline uint32_t solid_hash32(uint32_t v) { return coh_hash32(v); }

/* ---- exemplar.c --------------------------------------------------------------------------- */
/* Channels as 8-bit planes of the finest level (colour, then feature when asked). */
typedef struct solid_image8 {
  int w, h, channels;
  uint8_t *pix;
} solid_image8;

coh_status solid_image8_from(const coh_image *img, int color_channels, int feature,
                             const char *what, solid_image8 *out);
void solid_image8_free(solid_image8 *img);
/* Fills level[d] images (w, h, step, mult, pix) of one exemplar for d < levels. */
coh_status solid_build_levels(const solid_image8 *img, int levels, int stack, solid_level *level);

/* ---- pca.c -------------------------------------------------------------------------------- */
/* PCA of the 5x5 neighbourhoods of a level: fills basis, qlo, qstep, codes, and `proj` (w*h*dims
 * doubles, exact projections on the first `dims` components, for the 2D nearest-neighbour search;
 * may be NULL). */
coh_status solid_level_pca(solid_level *lv, int channels, int d2, int dims, double *proj);
/* Integer projection of a neighbourhood of colour sums (25*channels values on the 3x scale). */
void solid_project(const int16_t *basis, int d2, int channels, const int32_t *values,
                   int32_t *proj);
uint8_t solid_quantize(int32_t proj, int32_t lo, int32_t step);
/* Eigen-decomposition of a symmetric n x n matrix (cyclic Jacobi): eigenvalues descending,
 * eigenvectors in the rows of vecs, each with its largest-magnitude entry positive. */
void solid_symmetric_eigen(int n, double *a, double *values, double *vecs);

/* ---- knn.c -------------------------------------------------------------------------------- */
/* For each query, the k nearest data points (squared L2) by exact search through FLANN's single
 * kd-tree, ordered by distance then index: out[q*k + i]. k <= data_rows. */
coh_status solid_knn(const float *data, int data_rows, const float *queries, int query_rows,
                     int dims, int k, uint32_t *out);

/* ---- cands3d.c ---------------------------------------------------------------------------- */
/* Crossbar candidates and the coherence filter for exemplar set e at level d. */
coh_status solid_build_cands3d(coh_solid_cands *c, int d, int e, double *seconds_ann,
                               double *seconds_filter);
/* Crossbar error of the triple (p in E_e, s in E_(e+1), t in E_(e+2)) at level d. */
uint32_t solid_crossbar(const coh_solid_cands *c, int d, int e, uint32_t p, uint32_t s, uint32_t t);

/* A candidate list during the filter. */
typedef struct solid_triple_set {
  int count;
  uint32_t *s, *t, *cb; /* capacity entries each, sorted by (cb, s, t) */
} solid_triple_set;

/* One iteration of the coherence filter over all pixels (Jacobi: reads `in`, writes `out`).
 * Returns the number of candidates removed; sets fell[p] (when fell is not NULL) where no
 * candidate was coherent and the pixel kept its best-crossbar triple. Exposed for the tests. */
size_t solid_coherence_step(const coh_solid_cands *c, int d, int e, const solid_triple_set *in,
                            solid_triple_set *out, uint8_t *fell);

/* ---- cands2d.c ---------------------------------------------------------------------------- */
coh_status solid_build_cands2d(solid_level *lv, int k2, int dims, const double *proj);

/* ---- cands_file.c ------------------------------------------------------------------------- */
size_t solid_cands_file_bytes(const coh_solid_cands *c);

/* ---- probe.c ------------------------------------------------------------------------------ */
/* The reuse weights of every level: a probe synthesis of probe_size^3 voxels (cpu-ref, fixed
 * seed, default parameters, no weights) counts how often each exemplar pixel is a voxel's
 * coordinate after its level's passes; weight = 1 + beta * max(0, usage - 1) with usage =
 * count / mean count, capped at SOLID_WEIGHT_MAX. Sets c->reuse_beta and c->probe_size. */
coh_status solid_probe_weights(coh_solid_cands *c, float beta, int probe_size);
/* The largest weight of level d over its exemplars, as a factor (1 when there are none). */
double solid_max_weight(const coh_solid_cands *c, int d);

/* ---- feature ------------------------------------------------------------------------------ */
void solid_feature_distance(const solid_image8 *img, int color_channels, uint8_t *out);

#endif
