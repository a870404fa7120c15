/* Lazy solid texture synthesis (thesis ch.7): solid textures from 2D exemplars, computed only
 * where needed and identical wherever computed.
 *
 *   coh_solid_cands *c;                                    // once per exemplar set
 *   coh_solid_precompute(&ex, &pre, &c);                   // or coh_solid_cands_load(path, &c)
 *   coh_solid_cands_save(c, "brick.cands");
 *   coh_solid_plan *plan;                                  // once per context and parameters
 *   coh_solid_plan_create(ctx, c, &params, &plan);
 *   coh_solid_synthesize_box(plan, origin, size, rgb8, NULL, &stats);   // any box, any order
 *   coh_solid_synthesize_voxels(plan, xyz, n, rgb8, NULL, &stats);      // any voxel set
 *   coh_solid_plan_destroy(&plan); coh_solid_cands_destroy(&c);
 *
 * Axis mapping (cyclic, so that one candidate set serves all three directions when one image is
 * used thrice): E_x lies in the planes x = const with its columns (u) along +y and its rows (v)
 * along +z; E_y in y = const with u along +z and v along +x; E_z in z = const with u along +x
 * and v along +y. Under the cyclic relabelling x -> y -> z -> x the crossbar error is invariant,
 * so a candidate (s, t) stored for pixel p of exemplar e means the triple with coordinate p in
 * E_e, s in E_(e+1 mod 3) and t in E_(e+2 mod 3), for every e.
 *
 * The infinite volume is defined by the candidate file, the parameters and the seed alone: every
 * voxel is a function of its absolute integer coordinates (int32, |x| < 2^26), whichever request,
 * tile decomposition, request order or device computes it. Volumes are x-fastest. */
#ifndef COH_SOLID_H
#define COH_SOLID_H

#include <stddef.h>
#include <stdint.h>

#include "coh/array.h"
#include "coh/context.h"
#include "coh/mesh.h"
#include "coh/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COH_SOLID_MAX_LEVELS 6
#define COH_SOLID_MAX_PASSES 4
#define COH_SOLID_MIN_EXEMPLAR 32 /* pixels per side: the coarsest of 4 levels is then 4 wide */
#define COH_SOLID_MAX_EXEMPLAR 512
#define COH_SOLID_COORD_LIMIT (1 << 26) /* |absolute voxel coordinate| must stay below */

typedef struct coh_solid_cands coh_solid_cands;
typedef struct coh_solid_plan coh_solid_plan;

/* ---- exemplars and candidate pre-computation ----------------------------------------------- */

/* Up to three exemplars, E_x, E_y, E_z: encoded values in [0,1] (read with
 * COH_IMAGE_KEEP_ENCODING), 1 (grey) or 3 (RGB) channels; 2 or 4 channels lose their alpha. NULL
 * E_y or E_z means E_x again. Each side >= COH_SOLID_MIN_EXEMPLAR; the three may differ in size. */
typedef struct coh_solid_exemplars {
  const coh_image *image[3];
  int feature; /* add a feature-distance channel (signed distance to the luminance-mean contour) */
} coh_solid_exemplars;

/* Progress of a pre-computation: `done` of `total` steps (one per level and exemplar set for the
 * PCA codes and 2D candidates, again for the 3D candidates, then the probe), after `seconds`. */
typedef struct coh_solid_precompute_progress {
  const char *stage; /* "codes", "candidates" or "probe" */
  int level, done, total;
  double seconds;
} coh_solid_precompute_progress;
typedef void (*coh_solid_precompute_progress_fn)(void *user,
                                                 const coh_solid_precompute_progress *progress);

