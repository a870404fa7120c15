/* .npy files as numpy writes them, made byte by byte here: every dtype x C/Fortran order x byte
 * order x format version, read natively and as float32/float64/int32 against values computed
 * from a formula; the conversion checks (overflow, range, integrality) naming the first bad
 * element in numpy's index notation; float16 special values; and the row-streaming reader
 * (host/nystrom/stream_npy.c), which must give the same float32 rows as coh_npy_read_as. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "coh/npy.h"
#include "coh/nystrom.h"
#include "npy_files.h"

typedef struct dtype_case {
  const char *code; /* descr without the byte order */
  coh_dtype dtype;
} dtype_case;

static const dtype_case dtypes[] = {
    {"b1", COH_DTYPE_BOOL}, {"u1", COH_DTYPE_U8},  {"i2", COH_DTYPE_I16}, {"i4", COH_DTYPE_I32},
    {"i8", COH_DTYPE_I64},  {"f2", COH_DTYPE_F16}, {"f4", COH_DTYPE_F32}, {"f8", COH_DTYPE_F64},
};
#define NDTYPES (sizeof dtypes / sizeof dtypes[0])

/* float16 bit patterns and their exact values, worked out by hand from the binary16 layout. */
static const uint16_t half_bits[] = {0x3c00, 0xc000, 0x7bff, 0x0001, 0x8400,
                                     0x3555, 0x0000, 0x03ff, 0x5640, 0xbe00};
static const double half_values[] = {
    1.0, -2.0, 65504.0, 0x1p-24, -0x1p-14, 0.333251953125, 0.0, 1023.0 * 0x1p-24, 100.0, -1.5};
#define NHALF (sizeof half_values / sizeof half_values[0])

/* The value of element i (C order) of the test arrays, as a double (exact for every dtype). */
static double value_of(coh_dtype t, size_t i) {
  switch (t) {
  case COH_DTYPE_BOOL: return i % 3 == 1;
  case COH_DTYPE_U8: return (double)((i * 37 + 5) % 256);
  case COH_DTYPE_I16: return (double)((i * 311) % 65536) - 32768; /* all within int16 */
  case COH_DTYPE_I32: return (double)i * 7919 - 1000000;
  case COH_DTYPE_I64: return ((double)i - 50) * 1234567890123.0;
  case COH_DTYPE_F16: return half_values[i % NHALF];
  case COH_DTYPE_F32: return (float)i * 0.37f - 11.5f;
  case COH_DTYPE_F64: return (double)i * -1.0e-3 + 1.0 / 3.0;
  }
  return 0;
}

/* Element i's bytes in host order. */
static void encode(coh_dtype t, size_t i, unsigned char *out) {
  const double v = value_of(t, i);
  /* Each cast only for its own dtype, whose values fit it (a cast out of range is undefined). */
  switch (t) {
  case COH_DTYPE_BOOL:
  case COH_DTYPE_U8: out[0] = (unsigned char)v; break;
  case COH_DTYPE_I16: {
    const int16_t i16 = (int16_t)v;
    memcpy(out, &i16, 2);
  } break;
  case COH_DTYPE_I32: {
    const int32_t i32 = (int32_t)v;
    memcpy(out, &i32, 4);
  } break;
  case COH_DTYPE_I64: {
    const int64_t i64 = (int64_t)v;
    memcpy(out, &i64, 8);
  } break;
  case COH_DTYPE_F16: memcpy(out, &half_bits[i % NHALF], 2); break;
  case COH_DTYPE_F32: {
    const float f = (float)v;
    memcpy(out, &f, 4);
  } break;
  case COH_DTYPE_F64: memcpy(out, &v, 8); break;
  }
}

static size_t count_of(int ndim, const size_t *shape) {
  size_t n = 1;
  for (int k = 0; k < ndim; k++)
    n *= shape[k];
  return n;
}

