/* cpu-ref twins of kernels/solid_synth.cl: the same integer arithmetic, voxel by voxel.
 * They also check the dependency chain: a stage that reads a voxel outside its input mask (or
 * its box) fails with COH_ERROR_INTERNAL, so every cpu-ref synthesis verifies ComputeMask. */
#include <limits.h>
#include <string.h>

#include "core/error.h"
#include "solid/synth.h"

typedef struct lvl {
  int w, h, step, mult, pix, basis, codes, cand2, cand3, qstep, d2, weight;
  const int32_t *qlo;
} lvl;

static lvl level_of(const int32_t *tbl, int d, int e) {
  const int32_t *t = tbl + solid_tbl_entry(d, e);
  lvl l = {t[SOLID_T_W],     t[SOLID_T_H],     t[SOLID_T_STEP],  t[SOLID_T_MULT],
           t[SOLID_T_PIX],   t[SOLID_T_BASIS], t[SOLID_T_CODES], t[SOLID_T_CAND2],
           t[SOLID_T_CAND3], t[SOLID_T_QSTEP], t[SOLID_T_D2],    t[SOLID_T_WEIGHT],
           t + SOLID_T_QLO};
  return l;
}

static uint32_t move(const lvl *l, uint32_t idx, int du, int dv) {
  int u = (int)(idx % (uint32_t)l->w), v = (int)(idx / (uint32_t)l->w);
  u = solid_mod(u + du * l->step, l->w);
  v = solid_mod(v + dv * l->step, l->h);
  return (uint32_t)u + (uint32_t)l->w * (uint32_t)v;
}

/* Volume offset of the in-plane offset (du, dv) of exemplar e (the cyclic mapping). */
static void plane_offset(int e, int du, int dv, int o[3]) {
  o[0] = e == 0 ? 0 : e == 1 ? dv : du;
  o[1] = e == 0 ? du : e == 1 ? 0 : dv;
  o[2] = e == 0 ? dv : e == 1 ? du : 0;
}

static int voxel_class(int32_t x, int32_t y, int32_t z) {
  return (x & 1) | (y & 1) << 1 | (z & 1) << 2;
}

