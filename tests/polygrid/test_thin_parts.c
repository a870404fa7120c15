/* Topology-keeping polycubes on meshes with parts thinner than a cube (docs/polygrid.md): the
 * boundary surfaces of fine cube sets — a dumbbell with a thin bar, a square ring one fine cube
 * thick, a block with a one-cube fin, two blocks touching at a corner (a pinch once welded) —
 * voxelised with coarser cubes, sizes that divide the extent among them. The polycube's
 * components and Euler characteristic must equal the mesh's; every boundary node of its polygrid
 * has exactly one interior link, its cell, which has that face on the surface; every mesh vertex
 * lies within a cube of the polycube (thin parts are not carved away); a cube size that
 * divides a box's extent gives exactly extent / size cubes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/polygrid.h"
#include "test_meshes.h"

static const double ORIGIN[3] = {0.0, 0.0, 0.0};

/* The closed surface of a set of unit cubes (welded at lattice vertices). */
static void surface_of(const int *ijk, size_t n, coh_mesh *m) {
  coh_polycube p;
  memset(m, 0, sizeof *m);
  CHECK_OK(coh_polycube_from_list(ijk, n, 1.0, ORIGIN, &p));
  if (p.occupied) CHECK_OK(coh_polycube_surface(&p, m));
  coh_polycube_free(&p);
}

static size_t add_box(int *ijk, size_t n, int x0, int y0, int z0, int x1, int y1, int z1) {
  for (int k = z0; k < z1; k++)
    for (int j = y0; j < y1; j++)
      for (int i = x0; i < x1; i++) {
        ijk[3 * n] = i;
        ijk[3 * n + 1] = j;
        ijk[3 * n + 2] = k;
        n++;
      }
  return n;
}

/* Each boundary node's one link is to its cell, and the cells' surface faces are exactly the
 * boundary nodes (counted from the polycube's occupancy, independently of the layout). */
static void check_boundary_links(const coh_polycube *p, const char *what) {
  const int R = 2;
  coh_polygrid g;
  CHECK_OK(coh_polygrid_from_polycube(p, R, &g));
  if (!g.nodes) return;
  unsigned *links = calloc(g.nodes, sizeof *links);
  size_t bad = 0, exposed_total = 0;
  for (size_t b = 0; b < g.boundary; b++) {
    double x[3];
    size_t node = (size_t)-1;
    coh_polygrid_boundary_position(&g, b, x, &node);
    if (node < g.nodes)
      links[node]++;
    else
      bad++;
  }
  for (size_t c = 0; c < g.cubes; c++)
    for (int z = 0; z < R; z++)
      for (int y = 0; y < R; y++)
        for (int x = 0; x < R; x++) {
          const int local[3] = {x, y, z};
          unsigned exposed = 0;
          for (int d = 0; d < 6; d++) {
            const int a = d / 2, side = d % 2;
            if (local[a] != (side ? R - 1 : 0)) continue;
            int nb[3] = {g.cube_ijk[3 * c], g.cube_ijk[3 * c + 1], g.cube_ijk[3 * c + 2]};
            nb[a] += side ? 1 : -1;
            const int inside = nb[0] >= 0 && nb[1] >= 0 && nb[2] >= 0 && nb[0] < p->nx &&
                               nb[1] < p->ny && nb[2] < p->nz &&
                               p->occupied[nb[0] + (size_t)p->nx * (nb[1] + (size_t)p->ny * nb[2])];
            exposed += !inside;
          }
          const size_t n = c * R * R * R + (size_t)z * R * R + (size_t)y * R + (size_t)x;
          bad += links[n] != exposed;
          exposed_total += exposed;
        }
  CHECK(bad == 0 && exposed_total == g.boundary,
        "%s: %zu boundary nodes not linked to exactly their cell (%zu surface faces, %zu nodes)",
        what, bad, exposed_total, g.boundary);
  free(links);
  coh_polygrid_free(&g);
}

/* Every mesh vertex lies within one cube (max-norm) of the polycube: the cover touches the whole
 * surface and only cubes next to a centre-inside cube are carved, so thin parts — fins included
 * — are not carved away. */