/* The payload of the formula array: C or Fortran order, little or big endian. */
static unsigned char *payload(coh_dtype t, int ndim, const size_t *shape, int fortran, int big,
                              size_t *bytes) {
  const size_t item = coh_dtype_size(t), n = count_of(ndim, shape);
  unsigned char *buf = calloc(n ? n : 1, item);
  for (size_t i = 0; i < n; i++) {
    size_t rest = i, pos = 0, stride = 1;
    size_t idx[COH_MAX_DIMS];
    for (int k = ndim - 1; k >= 0; k--) {
      idx[k] = rest % shape[k];
      rest /= shape[k];
    }
    if (fortran)
      for (int k = 0; k < ndim; k++, stride *= shape[k - 1])
        pos += idx[k] * stride;
    else
      pos = i;
    unsigned char *p = buf + pos * item;
    encode(t, i, p);
    if (big == host_little())
      for (size_t a = 0, b = item - 1; a < b; a++, b--) {
        unsigned char c = p[a];
        p[a] = p[b];
        p[b] = c;
      }
  }
  *bytes = n * item;
  return buf;
}

static void header_for(char *out, size_t cap, const char *descr, int fortran, int ndim,
                       const size_t *shape) {
  int o = snprintf(out, cap, "{'descr': '%s', 'fortran_order': %s, 'shape': (", descr,
                   fortran ? "True" : "False");
  for (int k = 0; k < ndim; k++)
    o += snprintf(out + o, cap - (size_t)o, "%zu, ", shape[k]);
  snprintf(out + o, cap - (size_t)o, "), }\n");
}

/* Writes the formula array in the given layout; returns its file name. */
static const char *write_case(const dtype_case *d, int ndim, const size_t *shape, int fortran,
                              int big, int version) {
  static char name[96];
  char descr[8], header[256];
  const int one_byte = coh_dtype_size(d->dtype) == 1;
  snprintf(descr, sizeof descr, "%c%s", one_byte ? '|' : big ? '>' : '<', d->code);
  header_for(header, sizeof header, descr, fortran, ndim, shape);
  size_t bytes;
  unsigned char *data = payload(d->dtype, ndim, shape, fortran, big, &bytes);
  snprintf(name, sizeof name, "%s_r%d_%c_%s_v%d.npy", d->code, ndim, fortran ? 'F' : 'C',
           big ? "be" : "le", version);
  write_npy(name, version, 0, header, data, bytes);
  free(data);
  return name;
}

static int same_shape(const coh_array *a, int ndim, const size_t *shape) {
  if (a->ndim != ndim) return 0;
  for (int k = 0; k < ndim; k++)
    if (a->shape[k] != shape[k]) return 0;
  return 1;
}

static void check_case(const dtype_case *d, int ndim, const size_t *shape, int fortran, int big,
                       int version) {
  const char *name = write_case(d, ndim, shape, fortran, big, version);
  const size_t n = count_of(ndim, shape), item = coh_dtype_size(d->dtype);
  coh_array a;
  /* Native: the C-order, host-order bytes of the formula. */
  CHECK_OK(coh_npy_read(path_of(name), &a));
  CHECK(a.dtype == d->dtype && same_shape(&a, ndim, shape), "%s: dtype %s rank %d", name,
        coh_dtype_name(a.dtype), a.ndim);
  size_t bytes;
  unsigned char *want = payload(d->dtype, ndim, shape, 0, !host_little(), &bytes);
  CHECK(a.data && memcmp(a.data, want, n * item) == 0, "%s: native data differ", name);
  free(want);
  coh_array_free(&a);

  CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_F64, &a));
  for (size_t i = 0; a.data && i < n; i++)
    if (((double *)a.data)[i] != value_of(d->dtype, i)) {
      CHECK(0, "%s as float64: element %zu is %.17g, wanted %.17g", name, i, ((double *)a.data)[i],
            value_of(d->dtype, i));
      break;
    }
  coh_array_free(&a);

  CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_F32, &a));
  for (size_t i = 0; a.data && i < n; i++)
    if (((float *)a.data)[i] != (float)value_of(d->dtype, i)) {
      CHECK(0, "%s as float32: element %zu is %.9g, wanted %.9g", name, i, ((float *)a.data)[i],
            (float)value_of(d->dtype, i));
      break;
    }
  coh_array_free(&a);

  /* int32: exact for the small integer types; int64's values and fractions are refused. */
  const int fits = d->dtype == COH_DTYPE_BOOL || d->dtype == COH_DTYPE_U8 ||
                   d->dtype == COH_DTYPE_I16 || d->dtype == COH_DTYPE_I32;
  if (fits) {
    CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_I32, &a));
    for (size_t i = 0; a.data && i < n; i++)
      if (((int32_t *)a.data)[i] != (int32_t)value_of(d->dtype, i)) {
        CHECK(0, "%s as int32: element %zu", name, i);
        break;
      }
    coh_array_free(&a);
  } else if (d->dtype != COH_DTYPE_F16) {
    CHECK_FAILS_WITH(coh_npy_read_as(path_of(name), COH_DTYPE_I32, &a), COH_ERROR_BAD_INPUT);
    CHECK(strstr(coh_last_error(),
                 d->dtype == COH_DTYPE_I64 ? "outside the int32 range" : "not an integer"),
          "%s as int32: %s", name, coh_last_error());
  }
}

