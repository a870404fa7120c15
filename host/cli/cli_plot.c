/* Line plots as PNG (cli_plot.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

/* A 3 x 5 pixel font for the axis numbers (rows top to bottom, 3 bits each, high bit left). */
static const char GLYPHS[] = "0123456789.-e+";
static const unsigned char FONT[][5] = {
    {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
    {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7},
    {0, 0, 0, 0, 2}, {0, 0, 7, 0, 0}, {0, 7, 7, 4, 7}, {0, 2, 7, 2, 0}};
#define SCALE 2 /* font pixels per glyph pixel */

/* Text at (x, y) = its top-left corner, or right-aligned / centred on x (align 1 / 2). */
static void text(cli_plot *p, int x, int y, const char *s, int align) {
  int len = 0;
  for (const char *c = s; *c; c++)
    len++;
  const int w = len * 4 * SCALE - SCALE;
  x -= align == 1 ? w : align == 2 ? w / 2 : 0;
  for (int i = 0; s[i]; i++) {
    const char *g = strchr(GLYPHS, s[i]);
    if (!g) continue;
    const unsigned char *rows = FONT[g - GLYPHS];
    for (int r = 0; r < 5; r++)
      for (int b = 0; b < 3; b++)
        if (rows[r] >> (2 - b) & 1)
          for (int dy = 0; dy < SCALE; dy++)
            for (int dx = 0; dx < SCALE; dx++)
              pixel(p, x + (4 * i + b) * SCALE + dx, y + r * SCALE + dy, CLI_BLACK);
  }
}

/* A decade's label: 1e-3, 1, 10, 1e5. */
static void decade_label(int d, char *out, size_t size) {
  if (d >= 0 && d <= 2)
    snprintf(out, size, "%d", d == 0 ? 1 : d == 1 ? 10 : 100);
  else
    snprintf(out, size, "1e%d", d);
}

/* A tick step of 1, 2 or 5 times a power of ten giving about five ticks over span (> 0). */
static double nice_step(double span) {
  const double raw = span / 5.0, decade = pow(10.0, floor(log10(raw))), f = raw / decade;
  return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * decade;
}

/* Numbers along both axes: decades on log axes, round numbers on a linear x axis. */
static void axis_labels(cli_plot *p) {
  char label[32];
  for (double d = p->y0; d <= p->y1; d += 1.0) {
    const int y = (int)lround(PH - PM - (d - p->y0) / (p->y1 - p->y0) * (PH - 2 * PM));
    decade_label((int)d, label, sizeof label);
    text(p, PM - 4, y - 5, label, 1);
  }
  if (p->xlog) {
    for (double d = ceil(p->x0); d <= p->x1 + 1e-9; d += 1.0) {
      const int x = (int)lround(PM + (d - p->x0) / (p->x1 - p->x0) * (PW - 2 * PM));
      decade_label((int)d, label, sizeof label);
      text(p, x, PH - PM + 6, label, 2);
      for (int t = 0; t < 5; t++)
        pixel(p, x, PH - PM - t, CLI_BLACK);
    }
  } else { /* round numbers: multiples of a 1, 2 or 5 times a power of ten */
    const double step = nice_step(p->x1 - p->x0);
    for (double v = ceil(p->x0 / step - 1e-9) * step; v <= p->x1 + 1e-9 * step; v += step) {
      const int x = (int)lround(PM + (v - p->x0) / (p->x1 - p->x0) * (PW - 2 * PM));
      snprintf(label, sizeof label, "%.6g", fabs(v) < 1e-9 * step ? 0.0 : v);
      text(p, x, PH - PM + 6, label, 2);
      for (int t = 0; t < 5; t++)
        pixel(p, x, PH - PM - t, CLI_BLACK);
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
  axis_labels(p);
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