coh_status solid_init_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  uint32_t *state = coh_ref_ptr(args[0]);
  const uint8_t *need = coh_ref_ptr(args[1]);
  const int32_t o[3] = {args[2].v.i32, args[3].v.i32, args[4].v.i32};
  const int32_t n[3] = {args[5].v.i32, args[6].v.i32, args[7].v.i32};
  const int d = args[8].v.i32;
  const int gaussians = args[9].v.i32; /* per lattice cell; the cells carry the seed */
  const int32_t *jit = coh_ref_ptr(args[10]);
  const int32_t *tbl = coh_ref_ptr(args[11]);
  const uint32_t *cand3 = coh_ref_ptr(args[12]);
  const int32_t *cells = coh_ref_ptr(args[13]);
  const int32_t c0[3] = {args[14].v.i32, args[15].v.i32, args[16].v.i32};
  const int32_t cn[3] = {args[17].v.i32, args[18].v.i32, args[19].v.i32};
  const uint32_t key = (uint32_t)args[20].v.i32;
  const int start = args[21].v.i32;
  const int k3max = tbl[4];
  const lvl lx = level_of(tbl, d, 0), ly = level_of(tbl, d, 1), lz = level_of(tbl, d, 2);
  size_t i = 0;
  for (int32_t z = 0; z < n[2]; z++)
    for (int32_t y = 0; y < n[1]; y++)
      for (int32_t x = 0; x < n[0]; x++, i++) {
        uint32_t *s = state + 3 * i;
        if (!need[i]) {
          s[0] = s[1] = s[2] = 0;
          continue;
        }
        const int32_t v[3] = {o[0] + x, o[1] + y, o[2] + z};
        int32_t j[3];
        solid_jitter_from_cells(jit, cells, gaussians, c0, cn, v, j);
        const int32_t u[3] = {v[0] + j[0], v[1] + j[1], v[2] + j[2]};
        if (start == COH_SOLID_START_PLANES) { /* E_x at (y, z), E_y at (z, x), E_z at (x, y) */
          const lvl *le[3] = {&lx, &ly, &lz};
          for (int e = 0; e < 3; e++) {
            const uint32_t h = solid_hash32(key ^ (uint32_t)(e + 1) * 0x9e3779b9u);
            const int a = u[(e + 1) % 3] * le[e]->step + (int)(h % (uint32_t)le[e]->w);
            const int b = u[(e + 2) % 3] * le[e]->step + (int)((h >> 16) % (uint32_t)le[e]->h);
            s[e] = (uint32_t)solid_mod(a, le[e]->w) +
                   (uint32_t)le[e]->w * (uint32_t)solid_mod(b, le[e]->h);
          }
          continue;
        }
        /* The candidate slab of E_z (plane xy), 5 voxels thick, tiled; with slab layers, each
         * layer shifted by its own hashed offset. */
        int sx = 0, sy = 0;
        if (start == COH_SOLID_START_SLAB_LAYERS) {
          const uint32_t h =
              solid_hash32(key ^ solid_hash32((uint32_t)solid_floor_div(u[2], SOLID_N)));
          sx = (int)(h % (uint32_t)lz.w);
          sy = (int)((h >> 16) % (uint32_t)lz.h);
        }
        const uint32_t p = (uint32_t)solid_mod(u[0] * lz.step + sx, lz.w) +
                           (uint32_t)lz.w * (uint32_t)solid_mod(u[1] * lz.step + sy, lz.h);
        const int wz = solid_mod(u[2], SOLID_N) - SOLID_HALF;
        const uint32_t *c = cand3 + lz.cand3 + (size_t)p * (size_t)k3max * 2;
        s[0] = move(&lx, c[0], 0, wz); /* E_x: v runs along z */
        s[1] = move(&ly, c[1], wz, 0); /* E_y: u runs along z */
        s[2] = p;
      }
  return COH_SUCCESS;
}

coh_status solid_upsample_ref(const coh_arg *args, const coh_range *range) {
  (void)range; /* args[10..13], the kernel's groups: every voxel is computed */
  const uint32_t *parent = coh_ref_ptr(args[0]);
  const uint8_t *pneed = coh_ref_ptr(args[1]);
  const int32_t po[3] = {args[2].v.i32, args[3].v.i32, args[4].v.i32};
  const int32_t pn[3] = {args[5].v.i32, args[6].v.i32, args[7].v.i32};
  uint32_t *child = coh_ref_ptr(args[8]);
  const uint8_t *need = coh_ref_ptr(args[9]);
  const int32_t o[3] = {args[14].v.i32, args[15].v.i32, args[16].v.i32};
  const int32_t n[3] = {args[17].v.i32, args[18].v.i32, args[19].v.i32};
  const int d = args[20].v.i32;
  const int32_t *tbl = coh_ref_ptr(args[21]);
  const int parent_final = args[22].v.i32;
  lvl l[3];
  for (int e = 0; e < 3; e++)
    l[e] = level_of(tbl, d, e);
  size_t i = 0;
  for (int32_t z = 0; z < n[2]; z++)
    for (int32_t y = 0; y < n[1]; y++)
      for (int32_t x = 0; x < n[0]; x++, i++) {
        uint32_t *s = child + 3 * i;
        if (!need[i]) {
          s[0] = s[1] = s[2] = 0;
          continue;
        }
        const int32_t v[3] = {o[0] + x, o[1] + y, o[2] + z};
        int32_t pr[3], off[3];
        for (int a = 0; a < 3; a++) {
          pr[a] = solid_floor_div(v[a], 2) - po[a];
          off[a] = v[a] - 2 * solid_floor_div(v[a], 2);
          if (pr[a] < 0 || pr[a] >= pn[a])
            return coh_fail(COH_ERROR_INTERNAL,
                            "solid.upsample reference: voxel (%d,%d,%d) of level %d has its parent "
                            "outside the parent box",
                            v[0], v[1], v[2], d);
        }
        const size_t pi =
            (size_t)pr[0] + (size_t)pn[0] * ((size_t)pr[1] + (size_t)pn[1] * (size_t)pr[2]);
        if (pneed[pi] < parent_final) /* only those hold the parent level's final values */
          return coh_fail(COH_ERROR_INTERNAL,
                          "solid.upsample reference: voxel (%d,%d,%d) of level %d reads a parent "
                          "outside the parent's final mask",
                          v[0], v[1], v[2], d);
        /* In-plane child offsets (u, v) of each exemplar: E_x (y, z), E_y (z, x), E_z (x, y). */
        const int ou[3] = {off[1], off[2], off[0]}, ov[3] = {off[2], off[0], off[1]};
        for (int e = 0; e < 3; e++) {
          const int pw = l[e].mult == 2 ? l[e].w / 2 : l[e].w; /* parent level width */
          const uint32_t c = parent[3 * pi + (size_t)e];
          int u = (int)(c % (uint32_t)pw), vv = (int)(c / (uint32_t)pw);
          u = solid_mod(u * l[e].mult + ou[e] * l[e].step, l[e].w);
          vv = solid_mod(vv * l[e].mult + ov[e] * l[e].step, l[e].h);
          s[e] = (uint32_t)u + (uint32_t)l[e].w * (uint32_t)vv;
        }
      }
  return COH_SUCCESS;
}

