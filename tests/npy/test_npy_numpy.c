/* Cross-check against real NumPy: numpy.load reads what coh_npy_write wrote (values, dtype, shape
 * and, with numpy >= 1.24's header layout, identical bytes to numpy.save), and coh_npy_read reads
 * what numpy wrote: every dtype x C/Fortran order x byte order x version 1-3, natively, as
 * float32/float64/int32 (against numpy's own astype) and through the row streamer; also the
 * sampled columns T[:, idx] and a transpose as users save them.
 * Usage: test_npy_numpy [python]; exits 77 (skipped) when no python with numpy is found. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "coh/npy.h"
#include "coh/nystrom.h"
#include "npy_files.h"

typedef struct npy_case {
  const char *tag;
  coh_dtype dtype;
  int ndim;
  size_t shape[4];
} npy_case;

static const npy_case cases[] = {
    {"f4_r0", COH_DTYPE_F32, 0, {0}},          {"f4_r1", COH_DTYPE_F32, 1, {5}},
    {"f4_r3", COH_DTYPE_F32, 3, {7, 9, 11}},   {"f4_r4", COH_DTYPE_F32, 4, {2, 3, 4, 5}},
    {"f4_z", COH_DTYPE_F32, 2, {0, 3}},        {"f8_r0", COH_DTYPE_F64, 0, {0}},
    {"f8_r1", COH_DTYPE_F64, 1, {5}},          {"f8_r3", COH_DTYPE_F64, 3, {7, 9, 11}},
    {"f8_r4", COH_DTYPE_F64, 4, {2, 3, 4, 5}}, {"u1_r0", COH_DTYPE_U8, 0, {0}},
    {"u1_r1", COH_DTYPE_U8, 1, {300}},         {"u1_r3", COH_DTYPE_U8, 3, {7, 9, 11}},
    {"u1_r4", COH_DTYPE_U8, 4, {2, 3, 4, 5}},  {"i4_r0", COH_DTYPE_I32, 0, {0}},
    {"i4_r1", COH_DTYPE_I32, 1, {5}},          {"i4_r3", COH_DTYPE_I32, 3, {7, 9, 11}},
    {"i4_r4", COH_DTYPE_I32, 4, {2, 3, 4, 5}}, {"i4_big", COH_DTYPE_I32, 2, {1000, 123}},
};
#define NCASES (sizeof cases / sizeof cases[0])

/* The same value formulas as make() in the Python script below. */
static void fill(coh_array *a) {
  size_t n = coh_array_count(a);
  for (size_t i = 0; i < n; i++) {
    switch (a->dtype) {
    case COH_DTYPE_F32: ((float *)a->data)[i] = (float)i * 0.25f - 7.0f; break;
    case COH_DTYPE_F64: ((double *)a->data)[i] = (double)i * 0.1 - 3.0; break;
    case COH_DTYPE_U8: ((unsigned char *)a->data)[i] = (unsigned char)(i % 251); break;
    case COH_DTYPE_I32: ((int32_t *)a->data)[i] = (int32_t)i * 7919 - 100000; break;
    default: break; /* the cases above use these four */
    }
  }
}

