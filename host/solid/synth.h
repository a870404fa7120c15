/* Internal: synthesis of the infinite volume — schedules (dependency masks), the device copy of
 * a candidate set (the plan), the four ops and their cpu-ref twins.
 *
 * State: every voxel of a level box holds a triple of exemplar pixel indices (E_x, E_y, E_z),
 * 3 uint32 per voxel, x-fastest over the box. Boxes are in absolute level coordinates. */
#ifndef COH_SOLID_SYNTH_H
#define COH_SOLID_SYNTH_H

#include "coh/solid.h"
#include "runtime/op.h"
#include "solid/solid_internal.h"

typedef struct solid_box {
  int32_t o[3]; /* absolute origin at its level */
  int32_t n[3]; /* size */
} solid_box;

typedef struct solid_mask_level {
  solid_box box; /* bounding box of need > 0 */
  uint8_t *need; /* 1 + the last stage after which the voxel is read (0: not needed) */
} solid_mask_level;

typedef struct solid_schedule {
  int levels, passes, stages;
  coh_solid_read_rule rule;
  solid_mask_level level[COH_SOLID_MAX_LEVELS]; /* d = 0 finest */
  size_t voxels[COH_SOLID_MAX_LEVELS];          /* |need >= 1| */
  size_t updates[COH_SOLID_MAX_LEVELS];         /* corrections computed over all stages */
  size_t chain;                                 /* sum over passes of |pass input mask| */
} solid_schedule;

/* want: the requested box at the finest level; desired: its mask (NULL: the whole box). */
coh_status solid_schedule_build(const solid_box *want, const uint8_t *desired, int levels,
                                int passes, coh_solid_read_rule rule, solid_schedule *out);
void solid_schedule_free(solid_schedule *s);
int solid_stage_count(int passes, coh_solid_read_rule rule);
/* Voxels initialised/upsampled, corrections and chain contribution of one level's mask. */
void solid_level_counts(const solid_mask_level *lv, int passes, coh_solid_read_rule rule,
                        size_t *voxels, size_t *updates, size_t *chain);
int solid_stage_class(int q, coh_solid_read_rule rule); /* parity class of stage q, or -1 */

/* ---- the kernels' table of exemplar levels (int32) ---------------------------------------- */
#define SOLID_TBL_HEAD 16 /* channels, color_channels, d2 (finest), k2max, k3max, levels */
#define SOLID_TBL_ENTRY 32
enum {
  SOLID_T_W,
  SOLID_T_H,
  SOLID_T_STEP,
  SOLID_T_MULT,
  SOLID_T_PIX, /* offsets in elements of their buffers */
  SOLID_T_BASIS,
  SOLID_T_CODES,
  SOLID_T_CAND2,
  SOLID_T_CAND3,
  SOLID_T_QSTEP,
  SOLID_T_QLO,                                /* SOLID_MAX_D2 entries */
  SOLID_T_MAGIC = SOLID_T_QLO + SOLID_MAX_D2, /* ceil(2^32 / w): idx / w = mul_hi(idx, magic) */
  SOLID_T_D2,                                 /* PCA dimensions of the level */
  SOLID_T_WEIGHT                              /* offset of its reuse weights */
};
/* The multiplier that divides by w without a division in the kernels: for idx < 2^18 and
 * 4 <= w <= 512, idx / w == (idx * magic) >> 32 (the error idx * (magic - 2^32 / w) / 2^32 is
 * below 2^-14, less than 1 / w). Tested exhaustively. */
static inline uint32_t solid_div_magic(int w) {
  return (uint32_t)((((uint64_t)1 << 32) + (uint64_t)w - 1) / (uint64_t)w);
}
static inline int solid_tbl_entry(int d, int e) {
  return SOLID_TBL_HEAD + (d * 3 + e) * SOLID_TBL_ENTRY;
}

/* ---- jitter (integer, on a hashed lattice of 8^3 start-level voxels) ---------------------- */
#define SOLID_JIT_CELL 8
#define SOLID_JIT_REACH 8 /* voxels: 3 sigma of the widest Gaussian, rounded up */
#define SOLID_JIT_CLASSES 8
#define SOLID_JIT_DIRS 64
#define SOLID_JIT_EXP 160
enum {
  SOLID_J_M = 0,                         /* index multiplier per class */
  SOLID_J_RC2 = 8,                       /* cutoff radius^2 (1/256 voxel^2) */
  SOLID_J_AQ = 16,                       /* amplitude (1/256 voxel) */
  SOLID_J_DIR = 24,                      /* 64 unit directions, 3 ints each (1/4096) */
  SOLID_J_EXP = 24 + 3 * SOLID_JIT_DIRS, /* exp(-i/32) in 1/32768 */
  SOLID_J_SIZE = SOLID_J_EXP + SOLID_JIT_EXP
};
void solid_jitter_table(float amplitude, int32_t *table);
/* The jitter of the voxels of a box: the Gaussians of the lattice cells [c0, c0 + cn), hashed
 * once per request on the host (solid_jitter_cells: per cell and Gaussian, its centre x, y, z in
 * 1/16 voxel, width class and direction; solid_jitter_cell_range gives the cells a box's voxels
 * can reach), then each voxel's integer displacement (start-level voxels) summed from them
 * (solid_jitter_from_cells, the arithmetic of the init kernel and its twin). per_cell: Gaussians
 * per lattice cell (the plan passes (G + 4) / 8 for G per 16^3). */
