/* Synthetic light transport matrices whose entries are closed forms of (i, j) (include/coh/
 * nystrom.h): the dipole diffusion profile of Jensen et al. 2001 between surface points, modulated
 * by a smooth texture and optionally by spatially varying absorption, and elementwise powers of
 * non-negative low-rank matrices. Noise is a hash of (seed, i, j), so any column, row or block
 * agrees with the full matrix bit for bit. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coh/diffusion.h"
#include "coh/nystrom.h"
#include "core/alloc.h"
#include "core/error.h"
#include "core/hash.h"

#define MAX_POINTS (1 << 24)

typedef enum { GEN_DIPOLE, GEN_LOWRANK } gen_kind;

struct coh_nystrom_synthetic {
  gen_kind kind;
  coh_nystrom_synthetic_info info;
  uint32_t seed;
  double noise, mnoise;
  /* dipole */
  double sigma_a[3], sigma_s[3], eta, texture, hetero;
  double *px, *py, *lx, *ly;         /* point positions, mm */
  double *ptex, *ltex, *phet, *lhet; /* texture and absorption factors per point */
  /* lowrank */
  int k;
  double p;
  float *u, *v; /* m x k, n x k */
};

/* ---- hashing ------------------------------------------------------------------------------------
 */

static double unit_hash(uint32_t seed, uint32_t stream, uint32_t a, uint32_t b) {
  uint32_t h =
      coh_hash32(a ^ coh_hash32(b * 0x9e3779b9U ^ coh_hash32(seed * 0x85ebca6bU + stream)));
  return ((double)(h >> 8) + 0.5) / 16777216.0; /* (0, 1) */
}

static double gaussian_hash(uint32_t seed, uint32_t i, uint32_t j) {
  double u1 = unit_hash(seed, 7, i, j), u2 = unit_hash(seed, 8, i, j);
  return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* Smooth value noise in [-1, 1] at (x, y) in lattice units. */
static double value_noise(uint32_t seed, uint32_t stream, double x, double y) {
  double fx = floor(x), fy = floor(y);
  int ix = (int)fx, iy = (int)fy;
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3.0 - 2.0 * tx);
  ty = ty * ty * (3.0 - 2.0 * ty);
  double v[4];
  for (int c = 0; c < 4; c++)
    v[c] = 2.0 * unit_hash(seed, stream, (uint32_t)(ix + (c & 1) + 1000),
                           (uint32_t)(iy + (c >> 1) + 1000)) -
           1.0;
  return (v[0] * (1 - tx) + v[1] * tx) * (1 - ty) + (v[2] * (1 - tx) + v[3] * tx) * ty;
}

/* ---- the dipole ---------------------------------------------------------------------------------
 */

/* R_d(r) of Jensen et al. 2001 (eq. 4 there), per unit incident flux. */
static double dipole(double r2, double sigma_a, double sigma_s, double A) {
  const double st = sigma_a + sigma_s, alpha = sigma_s / st;
  const double tr = sqrt(3.0 * sigma_a * st);
  const double zr = 1.0 / st, zv = zr * (1.0 + 4.0 * A / 3.0);
  const double dr = sqrt(r2 + zr * zr), dv = sqrt(r2 + zv * zv);
  return alpha / (4.0 * 3.141592653589793) *
         (zr * (tr * dr + 1.0) * exp(-tr * dr) / (dr * dr * dr) +
          zv * (tr * dv + 1.0) * exp(-tr * dv) / (dv * dv * dv));
}

static double boundary_a(double eta) {
  double fdr = coh_fresnel_diffuse_reflectance(eta, COH_FDR_GROENHUIS);
  return (1.0 + fdr) / (1.0 - fdr);
}

