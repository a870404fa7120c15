/* Mesh reading (Assimp), welding, topology checks and PLY/STL writing.
 *
 * Usage: test_mesh [committed-meshes-dir [shared-meshes-dir]]
 * Test meshes are written as text into a temporary folder; the committed ones in
 * tests/data/meshes and the shared eight.off (genus 2) are checked when their folders are given. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "coh/mesh.h"

static char tmp_dir[256];

/* ---- helpers ------------------------------------------------------------------------------- */

static const char *tmp_path(const char *name) {
  static char buf[4][512];
  static int next;
  char *p = buf[next++ % 4];
  snprintf(p, sizeof buf[0], "%s/%s", tmp_dir, name);
  return p;
}

static const char *write_text(const char *name, const char *text) {
  const char *path = tmp_path(name);
  FILE *fp = fopen(path, "wb");
  if (!fp) {
    perror(path);
    exit(1);
  }
  fputs(text, fp);
  fclose(fp);
  return path;
}

static const char *write_bytes(const char *name, const void *data, size_t size) {
  const char *path = tmp_path(name);
  FILE *fp = fopen(path, "wb");
  if (!fp || fwrite(data, 1, size, fp) != size) {
    perror(path);
    exit(1);
  }
  fclose(fp);
  return path;
}

static int file_exists(const char *path) {
  struct stat sb;
  return stat(path, &sb) == 0;
}

static long file_size(const char *path) {
  struct stat sb;
  return stat(path, &sb) == 0 ? (long)sb.st_size : -1;
}

/* Positive for a closed mesh whose triangles wind counter-clockwise seen from outside. */
static double signed_volume(const coh_mesh *m) {
  double v = 0;
  for (size_t t = 0; t < m->triangle_count; t++) {
    const float *a = m->positions + 3 * m->triangles[3 * t];
    const float *b = m->positions + 3 * m->triangles[3 * t + 1];
    const float *c = m->positions + 3 * m->triangles[3 * t + 2];
    v += a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
         a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
         a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0]);
  }
  return v / 6.0;
}

/* Same triangles in the same order with the same corner positions (numbering may differ). */
static int same_corners(const coh_mesh *a, const coh_mesh *b) {
  if (a->triangle_count != b->triangle_count) return 0;
  for (size_t i = 0; i < 3 * a->triangle_count; i++) {
    if (memcmp(a->positions + 3 * a->triangles[i], b->positions + 3 * b->triangles[i],
               3 * sizeof(float)) != 0) {
      return 0;
    }
  }
  return 1;
}

static coh_mesh_topology topology(const coh_mesh *m) {
  coh_mesh_topology t;
  CHECK_OK(coh_mesh_topology_check(m, &t));
  return t;
}

/* Reads a mesh that must be closed, with the given counts (0 = do not check the count). */
static void check_closed_file(const char *path, size_t vertices, size_t triangles, long euler) {
  coh_mesh m;
  int st = coh_mesh_read(path, 1.0, &m);
  CHECK(st == COH_SUCCESS, "%s: %s", path, coh_last_error());
  if (st != COH_SUCCESS) return;
  coh_mesh_topology t = topology(&m);
  CHECK(!vertices || m.vertex_count == vertices, "%s: %zu vertices", path, m.vertex_count);
  CHECK(!triangles || m.triangle_count == triangles, "%s: %zu triangles", path, m.triangle_count);
  CHECK(t.closed && t.boundary_edges == 0 && t.non_manifold_edges == 0 && t.inconsistent_edges == 0,
        "%s: boundary %zu non-manifold %zu inconsistent %zu", path, t.boundary_edges,
        t.non_manifold_edges, t.inconsistent_edges);
  CHECK(t.euler_characteristic == euler, "%s: Euler characteristic %ld", path,
        t.euler_characteristic);
  CHECK(t.components == 1, "%s: %zu components", path, t.components);
  CHECK(3 * m.triangle_count == 2 * t.edge_count, "%s: %zu edges", path, t.edge_count);
  CHECK(signed_volume(&m) > 0, "%s: inside out (volume %g)", path, signed_volume(&m));
  CHECK_OK(coh_mesh_require_closed(&m, path));
  coh_mesh_free(&m);
}

