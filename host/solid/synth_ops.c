/* The four synthesis ops (kernels/solid_synth.cl with their twins in synth_ref.c) and the plan:
 * the candidate set uploaded once per context, described to the kernels by an int table. */
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "solid/synth.h"

#define B COH_ARG_BUFFER
#define I COH_ARG_I32

static const coh_arg_kind init_sig[] = {B, B, I, I, I, I, I, I, I, I, B,
                                        B, B, B, I, I, I, I, I, I, I, I};
static const coh_arg_kind upsample_sig[] = {B, B, I, I, I, I, I, I, B, B, B, I,
                                            I, I, I, I, I, I, I, I, I, B, I};
static const coh_arg_kind correct_sig[] = {B, B, B, B, I, I, I, B, I, I, I, I, I, I,
                                           I, I, I, I, I, I, I, I, B, B, B, B, B, B};
static const coh_arg_kind color_sig[] = {B, I, I, I, I, I, I, B, I, I, I, I, I, I, I, I, B, B};
static const coh_arg_kind color_stage_sig[] = {B, B, I, B, I, I, I, B, I, I, I, B, B};

#define OP(var, nm, kern, sig, ref)                                                                \
  static const coh_op var = {.name = nm,                                                           \
                             .program = "solid_synth.cl",                                          \
                             .kernel = kern,                                                       \
                             .arg_count = sizeof sig / sizeof sig[0],                              \
                             .signature = sig,                                                     \
                             .reference = ref,                                                     \
                             .needs_fp64 = 0}
OP(init_op, "solid.init", "coh_solid_init", init_sig, solid_init_ref);
OP(upsample_op, "solid.upsample", "coh_solid_upsample", upsample_sig, solid_upsample_ref);
OP(correct_op, "solid.correct", "coh_solid_correct", correct_sig, solid_correct_ref);
/* The same op compiled for the common channel counts and PCA dimensions (unrolled loops). */
OP(correct_c1d4_op, "solid.correct", "coh_solid_correct_c1d4", correct_sig, solid_correct_ref);
OP(correct_c3d4_op, "solid.correct", "coh_solid_correct_c3d4", correct_sig, solid_correct_ref);
OP(correct_c1d8_op, "solid.correct", "coh_solid_correct_c1d8", correct_sig, solid_correct_ref);
OP(correct_c3d8_op, "solid.correct", "coh_solid_correct_c3d8", correct_sig, solid_correct_ref);
OP(color_op, "solid.color", "coh_solid_color", color_sig, solid_color_ref);
OP(color_stage_op, "solid.color_stage", "coh_solid_color_stage", color_stage_sig,
   solid_color_stage_ref);

static size_t count_of(const solid_box *b) {
  return (size_t)b->n[0] * (size_t)b->n[1] * (size_t)b->n[2];
}

/* A fixed work-group size (the kernels skip the padding items): PoCL builds a kernel once per
 * work-group size, and letting it choose one per box size rebuilt the kernels for every new
 * box (about 0.7 s each on this CPU). */
#define SOLID_GROUP 64
static coh_range range_of(size_t n) {
  coh_range r = {.dims = 1,
                 .global = {(n + SOLID_GROUP - 1) / SOLID_GROUP * SOLID_GROUP, 1, 1},
                 .local = {SOLID_GROUP, 1, 1}};
  return r;
}

