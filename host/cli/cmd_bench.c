/* coh bench NAME [ARGS...]: runs the benchmark program bench/bench_NAME of the build tree this coh
 * was built in (benchmarks are not installed), passing ARGS through; its output and exit code
 * are the command's. */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"

int cmd_bench(int argc, char **argv) {
  if (argc < 1 || !strcmp(argv[0], "--help") || !strcmp(argv[0], "-h")) {
    FILE *out = argc < 1 ? stderr : stdout;
    fprintf(out, "usage: coh bench NAME [ARGS...]\n\nRun the benchmark bench/bench_NAME of this "
                 "build (e.g. diffusion, operator), with ARGS\n(bench_NAME --help lists them). "
                 "Benchmarks print ratios; they are not tests.\n  --help                   show "
                 "this help and exit\n");
    return argc < 1 ? 2 : 0;
  }
  for (const char *c = argv[0]; *c; c++)
    if (!((*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') || *c == '_')) {
      fprintf(stderr, "coh bench: '%s' is not a benchmark name (lower-case letters, digits, _)\n",
              argv[0]);
      return 2;
    }
  char self[PATH_MAX], path[PATH_MAX + 64];
  ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) {
    fprintf(stderr, "coh bench: cannot find this program's folder: %s\n", strerror(errno));
    return 3;
  }
  self[len] = '\0';
  char *slash = strrchr(self, '/');
  if (slash) *slash = '\0';
  snprintf(path, sizeof path, "%s/../bench/bench_%s", self, argv[0]);
  if (access(path, X_OK) != 0) {
    fprintf(stderr,
            "coh bench: no benchmark '%s' (looked for %s; benchmarks live in the build "
            "tree, not in an installed coh)\n",
            argv[0], path);
    return 2;
  }
  argv[0] = path;
  execv(path, argv);
  fprintf(stderr, "coh bench: cannot run %s: %s\n", path, strerror(errno));
  return 3;
}
