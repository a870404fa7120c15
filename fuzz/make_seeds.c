/* Seeds for the fuzz targets, written by the engine's own writers (nothing downloaded):
 *   make_seeds OUT_DIR MESH_DIR
 * writes OUT_DIR/TARGET/NAME for each target of fuzz/meson.build. MESH_DIR holds the test meshes
 * (tests/data/meshes), which seed the mesh target as they are and through the PLY/STL writers.
 * Targets whose first byte picks a variant (image: the conversion, mesh: the format) get it
 * prepended; the checksummed formats (cands, checkpoint) lose their last 8 bytes, which the
 * harness appends again. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "coh/coh.h"
#include "fuzz_problem.h"

static const char *out_dir;

static void die(const char *what) {
  fprintf(stderr, "make_seeds: %s: %s\n", what, coh_last_error());
  exit(1);
}

static void check(coh_status st, const char *what) {
  if (st != COH_SUCCESS) die(what);
}

static const char *path_of(const char *target, const char *name) {
  static char path[4096];
  snprintf(path, sizeof path, "%s/%s", out_dir, target);
  if (mkdir(path, 0755) != 0 && errno != EEXIST) die(path);
  snprintf(path, sizeof path, "%s/%s/%s", out_dir, target, name);
  return path;
}

static unsigned char *slurp(const char *path, size_t *size) {
  FILE *fp = fopen(path, "rb");
  if (!fp) die(path);
  fseek(fp, 0, SEEK_END);
  const long n = ftell(fp);
  rewind(fp);
  unsigned char *data = malloc((size_t)n + 1);
  if (!data || fread(data, 1, (size_t)n, fp) != (size_t)n) die(path);
  fclose(fp);
  *size = (size_t)n;
  return data;
}

/* Rewrites the file at path as: an optional selector byte, then its bytes less `drop` at the
 * end. */
static void reshape(const char *path, int selector, size_t drop) {
  size_t size;
  unsigned char *data = slurp(path, &size);
  FILE *fp = fopen(path, "wb");
  if (!fp || size < drop) die(path);
  if (selector >= 0) fputc(selector, fp);
  fwrite(data, 1, size - drop, fp);
  if (fclose(fp) != 0) die(path);
  free(data);
}

static void npy_seeds(void) {
  float v[2 * 3 * 4 * 3];
  for (int i = 0; i < 72; i++)
    v[i] = 0.125f * (float)i - 2.0f;
  coh_array a2 = {COH_DTYPE_F32, 2, {3, 4}, v};
  coh_array a3 = {COH_DTYPE_F32, 3, {2, 3, 4}, v};
  coh_array a4 = {COH_DTYPE_F32, 4, {2, 3, 4, 3}, v};
  check(coh_npy_write(path_of("npy", "matrix.npy"), &a2), "npy");
  check(coh_npy_write(path_of("npy", "volume.npy"), &a3), "npy");
  check(coh_npy_write(path_of("npy", "rgb_volume.npy"), &a4), "npy");
}

static void image_seeds(void) {
  static const char *const names[] = {"small.png", "small.exr", "small.tif", "small.jpg"};
  coh_image img;
  check(coh_image_alloc(&img, 7, 5, 3), "image");
  for (int i = 0; i < 7 * 5 * 3; i++)
    img.pixels[i] = (float)(i % 11) / 10.0f;
  for (int k = 0; k < 4; k++) {
    const char *path = path_of("image", names[k]);
    check(coh_image_write(path, &img, 0), path);
    reshape(path, k, 0);
  }
  coh_image_free(&img);
}

static void mesh_seeds(const char *mesh_dir) {
  static const char *const inputs[] = {"cube.obj", "tetra.off"};
  static const int formats[] = {0, 1}; /* fuzz_mesh.c: 0 obj, 1 off, 2 ply, 3 stl */
  for (int i = 0; i < 2; i++) {
    char in[4096];
    snprintf(in, sizeof in, "%s/%s", mesh_dir, inputs[i]);
    coh_mesh m;
    check(coh_mesh_read(in, 1.0, &m), in);
    size_t size;
    unsigned char *data = slurp(in, &size);
    FILE *fp = fopen(path_of("mesh", inputs[i]), "wb");
    if (!fp) die("mesh");
    fputc(formats[i], fp);
    fwrite(data, 1, size, fp);
    fclose(fp);
    free(data);
    char name[64];
    snprintf(name, sizeof name, "%s.ply", inputs[i]);
    check(coh_mesh_write_ply(path_of("mesh", name), &m), "ply");
    reshape(path_of("mesh", name), 2, 0);
    snprintf(name, sizeof name, "%s.stl", inputs[i]);
    check(coh_mesh_write_stl(path_of("mesh", name), &m), "stl");
    reshape(path_of("mesh", name), 3, 0);
    coh_mesh_free(&m);
  }
}