#define SOLID_JIT_ENTRY 5
void solid_jitter_cell_range(const int32_t o[3], const int32_t n[3], int32_t c0[3], int32_t cn[3]);
void solid_jitter_cells(uint32_t seed, int per_cell, const int32_t c0[3], const int32_t cn[3],
                        int32_t *out);
void solid_jitter_from_cells(const int32_t *table, const int32_t *cells, int per_cell,
                             const int32_t c0[3], const int32_t cn[3], const int32_t v[3],
                             int32_t out[3]);
/* One voxel's displacement from the cells of its own reach: the same as from any box's cells
 * that contain it (every voxel is a function of its absolute coordinates alone). */
coh_status solid_jitter_at(const int32_t *table, uint32_t seed, int per_cell, const int32_t v[3],
                           int32_t out[3]);

/* ---- the plan ----------------------------------------------------------------------------- */
struct coh_solid_plan {
  coh_ctx *ctx;
  const coh_solid_cands *cands;
  coh_solid_params params;
  int levels; /* corrected levels */
  coh_buffer *tbl, *pix, *basis, *codes, *cand2, *cand3, *jit, *weight;
  size_t bytes; /* device bytes of the buffers above */
  /* Set by the probe synthesis only: per level and stored exemplar, how often each pixel is a
   * coordinate of a voxel the level's last pass computed (NULL: nothing counted). */
  uint32_t *usage[COH_SOLID_MAX_LEVELS][3];
  struct solid_cache *cache; /* coarse levels kept between requests (NULL: none yet) */
};

/* The key of the start tiling's hashed offsets, from the seed. */
uint32_t solid_start_key(const coh_solid_plan *plan);

/* Checks params against a file of file_levels levels; *levels = the corrected levels. */
coh_status solid_params_check(const coh_solid_params *p, int file_levels, int *levels);

/* The synthesis of one tile: triples (box voxels x 3) and/or colour sums (box voxels x colour
 * channels, 0..765) of the finest-level box `want`, where `mask` (or everything) is valid. */
coh_status solid_synthesize_tile(coh_solid_plan *plan, const solid_box *want, const uint8_t *mask,
                                 uint32_t *triples, uint16_t *sums, coh_solid_stats *stats);

/* Coarse levels shared by the tiles of one request: the state after the passes of level ds, over
 * the union of the tiles' masks. A voxel's value depends only on its own dependency chain, so a
 * tile that continues from the shared state gets the bits it would compute alone. */
typedef struct solid_shared {
  int ds;                   /* tiles compute levels ds-1 .. 0 */
  coh_buffer *state, *need; /* level ds */
  solid_box box;
  size_t bytes; /* peak buffers of the shared synthesis */
} solid_shared;
/* sch: levels ds..levels-1 filled (the union masks), stages set. */
coh_status solid_synthesize_shared(coh_solid_plan *plan, const solid_schedule *sch, int ds,
                                   solid_shared *out, coh_solid_stats *stats);
void solid_shared_free(solid_shared *sh);
/* The coarse-level cache of a plan (§7.5.2's cache, without changing the volume): the shared
 * state of the last request (or of coh_solid_cache_region) kept with its host mask, so that a
 * later request whose tiles read only voxels it holds continues from it. */
typedef struct solid_cache {
  solid_shared shared;
  uint8_t *need; /* host copy of shared.need over shared.box (NULL: empty) */
  int final;     /* need value of the voxels holding their level's final values */
  int pinned;    /* set by coh_solid_cache_region: later requests do not replace it */
} solid_cache;
void solid_cache_clear(solid_cache *cache);

/* A tile from its schedule (levels 0..ds-1 used when shared, else all). */
coh_status solid_synthesize_scheduled(coh_solid_plan *plan, const solid_schedule *sch,
                                      const solid_box *want, const solid_shared *shared,
                                      uint32_t *triples, uint16_t *sums, coh_solid_stats *stats);

