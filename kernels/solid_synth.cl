/* Lazy solid synthesis (thesis ch.7): start-level tiling + jitter, coordinate inheritance, the
 * correction pass with the two-step candidate search, and voxel colours. Twins of
 * host/solid/synth_ref.c. Integer arithmetic only (distances are SSD of 8-bit PCA codes, ties go
 * to the first candidate in a fixed order), so every device gives the same bits.
 *
 * One work item per voxel of a level box (x-fastest). The state holds 3 exemplar pixel indices
 * per voxel. The table `tbl` describes every (level, exemplar): see host/solid/synth.h. */

#define HEAD 16
#define ENTRY 24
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
#define T_MAGIC 18
#define MAX_D2 8
#define MAX_CH 4

#define J_M 0
#define J_RC2 8
#define J_AQ 16
#define J_DIR 24
#define J_EXP (24 + 3 * 64)
#define JIT_CELL 8
#define JIT_REACH 8
#define JIT_EXP 160

inline int tbl_at(int d, int e) { return HEAD + (d * 3 + e) * ENTRY; }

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

/* The jitter displacement of voxel v from the Gaussians of its lattice cells, hashed on the host
 * (host/solid/jitter.c: solid_jitter_cells): 5 ints per Gaussian, centre x, y, z in 1/16 voxel,
 * width class, direction. */
inline void jitter_at(__global const int *t, __global const int *cells, int per_cell, int3 c0,
                      int3 cn, int3 v, int *out) {
  int sum[3] = {0, 0, 0};
  const int px = v.x * 16, py = v.y * 16, pz = v.z * 16;
  const int R = JIT_REACH, Rq = JIT_REACH * 16;
  for (int cz = fdiv(v.z - R, JIT_CELL); cz <= fdiv(v.z + R, JIT_CELL); cz++)
    for (int cy = fdiv(v.y - R, JIT_CELL); cy <= fdiv(v.y + R, JIT_CELL); cy++)
      for (int cx = fdiv(v.x - R, JIT_CELL); cx <= fdiv(v.x + R, JIT_CELL); cx++) {
        const size_t cell =
            (size_t)(cx - c0.x) +
            (size_t)cn.x * ((size_t)(cy - c0.y) + (size_t)cn.y * (size_t)(cz - c0.z));
        __global const int *g = cells + cell * (size_t)per_cell * 5;
        for (int i = 0; i < per_cell; i++, g += 5) {
          const int dx = px - g[0], dy = py - g[1], dz = pz - g[2];
          if (dx > Rq || dx < -Rq || dy > Rq || dy < -Rq || dz > Rq || dz < -Rq) continue;
          const int cls = g[3];
          const int r2 = dx * dx + dy * dy + dz * dz;
          if (r2 >= t[J_RC2 + cls]) continue;
          int idx = (r2 * t[J_M + cls]) / 65536;
          if (idx > JIT_EXP - 1) idx = JIT_EXP - 1;
          const int w = (t[J_EXP + idx] * t[J_AQ + cls]) / 32768;
          for (int a = 0; a < 3; a++)
            sum[a] += (w * t[J_DIR + 3 * g[4] + a]) / 4096;
        }
      }
  for (int a = 0; a < 3; a++)
    out[a] = fdiv(sum[a] + 128, 256);
}

__kernel void coh_solid_init(__global uint *state, __global const uchar *need, int ox, int oy,
                             int oz, int nx, int ny, int nz, int d, int gaussians,
                             __global const int *jit, __global const int *tbl,
                             __global const uint *cand3, __global const int *cells, int c0x,
                             int c0y, int c0z, int cnx, int cny, int cnz) {
  const size_t i = get_global_id(0);
  if (i >= (size_t)nx * (size_t)ny * (size_t)nz) return;
  __global uint *s = state + 3 * i;
  if (!need[i]) {
    s[0] = s[1] = s[2] = 0;
    return;
  }
  const int x = (int)(i % (size_t)nx), y = (int)((i / (size_t)nx) % (size_t)ny),
            z = (int)(i / ((size_t)nx * (size_t)ny));
  const int3 v = (int3)(ox + x, oy + y, oz + z);
  int j[3];
  jitter_at(jit, cells, gaussians, (int3)(c0x, c0y, c0z), (int3)(cnx, cny, cnz), v, j);
  const int ux = v.x + j[0], uy = v.y + j[1], uz = v.z + j[2];
  const int tx = tbl_at(d, 0), ty = tbl_at(d, 1), tz = tbl_at(d, 2);
  const int wz_ = tbl[tz + T_W], hz_ = tbl[tz + T_H], sz_ = tbl[tz + T_STEP];
  const uint p = (uint)pmod(ux * sz_, wz_) + (uint)wz_ * (uint)pmod(uy * sz_, hz_);
  const int wz = pmod(uz, 5) - 2;
  __global const uint *c = cand3 + tbl[tz + T_CAND3] + (size_t)p * (size_t)tbl[4] * 2;
  s[0] = move_px(tbl, tx, c[0], 0, wz);
  s[1] = move_px(tbl, ty, c[1], wz, 0);
  s[2] = p;
}

