/* Lazy solid synthesis (thesis ch.7): start-level tiling + jitter, coordinate inheritance, the
 * correction pass with the two-step candidate search, and voxel colours. Twins of
 * host/solid/synth_ref.c. Integer arithmetic only (distances are SSD of 8-bit PCA codes, ties go
 * to the first candidate in a fixed order), so every device gives the same bits.
 *
 * One work item per voxel of a level box (x-fastest). The state holds 3 exemplar pixel indices
 * per voxel. The table `tbl` describes every (level, exemplar): see host/solid/synth.h. */

#define HEAD 16
#define ENTRY 32
#define T_W 0
#define T_H 1
#define T_STEP 2
#define T_MULT 3
#define T_PIX 4
#define T_BASIS 5
#define T_CODES 6
#define T_CAND2 7
#define T_CAND3 8
#define T_QSTEP 9
#define T_QLO 10
#define T_MAGIC 22
#define T_D2 23
#define T_WEIGHT 24
#define MAX_D2 12

#define J_M 0
#define J_RC2 8
#define J_AQ 16
#define J_DIR 24
#define J_EXP (24 + 3 * 64)
#define JIT_CELL 8
#define JIT_REACH 8
#define JIT_EXP 160

inline int tbl_at(int d, int e) { return HEAD + (d * 3 + e) * ENTRY; }

/* lowbias32, as solid_hash32 on the host */
inline uint hash32(uint v) {
  v ^= v >> 16;
  v *= 0x7feb352dU;
  v ^= v >> 15;
  v *= 0x846ca68bU;
  v ^= v >> 16;
  return v;
}

inline int pmod(int a, int m) {
  int r = a % m;
  return r < 0 ? r + m : r;
}