typedef struct coh_solid_precompute_params {
  int levels;          /* exemplar levels kept, finest first (default 4: synthesis from L-3 up) */
  int strip_s;         /* S: best strips per pixel from each other exemplar (default 65) */
  int keep;            /* crossbar triples kept before the coherence filter (default 100) */
  int k3;              /* 3D candidates per pixel after the filter (default 12) */
  int k2;              /* 2D k-coherent candidates per pixel (default 4) */
  int pca_dims;        /* PCA dimensions of each exemplar's 5x5 neighbourhood at the finest level,
                          1..12 (default 8: the 3-neighbourhood then has 24) */
  int pca_dims_coarse; /* the same at the coarser levels (default 8); 0: pca_dims */
  float reuse_beta;    /* reuse penalty: distances to a pixel are multiplied by
                          1 + beta * max(0, usage - 1), usage = how often a probe synthesis
                          (probe_size^3, fixed seed, no penalty) used the pixel over the mean;
                          0..8 (default 1); 0: no penalty and no probe */
  int probe_size;      /* side of the probe volume, 16..128 (default 32) */
  coh_solid_precompute_progress_fn progress; /* called after each step (may be NULL) */
  void *progress_user;
  int force_stack; /* Gaussian stack even where a pyramid is possible (testing) */
  int no_filter;   /* skip the coherence filter: the k3 best crossbar triples (comparisons) */
} coh_solid_precompute_params;

COH_API void coh_solid_precompute_defaults(coh_solid_precompute_params *params);

/* Reads one to three exemplar files (ey, ez may be NULL) with OpenImageIO into `images` (freed
 * by the caller with coh_image_free) and fills `ex`. Unreadable, empty or too small images are
 * COH_ERROR_IO / COH_ERROR_BAD_INPUT naming the file. */
COH_API coh_status coh_solid_exemplars_read(const char *ex_path, const char *ey_path,
                                            const char *ez_path, int feature, coh_image images[3],
                                            coh_solid_exemplars *ex);

/* A generated toroidal exemplar (cells with dark borders and per-cell tints; 1 or 3 channels,
 * values in [0,1]) for tests, self-checks and demos that need no image file. */
COH_API coh_status coh_solid_example_exemplar(int width, int height, int channels, uint32_t seed,
                                              coh_image *out);

/* Deterministic: the same exemplars and parameters give the same candidates, byte for byte
 * (exact nearest neighbours through FLANN's single kd-tree, integer errors, index tie-breaks). */
COH_API coh_status coh_solid_precompute(const coh_solid_exemplars *ex,
                                        const coh_solid_precompute_params *params,
                                        coh_solid_cands **cands);

/* Versioned binary file with a checksum; loading validates every field and index. */
COH_API coh_status coh_solid_cands_save(const coh_solid_cands *cands, const char *path);
COH_API coh_status coh_solid_cands_load(const char *path, coh_solid_cands **cands);
COH_API void coh_solid_cands_destroy(coh_solid_cands **cands);

typedef struct coh_solid_cands_info {
  int levels, shared, stack, feature;
  int channels;            /* colour channels of the outputs (1 or 3) */
  int width[3], height[3]; /* finest level of E_x, E_y, E_z */
  int k2, k3, pca_dims, pca_dims_coarse;
  float reuse_beta;                              /* 0: no reuse weights */
  int probe_size;                                /* side of the probe volume */
  double max_reuse_weight[COH_SOLID_MAX_LEVELS]; /* largest weight per level (finest first) */
  size_t file_bytes;                             /* what coh_solid_cands_save writes */
  double seconds[6]; /* pre-computation: levels, strips+ANN, crossbar+filter, 2D, PCA, probe */
  double mean_kept[COH_SOLID_MAX_LEVELS];         /* 3D candidates per pixel after the filter */
  int filter_iterations[COH_SOLID_MAX_LEVELS];    /* coherence-filter iterations per level */
  double fallback_fraction[COH_SOLID_MAX_LEVELS]; /* pixels that kept only their best triple */
} coh_solid_cands_info;

COH_API coh_status coh_solid_cands_describe(const coh_solid_cands *cands,
                                            coh_solid_cands_info *info);

/* ---- synthesis --------------------------------------------------------------------------- */

