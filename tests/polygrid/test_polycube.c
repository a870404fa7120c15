/* Polycubes: the topology of explicit cube sets (closed forms: Euler characteristic 2 - 2g per
 * component), their boundary surface as a closed mesh (checked by the mesh module), voxelisation
 * of analytic meshes (torus and sphere volumes against their closed forms, genus kept), the
 * refusal of cube sizes that lose the topology and of open meshes, and the genus-2 mesh of
 * ../shared when it is there. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "test_meshes.h"
#include "coh/polygrid.h"

static const double ORIGIN[3] = {0.0, 0.0, 0.0};

static coh_polycube_topology topo_of(const int *ijk, size_t n, const char *what) {
  coh_polycube p;
  coh_polycube_topology t;
  memset(&t, 0, sizeof t);
  CHECK_OK(coh_polycube_from_list(ijk, n, 1.0, ORIGIN, &p));
  CHECK_OK(coh_polycube_topology_check(&p, &t));
  printf("  %-28s cubes %3zu  V %3zu E %3zu F %3zu  chi %3ld genus %ld  non-manifold %zu/%zu\n",
         what, p.cubes, t.vertices, t.edges, t.faces, t.euler_characteristic, t.genus,
         t.non_manifold_edges, t.non_manifold_vertices);
  coh_polycube_free(&p);
  return t;
}

/* A flat slab of w x h cubes with holes at the listed (i, j). */
static size_t slab(int w, int h, const int *holes, int nholes, int *ijk) {
  size_t n = 0;
  for (int j = 0; j < h; j++)
    for (int i = 0; i < w; i++) {
      int hole = 0;
      for (int q = 0; q < nholes; q++)
        hole |= holes[2 * q] == i && holes[2 * q + 1] == j;
      if (hole) continue;
      ijk[3 * n] = i;
      ijk[3 * n + 1] = j;
      ijk[3 * n + 2] = 0;
      n++;
    }
  return n;
}

static void test_lists(void) {
  int ijk[3 * 64];
  const int one[3] = {0, 0, 0};
  coh_polycube_topology t = topo_of(one, 1, "one cube");
  CHECK(t.vertices == 8 && t.edges == 12 && t.faces == 6 && t.euler_characteristic == 2 &&
            t.genus == 0,
        "one cube");
  const int ring_hole[2] = {1, 1};
  t = topo_of(ijk, slab(3, 3, ring_hole, 1, ijk), "ring (genus 1)");
  CHECK(t.euler_characteristic == 0 && t.genus == 1 && t.components == 1, "ring");
  const int two_holes[4] = {1, 1, 3, 1};
  t = topo_of(ijk, slab(5, 3, two_holes, 2, ijk), "two holes (genus 2)");
  CHECK(t.euler_characteristic == -2 && t.genus == 2 && !t.non_manifold_edges, "genus 2");
  const int apart[6] = {0, 0, 0, 2, 0, 0};
  t = topo_of(apart, 2, "two separate cubes");
  CHECK(t.components == 2 && t.euler_characteristic == 4 && t.genus == 0, "two cubes");
  const int edge[6] = {0, 0, 0, 1, 1, 0};
  t = topo_of(edge, 2, "cubes sharing an edge");
  CHECK(t.non_manifold_edges == 1, "edge contact: %zu non-manifold edges", t.non_manifold_edges);
  const int corner[6] = {0, 0, 0, 1, 1, 1};
  t = topo_of(corner, 2, "cubes sharing a corner");
  CHECK(t.non_manifold_vertices == 1 && t.non_manifold_edges == 0, "corner contact");
  coh_polycube p;
  const int dup[6] = {0, 0, 0, 0, 0, 0};
  CHECK_FAILS_WITH(coh_polycube_from_list(dup, 2, 1.0, ORIGIN, &p), COH_ERROR_BAD_INPUT);
  const int neg[3] = {0, -1, 0};
  CHECK_FAILS_WITH(coh_polycube_from_list(neg, 1, 1.0, ORIGIN, &p), COH_ERROR_BAD_INPUT);

  /* The boundary surface is a closed, consistently oriented mesh with the same chi. */
  CHECK_OK(coh_polycube_from_list(ijk, slab(5, 3, two_holes, 2, ijk), 1.0, ORIGIN, &p));
  coh_mesh m;
  coh_mesh_topology mt;
  CHECK_OK(coh_polycube_surface(&p, &m));
  CHECK_OK(coh_mesh_topology_check(&m, &mt));
  CHECK(mt.closed && mt.euler_characteristic == -2 && mt.components == 1,
        "surface: closed %d chi %ld", mt.closed, mt.euler_characteristic);
  /* voxelised again with half-size cubes: the same solid, 8 cubes for each */
  coh_polycube q;
  CHECK_OK(coh_polycube_from_mesh(&m, 0.5, &q));
  coh_polycube_topology tq;
  CHECK_OK(coh_polycube_topology_check(&q, &tq));
  CHECK(q.cubes == 8 * p.cubes && q.added_cubes == 0 && tq.genus == 2,
        "re-voxelised: %zu cubes (want %zu), genus %ld", q.cubes, 8 * p.cubes, tq.genus);
  coh_polycube_free(&q);
  coh_polycube_free(&p);
  coh_mesh_free(&m);
}