inline int fdiv(int a, int b) {
  int q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

/* (u + du*step, v + dv*step) toroidally, without integer division: idx / w through the table's
 * magic multiplier, and one wrap, since |du*step| <= 2 * 2^(levels-1) < w (the coarsest level
 * keeps 4 pixels). Same values as the reference's % and solid_mod. */
inline uint move_px(__global const int *tbl, int t, uint idx, int du, int dv) {
  const int w = tbl[t + T_W], h = tbl[t + T_H], step = tbl[t + T_STEP];
  const uint vq = mul_hi(idx, (uint)tbl[t + T_MAGIC]);
  int u = (int)(idx - vq * (uint)w) + du * step, v = (int)vq + dv * step;
  u = u < 0 ? u + w : u >= w ? u - w : u;
  v = v < 0 ? v + h : v >= h ? v - h : v;
  return (uint)u + (uint)w * (uint)v;
}

/* ---- 16 voxels per work item ---------------------------------------------------------------
 * The CPU devices (PoCL) do not vectorise a kernel with loops across work items, so the costly
 * kernels give each work item 16 consecutive voxels as the 16 lanes of int16/uint16 vectors. A
 * lane's arithmetic (and candidate order) is that of the reference, one voxel at a time, so every
 * lane's result is the same; lanes whose voxel is not wanted compute on whatever their clamped or
 * padded reads see, and their results are dropped. */
#define VL 16
#define LANE_IOTA ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
/* 16 loads at signed 32-bit indices (which AVX-512 gathers take as they are; unsigned ones
 * would be widened to 64 bits first, two gathers of 8). */
inline uint16 gather_u32(__global const uint *p, uint16 index) {
  const int16 ix = as_int16(index);
  return (uint16)(p[ix.s0], p[ix.s1], p[ix.s2], p[ix.s3], p[ix.s4], p[ix.s5], p[ix.s6], p[ix.s7],
                  p[ix.s8], p[ix.s9], p[ix.sa], p[ix.sb], p[ix.sc], p[ix.sd], p[ix.se], p[ix.sf]);
}
inline int16 gather_u16(__global const ushort *p, int16 ix) {
  return convert_int16((ushort16)(p[ix.s0], p[ix.s1], p[ix.s2], p[ix.s3], p[ix.s4], p[ix.s5],
                                  p[ix.s6], p[ix.s7], p[ix.s8], p[ix.s9], p[ix.sa], p[ix.sb],
                                  p[ix.sc], p[ix.sd], p[ix.se], p[ix.sf]));
}
inline uint16 gather_u8(__global const uchar *p, uint16 index) {
  const int16 ix = as_int16(index);
  return convert_uint16((uchar16)(p[ix.s0], p[ix.s1], p[ix.s2], p[ix.s3], p[ix.s4], p[ix.s5],
                                  p[ix.s6], p[ix.s7], p[ix.s8], p[ix.s9], p[ix.sa], p[ix.sb],
                                  p[ix.sc], p[ix.sd], p[ix.se], p[ix.sf]));
}

/* The start-level triple of voxel v displaced by the jitter j (start: coh_solid_start). Slab:
 * the candidate slab of E_z (plane xy), 5 voxels thick, tiled; with slab layers each 5-voxel
 * layer shifted in xy by its own hashed offset. Planes: each exemplar tiled in its own plane. */
inline void init_triple(__global const int *tbl, __global const uint *cand3, int d, int3 v,
                        const int *j, uint key, int start, __global uint *s) {
  const int ux = v.x + j[0], uy = v.y + j[1], uz = v.z + j[2];
  const int tx = tbl_at(d, 0), ty = tbl_at(d, 1), tz = tbl_at(d, 2);
  if (start == 2) { /* E_x at (y, z), E_y at (z, x), E_z at (x, y) */
    const int uu[3] = {uy, uz, ux}, vv[3] = {uz, ux, uy}, te[3] = {tx, ty, tz};
    for (int e = 0; e < 3; e++) {
      const uint h = hash32(key ^ (uint)(e + 1) * 0x9e3779b9u);
      const int w = tbl[te[e] + T_W], hh = tbl[te[e] + T_H], st = tbl[te[e] + T_STEP];
      const int a = uu[e] * st + (int)(h % (uint)w), b = vv[e] * st + (int)((h >> 16) % (uint)hh);
      s[e] = (uint)pmod(a, w) + (uint)w * (uint)pmod(b, hh);
    }
    return;
  }
  const int wz_ = tbl[tz + T_W], hz_ = tbl[tz + T_H], sz_ = tbl[tz + T_STEP];
  int sx = 0, sy = 0;
  if (start == 1) {
    const uint h = hash32(key ^ hash32((uint)fdiv(uz, 5)));
    sx = (int)(h % (uint)wz_);
    sy = (int)((h >> 16) % (uint)hz_);
  }
  const uint p = (uint)pmod(ux * sz_ + sx, wz_) + (uint)wz_ * (uint)pmod(uy * sz_ + sy, hz_);
  const int wz = pmod(uz, 5) - 2;
  __global const uint *c = cand3 + tbl[tz + T_CAND3] + (size_t)p * (size_t)tbl[4] * 2;
  s[0] = move_px(tbl, tx, c[0], 0, wz); /* E_x: v runs along z */
  s[1] = move_px(tbl, ty, c[1], wz, 0); /* E_y: u runs along z */
  s[2] = p;
}

/* One work item per 16 x-consecutive voxels of a box row: the lanes share y and z, so the
 * Gaussians of the cells that any of them reaches are visited once for all 16 (a voxel's own
 * cells are a subset, and a Gaussian of another cell fails the voxel's reach test, so each lane
 * sums exactly the terms of jitter_at, in another order: integer sums, the same bits). */
__kernel void coh_solid_init(__global uint *state, __global const uchar *need, int ox, int oy,
                             int oz, int nx, int ny, int nz, int d, int gaussians,
                             __global const int *t, __global const int *tbl,
                             __global const uint *cand3, __global const int *cells, int c0x,
                             int c0y, int c0z, int cnx, int cny, int cnz, int key, int start) {
  const int segments = (nx + VL - 1) / VL;
  const int g = (int)get_global_id(0);
  if (g >= segments * ny * nz) return;
  const int x0 = (g % segments) * VL, y = (g / segments) % ny, z = g / (segments * ny);
  const int lanes = min(VL, nx - x0);
  const size_t row = (size_t)nx * ((size_t)y + (size_t)ny * (size_t)z) + (size_t)x0;
  int needed = 0;
  for (int l = 0; l < lanes; l++)
    needed |= need[row + (size_t)l];
  int jit[3][VL];
  if (needed) {
    const int vx0 = ox + x0, vy = oy + y, vz = oz + z;
    const int R = JIT_REACH, Rq = JIT_REACH * 16;
    const int16 px = (LANE_IOTA + vx0) * 16;
    const int py = vy * 16, pz = vz * 16;
    int16 sum0 = 0, sum1 = 0, sum2 = 0;
    for (int cz = fdiv(vz - R, JIT_CELL); cz <= fdiv(vz + R, JIT_CELL); cz++)
      for (int cy = fdiv(vy - R, JIT_CELL); cy <= fdiv(vy + R, JIT_CELL); cy++)
        for (int cx = fdiv(vx0 - R, JIT_CELL); cx <= fdiv(vx0 + lanes - 1 + R, JIT_CELL); cx++) {
          const size_t cell = (size_t)(cx - c0x) +
                              (size_t)cnx * ((size_t)(cy - c0y) + (size_t)cny * (size_t)(cz - c0z));
          __global const int *gs = cells + cell * (size_t)gaussians * 5;
          for (int i = 0; i < gaussians; i++, gs += 5) {
            const int dy = py - gs[1], dz = pz - gs[2];
            if (dy > Rq || dy < -Rq || dz > Rq || dz < -Rq) continue;
            const int16 dx = px - gs[0];
            const int cls = gs[3];
            const int16 r2 = dx * dx + (dy * dy + dz * dz);
            const int16 in = dx <= Rq && dx >= -Rq && r2 < t[J_RC2 + cls];
            if (!any(in)) continue;
            /* r2 of the lanes out of reach set to 0: their product could overflow */
            const int16 idx = min((select((int16)0, r2, in) * t[J_M + cls]) / 65536, JIT_EXP - 1);
            const int16 e = as_int16(gather_u32((__global const uint *)t + J_EXP, as_uint16(idx)));
            const int16 w = select((int16)0, (e * t[J_AQ + cls]) / 32768, in);
            __global const int *dir = t + J_DIR + 3 * gs[4];
            sum0 += (w * dir[0]) / 4096;
            sum1 += (w * dir[1]) / 4096;
            sum2 += (w * dir[2]) / 4096;
          }
        }
    vstore16(sum0, 0, jit[0]);
    vstore16(sum1, 0, jit[1]);
    vstore16(sum2, 0, jit[2]);
  }
  for (int l = 0; l < lanes; l++) {
    __global uint *s = state + 3 * (row + (size_t)l);
    if (!need[row + (size_t)l]) {
      s[0] = s[1] = s[2] = 0;
      continue;
    }
    const int j[3] = {fdiv(jit[0][l] + 128, 256), fdiv(jit[1][l] + 128, 256),
                      fdiv(jit[2][l] + 128, 256)};
    init_triple(tbl, cand3, d, (int3)(ox + x0 + l, oy + y, oz + z), j, (uint)key, start, s);
  }
}

/* Coordinate inheritance for the voxels of the groups listed for need >= 1 (the rest of the
 * child box stays as it is: zeroed). One work item per group; its voxels run along lane_axis
 * (x: consecutive box indices, which may wrap to the next row). */
__kernel void coh_solid_upsample(__global const uint *parent, __global const uchar *pneed, int pox,
                                 int poy, int poz, int pnx, int pny, int pnz, __global uint *child,
                                 __global const uchar *need, __global const uint *groups,
                                 int group_offset, int group_count, int lane_axis, int ox, int oy,
                                 int oz, int nx, int ny, int nz, int d, __global const int *tbl,
                                 int parent_final /* checked by the reference only */) {
  if ((int)get_global_id(0) >= group_count) return;
  const uint group = groups[group_offset + (int)get_global_id(0)];
  const int i0 = (int)(group >> 4), count = (int)(group & 15u) + 1;
  const int stride = lane_axis == 0 ? 1 : lane_axis == 1 ? nx : nx * ny;
  int x = i0 % nx, y = (i0 / nx) % ny, z = i0 / (nx * ny);
  for (int l = 0; l < count; l++) {
    __global uint *s = child + 3 * (size_t)(i0 + l * stride);
    const int v[3] = {ox + x, oy + y, oz + z};
    const int po[3] = {pox, poy, poz}, pn[3] = {pnx, pny, pnz};
    int pr[3], off[3];
    for (int a = 0; a < 3; a++) {
      pr[a] = clamp(fdiv(v[a], 2) - po[a], 0, pn[a] - 1); /* in the box by construction */
      off[a] = v[a] - 2 * fdiv(v[a], 2);
    }
    const size_t pi = (size_t)pr[0] + (size_t)pnx * ((size_t)pr[1] + (size_t)pny * (size_t)pr[2]);
    const int ou[3] = {off[1], off[2], off[0]}, ov[3] = {off[2], off[0], off[1]};
    for (int e = 0; e < 3; e++) {
      const int t = tbl_at(d, e);
      const int w = tbl[t + T_W], h = tbl[t + T_H], step = tbl[t + T_STEP], mult = tbl[t + T_MULT];
      const uint c = parent[3 * pi + (size_t)e];
      /* c / pw, with pw = w / mult the parent's width, by the table's multiplier for w:
       * c / (w / 2) = 2c / w for the even widths of a pyramid (no integer division) */
      const uint vq = mul_hi(c * (uint)mult, (uint)tbl[t + T_MAGIC]);
      const int pw = w / mult;
      int u = (int)c - (int)vq * pw, vv = (int)vq;
      /* pmod(x, w) of 0 <= x < 2 w (mult * (pw - 1) + step < 2 w): one wrap */
      u = u * mult + ou[e] * step;
      vv = vv * mult + ov[e] * step;
      u = u >= w ? u - w : u;
      vv = vv >= h ? vv - h : vv;
      s[e] = (uint)u + (uint)w * (uint)vv;
    }
    if (lane_axis == 1) /* runs along y or z stay in their line */
      y++;
    else if (lane_axis == 2)
      z++;
    else if (++x == nx) { /* the next voxel of a run along x may start the next row */
      x = 0;
      if (++y == ny) {
        y = 0;
        z++;
      }
    }
  }
}

/* ---- the correction --------------------------------------------------------------------- */

/* move_px for 16 pixel indices (the same arithmetic lane by lane). */
inline uint16 move_px16(__global const int *tbl, int t, uint16 idx, int du, int dv) {
  const int w = tbl[t + T_W], h = tbl[t + T_H], step = tbl[t + T_STEP];
  const uint16 vq = mul_hi(idx, (uint16)((uint)tbl[t + T_MAGIC]));
  int16 u = as_int16(idx - vq * (uint)w) + du * step, v = as_int16(vq) + dv * step;
  u = select(u, u + w, u < 0);
  u = select(u, u - w, u >= w);
  v = select(v, v + h, v < 0);
  v = select(v, v - h, v >= h);
  return as_uint16(u) + (uint)w * as_uint16(v);
}

/* SSD between the codes of 16 candidates (codes: this exemplar level's codes) and 16 current
 * codes vc[0..D2). With 4k dimensions a code is k aligned uints (the level offsets are
 * multiples of 4). */
inline int16 code_distance16(__global const uchar *codes, uint16 cand, const int16 *vc,
                             const int D2) {
  int16 s = 0;
  if (D2 % 4 == 0) {
    const uint16 base = cand * (uint)(D2 / 4);
    for (int w = 0; w < D2 / 4; w++) {
      const uint16 c = gather_u32((__global const uint *)codes, base + (uint)w);
#pragma unroll
      for (int k = 0; k < 4; k++) {
        const int16 e = as_int16((c >> (uint)(8 * k)) & 255u) - vc[4 * w + k];
        s += e * e;
      }
    }
  } else {
    const uint16 base = cand * (uint)D2;
    for (int k = 0; k < D2; k++) {
      const int16 e = as_int16(gather_u8(codes, base + (uint)k)) - vc[k];
      s += e * e;
    }
  }
  return s;
}

/* (s - qlo) / qstep clamped to 0..255 as in the reference (integer division, truncated): an
 * estimate in float, exact after one correction step (its error is far below one for
 * quotients up to 256, and qstep < 2^23 is checked when a file is read). */
inline int16 quantize16(int16 proj, int qlo, int qstep, float inv) {
  const int16 num = clamp(proj - qlo, 0, 256 * qstep - 1);
  int16 c = clamp(convert_int16(convert_float16(num) * inv), 0, 255);
  c = c - ((c + 1) * qstep <= num) + (c * qstep > num); /* comparisons give -1 where true */
  return c;
}

#define CORRECT_ARGS                                                                               \
  __global const uint *in, __global uint *out, __global const uchar *need,                         \
      __global const uint *groups, int group_offset, int group_count, int lane_stride,             \
      __global const ushort *col, int cpad, int cplane, int ox, int oy, int oz, int nx, int ny,    \
      int nz, int d, int q, int cls, int use3d, int K2, int K3, __global const int *tbl,           \
      __global const short *basis, __global const uchar *codes, __global const uint *cand2,        \
      __global const uint *cand3, __global const ushort *weight
#define CORRECT_PASS                                                                               \
  in, out, need, groups, group_offset, group_count, lane_stride, col, cpad, cplane, ox, oy, oz,    \
      nx, ny, nz, d, q, cls, use3d, K2, K3, tbl, basis, codes, cand2, cand3, weight

/* The colour sums of one channel at 16 lanes: contiguous along x, gathered along y or z. */
inline int16 load_lanes(__global const ushort *p, int lane_stride, int16 lane) {
  return lane_stride == 1 ? convert_int16(vload16(0, p)) : gather_u16(p, lane);
}

/* One correction stage for one group of up to 16 voxels that the stage computes (need >= q + 1),
 * listed by the host as (start << 4) | (count - 1): runs of such voxels along one axis, cut every
 * 16 from their first voxel, voxel l at start + l * lane_stride. Along x (stride 1) runs are
 * consecutive box indices and may wrap to the next row; the host takes y or z where that gives
 * fewer groups (a cut normal to x is one voxel thick along x). C (channels) and D2 (PCA
 * dimensions) are arguments so that the kernels below can fix them at compile time; the generic
 * kernel reads them from the table. `col` holds channel c of box voxel j at cpad + c * cplane + j,
 * with cpad values before and between the planes, so every neighbour a lane reads along x is in
 * the buffer; along y or z the lanes past the count repeat the last voxel. */
__attribute__((always_inline)) inline void correct_row(CORRECT_ARGS, const int C, const int D2) {
  const int n = nx * ny * nz;
  if ((int)get_global_id(0) >= group_count) return;
  const uint group = groups[group_offset + (int)get_global_id(0)];
  const int i0 = (int)(group >> 4), count = (int)(group & 15u) + 1;
  const int16 lane = (lane_stride == 1 ? LANE_IOTA : min(LANE_IOTA, count - 1)) * lane_stride;
  int take[VL], any = 0;
  for (int l = 0; l < VL; l++) {
    const int i = i0 + l * lane_stride;
    int t = l < count;
    if (t && cls >= 0) {
      const int x = i % nx, y = (i / nx) % ny, z = i / (nx * ny);
      t = (((ox + x) & 1) | ((oy + y) & 1) << 1 | ((oz + z) & 1) << 2) == cls;
    }
    take[l] = t;
    any |= t;
  }
  uint16 r0 = 0, r1 = 0, r2 = 0;
  if (any) {
    const int k2max = tbl[3], k3max = tbl[4];
    const int slots = 25 * C;
    const int su[3] = {nx, nx * ny, 1}, sv[3] = {nx * ny, 1, nx}; /* E_x (y,z), E_y (z,x), E_z */

    /* The current 3-neighbourhoods (colour sums of the previous stage), plane by plane,
     * projected on each exemplar's basis and quantised like the exemplar codes. */
    int16 vcode[3][MAX_D2];
#pragma unroll
    for (int e = 0; e < 3; e++) {
      const int te = tbl_at(d, e);
      __global const short *b = basis + tbl[te + T_BASIS];
      /* with 4 or 8 dimensions, named accumulators, which stay in registers (an array did not) */
      int16 proj[MAX_D2], p0 = 0, p1 = 0, p2 = 0, p3 = 0, p4 = 0, p5 = 0, p6 = 0, p7 = 0;
      for (int k = 0; k < D2; k++)
        proj[k] = 0;
      int slot = 0;
      for (int dv = -2; dv <= 2; dv++)
        for (int du = -2; du <= 2; du++, slot++) {
          __global const ushort *cv = col + cpad + i0 + du * su[e] + dv * sv[e];
          for (int c = 0; c < C; c++) {
            const int16 val = load_lanes(cv + c * cplane, lane_stride, lane);
            __global const short *bm = b + slot * C + c;
            if (D2 == 4 || D2 == 8) {
              p0 += (int)bm[0] * val;
              p1 += (int)bm[slots] * val;
              p2 += (int)bm[2 * slots] * val;
              p3 += (int)bm[3 * slots] * val;
            }
            if (D2 == 8) {
              p4 += (int)bm[4 * slots] * val;
              p5 += (int)bm[5 * slots] * val;
              p6 += (int)bm[6 * slots] * val;
              p7 += (int)bm[7 * slots] * val;
            }
            if (D2 != 4 && D2 != 8) {
              for (int k = 0; k < D2; k++)
                proj[k] += (int)bm[k * slots] * val;
            }
          }
        }
      if (D2 == 4 || D2 == 8) {
        proj[0] = p0;
        proj[1] = p1;
        proj[2] = p2;
        proj[3] = p3;
      }
      if (D2 == 8) {
        proj[4] = p4;
        proj[5] = p5;
        proj[6] = p6;
        proj[7] = p7;
      }
      const int qstep = tbl[te + T_QSTEP];
      const float inv = 1.0f / (float)qstep;
      for (int k = 0; k < D2; k++)
        vcode[e][k] = quantize16(proj[k], tbl[te + T_QLO + k], qstep, inv);
    }

    /* Step 1: per direction, the best of the k-coherent 2D candidates of the 9 plane
     * neighbours (their coordinate moved back by the offset). */
    uint16 best2[3];
#pragma unroll
    for (int e = 0; e < 3; e++) {
      const int te = tbl_at(d, e);
      __global const uchar *ce = codes + tbl[te + T_CODES];
      __global const uint *in_e = in + e;
      const uint c2off = (uint)tbl[te + T_CAND2];
      __global const ushort *w_e = weight + tbl[te + T_WEIGHT];
      int16 best = INT_MAX;
      uint16 bc = 0;
      for (int dv = -1; dv <= 1; dv++)
        for (int du = -1; du <= 1; du++) {
          const int16 j = clamp(lane + (i0 + du * su[e] + dv * sv[e]), 0, n - 1);
          const uint16 p = move_px16(tbl, te, gather_u32(in_e, as_uint16(3 * j)), -du, -dv);
          const uint16 row = c2off + p * (uint)k2max;
          for (int k = 0; k < K2; k++) {
            const uint16 c = gather_u32(cand2, row + (uint)k);
            const int16 dist = gather_u16(w_e, as_int16(c)) * code_distance16(ce, c, vcode[e], D2);
            const int16 better = dist < best;
            best = select(best, dist, better);
            bc = select(bc, c, as_uint16(better));
          }
        }
      best2[e] = bc;
    }

    if (!use3d) {
      r0 = best2[0];
      r1 = best2[1];
      r2 = best2[2];
    } else {
      /* Step 2: the 3D candidates of the three winners, on the whole 3-neighbourhood. */
      int16 best = INT_MAX;
#pragma unroll
      for (int e = 0; e < 3; e++) {
        const int e1 = e == 2 ? 0 : e + 1, e2 = e == 0 ? 2 : e - 1;
        const int te = tbl_at(d, e);
        __global const uchar *c_e = codes + tbl[te + T_CODES];
        __global const uchar *c_e1 = codes + tbl[tbl_at(d, e1) + T_CODES];
        __global const uchar *c_e2 = codes + tbl[tbl_at(d, e2) + T_CODES];
        const uint16 base = (uint)tbl[te + T_CAND3] + best2[e] * (uint)(2 * k3max);
        __global const ushort *w_e = weight + tbl[te + T_WEIGHT];
        __global const ushort *w_e1 = weight + tbl[tbl_at(d, e1) + T_WEIGHT];
        __global const ushort *w_e2 = weight + tbl[tbl_at(d, e2) + T_WEIGHT];
        /* the term of the list's own exemplar is the same for all its candidates */
        const int16 own =
            gather_u16(w_e, as_int16(best2[e])) * code_distance16(c_e, best2[e], vcode[e], D2);
        for (int k = 0; k < K3; k++) {
          const uint16 s = gather_u32(cand3, base + (uint)(2 * k));
          const uint16 t = gather_u32(cand3, base + (uint)(2 * k + 1));
          const int16 dist =
              own + gather_u16(w_e1, as_int16(s)) * code_distance16(c_e1, s, vcode[e1], D2) +
              gather_u16(w_e2, as_int16(t)) * code_distance16(c_e2, t, vcode[e2], D2);
          const uint16 better = as_uint16(dist < best);
          best = select(best, dist, as_int16(better));
          /* the triple (E_x, E_y, E_z): own, s at e + 1, t at e + 2 */
          const uint16 tx = e == 0 ? best2[0] : e == 1 ? t : s;
          const uint16 ty = e == 1 ? best2[1] : e == 2 ? t : s;
          const uint16 tz = e == 2 ? best2[2] : e == 0 ? t : s;
          r0 = select(r0, tx, better);
          r1 = select(r1, ty, better);
          r2 = select(r2, tz, better);
        }
      }
    }
  }
  uint res[3][VL];
  vstore16(r0, 0, res[0]);
  vstore16(r1, 0, res[1]);
  vstore16(r2, 0, res[2]);
  for (int l = 0; l < count; l++) {
    const size_t i = (size_t)(i0 + l * lane_stride);
    if (take[l])
      for (int c = 0; c < 3; c++)
        out[3 * i + (size_t)c] = res[c][l];
    else /* read later, not of this sub-pass's class */
      for (int c = 0; c < 3; c++)
        out[3 * i + (size_t)c] = in[3 * i + (size_t)c];
  }
}

__kernel void coh_solid_correct(CORRECT_ARGS) {
  correct_row(CORRECT_PASS, tbl[0], tbl[tbl_at(d, 0) + T_D2]);
}
__kernel void coh_solid_correct_c1d4(CORRECT_ARGS) { correct_row(CORRECT_PASS, 1, 4); }
__kernel void coh_solid_correct_c3d4(CORRECT_ARGS) { correct_row(CORRECT_PASS, 3, 4); }
__kernel void coh_solid_correct_c1d8(CORRECT_ARGS) { correct_row(CORRECT_PASS, 1, 8); }
__kernel void coh_solid_correct_c3d8(CORRECT_ARGS) { correct_row(CORRECT_PASS, 3, 8); }

/* Colour sums (0..765 per channel) of the voxels of box c at level d: the first `nch` channels of
 * the three exemplar values at each voxel's triple, voxel-major. Used for the outputs (level 0,
 * colour channels). */
__kernel void coh_solid_color(__global const uint *state, int ox, int oy, int oz, int nx, int ny,
                              int nz, __global ushort *out, int cox, int coy, int coz, int cnx,
                              int cny, int cnz, int d, int nch, __global const int *tbl,
                              __global const uchar *pix) {
  const size_t i = get_global_id(0);
  if (i >= (size_t)cnx * (size_t)cny * (size_t)cnz) return;
  const int x = (int)(i % (size_t)cnx), y = (int)((i / (size_t)cnx) % (size_t)cny),
            z = (int)(i / ((size_t)cnx * (size_t)cny));
  const int rx = clamp(cox + x - ox, 0, nx - 1), ry = clamp(coy + y - oy, 0, ny - 1),
            rz = clamp(coz + z - oz, 0, nz - 1);
  __global const uint *t =
      state + 3 * ((size_t)rx + (size_t)nx * ((size_t)ry + (size_t)ny * (size_t)rz));
  const int C = tbl[0];
  const int p0 = tbl[tbl_at(d, 0) + T_PIX], p1 = tbl[tbl_at(d, 1) + T_PIX],
            p2 = tbl[tbl_at(d, 2) + T_PIX];
  for (int c = 0; c < nch; c++)
    out[i * (size_t)nch + (size_t)c] = (ushort)(pix[p0 + (size_t)t[0] * (size_t)C + (size_t)c] +
                                                pix[p1 + (size_t)t[1] * (size_t)C + (size_t)c] +
                                                pix[p2 + (size_t)t[2] * (size_t)C + (size_t)c]);
}

/* The colour sums of every channel that a correction stage reads (the voxels of the groups
 * listed for need >= q), in the correction's planar layout: channel c of voxel j at
 * pad + c * plane + j. One work item per group. */
__kernel void coh_solid_color_stage(__global const uint *state, __global const uchar *need,
                                    int need_min, __global const uint *groups, int group_offset,
                                    int group_count, int lane_stride, __global ushort *out, int pad,
                                    int plane, int d, __global const int *tbl,
                                    __global const uchar *pix) {
  if ((int)get_global_id(0) >= group_count) return;
  const uint group = groups[group_offset + (int)get_global_id(0)];
  const size_t i0 = (size_t)(group >> 4);
  const int count = (int)(group & 15u) + 1;
  const int C = tbl[0];
  const int p0 = tbl[tbl_at(d, 0) + T_PIX], p1 = tbl[tbl_at(d, 1) + T_PIX],
            p2 = tbl[tbl_at(d, 2) + T_PIX];
  for (int l = 0; l < count; l++) {
    const size_t i = i0 + (size_t)(l * lane_stride);
    __global const uint *t = state + 3 * i;
    for (int c = 0; c < C; c++)
      out[(size_t)pad + (size_t)c * (size_t)plane + i] =
          (ushort)(pix[p0 + (size_t)t[0] * (size_t)C + (size_t)c] +
                   pix[p1 + (size_t)t[1] * (size_t)C + (size_t)c] +
                   pix[p2 + (size_t)t[2] * (size_t)C + (size_t)c]);
  }
}
