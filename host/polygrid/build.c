/* A polygrid built from a mesh with the cube size chosen (include/coh/polygrid.h): the largest
 * size whose polycube keeps the mesh's topology and whose fit is valid, the resolution lowered
 * to stay within the node budget. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "coh/polygrid.h"
#include "core/error.h"
#include "polycube_internal.h"

coh_polygrid_build_options coh_polygrid_build_defaults(void) {
  coh_polygrid_build_options o;
  memset(&o, 0, sizeof o);
  o.res = 8;
  o.max_nodes = 250000;
  o.fit = coh_polygrid_fit_defaults();
  return o;
}

/* R = want, or the largest multiple of 4 below it, or 2 (so that the hierarchy keeps its levels)
 * whose nodes fit the budget; 0 when none does. */
static int res_within(const coh_polycube *p, int want, size_t max_nodes) {
  coh_polycube_topology t;
  if (coh_polycube_topology_check(p, &t) != COH_SUCCESS) return 0;
  for (int r = want; r >= 2; r--) {
    if (r != want && r % 4 && r != 2) continue;
    const double nodes = (double)p->cubes * r * r * r + (double)t.faces * r * r;
    if (nodes <= (double)max_nodes) return r;
  }
  return 0;
}

static double largest_extent(const coh_mesh *m) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (size_t v = 0; v < m->vertex_count; v++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], m->positions[3 * v + a]);
      hi[a] = fmax(hi[a], m->positions[3 * v + a]);
    }
  return fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
}

/* One cube size: polycube, resolution, polygrid, fit. COH_ERROR_BAD_INPUT when the topology or
 * the fit fails at this size (or the budget is passed: *over set), else success or a hard error. */
static coh_status try_size(const coh_mesh *mesh, double size, const coh_polygrid_build_options *o,
                           coh_polycube *pc, coh_polygrid *g, coh_polygrid_build_report *r,
                           int *over) {
  *over = 0;
  coh_status st = polycube_from_checked_mesh(mesh, size, pc);
  r->sizes_tried++;
  if (st == COH_ERROR_BAD_INPUT && 8.0 * (double)pc->cubes > (double)o->max_nodes) {
    /* smaller cubes only make more: no size under the budget is left to try */
    *over = 1;
    char why[768];
    snprintf(why, sizeof why, "%s", coh_last_error());
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid build: no cube size keeps the mesh's topology within %zu nodes: at "
                  "%g, %zu cubes (more than the budget even at R 2), still %s",
                  o->max_nodes, size, pc->cubes, why);
  }
  if (st != COH_SUCCESS) return st;
  r->sizes_keeping_topology++;
  const int res = res_within(pc, o->res, o->max_nodes);
  if (!res) {
    *over = 1;
    st = coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid build: cubes of size %g keep the mesh's topology, but %zu of them "
                  "make more than %zu nodes even at R 2: raise --max-nodes",
                  size, pc->cubes, o->max_nodes);
  }
  if (st == COH_SUCCESS) st = coh_polygrid_from_polycube(pc, res, g);
  if (st == COH_SUCCESS) st = coh_polygrid_fit_to_mesh(g, mesh, &o->fit, &r->fit);
  if (st == COH_SUCCESS) {
    r->cube_size = size;
    r->res = res;
    return st;
  }
  coh_polygrid_free(g);
  coh_polycube_free(pc);
  return st;
}

coh_status coh_polygrid_build(const coh_mesh *mesh, const coh_polygrid_build_options *opt,
                              coh_polycube *pc, coh_polygrid *g, coh_polygrid_build_report *r) {
  if (!mesh || !pc || !g || !r) return coh_fail(COH_ERROR_INVALID_ARGUMENT, "build: NULL argument");
  memset(pc, 0, sizeof *pc);
  memset(g, 0, sizeof *g);
  memset(r, 0, sizeof *r);
  coh_polygrid_build_options o = opt ? *opt : coh_polygrid_build_defaults();
  if (!o.max_nodes) o.max_nodes = 250000;
  if (o.res < 2 || o.res > 256 || !(o.cube_size >= 0.0) || !isfinite(o.cube_size))
    return coh_fail(COH_ERROR_INVALID_ARGUMENT, "build: R %d, cube size %g", o.res, o.cube_size);
  int over = 0;
  coh_status st = coh_polycube_check_mesh(mesh);
  if (st != COH_SUCCESS) return st;
  r->automatic = o.cube_size == 0.0;
  if (o.cube_size > 0.0) return try_size(mesh, o.cube_size, &o, pc, g, r, &over);
  const double extent = largest_extent(mesh);
  if (!(extent > 0.0) || !isfinite(extent))
    return coh_fail(COH_ERROR_BAD_INPUT, "polygrid build: the mesh has extent %g", extent);
  char last[1024] = "";
  double smallest = extent;
  /* n = 1, 2, ... 16, then steps of an eighth: the polycube's cubes grow as n^3; a lattice past
   * 2^26 cubes (COH_ERROR_INVALID_ARGUMENT) ends the search */
  for (int n = 1; n <= 4096; n += n < 16 ? 1 : n / 8) {
    st = try_size(mesh, extent / n, &o, pc, g, r, &over);
    if (st == COH_ERROR_INVALID_ARGUMENT && r->sizes_tried > 1) break;
    if (st != COH_ERROR_BAD_INPUT || over) return st;
    snprintf(last, sizeof last, "%s", coh_last_error());
    smallest = extent / n;
  }
  return coh_fail(COH_ERROR_BAD_INPUT,
                  "polygrid build: no cube size down to %g keeps the mesh's topology and fits "
                  "(%d sizes tried, %d kept the topology; the last: %s)",
                  smallest, r->sizes_tried, r->sizes_keeping_topology, last);
}