/* ---- test meshes --------------------------------------------------------------------------- */

/* Unit cube, quads wound counter-clockwise seen from outside; 1-based for OBJ. */
static const float cube_v[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
static const int cube_q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                 {3, 7, 6, 2}, {0, 4, 7, 3}, {1, 2, 6, 5}};

/* Cube as OBJ; skip_face >= 0 leaves that quad out, flip_face >= 0 reverses that quad. */
static const char *write_cube_obj(const char *name, int skip_face, int flip_face) {
  const char *path = tmp_path(name);
  FILE *fp = fopen(path, "w");
  if (!fp) exit(1);
  for (int v = 0; v < 8; v++)
    fprintf(fp, "v %g %g %g\n", cube_v[v][0], cube_v[v][1], cube_v[v][2]);
  for (int f = 0; f < 6; f++) {
    if (f == skip_face) continue;
    const int *q = cube_q[f];
    if (f == flip_face) {
      fprintf(fp, "f %d %d %d %d\n", q[3] + 1, q[2] + 1, q[1] + 1, q[0] + 1);
    } else {
      fprintf(fp, "f %d %d %d %d\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
  }
  fclose(fp);
  return path;
}

static const char *write_cube_off(void) {
  const char *path = tmp_path("cube.off");
  FILE *fp = fopen(path, "w");
  if (!fp) exit(1);
  fprintf(fp, "OFF\n8 6 0\n");
  for (int v = 0; v < 8; v++)
    fprintf(fp, "%g %g %g\n", cube_v[v][0], cube_v[v][1], cube_v[v][2]);
  for (int f = 0; f < 6; f++) {
    fprintf(fp, "4 %d %d %d %d\n", cube_q[f][0], cube_q[f][1], cube_q[f][2], cube_q[f][3]);
  }
  fclose(fp);
  return path;
}

/* ASCII STL: three separate vertices per facet, so only position welding can close it. */
static const char *write_cube_stl(void) {
  const char *path = tmp_path("cube_ascii.stl");
  FILE *fp = fopen(path, "w");
  if (!fp) exit(1);
  fprintf(fp, "solid cube\n");
  for (int f = 0; f < 6; f++) {
    const int *q = cube_q[f];
    const int tris[2][3] = {{q[0], q[1], q[2]}, {q[0], q[2], q[3]}};
    for (int t = 0; t < 2; t++) {
      fprintf(fp, " facet normal 0 0 0\n  outer loop\n");
      for (int k = 0; k < 3; k++) {
        const float *p = cube_v[tris[t][k]];
        fprintf(fp, "   vertex %g %g %g\n", p[0], p[1], p[2]);
      }
      fprintf(fp, "  endloop\n endfacet\n");
    }
  }
  fprintf(fp, "endsolid cube\n");
  fclose(fp);
  return path;
}

/* A 3x3x1 ring of unit voxels around an empty centre: a genus-1 polycube. Every face is written
 * with its own four vertices (a soup), so it only closes after welding. */
static const float face_corners[6][4][3] = {
    {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}}, /* -x */
    {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}, /* +x */
    {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}}, /* -y */
    {{0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}}, /* +y */
    {{0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}}, /* -z */
    {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}, /* +z */
};
static const int face_dir[6][3] = {{-1, 0, 0}, {1, 0, 0},  {0, -1, 0},
                                   {0, 1, 0},  {0, 0, -1}, {0, 0, 1}};

static int ring_filled(int x, int y, int z) {
  return x >= 0 && x < 3 && y >= 0 && y < 3 && z == 0 && !(x == 1 && y == 1);
}

