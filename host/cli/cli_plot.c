/* Line plots as PNG (cli_plot.h). */
#include <math.h>
#include <stdlib.h>

#include "cli/cli_plot.h"

#define PW CLI_PLOT_W
#define PH CLI_PLOT_H
#define PM CLI_PLOT_MARGIN

static void pixel(cli_plot *p, int x, int y, const float rgb[3]) {
  if (x < 0 || y < 0 || x >= PW || y >= PH) return;
  for (int c = 0; c < 3; c++)
    p->img.pixels[((size_t)y * PW + (size_t)x) * 3 + (size_t)c] = rgb[c];
}

static void map(const cli_plot *p, double x, double y, double *px, double *py) {
  const double xv = p->xlog ? log10(x) : x, yv = log10(y);
  *px = PM + (xv - p->x0) / (p->x1 - p->x0) * (PW - 2 * PM);
  *py = PH - PM - (yv - p->y0) / (p->y1 - p->y0) * (PH - 2 * PM);
}

static void line(cli_plot *p, double ax, double ay, double bx, double by, const float rgb[3]) {
  const int steps = (int)(fabs(bx - ax) + fabs(by - ay)) + 1;
  for (int s = 0; s <= steps; s++) {
    const double t = (double)s / steps;
    const int x = (int)lround(ax + t * (bx - ax)), y = (int)lround(ay + t * (by - ay));
    for (int d = -1; d <= 1; d++) {
      pixel(p, x + d, y, rgb);
      pixel(p, x, y + d, rgb);
    }
  }
}

coh_status cli_plot_open(cli_plot *p, double x0, double x1, int xlog, double ymin, double ymax) {
  coh_status st = coh_image_alloc(&p->img, PW, PH, 3);
  if (st != COH_SUCCESS) return st;
  for (size_t e = 0; e < (size_t)PW * PH * 3; e++)
    p->img.pixels[e] = 1.0f;
  p->xlog = xlog;
  p->x0 = xlog ? log10(x0) : x0;
  p->x1 = xlog ? log10(x1) : x1;
  if (!(p->x1 > p->x0)) p->x1 = p->x0 + 1;
  p->y0 = floor(log10(ymin));
  p->y1 = ceil(log10(ymax));
  if (!(p->y1 > p->y0)) p->y1 = p->y0 + 1;
  const float grey[3] = {0.8f, 0.8f, 0.8f};
  for (double d = p->y0; d <= p->y1; d += 1.0) { /* a grid line per decade */
    const double y = PH - PM - (d - p->y0) / (p->y1 - p->y0) * (PH - 2 * PM);
    for (int x = PM; x < PW - PM; x++)
      pixel(p, x, (int)lround(y), grey);
  }
  for (int x = PM; x < PW - PM; x++) {
    pixel(p, x, PH - PM, CLI_BLACK);
    pixel(p, x, PM, CLI_BLACK);
  }
  for (int y = PM; y <= PH - PM; y++) {
    pixel(p, PM, y, CLI_BLACK);
    pixel(p, PW - PM, y, CLI_BLACK);
  }
  return COH_SUCCESS;
}

void cli_plot_series(cli_plot *p, const double *x, const double *y, int n, const float rgb[3]) {
  for (int i = 0; i + 1 < n; i++) {
    if (!(y[i] > 0) || !(y[i + 1] > 0)) continue;
    double ax, ay, bx, by;
    map(p, x[i], y[i], &ax, &ay);
    map(p, x[i + 1], y[i + 1], &bx, &by);
    line(p, ax, ay, bx, by, rgb);
  }
}

void cli_plot_points(cli_plot *p, const double *x, const double *y, int n, const float rgb[3]) {
  for (int i = 0; i < n; i++) {
    if (!(y[i] > 0)) continue;
    double px, py;
    map(p, x[i], y[i], &px, &py);
    for (int dy = -3; dy <= 3; dy++)
      for (int dx = -3; dx <= 3; dx++)
        pixel(p, (int)lround(px) + dx, (int)lround(py) + dy, rgb);
  }
}

void cli_plot_vertical(cli_plot *p, double x, const float rgb[3]) {
  double px, py;
  map(p, x, pow(10.0, p->y0), &px, &py);
  line(p, px, PM, px, PH - PM, rgb);
}

coh_status cli_plot_save(cli_plot *p, const char *path) {
  coh_status st = coh_image_write(path, &p->img, 0);
  coh_image_free(&p->img);
  return st;
}
