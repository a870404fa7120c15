/* Polygrids in object volumes (thesis §6.4.1; docs/polygrid.md). This first part builds the
 * polycube that approximates an object: from a closed mesh by voxelisation at a chosen cube size,
 * keeping the mesh's topology (a genus-2 mesh gives a polycube with two holes), or from an
 * explicit list of cubes. The regular grids inside the cubes, their packing and the relaxation
 * come next (issue 5). */
#ifndef COH_POLYGRID_H
#define COH_POLYGRID_H

#include <stddef.h>

#include "coh/context.h"
#include "coh/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Cubes on a lattice: cube (i, j, k) spans origin + cube_size * [i, i+1] x [j, j+1] x [k, k+1]
 * (mesh units); occupied[i + nx (j + ny k)] is 1 for a cube of the polycube. */
typedef struct coh_polycube {
  int nx, ny, nz;
  double origin[3];
  double cube_size;
  unsigned char *occupied;
  size_t cubes; /* occupied cubes */
  /* from_mesh: cubes beyond those whose centres are inside (kept to hold the topology, or added
   * to mend edge or corner contacts), the face-connected pieces they form, and the mended ones */
  size_t added_cubes, thickened_parts, mended_cubes;
} coh_polycube;

/* The topology of the polycube's boundary surface (the union of its closed cubes). */
typedef struct coh_polycube_topology {
  size_t faces, edges, vertices; /* boundary squares, their edges and corners */
  size_t non_manifold_edges;     /* edges of four boundary squares (cubes meeting at an edge) */
  size_t non_manifold_vertices;  /* corners where the surface is not a disc (cubes touching at a
                                    corner or pinched) */
  size_t components;             /* connected pieces of solid (face-adjacent cubes) */
  long euler_characteristic;     /* V - E + F of the boundary surface */
  long genus;                    /* sum of genera: components - chi / 2 (when manifold) */
} coh_polycube_topology;

/* Voxelises a closed, unpinched mesh (coh_mesh_require_closed, coh_mesh_split_pinches) with
 * cubes of cube_size on a lattice centred on its bounding box (exactly extent / size cubes when
 * the size divides the extent): the cubes whose centres are inside (ray parity along the three
 * axes, majority of the three) and every cube the surface touches, then the outside cubes next
 * to a centre-inside cube carved away while each removal keeps the union's homotopy type and a
 * manifold boundary, so thin parts stay at least a cube thick and every surface point within a
 * cube of the polycube (host/polygrid/polycube_carve.c); contacts left at an edge or a
 * corner are mended by adding a cube. Then checks the topology: the polycube's boundary must be
 * a manifold surface with the mesh's Euler characteristic and component count — what the cover
 * cannot give where parts of the mesh are closer than a cube — else COH_ERROR_BAD_INPUT saying
 * what differs and that a smaller cube size is needed. */
COH_API coh_status coh_polycube_from_mesh(const coh_mesh *mesh, double cube_size,
                                          coh_polycube *out);
/* The refusals of coh_polycube_from_mesh that no cube size cures, each COH_ERROR_BAD_INPUT naming
 * the first offender and its position: open or non-manifold edges, pinched vertices, triangles
 * crossing each other, a mesh wound inside out. */
COH_API coh_status coh_polycube_check_mesh(const coh_mesh *mesh);
/* From count cubes (3 ints each: i, j, k >= 0), duplicates refused. */
COH_API coh_status coh_polycube_from_list(const int *ijk, size_t count, double cube_size,
                                          const double origin[3], coh_polycube *out);
COH_API coh_status coh_polycube_topology_check(const coh_polycube *polycube,
                                               coh_polycube_topology *out);
/* The boundary surface as a closed triangle mesh (two triangles per boundary square, outward
 * counter-clockwise), for PLY output and pictures. */
COH_API coh_status coh_polycube_surface(const coh_polycube *polycube, coh_mesh *out);
COH_API void coh_polycube_free(coh_polycube *polycube);

/* ---- The polygrid of a polycube (axis-aligned: before the mapping to the object surface) ----
 *
 * Every cube holds R x R x R cells of edge h = cube_size / R; a node at each cell centre
 * ("interior nodes"), and a boundary node at the centre of every cell face on the polycube's
 * surface, linked to exactly one interior node: its cell, at d = h/2 along the inward normal.
 * Packing (Fig. 6.7): cubes in scanline order, each an R-slice block of R x R, so node
 * b R^3 + z R^2 + y R + x; neighbours inside a block are at offsets 1, R, R^2, across a cube face
 * through a 6-entry table per cube (no per-node connectivity); the boundary nodes of a cube face
 * without a neighbour are R x R consecutive entries at a per-cube-face base. */