coh_status solid_enqueue_init(coh_solid_plan *plan, coh_buffer *state, coh_buffer *need,
                              const solid_box *b, int d) {
  /* The jitter's Gaussians of every lattice cell the box reaches, hashed once here. */
  const int per_cell = (plan->params.jitter_gaussians + 4) / 8;
  int32_t c0[3], cn[3];
  solid_jitter_cell_range(b->o, b->n, c0, cn);
  const size_t entries =
      (size_t)cn[0] * (size_t)cn[1] * (size_t)cn[2] * (size_t)per_cell * SOLID_JIT_ENTRY;
  int32_t *table = coh_malloc((entries ? entries : 1) * sizeof(int32_t), "jitter cells");
  coh_buffer *cells = NULL;
  if (!table) return COH_ERROR_OUT_OF_MEMORY;
  solid_jitter_cells(plan->params.seed, per_cell, c0, cn, table);
  coh_status st = coh_buffer_create(plan->ctx, (entries ? entries : 1) * sizeof(int32_t), &cells);
  if (st == COH_SUCCESS)
    st = coh_buffer_write(plan->ctx, cells, 0, entries * sizeof(int32_t), table);
  free(table);
  if (st == COH_SUCCESS) {
    const coh_arg args[] = {COH_ARG_BUF(state),
                            COH_ARG_BUF(need),
                            COH_ARG_INT(b->o[0]),
                            COH_ARG_INT(b->o[1]),
                            COH_ARG_INT(b->o[2]),
                            COH_ARG_INT(b->n[0]),
                            COH_ARG_INT(b->n[1]),
                            COH_ARG_INT(b->n[2]),
                            COH_ARG_INT(d),
                            COH_ARG_INT(per_cell),
                            COH_ARG_BUF(plan->jit),
                            COH_ARG_BUF(plan->tbl),
                            COH_ARG_BUF(plan->cand3),
                            COH_ARG_BUF(cells),
                            COH_ARG_INT(c0[0]),
                            COH_ARG_INT(c0[1]),
                            COH_ARG_INT(c0[2]),
                            COH_ARG_INT(cn[0]),
                            COH_ARG_INT(cn[1]),
                            COH_ARG_INT(cn[2]),
                            COH_ARG_INT((int32_t)solid_start_key(plan)),
                            COH_ARG_INT((int)plan->params.start)};
    const size_t n = count_of(b);
    /* one work item per 16 voxels of a row */
    const size_t segments = ((size_t)b->n[0] + SOLID_LANES - 1) / SOLID_LANES;
    const coh_range r = range_of(segments * (size_t)b->n[1] * (size_t)b->n[2]);
    st = coh_op_enqueue(plan->ctx, &init_op, args, &r, n * 13, 0, NULL, NULL);
  }
  coh_buffer_destroy(&cells); /* OpenCL keeps it until the kernel has run */
  return st;
}

coh_status solid_enqueue_upsample(coh_solid_plan *plan, coh_buffer *parent, coh_buffer *pneed,
                                  const solid_box *pb, coh_buffer *child, coh_buffer *need,
                                  const solid_groups *groups, const solid_box *b, int d,
                                  int parent_final) {
  const int count = (int)groups->count[0]; /* need >= 1 */
  const coh_arg args[] = {
      COH_ARG_BUF(parent),    COH_ARG_BUF(pneed),           COH_ARG_INT(pb->o[0]),
      COH_ARG_INT(pb->o[1]),  COH_ARG_INT(pb->o[2]),        COH_ARG_INT(pb->n[0]),
      COH_ARG_INT(pb->n[1]),  COH_ARG_INT(pb->n[2]),        COH_ARG_BUF(child),
      COH_ARG_BUF(need),      COH_ARG_BUF(groups->buffer),  COH_ARG_INT((int)groups->offset[0]),
      COH_ARG_INT(count),     COH_ARG_INT(groups->axis[0]), COH_ARG_INT(b->o[0]),
      COH_ARG_INT(b->o[1]),   COH_ARG_INT(b->o[2]),         COH_ARG_INT(b->n[0]),
      COH_ARG_INT(b->n[1]),   COH_ARG_INT(b->n[2]),         COH_ARG_INT(d),
      COH_ARG_BUF(plan->tbl), COH_ARG_INT(parent_final)};
  if (count == 0) return COH_SUCCESS;
  const coh_range r = range_of((size_t)count);
  return coh_op_enqueue(plan->ctx, &upsample_op, args, &r, count_of(b) * (13 + 12 / 8), 0, NULL,
                        NULL);
}

static int ks(const coh_solid_plan *plan, int d, int *k3) {
  const coh_solid_params *p = &plan->params;
  int k2 = d == 0 ? p->k2_fine : p->k2_coarse;
  *k3 = d == 0 ? p->k3_fine : p->k3_coarse;
  if (k2 > plan->cands->k2) k2 = plan->cands->k2;
  if (*k3 > plan->cands->k3) *k3 = plan->cands->k3;
  return k2;
}

