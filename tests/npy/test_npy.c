/* Tests for coh_npy_read / coh_npy_write: round trips, numpy's exact header layout, big-endian and
 * version 2.0/3.0 input, header-parser tolerance, every malformed-input error, and the atomic
 * write guarantees. All files live in a fresh temporary folder that is removed at the end. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "coh/npy.h"
#include "npy_files.h"

static unsigned char *slurp(const char *path, size_t *n) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return NULL;
  fseek(fp, 0, SEEK_END);
  long len = ftell(fp);
  rewind(fp);
  unsigned char *buf = malloc((size_t)len + 1);
  *n = fread(buf, 1, (size_t)len, fp);
  fclose(fp);
  return buf;
}

/* Entries in a folder whose name starts with '.', i.e. leftover atomic-write temporaries. */
static int count_hidden(const char *dir) {
  DIR *d = opendir(dir);
  if (!d) return -1;
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d)))
    if (e->d_name[0] == '.' && strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) n++;
  closedir(d);
  return n;
}

/* ---- round trips ----------------------------------------------------------------------------- */

static void fill(coh_array *a) {
  size_t n = coh_array_count(a);
  for (size_t i = 0; i < n; i++) {
    switch (a->dtype) {
    case COH_DTYPE_F32: ((float *)a->data)[i] = (float)i * 0.37f - 11.5f; break;
    case COH_DTYPE_F64: ((double *)a->data)[i] = (double)i * -1.0e-3 + 1.0 / 3.0; break;
    case COH_DTYPE_U8: ((unsigned char *)a->data)[i] = (unsigned char)(i * 37 + 5); break;
    case COH_DTYPE_I32: ((int32_t *)a->data)[i] = (int32_t)(i * 7919) - 1000000; break;
    case COH_DTYPE_BOOL: ((unsigned char *)a->data)[i] = (unsigned char)(i % 3 == 1); break;
    case COH_DTYPE_I16: ((int16_t *)a->data)[i] = (int16_t)((int)(i % 60000) - 30000); break;
    case COH_DTYPE_I64: ((int64_t *)a->data)[i] = ((int64_t)i - 50) * 1234567890123; break;
    case COH_DTYPE_F16: ((uint16_t *)a->data)[i] = (uint16_t)(i * 40503u); break; /* any bits */
    }
  }
}

static void round_trip(coh_dtype dtype, int ndim, const size_t *shape) {
  char name[128];
  int o = snprintf(name, sizeof name, "rt_%s", coh_dtype_name(dtype));
  for (int i = 0; i < ndim; i++)
    o += snprintf(name + o, sizeof name - (size_t)o, "_%zu", shape[i]);
  snprintf(name + o, sizeof name - (size_t)o, ".npy");

  coh_array a, b;
  CHECK_OK(coh_array_alloc(&a, dtype, ndim, shape));
  fill(&a);
  CHECK_OK(coh_npy_write(path_of(name), &a));
  CHECK_OK(coh_npy_read(path_of(name), &b));
  CHECK(b.dtype == dtype && b.ndim == ndim, "%s: dtype %d ndim %d", name, (int)b.dtype, b.ndim);
  int same_shape = b.ndim == ndim;
  for (int i = 0; same_shape && i < ndim; i++)
    same_shape = b.shape[i] == shape[i];
  CHECK(same_shape, "%s: shape differs", name);
  size_t bytes = coh_array_count(&a) * coh_dtype_size(dtype);
  CHECK(same_shape && memcmp(a.data, b.data, bytes) == 0, "%s: data differs", name);

  /* numpy's layout: data starts on a 64-byte boundary right after a '\n'-terminated header. */
  size_t n = 0;
  unsigned char *raw = slurp(path_of(name), &n);
  CHECK(raw && n >= 10, "%s: cannot read back", name);
  if (raw && n >= 10) {
    size_t start = 10 + (size_t)(raw[8] | raw[9] << 8);
    CHECK(raw[6] == 1 && raw[7] == 0, "%s: version %d.%d", name, raw[6], raw[7]);
    CHECK(start % 64 == 0 && raw[start - 1] == '\n', "%s: data starts at %zu", name, start);
    CHECK(n == start + bytes, "%s: file is %zu bytes, wanted %zu", name, n, start + bytes);
  }
  free(raw);
  coh_array_free(&a);
  coh_array_free(&b);
}