typedef struct coh_polygrid {
  int res;          /* R */
  double h;         /* cell edge */
  double origin[3]; /* of the polycube lattice */
  double cube_size;
  size_t cubes;       /* blocks */
  int *cube_ijk;      /* 3 per block */
  int *neighbour;     /* 6 per block (-x, +x, -y, +y, -z, +z): a block, or -1 (surface) */
  int *boundary_base; /* 6 per block: the first boundary node of that face, or -1 */
  size_t nodes;       /* cubes * R^3 */
  size_t boundary;    /* boundary nodes */
  /* Geometry once fitted to an object (coh_polygrid_fit_to_mesh), NULL while axis-aligned: */
  float *position;          /* 3 per node */
  float *boundary_position; /* 3 per boundary node, on the surface */
  float *boundary_normal;   /* 3 per boundary node, outward, unit */
} coh_polygrid;

COH_API coh_status coh_polygrid_from_polycube(const coh_polycube *polycube, int res,
                                              coh_polygrid *out);
COH_API void coh_polygrid_free(coh_polygrid *grid);
/* Cell centre of node n and the position of boundary node b (3 doubles each). */
COH_API void coh_polygrid_node_position(const coh_polygrid *grid, size_t n, double *xyz);
/* Every boundary node's position and outward normal (3 floats each; normal may be NULL). */
COH_API void coh_polygrid_boundary_points(const coh_polygrid *grid, float *xyz, float *normal);
COH_API void coh_polygrid_boundary_position(const coh_polygrid *grid, size_t b, double *xyz,
                                            size_t *node);

/* ---- Fitting the polygrid to the object (§6.4.1, Fig. 6.5 d-f; docs/polygrid.md) ----
 * 1. every boundary node is projected onto the mesh: the nearer hit along its polycube face's
 *    normal (either way, within one cube) where the surface faces the same way, else the
 *    closest surface point; its normal is the interpolated vertex normal there;
 * 2. evened out: even_iterations times (default 8 + R^2 / 2: fewer leave the projection of the
 *    polycube's steps folded), half a step towards the mean of its surface neighbours and back
 *    onto the surface (closest point);
 * 3. the first interior layer (cells with a boundary node) at d = first_layer x the mean distance
 *    between connected boundary nodes along the inward normal (a cell with several boundary
 *    nodes: the mean of their points);
 * 4. the other interior nodes: their displacement from the polycube smoothed (Gauss-Seidel
 *    Laplacian, smooth_iterations), then variance_iterations gradient steps on the thesis'
 *    sum over interior nodes of the variance of their link lengths;
 * 5. validity: cells whose local frame (the vectors between opposite neighbours) has a
 *    non-positive determinant are repaired by smoothing them and their neighbours (8 rounds).
 *    The link weights are positive whatever the shape (they come from lengths), so the system
 *    stays an M-matrix and the relaxation converges; inverted cells are only less accurate.
 *    Degenerate links, or more than max_invalid_fraction of the nodes still inverted or boundary
 *    nodes not outside their cell, make the fit fail with COH_ERROR_BAD_INPUT and the counts;
 *    fewer are reported (report.validity). */
typedef struct coh_polygrid_fit_options {
  int even_iterations;         /* 0: 8 + R^2 / 2 */
  double first_layer;          /* 0.1 (the thesis' one tenth) */
  int smooth_iterations;       /* 400 */
  int variance_iterations;     /* 20 */
  double max_invalid_fraction; /* 0.01 */
} coh_polygrid_fit_options;
COH_API coh_polygrid_fit_options coh_polygrid_fit_defaults(void);

typedef struct coh_polygrid_validity {
  size_t inverted;         /* interior nodes whose local frame is not positively oriented */
  size_t inward_boundary;  /* boundary nodes not outside their cell along their normal */
  size_t degenerate;       /* links shorter than 1e-6 h */
  double min_weight_ratio; /* smallest link weight / largest (unit kappa): > 0 when valid */
  double max_aspect;       /* largest ratio of a node's longest to shortest link */
} coh_polygrid_validity;
COH_API coh_status coh_polygrid_validity_check(const coh_polygrid *grid,
                                               coh_polygrid_validity *out);