static int32_t code_distance(const uint8_t *a, const int32_t *b, int d2) {
  int32_t s = 0;
  for (int k = 0; k < d2; k++) {
    int32_t e = (int32_t)a[k] - b[k];
    s += e * e;
  }
  return s;
}

coh_status solid_correct_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const uint32_t *in = coh_ref_ptr(args[0]);
  uint32_t *out = coh_ref_ptr(args[1]);
  const uint8_t *need = coh_ref_ptr(args[2]);
  /* args[3..6], the kernel's list of voxel groups, are not used: every voxel is visited, so a
   * list that misses one shows as a difference from the device */
  const uint16_t *col = coh_ref_ptr(args[7]);
  const size_t cpad = (size_t)args[8].v.i32, cplane = (size_t)args[9].v.i32;
  const int32_t o[3] = {args[10].v.i32, args[11].v.i32, args[12].v.i32};
  const int32_t n[3] = {args[13].v.i32, args[14].v.i32, args[15].v.i32};
  const int d = args[16].v.i32, q = args[17].v.i32, cls = args[18].v.i32;
  const int use3d = args[19].v.i32, K2 = args[20].v.i32, K3 = args[21].v.i32;
  const int32_t *tbl = coh_ref_ptr(args[22]);
  const int16_t *basis = coh_ref_ptr(args[23]);
  const uint8_t *codes = coh_ref_ptr(args[24]);
  const uint32_t *cand2 = coh_ref_ptr(args[25]);
  const uint32_t *cand3 = coh_ref_ptr(args[26]);
  const uint16_t *weight = coh_ref_ptr(args[27]);
  const int C = tbl[0], k2max = tbl[3], k3max = tbl[4];
  const int slots = SOLID_N * SOLID_N * C;
  lvl l[3];
  for (int e = 0; e < 3; e++)
    l[e] = level_of(tbl, d, e);
  const int D2 = l[0].d2;
  size_t i = 0;
  for (int32_t z = 0; z < n[2]; z++)
    for (int32_t y = 0; y < n[1]; y++)
      for (int32_t x = 0; x < n[0]; x++, i++) {
        const int32_t v[3] = {o[0] + x, o[1] + y, o[2] + z};
        if (need[i] < q + 1) continue; /* not read after this stage: left as it is */
        if (cls >= 0 && voxel_class(v[0], v[1], v[2]) != cls) {
          memcpy(out + 3 * i, in + 3 * i, 3 * sizeof(uint32_t));
          continue;
        }
        /* The current 3-neighbourhood, plane by plane, projected on each exemplar's basis. */
        int32_t vcode[3][SOLID_MAX_D2];
        for (int e = 0; e < 3; e++) {
          int32_t vals[SOLID_N * SOLID_N * SOLID_MAX_CH];
          int slot = 0;
          for (int dv = -SOLID_HALF; dv <= SOLID_HALF; dv++)
            for (int du = -SOLID_HALF; du <= SOLID_HALF; du++, slot++) {
              int off[3];
              plane_offset(e, du, dv, off);
              const int32_t r[3] = {x + off[0], y + off[1], z + off[2]};
              if (r[0] < 0 || r[0] >= n[0] || r[1] < 0 || r[1] >= n[1] || r[2] < 0 || r[2] >= n[2])
                return coh_fail(COH_ERROR_INTERNAL,
                                "solid.correct reference: voxel (%d,%d,%d) of level %d stage %d "
                                "reads outside its box",
                                v[0], v[1], v[2], d, q);
              const size_t j =
                  (size_t)r[0] + (size_t)n[0] * ((size_t)r[1] + (size_t)n[1] * (size_t)r[2]);
              if (need[j] < q)
                return coh_fail(COH_ERROR_INTERNAL,
                                "solid.correct reference: voxel (%d,%d,%d) of level %d stage %d "
                                "reads (%d,%d,%d), outside the stage's input mask",
                                v[0], v[1], v[2], d, q, o[0] + r[0], o[1] + r[1], o[2] + r[2]);
              for (int c = 0; c < C; c++)
                vals[slot * C + c] = col[cpad + (size_t)c * cplane + j];
            }
          for (int k = 0; k < D2; k++) {
            int32_t s = 0;
            const int16_t *b = basis + l[e].basis + (size_t)k * (size_t)slots;
            for (int m = 0; m < slots; m++)
              s += (int32_t)b[m] * vals[m];
            int32_t c = (s - l[e].qlo[k]) / l[e].qstep;
            vcode[e][k] = c < 0 ? 0 : c > 255 ? 255 : c;
          }
        }
        /* Step 1: the best 2D k-coherent candidate in each direction. */
        uint32_t best2[3];
        for (int e = 0; e < 3; e++) {
          int32_t best = INT32_MAX;
          best2[e] = 0;
          for (int dv = -1; dv <= 1; dv++)
            for (int du = -1; du <= 1; du++) {
              int off[3];
              plane_offset(e, du, dv, off);
              const size_t j =
                  (size_t)(x + off[0]) +
                  (size_t)n[0] * ((size_t)(y + off[1]) + (size_t)n[1] * (size_t)(z + off[2]));
              const uint32_t p = move(&l[e], in[3 * j + (size_t)e], -du, -dv);
              for (int k = 0; k < K2; k++) {
                const uint32_t c = cand2[l[e].cand2 + (size_t)p * (size_t)k2max + (size_t)k];
                const int32_t dist =
                    (int32_t)weight[l[e].weight + (size_t)c] *
                    code_distance(codes + l[e].codes + (size_t)c * (size_t)D2, vcode[e], D2);
                if (dist < best) {
                  best = dist;
                  best2[e] = c;
                }
              }
            }
        }
        uint32_t *res = out + 3 * i;
        if (!use3d) {
          res[0] = best2[0];
          res[1] = best2[1];
          res[2] = best2[2];
          continue;
        }
        /* Step 2: the 3D candidates of the three best pixels, on the whole 3-neighbourhood. */
        int32_t best = INT32_MAX;
        for (int e = 0; e < 3; e++)
          for (int k = 0; k < K3; k++) {
            const uint32_t *c =
                cand3 + l[e].cand3 + ((size_t)best2[e] * (size_t)k3max + (size_t)k) * 2;
            uint32_t t[3];
            t[e] = best2[e];
            t[(e + 1) % 3] = c[0];
            t[(e + 2) % 3] = c[1];
            int32_t dist = 0;
            for (int f = 0; f < 3; f++)
              dist += (int32_t)weight[l[f].weight + (size_t)t[f]] *
                      code_distance(codes + l[f].codes + (size_t)t[f] * (size_t)D2, vcode[f], D2);
            if (dist < best) {
              best = dist;
              res[0] = t[0];
              res[1] = t[1];
              res[2] = t[2];
            }
          }
      }
  return COH_SUCCESS;
}