__kernel void coh_solid_upsample(__global const uint *parent, __global const uchar *pneed, int pox,
                                 int poy, int poz, int pnx, int pny, int pnz, __global uint *child,
                                 __global const uchar *need, int ox, int oy, int oz, int nx, int ny,
                                 int nz, int d, __global const int *tbl) {
  const size_t i = get_global_id(0);
  if (i >= (size_t)nx * (size_t)ny * (size_t)nz) return;
  __global uint *s = child + 3 * i;
  if (!need[i]) {
    s[0] = s[1] = s[2] = 0;
    return;
  }
  const int x = (int)(i % (size_t)nx), y = (int)((i / (size_t)nx) % (size_t)ny),
            z = (int)(i / ((size_t)nx * (size_t)ny));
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
    const int pw = mult == 2 ? w / 2 : w;
    const uint c = parent[3 * pi + (size_t)e];
    int u = (int)(c % (uint)pw), vv = (int)(c / (uint)pw);
    u = pmod(u * mult + ou[e] * step, w);
    vv = pmod(vv * mult + ov[e] * step, h);
    s[e] = (uint)u + (uint)w * (uint)vv;
  }
}

inline int code_distance(__global const uchar *a, const int *b, int d2) {
  int s = 0;
  for (int k = 0; k < d2; k++) {
    int e = (int)a[k] - b[k];
    s += e * e;
  }
  return s;
}

#define CORRECT_ARGS                                                                               \
  __global const uint *in, __global uint *out, __global const uchar *need,                         \
      __global const ushort *col, int ox, int oy, int oz, int nx, int ny, int nz, int d, int q,    \
      int cls, int use3d, int K2, int K3, __global const int *tbl, __global const short *basis,    \
      __global const uchar *codes, __global const uint *cand2, __global const uint *cand3
#define CORRECT_PASS                                                                               \
  in, out, need, col, ox, oy, oz, nx, ny, nz, d, q, cls, use3d, K2, K3, tbl, basis, codes, cand2,  \
      cand3

/* One voxel's correction. C (channels) and D2 (PCA dimensions) are arguments so that the
 * kernels below can fix them at compile time (unrolled projections); the generic kernel reads
 * them from the table. The arithmetic is the same in every variant. */