coh_status solid_enqueue_correct(coh_solid_plan *plan, coh_buffer *in, coh_buffer *out,
                                 coh_buffer *need, const solid_groups *groups, coh_buffer *col,
                                 const solid_box *b, int d, int q, int cls) {
  int k3, k2 = ks(plan, d, &k3);
  const size_t n = count_of(b);
  const int stage_groups = (int)groups->count[q]; /* need >= q + 1 */
  if (stage_groups == 0) return COH_SUCCESS;
  /* the level's box fits the kernels' 32-bit indices: checked by run_levels before any op */
  const int pad = (int)solid_col_pad(b);
  const coh_arg args[] = {COH_ARG_BUF(in),
                          COH_ARG_BUF(out),
                          COH_ARG_BUF(need),
                          COH_ARG_BUF(groups->buffer),
                          COH_ARG_INT((int)groups->offset[q]),
                          COH_ARG_INT(stage_groups),
                          COH_ARG_INT((int)solid_axis_stride(b, groups->axis[q])),
                          COH_ARG_BUF(col),
                          COH_ARG_INT(pad),
                          COH_ARG_INT((int)n + pad),
                          COH_ARG_INT(b->o[0]),
                          COH_ARG_INT(b->o[1]),
                          COH_ARG_INT(b->o[2]),
                          COH_ARG_INT(b->n[0]),
                          COH_ARG_INT(b->n[1]),
                          COH_ARG_INT(b->n[2]),
                          COH_ARG_INT(d),
                          COH_ARG_INT(q),
                          COH_ARG_INT(cls),
                          COH_ARG_INT(plan->params.use_3d),
                          COH_ARG_INT(k2),
                          COH_ARG_INT(k3),
                          COH_ARG_BUF(plan->tbl),
                          COH_ARG_BUF(plan->basis),
                          COH_ARG_BUF(plan->codes),
                          COH_ARG_BUF(plan->cand2),
                          COH_ARG_BUF(plan->cand3),
                          COH_ARG_BUF(plan->weight)};
  const coh_range r = range_of((size_t)stage_groups);
  const coh_solid_cands *c = plan->cands;
  const int d2 = solid_lv(c, d, 0)->d2;
  const coh_op *op = &correct_op;
  if (c->channels == 1 && d2 == 4) op = &correct_c1d4_op;
  if (c->channels == 3 && d2 == 4) op = &correct_c3d4_op;
  if (c->channels == 1 && d2 == 8) op = &correct_c1d8_op;
  if (c->channels == 3 && d2 == 8) op = &correct_c3d8_op;
  return coh_op_enqueue(plan->ctx, op, args, &r, n * 25, 0, NULL, NULL);
}

coh_status solid_enqueue_color(coh_solid_plan *plan, coh_buffer *state, const solid_box *b,
                               coh_buffer *out, const solid_box *cb, int d, int nch) {
  const coh_arg args[] = {COH_ARG_BUF(state),    COH_ARG_INT(b->o[0]),   COH_ARG_INT(b->o[1]),
                          COH_ARG_INT(b->o[2]),  COH_ARG_INT(b->n[0]),   COH_ARG_INT(b->n[1]),
                          COH_ARG_INT(b->n[2]),  COH_ARG_BUF(out),       COH_ARG_INT(cb->o[0]),
                          COH_ARG_INT(cb->o[1]), COH_ARG_INT(cb->o[2]),  COH_ARG_INT(cb->n[0]),
                          COH_ARG_INT(cb->n[1]), COH_ARG_INT(cb->n[2]),  COH_ARG_INT(d),
                          COH_ARG_INT(nch),      COH_ARG_BUF(plan->tbl), COH_ARG_BUF(plan->pix)};
  const size_t n = count_of(cb);
  const coh_range r = range_of(n);
  return coh_op_enqueue(plan->ctx, &color_op, args, &r, n * (12 + 5 * (size_t)nch), 0, NULL, NULL);
}