coh_status solid_color_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  const uint32_t *state = coh_ref_ptr(args[0]);
  const int32_t o[3] = {args[1].v.i32, args[2].v.i32, args[3].v.i32};
  const int32_t n[3] = {args[4].v.i32, args[5].v.i32, args[6].v.i32};
  uint16_t *out = coh_ref_ptr(args[7]);
  const int32_t co[3] = {args[8].v.i32, args[9].v.i32, args[10].v.i32};
  const int32_t cn[3] = {args[11].v.i32, args[12].v.i32, args[13].v.i32};
  const int d = args[14].v.i32, nch = args[15].v.i32;
  const int32_t *tbl = coh_ref_ptr(args[16]);
  const uint8_t *pix = coh_ref_ptr(args[17]);
  const int C = tbl[0];
  const lvl l0 = level_of(tbl, d, 0), l1 = level_of(tbl, d, 1), l2 = level_of(tbl, d, 2);
  size_t i = 0;
  for (int32_t z = 0; z < cn[2]; z++)
    for (int32_t y = 0; y < cn[1]; y++)
      for (int32_t x = 0; x < cn[0]; x++, i++) {
        const int32_t r[3] = {co[0] + x - o[0], co[1] + y - o[1], co[2] + z - o[2]};
        if (r[0] < 0 || r[0] >= n[0] || r[1] < 0 || r[1] >= n[1] || r[2] < 0 || r[2] >= n[2])
          return coh_fail(COH_ERROR_INTERNAL, "solid.color reference: box outside the state");
        const uint32_t *t =
            state +
            3 * ((size_t)r[0] + (size_t)n[0] * ((size_t)r[1] + (size_t)n[1] * (size_t)r[2]));
        for (int c = 0; c < nch; c++)
          out[i * (size_t)nch + (size_t)c] =
              (uint16_t)(pix[l0.pix + (size_t)t[0] * (size_t)C + (size_t)c] +
                         pix[l1.pix + (size_t)t[1] * (size_t)C + (size_t)c] +
                         pix[l2.pix + (size_t)t[2] * (size_t)C + (size_t)c]);
      }
  return COH_SUCCESS;
}