static double entry(const coh_nystrom_synthetic *g, int i, int j, int ch) {
  double t;
  if (g->kind == GEN_DIPOLE) {
    const double dx = g->px[i] - g->lx[j], dy = g->py[i] - g->ly[j];
    const double sa = g->sigma_a[ch] * 0.5 * (g->phet[i] + g->lhet[j]);
    t = g->ptex[i] * g->ltex[j] * dipole(dx * dx + dy * dy, sa, g->sigma_s[ch], boundary_a(g->eta));
  } else {
    double s = 0.0;
    for (int l = 0; l < g->k; l++)
      s += (double)g->u[(size_t)i * (size_t)g->k + (size_t)l] *
           (double)g->v[(size_t)j * (size_t)g->k + (size_t)l];
    t = pow(s / g->k, g->p);
  }
  if (g->noise > 0.0 || g->mnoise > 0.0) {
    /* One noise field per unordered pair when T is symmetric (reciprocity survives). */
    uint32_t a = (uint32_t)i, b = (uint32_t)j;
    if (g->info.symmetric && a > b) {
      a = (uint32_t)j;
      b = (uint32_t)i;
    }
    const uint32_t key = a * 3u + (uint32_t)ch;
    if (g->mnoise > 0.0) t *= 1.0 + g->mnoise * gaussian_hash(g->seed ^ 0x51u, key, b);
    if (g->noise > 0.0) t += g->noise * g->info.max_entry * gaussian_hash(g->seed, key, b);
  }
  return t;
}

/* ---- spec parsing -------------------------------------------------------------------------------
 */

static coh_status parse_number(const char *key, const char *v, double *out) {
  char *end;
  *out = strtod(v, &end);
  if (end == v || *end || !isfinite(*out))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: %s=%s is not a number", key, v);
  return COH_SUCCESS;
}

static coh_status parse_int(const char *key, const char *v, int lo, int hi, int *out) {
  double d;
  coh_status st = parse_number(key, v, &d);
  if (st != COH_SUCCESS) return st;
  if (d != floor(d) || d < lo || d > hi)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "synthetic spec: %s=%s must be an integer in "
                    "[%d, %d]",
                    key, v, lo, hi);
  *out = (int)d;
  return COH_SUCCESS;
}

static coh_status parse_grid(const char *key, const char *v, int *w, int *h) {
  char *end;
  long a = strtol(v, &end, 10), b = -1;
  if (end != v && (*end == 'x' || *end == 'X')) {
    const char *q = end + 1;
    b = strtol(q, &end, 10);
    if (end == q) b = -1;
  }
  if (b < 1 || a < 1 || *end || a > 8192 || b > 8192)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "synthetic spec: %s=%s must be WxH with 1 <= W, H <= 8192", key, v);
  *w = (int)a;
  *h = (int)b;
  return COH_SUCCESS;
}

/* "a" or "a/b/c" (RGB). */
static coh_status parse_triple(const char *key, const char *v, double out[3], int *count) {
  char buf[128];
  snprintf(buf, sizeof buf, "%s", v);
  int n = 0;
  for (char *save = NULL, *tok = strtok_r(buf, "/", &save); tok; tok = strtok_r(NULL, "/", &save)) {
    if (n >= 3)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: %s=%s has more than 3 values",
                      key, v);
    coh_status st = parse_number(key, tok, &out[n++]);
    if (st != COH_SUCCESS) return st;
  }
  if (n != 1 && n != 3)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: %s=%s needs 1 or 3 values", key,
                    v);
  if (n == 1) out[1] = out[2] = out[0];
  *count = n;
  return COH_SUCCESS;
}

typedef struct spec_values {
  int pw, ph, lw, lh, m, n, k, sym, seed, channels;
  double spacing, p, noise, mnoise, texture, hetero, eta, sa[3], ss[3];
} spec_values;

static coh_status parse_pair(gen_kind kind, const char *key, const char *v, spec_values *s) {
  int count = 1, sc = 1;
  coh_status st;
  if (!strcmp(key, "noise")) return parse_number(key, v, &s->noise);
  if (!strcmp(key, "mnoise")) return parse_number(key, v, &s->mnoise);
  if (!strcmp(key, "seed")) return parse_int(key, v, 0, 2147483647, &s->seed);
  if (kind == GEN_DIPOLE) {
    if (!strcmp(key, "pixels")) return parse_grid(key, v, &s->pw, &s->ph);
    if (!strcmp(key, "lights")) return parse_grid(key, v, &s->lw, &s->lh);
    if (!strcmp(key, "spacing")) return parse_number(key, v, &s->spacing);
    if (!strcmp(key, "texture")) return parse_number(key, v, &s->texture);
    if (!strcmp(key, "hetero")) return parse_number(key, v, &s->hetero);
    if (!strcmp(key, "eta")) return parse_number(key, v, &s->eta);
    if (!strcmp(key, "sigma_a")) {
      st = parse_triple(key, v, s->sa, &count);
      if (count == 3) s->channels = 3;
      return st;
    }
    if (!strcmp(key, "sigma_s")) {
      st = parse_triple(key, v, s->ss, &sc);
      if (sc == 3) s->channels = 3;
      return st;
    }
  } else {
    if (!strcmp(key, "m")) return parse_int(key, v, 1, MAX_POINTS, &s->m);
    if (!strcmp(key, "n")) return parse_int(key, v, 1, MAX_POINTS, &s->n);
    if (!strcmp(key, "k")) return parse_int(key, v, 1, 4096, &s->k);
    if (!strcmp(key, "p")) return parse_number(key, v, &s->p);
    if (!strcmp(key, "sym")) return parse_int(key, v, 0, 1, &s->sym);
  }
  return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: unknown key '%s' for %s", key,
                  kind == GEN_DIPOLE ? "dipole" : "lowrank");
}