static void check_near_surface(const coh_mesh *m, const coh_polycube *p, const char *what) {
  const double h = p->cube_size;
  size_t far = 0;
  for (size_t v = 0; v < m->vertex_count; v++) {
    int lo[3], hi[3], hit = 0;
    for (int a = 0; a < 3; a++) {
      const double u = (m->positions[3 * v + a] - p->origin[a]) / h; /* lattice units */
      lo[a] = (int)floor(u - 2.0);
      hi[a] = (int)ceil(u + 1.0);
    }
    for (int k = lo[2]; k <= hi[2] && !hit; k++)
      for (int j = lo[1]; j <= hi[1] && !hit; j++)
        for (int i = lo[0]; i <= hi[0] && !hit; i++) {
          if (i < 0 || j < 0 || k < 0 || i >= p->nx || j >= p->ny || k >= p->nz ||
              !p->occupied[i + (size_t)p->nx * (j + (size_t)p->ny * k)])
            continue;
          const int c[3] = {i, j, k};
          double d = 0.0;
          for (int a = 0; a < 3; a++)
            d = fmax(d, fabs(m->positions[3 * v + a] - (p->origin[a] + (c[a] + 0.5) * h)));
          hit = d <= 1.5 * h * (1.0 + 1e-9);
        }
    far += !hit;
  }
  CHECK(far == 0, "%s at %g: %zu mesh vertices farther than a cube from the polycube", what, h,
        far);
}

/* The polycube of mesh m at each size keeps m's components and Euler characteristic. */
static void check_sizes(const coh_mesh *m, const double *sizes, int count, const char *what,
                        int thinner_than_cube) {
  coh_mesh_topology mt;
  CHECK_OK(coh_mesh_topology_check(m, &mt));
  CHECK(mt.closed && mt.pinched_vertices == 0, "%s: the test mesh is not closed and unpinched",
        what);
  for (int s = 0; s < count; s++) {
    coh_polycube p;
    coh_polycube_topology t;
    memset(&t, 0, sizeof t);
    CHECK_OK(coh_polycube_from_mesh(m, sizes[s], &p));
    if (!p.occupied) continue;
    CHECK_OK(coh_polycube_topology_check(&p, &t));
    printf("  %-22s cube %-6g lattice %2dx%2dx%2d cubes %5zu (+%zu in %zu part(s), %zu mended) "
           "components %zu chi %ld (mesh %zu, %ld)\n",
           what, sizes[s], p.nx, p.ny, p.nz, p.cubes, p.added_cubes, p.thickened_parts,
           p.mended_cubes, t.components, t.euler_characteristic, mt.components,
           mt.euler_characteristic);
    CHECK(t.components == mt.components && t.euler_characteristic == mt.euler_characteristic &&
              !t.non_manifold_edges && !t.non_manifold_vertices,
          "%s at %g: polycube %zu components chi %ld, mesh %zu chi %ld", what, sizes[s],
          t.components, t.euler_characteristic, mt.components, mt.euler_characteristic);
    /* where no cube centre falls in the thin part (the bar, the tube), cubes whose centres are
     * outside must hold it (a ring or fin may hold centres at some sizes; a fin can go) */
    if (thinner_than_cube)
      CHECK(p.added_cubes > 0 && p.thickened_parts > 0, "%s at %g: nothing thickened", what,
            sizes[s]);
    check_boundary_links(&p, what);
    check_near_surface(m, &p, what);
    coh_polycube_free(&p);
  }
}

static void test_dumbbell(void) {
  int *ijk = malloc(3 * 1000 * sizeof *ijk);
  size_t n = add_box(ijk, 0, 0, 0, 0, 6, 6, 6);
  n = add_box(ijk, n, 18, 0, 0, 24, 6, 6);
  n = add_box(ijk, n, 6, 2, 2, 18, 3, 3); /* the bar: 1 x 1 across, a quarter of a 4-cube */
  coh_mesh m;
  surface_of(ijk, n, &m);
  const double sizes[] = {2.0, 3.0, 4.0, 2.5, 3.5};
  check_sizes(&m, sizes, 5, "dumbbell, thin bar", 1);
  coh_mesh_free(&m);
  free(ijk);
}

static void test_thin_ring(void) {
  int *ijk = malloc(3 * 64 * sizeof *ijk);
  size_t n = add_box(ijk, 0, 0, 0, 0, 16, 1, 1);
  n = add_box(ijk, n, 0, 15, 0, 16, 16, 1);
  n = add_box(ijk, n, 0, 1, 0, 1, 15, 1);
  n = add_box(ijk, n, 15, 1, 0, 16, 15, 1);
  coh_mesh m;
  surface_of(ijk, n, &m);
  const double sizes[] = {2.0, 4.0, 3.0, 2.5};
  check_sizes(&m, sizes, 4, "ring one cube thick", 0);
  coh_mesh_free(&m);
  free(ijk);
}