coh_status solid_color_stage_ref(const coh_arg *args, const coh_range *range) {
  (void)range;
  /* args[3..6], the kernel's groups, are not used: every voxel with need >= need_min is
   * computed, so a list that misses one shows as a difference from the device */
  const uint32_t *state = coh_ref_ptr(args[0]);
  const uint8_t *need = coh_ref_ptr(args[1]);
  const int need_min = args[2].v.i32;
  uint16_t *out = coh_ref_ptr(args[7]);
  const size_t pad = (size_t)args[8].v.i32, plane = (size_t)args[9].v.i32;
  const int d = args[10].v.i32;
  const int32_t *tbl = coh_ref_ptr(args[11]);
  const uint8_t *pix = coh_ref_ptr(args[12]);
  const size_t n = plane - pad;
  const int C = tbl[0];
  const lvl l0 = level_of(tbl, d, 0), l1 = level_of(tbl, d, 1), l2 = level_of(tbl, d, 2);
  for (size_t i = 0; i < n; i++) {
    if (need[i] < need_min) continue;
    const uint32_t *t = state + 3 * i;
    for (int c = 0; c < C; c++)
      out[pad + (size_t)c * plane + i] =
          (uint16_t)(pix[l0.pix + (size_t)t[0] * (size_t)C + (size_t)c] +
                     pix[l1.pix + (size_t)t[1] * (size_t)C + (size_t)c] +
                     pix[l2.pix + (size_t)t[2] * (size_t)C + (size_t)c]);
  }
  return COH_SUCCESS;
}