static void test_voxelise(void) {
  coh_mesh torus, sphere;
  uv_mesh(2.0, 0.8, 96, 48, &torus);
  uv_mesh(1.0, 0.0, 96, 48, &sphere);
  coh_mesh_topology mt;
  CHECK_OK(coh_mesh_topology_check(&torus, &mt));
  CHECK(mt.closed && mt.euler_characteristic == 0, "the test torus is not a closed torus");
  CHECK_OK(coh_mesh_topology_check(&sphere, &mt));
  CHECK(mt.closed && mt.euler_characteristic == 2, "the test sphere is not a closed sphere");
  const double cube = 0.1;
  coh_polycube p;
  coh_polycube_topology t;
  CHECK_OK(coh_polycube_from_mesh(&torus, cube, &p));
  if (p.occupied) {
    CHECK_OK(coh_polycube_topology_check(&p, &t));
    const double vol = (double)p.cubes * cube * cube * cube, want = 2 * M_PI * M_PI * 2.0 * 0.64;
    printf("  torus R 2 r 0.8, cubes %.2f: %zu cubes, volume %.3f (closed form %.3f), genus %ld\n",
           cube, p.cubes, vol, want, t.genus);
    CHECK(fabs(vol / want - 1.0) < 0.03 && t.genus == 1, "torus volume %g genus %ld", vol, t.genus);
  }
  coh_polycube_free(&p);
  CHECK_OK(coh_polycube_from_mesh(&sphere, cube, &p));
  if (p.occupied) {
    CHECK_OK(coh_polycube_topology_check(&p, &t));
    const double vol = (double)p.cubes * cube * cube * cube, want = 4.0 / 3.0 * M_PI;
    printf("  sphere R 1, cubes %.2f: %zu cubes, volume %.3f (closed form %.3f), genus %ld\n", cube,
           p.cubes, vol, want, t.genus);
    CHECK(fabs(vol / want - 1.0) < 0.03 && t.genus == 0, "sphere volume %g", vol);
  }
  coh_polycube_free(&p);
  /* Cubes as large as the tube close the hole: refused, naming the cure. */
  CHECK_FAILS_WITH(coh_polycube_from_mesh(&torus, 2.5, &p), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "smaller cube size") != NULL, "message: %s", coh_last_error());
  /* A cube size that asks for more cubes than an int can count is the input's fault, refused
   * before the float-to-int cast (was undefined behaviour, then exit 3 on a 2^62-byte request). */
  CHECK_FAILS_WITH(coh_polycube_from_mesh(&torus, 1e-300, &p), COH_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(coh_last_error(), "more than 2^26") != NULL, "message: %s", coh_last_error());
  for (size_t v = 0; v < 3 * sphere.vertex_count; v++) /* coordinates near 1e30 */
    sphere.positions[v] *= 1e30f;
  CHECK_FAILS_WITH(coh_polycube_from_mesh(&sphere, 1.0, &p), COH_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(coh_last_error(), "more than 2^26") != NULL, "message: %s", coh_last_error());
  /* An open mesh (one triangle dropped) is refused by the closedness check. */
  torus.triangle_count--;
  CHECK_FAILS_WITH(coh_polycube_from_mesh(&torus, 0.2, &p), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "boundary") != NULL, "message: %s", coh_last_error());
  coh_mesh_free(&torus);
  coh_mesh_free(&sphere);
}

static void test_shared_mesh(void) {
  const char *path = getenv("COH_SHARED_DIR");
  char file[4096];
  snprintf(file, sizeof file, "%s/data/meshes/eight.off", path ? path : "../../shared");
  FILE *f = fopen(file, "rb");
  if (!f) {
    printf("  (no %s: the genus-2 mesh check is skipped)\n", file);
    return;
  }
  fclose(f);
  coh_mesh m;
  CHECK_OK(coh_mesh_read(file, 1.0, &m));
  if (!m.positions) return;
  double lo = INFINITY, hi = -INFINITY;
  for (size_t v = 0; v < m.vertex_count; v++) {
    lo = fmin(lo, m.positions[3 * v]);
    hi = fmax(hi, m.positions[3 * v]);
  }
  coh_polycube p;
  coh_polycube_topology t;
  CHECK_OK(coh_polycube_from_mesh(&m, (hi - lo) / 24.0, &p));
  if (p.occupied) {
    CHECK_OK(coh_polycube_topology_check(&p, &t));
    printf("  eight.off, cube = extent/24: %zu cubes (%zu added to mend contacts), genus %ld\n",
           p.cubes, p.added_cubes, t.genus);
    CHECK(t.genus == 2, "eight.off: genus %ld", t.genus);
  }
  coh_polycube_free(&p);
  coh_mesh_free(&m);
}

int main(void) {
  test_lists();
  test_voxelise();
  test_shared_mesh();
  return check_finish("test_polycube");
}