typedef enum coh_solid_read_rule {
  /* Every correction pass reads its input only (Jacobi): one dilation of the mask per pass. */
  COH_SOLID_JACOBI = 0,
  /* 8 sub-passes per pass over the parity classes of the absolute coordinates, each reading the
   * result of the previous sub-pass: one dilation (of one class) per sub-pass. */
  COH_SOLID_SUBPASSES = 1,
} coh_solid_read_rule;

/* The start level's tiling, before its corrections (all displaced by the jitter). */
typedef enum coh_solid_start {
  /* the thesis: E_z's candidate slab (5 voxels thick) tiled; E_z's coordinate repeats along z */
  COH_SOLID_START_SLAB = 0,
  /* the same with each 5-voxel layer of slabs shifted in xy by its own hashed offset */
  COH_SOLID_START_SLAB_LAYERS = 1,
  /* each exemplar tiled in its own plane: E_x at (y, z), E_y at (z, x), E_z at (x, y), each with
   * its own hashed offset (coherent in every plane; the three values disagree at first) */
  COH_SOLID_START_PLANES = 2,
} coh_solid_start;

typedef struct coh_solid_params {
  uint32_t seed;
  float jitter;         /* amplitude scale of the jitter, 0..8 (default 1) */
  int jitter_gaussians; /* Gaussians per 16^3 cell of the start level (default 200) */
  int passes;           /* correction passes per level, 0..COH_SOLID_MAX_PASSES (default 2) */
  int levels; /* corrected levels, 1..file levels (default: all; start = finest-levels+1) */
  coh_solid_read_rule rule; /* default COH_SOLID_JACOBI */
  int use_3d; /* 1: two-step search with 3D candidates (default); 0: 2D candidates only */
  int k2_coarse, k3_coarse; /* candidates used at coarse levels (default 4, 12) */
  int k2_fine, k3_fine;     /* at the finest level (default 2, 4) */
  int tile; /* large requests go in tiles of tile^3 finest voxels (default 64); voxel sets are cut
               by floor(v / tile), neighbouring tiles merged while their box stays <= tile^3 */
  int share_coarse;      /* the tiles of one voxel-set request synthesise their common coarse levels
                            once (default 1); the results are the same bits either way */
  coh_solid_start start; /* how the start level is tiled (default COH_SOLID_START_SLAB) */
} coh_solid_params;

COH_API void coh_solid_params_defaults(coh_solid_params *params);

/* Uploads the candidates to ctx's device. The plan keeps a reference to cands (do not destroy
 * cands before the plan). */
COH_API coh_status coh_solid_plan_create(coh_ctx *ctx, const coh_solid_cands *cands,
                                         const coh_solid_params *params, coh_solid_plan **plan);
COH_API void coh_solid_plan_destroy(coh_solid_plan **plan);
COH_API int coh_solid_plan_channels(const coh_solid_plan *plan);

typedef struct coh_solid_stats {
  int levels;                                 /* corrected levels, coarsest first below */
  size_t level_voxels[COH_SOLID_MAX_LEVELS];  /* voxels initialised or upsampled per level */
  size_t level_updates[COH_SOLID_MAX_LEVELS]; /* voxel corrections per level (all passes) */
  size_t chain;     /* dependency chain: |Mask| summed over the passes' input masks */
  size_t requested; /* voxels asked for */
  size_t tiles;
  size_t peak_bytes; /* largest sum of request buffers (host + device) held at once */
  double seconds_mask, seconds_init, seconds_upsample, seconds_correct, seconds_color,
      seconds_transfer, seconds_total;
  double seconds_level[COH_SOLID_MAX_LEVELS]; /* correction time per level */
  size_t cache_hits; /* requests that continued from the plan's kept coarse levels */
  /* Set by the caller: nonzero to time each phase (seconds_init .. seconds_level), which waits
   * for the device after every phase and so slows a request by 10-35 %; zero leaves the phase
   * times alone. Counts, peak_bytes, seconds_mask (host work) and seconds_total are filled
   * either way. */
  int time_phases;
} coh_solid_stats;