static const char *script =
    "import os, sys\n"
    "import numpy as np\n"
    "fmt = np.lib.format\n"
    "d = sys.argv[1]\n"
    "def make(dt, shape):\n"
    "    i = np.arange(int(np.prod(shape, dtype=np.int64)), dtype=np.int64)\n"
    "    if dt == 'f4': v = i.astype(np.float32) * np.float32(0.25) - np.float32(7)\n"
    "    elif dt == 'f8': v = i.astype(np.float64) * 0.1 - 3.0\n"
    "    elif dt == 'u1': v = (i % 251).astype(np.uint8)\n"
    "    else: v = (i * 7919 - 100000).astype(np.int32)\n"
    "    return v.reshape(shape)\n"
    "exact = hasattr(fmt, 'GROWTH_AXIS_MAX_DIGITS')  # numpy >= 1.24 header padding\n"
    "bad = 0\n"
    "for line in open(os.path.join(d, 'cases.txt')):\n"
    "    tag, dt, *dims = line.split()\n"
    "    shape = tuple(int(x) for x in dims)\n"
    "    want = make(dt, shape)\n"
    "    got = np.load(os.path.join(d, 'c_' + tag + '.npy'))\n"
    "    if got.dtype != want.dtype or got.shape != want.shape or not np.array_equal(got, want):\n"
    "        print('numpy reads c_%s.npy wrongly: %s %s' % (tag, got.dtype, got.shape)); bad = 1\n"
    "    np.save(os.path.join(d, 'py_' + tag + '.npy'), want)\n"
    "    if exact:\n"
    "        a = open(os.path.join(d, 'c_' + tag + '.npy'), 'rb').read()\n"
    "        b = open(os.path.join(d, 'py_' + tag + '.npy'), 'rb').read()\n"
    "        if a != b: print('c_%s.npy differs from numpy.save bytes' % tag); bad = 1\n"
    "a = make('f8', (3, 4))\n"
    "np.save(os.path.join(d, 'be_f8.npy'), a.astype('>f8'))\n"
    "np.save(os.path.join(d, 'be_f4.npy'), make('f4', (3, 4)).astype('>f4'))\n"
    "np.save(os.path.join(d, 'be_i4.npy'), make('i4', (3, 4)).astype('>i4'))\n"
    "for v in ((2, 0), (3, 0)):\n"
    "    with open(os.path.join(d, 'v%d.npy' % v[0]), 'wb') as f:\n"
    "        fmt.write_array(f, a, version=v)\n"
    "np.save(os.path.join(d, 'fortran.npy'), np.asfortranarray(a))\n"
    "# Every dtype x order x byte order x version, with numpy's own float32/float64/int32 casts\n"
    "# as the truth ('want_*', C order, little-endian).\n"
    "i = np.arange(7 * 5 * 3, dtype=np.int64)\n"
    "vals = {'b1': i % 3 == 1, 'u1': (i * 37 + 5) % 256, 'i2': i * 311 - 9000,\n"
    "        'i4': i * 7919 - 1000000, 'i8': (i - 50) * 1234567890123 + 1,\n"
    "        'f2': i * 0.375 - 7.3, 'f4': i * 0.37 - 11.5, 'f8': i * -1.0e-3 + 1.0 / 3.0}\n"
    "for dt, v in vals.items():\n"
    "    base = v.astype(dt).reshape(7, 5, 3)\n"
    "    for tag, arr in (('f4', np.float32), ('f8', np.float64), ('i4', np.int32)):\n"
    "        if tag == 'i4' and dt in ('i8', 'f2', 'f4', 'f8'): continue\n"
    "        np.save(os.path.join(d, 'want_%s_%s.npy' % (tag, dt)), base.astype(arr))\n"
    "    for order in 'CF':\n"
    "        for bo in '<>':\n"
    "            a2 = np.asarray(base.astype(base.dtype.newbyteorder(bo)), order=order)\n"
    "            for ver in (1, 2, 3):\n"
    "                with open(os.path.join(d, 'm_%s_%s_%s_%d.npy' % (dt, order, 'be' if bo == '>' "
    "else 'le', ver)), 'wb') as f:\n"
    "                    fmt.write_array(f, a2, version=(ver, 0))\n"
    "# What users write: sampled columns T[:, idx] and a transpose.\n"
    "T = (np.arange(9 * 8, dtype=np.float32) * np.float32(0.5)).reshape(9, 8)\n"
    "idx = [1, 6, 2]\n"
    "np.save(os.path.join(d, 'cols.npy'), T[:, idx])\n"
    "np.save(os.path.join(d, 'cols_want.npy'), np.ascontiguousarray(T[:, idx]))\n"
    "np.save(os.path.join(d, 'transpose.npy'), T.T)\n"
    "np.save(os.path.join(d, 'transpose_want.npy'), np.ascontiguousarray(T.T))\n"
    "np.save(os.path.join(d, 'strided.npy'), make('f8', (6, 4))[::2])\n"
    "sys.exit(bad)\n";

/* Shell-quotes s into buf with single quotes ('\'' for embedded ones). */
static const char *quote(const char *s, char *buf, size_t cap) {
  size_t o = 0;
  buf[o++] = '\'';
  for (; *s && o + 5 < cap; s++) {
    if (*s == '\'') {
      memcpy(buf + o, "'\\''", 4);
      o += 4;
    } else {
      buf[o++] = *s;
    }
  }
  buf[o++] = '\'';
  buf[o] = '\0';
  return buf;
}

