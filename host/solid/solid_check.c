/* Self-check of the solid synthesis ops: the whole pipeline (init, upsample, colour, correct) on
 * the device against cpu-ref, bit for bit, on awkward boxes and both level kinds, plus spatial
 * determinism on the device (a box alone equals the same voxels inside a larger box). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "core/timer.h"
#include "selftest/checks.h"
#include "solid/synth.h"

typedef struct check_case {
  const char *name;
  int exemplar; /* 0: 32x32 RGB pyramid, 1: 40x36 grey stack */
  coh_solid_read_rule rule;
  int use_3d;
  int levels; /* corrected levels (0: all); the sub-pass rule's chain grows fast, keep it short */
  solid_box box;
} check_case;

static const check_case cases[] = {
    {"rgb 7x9x11 jacobi", 0, COH_SOLID_JACOBI, 1, 0, {{-13, 5, -2}, {7, 9, 11}}},
    {"rgb 5x6x4 sub-passes, 2 levels", 0, COH_SOLID_SUBPASSES, 1, 2, {{3, -7, 21}, {5, 6, 4}}},
    {"rgb 9x5x7 2D only", 0, COH_SOLID_JACOBI, 0, 0, {{100, 33, -50}, {9, 5, 7}}},
    {"grey stack 6x7x9", 1, COH_SOLID_JACOBI, 1, 0, {{-1, -1, -1}, {6, 7, 9}}},
};

static void report(coh_check_sink sink, void *user, int *failures, const char *name,
                   const char *metric, double error, double dev_s, double ref_s) {
  coh_check_result r;
  memset(&r, 0, sizeof r);
  snprintf(r.op, sizeof r.op, "%s", "solid.synthesis");
  snprintf(r.case_name, sizeof r.case_name, "%s", name);
  snprintf(r.metric, sizeof r.metric, "%s", metric);
  r.error = error;
  r.tolerance = 0.0;
  r.passed = error == 0.0;
  r.device_seconds = dev_s;
  r.reference_seconds = ref_s;
  if (!r.passed) (*failures)++;
  if (sink) sink(&r, user);
}

static coh_status make_cands(int which, coh_solid_cands **c) {
  coh_image img = {0};
  coh_solid_precompute_params pp;
  coh_solid_precompute_defaults(&pp);
  coh_status st = which == 0 ? coh_solid_example_exemplar(32, 32, 3, 7, &img)
                             : coh_solid_example_exemplar(40, 36, 1, 9, &img);
  if (st == COH_SUCCESS) {
    coh_solid_exemplars ex = {{&img, NULL, NULL}, 0};
    st = coh_solid_precompute(&ex, &pp, c);
  }
  coh_image_free(&img);
  return st;
}

static size_t mismatches(const uint32_t *a, const uint32_t *b, size_t n) {
  size_t m = 0;
  for (size_t i = 0; i < n; i++)
    m += a[3 * i] != b[3 * i] || a[3 * i + 1] != b[3 * i + 1] || a[3 * i + 2] != b[3 * i + 2];
  return m;
}

static coh_status run_case(const check_case *k, const coh_solid_cands *c, coh_ctx *device,
                           coh_ctx *reference, coh_check_sink sink, void *user, int *failures) {
  coh_status st = COH_SUCCESS;
  coh_solid_plan *pd = NULL, *pr = NULL;
  const size_t n = (size_t)k->box.n[0] * (size_t)k->box.n[1] * (size_t)k->box.n[2];
  uint32_t *td = coh_malloc(n * 12, "solid check"), *tr = coh_malloc(n * 12, "solid check");
  uint32_t *big = NULL;
  if (!td || !tr) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  coh_solid_params p;
  coh_solid_params_defaults(&p);
  p.seed = 1234;
  p.rule = k->rule;
  p.use_3d = k->use_3d;
  p.levels = k->levels;
  COH_TRY(st, coh_solid_plan_create(device, c, &p, &pd));
  COH_TRY(st, coh_solid_plan_create(reference, c, &p, &pr));
  COH_TRY(st, solid_synthesize_tile(pd, &k->box, NULL, td, NULL, NULL)); /* builds the kernels */
  double t0 = coh_now_seconds();
  COH_TRY(st, solid_synthesize_tile(pd, &k->box, NULL, td, NULL, NULL));
  double t1 = coh_now_seconds();
  COH_TRY(st, solid_synthesize_tile(pr, &k->box, NULL, tr, NULL, NULL));
  double t2 = coh_now_seconds();
  report(sink, user, failures, k->name, "voxels whose triple differs from cpu-ref",
         (double)mismatches(td, tr, n), t1 - t0, t2 - t1);

  /* The same voxels inside a box grown by 3 on every side, on the device. */
  solid_box bb = k->box;
  for (int a = 0; a < 3; a++) {
    bb.o[a] -= 3;
    bb.n[a] += 6;
  }
  const size_t nb = (size_t)bb.n[0] * (size_t)bb.n[1] * (size_t)bb.n[2];
  big = coh_malloc(nb * 12, "solid check");
  if (!big) {
    st = COH_ERROR_OUT_OF_MEMORY;
    goto cleanup;
  }
  COH_TRY(st, solid_synthesize_tile(pd, &bb, NULL, big, NULL, NULL));
  size_t diff = 0, i = 0;
  for (int z = 0; z < k->box.n[2]; z++)
    for (int y = 0; y < k->box.n[1]; y++)
      for (int x = 0; x < k->box.n[0]; x++, i++) {
        size_t j = (size_t)(x + 3) +
                   (size_t)bb.n[0] * ((size_t)(y + 3) + (size_t)bb.n[1] * (size_t)(z + 3));
        diff += mismatches(td + 3 * i, big + 3 * j, 1);
      }
  char name[64];
  snprintf(name, sizeof name, "%s in a larger box", k->name);
  report(sink, user, failures, name, "voxels that differ from the larger request", (double)diff,
         0.0, 0.0);
cleanup:
  free(td);
  free(tr);
  free(big);
  coh_solid_plan_destroy(&pd);
  coh_solid_plan_destroy(&pr);
  if (st != COH_SUCCESS) coh_fail_context(st, "solid check %s", k->name);
  return st;
}

coh_status coh_solid_check(coh_ctx *device, coh_ctx *reference, coh_check_sink sink, void *user,
                           int *failures) {
  if (!device || !reference || !failures)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "solid check: NULL argument");
  coh_status st = COH_SUCCESS;
  coh_solid_cands *c[2] = {NULL, NULL};
  COH_TRY(st, make_cands(0, &c[0]));
  COH_TRY(st, make_cands(1, &c[1]));
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
    COH_TRY(st, run_case(&cases[i], c[cases[i].exemplar], device, reference, sink, user, failures));
cleanup:
  coh_solid_cands_destroy(&c[0]);
  coh_solid_cands_destroy(&c[1]);
  return st;
}