typedef struct coh_polygrid_fit_report {
  int even_iterations;
  double boundary_spacing; /* mean distance between connected boundary nodes */
  double first_layer;      /* d */
  size_t first_layer_nodes;
  double variance_before, variance_after; /* the placement objective, before and after step 4's
                                             gradient steps */
  size_t inverted_before_repair;
  coh_polygrid_validity validity;
  double seconds;
} coh_polygrid_fit_report;
/* Fits grid (axis-aligned, from coh_polygrid_from_polycube) to the closed mesh of its polycube;
 * options NULL: the defaults. On failure the grid stays axis-aligned. */
COH_API coh_status coh_polygrid_fit_to_mesh(coh_polygrid *grid, const coh_mesh *mesh,
                                            const coh_polygrid_fit_options *options,
                                            coh_polygrid_fit_report *report);

/* ---- Building from a mesh, with the cube size chosen (docs/polygrid.md) ----
 * coh_polygrid_build: the mesh's polycube at cube_size (or, with cube_size 0, the largest size
 * E / n, n = 1, 2, ..., E the mesh's largest extent, whose polycube keeps the topology and whose
 * fit is valid), its polygrid at res — lowered, at least to 2, where res would pass max_nodes
 * (interior + boundary nodes) — fitted to the mesh. Fails with COH_ERROR_BAD_INPUT naming the
 * size the topology first holds at where no size under the budget builds, or, once a rejected
 * polycube has more cubes than the budget allows at R 2, the size where the search stopped. */
typedef struct coh_polygrid_build_options {
  double cube_size; /* mesh units; 0: automatic */
  int res;          /* cells per cube edge, 2..256 */
  size_t max_nodes; /* 0: 250,000 */
  coh_polygrid_fit_options fit;
} coh_polygrid_build_options;
COH_API coh_polygrid_build_options coh_polygrid_build_defaults(void);

typedef struct coh_polygrid_build_report {
  double cube_size;           /* given or chosen */
  int automatic;              /* chosen */
  int res;                    /* used */
  int sizes_tried;            /* cube sizes voxelised */
  int sizes_keeping_topology; /* of those, the ones whose polycube kept the topology */
  coh_polygrid_fit_report fit;
} coh_polygrid_build_report;
COH_API coh_status coh_polygrid_build(const coh_mesh *mesh, const coh_polygrid_build_options *opt,
                                      coh_polycube *polycube, coh_polygrid *grid,
                                      coh_polygrid_build_report *report);

/* A light for a grid fitted to a mesh: directional (`vector` = the direction of travel,
 * `power` = the irradiance E on a surface facing it) or a point (`vector` = its position,
 * `power` = its intensity I, so E = I / r^2 at normal incidence). q_b = 4 E cos(theta) /
 * (1 - F_dr) from the boundary node's normal; 0 where the ray to the light hits the mesh (the
 * shadow test against the mesh, the first pass of §6.4). */
typedef struct coh_polygrid_light {
  int point; /* 0: directional */
  double vector[3];
  double power;
} coh_polygrid_light;
COH_API coh_status coh_polygrid_mesh_light(const coh_polygrid *grid, const coh_mesh *mesh, double C,
                                           const coh_polygrid_light *light, float *q);

/* The polygrid file (docs/polygrid.md "File"): the cubes, R, and the fitted geometry, with the
 * mesh it was fitted to; written atomically. */
COH_API coh_status coh_polygrid_save(const char *path, const coh_polygrid *grid,
                                     const coh_mesh *mesh);
/* Reads a file of coh_polygrid_save: malformed, truncated or inconsistent files are
 * COH_ERROR_BAD_INPUT naming the file and the field. mesh may be NULL. */
COH_API coh_status coh_polygrid_load(const char *path, coh_polygrid *grid, coh_mesh *mesh);