static int has_numpy(const char *python) {
  char q[4200], cmd[4400];
  snprintf(cmd, sizeof cmd, "%s -c 'import numpy' >/dev/null 2>&1", quote(python, q, sizeof q));
  return system(cmd) == 0;
}

/* Reads path and compares with the formula values for dtype and shape. */
static void check_file(const char *name, coh_dtype dtype, int ndim, const size_t *shape) {
  coh_array got, want;
  CHECK_OK(coh_npy_read(path_of(name), &got));
  CHECK_OK(coh_array_alloc(&want, dtype, ndim, shape));
  fill(&want);
  int same = got.dtype == dtype && got.ndim == ndim;
  for (int i = 0; same && i < ndim; i++)
    same = got.shape[i] == shape[i];
  CHECK(same, "%s: dtype %s, rank %d", name, coh_dtype_name(got.dtype), got.ndim);
  size_t bytes = coh_array_count(&want) * coh_dtype_size(dtype);
  CHECK(same && memcmp(got.data, want.data, bytes) == 0, "%s: values differ", name);
  coh_array_free(&got);
  coh_array_free(&want);
}

/* name read as `as` equals want read natively (both bytes and shape); returns 1 if so. */
static int check_same(const char *name, const char *want_name, coh_dtype as) {
  coh_array got, want;
  CHECK_OK(coh_npy_read_as(path_of(name), as, &got));
  CHECK_OK(coh_npy_read(path_of(want_name), &want));
  int same = got.data && want.data && got.dtype == want.dtype && got.ndim == want.ndim;
  for (int k = 0; same && k < got.ndim; k++)
    same = got.shape[k] == want.shape[k];
  same = same && !memcmp(got.data, want.data, coh_array_count(&got) * coh_dtype_size(as));
  CHECK(same, "%s read as %s differs from numpy's %s", name, coh_dtype_name(as), want_name);
  coh_array_free(&got);
  coh_array_free(&want);
  return same;
}

/* The m_* matrix: each file read as float32, float64 (and int32 where it fits) equals numpy's
 * astype of the same values; natively, each equals the C-order little-endian version 1 file;
 * streamed by rows, each equals its float32 reading. */
static void check_matrix(void) {
  static const char *dts[] = {"b1", "u1", "i2", "i4", "i8", "f2", "f4", "f8"};
  static const char *targets[] = {"f4", "f8", "i4"};
  static const coh_dtype target_dtypes[] = {COH_DTYPE_F32, COH_DTYPE_F64, COH_DTYPE_I32};
  int files = 0;
  for (size_t d = 0; d < sizeof dts / sizeof dts[0]; d++)
    for (int order = 0; order < 2; order++)
      for (int big = 0; big < 2; big++)
        for (int ver = 1; ver <= 3; ver++) {
          char name[64], want[64], ref[64];
          snprintf(name, sizeof name, "m_%s_%c_%s_%d.npy", dts[d], "CF"[order], big ? "be" : "le",
                   ver);
          for (int t = 0; t < 3; t++) {
            snprintf(want, sizeof want, "want_%s_%s.npy", targets[t], dts[d]);
            if (t < 2 || access(path_of(want), F_OK) == 0) check_same(name, want, target_dtypes[t]);
          }
          coh_array a, b;
          snprintf(ref, sizeof ref, "m_%s_C_le_1.npy", dts[d]);
          CHECK_OK(coh_npy_read(path_of(name), &a));
          CHECK_OK(coh_npy_read(path_of(ref), &b));
          CHECK(a.data && b.data && a.dtype == b.dtype &&
                    !memcmp(a.data, b.data, coh_array_count(&a) * coh_dtype_size(a.dtype)),
                "%s natively differs from %s", name, ref);
          coh_nystrom_npy_reader *r = NULL;
          coh_array f;
          CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_F32, &f));
          CHECK_OK(coh_nystrom_npy_open(path_of(name), &r));
          float rows[3 * 5 * 3];
          for (int r0 = 0; r && f.data && r0 < 7; r0 += 3) {
            const int count = r0 + 3 > 7 ? 7 - r0 : 3;
            CHECK_OK(coh_nystrom_npy_read_rows(r, r0, count, rows));
            CHECK(!memcmp(rows, (float *)f.data + r0 * 15, sizeof(float) * (size_t)count * 15),
                  "%s streamed rows %d.. differ", name, r0);
          }
          coh_nystrom_npy_close(&r);
          coh_array_free(&f);
          coh_array_free(&a);
          coh_array_free(&b);
          files++;
        }
  CHECK(files == 96, "%d numpy files checked", files);
}

