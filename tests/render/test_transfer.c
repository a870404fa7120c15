/* Vertex colours from scattered samples: the grid search against a brute-force implementation of
 * the documented rule, a linear field reproduced within the bound the rule implies (|grad| times
 * the farthest sample used), the normal test on a slab thinner than the sample spacing, the
 * fallback, determinism and bad input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "render/render_testlib.h"
#include "test_random.h"

#define MAXK 64

static void vertex_normal(const coh_mesh *m, size_t v, double *n) {
  n[0] = n[1] = n[2] = 0;
  for (size_t t = 0; t < m->triangle_count; t++) {
    const unsigned *tri = m->triangles + 3 * t;
    if (tri[0] != v && tri[1] != v && tri[2] != v) continue;
    const float *a = m->positions + 3 * tri[0], *b = m->positions + 3 * tri[1],
                *c = m->positions + 3 * tri[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]},
           w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    n[0] += u[1] * w[2] - u[2] * w[1];
    n[1] += u[2] * w[0] - u[0] * w[2];
    n[2] += u[0] * w[1] - u[1] * w[0];
  }
}

/* The documented rule by brute force; also returns the farthest distance used. */
static void brute(const coh_mesh *m, size_t ns, const float *pos, const float *nrm,
                  const float *val, int ch, int k, float *out, double *reach) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t s = 0; s < ns; s++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], pos[3 * s + a]);
      hi[a] = fmax(hi[a], pos[3 * s + a]);
    }
  double diag = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     (hi[2] - lo[2]) * (hi[2] - lo[2]));
  double eps2 = 1e-12 * diag * diag;
  double *d2 = malloc(ns * sizeof(double));
  for (size_t v = 0; v < m->vertex_count; v++) {
    double n[3];
    vertex_normal(m, v, n);
    const float *p = m->positions + 3 * v;
    int any = 0;
    for (size_t s = 0; s < ns; s++) {
      double dot = n[0] * nrm[3 * s] + n[1] * nrm[3 * s + 1] + n[2] * nrm[3 * s + 2];
      double dx = pos[3 * s] - p[0], dy = pos[3 * s + 1] - p[1], dz = pos[3 * s + 2] - p[2];
      d2[s] = dot > 0 ? dx * dx + dy * dy + dz * dz : INFINITY;
      any |= dot > 0;
    }
    if (!any)
      for (size_t s = 0; s < ns; s++) {
        double dx = pos[3 * s] - p[0], dy = pos[3 * s + 1] - p[1], dz = pos[3 * s + 2] - p[2];
        d2[s] = dx * dx + dy * dy + dz * dz;
      }
    double acc[4] = {0}, wsum = 0, far = 0;
    for (int j = 0; j < k; j++) { /* selection by (distance, index) */
      size_t best = ns;
      for (size_t s = 0; s < ns; s++)
        if (isfinite(d2[s]) && (best == ns || d2[s] < d2[best])) best = s;
      if (best == ns) break;
      double w = 1.0 / (d2[best] + eps2);
      wsum += w;
      for (int c = 0; c < ch; c++)
        acc[c] += w * val[(size_t)ch * best + (size_t)c];
      far = fmax(far, sqrt(d2[best]));
      d2[best] = INFINITY;
    }
    for (int c = 0; c < ch; c++)
      out[(size_t)ch * v + (size_t)c] = (float)(acc[c] / wsum);
    if (reach) reach[v] = far;
  }
  free(d2);
}

static double linear(int c, const float *p) {
  const double g[3][4] = {{0.5, 1.0, -0.5, 0.25}, {-1.0, 0.2, 0.3, 2.0}, {3.0, 0.0, 0.0, -1.0}};
  return g[c][0] + g[c][1] * p[0] + g[c][2] * p[1] + g[c][3] * p[2];
}

/* Samples near a sphere (radius 1 +- 1%, Fibonacci spiral) with outward normals and a linear
 * field; a UV-sphere mesh takes their values. */