/* ---- Diffusion on a polygrid: a plan (coefficients of every level on the device), solves ----
 *
 * Two forms of the equation (docs/polygrid.md):
 *   COH_POLYGRID_CONSERVATIVE: div(kappa grad phi) - mu phi + s = 0, the regular-grid solver's
 *     equation (eq. 6.2), with the harmonic mean of kappa on each link;
 *   COH_POLYGRID_PHI_PRIME: the thesis' polygrid equation 6.9, laplacian(kappa phi) - mu phi + s
 *     = 0, relaxed in phi' = kappa phi (§6.4.2). The two agree for homogeneous material.
 * Link weights (host/polygrid/coefficients.c): node p's edge vector along its local axis a is
 *   e_a = (x_+a - x_p) / 2 + (x_p - x_-a) / 2, a boundary neighbour's vector counted whole (it
 * sits on the surface, half a cell out on the axis-aligned grid); the area across a is
 * A_a = |e_b x e_c|, the volume V = |det(e_x, e_y, e_z)|; link p-q along a:
 * w = K (A_a(p) + A_a(q)) / (2 |x_p - x_q|); to a boundary node b: w = K A_b / d with d =
 * |x_p - x_b| and A_b the parallelogram of b's neighbours on its face (half the span on each of
 * the face's lines, one-sided at the face's edge); K the face kappa (conservative) or 1 (phi').
 * On an axis-aligned grid of cell h this is h kappa_pq and 2 h kappa_p: the regular-grid
 * operator. The engine's Robin condition phi + 2 C kappa dphi/dn = q (q = 4 L_i / (1 - F_dr))
 * gives phi_b = (2 C kappa_p phi_p + d q) / (2 C kappa_p + d) (the thesis' boundary update with
 * the engine's radiometric factor). Jacobi sweeps with ping-pong buffers, interior nodes then
 * boundary nodes (ops polygrid.relax_interior and polygrid.relax_boundary, OpenCL and cpu-ref). */
typedef enum coh_polygrid_form {
  COH_POLYGRID_CONSERVATIVE = 0,
  COH_POLYGRID_PHI_PRIME = 1
} coh_polygrid_form;

typedef enum coh_polygrid_scheme {
  COH_POLYGRID_FLAT = 0,         /* the finest level alone */
  COH_POLYGRID_HIERARCHICAL = 1, /* coarse to fine (§6.4.3), every node relaxed */
  COH_POLYGRID_ADAPTIVE = 2      /* coarse to fine, nodes below per-level depths fixed */
} coh_polygrid_scheme;

typedef struct coh_polygrid_plan coh_polygrid_plan;

/* The hierarchy (§6.4.3): the finest grid and levels - 1 coarser ones with R/2, R/4, ... cells
 * per cube (R divisible by 2^(levels-1)); a coarse node's position, kappa, mu and source are the
 * means of its 8 children, a coarse boundary node's position and normal of its 2 x 2. kappa, mu
 * (kappa > 0, mu >= 0, finite) and source (per unit volume, may be NULL) per finest node.
 * Everything the sweeps read is uploaded once; the plan keeps grid's geometry by reference (grid
 * must outlive the plan). */
COH_API coh_status coh_polygrid_plan_create(coh_ctx *ctx, const coh_polygrid *grid, int levels,
                                            coh_polygrid_form form, double C, const float *kappa,
                                            const float *mu, const float *source,
                                            coh_polygrid_plan **out);
/* The same with options: half_precision stores the link weights, diagonals and boundary
 * coefficients as IEEE halves (16 bits, read by vload_half, so any OpenCL 1.2 device; a level's
 * weights and diagonals scaled into (0, 1] first) — the thesis' 16-bit rendering precision;
 * phi stays float. */
typedef struct coh_polygrid_plan_options {
  int levels;
  coh_polygrid_form form;
  double C;
  int half_precision;
} coh_polygrid_plan_options;
COH_API coh_status coh_polygrid_plan_create_with(coh_ctx *ctx, const coh_polygrid *grid,
                                                 const coh_polygrid_plan_options *options,
                                                 const float *kappa, const float *mu,
                                                 const float *source, coh_polygrid_plan **out);
/* The deferred correction of a fitted grid's non-orthogonal fluxes (conservative form): per node
 * the source s (the relaxation adds s V) that turns the two-point fluxes of the solution phi,
 * phi_b into the full K S . grad phi across every interior face, each face's correction limited
 * to limit x its two-point flux (host/polygrid/cross_flux.c; experimental: the solve does not use
 * it yet, docs/polygrid.md). */