int main(int argc, char **argv) {
  const char *candidates[] = {argc > 1 ? argv[1] : NULL, "/usr/bin/python3", "python3"};
  const char *python = NULL;
  for (size_t i = 0; i < 3 && !python; i++)
    if (candidates[i] && has_numpy(candidates[i])) python = candidates[i];
  if (!python) return check_skip("npy-numpy", "no python with numpy");

  if (!make_tmp_root("npy-numpy")) return 1;

  /* Our writer's files, and the case list the script reads. */
  FILE *list = fopen(path_of("cases.txt"), "w");
  static const char *short_names[] = {"f4", "f8", "u1", "i4"};
  for (size_t c = 0; c < NCASES; c++) {
    const npy_case *k = &cases[c];
    coh_array a;
    char name[64];
    CHECK_OK(coh_array_alloc(&a, k->dtype, k->ndim, k->shape));
    fill(&a);
    snprintf(name, sizeof name, "c_%s.npy", k->tag);
    CHECK_OK(coh_npy_write(path_of(name), &a));
    coh_array_free(&a);
    fprintf(list, "%s %s", k->tag, short_names[k->dtype]);
    for (int i = 0; i < k->ndim; i++)
      fprintf(list, " %zu", k->shape[i]);
    fprintf(list, "\n");
  }
  fclose(list);

  FILE *py = fopen(path_of("check.py"), "w");
  fputs(script, py);
  fclose(py);
  char q1[4200], q2[4200], q3[4200], cmd[13000];
  snprintf(cmd, sizeof cmd, "%s %s %s", quote(python, q1, sizeof q1),
           quote(path_of("check.py"), q2, sizeof q2), quote(tmp_root, q3, sizeof q3));
  int rc = system(cmd);
  CHECK(rc == 0, "numpy side failed (status %d): %s", rc, cmd);

  /* numpy's files, read by us. */
  if (rc == 0) {
    for (size_t c = 0; c < NCASES; c++) {
      char name[64];
      snprintf(name, sizeof name, "py_%s.npy", cases[c].tag);
      check_file(name, cases[c].dtype, cases[c].ndim, cases[c].shape);
    }
    const size_t s34[2] = {3, 4};
    check_file("be_f8.npy", COH_DTYPE_F64, 2, s34);
    check_file("be_f4.npy", COH_DTYPE_F32, 2, s34);
    check_file("be_i4.npy", COH_DTYPE_I32, 2, s34);
    check_file("v2.npy", COH_DTYPE_F64, 2, s34);
    check_file("v3.npy", COH_DTYPE_F64, 2, s34);
    coh_array a;
    check_file("fortran.npy", COH_DTYPE_F64, 2, s34);
    check_matrix();
    check_same("cols.npy", "cols_want.npy", COH_DTYPE_F32);
    check_same("transpose.npy", "transpose_want.npy", COH_DTYPE_F32);
    /* make('f8', (6, 4))[::2] holds rows 0, 2, 4 of the formula: check row by row. */
    CHECK_OK(coh_npy_read(path_of("strided.npy"), &a));
    CHECK(a.ndim == 2 && a.shape[0] == 3 && a.shape[1] == 4, "strided shape");
    if (a.data && a.ndim == 2)
      for (size_t r = 0; r < 3; r++)
        for (size_t col = 0; col < 4; col++) {
          double v = ((double *)a.data)[r * 4 + col], w = (double)(2 * r * 4 + col) * 0.1 - 3.0;
          CHECK(v == w, "strided[%zu][%zu] = %.17g, wanted %.17g", r, col, v, w);
        }
    coh_array_free(&a);
  }
  remove_tree(tmp_root);
  return check_finish("npy-numpy");
}