static void test_round_trips(void) {
  static const size_t s0[1] = {0}, s1[] = {5}, s3[] = {7, 9, 11}, s4[] = {2, 3, 4, 5},
                      s8[] = {2, 1, 3, 1, 2, 1, 2, 3}, z1[] = {0}, z3[] = {3, 0, 2},
                      big1[] = {1000003};
  for (int t = 0; t <= COH_DTYPE_F16; t++) {
    coh_dtype dt = (coh_dtype)t;
    round_trip(dt, 0, s0);
    round_trip(dt, 1, s1);
    round_trip(dt, 3, s3);
    round_trip(dt, 4, s4);
    round_trip(dt, 8, s8);
    round_trip(dt, 1, z1);
    round_trip(dt, 3, z3);
  }
  round_trip(COH_DTYPE_U8, 1, big1);
}

/* The exact bytes numpy.save writes for np.zeros((3, 4), np.float32) (numpy 1.24). */
static void test_exact_numpy_bytes(void) {
  if (!host_little()) return;
  const char *dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }";
  unsigned char want[128 + 48];
  memcpy(want, "\x93NUMPY\x01\x00\x76\x00", 10); /* header length 118 = 128 - 10 */
  memset(want + 10, ' ', 117);
  memcpy(want + 10, dict, strlen(dict));
  want[127] = '\n';
  memset(want + 128, 0, 48);

  size_t shape[2] = {3, 4};
  coh_array a;
  CHECK_OK(coh_array_alloc(&a, COH_DTYPE_F32, 2, shape));
  CHECK_OK(coh_npy_write(path_of("exact.npy"), &a));
  size_t n = 0;
  unsigned char *got = slurp(path_of("exact.npy"), &n);
  CHECK(got && n == sizeof want && memcmp(got, want, n) == 0, "bytes differ from numpy.save (%zu)",
        n);
  free(got);
  coh_array_free(&a);
}

/* ---- hand-made input ------------------------------------------------------------------------- */

