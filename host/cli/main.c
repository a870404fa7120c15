/* coh: the command-line face of the engine, one subcommand per job, thin over the library. */
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"

typedef struct subcommand {
  const char *name;
  int (*run)(int argc, char **argv);
  const char *summary;
} subcommand;

static const subcommand subcommands[] = {
    {"info", cmd_info, "list OpenCL platforms and devices, and cpu-ref; mark the default"},
    {"convert", cmd_convert, "convert between .npy, EXR and PNG/JPEG/TIFF (volume slices too)"},
    {"selftest", cmd_selftest, "run every op on a device against its cpu-ref twin"},
    {"demo", cmd_demo, "the engine's jobs on embedded defaults, outputs under results/"},
    {"diffuse", cmd_diffuse, "solve the diffusion equation on a grid: fluence, radiance, R_d"},
    {"bench", cmd_bench, "run a benchmark of this build (bench/bench_NAME), e.g. diffusion"},
    {"nystrom", cmd_nystrom, "kernel Nystrom light transport: estimate, reconstruct, relight"},
    {"solid", cmd_solid, "lazy solid texture synthesis: candidates, volumes, cuts, surfaces"},
    {"polygrid", cmd_polygrid, "polygrids in object volumes (so far: polycubes and their solve)"},
    {"render", cmd_render, "render a coloured mesh from a camera to PNG or EXR"},
    {"inverse", cmd_inverse, "acquire kappa, mu volumes from measurements (inverse diffusion)"},
};
#define SUBCOMMAND_COUNT (sizeof subcommands / sizeof subcommands[0])

static void print_help(FILE *out) {
  fprintf(out,
          "usage: coh COMMAND [options]\n\n"
          "Coherence %s: OpenCL compute engine for the appearance of translucent materials.\n\n"
          "commands:\n",
          coh_version());
  for (unsigned i = 0; i < SUBCOMMAND_COUNT; i++)
    fprintf(out, "  %-10s %s\n", subcommands[i].name, subcommands[i].summary);
  fprintf(out,
          "\n'coh COMMAND --help' describes a command's options.\n\n"
          "environment:\n"
          "  COH_DEVICE       default device: cl:N, cl:TEXT (name contains TEXT) or cpu-ref\n"
          "  COH_PROFILE=1    print a per-op timing table when a context is destroyed\n"
          "  COH_KERNEL_DIR   load the kernel .cl files from this folder instead of the "
          "embedded copies\n"
          "  COH_OIIO_MODULE  the image codec module libcoh_oiio.so (default: beside libcoh)\n"
          "  COH_MAX_ALLOC_BYTES  cap one buffer below the device's CL_DEVICE_MAX_MEM_ALLOC_SIZE\n"
          "                   (work is split into chunks under it)\n"
          "  POCL_CACHE_DIR   PoCL's kernel cache (set to a private folder if unset and the\n"
          "                   default is not writable)\n\n"
          "exit codes:\n"
          "  0  success\n"
          "  2  bad usage or bad input: an option value or file that cannot be processed (not\n"
          "     a decimal number, out of range, NaN/Inf, a header the file size cannot hold, a\n"
          "     size too large for what the input asks, a device this machine lacks, a file\n"
          "     that cannot be read or written); the message names the input and the limit\n"
          "  3  the device, the runtime or the system failed (OpenCL, kernel build, memory\n"
          "     for a request within limits, a self-check, an internal error)\n");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    print_help(stderr);
    return 2;
  }
  const char *name = argv[1];
  if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0 || strcmp(name, "help") == 0) {
    print_help(stdout);
    return 0;
  }
  if (strcmp(name, "--version") == 0) {
    printf("coh %s\n", coh_version());
    return 0;
  }
  for (unsigned i = 0; i < SUBCOMMAND_COUNT; i++)
    if (strcmp(name, subcommands[i].name) == 0) return subcommands[i].run(argc - 2, argv + 2);
  fprintf(stderr, "coh: unknown command '%s' (coh --help lists them)\n", name);
  return 2;
}
