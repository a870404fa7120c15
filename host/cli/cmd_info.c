#include <stdio.h>

#include "cli/cli.h"

static void print_json(const coh_device_info *devs, size_t n) {
  const char *def = "cpu-ref";
  for (size_t i = 0; i < n; i++)
    if (devs[i].is_default) def = devs[i].id;
  printf("{\"default\": ");
  cli_json_string(stdout, def);
  printf(", \"devices\": [");
  for (size_t i = 0; i < n; i++) {
    const coh_device_info *d = &devs[i];
    printf("%s\n  {\"id\": ", i ? "," : "");
    cli_json_string(stdout, d->id);
    printf(", \"platform\": ");
    cli_json_string(stdout, d->platform);
    printf(", \"name\": ");
    cli_json_string(stdout, d->name);
    printf(", \"vendor\": ");
    cli_json_string(stdout, d->vendor);
    printf(", \"version\": ");
    cli_json_string(stdout, d->version);
    printf(", \"type\": ");
    cli_json_string(stdout, d->type);
    printf(", \"compute_units\": %u, \"global_mem_bytes\": %llu, \"max_alloc_bytes\": %llu, "
           "\"local_mem_bytes\": %llu, \"fp64\": %s, \"default\": %s}",
           d->compute_units, (unsigned long long)d->global_mem_bytes,
           (unsigned long long)d->max_alloc_bytes, (unsigned long long)d->local_mem_bytes,
           d->fp64 ? "true" : "false", d->is_default ? "true" : "false");
  }
  printf("\n]}\n");
}

static void print_text(const coh_device_info *devs, size_t n) {
  printf("%-9s %-4s %-11s %-40s %5s %10s %5s  %s\n", "id", "", "type", "name", "CUs", "memory",
         "fp64", "platform / version");
  for (size_t i = 0; i < n; i++) {
    const coh_device_info *d = &devs[i];
    char mem[32] = "-";
    if (d->global_mem_bytes)
      snprintf(mem, sizeof mem, "%.1f GiB", (double)d->global_mem_bytes / (1 << 30));
    printf("%-9s %-4s %-11s %-40.40s %5u %10s %5s  %s / %s\n", d->id, d->is_default ? "*" : "",
           d->type, d->name, d->compute_units, mem, d->fp64 ? "yes" : "no", d->platform,
           d->version);
  }
  printf("\n* default (COH_DEVICE or --device overrides it)\n");
}

int cmd_info(int argc, char **argv) {
  int json = 0;
  const cli_option options[] = {{"json", NULL, NULL, &json, "print JSON instead of a table"}, {0}};
  const cli_command cmd = {"info",
                           "[--json]",
                           "List every OpenCL platform and device, and the cpu-ref back end; mark "
                           "the default.",
                           "The order of cl:N ids is stable on a given machine (platforms sorted "
                           "by name and version).",
                           options,
                           0,
                           0};
  const char *pos[1];
  int npos, rc = cli_parse(&cmd, argc, argv, pos, &npos);
  if (rc >= 0) return rc;
  coh_device_info *devs = NULL;
  size_t n = 0;
  int st = coh_devices_list(&devs, &n);
  if (st != COH_SUCCESS) return cli_report("info", st);
  if (json)
    print_json(devs, n);
  else
    print_text(devs, n);
  coh_devices_free(&devs);
  return 0;
}