static const char *write_torus_obj(void) {
  const char *path = tmp_path("torus_soup.obj");
  FILE *fp = fopen(path, "w");
  if (!fp) exit(1);
  int nv = 0;
  for (int x = 0; x < 3; x++) {
    for (int y = 0; y < 3; y++) {
      if (!ring_filled(x, y, 0)) continue;
      for (int f = 0; f < 6; f++) {
        if (ring_filled(x + face_dir[f][0], y + face_dir[f][1], face_dir[f][2])) continue;
        for (int k = 0; k < 4; k++) {
          const float *c = face_corners[f][k];
          fprintf(fp, "v %g %g %g\n", x + c[0], y + c[1], c[2]);
        }
        fprintf(fp, "f %d %d %d %d\n", nv + 1, nv + 2, nv + 3, nv + 4);
        nv += 4;
      }
    }
  }
  fclose(fp);
  return path;
}

/* ---- tests --------------------------------------------------------------------------------- */

static void test_cube_formats(void) {
  const char *obj = write_cube_obj("cube.obj", -1, -1);
  check_closed_file(obj, 8, 12, 2);
  check_closed_file(write_cube_off(), 8, 12, 2);
  check_closed_file(write_cube_stl(), 8, 12, 2);

  /* The OBJ keeps its vertex order (numbering by first use follows the faces here). */
  coh_mesh m;
  CHECK_OK(coh_mesh_read(obj, 25.4, &m));
  CHECK(m.colors == NULL, "%s", "an OBJ without colours has none");
  float lo = INFINITY, hi = -INFINITY;
  for (size_t i = 0; i < 3 * m.vertex_count; i++) {
    lo = fminf(lo, m.positions[i]);
    hi = fmaxf(hi, m.positions[i]);
  }
  CHECK(lo == 0.0f && hi == 25.4f, "unit_mm scaling: range %g..%g", lo, hi);
  coh_mesh_free(&m);
  CHECK(m.positions == NULL && m.vertex_count == 0, "%s", "coh_mesh_free resets the mesh");
  coh_mesh_free(&m); /* twice is harmless */
  coh_mesh_free(NULL);
}

static void test_open_and_non_manifold(void) {
  coh_mesh m;
  CHECK_OK(coh_mesh_read(write_cube_obj("open_box.obj", 1, -1), 1.0, &m));
  coh_mesh_topology t = topology(&m);
  /* The removed quad's four rim edges lose a neighbour; its diagonal disappears entirely. */
  CHECK(m.triangle_count == 10 && t.boundary_edges == 4 && t.edge_count == 17, "%zu %zu %zu",
        m.triangle_count, t.boundary_edges, t.edge_count);
  CHECK(!t.closed && t.non_manifold_edges == 0 && t.inconsistent_edges == 0, "%s",
        "open box: only boundary edges");
  CHECK(t.euler_characteristic == 1 && t.components == 1, "%s", "open box: a disc");
  CHECK_FAILS_WITH(coh_mesh_require_closed(&m, "open_box.obj"), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "mesh 'open_box.obj' is not closed: 4 boundary edges, 0 "
                                 "non-manifold edges, 0 inconsistently oriented edges") != NULL,
        "message: %s", coh_last_error());
  CHECK_FAILS_WITH(coh_mesh_require_closed(&m, NULL), COH_ERROR_BAD_INPUT);
  coh_mesh_free(&m);

  CHECK_OK(coh_mesh_read(write_cube_obj("flipped.obj", -1, 1), 1.0, &m));
  t = topology(&m);
  CHECK(t.inconsistent_edges == 4 && t.boundary_edges == 0 && !t.closed, "inconsistent %zu",
        t.inconsistent_edges);
  CHECK_FAILS_WITH(coh_mesh_require_closed(&m, "flipped"), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "4 inconsistently oriented edges") != NULL, "%s",
        coh_last_error());
  coh_mesh_free(&m);

  /* Three triangles on one edge. */
  const char *fan = write_text("fan.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\n"
                                          "f 1 2 3\nf 2 1 4\nf 1 2 5\n");
  CHECK_OK(coh_mesh_read(fan, 1.0, &m));
  t = topology(&m);
  CHECK(t.non_manifold_edges == 1 && t.boundary_edges == 6 && t.edge_count == 7 && !t.closed,
        "non-manifold %zu boundary %zu edges %zu", t.non_manifold_edges, t.boundary_edges,
        t.edge_count);
  CHECK(t.components == 1 && t.euler_characteristic == 1, "%s", "fan: one component, a disc");
  CHECK_FAILS_WITH(coh_mesh_require_closed(&m, "fan.obj"), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "1 non-manifold edges") != NULL, "%s", coh_last_error());
  coh_mesh_free(&m);
}