/* Two cubes side by side, as a polygrid of resolution 2 with its surface mesh. */
static void pg_seeds(void) {
  const int ijk[6] = {0, 0, 0, 1, 0, 0};
  coh_polycube pc;
  coh_polygrid g;
  coh_mesh m;
  const double origin[3] = {0, 0, 0};
  check(coh_polycube_from_list(ijk, 2, 1.0, origin, &pc), "polycube");
  check(coh_polycube_surface(&pc, &m), "polycube surface");
  check(coh_polygrid_from_polycube(&pc, 2, &g), "polygrid");
  check(coh_polygrid_save(path_of("pg", "two_cubes.pg"), &g, &m), "pg");
  check(coh_polygrid_save(path_of("pg", "two_cubes_no_mesh.pg"), &g, NULL), "pg");
  coh_polygrid_free(&g);
  coh_mesh_free(&m);
  coh_polycube_free(&pc);
}

static void cands_seeds(void) {
  coh_image img;
  check(coh_solid_example_exemplar(COH_SOLID_MIN_EXEMPLAR, COH_SOLID_MIN_EXEMPLAR, 1, 7, &img),
        "exemplar");
  coh_solid_exemplars ex = {{&img, NULL, NULL}, 0};
  coh_solid_precompute_params p;
  coh_solid_precompute_defaults(&p);
  p.levels = 2; /* small: the fuzzer mutates every byte */
  p.k3 = 2;
  p.k2 = 1;
  p.keep = 8;
  p.strip_s = 4;
  coh_solid_cands *c = NULL;
  check(coh_solid_precompute(&ex, &p, &c), "precompute");
  const char *path = path_of("cands", "grey_32.cands");
  check(coh_solid_cands_save(c, path), "cands");
  reshape(path, -1, 8);
  coh_solid_cands_destroy(&c);
  coh_image_free(&img);
}

static void manifest_seeds(void) {
  enum { NX = 6, NY = 5, M = 2 }; /* fuzz_manifest.c's maps */
  static float light[M * NX * NY], radiance[M * NX * NY], mask[M * NX * NY];
  for (int q = 0; q < M * NX * NY; q++) {
    light[q] = 1.0f;
    radiance[q] = 0.5f;
    mask[q] = 1.0f;
  }
  coh_inverse_measurements ms = {M, 1, NX, NY, COH_DIFFUSION_FRONT, light, radiance, mask};
  path_of("manifest", "x"); /* the folder */
  char dir[4096];
  snprintf(dir, sizeof dir, "%s/manifest", out_dir);
  check(coh_inverse_manifest_write(dir, &ms, 0), "manifest");
  for (int k = 0; k < M; k++) /* the maps live in the harness's own folder */
    for (int t = 0; t < 3; t++) {
      static const char *const kinds[] = {"light", "radiance", "mask"};
      char map[4200];
      snprintf(map, sizeof map, "%s/%s_%03d.npy", dir, kinds[t], k);
      remove(map);
    }
}

static void checkpoint_seeds(void) {
  coh_ctx *ctx = NULL;
  check(coh_ctx_create(&ctx, "cpu-ref"), "cpu-ref context");
  for (int stages = 1; stages <= 2; stages++) {
    coh_inverse_problem *p = NULL;
    check(fuzz_problem_create(ctx, &p), "problem");
    const char *path = path_of("checkpoint", stages == 1 ? "homogeneous.ckpt" : "full.ckpt");
    coh_inverse_acquire_options o = fuzz_acquire_options(path, 0);
    if (stages == 1) o.max_iterations = 0; /* stops after the homogeneous fit */
    double x[2 * FUZZ_NX * FUZZ_NY * FUZZ_NZ];
    coh_inverse_report rep;
    check(coh_inverse_acquire(p, &o, x, &rep), "acquire");
    reshape(path, -1, 8);
    coh_inverse_problem_destroy(&p);
  }
  coh_ctx_destroy(&ctx);
}

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: make_seeds OUT_DIR MESH_DIR\n");
    return 2;
  }
  out_dir = argv[1];
  if (mkdir(out_dir, 0755) != 0 && errno != EEXIST) die(out_dir);
  npy_seeds();
  image_seeds();
  mesh_seeds(argv[2]);
  pg_seeds();
  cands_seeds();
  manifest_seeds();
  checkpoint_seeds();
  return 0;
}