static void test_big_endian(void) {
  /* 1.5, -2.0, 3.25 as big-endian float32; 0.1, -1e300 as float64; 1, -2, 0x01020304 as int32. */
  static const unsigned char f4[] = {0x3f, 0xc0, 0, 0, 0xc0, 0, 0, 0, 0x40, 0x50, 0, 0};
  static const unsigned char f8[] = {0x3f, 0xb9, 0x99, 0x99, 0x99, 0x99, 0x99, 0x9a,
                                     0xfe, 0x37, 0xe4, 0x3c, 0x88, 0x00, 0x75, 0x9c};
  static const unsigned char i4[] = {0, 0, 0, 1, 0xff, 0xff, 0xff, 0xfe, 1, 2, 3, 4};
  coh_array a;
  write_npy("be_f4.npy", 1, 0, "{'descr': '>f4', 'fortran_order': False, 'shape': (3,), }\n", f4,
            sizeof f4);
  CHECK_OK(coh_npy_read(path_of("be_f4.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_F32 && a.ndim == 1 && a.shape[0] == 3, "be f4 shape");
  if (a.data) {
    const float *v = a.data;
    CHECK(v[0] == 1.5f && v[1] == -2.0f && v[2] == 3.25f, "be f4: %g %g %g", v[0], v[1], v[2]);
  }
  coh_array_free(&a);

  write_npy("be_f8.npy", 1, 0, "{'descr': '>f8', 'fortran_order': False, 'shape': (2,), }\n", f8,
            sizeof f8);
  CHECK_OK(coh_npy_read(path_of("be_f8.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_F64 && a.ndim == 1 && a.shape[0] == 2, "be f8 shape");
  if (a.data) {
    const double *v = a.data;
    CHECK(v[0] == 0.1 && v[1] == -1e300, "be f8: %.17g %.17g", v[0], v[1]);
  }
  coh_array_free(&a);

  write_npy("be_i4.npy", 1, 0, "{'descr': '>i4', 'fortran_order': False, 'shape': (3,), }\n", i4,
            sizeof i4);
  CHECK_OK(coh_npy_read(path_of("be_i4.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_I32 && a.ndim == 1 && a.shape[0] == 3, "be i4 shape");
  if (a.data) {
    const int32_t *v = a.data;
    CHECK(v[0] == 1 && v[1] == -2 && v[2] == 0x01020304, "be i4: %d %d %d", v[0], v[1], v[2]);
  }
  coh_array_free(&a);

  /* Little-endian int32 built by hand, so the non-swapping path is checked independently too. */
  static const unsigned char le[] = {4, 3, 2, 1, 0xfe, 0xff, 0xff, 0xff};
  write_npy("le_i4.npy", 1, 0, "{'descr': '<i4', 'fortran_order': False, 'shape': (2, 1), }\n", le,
            sizeof le);
  CHECK_OK(coh_npy_read(path_of("le_i4.npy"), &a));
  if (a.data) {
    const int32_t *v = a.data;
    CHECK(a.ndim == 2 && v[0] == 0x01020304 && v[1] == -2, "le i4: %d %d", v[0], v[1]);
  }
  coh_array_free(&a);
}

static void test_versions(void) {
  static const unsigned char u8[] = {1, 2, 3, 4, 5, 6};
  coh_array a;
  write_npy("v2.npy", 2, 0, "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3), }\n", u8,
            sizeof u8);
  CHECK_OK(coh_npy_read(path_of("v2.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_U8 && a.ndim == 2 && a.shape[0] == 2 && a.shape[1] == 3, "v2 shape");
  CHECK(a.data && memcmp(a.data, u8, 6) == 0, "v2 data");
  coh_array_free(&a);

  write_npy("v3.npy", 3, 0, "{'descr': '<u1', 'fortran_order': False, 'shape': (6,), }\n", u8,
            sizeof u8);
  CHECK_OK(coh_npy_read(path_of("v3.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_U8 && a.ndim == 1 && a.shape[0] == 6, "v3 shape");
  CHECK(a.data && memcmp(a.data, u8, 6) == 0, "v3 data");
  coh_array_free(&a);
}

/* Header dictionaries that differ from numpy's own spelling but mean the same thing. */
static void test_header_variants(void) {
  static const char *headers[] = {
      "{'shape': (2, 3), 'fortran_order': False, 'descr': '|u1'}",
      "{\"descr\": \"|u1\", \"fortran_order\": False, \"shape\": (2, 3)}\n",
      "  {  'descr' :'|u1' ,\n\t'fortran_order':False,'shape':( 2 ,3 , ) , }   \n",
      "{'descr': '|u1', 'fortran_order': False, 'shape': (2L, 3L), }\n",
      "{u'descr': u'|u1', 'fortran_order': False, 'shape': (2, 3), 'extra': [1, (2, 'x'), {}]}",
      "{'descr': '<f8', 'descr': '|u1', 'fortran_order': False, 'shape': (2, 3)}\0\0\0",
  };
  static const unsigned char u8[] = {9, 8, 7, 6, 5, 4};
  for (size_t i = 0; i < sizeof headers / sizeof headers[0]; i++) {
    coh_array a;
    write_npy("variant.npy", 1, 0, headers[i], u8, sizeof u8);
    CHECK_OK(coh_npy_read(path_of("variant.npy"), &a));
    CHECK(a.dtype == COH_DTYPE_U8 && a.ndim == 2 && a.shape[0] == 2 && a.shape[1] == 3,
          "variant %zu: dtype %d ndim %d", i, (int)a.dtype, a.ndim);
    CHECK(a.data && memcmp(a.data, u8, 6) == 0, "variant %zu data", i);
    coh_array_free(&a);
  }
  /* Embedded NULs after the dict (written with an explicit length). */
  {
    static const char hdr[] = "{'descr': '|u1', 'fortran_order': False, 'shape': (6,)}\0\0 \n";
    unsigned char buf[10 + sizeof hdr - 1 + 6];
    memcpy(buf, "\x93NUMPY\x01\x00", 8);
    buf[8] = (unsigned char)(sizeof hdr - 1);
    buf[9] = 0;
    memcpy(buf + 10, hdr, sizeof hdr - 1);
    memcpy(buf + 10 + sizeof hdr - 1, u8, 6);
    write_raw("nul_pad.npy", buf, sizeof buf);
    coh_array a;
    CHECK_OK(coh_npy_read(path_of("nul_pad.npy"), &a));
    coh_array_free(&a);
  }
  /* Trailing bytes after the payload are accepted. */
  {
    static const unsigned char extra[] = {1, 2, 3, 4, 5, 6, 0xde, 0xad};
    coh_array a;
    write_npy("trailing.npy", 1, 0, "{'descr': '|u1', 'fortran_order': False, 'shape': (6,), }",
              extra, sizeof extra);
    CHECK_OK(coh_npy_read(path_of("trailing.npy"), &a));
    CHECK(a.ndim == 1 && a.shape[0] == 6, "trailing garbage");
    coh_array_free(&a);
  }
}

/* ---- malformed input ------------------------------------------------------------------------- */

/* Reads a file expected to fail; checks the status, that *out stays empty, and the error text
 * names the file and contains the given fragment (NULL: anything non-empty). */
static void expect_read_fails(const char *name, coh_status want, const char *fragment) {
  coh_array a;
  memset(&a, 0x5a, sizeof a); /* garbage in: the reader must zero it */
  const char *path = path_of(name);
  CHECK_FAILS_WITH(coh_npy_read(path, &a), want);
  CHECK(a.data == NULL && a.ndim == 0, "%s: out not zeroed on failure", name);
  CHECK(strstr(coh_last_error(), path) != NULL, "%s: error text does not name the file: %s", name,
        coh_last_error());
  CHECK(!fragment || strstr(coh_last_error(), fragment), "%s: error text lacks '%s': %s", name,
        fragment ? fragment : "", coh_last_error());
  if (getenv("COH_TEST_VERBOSE")) printf("  %s -> %s\n", coh_status_name(want), coh_last_error());
  coh_array_free(&a);
}

static void bad_header(const char *name, const char *header, coh_status want,
                       const char *fragment) {
  static const unsigned char data[64];
  write_npy(name, 1, 0, header, data, sizeof data);
  expect_read_fails(name, want, fragment);
}

static void test_malformed(void) {
  const coh_status BAD = COH_ERROR_BAD_INPUT, UNS = COH_ERROR_UNSUPPORTED;
  write_raw("empty.npy", "", 0);
  expect_read_fails("empty.npy", BAD, "not an .npy file");
  write_raw("short.npy", "\x93NU", 3);
  expect_read_fails("short.npy", BAD, "not an .npy file");
  write_raw("zip.npy", "PK\x03\x04 this is a zip, really", 27);
  expect_read_fails("zip.npy", BAD, "found 'PK");
  write_raw("v1_no_len.npy", "\x93NUMPY\x01\x00\x10", 9);
  expect_read_fails("v1_no_len.npy", BAD, "too short");

  static const char good[] = "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }\n";
  static const float two[2] = {1, 2};
  write_npy("v4.npy", 4, 0, good, two, sizeof two);
  expect_read_fails("v4.npy", BAD, "version 4.0");
  write_npy("v1_1.npy", 1, 1, good, two, sizeof two);
  expect_read_fails("v1_1.npy", BAD, "version 1.1");

  /* Header length claims more than the file holds (v1 and v2 length fields). */
  write_raw("hlen_big.npy", "\x93NUMPY\x01\x00\xff\xff{}", 12);
  expect_read_fails("hlen_big.npy", BAD, "beyond the end");
  write_raw("hlen_big2.npy", "\x93NUMPY\x02\x00\xff\xff\xff\xff{}", 14);
  expect_read_fails("hlen_big2.npy", BAD, "beyond the end");

  /* Malformed dictionaries. */
  bad_header("not_dict.npy", "[1, 2, 3]\n", BAD, "'{'");
  bad_header("unterminated.npy", "{'descr': '<f4, 'fortran_order': False, 'shape': (2,)}\n", BAD,
             "malformed");
  bad_header("no_close.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2,)\n", BAD,
             "malformed");
  bad_header("no_colon.npy", "{'descr' '<f4', 'fortran_order': False, 'shape': (2,)}\n", BAD,
             "':'");
  bad_header("no_comma.npy", "{'descr': '<f4' 'fortran_order': False, 'shape': (2,)}\n", BAD,
             "malformed");
  bad_header("after.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2,)} x\n", BAD,
             "padding");
  bad_header("bare_key.npy", "{descr: '<f4', 'fortran_order': False, 'shape': (2,)}\n", BAD,
             "quoted string");
  bad_header("empty_hdr.npy", "", BAD, "malformed");
  bad_header("bool_int.npy", "{'descr': '<f4', 'fortran_order': 0, 'shape': (2,)}\n", BAD,
             "True or False");
  bad_header("shape_list.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': [2]}\n", BAD,
             "shape tuple");
  bad_header("shape_int.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2)}\n", BAD,
             "not a tuple");
  bad_header("shape_neg.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2, -1)}\n", BAD,
             "negative");
  bad_header("shape_float.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2.5,)}\n", BAD,
             "malformed");
  bad_header("shape_comma.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (,)}\n", BAD,
             "dimension");
  {
    /* 10000 nested brackets as an unknown value: bounded recursion, no stack overflow. */
    size_t depth = 10000;
    char *h = malloc(depth * 2 + 128);
    int o = sprintf(h, "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'x': ");
    for (size_t i = 0; i < depth; i++)
      h[o++] = '[';
    for (size_t i = 0; i < depth; i++)
      h[o++] = ']';
    strcpy(h + o, "}\n");
    bad_header("deep.npy", h, BAD, "nested");
    free(h);
  }

  /* Missing keys. */
  bad_header("no_descr.npy", "{'fortran_order': False, 'shape': (2,)}\n", BAD, "'descr'");
  bad_header("no_fortran.npy", "{'descr': '<f4', 'shape': (2,)}\n", BAD, "'fortran_order'");
  bad_header("no_shape.npy", "{'descr': '<f4', 'fortran_order': False}\n", BAD, "'shape'");

  /* Unsupported dtypes and layouts. */
  /* What numpy writes but the engine has no use for: complex, strings, objects, datetimes,
   * unsigned beyond 8 bits, and byte orders that do not exist. */
  static const char *refused[] = {"<c8", "<c16", "<U4", "|S3",  "|O",  "<M8[s]", "<m8",
                                  "<u2", "<u8",  "|i1", "<f16", "|f4", "!f4",    "f4"};
  for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
    char header[160], name[64], fragment[32];
    snprintf(header, sizeof header, "{'descr': '%s', 'fortran_order': False, 'shape': (2,)}\n",
             refused[i]);
    snprintf(name, sizeof name, "refused_%zu.npy", i);
    snprintf(fragment, sizeof fragment, "'%s'", refused[i]);
    bad_header(name, header, UNS, fragment);
  }
  bad_header("struct.npy",
             "{'descr': [('a', '<f4'), ('b', '<i4')], 'fortran_order': False, "
             "'shape': (2,)}\n",
             UNS, "structured");
  bad_header("rank9.npy",
             "{'descr': '|u1', 'fortran_order': False, 'shape': (1,1,1,1,1,1,1,1,1)}\n", UNS,
             "dimensions");

  /* Absurd shapes: rejected as bad input before any allocation is attempted (an attempt would
   * have failed with COH_ERROR_OUT_OF_MEMORY instead). */
  bad_header("overflow.npy",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 16)}\n",
             BAD, "overflows");
  bad_header("overflow_bytes.npy",
             "{'descr': '<f8', 'fortran_order': False, 'shape': (4611686018427387904,)}\n", BAD,
             "overflows");
  bad_header("huge_dim.npy",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999999,)}\n", BAD,
             "too large");
  bad_header("huge.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (1099511627776,)}\n",
             BAD, "expected 8796093022208 bytes of data");
  /* A zero dimension makes any product valid and empty, as numpy agrees. */
  {
    coh_array a;
    write_npy("zero_huge.npy", 1, 0,
              "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 9223372036854775807, 4)}", "",
              0);
    CHECK_OK(coh_npy_read(path_of("zero_huge.npy"), &a));
    CHECK(a.ndim == 3 && coh_array_count(&a) == 0, "zero-size huge shape");
    coh_array_free(&a);
  }

  /* Truncated payload: 12 floats promised, 40 bytes present. */
  {
    static const unsigned char data[40];
    write_npy("trunc.npy", 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }\n",
              data, sizeof data);
    expect_read_fails("trunc.npy", BAD, "expected 48 bytes of data");
    expect_read_fails("trunc.npy", BAD, "file has 40");
    write_npy("trunc0.npy", 1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (), }\n", data,
              0);
    expect_read_fails("trunc0.npy", BAD, "expected 4 bytes");
  }

  /* Files that cannot be read at all. */
  expect_read_fails("does_not_exist.npy", COH_ERROR_IO, "No such file");
  mkdir(path_of("a_dir.npy"), 0700);
  expect_read_fails("a_dir.npy", COH_ERROR_IO, NULL);
  rmdir(path_of("a_dir.npy"));

  coh_array a;
  CHECK_FAILS_WITH(coh_npy_read(NULL, &a), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_read(path_of("v2.npy"), NULL), COH_ERROR_INVALID_ARGUMENT);
}

/* ---- writing failures ------------------------------------------------------------------------ */

static void test_write_failures(void) {
  size_t shape[2] = {2, 3};
  coh_array a;
  CHECK_OK(coh_array_alloc(&a, COH_DTYPE_F32, 2, shape));
  fill(&a);

  /* Successful writes leave no temporaries; overwriting an existing file works. */
  CHECK_OK(coh_npy_write(path_of("target.npy"), &a));
  CHECK_OK(coh_npy_write(path_of("target.npy"), &a));
  CHECK(count_hidden(tmp_root) == 0, "temporaries left after successful writes");
  size_t before_len = 0, after_len = 0;
  unsigned char *before = slurp(path_of("target.npy"), &before_len);

  /* Nonexistent folder: fails with an IO error, creates nothing. */
  CHECK_FAILS_WITH(coh_npy_write(path_of("no/such/dir/x.npy"), &a), COH_ERROR_IO);
  CHECK(strstr(coh_last_error(), "no/such/dir/x.npy") != NULL, "error names path: %s",
        coh_last_error());
  CHECK(access(path_of("no"), F_OK) != 0, "something was created");

  /* The target is a non-empty folder: the temporary is written, the rename fails, and the
   * temporary is removed again; the folder keeps its content. */
  mkdir(path_of("busy.npy"), 0700);
  write_raw("busy.npy/keep", "k", 1);
  CHECK_FAILS_WITH(coh_npy_write(path_of("busy.npy"), &a), COH_ERROR_IO);
  CHECK(count_hidden(tmp_root) == 0, "temporary left after a failed rename");
  CHECK(access(path_of("busy.npy/keep"), F_OK) == 0, "target folder disturbed");

  /* Invalid arrays are refused up front, leaving an existing target untouched. */
  coh_array bad = a;
  bad.ndim = COH_MAX_DIMS + 1;
  CHECK_FAILS_WITH(coh_npy_write(path_of("target.npy"), &bad), COH_ERROR_INVALID_ARGUMENT);
  bad = a;
  bad.dtype = (coh_dtype)42;
  CHECK_FAILS_WITH(coh_npy_write(path_of("target.npy"), &bad), COH_ERROR_INVALID_ARGUMENT);
  bad = a;
  bad.data = NULL;
  CHECK_FAILS_WITH(coh_npy_write(path_of("target.npy"), &bad), COH_ERROR_INVALID_ARGUMENT);
  bad = a;
  bad.shape[0] = SIZE_MAX / 2;
  CHECK_FAILS_WITH(coh_npy_write(path_of("target.npy"), &bad), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_write(NULL, &a), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_write(path_of("target.npy"), NULL), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_write(path_of(""), &a), COH_ERROR_INVALID_ARGUMENT);
  unsigned char *after = slurp(path_of("target.npy"), &after_len);
  CHECK(before && after && before_len == after_len && !memcmp(before, after, before_len),
        "target changed by a failed write");
  CHECK(count_hidden(tmp_root) == 0, "temporaries left after failed writes");
  free(before);
  free(after);
  coh_array_free(&a);
}

int main(void) {
  if (!make_tmp_root("npy")) return 1;
  test_round_trips();
  test_exact_numpy_bytes();
  test_big_endian();
  test_versions();
  test_header_variants();
  test_malformed();
  test_write_failures();
  remove_tree(tmp_root);
  return check_finish("npy");
}
