/* Line plots as PNG: lines on a white canvas, a decade grid on a log y axis, the axes' numbers
 * in a small pixel font (no titles: the JSON and docs name the axes and colours). Shared by the
 * CLI and the benchmark programs. */
#ifndef COH_CLI_PLOT_H
#define COH_CLI_PLOT_H

#include "coh/coh.h"

#define CLI_PLOT_W 720
#define CLI_PLOT_H 420
#define CLI_PLOT_MARGIN 48

typedef struct cli_plot {
  coh_image img;
  double x0, x1, y0, y1; /* data range; y in log10 */
  int xlog;
} cli_plot;

static const float CLI_RED[3] = {0.85f, 0.1f, 0.1f}, CLI_BLUE[3] = {0.1f, 0.3f, 0.9f},
                   CLI_GREEN[3] = {0.1f, 0.6f, 0.2f}, CLI_ORANGE[3] = {1.0f, 0.55f, 0.0f},
                   CLI_BLACK[3] = {0.0f, 0.0f, 0.0f}, CLI_GREY[3] = {0.6f, 0.6f, 0.6f};

/* A canvas for x in [x0, x1] (log10 when xlog) and y in whole decades around [ymin, ymax]. */
coh_status cli_plot_open(cli_plot *p, double x0, double x1, int xlog, double ymin, double ymax);
/* A polyline through the points with y > 0 (segments to non-positive y are skipped). */
void cli_plot_series(cli_plot *p, const double *x, const double *y, int n, const float rgb[3]);
/* A small square marker at each point with y > 0. */
void cli_plot_points(cli_plot *p, const double *x, const double *y, int n, const float rgb[3]);
void cli_plot_vertical(cli_plot *p, double x, const float rgb[3]);
/* Writes the PNG (atomically) and frees the canvas. */
coh_status cli_plot_save(cli_plot *p, const char *path);

#endif