COH_API coh_status coh_polygrid_cross_flux_source(const coh_polygrid *grid, const float *kappa,
                                                  const float *phi, const float *phi_b,
                                                  double limit, float *source);
/* New material for the same grid: the coefficients of every level recomputed and uploaded. */
COH_API coh_status coh_polygrid_plan_set_material(coh_polygrid_plan *plan, const float *kappa,
                                                  const float *mu, const float *source);
COH_API void coh_polygrid_plan_destroy(coh_polygrid_plan **plan);

typedef struct coh_polygrid_plan_info {
  int levels;
  size_t nodes[8], boundary[8]; /* interior and boundary nodes per level, finest first */
  size_t device_bytes;          /* every buffer the plan and its solves hold on the device */
  double bytes_per_node;        /* device_bytes / (finest interior + boundary nodes) */
  double volume, surface_area;  /* the finest level's cell volumes and boundary areas, summed:
                                   the discretisation's idea of the object's size */
} coh_polygrid_plan_info;
COH_API coh_status coh_polygrid_plan_get_info(const coh_polygrid_plan *plan,
                                              coh_polygrid_plan_info *info);

typedef struct coh_polygrid_solve_options {
  coh_polygrid_scheme scheme;
  const double *depths;   /* adaptive: per level but the coarsest, finest first, the depth below
                             the surface past which that level's nodes keep the value prolonged
                             from the coarser level (<= 0: none fixed) */
  int max_sweeps;         /* per level */
  double coarse_tol;      /* a coarse level stops when its change per sweep, relative to its
                             largest |phi|, is below this */
  double tol;             /* the same for the finest level when there is no reference */
  const float *reference; /* the converged boundary radiance L0 (finest boundary nodes), or NULL */
  double error_target;    /* with a reference: stop the finest level when error <= this */
  int warm;               /* phi, phi_b hold a previous solution (the previous frame's): the flat
                             scheme starts from it; the hierarchy restricts it to every level and
                             prolongs corrections (fine = previous + P(coarse - R previous)) */
} coh_polygrid_solve_options;
/* flat, 200000 sweeps, coarse_tol 1e-6, tol 1e-7, no reference, error_target 0.005, cold. */
COH_API coh_polygrid_solve_options coh_polygrid_solve_defaults(void);

/* A node update is one node value computed by one sweep at any level (interior and boundary
 * nodes; fixed nodes and prolongation are not node updates). The error is that of Fig. 6.13:
 * sum (L - L0)^2 / sum L0^2 over the boundary nodes (L: radiance, eq. 8.9 with F_t = 1). */
typedef struct coh_polygrid_solve_report {
  int levels;
  int sweeps[8];       /* per level, coarsest first */
  size_t nodes[8];     /* interior + boundary nodes per level, coarsest first */
  size_t active[8];    /* of which updated by each sweep */
  double node_updates; /* sum over levels of sweeps x active */
  double prolonged;    /* node values set by prolongation (not node updates) */
  double error;        /* with a reference, else -1 */
  double relative_l2;  /* sqrt(error): the relative L2 difference of the radiance, else -1 */
  double last_change;  /* the finest level's change per sweep at its last check */
  double seconds;      /* the whole solve */
  double prolong_seconds;
} coh_polygrid_solve_report;

/* q per finest boundary node; phi (finest nodes) and phi_b (finest boundary nodes): the start
 * when o->warm, and the result. o NULL: the defaults. */
COH_API coh_status coh_polygrid_plan_solve(coh_polygrid_plan *plan, const float *q,
                                           const coh_polygrid_solve_options *o, float *phi,
                                           float *phi_b, coh_polygrid_solve_report *report);

/* ---- Choosing the adaptive depths (§6.4.3; docs/polygrid.md "Choosing the depths") ----
 * The thesis' rule ("we manually specify the depth of nodes that are involved in computing each
 * resolution such that the final error is less than 0.5%") as a procedure run once per model,
 * before any measurement, that never looks at node-update counts:
 *   candidates: per level but the coarsest, k = 0..K (depth h/2 + k h: the nodes more than k
 *     cell steps below the surface fixed; K = the deepest step - 1, or max_steps) or nothing
 *     fixed; every combination of the levels' options;
 *   floor of a candidate: the error (sum (L - L0)^2 / sum L0^2) of the adaptive solve with every
 *     level relaxed to convergence (change per sweep below tol), the coarsest from zero;
 *   chosen: among the converged candidates with floor < error_target, the one with the most
 *     fixed nodes summed over the levels; equal counts: the shallower depths (finest level
 *     compared first, nothing fixed the deepest).
 * Every candidate is evaluated (no monotonicity is assumed). The plan's levels keep the last
 * candidate's values afterwards (not a solve's: a warm solve restricts its start afresh). */