coh_status solid_enqueue_color_stage(coh_solid_plan *plan, coh_buffer *state, coh_buffer *need,
                                     const solid_groups *groups, const solid_box *b,
                                     coh_buffer *col, int d, int q) {
  const int count = (int)groups->count[q - 1]; /* need >= q */
  const int pad = (int)solid_col_pad(b);
  const coh_arg args[] = {COH_ARG_BUF(state),
                          COH_ARG_BUF(need),
                          COH_ARG_INT(q),
                          COH_ARG_BUF(groups->buffer),
                          COH_ARG_INT((int)groups->offset[q - 1]),
                          COH_ARG_INT(count),
                          COH_ARG_INT((int)solid_axis_stride(b, groups->axis[q - 1])),
                          COH_ARG_BUF(col),
                          COH_ARG_INT(pad),
                          COH_ARG_INT((int)count_of(b) + pad),
                          COH_ARG_INT(d),
                          COH_ARG_BUF(plan->tbl),
                          COH_ARG_BUF(plan->pix)};
  if (count == 0) return COH_SUCCESS;
  const coh_range r = range_of((size_t)count);
  const size_t ch = (size_t)plan->cands->channels;
  return coh_op_enqueue(plan->ctx, &color_stage_op, args, &r,
                        (size_t)count * SOLID_LANES * (12 + 5 * ch), 0, NULL, NULL);
}

/* ---- the plan ----------------------------------------------------------------------------- */

void coh_solid_params_defaults(coh_solid_params *p) {
  if (!p) return;
  memset(p, 0, sizeof *p);
  p->seed = 1;
  p->jitter = 1.0f;
  p->jitter_gaussians = 200;
  p->passes = 2;
  p->levels = 0; /* all */
  p->rule = COH_SOLID_JACOBI;
  p->use_3d = 1;
  p->k2_coarse = 4;
  p->k3_coarse = 12;
  p->k2_fine = 2;
  p->k3_fine = 4;
  p->tile = 64;
  p->share_coarse = 1;
  p->start = COH_SOLID_START_SLAB;
}

uint32_t solid_start_key(const coh_solid_plan *plan) {
  return solid_hash32(plan->params.seed ^ 0x3c6ef372u);
}

coh_status solid_params_check(const coh_solid_params *p, int file_levels, int *levels) {
  if (!(p->jitter >= 0.0f && p->jitter <= 8.0f))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: jitter %g (0 to 8)", (double)p->jitter);
  if (p->jitter_gaussians < 0 || p->jitter_gaussians > 2000)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: jitter Gaussians %d (0 to 2000)",
                    p->jitter_gaussians);
  if (p->passes < 0 || p->passes > COH_SOLID_MAX_PASSES)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: passes %d (0 to %d)", p->passes,
                    COH_SOLID_MAX_PASSES);
  if (p->rule != COH_SOLID_JACOBI && p->rule != COH_SOLID_SUBPASSES)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: unknown read rule %d", (int)p->rule);
  if (p->levels < 0 || p->levels > file_levels)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "solid: %d corrected levels asked, the candidate file has %d", p->levels,
                    file_levels);
  if (p->k2_coarse < 1 || p->k2_fine < 1 || p->k3_coarse < 1 || p->k3_fine < 1 ||
      p->k2_coarse > SOLID_MAX_K2 || p->k2_fine > SOLID_MAX_K2 || p->k3_coarse > SOLID_MAX_K3 ||
      p->k3_fine > SOLID_MAX_K3)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: candidate counts k2 %d/%d k3 %d/%d",
                    p->k2_coarse, p->k2_fine, p->k3_coarse, p->k3_fine);
  if (p->start != COH_SOLID_START_SLAB && p->start != COH_SOLID_START_SLAB_LAYERS &&
      p->start != COH_SOLID_START_PLANES)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: unknown start tiling %d", (int)p->start);
  if (p->tile < 8 || p->tile > 1024)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid: tile %d (8 to 1024)", p->tile);
  *levels = p->levels ? p->levels : file_levels;
  return COH_SUCCESS;
}