/* The work of the kernels of one level box, as groups of up to 16 voxels listed per need
 * threshold t = 1 .. stages + 1 (offset[t - 1], count[t - 1]): runs of voxels with need >= t
 * along one axis (axis[t - 1]), cut every 16 from their first voxel, (start << 4) | (count - 1)
 * with start a box index. Along x a run is consecutive box indices (it may wrap to the next
 * row); y or z is taken where x gives lanes less than half full and they give fewer groups.
 * Upsampling takes t = 1, stage q's colours t = q, its corrections t = q + 1. Box indices below
 * 2^28 keep start << 4 in 32 bits (and 3 * index in the kernels' int gathers); a level box of
 * 2^27 voxels is reached by a 512^3 tile, or by a plane of 1650^2 voxels with 4 sub-passes. */
#define SOLID_MAX_STAGES (8 * COH_SOLID_MAX_PASSES)
#define SOLID_MAX_GROUP_START ((size_t)1 << 28)
typedef struct solid_groups {
  coh_buffer *buffer;
  size_t offset[SOLID_MAX_STAGES + 1], count[SOLID_MAX_STAGES + 1];
  int axis[SOLID_MAX_STAGES + 1];
  size_t bytes; /* of the buffer */
} solid_groups;
static inline size_t solid_axis_stride(const solid_box *b, int axis) {
  return axis == 0 ? 1 : axis == 1 ? (size_t)b->n[0] : (size_t)b->n[0] * (size_t)b->n[1];
}
coh_status solid_groups_create(coh_ctx *ctx, const solid_mask_level *level, int stages,
                               solid_groups *out);
void solid_groups_free(solid_groups *g);

/* ---- ops (synth_ops.c) and their twins (synth_ref.c) -------------------------------------- */
coh_status solid_enqueue_init(coh_solid_plan *plan, coh_buffer *state, coh_buffer *need,
                              const solid_box *box, int d);
/* Coordinate inheritance from the parent level's state, whose voxels with need >= parent_final
 * (its stages + 1) hold its final values (the cpu-ref twin checks that no other is read). */
coh_status solid_enqueue_upsample(coh_solid_plan *plan, coh_buffer *parent, coh_buffer *pneed,
                                  const solid_box *pbox, coh_buffer *child, coh_buffer *need,
                                  const solid_groups *groups, const solid_box *box, int d,
                                  int parent_final);
/* The correction kernel's layout of the colour sums of a box (solid_enqueue_color_stage):
 * channel c of voxel j at pad + c * (voxels + pad) + j, with pad values before and between the
 * channel planes, enough for the 61-voxel shape of any voxel of the box and 16 lanes past its
 * end (the kernel computes 16 voxels at once and drops those it does not correct). */
#define SOLID_LANES 16
static inline size_t solid_col_pad(const solid_box *b) {
  return 2 * ((size_t)b->n[0] * (size_t)b->n[1] + (size_t)b->n[0] + 1) + SOLID_LANES;
}
static inline size_t solid_col_bytes(const solid_box *b, int channels) {
  const size_t n = (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
  return (solid_col_pad(b) + (size_t)channels * (n + solid_col_pad(b))) * sizeof(uint16_t);
}
/* One correction stage q: `col` holds the colour sums of `in` (solid_enqueue_color_stage) at
 * the voxels the stage reads (need >= q). Writes the voxels read later (need >= q + 1): the
 * corrected ones, and copies of the others (sub-passes of another class); the voxels not read
 * again are left as they are. */
coh_status solid_enqueue_correct(coh_solid_plan *plan, coh_buffer *in, coh_buffer *out,
                                 coh_buffer *need, const solid_groups *groups, coh_buffer *col,
                                 const solid_box *box, int d, int q, int cls);
/* Colour sums of the sub-box cbox of a state over box, at level d, first nch channels,
 * voxel-major. */
coh_status solid_enqueue_color(coh_solid_plan *plan, coh_buffer *state, const solid_box *box,
                               coh_buffer *out, const solid_box *cbox, int d, int nch);
/* The colour sums stage q reads (need >= q), every channel, in the correction's planar layout
 * (the other voxels and the pads are left as they are). */
coh_status solid_enqueue_color_stage(coh_solid_plan *plan, coh_buffer *state, coh_buffer *need,
                                     const solid_groups *groups, const solid_box *box,
                                     coh_buffer *col, int d, int q);

coh_status solid_init_ref(const coh_arg *args, const coh_range *range);
coh_status solid_upsample_ref(const coh_arg *args, const coh_range *range);
coh_status solid_correct_ref(const coh_arg *args, const coh_range *range);
coh_status solid_color_ref(const coh_arg *args, const coh_range *range);
coh_status solid_color_stage_ref(const coh_arg *args, const coh_range *range);

#endif