static void test_sphere_linear(void) {
  test_mesh t = {0};
  const double c0[3] = {0.2, -0.1, 0.3};
  tm_sphere(&t, c0, 1.0, 24, 48);
  const size_t ns = 3000;
  float *pos = malloc(3 * ns * sizeof(float)), *nrm = malloc(3 * ns * sizeof(float)),
        *val = malloc(3 * ns * sizeof(float));
  for (size_t s = 0; s < ns; s++) {
    double z = 1.0 - (2.0 * s + 1.0) / ns, r = sqrt(1 - z * z), ph = s * M_PI * (3 - sqrt(5.0));
    double n[3] = {r * cos(ph), r * sin(ph), z}, rad = 1.0 + 0.02 * (test_uniform(51, s) - 0.5);
    for (int a = 0; a < 3; a++) {
      pos[3 * s + a] = (float)(c0[a] + rad * n[a]);
      nrm[3 * s + a] = (float)(n[a] * (0.5 + test_uniform(52, 3 * s + a))); /* not unit */
    }
    for (int c = 0; c < 3; c++)
      val[3 * s + c] = (float)linear(c, pos + 3 * s);
  }
  const size_t nv = t.m.vertex_count;
  float *got = malloc(3 * nv * sizeof(float)), *want = malloc(3 * nv * sizeof(float)),
        *again = malloc(3 * nv * sizeof(float));
  double *reach = malloc(nv * sizeof(double));
  for (int k = 1; k <= 8; k *= 2) {
    CHECK_OK(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, k, got));
    brute(&t.m, ns, pos, nrm, val, 3, k, want, reach);
    double worst_ref = 0, worst_rel = 0, rms = 0;
    long over = 0;
    for (size_t v = 0; v < nv; v++)
      for (int c = 0; c < 3; c++) {
        worst_ref = fmax(worst_ref, fabs(got[3 * v + c] - want[3 * v + c]));
        double grad = c == 0 ? sqrt(1 + 0.25 + 0.0625) : c == 1 ? sqrt(0.04 + 0.09 + 4) : 1.0;
        double err = fabs(got[3 * v + c] - linear(c, t.m.positions + 3 * v));
        over += err > grad * reach[v] + 1e-5;
        worst_rel = fmax(worst_rel, err / grad);
        rms += err * err / (grad * grad);
      }
    rms = sqrt(rms / (3.0 * nv));
    CHECK(worst_ref < 1e-5, "k %d: grid search differs from brute force by %g", k, worst_ref);
    CHECK(over == 0, "k %d: %ld values outside |grad| * farthest-sample bound", k, over);
    /* Sample spacing is about sqrt(4 pi / 3000) = 0.065: errors well below it. */
    CHECK(worst_rel < 0.065 && rms < 0.03, "k %d: worst error %.3g, rms %.3g (per unit gradient)",
          k, worst_rel, rms);
    printf("sphere, k %d: worst error %.4f, rms %.4f per unit gradient (spacing 0.065)\n", k,
           worst_rel, rms);
  }
  /* Determinism. */
  CHECK_OK(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, got));
  CHECK_OK(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, again));
  CHECK(memcmp(got, again, 3 * nv * sizeof(float)) == 0, "two runs differ");
  /* Bad input. */
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 0, got),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 65, got),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 0, 4, got),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, 0, pos, nrm, val, 3, 4, got),
                   COH_ERROR_BAD_INPUT);
  val[3 * 17 + 1] = NAN;
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, got),
                   COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "sample 17") != NULL, "%s", coh_last_error());
  val[3 * 17 + 1] = 0.5f;
  /* The mesh itself (the check the rasteriser shares): an index out of range, no triangle list,
   * a non-finite position. */
  const unsigned kept = t.m.triangles[4];
  t.m.triangles[4] = (unsigned)t.m.vertex_count;
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, got),
                   COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "triangle 1 uses vertex") != NULL, "%s", coh_last_error());
  t.m.triangles[4] = kept;
  unsigned *triangles = t.m.triangles;
  t.m.triangles = NULL;
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, got),
                   COH_ERROR_INVALID_ARGUMENT);
  t.m.triangles = triangles;
  const float x = t.m.positions[3 * 5];
  t.m.positions[3 * 5] = INFINITY;
  CHECK_FAILS_WITH(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 3, 4, got),
                   COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "vertex 5 has a non-finite position") != NULL, "%s",
        coh_last_error());
  t.m.positions[3 * 5] = x;
  free(pos);
  free(nrm);
  free(val);
  free(got);
  free(want);
  free(again);
  free(reach);
  tm_free(&t);
}

/* A 2 x 2 x 0.02 slab; samples 0.1 apart on both faces, value 1 on top (normal +z) and 0 below
 * (normal -z), the bottom ones right under the vertices: the nearest sample of a top vertex is
 * a bottom one, yet only top samples agree with its normal. */
static void test_thin_slab(void) {
  test_mesh t = {0};
  size_t v[8];
  for (int i = 0; i < 8; i++)
    v[i] = tm_vertex(&t, (i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 0.01 : -0.01, NULL);
  const int quads[6][4] = {{4, 5, 7, 6}, {0, 2, 3, 1}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (int q = 0; q < 6; q++) {
    tm_triangle(&t, v[quads[q][0]], v[quads[q][1]], v[quads[q][2]]);
    tm_triangle(&t, v[quads[q][0]], v[quads[q][2]], v[quads[q][3]]);
  }
  coh_mesh_topology topo;
  CHECK_OK(coh_mesh_topology_check(&t.m, &topo));
  CHECK(topo.closed, "the slab must be a closed, consistently wound box");
  const int n = 21;
  const size_t ns = 2 * (size_t)(n * n);
  float *pos = malloc(3 * ns * sizeof(float)), *nrm = malloc(3 * ns * sizeof(float)),
        *val = malloc(ns * sizeof(float));
  size_t s = 0;
  for (int side = 0; side < 2; side++)
    for (int j = 0; j < n; j++)
      for (int i = 0; i < n; i++, s++) {
        double off = side ? 0.05 : 0.0; /* top samples sit between the vertices' columns */
        pos[3 * s] = (float)(-1.0 + 0.1 * i + off);
        pos[3 * s + 1] = (float)(-1.0 + 0.1 * j + off);
        pos[3 * s + 2] = side ? 0.012f : -0.012f;
        nrm[3 * s] = nrm[3 * s + 1] = 0.0f;
        nrm[3 * s + 2] = side ? 1.0f : -1.0f;
        val[s] = side ? 1.0f : 0.0f;
      }
  float out[8];
  CHECK_OK(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 1, 6, out));
  for (int i = 0; i < 8; i++)
    CHECK(out[i] == ((i & 4) ? 1.0f : 0.0f), "vertex %d (z %s): %g", i, (i & 4) ? "+" : "-",
          out[i]);
  /* No sample agrees with any vertex (zero normals): the fallback takes the nearest regardless
   * of normal, for every vertex the one right below it or beside it on the bottom face. */
  for (size_t k = 0; k < ns; k++)
    nrm[3 * k + 2] = 0.0f;
  CHECK_OK(coh_render_vertex_colors_from_points(&t.m, ns, pos, nrm, val, 1, 1, out));
  for (int i = 0; i < 8; i++)
    CHECK(out[i] == 0.0f, "fallback, vertex %d: %g (its nearest sample is below)", i, out[i]);
  free(pos);
  free(nrm);
  free(val);
  tm_free(&t);
}

int main(void) {
  test_sphere_linear();
  test_thin_slab();
  return check_finish("test_transfer");
}