void coh_solid_plan_destroy(coh_solid_plan **plan) {
  if (!plan || !*plan) return;
  coh_solid_plan *p = *plan;
  coh_buffer_destroy(&p->tbl);
  coh_buffer_destroy(&p->pix);
  coh_buffer_destroy(&p->basis);
  coh_buffer_destroy(&p->codes);
  coh_buffer_destroy(&p->cand2);
  coh_buffer_destroy(&p->cand3);
  coh_buffer_destroy(&p->jit);
  coh_buffer_destroy(&p->weight);
  if (p->cache) solid_cache_clear(p->cache);
  free(p->cache);
  for (int d = 0; d < COH_SOLID_MAX_LEVELS; d++)
    for (int e = 0; e < 3; e++)
      free(p->usage[d][e]);
  free(p);
  *plan = NULL;
}

int coh_solid_plan_channels(const coh_solid_plan *plan) {
  return plan ? plan->cands->color_channels : 0;
}

static coh_status upload(coh_ctx *ctx, const void *data, size_t bytes, coh_buffer **b,
                         size_t *total) {
  if (bytes == 0) bytes = 4;
  coh_status st = coh_buffer_create(ctx, bytes, b);
  if (st == COH_SUCCESS && data) st = coh_buffer_write(ctx, *b, 0, bytes, data);
  *total += bytes;
  return st;
}