static void test_every_layout(void) {
  static const size_t s3[] = {3, 4, 5}, s2[] = {4, 7}, s1[] = {6}, s4[] = {2, 3, 1, 2};
  const struct {
    int ndim;
    const size_t *shape;
  } shapes[] = {{3, s3}, {2, s2}, {1, s1}, {4, s4}};
  for (size_t d = 0; d < NDTYPES; d++)
    for (size_t s = 0; s < sizeof shapes / sizeof shapes[0]; s++)
      for (int fortran = 0; fortran < 2; fortran++)
        for (int big = 0; big < 2; big++)
          for (int version = 1; version <= 3; version++)
            check_case(&dtypes[d], shapes[s].ndim, shapes[s].shape, fortran, big, version);
}

/* ---- conversion checks ----------------------------------------------------------------------- */

static void write_f8(const char *name, int fortran, const size_t *shape, const double *c_order) {
  char header[160];
  double f[6];
  header_for(header, sizeof header, host_little() ? "<f8" : ">f8", fortran, 2, shape);
  for (size_t i = 0; i < shape[0]; i++)
    for (size_t j = 0; j < shape[1]; j++)
      f[fortran ? i + shape[0] * j : i * shape[1] + j] = c_order[i * shape[1] + j];
  write_npy(name, 1, 0, header, f, sizeof f);
}

static void expect_as_fails(const char *name, coh_dtype as, const char *fragment1,
                            const char *fragment2) {
  coh_array a;
  CHECK_FAILS_WITH(coh_npy_read_as(path_of(name), as, &a), COH_ERROR_BAD_INPUT);
  CHECK(a.data == NULL, "%s: data left after a failure", name);
  CHECK(strstr(coh_last_error(), fragment1) && strstr(coh_last_error(), fragment2) &&
            strstr(coh_last_error(), name),
        "%s: message '%s' lacks '%s' or '%s'", name, coh_last_error(), fragment1, fragment2);
}