static void test_torus(void) {
  const char *path = write_torus_obj();
  /* 4x4 grid points on both layers; 8 + 8 + 12 + 4 quads. */
  check_closed_file(path, 32, 64, 0);
}

/* Meshes built in memory: degenerate triangles, components, bad indices. */
static void test_topology_in_memory(void) {
  float pos[8][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1},
                     {5, 0, 0}, {6, 0, 0}, {5, 1, 0}, {5, 0, 1}};
  unsigned tri[9][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, /* tetrahedron */
                        {4, 6, 5}, {4, 5, 7}, {4, 7, 6}, {5, 6, 7}, /* a second one */
                        {1, 1, 2}};                                 /* degenerate */
  coh_mesh m = {8, 9, &pos[0][0], NULL, &tri[0][0]};
  coh_mesh_topology t = topology(&m);
  CHECK(t.closed && t.components == 2 && t.degenerate_triangles == 1 && t.edge_count == 12,
        "closed %d components %zu degenerate %zu edges %zu", t.closed, t.components,
        t.degenerate_triangles, t.edge_count);
  CHECK(t.euler_characteristic == 4, "%ld", t.euler_characteristic);
  CHECK_OK(coh_mesh_require_closed(&m, "two tetrahedra"));

  tri[8][2] = 8; /* out of range */
  CHECK_FAILS_WITH(coh_mesh_topology_check(&m, &t), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_mesh_require_closed(&m, "bad"), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "mesh 'bad'") != NULL, "%s", coh_last_error());
  CHECK_FAILS_WITH(coh_mesh_write_ply(tmp_path("bad.ply"), &m), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_mesh_write_stl(tmp_path("bad.stl"), &m), COH_ERROR_BAD_INPUT);
  CHECK(!file_exists(tmp_path("bad.ply")) && !file_exists(tmp_path("bad.stl")), "%s",
        "a refused write leaves no file");

  coh_mesh empty = {0, 0, NULL, NULL, NULL};
  t = topology(&empty);
  CHECK(!t.closed && t.edge_count == 0 && t.components == 0, "%s", "an empty mesh is not closed");
  CHECK_FAILS_WITH(coh_mesh_require_closed(&empty, "empty"), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_mesh_topology_check(NULL, &t), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_mesh_topology_check(&m, NULL), COH_ERROR_INVALID_ARGUMENT);
}

static void test_ply_round_trip(void) {
  coh_mesh m;
  CHECK_OK(coh_mesh_read(tmp_path("cube.obj"), 1.0, &m));
  if (m.vertex_count != 8) return;
  m.colors = malloc(3 * m.vertex_count * sizeof(float));
  for (size_t v = 0; v < m.vertex_count; v++) {
    m.colors[3 * v] = m.positions[3 * v];
    m.colors[3 * v + 1] = 0.5f;
    m.colors[3 * v + 2] = (float)v / 7.0f;
  }
  const char *path = tmp_path("colour_cube.ply");
  CHECK_OK(coh_mesh_write_ply(path, &m));
  FILE *fp = fopen(path, "rb");
  char head[64] = {0};
  if (fp) {
    CHECK(fread(head, 1, 35, fp) == 35, "%s", "PLY header readable");
    fclose(fp);
  }
  CHECK(strncmp(head, "ply\nformat binary_little_endian 1.0\n", 35) == 0, "header '%s'", head);

  coh_mesh r;
  CHECK_OK(coh_mesh_read(path, 1.0, &r));
  CHECK(r.vertex_count == 8 && r.triangle_count == 12, "%zu %zu", r.vertex_count, r.triangle_count);
  CHECK(same_corners(&m, &r), "PLY corners differ");
  CHECK(r.colors != NULL, "PLY colours lost");
  if (r.colors && same_corners(&m, &r)) {
    float worst = 0;
    for (size_t i = 0; i < 3 * m.triangle_count; i++) {
      for (int c = 0; c < 3; c++) {
        float d = fabsf(m.colors[3 * m.triangles[i] + c] - r.colors[3 * r.triangles[i] + c]);
        worst = fmaxf(worst, d);
      }
    }
    CHECK(worst <= 0.5f / 255.0f + 1e-6f, "colour error %g", worst);
  }
  CHECK(topology(&r).closed, "%s", "PLY round trip stays closed");
  coh_mesh_free(&r);

  /* Without colours: no colour properties. */
  free(m.colors);
  m.colors = NULL;
  CHECK_OK(coh_mesh_write_ply(path, &m));
  CHECK(file_size(path) > 0, "%s", "PLY without colours written");
  CHECK_OK(coh_mesh_read(path, 1.0, &r));
  CHECK(r.colors == NULL && same_corners(&m, &r), "%s", "PLY without colours round trip");
  coh_mesh_free(&r);
  coh_mesh_free(&m);
}