static void test_fin(void) {
  int *ijk = malloc(3 * 1000 * sizeof *ijk);
  size_t n = add_box(ijk, 0, 0, 0, 0, 8, 8, 8);
  n = add_box(ijk, n, 8, 0, 4, 14, 8, 5); /* a fin 1 thick, 6 out, 8 wide */
  coh_mesh m;
  surface_of(ijk, n, &m);
  const double sizes[] = {2.0, 7.0 / 3.0, 3.5, 2.8};
  check_sizes(&m, sizes, 4, "block with a thin fin", 0);
  /* the uv torus with a thin tube: r = 0.08 against cubes of 0.2 */
  coh_mesh torus;
  uv_mesh(1.0, 0.08, 96, 16, &torus);
  const double tsizes[] = {0.2, 0.25, 0.27};
  check_sizes(&torus, tsizes, 3, "torus, thin tube", 1);
  coh_mesh_free(&torus);
  coh_mesh_free(&m);
  free(ijk);
}

/* Two unit cubes touching at a corner: welded, one vertex with two fans (refused, named); split,
 * two closed boxes (chi 4) that voxelise as two. */
static void test_pinch(void) {
  const int ijk[6] = {0, 0, 0, 1, 1, 1};
  coh_mesh m;
  surface_of(ijk, 2, &m);
  coh_mesh_topology mt;
  CHECK_OK(coh_mesh_topology_check(&m, &mt));
  CHECK(mt.closed && mt.pinched_vertices == 1, "pinch: closed %d, %zu pinched", mt.closed,
        mt.pinched_vertices);
  coh_polycube p;
  CHECK_FAILS_WITH(coh_polycube_from_mesh(&m, 0.1, &p), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "pinched at vertex") && strstr(coh_last_error(), "(1, 1, 1)"),
        "message: %s", coh_last_error());
  coh_mesh_pinch_report r;
  CHECK_OK(coh_mesh_split_pinches(&m, &r));
  CHECK(r.split_vertices == 1 && r.added_vertices == 1 && r.first_position[0] == 1.0f &&
            r.largest_move > 0.0,
        "split %zu, added %zu", r.split_vertices, r.added_vertices);
  CHECK_OK(coh_mesh_topology_check(&m, &mt));
  CHECK(mt.closed && !mt.pinched_vertices && mt.components == 2 && mt.euler_characteristic == 4,
        "split: %zu pinched, %zu components, chi %ld", mt.pinched_vertices, mt.components,
        mt.euler_characteristic);
  const double sizes[] = {0.05, 0.08, 0.1, 2.0 / 30.0};
  check_sizes(&m, sizes, 4, "two cubes at a corner", 0);
  coh_mesh_free(&m);
}

/* A closed box of edge 0.1 (float32 corners) at sizes dividing its extent: exactly 4 and 5
 * cubes per axis (the rounding of the extent added a layer of cubes centred on the faces). */
static void test_exact_sizing(void) {
  const double lo[3] = {0.3, -0.05, 0.0}, hi[3] = {0.4, 0.05, 0.1};
  coh_mesh box;
  box_mesh(lo, hi, &box);
  const double sizes[3] = {0.025, 0.02, 0.0249};
  const int want[3] = {4, 5, 5};
  for (int s = 0; s < 3; s++) {
    coh_polycube p;
    CHECK_OK(coh_polycube_from_mesh(&box, sizes[s], &p));
    CHECK(p.nx == want[s] && p.ny == want[s] && p.nz == want[s] &&
              p.cubes == (size_t)want[s] * want[s] * want[s],
          "box 0.1 at %g: lattice %dx%dx%d, %zu cubes (want %d per axis)", sizes[s], p.nx, p.ny,
          p.nz, p.cubes, want[s]);
    coh_polycube_free(&p);
  }
  coh_mesh_free(&box);
}

int main(void) {
  test_dumbbell();
  test_thin_ring();
  test_fin();
  test_pinch();
  test_exact_sizing();
  return check_finish("test_thin_parts");
}