static void test_conversion_checks(void) {
  const size_t shape[2] = {2, 3};
  /* Two values beyond float32: (0, 2) comes first in C order, (1, 0) first on a Fortran disk. */
  const double over[6] = {1, 2, 1e300, -4e38, 5, 6};
  for (int fortran = 0; fortran < 2; fortran++) {
    const char *name = fortran ? "over_F.npy" : "over_C.npy";
    write_f8(name, fortran, shape, over);
    expect_as_fails(name, COH_DTYPE_F32, "element (0, 2) is 1.0000000000000001e+300",
                    "beyond the float32 range");
    coh_array a;
    CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_F64, &a)); /* float64 holds them */
    CHECK(a.data && ((double *)a.data)[3] == -4e38, "%s: as float64", name);
    coh_array_free(&a);
  }
  /* Just above FLT_MAX but rounding to it is kept (as numpy's astype); Inf and NaN stay. */
  const double edge[6] = {FLT_MAX, (double)FLT_MAX + 0x1p102, INFINITY, -INFINITY, NAN, -0.0};
  write_f8("edge.npy", 0, shape, edge);
  coh_array a;
  CHECK_OK(coh_npy_read_as(path_of("edge.npy"), COH_DTYPE_F32, &a));
  if (a.data) {
    const float *v = a.data;
    CHECK(v[0] == FLT_MAX && v[1] == FLT_MAX && v[2] == INFINITY && v[3] == -INFINITY &&
              isnan(v[4]) && v[5] == 0 && signbit(v[5]),
          "edge values: %g %g %g %g %g %g", v[0], v[1], v[2], v[3], v[4], v[5]);
  }
  coh_array_free(&a);
  expect_as_fails("edge.npy", COH_DTYPE_I32, "element (0, 0)", "outside the int32 range");

  const double frac[6] = {1, 2, 3, 4, 2.5, 6}, nan_at[6] = {1, NAN, 3, 4, 5, 6};
  write_f8("frac.npy", 1, shape, frac);
  expect_as_fails("frac.npy", COH_DTYPE_I32, "element (1, 1) is 2.5", "not an integer");
  write_f8("nan.npy", 0, shape, nan_at);
  expect_as_fails("nan.npy", COH_DTYPE_I32, "element (0, 1) is nan", "not an integer");

  /* int64 -> int32: the limits pass, one beyond fails naming it. */
  const int64_t i8[4] = {INT32_MIN, INT32_MAX, (int64_t)INT32_MAX + 1, 0};
  char header[128];
  header_for(header, sizeof header, host_little() ? "<i8" : ">i8", 0, 1, (size_t[]){4});
  write_npy("i8.npy", 1, 0, header, i8, sizeof i8);
  expect_as_fails("i8.npy", COH_DTYPE_I32, "element (2,) is 2147483648", "int32 range");
  header_for(header, sizeof header, host_little() ? "<i8" : ">i8", 0, 1, (size_t[]){2});
  write_npy("i8_ok.npy", 1, 0, header, i8, 2 * sizeof *i8);
  CHECK_OK(coh_npy_read_as(path_of("i8_ok.npy"), COH_DTYPE_I32, &a));
  CHECK(a.data && ((int32_t *)a.data)[0] == INT32_MIN && ((int32_t *)a.data)[1] == INT32_MAX,
        "int64 limits as int32");
  coh_array_free(&a);

  /* Any non-zero byte of a bool is True, as numpy reads it. */
  const unsigned char b1[4] = {0, 1, 7, 255};
  write_npy("bool.npy", 1, 0, "{'descr': '|b1', 'fortran_order': False, 'shape': (4,), }\n", b1,
            sizeof b1);
  CHECK_OK(coh_npy_read(path_of("bool.npy"), &a));
  CHECK(a.dtype == COH_DTYPE_BOOL && a.data && !memcmp(a.data, "\0\1\1\1", 4), "bool bytes");
  coh_array_free(&a);
  CHECK_OK(coh_npy_read_as(path_of("bool.npy"), COH_DTYPE_F32, &a));
  CHECK(a.data && ((float *)a.data)[2] == 1.0f && ((float *)a.data)[0] == 0.0f, "bool as f32");
  coh_array_free(&a);

  /* float16 Inf and NaN; and a target that is not offered. */
  const uint16_t h[3] = {0x7c00, 0xfc00, 0x7e00};
  header_for(header, sizeof header, host_little() ? "<f2" : ">f2", 0, 1, (size_t[]){3});
  write_npy("half_inf.npy", 1, 0, header, h, sizeof h);
  CHECK_OK(coh_npy_read_as(path_of("half_inf.npy"), COH_DTYPE_F32, &a));
  CHECK(a.data && ((float *)a.data)[0] == INFINITY && ((float *)a.data)[1] == -INFINITY &&
            isnan(((float *)a.data)[2]),
        "half Inf/NaN");
  coh_array_free(&a);
  CHECK_FAILS_WITH(coh_npy_read_as(path_of("half_inf.npy"), COH_DTYPE_U8, &a),
                   COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_read_as(NULL, COH_DTYPE_F32, &a), COH_ERROR_INVALID_ARGUMENT);
  CHECK_FAILS_WITH(coh_npy_read_as(path_of("nope.npy"), COH_DTYPE_F32, &a), COH_ERROR_IO);

  /* coh_array_convert: the same checks on an array in memory. */
  coh_array in = {COH_DTYPE_F64, 2, {2, 3}, (void *)over}, out;
  CHECK_FAILS_WITH(coh_array_convert(&in, COH_DTYPE_F32, &out), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "element (0, 2)"), "convert: %s", coh_last_error());
}

/* ---- the streaming reader -------------------------------------------------------------------- */