/* Colours of the box [origin, origin + size) at the finest level, x-fastest, with
 * coh_solid_plan_channels() channels: rgb8 (rounded mean of the three exemplar values) and/or
 * rgbf (the exact mean / 255); either may be NULL. stats may be NULL; it accumulates. */
COH_API coh_status coh_solid_synthesize_box(coh_solid_plan *plan, const int32_t origin[3],
                                            const int32_t size[3], uint8_t *rgb8, float *rgbf,
                                            coh_solid_stats *stats);
/* The coarse-level cache (the purpose of §7.5.2's cache, without changing the volume). A plan
 * keeps the coarse levels its last multi-tile request shared, and a later request whose tiles
 * read only voxels held there continues from them (a repeated cut costs its finest levels only).
 * coh_solid_cache_region synthesises and keeps every level but the finest for all requests
 * inside the box [origin, origin + size) (at most 512^3 voxels; about 13 bytes per voxel of
 * the half-resolution box are held) until another region or coh_solid_cache_drop. The results
 * are the same bits with or without the cache (a voxel depends only on its own chain). */
COH_API coh_status coh_solid_cache_region(coh_solid_plan *plan, const int32_t origin[3],
                                          const int32_t size[3], coh_solid_stats *stats);
COH_API void coh_solid_cache_drop(coh_solid_plan *plan);

/* Colours of `count` voxels given as x,y,z triples (any order, duplicates allowed). */
COH_API coh_status coh_solid_synthesize_voxels(coh_solid_plan *plan, const int32_t *xyz,
                                               size_t count, uint8_t *rgb8, float *rgbf,
                                               coh_solid_stats *stats);

/* The dependency chain of a voxel set without synthesising it (no context needed). */
COH_API coh_status coh_solid_chain(const coh_solid_params *params, int file_levels,
                                   const int32_t *xyz, size_t count, coh_solid_stats *stats);

/* A planar cut: res x res pixels of one voxel each, centred on `point`, spanning the plane with
 * normal `normal`. In-plane axes: a = the coordinate axis after the normal's dominant one
 * (x -> y -> z -> x), u = a made orthogonal to the normal, v = normal x u, so that a cut normal
 * to an axis shows the exemplar of that axis in its own orientation. Pixel (i, j) (column,
 * row) shows the voxel containing point + (i + 0.5 - res/2) u + (j + 0.5 - res/2) v.
 * out: float grey or RGB in [0,1], allocated by the call (free with coh_image_free). */
COH_API coh_status coh_solid_cut(coh_solid_plan *plan, const double point[3],
                                 const double normal[3], int res, coh_image *out,
                                 coh_solid_stats *stats);

/* Colours a mesh from the volume: positions scaled by `scale` (voxels per mesh unit); the voxels
 * intersecting its triangles are synthesised and each vertex gets its voxel's colour. `out`
 * receives a copy of the mesh with colours, subdivided first (midpoints) until no edge is longer
 * than max_edge voxels when max_edge > 0 (capped at 4 million triangles). */
COH_API coh_status coh_solid_color_mesh(coh_solid_plan *plan, const coh_mesh *mesh, double scale,
                                        double max_edge, coh_mesh *out, coh_solid_stats *stats);

/* Quality figure (§7.5.5): the mean over `samples` random voxels and the three axis directions of
 * the distance (RMS per pixel and channel, in 8-bit units) from the voxel's 5x5 slice
 * neighbourhood to its nearest neighbourhood in the finest exemplar (exhaustive search). volume:
 * nx*ny*nz*channels floats in [0,1] (x-fastest). Samples stay 2 voxels inside the volume. */
COH_API coh_status coh_solid_slice_error(const coh_solid_cands *cands, const float *volume,
                                         const int32_t size[3], int samples, uint32_t seed,
                                         double *error);

#ifdef __cplusplus
}
#endif
#endif
