/* The polygrid of a polycube (include/coh/polygrid.h): blocks, their face table, boundary nodes. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"
#include "core/error.h"
#include "polygrid/polygrid_internal.h"

void coh_polygrid_free(coh_polygrid *g) {
  if (!g) return;
  free(g->cube_ijk);
  free(g->neighbour);
  free(g->boundary_base);
  free(g->position);
  free(g->boundary_position);
  free(g->boundary_normal);
  memset(g, 0, sizeof *g);
}

coh_status coh_polygrid_from_polycube(const coh_polycube *p, int res, coh_polygrid *out) {
  if (!p || !out || !p->occupied)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid: NULL argument");
  memset(out, 0, sizeof *out);
  if (res < 2 || res > 256)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid: %d cells per cube edge (need 2..256)",
                    res);
  const size_t lattice = (size_t)p->nx * p->ny * p->nz;
  int *block_of = coh_malloc(lattice * sizeof *block_of, "the block map");
  out->cube_ijk = coh_malloc(3 * p->cubes * sizeof(int), "block coordinates");
  out->neighbour = coh_malloc(6 * p->cubes * sizeof(int), "the block face table");
  out->boundary_base = coh_malloc(6 * p->cubes * sizeof(int), "boundary bases");
  if (!block_of || !out->cube_ijk || !out->neighbour || !out->boundary_base) {
    free(block_of);
    coh_polygrid_free(out);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  out->res = res;
  out->cube_size = p->cube_size;
  out->h = p->cube_size / res;
  memcpy(out->origin, p->origin, sizeof out->origin);
  size_t b = 0;
  for (int k = 0; k < p->nz; k++) /* scanline order */
    for (int j = 0; j < p->ny; j++)
      for (int i = 0; i < p->nx; i++) {
        const size_t c = (size_t)i + (size_t)p->nx * ((size_t)j + (size_t)p->ny * k);
        block_of[c] = p->occupied[c] ? (int)b : -1;
        if (!p->occupied[c]) continue;
        out->cube_ijk[3 * b] = i;
        out->cube_ijk[3 * b + 1] = j;
        out->cube_ijk[3 * b + 2] = k;
        b++;
      }
  out->cubes = b;
  out->nodes = b * (size_t)res * res * res;
  const size_t face = (size_t)res * res;
  for (size_t q = 0; q < b; q++)
    for (int d = 0; d < 6; d++) {
      int c[3] = {out->cube_ijk[3 * q], out->cube_ijk[3 * q + 1], out->cube_ijk[3 * q + 2]};
      c[d / 2] += d % 2 ? 1 : -1;
      const int inside =
          c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < p->nx && c[1] < p->ny && c[2] < p->nz;
      const int nb =
          inside ? block_of[(size_t)c[0] + (size_t)p->nx * ((size_t)c[1] + (size_t)p->ny * c[2])]
                 : -1;
      out->neighbour[6 * q + d] = nb;
      out->boundary_base[6 * q + d] = nb >= 0 ? -1 : (int)out->boundary;
      if (nb < 0) out->boundary += face;
    }
  free(block_of);
  if (out->nodes + out->boundary > (size_t)INT32_MAX) {
    coh_polygrid_free(out);
    return coh_fail(COH_ERROR_UNSUPPORTED, "polygrid: more than 2^31 nodes");
  }
  return COH_SUCCESS;
}

void coh_polygrid_node_position(const coh_polygrid *g, size_t n, double *xyz) {
  if (g->position) {
    for (int a = 0; a < 3; a++)
      xyz[a] = g->position[3 * n + (size_t)a];
    return;
  }
  const size_t R = (size_t)g->res, b = n / (R * R * R), l = n % (R * R * R);
  const size_t loc[3] = {l % R, l / R % R, l / (R * R)};
  for (int a = 0; a < 3; a++)
    xyz[a] = g->origin[a] + g->cube_size * g->cube_ijk[3 * b + a] + g->h * (loc[a] + 0.5);
}

void coh_polygrid_face_point(const coh_polygrid *g, size_t b, int d, int f, double *xyz,
                             size_t *node) {
  const size_t R = (size_t)g->res;
  const size_t n = b * R * R * R + coh_polygrid_face_cell(g->res, d, f);
  if (node) *node = n;
  if (g->boundary_position) {
    const size_t i = (size_t)g->boundary_base[6 * b + (size_t)d] + (size_t)f;
    for (int a = 0; a < 3; a++)
      xyz[a] = g->boundary_position[3 * i + (size_t)a];
    return;
  }
  const size_t loc = coh_polygrid_face_cell(g->res, d, f);
  const size_t c[3] = {loc % R, loc / R % R, loc / (R * R)};
  for (int a = 0; a < 3; a++)
    xyz[a] = g->origin[a] + g->cube_size * g->cube_ijk[3 * b + (size_t)a] + g->h * (c[a] + 0.5);
  xyz[d / 2] += (d % 2 ? 0.5 : -0.5) * g->h;
}

void coh_polygrid_boundary_normal(const coh_polygrid *g, size_t b, int d, int f, double *normal) {
  if (g->boundary_normal) {
    const size_t i = (size_t)g->boundary_base[6 * b + (size_t)d] + (size_t)f;
    for (int a = 0; a < 3; a++)
      normal[a] = g->boundary_normal[3 * i + (size_t)a];
    return;
  }
  normal[0] = normal[1] = normal[2] = 0.0;
  normal[d / 2] = d % 2 ? 1.0 : -1.0;
}