static coh_status parse_spec(const char *spec, gen_kind *kind, spec_values *s) {
  const spec_values defaults = {64,
                                64,
                                32,
                                32,
                                1024,
                                1024,
                                8,
                                0,
                                1,
                                1,
                                0.25,
                                2.0,
                                0.0,
                                0.0,
                                0.3,
                                0.0,
                                1.3,
                                {0.01, 0.01, 0.01},
                                {1.0, 1.0, 1.0}};
  *s = defaults;
  const char *colon = strchr(spec, ':');
  size_t len = colon ? (size_t)(colon - spec) : strlen(spec);
  if (len == 6 && !strncmp(spec, "dipole", 6))
    *kind = GEN_DIPOLE;
  else if (len == 7 && !strncmp(spec, "lowrank", 7))
    *kind = GEN_LOWRANK;
  else
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "synthetic spec '%s': the kind must be dipole or lowrank (e.g. "
                    "dipole:pixels=64x64,lights=32x32)",
                    spec);
  if (!colon) return COH_SUCCESS;
  char *copy = coh_strdup(colon + 1);
  if (!copy) return COH_ERROR_OUT_OF_MEMORY;
  coh_status st = COH_SUCCESS;
  for (char *save = NULL, *tok = strtok_r(copy, ",", &save); tok && st == COH_SUCCESS;
       tok = strtok_r(NULL, ",", &save)) {
    char *eq = strchr(tok, '=');
    if (!eq) {
      st = coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: '%s' is not key=value", tok);
      break;
    }
    *eq = '\0';
    st = parse_pair(*kind, tok, eq + 1, s);
  }
  free(copy);
  return st;
}

