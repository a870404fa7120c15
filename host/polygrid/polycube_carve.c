/* The topology-keeping polycube (docs/polygrid.md): every cube the surface touches joins the
 * cubes whose centres are inside, so that thin parts are covered and connected as the surface is;
 * then the cubes whose centres are outside are carved away one at a time while each removal is a
 * simple point — the cube meets the rest in a contractible set, so the union of cubes keeps its
 * homotopy type (components, holes and cavities) — and leaves the boundary a manifold, and only
 * where it is next to a centre-inside cube: every surface point stays within a cube of the
 * polycube, so thin parts (a bar, a fin) stay at least one cube thick. */
#include <math.h>
#include <string.h>

#include "core/vec3.h"
#include "polycube_internal.h"

/* ---- the surface cover: closed triangle-box overlap (separating axes, Akenine-Moller) ------- */

/* Whether axis separates the triangle v (relative to the box centre) from the box of half-size
 * r: the projections' intervals do not meet. A zero axis separates nothing. */
static int separates(const double v[3][3], const double *axis, double r) {
  const double p0 = vec3_dot(v[0], axis), p1 = vec3_dot(v[1], axis), p2 = vec3_dot(v[2], axis);
  const double lo = fmin(p0, fmin(p1, p2)), hi = fmax(p0, fmax(p1, p2));
  const double extent = r * (fabs(axis[0]) + fabs(axis[1]) + fabs(axis[2]));
  return lo > extent || hi < -extent;
}

/* The closed cube of centre c and half-size r against triangle t (absolute positions). */
static int triangle_meets_cube(const double t[3][3], const double *c, double r) {
  double v[3][3], e[3][3], n[3];
  for (int i = 0; i < 3; i++)
    vec3_sub(t[i], c, v[i]);
  for (int i = 0; i < 3; i++)
    vec3_sub(v[(i + 1) % 3], v[i], e[i]);
  for (int a = 0; a < 3; a++) { /* the box's face normals */
    const double axis[3] = {a == 0, a == 1, a == 2};
    if (separates(v, axis, r)) return 0;
  }
  vec3_cross(e[0], e[1], n); /* the triangle's normal */
  if (separates(v, n, r)) return 0;
  for (int a = 0; a < 3; a++) /* the nine edge-edge axes */
    for (int i = 0; i < 3; i++) {
      const double unit[3] = {a == 0, a == 1, a == 2};
      double axis[3];
      vec3_cross(unit, e[i], axis);
      if (separates(v, axis, r)) return 0;
    }
  return 1;
}

coh_status polycube_cover_surface(const coh_mesh *m, coh_polycube *p) {
  const double h = p->cube_size;
  const int n[3] = {p->nx, p->ny, p->nz};
  /* Slightly shrunk, so that a surface lying on a lattice plane (a size dividing the extent)
   * touches only the cubes it bounds, not their empty neighbours across the plane. */
  const double r = 0.5 * h * (1.0 - 1e-6);
  for (size_t t = 0; t < m->triangle_count; t++) {
    double v[3][3];
    int lo[3], hi[3];
    for (int e = 0; e < 3; e++)
      for (int a = 0; a < 3; a++)
        v[e][a] = m->positions[3 * (size_t)m->triangles[3 * t + e] + a];
    for (int a = 0; a < 3; a++) {
      const double tlo = fmin(v[0][a], fmin(v[1][a], v[2][a]));
      const double thi = fmax(v[0][a], fmax(v[1][a], v[2][a]));
      lo[a] = (int)fmax(0.0, floor((tlo - p->origin[a]) / h - 1e-6));
      hi[a] = (int)fmin(n[a] - 1.0, floor((thi - p->origin[a]) / h + 1e-6));
    }
    for (int k = lo[2]; k <= hi[2]; k++)
      for (int j = lo[1]; j <= hi[1]; j++)
        for (int i = lo[0]; i <= hi[0]; i++) {
          unsigned char *o = &p->occupied[polycube_at(p, i, j, k)];
          if (*o) continue;
          const double c[3] = {p->origin[0] + (i + 0.5) * h, p->origin[1] + (j + 0.5) * h,
                               p->origin[2] + (k + 0.5) * h};
          if (triangle_meets_cube(v, c, r)) *o = 1;
        }
  }
  return COH_SUCCESS;
}

/* ---- simple points ------------------------------------------------------------------------
 * The cells of a cube's boundary (6 faces, 12 edges, 8 corners) are numbered by their offset
 * d in {-1,0,1}^3 (base 3, the centre 13 left out), as are the 26 neighbours: neighbour e meets
 * the cube in cell e, closed, which holds every cell d that agrees with e where e is non-zero. */

