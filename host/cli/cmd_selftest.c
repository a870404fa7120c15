#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"

typedef struct selftest_output {
  FILE *json; /* NULL: table on stdout */
  int count;
  int failed;
} selftest_output;

static void print_result(const coh_check_result *r, void *user) {
  selftest_output *out = user;
  out->failed += !r->passed;
  if (out->json) {
    fprintf(out->json, "%s\n    {\"op\": ", out->count ? "," : "");
    cli_json_string(out->json, r->op);
    fprintf(out->json, ", \"case\": ");
    cli_json_string(out->json, r->case_name);
    fprintf(out->json, ", \"metric\": ");
    cli_json_string(out->json, r->metric);
    /* JSON has no NaN: a non-finite error is reported as null (and fails). */
    if (isfinite(r->error))
      fprintf(out->json, ", \"error\": %.6g", r->error);
    else
      fprintf(out->json, ", \"error\": null");
    fprintf(out->json,
            ", \"tolerance\": %.6g, \"passed\": %s, \"device_ms\": %.3f, \"reference_ms\": %.3f}",
            r->tolerance, r->passed ? "true" : "false", 1e3 * r->device_seconds,
            1e3 * r->reference_seconds);
  } else {
    if (!out->count)
      printf("%-18s %-30s %11s %11s %-5s %11s %11s  %s\n", "op", "case", "error", "tolerance", "",
             "device ms", "ref ms", "metric");
    printf("%-18s %-30s %11.3g %11.3g %-5s %11.3f %11.3f  %s\n", r->op, r->case_name, r->error,
           r->tolerance, r->passed ? "ok" : "FAIL", 1e3 * r->device_seconds,
           1e3 * r->reference_seconds, r->metric);
  }
  out->count++;
}

int cmd_selftest(int argc, char **argv) {
  const char *device = NULL;
  int json = 0, profile = 0;
  const cli_option options[] = {
      {"device", "D", &device, NULL,
       "cl:N, cl:TEXT or cpu-ref (default: $COH_DEVICE, else the default)"},
      {"json", NULL, NULL, &json, "print the results as JSON"},
      {"profile", NULL, NULL, &profile, "print a per-op timing table at the end"},
      {0}};
  const cli_command cmd = {
      "selftest",
      "[--device D] [--json] [--profile]",
      "Run every registered op on the device against its cpu-ref twin on awkward sizes, and "
      "check properties that need no reference. Exits 3 when a result is outside its op's "
      "stated tolerance.",
      NULL,
      options,
      0,
      0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_ctx *ctx = NULL;
  if ((rc = cli_open_context("selftest", device, profile, &ctx))) return rc;
  const coh_device_info *d = coh_ctx_device(ctx);
  selftest_output out = {json ? stdout : NULL, 0, 0};
  if (json) {
    printf("{\"device\": ");
    cli_json_string(stdout, d->id);
    printf(", \"device_name\": ");
    cli_json_string(stdout, d->name);
    printf(", \"results\": [");
  } else {
    printf("self-check on %s (%s) against cpu-ref\n\n", d->id, d->name);
  }
  int st = coh_selftest_run(ctx, print_result, &out);
  if (json)
    printf("\n  ], \"passed\": %d, \"failed\": %d}\n", out.count - out.failed, out.failed);
  else
    printf("\n%d checks, %d passed, %d failed\n", out.count, out.count - out.failed, out.failed);
  fflush(stdout);
  rc = st == COH_SUCCESS ? 0 : cli_report("selftest", st);
  coh_ctx_destroy(&ctx);
  return rc;
}