void coh_polygrid_boundary_points(const coh_polygrid *g, float *xyz, float *normal) {
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + (size_t)d];
      for (int f = 0; base >= 0 && f < g->res * g->res; f++) {
        const size_t i = (size_t)base + (size_t)f;
        double x[3], n[3];
        coh_polygrid_face_point(g, b, d, f, x, NULL);
        coh_polygrid_boundary_normal(g, b, d, f, n);
        for (int a = 0; a < 3; a++) {
          xyz[3 * i + (size_t)a] = (float)x[a];
          if (normal) normal[3 * i + (size_t)a] = (float)n[a];
        }
      }
    }
}

size_t coh_polygrid_parent_node(const coh_polygrid *f, size_t n) {
  const size_t R = (size_t)f->res, r = R / 2, b = n / (R * R * R), l = n % (R * R * R);
  const size_t x = l % R / 2, y = l / R % R / 2, z = l / (R * R) / 2;
  return b * r * r * r + x + r * (y + r * z);
}

coh_status coh_polygrid_coarsen(const coh_polygrid *f, coh_polygrid *c) {
  memset(c, 0, sizeof *c);
  if (f->res % 2 || f->res < 4)
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "polygrid: cannot coarsen R = %d", f->res);
  const size_t cubes = f->cubes;
  *c = *f;
  c->res = f->res / 2;
  c->h = 2.0 * f->h;
  c->nodes = f->nodes / 8;
  c->boundary = f->boundary / 4;
  c->cube_ijk = coh_malloc(3 * cubes * sizeof(int), "block coordinates");
  c->neighbour = coh_malloc(6 * cubes * sizeof(int), "the block face table");
  c->boundary_base = coh_malloc(6 * cubes * sizeof(int), "boundary bases");
  c->position = c->boundary_position = c->boundary_normal = NULL;
  if (f->position) {
    c->position = coh_calloc(3 * c->nodes, sizeof(float), "coarse positions");
    c->boundary_position = coh_calloc(3 * (c->boundary + 1), sizeof(float), "coarse positions");
    c->boundary_normal = coh_calloc(3 * (c->boundary + 1), sizeof(float), "coarse normals");
  }
  if (!c->cube_ijk || !c->neighbour || !c->boundary_base ||
      (f->position && (!c->position || !c->boundary_position || !c->boundary_normal))) {
    coh_polygrid_free(c);
    return COH_ERROR_OUT_OF_MEMORY;
  }
  memcpy(c->cube_ijk, f->cube_ijk, 3 * cubes * sizeof(int));
  memcpy(c->neighbour, f->neighbour, 6 * cubes * sizeof(int));
  for (size_t k = 0; k < 6 * cubes; k++)
    c->boundary_base[k] = f->boundary_base[k] < 0 ? -1 : f->boundary_base[k] / 4;
  if (!f->position) return COH_SUCCESS;
  for (size_t n = 0; n < f->nodes; n++) {
    const size_t p = coh_polygrid_parent_node(f, n);
    for (int a = 0; a < 3; a++)
      c->position[3 * p + (size_t)a] += f->position[3 * n + (size_t)a] / 8.0f;
  }
  const size_t R = (size_t)f->res;
  for (size_t b = 0; b < cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int fb = f->boundary_base[6 * b + (size_t)d];
      if (fb < 0) continue;
      for (size_t e = 0; e < R * R; e++) {
        const size_t i = (size_t)fb + e;
        const size_t p =
            (size_t)c->boundary_base[6 * b + (size_t)d] + coh_polygrid_face_parent(R, e);
        for (int a = 0; a < 3; a++) {
          c->boundary_position[3 * p + (size_t)a] += f->boundary_position[3 * i + (size_t)a] / 4.0f;
          c->boundary_normal[3 * p + (size_t)a] += f->boundary_normal[3 * i + (size_t)a];
        }
      }
    }
  for (size_t i = 0; i < c->boundary; i++) {
    float *nv = c->boundary_normal + 3 * i;
    const double len = sqrt((double)nv[0] * nv[0] + (double)nv[1] * nv[1] + (double)nv[2] * nv[2]);
    for (int a = 0; len > 0.0 && a < 3; a++)
      nv[a] = (float)(nv[a] / len);
  }
  return COH_SUCCESS;
}

void coh_polygrid_boundary_position(const coh_polygrid *g, size_t bi, double *xyz, size_t *node) {
  const size_t face = (size_t)g->res * (size_t)g->res;
  for (size_t b = 0; b < g->cubes; b++)
    for (int d = 0; d < 6; d++) {
      const int base = g->boundary_base[6 * b + d];
      if (base < 0 || bi < (size_t)base || bi >= (size_t)base + face) continue;
      coh_polygrid_face_point(g, b, d, (int)(bi - (size_t)base), xyz, node);
      return;
    }
}

coh_status coh_polygrid_depths(const coh_polygrid *g, double *depth) {
  size_t *queue = coh_malloc(g->nodes * sizeof *queue, "a queue");
  if (!queue) return COH_ERROR_OUT_OF_MEMORY;
  size_t head = 0, tail = 0;
  for (size_t n = 0; n < g->nodes; n++) {
    depth[n] = -1.0;
    for (int d = 0; d < 6; d++)
      if (coh_polygrid_neighbour(g, n, d) < 0) {
        depth[n] = 0.5 * g->h;
        queue[tail++] = n;
        break;
      }
  }
  while (head < tail) {
    const size_t n = queue[head++];
    for (int d = 0; d < 6; d++) {
      const long m = coh_polygrid_neighbour(g, n, d);
      if (m >= 0 && depth[m] < 0.0) {
        depth[m] = depth[n] + g->h;
        queue[tail++] = (size_t)m;
      }
    }
  }
  free(queue);
  return COH_SUCCESS;
}