static int cell_index(const int d[3]) { return (d[0] + 1) + 3 * (d[1] + 1) + 9 * (d[2] + 1); }

static void cell_offset(int c, int d[3]) {
  d[0] = c % 3 - 1;
  d[1] = c / 3 % 3 - 1;
  d[2] = c / 9 - 1;
}

static int find_root(int *parent, int x) {
  while (parent[x] != x)
    x = parent[x] = parent[parent[x]];
  return x;
}

/* Whether removing cube (i, j, k) keeps the homotopy type: the cells it shares with the other
 * cubes form a contractible set on its boundary sphere (non-empty, connected, Euler
 * characteristic 1; a subcomplex of the sphere with those is a disc up to homotopy). */
static int simple_cube(const coh_polycube *p, int i, int j, int k) {
  int marked[27] = {0};
  for (int c = 0; c < 27; c++) {
    int e[3];
    cell_offset(c, e);
    if (c == 13 || !polycube_occ(p, i + e[0], j + e[1], k + e[2])) continue;
    for (int s = 0; s < 27; s++) { /* the cells in neighbour e's closed contact */
      int d[3];
      cell_offset(s, d);
      if (s != 13 && (!e[0] || d[0] == e[0]) && (!e[1] || d[1] == e[1]) && (!e[2] || d[2] == e[2]))
        marked[s] = 1;
    }
  }
  int parent[27], chi = 0, cells = 0;
  for (int c = 0; c < 27; c++)
    parent[c] = c;
  for (int c = 0; c < 27; c++) {
    if (!marked[c]) continue;
    int d[3];
    cell_offset(c, d);
    const int nonzero = !!d[0] + !!d[1] + !!d[2];
    cells++;
    chi += nonzero == 2 ? -1 : 1; /* corners (3) and faces (1) +1, edges -1 */
    for (int a = 0; a < 3; a++)   /* join the cell to the cells of its boundary */
      for (int side = -1; side <= 1 && !d[a]; side += 2) {
        int f[3] = {d[0], d[1], d[2]};
        f[a] = side;
        const int b = cell_index(f);
        if (marked[b]) parent[find_root(parent, c)] = find_root(parent, b);
      }
  }
  int roots = 0;
  for (int c = 0; c < 27; c++)
    roots += marked[c] && find_root(parent, c) == c;
  return cells > 0 && roots == 1 && chi == 1;
}

/* Whether the corners of cube (i, j, k) stay manifold once it is removed. */
static int stays_manifold_without(coh_polycube *p, int i, int j, int k) {
  unsigned char *o = &p->occupied[polycube_at(p, i, j, k)];
  *o = 0;
  int ok = 1;
  for (int c = 0; c < 8 && ok; c++)
    ok = polycube_corner_manifold(
        polycube_corner_mask(p, i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1)));
  *o = 1;
  return ok;
}

/* Whether one of the 26 cubes around (i, j, k) has its centre inside: the cube is skin over the
 * solid's core, not part of a part too thin to hold a cube centre. */
static int next_to_core(const coh_polycube *p, const unsigned char *votes, int i, int j, int k) {
  for (int c = 0; c < 27; c++) {
    const int x = i + c % 3 - 1, y = j + c / 3 % 3 - 1, z = k + c / 9 - 1;
    if (c != 13 && x >= 0 && y >= 0 && z >= 0 && x < p->nx && y < p->ny && z < p->nz &&
        votes[polycube_at(p, x, y, z)] >= 2)
      return 1;
  }
  return 0;
}

size_t polycube_carve(coh_polycube *p, const unsigned char *votes) {
  size_t removed = 0, pass_removed;
  do { /* cubes with no inside vote first, then those with one; until nothing more goes */
    pass_removed = 0;
    for (unsigned char level = 0; level < 2; level++)
      for (int k = 0; k < p->nz; k++)
        for (int j = 0; j < p->ny; j++)
          for (int i = 0; i < p->nx; i++) {
            const size_t q = polycube_at(p, i, j, k);
            if (!p->occupied[q] || votes[q] != level || !next_to_core(p, votes, i, j, k)) continue;
            if (!simple_cube(p, i, j, k) || !stays_manifold_without(p, i, j, k)) continue;
            p->occupied[q] = 0;
            pass_removed++;
          }
    removed += pass_removed;
  } while (pass_removed);
  return removed;
}
