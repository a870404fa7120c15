/* What numpy's layouts cost to read: a float32 volume N^3 read with coh_npy_read_as(F32) from C
 * order, Fortran order, big-endian and float64 files, and an M x K float32 matrix streamed by the
 * Nyström row reader from C and Fortran order in blocks of 64 and 512 rows. Files are written
 * here (byte by byte for Fortran order) in a temporary folder, read twice (the second, with the
 * page cache warm, is reported) and removed. One JSON object per line.
 * usage: bench_npy [N [M K]] (default 256, 8192 1024) */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "coh/npy.h"
#include "coh/nystrom.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* A v1.0 file: the header (padded to 64 bytes) then the payload as given. */
static int write_file(const char *path, const char *descr, int fortran, int ndim,
                      const size_t *shape, const void *data, size_t bytes) {
  char dict[256];
  int n = snprintf(dict, sizeof dict, "{'descr': '%s', 'fortran_order': %s, 'shape': (", descr,
                   fortran ? "True" : "False");
  for (int k = 0; k < ndim; k++)
    n += snprintf(dict + n, sizeof dict - (size_t)n, "%zu, ", shape[k]);
  n += snprintf(dict + n, sizeof dict - (size_t)n, "), }");
  const size_t total = (10 + (size_t)n + 1 + 63) / 64 * 64, hlen = total - 10;
  FILE *fp = fopen(path, "wb");
  if (!fp) return 0;
  unsigned char pre[10] = {0x93,
                           'N',
                           'U',
                           'M',
                           'P',
                           'Y',
                           1,
                           0,
                           (unsigned char)(hlen & 0xff),
                           (unsigned char)(hlen >> 8)};
  fwrite(pre, 1, 10, fp);
  fwrite(dict, 1, (size_t)n, fp);
  for (size_t i = (size_t)n; i + 1 < hlen; i++)
    fputc(' ', fp);
  fputc('\n', fp);
  const int ok = fwrite(data, 1, bytes, fp) == bytes;
  return fclose(fp) == 0 && ok;
}

/* The C-order array v of the given shape with its axes' storage order reversed. */
static float *fortran_copy(const float *v, int ndim, const size_t *shape, size_t count) {
  float *f = malloc(count * sizeof *f);
  for (size_t i = 0; f && i < count; i++) {
    size_t rest = i, pos = 0, stride = 1, idx[3];
    for (int k = ndim - 1; k >= 0; k--) {
      idx[k] = rest % shape[k];
      rest /= shape[k];
    }
    for (int k = 0; k < ndim; k++) {
      pos += idx[k] * stride;
      stride *= shape[k];
    }
    f[pos] = v[i];
  }
  return f;
}

static void swap4(float *v, size_t n) {
  for (size_t i = 0; i < n; i++) {
    uint32_t u;
    memcpy(&u, &v[i], 4);
    u = __builtin_bswap32(u);
    memcpy(&v[i], &u, 4);
  }
}

static double time_read(const char *path) {
  double best = 0;
  for (int rep = 0; rep < 2; rep++) {
    coh_array a;
    const double t0 = now();
    if (coh_npy_read_as(path, COH_DTYPE_F32, &a) != COH_SUCCESS) return -1;
    best = now() - t0;
    coh_array_free(&a);
  }
  return best;
}

static double time_stream(const char *path, int block) {
  double best = 0;
  for (int rep = 0; rep < 2; rep++) {
    coh_nystrom_npy_reader *r = NULL;
    if (coh_nystrom_npy_open(path, &r) != COH_SUCCESS) return -1;
    int rows, cols, ch;
    coh_nystrom_npy_shape(r, &rows, &cols, &ch);
    float *buf = malloc(sizeof(float) * (size_t)block * (size_t)cols * (size_t)ch);
    const double t0 = now();
    for (int r0 = 0; buf && r0 < rows; r0 += block)
      if (coh_nystrom_npy_read_rows(r, r0, r0 + block > rows ? rows - r0 : block, buf)) break;
    best = now() - t0;
    free(buf);
    coh_nystrom_npy_close(&r);
  }
  return best;
}

int main(int argc, char **argv) {
  const size_t n = argc > 1 ? (size_t)atol(argv[1]) : 256;
  const size_t m = argc > 3 ? (size_t)atol(argv[2]) : 8192,
               k = argc > 3 ? (size_t)atol(argv[3]) : 1024;
  char dir[] = "/tmp/coh-bench-npy-XXXXXX", path[4][128];
  if (!mkdtemp(dir)) return 1;
  const char *kinds[4] = {"c_f32", "fortran_f32", "big_f32", "c_f64"};
  for (int i = 0; i < 4; i++)
    snprintf(path[i], sizeof path[i], "%s/%s.npy", dir, kinds[i]);

  const size_t vshape[3] = {n, n, n}, count = n * n * n;
  float *v = malloc(count * sizeof *v);
  double *v64 = malloc(count * sizeof *v64);
  if (!v || !v64) return 1;
  for (size_t i = 0; i < count; i++)
    v64[i] = v[i] = (float)((i * 2654435761u) % 1000003) * 1e-6f;
  float *f = fortran_copy(v, 3, vshape, count);
  int ok = f && write_file(path[0], "<f4", 0, 3, vshape, v, count * 4) &&
           write_file(path[1], "<f4", 1, 3, vshape, f, count * 4) &&
           write_file(path[3], "<f8", 0, 3, vshape, v64, count * 8);
  swap4(v, count);
  ok = ok && write_file(path[2], ">f4", 0, 3, vshape, v, count * 4);
  free(f);
  free(v);
  free(v64);
  for (int i = 0; ok && i < 4; i++)
    printf("{\"bench\": \"npy_read_as_f32\", \"shape\": [%zu, %zu, %zu], \"file\": \"%s\", "
           "\"seconds\": %.4f}\n",
           n, n, n, kinds[i], time_read(path[i]));
  for (int i = 0; i < 4; i++)
    unlink(path[i]);

  const size_t mshape[2] = {m, k};
  float *a = malloc(m * k * sizeof *a);
  for (size_t i = 0; a && i < m * k; i++)
    a[i] = (float)i;
  float *af = a ? fortran_copy(a, 2, mshape, m * k) : NULL;
  ok = af && write_file(path[0], "<f4", 0, 2, mshape, a, m * k * 4) &&
       write_file(path[1], "<f4", 1, 2, mshape, af, m * k * 4);
  free(a);
  free(af);
  const int blocks[2] = {64, 512};
  for (int i = 0; ok && i < 2; i++)
    for (int b = 0; b < 2; b++)
      printf("{\"bench\": \"npy_stream_rows\", \"shape\": [%zu, %zu], \"file\": \"%s\", "
             "\"block_rows\": %d, \"seconds\": %.4f}\n",
             m, k, kinds[i], blocks[b], time_stream(path[i], blocks[b]));
  unlink(path[0]);
  unlink(path[1]);
  rmdir(dir);
  return ok ? 0 : 1;
}