static void stl_round_trip(const char *src, const char *name) {
  coh_mesh m, r;
  int st = coh_mesh_read(src, 1.0, &m);
  CHECK(st == COH_SUCCESS, "%s: %s", src, coh_last_error());
  if (st != COH_SUCCESS) return;
  const char *path = tmp_path(name);
  CHECK_OK(coh_mesh_write_stl(path, &m));
  CHECK(file_size(path) == 84 + 50 * (long)m.triangle_count, "STL size %ld", file_size(path));
  CHECK_OK(coh_mesh_read(path, 1.0, &r));
  CHECK(r.vertex_count == m.vertex_count && same_corners(&m, &r), "%s: STL round trip differs",
        src);
  coh_mesh_topology a = topology(&m), b = topology(&r);
  CHECK(a.closed == b.closed && a.euler_characteristic == b.euler_characteristic, "%s",
        "STL round trip keeps the topology");
  coh_mesh_free(&r);
  coh_mesh_free(&m);
}

/* Node transforms: one triangle instanced by a translated node and by a mirrored child node. */
static void test_node_transforms(void) {
  const char *gltf =
      "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
      "\"nodes\":[{\"translation\":[10,0,0],\"mesh\":0,\"children\":[1]},"
      "{\"scale\":[-1,1,1],\"mesh\":0}],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}],"
      "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
      "\"min\":[0,0,0],\"max\":[1,1,0]}],"
      "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36}],"
      "\"buffers\":[{\"byteLength\":36,\"uri\":\"data:application/octet-stream;base64,"
      "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA\"}]}";
  coh_mesh m;
  int st = coh_mesh_read(write_text("instanced.gltf", gltf), 1.0, &m);
  CHECK(st == COH_SUCCESS, "%s", coh_last_error());
  if (st != COH_SUCCESS) return;
  /* The copies share the corners on x = 10. */
  CHECK(m.triangle_count == 2 && m.vertex_count == 4, "%zu %zu", m.triangle_count, m.vertex_count);
  float xmin = INFINITY, xmax = -INFINITY;
  for (size_t v = 0; v < m.vertex_count; v++) {
    xmin = fminf(xmin, m.positions[3 * v]);
    xmax = fmaxf(xmax, m.positions[3 * v]);
  }
  CHECK(xmin == 9.0f && xmax == 11.0f, "x range %g..%g", xmin, xmax);
  /* Both copies still face +z: the mirrored one had its winding swapped. */
  for (size_t t = 0; t < m.triangle_count; t++) {
    const float *a = m.positions + 3 * m.triangles[3 * t];
    const float *b = m.positions + 3 * m.triangles[3 * t + 1];
    const float *c = m.positions + 3 * m.triangles[3 * t + 2];
    float nz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    CHECK(nz > 0, "triangle %zu faces -z", t);
  }
  coh_mesh_free(&m);
}