static coh_status check_values(gen_kind kind, const spec_values *s) {
  if (!(s->noise >= 0.0 && s->mnoise >= 0.0 && s->mnoise < 1.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "synthetic spec: noise = %g must be >= 0 and mnoise = %g in [0, 1)", s->noise,
                    s->mnoise);
  if (kind == GEN_LOWRANK) {
    if (!(s->p > 0.0 && s->p <= 16.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: p = %g must be in (0, 16]",
                      s->p);
    if (s->sym && s->m != s->n)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: sym=1 needs m == n");
    return COH_SUCCESS;
  }
  if ((double)s->pw * s->ph > MAX_POINTS || (double)s->lw * s->lh > MAX_POINTS)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic spec: more than %d points", MAX_POINTS);
  if (!(s->spacing > 0.0) || !(s->texture >= 0.0 && s->texture < 1.0) || !(s->hetero >= 0.0) ||
      !(s->eta >= 1.0 && s->eta <= 2.0))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                    "synthetic spec: spacing %g must be > 0, texture %g in [0, 1), hetero %g >= "
                    "0, eta %g in [1, 2]",
                    s->spacing, s->texture, s->hetero, s->eta);
  for (int c = 0; c < 3; c++)
    if (!(s->sa[c] > 0.0 && s->ss[c] > 0.0))
      return coh_fail(COH_ERROR_INVALID_ARGUMENT,
                      "synthetic spec: sigma_a and sigma_s must be > 0 (1/mm)");
  return COH_SUCCESS;
}

/* Grid points over the square the pixel grid spans; texture and absorption per point. */
static coh_status make_points(coh_nystrom_synthetic *g, int w, int h, double extent_x,
                              double extent_y, double **x, double **y, double **tex, double **het) {
  const size_t count = (size_t)w * (size_t)h;
  *x = coh_malloc(count * sizeof(double), "synthetic points");
  *y = coh_malloc(count * sizeof(double), "synthetic points");
  *tex = coh_malloc(count * sizeof(double), "synthetic texture");
  *het = coh_malloc(count * sizeof(double), "synthetic absorption");
  if (!*x || !*y || !*tex || !*het) return COH_ERROR_OUT_OF_MEMORY;
  const double lattice = 6.0 / (extent_x > extent_y ? extent_x : extent_y + 1e-30);
  for (int iy = 0; iy < h; iy++)
    for (int ix = 0; ix < w; ix++) {
      const size_t p = (size_t)iy * (size_t)w + (size_t)ix;
      (*x)[p] = w > 1 ? extent_x * ix / (w - 1) : 0.5 * extent_x;
      (*y)[p] = h > 1 ? extent_y * iy / (h - 1) : 0.5 * extent_y;
      const double ux = (*x)[p] * lattice, uy = (*y)[p] * lattice;
      (*tex)[p] = 1.0 + g->texture * value_noise(g->seed, 1, ux, uy);
      (*het)[p] = exp(g->hetero * value_noise(g->seed, 2, 0.7 * ux, 0.7 * uy));
    }
  return COH_SUCCESS;
}

coh_status coh_nystrom_synthetic_create(const char *spec, coh_nystrom_synthetic **out) {
  if (!spec || !out) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic: NULL argument");
  *out = NULL;
  gen_kind kind = GEN_DIPOLE;
  spec_values s;
  coh_status st = parse_spec(spec, &kind, &s);
  if (st == COH_SUCCESS) st = check_values(kind, &s);
  if (st != COH_SUCCESS) return st;
  coh_nystrom_synthetic *g = coh_calloc(1, sizeof *g, "a synthetic generator");
  if (!g) return COH_ERROR_OUT_OF_MEMORY;
  g->kind = kind;
  g->seed = (uint32_t)s.seed;
  g->noise = s.noise;
  g->mnoise = s.mnoise;
  coh_nystrom_synthetic_info *in = &g->info;
  if (kind == GEN_LOWRANK) {
    g->k = s.k;
    g->p = s.p;
    in->m = s.m;
    in->n = s.n;
    in->channels = 1;
    in->symmetric = s.sym;
    in->pixel_w = s.m;
    in->pixel_h = 1;
    in->light_w = s.n;
    in->light_h = 1;
    in->max_entry = 1.0; /* entries are means of products of values in [0, 1] */
    g->u = coh_malloc((size_t)s.m * (size_t)s.k * sizeof(float), "low-rank factor U");
    g->v = s.sym ? g->u : coh_malloc((size_t)s.n * (size_t)s.k * sizeof(float), "factor V");
    if (!g->u || !g->v) {
      st = COH_ERROR_OUT_OF_MEMORY;
      goto cleanup;
    }
    for (size_t e = 0; e < (size_t)s.m * (size_t)s.k; e++)
      g->u[e] = (float)unit_hash(g->seed, 3, (uint32_t)e, 0);
    if (!s.sym)
      for (size_t e = 0; e < (size_t)s.n * (size_t)s.k; e++)
        g->v[e] = (float)unit_hash(g->seed, 4, (uint32_t)e, 0);
  } else {
    g->eta = s.eta;
    g->texture = s.texture;
    g->hetero = s.hetero;
    memcpy(g->sigma_a, s.sa, sizeof s.sa);
    memcpy(g->sigma_s, s.ss, sizeof s.ss);
    in->pixel_w = s.pw;
    in->pixel_h = s.ph;
    in->light_w = s.lw;
    in->light_h = s.lh;
    in->m = s.pw * s.ph;
    in->n = s.lw * s.lh;
    in->channels = s.channels;
    in->symmetric = s.pw == s.lw && s.ph == s.lh;
    in->spacing_mm = s.spacing;
    const double ex = s.spacing * (s.pw - 1), ey = s.spacing * (s.ph - 1);
    COH_TRY(st, make_points(g, s.pw, s.ph, ex, ey, &g->px, &g->py, &g->ptex, &g->phet));
    COH_TRY(st, make_points(g, s.lw, s.lh, ex, ey, &g->lx, &g->ly, &g->ltex, &g->lhet));
    double top = 0.0;
    for (int c = 0; c < in->channels; c++) {
      in->sigma_tr[c] = sqrt(3.0 * s.sa[c] * (s.sa[c] + s.ss[c]));
      double peak = dipole(0.0, s.sa[c], s.ss[c], boundary_a(s.eta));
      if (peak > top) top = peak;
    }
    in->max_entry = top * (1.0 + s.texture) * (1.0 + s.texture);
  }
cleanup:
  if (st != COH_SUCCESS) {
    coh_nystrom_synthetic_destroy(&g);
    return st;
  }
  *out = g;
  return COH_SUCCESS;
}

void coh_nystrom_synthetic_destroy(coh_nystrom_synthetic **pg) {
  if (!pg || !*pg) return;
  coh_nystrom_synthetic *g = *pg;
  if (g->v != g->u) free(g->v);
  free(g->u);
  double *arrays[] = {g->px, g->py, g->lx, g->ly, g->ptex, g->ltex, g->phet, g->lhet};
  for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++)
    free(arrays[i]);
  free(g);
  *pg = NULL;
}