/* Reads name with the row reader in blocks of `block` rows; compares with coh_npy_read_as. */
static void check_stream(const char *name, int block) {
  coh_array want;
  coh_nystrom_npy_reader *r = NULL;
  CHECK_OK(coh_npy_read_as(path_of(name), COH_DTYPE_F32, &want));
  CHECK_OK(coh_nystrom_npy_open(path_of(name), &r));
  if (!r || !want.data) {
    coh_array_free(&want);
    coh_nystrom_npy_close(&r);
    return;
  }
  int rows, cols, ch;
  coh_nystrom_npy_shape(r, &rows, &cols, &ch);
  const size_t row_floats = (size_t)cols * (size_t)ch;
  CHECK((size_t)rows == want.shape[0] && (size_t)cols == want.shape[1], "%s: shape", name);
  float *got = malloc(sizeof(float) * (size_t)rows * row_floats);
  for (int r0 = 0; r0 < rows; r0 += block) {
    const int count = r0 + block > rows ? rows - r0 : block;
    CHECK_OK(coh_nystrom_npy_read_rows(r, r0, count, got + (size_t)r0 * row_floats));
  }
  CHECK(memcmp(got, want.data, sizeof(float) * (size_t)rows * row_floats) == 0,
        "%s: streamed rows (blocks of %d) differ from coh_npy_read_as", name, block);
  free(got);
  coh_nystrom_npy_close(&r);
  coh_array_free(&want);
}

static void test_streaming(void) {
  static const size_t m1[] = {13, 7}, m3[] = {11, 5, 3};
  for (size_t d = 0; d < NDTYPES; d++)
    for (int fortran = 0; fortran < 2; fortran++)
      for (int big = 0; big < 2; big++) {
        const char *name = write_case(&dtypes[d], 2, m1, fortran, big, 1 + fortran + big);
        check_stream(name, 5);
        check_stream(name, 13); /* the whole matrix: one read even in Fortran order */
        name = write_case(&dtypes[d], 3, m3, fortran, big, 1);
        check_stream(name, 4);
        check_stream(name, 1);
      }
  /* A float64 value beyond float32 at (9, 3): only the block holding row 9 fails, naming it. */
  double v[13 * 7];
  for (size_t i = 0; i < 13 * 7; i++)
    v[i] = (double)i;
  v[3 * 13 + 9] = -1e39; /* Fortran position of (9, 3) */
  char header[128];
  header_for(header, sizeof header, host_little() ? "<f8" : ">f8", 1, 2, m1);
  write_npy("stream_over.npy", 1, 0, header, v, sizeof v);
  coh_nystrom_npy_reader *r = NULL;
  float rows[5 * 7];
  CHECK_OK(coh_nystrom_npy_open(path_of("stream_over.npy"), &r));
  CHECK_OK(coh_nystrom_npy_read_rows(r, 0, 5, rows));
  CHECK(rows[2 * 7 + 1] == (float)(1 * 13 + 2), "Fortran stream value (2, 1): %g", rows[15]);
  CHECK_FAILS_WITH(coh_nystrom_npy_read_rows(r, 5, 5, rows), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "element (9, 3) is -") &&
            strstr(coh_last_error(), "beyond the float32 range") &&
            strstr(coh_last_error(), "stream_over.npy"),
        "stream overflow: %s", coh_last_error());
  coh_nystrom_npy_close(&r);
  /* The stream reader refuses what coh_npy_read refuses, with the same words. */
  write_npy("stream_c8.npy", 1, 0, "{'descr': '<c8', 'fortran_order': False, 'shape': (2, 2)}\n", v,
            32);
  CHECK_FAILS_WITH(coh_nystrom_npy_open(path_of("stream_c8.npy"), &r), COH_ERROR_UNSUPPORTED);
  CHECK(strstr(coh_last_error(), "dtype '<c8' is not supported"), "%s", coh_last_error());
  write_npy("stream_short.npy", 1, 0, "{'descr': '<f4', 'fortran_order': True, 'shape': (4, 4)}\n",
            v, 60);
  CHECK_FAILS_WITH(coh_nystrom_npy_open(path_of("stream_short.npy"), &r), COH_ERROR_BAD_INPUT);
  CHECK(strstr(coh_last_error(), "expected 64 bytes of data"), "%s", coh_last_error());
}

int main(void) {
  if (!make_tmp_root("npy-layouts")) return 1;
  test_every_layout();
  test_conversion_checks();
  test_streaming();
  remove_tree(tmp_root);
  return check_finish("npy-layouts");
}