static void check_bad(const char *path, int expected) {
  coh_mesh m;
  m.positions = (float *)&m; /* must be reset even on failure */
  CHECK_FAILS_WITH(coh_mesh_read(path, 1.0, &m), expected);
  CHECK(strstr(coh_last_error(), path) != NULL, "message does not name the file: %s",
        coh_last_error());
  CHECK(m.positions == NULL && m.triangles == NULL && m.vertex_count == 0, "%s",
        "a failed read leaves an empty mesh");
  coh_mesh_free(&m);
}

static void test_malformed(void) {
  /* Assimp must not print: route stdout to a file while it parses bad input. */
  char capture[512];
  snprintf(capture, sizeof capture, "%s", tmp_path("stdout.txt"));
  fflush(stdout);
  int saved = dup(1);
  int fd = open(capture, O_WRONLY | O_CREAT | O_TRUNC, 0600);
  dup2(fd, 1);
  close(fd);

  check_bad(write_text("empty.obj", ""), COH_ERROR_BAD_INPUT);
  check_bad(write_text("empty.stl", ""), COH_ERROR_BAD_INPUT);
  check_bad(write_text("garbage.obj", "this is not\x01\x02 a mesh at all {}[]\n"),
            COH_ERROR_BAD_INPUT);
  check_bad(write_text("garbage.ply", "ply\nformat nonsense\nend_header\n\x7f\x7f"),
            COH_ERROR_BAD_INPUT);
  check_bad(write_text("garbage.off", "OFF\n3 1 0\n0 0 0\n"), COH_ERROR_BAD_INPUT);
  /* Face indices past the vertex count or negative: Assimp clamps them to valid ones. */
  const char *tetra = "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n";
  char text[256];
  snprintf(text, sizeof text, "%s3 1 2 4\n", tetra);
  check_bad(write_text("index_past_end.off", text), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "face 3 uses vertex index 4, outside 0..3"), "message: %s",
        coh_last_error());
  snprintf(text, sizeof text, "%s3 1 2 -3\n", tetra);
  check_bad(write_text("negative_index.off", text), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "vertex index -3"), "message: %s", coh_last_error());
  snprintf(text, sizeof text, "OFF 4 4 6\n%s3 1 2 3 255 0 0 # a colour\n",
           strchr(strchr(tetra, '\n') + 1, '\n') + 1); /* the counts on the header line */
  coh_mesh good;
  CHECK_OK(coh_mesh_read(write_text("counts_on_header.off", text), 1.0, &good));
  CHECK(good.triangle_count == 4, "%zu triangles", good.triangle_count);
  coh_mesh_free(&good);
  /* A malformed ASCII STL facet is left out: Assimp 5.2.4 leaks the partial mesh when it throws
   * there, which would fail valgrind and LeakSanitizer runs of this test. */
  check_bad(write_text("no_facets.stl", "solid x\nendsolid x\n"), COH_ERROR_BAD_INPUT);
  unsigned char stl[104] = {'b', 'i', 'n'};
  stl[80] = 10; /* says 10 facets; none follow */
  check_bad(write_bytes("truncated.stl", stl, sizeof stl), COH_ERROR_BAD_INPUT);
  check_bad(write_text("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), COH_ERROR_BAD_INPUT);
  check_bad(write_text("lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n"),
            COH_ERROR_BAD_INPUT);
  check_bad(write_text("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), COH_ERROR_BAD_INPUT);
  check_bad(write_text("inf.obj", "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), COH_ERROR_BAD_INPUT);
  check_bad(tmp_path("missing.obj"), COH_ERROR_IO);
  check_bad(tmp_dir, COH_ERROR_IO);

  fflush(stdout);
  dup2(saved, 1);
  close(saved);
  CHECK(file_size(capture) == 0, "Assimp wrote %ld bytes to stdout", file_size(capture));

  /* Finite in the file, infinite in millimetres. */
  const char *big = write_text("big.obj", "v 1e38 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  coh_mesh m;
  CHECK_OK(coh_mesh_read(big, 1.0, &m));
  coh_mesh_free(&m);
  CHECK_FAILS_WITH(coh_mesh_read(big, 1000.0, &m), COH_ERROR_BAD_INPUT);
  CHECK_FAILS_WITH(coh_mesh_read(big, 0.0, &m), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_mesh_read(big, NAN, &m), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_mesh_read(NULL, 1.0, &m), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_mesh_read(big, 1.0, NULL), COH_ERROR_INVALID_ARGUMENT);
}

static void test_write_errors(void) {
  coh_mesh m;
  CHECK_OK(coh_mesh_read(tmp_path("cube.obj"), 1.0, &m));
  CHECK_FAILS_WITH(coh_mesh_write_ply(tmp_path("no/such/dir/x.ply"), &m), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_mesh_write_stl(tmp_path("no/such/dir/x.stl"), &m), COH_ERROR_IO);
  CHECK_FAILS_WITH(coh_mesh_write_stl(NULL, &m), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_mesh_write_ply(tmp_path("x.ply"), NULL), COH_ERROR_INVALID_ARGUMENT);
  coh_mesh_free(&m);
}

/* ---- concurrent reads ---------------------------------------------------------------------- */

/* Assimp's error text is process-wide; coh_mesh_read serialises the import and its copy. Threads
 * reading different bad files many times must each get their own file's message. */
typedef struct reader_job {
  char path[512];
  const char *expect; /* part of the message for this file (Assimp's, or the header check's) */
  int rounds, wrong;
  char last[1024];
} reader_job;

static void *read_bad_repeatedly(void *arg) {
  reader_job *job = arg;
  for (int i = 0; i < job->rounds; i++) {
    coh_mesh m;
    coh_status st = coh_mesh_read(job->path, 1.0, &m);
    const char *err = coh_last_error(); /* thread-local */
    if (st != COH_ERROR_BAD_INPUT || !strstr(err, job->path) || !strstr(err, job->expect)) {
      job->wrong++;
      snprintf(job->last, sizeof job->last, "%s", err);
    }
    coh_mesh_free(&m);
  }
  return NULL;
}

static void test_concurrent_reads(void) {
  reader_job jobs[3] = {{"", "No suitable reader", 150, 0, ""},
                        {"", "unknown format", 150, 0, ""},
                        {"", "Validation failed", 150, 0, ""}};
  snprintf(jobs[0].path, sizeof jobs[0].path, "%s", write_text("nothing.qqq", "no mesh here\n"));
  snprintf(jobs[1].path, sizeof jobs[1].path, "%s",
           write_text("bad_header.ply", "ply\nformat nonsense\nend_header\n\x7f\x7f"));
  snprintf(jobs[2].path, sizeof jobs[2].path, "%s",
           write_text("no_faces.off", "OFF\n3 1 0\n0 0 0\n"));
  pthread_t threads[3];
  int started = 0;
  for (int i = 0; i < 3; i++)
    started += pthread_create(&threads[i], NULL, read_bad_repeatedly, &jobs[i]) == 0;
  CHECK(started == 3, "%d threads started", started);
  for (int i = 0; i < started; i++)
    pthread_join(threads[i], NULL);
  for (int i = 0; i < 3; i++)
    CHECK(jobs[i].wrong == 0, "%s: %d of %d messages wrong, e.g. '%s'", jobs[i].path, jobs[i].wrong,
          jobs[i].rounds, jobs[i].last);
}

/* ---- a write that fails midway --------------------------------------------------------------- */

/* With the file size limit lowered, fwrite fails with EFBIG part way through the PLY; the error is
 * sticky in the FILE and reported at commit with a real reason, and nothing is left behind. */
static void test_write_fails_midway(void) {
  struct rlimit old;
  if (getrlimit(RLIMIT_FSIZE, &old) != 0 ||
      (old.rlim_cur != RLIM_INFINITY && old.rlim_cur < 65536)) {
    printf("test_mesh: file size limit unavailable, midway write failure skipped\n");
    return;
  }
  enum { N = 3000 };
  float *pos = calloc(3 * N, sizeof(float));
  unsigned *tri = calloc(3 * N, sizeof(unsigned));
  if (!pos || !tri) {
    free(pos);
    free(tri);
    CHECK(0, "out of memory");
    return;
  }
  for (unsigned i = 0; i < N; i++) {
    pos[3 * i] = (float)i, pos[3 * i + 1] = (float)(i % 7), pos[3 * i + 2] = (float)(i % 13);
    tri[3 * i] = i, tri[3 * i + 1] = (i + 1) % N, tri[3 * i + 2] = (i + 2) % N;
  }
  coh_mesh m = {N, N, pos, NULL, tri}; /* about 75 kB as PLY */
  char target[512];
  snprintf(target, sizeof target, "%s", tmp_path("too_big.ply"));
  struct rlimit low = old;
  low.rlim_cur = 16384;
  void (*was)(int) = signal(SIGXFSZ, SIG_IGN);
  coh_status st = COH_SUCCESS;
  if (setrlimit(RLIMIT_FSIZE, &low) == 0) {
    st = coh_mesh_write_ply(target, &m);
    setrlimit(RLIMIT_FSIZE, &old);
  }
  signal(SIGXFSZ, was);
  CHECK(st == COH_ERROR_IO, "%s: %s", coh_status_name(st), coh_last_error());
  CHECK(strstr(coh_last_error(), target) != NULL &&
            (strstr(coh_last_error(), strerror(EFBIG)) != NULL ||
             strstr(coh_last_error(), "an earlier write") != NULL),
        "no sensible reason: %s", coh_last_error());
  CHECK(!file_exists(target), "a failed write left %s", target);
  int leftovers = 0;
  DIR *d = opendir(tmp_dir);
  for (struct dirent *e; d && (e = readdir(d));)
    leftovers += strstr(e->d_name, ".too_big.") == e->d_name;
  if (d) closedir(d);
  CHECK(leftovers == 0, "%d temporaries left", leftovers);
  free(pos);
  free(tri);
}

static void test_committed(const char *dir) {
  char path[1024];
  snprintf(path, sizeof path, "%s/cube.obj", dir);
  check_closed_file(path, 8, 12, 2);
  snprintf(path, sizeof path, "%s/tetra.off", dir);
  check_closed_file(path, 4, 4, 2);
  snprintf(path, sizeof path, "%s/open_box.obj", dir);
  coh_mesh m;
  CHECK_OK(coh_mesh_read(path, 1.0, &m));
  coh_mesh_topology t = topology(&m);
  CHECK(t.boundary_edges == 4 && !t.closed, "%s: %zu boundary edges", path, t.boundary_edges);
  coh_mesh_free(&m);
}

static void test_shared(const char *dir) {
  char path[1024];
  snprintf(path, sizeof path, "%s/eight.off", dir);
  if (!file_exists(path)) {
    printf("test_mesh: %s absent, genus-2 check skipped\n", path);
    return;
  }
  check_closed_file(path, 0, 0, -2);
  stl_round_trip(path, "eight.stl");
}

int main(int argc, char **argv) {
  snprintf(tmp_dir, sizeof tmp_dir, "%s/coh_mesh_XXXXXX",
           getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  if (!mkdtemp(tmp_dir)) {
    perror("mkdtemp");
    return 1;
  }
  test_cube_formats();
  test_open_and_non_manifold();
  test_torus();
  test_topology_in_memory();
  test_ply_round_trip();
  stl_round_trip(tmp_path("cube.obj"), "cube.stl");
  stl_round_trip(tmp_path("torus_soup.obj"), "torus.stl");
  test_node_transforms();
  test_malformed();
  test_write_errors();
  test_concurrent_reads();
  test_write_fails_midway();
  if (argc > 1) test_committed(argv[1]);
  if (argc > 2) test_shared(argv[2]);

  /* Leaves the folder for inspection when something failed. */
  if (!check_failed) {
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp_dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", tmp_dir);
  }
  return check_finish("test_mesh");
}