__attribute__((always_inline)) inline void correct_voxel(CORRECT_ARGS, const int C, const int D2) {
  const size_t i = get_global_id(0);
  if (i >= (size_t)nx * (size_t)ny * (size_t)nz) return;
  const int x = (int)(i % (size_t)nx), y = (int)((i / (size_t)nx) % (size_t)ny),
            z = (int)(i / ((size_t)nx * (size_t)ny));
  const int vx = ox + x, vy = oy + y, vz = oz + z;
  const int klass = (vx & 1) | (vy & 1) << 1 | (vz & 1) << 2;
  if (need[i] < q + 1 || (cls >= 0 && klass != cls)) {
    out[3 * i] = in[3 * i];
    out[3 * i + 1] = in[3 * i + 1];
    out[3 * i + 2] = in[3 * i + 2];
    return;
  }
  const int k2max = tbl[3], k3max = tbl[4];
  const int slots = 25 * C;
  const int t0 = tbl_at(d, 0), t1 = tbl_at(d, 1), t2 = tbl_at(d, 2);
  /* Box-relative neighbour indices by strides. The schedule keeps the 61-voxel shape of every
   * voxel that gets here inside the box (cpu-ref fails otherwise); clamping the centre keeps even
   * a broken schedule from reading outside the buffers. */
  const long sx = 1, sy = nx, sz = (long)nx * (long)ny;
  const long ic =
      (long)clamp(x, 2, nx - 3) + sy * (long)clamp(y, 2, ny - 3) + sz * (long)clamp(z, 2, nz - 3);
  const long su[3] = {sy, sz, sx}, sv[3] = {sz, sx, sy}; /* E_x (y, z), E_y (z, x), E_z (x, y) */

  /* The current 3-neighbourhood (colour sums of the previous stage), plane by plane, projected
   * on each exemplar's basis and quantised like the exemplar codes. */
  int vcode[3][MAX_D2];
  for (int e = 0; e < 3; e++) {
    const int te = tbl_at(d, e);
    int proj[MAX_D2];
    for (int k = 0; k < D2; k++)
      proj[k] = 0;
    int slot = 0;
    for (int dv = -2; dv <= 2; dv++)
      for (int du = -2; du <= 2; du++, slot++) {
        __global const ushort *cv = col + (ic + du * su[e] + dv * sv[e]) * C;
        for (int c = 0; c < C; c++) {
          const int val = (int)cv[c];
          __global const short *b = basis + tbl[te + T_BASIS] + slot * C + c;
          for (int k = 0; k < D2; k++)
            proj[k] += (int)b[k * slots] * val;
        }
      }
    const int qstep = tbl[te + T_QSTEP];
    for (int k = 0; k < D2; k++) {
      int c = (proj[k] - tbl[te + T_QLO + k]) / qstep;
      vcode[e][k] = c < 0 ? 0 : c > 255 ? 255 : c;
    }
  }

  uint best2[3];
  for (int e = 0; e < 3; e++) {
    const int te = tbl_at(d, e);
    const int coff = tbl[te + T_CODES], c2off = tbl[te + T_CAND2];
    int best = INT_MAX;
    best2[e] = 0;
    for (int dv = -1; dv <= 1; dv++)
      for (int du = -1; du <= 1; du++) {
        const long j = ic + du * su[e] + dv * sv[e];
        const uint p = move_px(tbl, te, in[3 * j + e], -du, -dv);
        for (int k = 0; k < K2; k++) {
          const uint c = cand2[c2off + (size_t)p * (size_t)k2max + (size_t)k];
          const int dist = code_distance(codes + coff + (size_t)c * (size_t)D2, vcode[e], D2);
          if (dist < best) {
            best = dist;
            best2[e] = c;
          }
        }
      }
  }
  if (!use3d) {
    out[3 * i] = best2[0];
    out[3 * i + 1] = best2[1];
    out[3 * i + 2] = best2[2];
    return;
  }
  const int cofs[3] = {tbl[t0 + T_CODES], tbl[t1 + T_CODES], tbl[t2 + T_CODES]};
  int best = INT_MAX;
  uint r0 = 0, r1 = 0, r2 = 0;
  for (int e = 0; e < 3; e++) {
    const int te = tbl_at(d, e);
    const int e1 = e == 2 ? 0 : e + 1, e2 = e == 0 ? 2 : e - 1;
    __global const uint *base = cand3 + tbl[te + T_CAND3] + (size_t)best2[e] * (size_t)k3max * 2;
    /* the term of the list's own exemplar is the same for all its candidates */
    const int own = code_distance(codes + cofs[e] + (size_t)best2[e] * (size_t)D2, vcode[e], D2);
    for (int k = 0; k < K3; k++) {
      uint t[3];
      t[e] = best2[e];
      t[e1] = base[2 * k];
      t[e2] = base[2 * k + 1];
      const int dist = own +
                       code_distance(codes + cofs[e1] + (size_t)t[e1] * (size_t)D2, vcode[e1], D2) +
                       code_distance(codes + cofs[e2] + (size_t)t[e2] * (size_t)D2, vcode[e2], D2);
      if (dist < best) {
        best = dist;
        r0 = t[0];
        r1 = t[1];
        r2 = t[2];
      }
    }
  }
  out[3 * i] = r0;
  out[3 * i + 1] = r1;
  out[3 * i + 2] = r2;
}

__kernel void coh_solid_correct(CORRECT_ARGS) { correct_voxel(CORRECT_PASS, tbl[0], tbl[2]); }
__kernel void coh_solid_correct_c1d4(CORRECT_ARGS) { correct_voxel(CORRECT_PASS, 1, 4); }
__kernel void coh_solid_correct_c3d4(CORRECT_ARGS) { correct_voxel(CORRECT_PASS, 3, 4); }

/* Colour sums (0..765 per channel) of the voxels of box c at level d: the first `nch` channels of
 * the three exemplar values at each voxel's triple. Used for the outputs (level 0, colour
 * channels) and before every correction stage (all channels, the whole box). */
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