coh_status coh_solid_plan_create(coh_ctx *ctx, const coh_solid_cands *c,
                                 const coh_solid_params *params, coh_solid_plan **plan) {
  if (!plan) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid plan: plan is NULL");
  *plan = NULL;
  if (!ctx || !c) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid plan: NULL context or cands");
  coh_status st = COH_SUCCESS;
  coh_solid_plan *p = NULL;
  int32_t *tbl = NULL, jit[SOLID_J_SIZE];
  uint8_t *pix = NULL, *codes = NULL;
  int16_t *basis = NULL;
  uint32_t *cand2 = NULL, *cand3 = NULL;
  uint16_t *weight = NULL;
  coh_solid_params prm;
  if (params)
    prm = *params;
  else
    coh_solid_params_defaults(&prm);
  int levels;
  COH_TRY(st, solid_params_check(&prm, c->levels, &levels));
  p = coh_calloc(1, sizeof *p, "solid plan");
  if (!p) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  p->ctx = ctx;
  p->cands = c;
  p->params = prm;
  p->levels = levels;

  /* Sizes of the concatenated arrays, then the table of offsets. */
  const size_t ntbl = SOLID_TBL_HEAD + (size_t)COH_SOLID_MAX_LEVELS * 3 * SOLID_TBL_ENTRY;
  /* code offsets are multiples of 4 bytes: the kernels read codes of 4k dimensions as uints */
  size_t npix = 0, nbasis = 0, ncodes = 0, nc2 = 0, nc3 = 0, nweight = 0;
  const size_t slots = (size_t)SOLID_N * SOLID_N * (size_t)c->channels;
  for (int d = 0; d < c->levels; d++)
    for (int s = 0; s < c->sets; s++) {
      const solid_level *lv = &c->level[d][s];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      npix += n * (size_t)c->channels;
      nbasis += (size_t)lv->d2 * slots;
      ncodes += (n * (size_t)lv->d2 + 3) / 4 * 4;
      nc2 += n * (size_t)c->k2;
      nc3 += n * (size_t)c->k3 * 2;
      nweight += n;
    }
  if (nc3 > INT32_MAX || npix > INT32_MAX) {
    st = coh_fail(COH_ERROR_UNSUPPORTED, "solid plan: candidate arrays exceed 2^31 entries");
    goto cleanup;
  }
  tbl = coh_calloc(ntbl, sizeof(int32_t), "solid table");
  pix = coh_malloc(npix ? npix : 1, "solid pixels");
  basis = coh_malloc(nbasis * sizeof(int16_t), "solid basis");
  codes = coh_malloc(ncodes, "solid codes");
  cand2 = coh_malloc(nc2 * sizeof(uint32_t), "solid 2D candidates");
  cand3 = coh_malloc(nc3 * sizeof(uint32_t), "solid 3D candidates");
  weight = coh_malloc(nweight * sizeof(uint16_t), "solid reuse weights");
  if (!tbl || !pix || !basis || !codes || !cand2 || !cand3 || !weight) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  tbl[0] = c->channels;
  tbl[1] = c->color_channels;
  tbl[2] = c->d2;
  tbl[3] = c->k2;
  tbl[4] = c->k3;
  tbl[5] = c->levels;
  size_t opix = 0, obasis = 0, ocodes = 0, oc2 = 0, oc3 = 0, oweight = 0;
  for (int d = 0; d < c->levels; d++) {
    int32_t entry[3][SOLID_TBL_ENTRY];
    for (int s = 0; s < c->sets; s++) {
      const solid_level *lv = &c->level[d][s];
      const size_t n = (size_t)lv->w * (size_t)lv->h;
      int32_t *t = entry[s];
      memset(t, 0, sizeof entry[s]);
      t[SOLID_T_W] = lv->w;
      t[SOLID_T_H] = lv->h;
      t[SOLID_T_STEP] = lv->step;
      t[SOLID_T_MULT] = lv->mult;
      t[SOLID_T_PIX] = (int32_t)opix;
      t[SOLID_T_BASIS] = (int32_t)obasis;
      t[SOLID_T_CODES] = (int32_t)ocodes;
      t[SOLID_T_CAND2] = (int32_t)oc2;
      t[SOLID_T_CAND3] = (int32_t)oc3;
      t[SOLID_T_QSTEP] = lv->qstep;
      t[SOLID_T_MAGIC] = (int32_t)solid_div_magic(lv->w);
      t[SOLID_T_D2] = lv->d2;
      t[SOLID_T_WEIGHT] = (int32_t)oweight;
      for (int k = 0; k < lv->d2; k++)
        t[SOLID_T_QLO + k] = lv->qlo[k];
      memcpy(pix + opix, lv->pix, n * (size_t)c->channels);
      memcpy(basis + obasis, lv->basis, (size_t)lv->d2 * slots * sizeof(int16_t));
      memset(codes + ocodes, 0, (n * (size_t)lv->d2 + 3) / 4 * 4);
      memcpy(codes + ocodes, lv->codes, n * (size_t)lv->d2);
      memcpy(cand2 + oc2, lv->cand2, n * (size_t)c->k2 * sizeof(uint32_t));
      memcpy(cand3 + oc3, lv->cand3, n * (size_t)c->k3 * 2 * sizeof(uint32_t));
      for (size_t i = 0; i < n; i++)
        weight[oweight + i] = lv->weight ? lv->weight[i] : SOLID_WEIGHT_ONE;
      opix += n * (size_t)c->channels;
      obasis += (size_t)lv->d2 * slots;
      ocodes += (n * (size_t)lv->d2 + 3) / 4 * 4;
      oc2 += n * (size_t)c->k2;
      oc3 += n * (size_t)c->k3 * 2;
      oweight += n;
    }
    for (int e = 0; e < 3; e++)
      memcpy(tbl + solid_tbl_entry(d, e), entry[c->shared ? 0 : e], sizeof entry[0]);
  }
  solid_jitter_table(prm.jitter, jit);
  COH_TRY(st, upload(ctx, tbl, ntbl * sizeof(int32_t), &p->tbl, &p->bytes));
  COH_TRY(st, upload(ctx, pix, npix, &p->pix, &p->bytes));
  COH_TRY(st, upload(ctx, basis, nbasis * sizeof(int16_t), &p->basis, &p->bytes));
  COH_TRY(st, upload(ctx, codes, ncodes, &p->codes, &p->bytes));
  COH_TRY(st, upload(ctx, cand2, nc2 * sizeof(uint32_t), &p->cand2, &p->bytes));
  COH_TRY(st, upload(ctx, cand3, nc3 * sizeof(uint32_t), &p->cand3, &p->bytes));
  COH_TRY(st, upload(ctx, jit, sizeof jit, &p->jit, &p->bytes));
  COH_TRY(st, upload(ctx, weight, nweight * sizeof(uint16_t), &p->weight, &p->bytes));
  *plan = p;
  p = NULL;
cleanup:
  free(tbl);
  free(pix);
  free(basis);
  free(codes);
  free(cand2);
  free(cand3);
  free(weight);
  coh_solid_plan_destroy(&p);
  return st;
}