typedef struct coh_polygrid_depth_options {
  double error_target; /* a candidate's floor must be below this (0.005: the thesis' 0.5%) */
  double tol;          /* convergence: change per sweep relative to max |phi| (1e-6) */
  int max_sweeps;      /* per level and candidate (200000); not converged: not eligible */
  int max_steps;       /* the largest k per level (0: every k that fixes a node) */
} coh_polygrid_depth_options;
COH_API coh_polygrid_depth_options coh_polygrid_depth_defaults(void);

typedef struct coh_polygrid_depth_candidate {
  int steps[7];       /* per level but the coarsest, finest first: k, or -1 (nothing fixed) */
  double depths[7];   /* h/2 + k h (mesh units), 0 for nothing fixed: coh_polygrid_solve_options */
  size_t fixed[7];    /* interior nodes fixed per level */
  size_t fixed_total; /* their sum */
  double floor;       /* the converged adaptive solve's error against the reference */
  int sweeps;         /* the finest level's sweeps in this evaluation (from the previous one's
                         result: the evaluation's cost, not the solve's) */
  int converged;      /* every level reached tol within max_sweeps */
} coh_polygrid_depth_candidate;

typedef struct coh_polygrid_depth_report {
  int levels;                               /* the plan's; candidates use levels - 1 entries */
  size_t count;                             /* candidates */
  coh_polygrid_depth_candidate *candidates; /* the finest level's option varying fastest */
  long chosen;                              /* index, -1 when none is eligible */
  double error_target;
  double sweeps;  /* relaxation sweeps of the whole procedure, all levels */
  double seconds; /* the whole procedure */
} coh_polygrid_depth_report;

/* Chooses the adaptive depths for light q (finest boundary nodes) against the converged
 * radiance reference (L0 per finest boundary node, as coh_polygrid_solve_options.reference);
 * o NULL: the defaults. depths: levels - 1 values, finest first, for
 * coh_polygrid_solve_options.depths. report (required) is filled whenever the candidates were
 * evaluated, also when none is eligible (COH_ERROR_BAD_INPUT, saying the lowest floor); free it
 * with coh_polygrid_depth_report_free. */
COH_API coh_status coh_polygrid_choose_depths(coh_polygrid_plan *plan, const float *q,
                                              const float *reference,
                                              const coh_polygrid_depth_options *o, double *depths,
                                              coh_polygrid_depth_report *report);
/* The rule applied again to a report's candidates for another error target (the floors do not
 * depend on it): sets report->chosen and error_target, writes the depths (NULL: not), returns
 * the index or -1 when none is eligible (depths then 0: nothing fixed). */
COH_API long coh_polygrid_depth_select(coh_polygrid_depth_report *report, double error_target,
                                       double *depths);
COH_API void coh_polygrid_depth_report_free(coh_polygrid_depth_report *report);

/* Incident light of a directional light travelling along `direction` (normalised inside) with
 * transmitted irradiance E on a face facing it: q_b = 4 E cos(theta) / (1 - F_dr) at boundary
 * nodes whose outward normal n has cos(theta) = -n . direction > 0 and whose ray towards the
 * light leaves the polycube's lattice without entering a cube (the shadow test, against the
 * polycube itself); 0 elsewhere. For a grid fitted to a mesh use coh_polygrid_mesh_light. */
COH_API void coh_polygrid_directional_light(const coh_polygrid *grid, const coh_polycube *polycube,
                                            double C, const double direction[3], double irradiance,
                                            float *q);

/* Outgoing radiance at the boundary nodes, eq. 8.9 of the engine's convention with F_t = ft:
 * L = ft [(1 + 1/C) phi_b - 4 L_i / (1 + F_dr)] / (4 pi), L_i = q (1 - F_dr) / 4. */
COH_API void coh_polygrid_radiance(const coh_polygrid *grid, double C, double ft,
                                   const float *phi_b, const float *q, float *radiance);

#ifdef __cplusplus
}
#endif
#endif