const coh_nystrom_synthetic_info *coh_nystrom_synthetic_get_info(const coh_nystrom_synthetic *g) {
  return g ? &g->info : NULL;
}

coh_status coh_nystrom_synthetic_block(const coh_nystrom_synthetic *g, int row0, int nrows,
                                       int col0, int ncols, float *out) {
  if (!g || !out || nrows < 1 || ncols < 1 || row0 < 0 || col0 < 0 || row0 > g->info.m - nrows ||
      col0 > g->info.n - ncols)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic block rows %d+%d, cols %d+%d of %dx%d",
                    row0, nrows, col0, ncols, g ? g->info.m : 0, g ? g->info.n : 0);
  const int nch = g->info.channels;
  for (int i = 0; i < nrows; i++)
    for (int j = 0; j < ncols; j++)
      for (int ch = 0; ch < nch; ch++)
        out[((size_t)i * (size_t)ncols + (size_t)j) * (size_t)nch + (size_t)ch] =
            (float)entry(g, row0 + i, col0 + j, ch);
  return COH_SUCCESS;
}

static coh_status check_list(const coh_nystrom_synthetic *g, const int *idx, int count, int limit,
                             const float *out, const char *what) {
  if (!g || !idx || !out || count < 1)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic %s: NULL argument or count %d", what,
                    count);
  for (int i = 0; i < count; i++)
    if (idx[i] < 0 || idx[i] >= limit)
      return coh_fail(COH_ERROR_INVALID_ARGUMENT, "synthetic %s: index %d outside [0, %d)", what,
                      idx[i], limit);
  return COH_SUCCESS;
}

coh_status coh_nystrom_synthetic_columns(const coh_nystrom_synthetic *g, const int *idx, int count,
                                         float *out) {
  coh_status st = check_list(g, idx, count, g ? g->info.n : 0, out, "columns");
  if (st != COH_SUCCESS) return st;
  const int nch = g->info.channels;
  for (int i = 0; i < g->info.m; i++)
    for (int j = 0; j < count; j++)
      for (int ch = 0; ch < nch; ch++)
        out[((size_t)i * (size_t)count + (size_t)j) * (size_t)nch + (size_t)ch] =
            (float)entry(g, i, idx[j], ch);
  return COH_SUCCESS;
}

coh_status coh_nystrom_synthetic_rows(const coh_nystrom_synthetic *g, const int *idx, int count,
                                      float *out) {
  coh_status st = check_list(g, idx, count, g ? g->info.m : 0, out, "rows");
  if (st != COH_SUCCESS) return st;
  const int nch = g->info.channels;
  for (int i = 0; i < count; i++)
    for (int j = 0; j < g->info.n; j++)
      for (int ch = 0; ch < nch; ch++)
        out[((size_t)i * (size_t)g->info.n + (size_t)j) * (size_t)nch + (size_t)ch] =
            (float)entry(g, idx[i], j, ch);
  return COH_SUCCESS;
}

coh_status coh_nystrom_synthetic_fetch(void *user, const int *cols, int nc, float *col_data,
                                       const int *rows, int nr, float *row_data) {
  const coh_nystrom_synthetic *g = user;
  coh_status st = nc > 0 ? coh_nystrom_synthetic_columns(g, cols, nc, col_data) : COH_SUCCESS;
  if (st == COH_SUCCESS && nr > 0) st = coh_nystrom_synthetic_rows(g, rows, nr, row_data);
  return st;
}
