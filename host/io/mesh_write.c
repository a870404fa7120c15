/* Mesh output: binary little-endian PLY (with per-vertex colours when the mesh has them) and
 * binary STL. Bytes are assembled explicitly so the files are little-endian on any host, and
 * every write goes through a temporary file that is renamed into place only when complete. */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../core/error.h"
#include "atomic_file.h"
#include "coh/mesh.h"

static void put_u16(unsigned char *p, uint16_t v) {
  p[0] = (unsigned char)(v & 0xff);
  p[1] = (unsigned char)(v >> 8);
}

static void put_u32(unsigned char *p, uint32_t v) {
  for (int i = 0; i < 4; i++)
    p[i] = (unsigned char)(v >> (8 * i));
}

static void put_f32(unsigned char *p, float f) {
  uint32_t bits;
  memcpy(&bits, &f, sizeof bits);
  put_u32(p, bits);
}

static unsigned char color_byte(float c) {
  if (!(c > 0.0f)) return 0; /* also NaN */
  if (c >= 1.0f) return 255;
  return (unsigned char)lrintf(c * 255.0f);
}

/* Refuses meshes the formats cannot hold or that would produce a broken file. */
static coh_status check_writable(const char *path, const coh_mesh *mesh, size_t max_vertices,
                                 const char *format) {
  if (!path || !mesh) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing a mesh: NULL argument");
  if (mesh->vertex_count > max_vertices || mesh->triangle_count > UINT32_MAX) {
    return coh_fail(COH_ERROR_UNSUPPORTED, "writing '%s': the mesh is too large for %s", path,
                    format);
  }
  if ((mesh->triangle_count && !mesh->triangles) || (mesh->vertex_count && !mesh->positions)) {
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "writing '%s': mesh arrays are NULL", path);
  }
  for (size_t i = 0; i < 3 * mesh->triangle_count; i++) {
    if (mesh->triangles[i] >= mesh->vertex_count) {
      return coh_fail(COH_ERROR_BAD_INPUT, "writing '%s': triangle %zu uses vertex %u of %zu", path,
                      i / 3, mesh->triangles[i], mesh->vertex_count);
    }
  }
  return COH_SUCCESS;
}

/* fwrite errors are sticky in the FILE; coh_atomic_commit checks ferror once at the end. */
static void write_ply_body(FILE *fp, const coh_mesh *mesh) {
  unsigned char rec[15];
  size_t vsize = mesh->colors ? 15 : 12;
  for (size_t v = 0; v < mesh->vertex_count; v++) {
    for (int i = 0; i < 3; i++)
      put_f32(rec + 4 * i, mesh->positions[3 * v + i]);
    if (mesh->colors) {
      for (int i = 0; i < 3; i++)
        rec[12 + i] = color_byte(mesh->colors[3 * v + i]);
    }
    fwrite(rec, 1, vsize, fp);
  }
  unsigned char face[13];
  face[0] = 3;
  for (size_t t = 0; t < mesh->triangle_count; t++) {
    for (int k = 0; k < 3; k++)
      put_u32(face + 1 + 4 * k, mesh->triangles[3 * t + k]);
    fwrite(face, 1, sizeof face, fp);
  }
}

coh_status coh_mesh_write_ply(const char *path, const coh_mesh *mesh) {
  /* vertex_indices are PLY "int", so indices must stay below 2^31. */
  coh_status st = check_writable(path, mesh, (size_t)INT32_MAX, "PLY");
  if (st != COH_SUCCESS) return st;
  coh_atomic_file f;
  COH_TRY(st, coh_atomic_open(&f, path));
  fprintf(f.fp,
          "ply\nformat binary_little_endian 1.0\ncomment written by Coherence\n"
          "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n",
          mesh->vertex_count);
  if (mesh->colors) {
    fputs("property uchar red\nproperty uchar green\nproperty uchar blue\n", f.fp);
  }
  fprintf(f.fp, "element face %zu\nproperty list uchar int vertex_indices\nend_header\n",
          mesh->triangle_count);
  write_ply_body(f.fp, mesh);
  st = coh_atomic_commit(&f);
cleanup:
  return st;
}

static void facet_normal(const float *a, const float *b, const float *c, float n[3]) {
  double u[3], w[3];
  for (int i = 0; i < 3; i++) {
    u[i] = (double)b[i] - a[i];
    w[i] = (double)c[i] - a[i];
  }
  double x = u[1] * w[2] - u[2] * w[1];
  double y = u[2] * w[0] - u[0] * w[2];
  double z = u[0] * w[1] - u[1] * w[0];
  double len = sqrt(x * x + y * y + z * z);
  if (!(len > 0.0) || !isfinite(len)) len = INFINITY; /* degenerate: a zero normal */
  n[0] = (float)(x / len);
  n[1] = (float)(y / len);
  n[2] = (float)(z / len);
}

coh_status coh_mesh_write_stl(const char *path, const coh_mesh *mesh) {
  coh_status st = check_writable(path, mesh, SIZE_MAX, "STL");
  if (st != COH_SUCCESS) return st;
  coh_atomic_file f;
  COH_TRY(st, coh_atomic_open(&f, path));
  /* The 80-byte header must not begin with "solid", or readers take the file for ASCII STL. */
  unsigned char header[84] = {0};
  const char *title = "binary STL written by Coherence";
  memcpy(header, title, strlen(title));
  put_u32(header + 80, (uint32_t)mesh->triangle_count);
  fwrite(header, 1, sizeof header, f.fp);
  unsigned char rec[50];
  for (size_t t = 0; t < mesh->triangle_count; t++) {
    const float *p[3];
    for (int k = 0; k < 3; k++)
      p[k] = mesh->positions + 3 * (size_t)mesh->triangles[3 * t + k];
    float n[3];
    facet_normal(p[0], p[1], p[2], n);
    for (int i = 0; i < 3; i++)
      put_f32(rec + 4 * i, n[i]);
    for (int k = 0; k < 3; k++) {
      for (int i = 0; i < 3; i++)
        put_f32(rec + 12 + 12 * k + 4 * i, p[k][i]);
    }
    put_u16(rec + 48, 0); /* attribute byte count */
    fwrite(rec, 1, sizeof rec, f.fp);
  }
  st = coh_atomic_commit(&f);
cleanup:
  return st;
}
