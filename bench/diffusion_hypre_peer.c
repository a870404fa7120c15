/* The hypre peer of bench_diffusion (run by it under mpirun): reads the matrix and right-hand
 * side the engine assembled (bench/diffusion_problem.h), solves A x = b with hypre's Struct
 * interface, PCG preconditioned by PFMG and PFMG alone, both to ||b - A x||_2 / ||b||_2 <= tol,
 * and prints one JSON object (rank 0): setup and solve seconds, iterations, the true final
 * residual it recomputes, the mean convergence factor.
 * usage: mpirun -np R diffusion_hypre_peer FILE [TOL] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <HYPRE_struct_ls.h>
#include <mpi.h>

#include "diffusion_problem.h"

typedef struct problem {
  int n[3];
  float *L; /* 4 volumes */
  float *b;
} problem;

static int read_problem(const char *path, problem *pb) {
  FILE *f = fopen(path, "rb");
  char magic[8];
  if (!f) return 0;
  int ok = fread(magic, 1, 8, f) == 8 && !memcmp(magic, BENCH_DIFFUSION_MAGIC, 8) &&
           fread(pb->n, sizeof(int), 3, f) == 3;
  const size_t n = ok ? (size_t)pb->n[0] * pb->n[1] * pb->n[2] : 0;
  pb->L = ok ? malloc(4 * n * sizeof(float)) : NULL;
  pb->b = ok ? malloc(n * sizeof(float)) : NULL;
  ok = ok && pb->L && pb->b && fread(pb->L, sizeof(float), 4 * n, f) == 4 * n &&
       fread(pb->b, sizeof(float), n, f) == n;
  fclose(f);
  return ok;
}

typedef struct result {
  double setup, solve, residual, factor;
  int iterations;
} result;

/* ||b - A x|| / ||b|| recomputed with hypre's own matvec, the norms summed over the ranks. */
static double true_residual(HYPRE_StructMatrix A, HYPRE_StructVector x, HYPRE_StructVector r,
                            int lo[3], int hi[3], const double *bv, double *rv, size_t box) {
  HYPRE_StructVectorSetBoxValues(r, lo, hi, (double *)bv);
  HYPRE_StructVectorAssemble(r);
  HYPRE_StructMatrixMatvec(-1.0, A, x, 1.0, r);
  HYPRE_StructVectorGetBoxValues(r, lo, hi, rv);
  double local[2] = {0.0, 0.0}, sum[2];
  for (size_t q = 0; q < box; q++) {
    local[0] += rv[q] * rv[q];
    local[1] += bv[q] * bv[q];
  }
  MPI_Allreduce(local, sum, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return sqrt(sum[0] / sum[1]);
}

static void pfmg_options(HYPRE_StructSolver s) {
  /* Red-black Gauss-Seidel and non-Galerkin coarsening: the fastest PFMG settings measured on this
   * kind of machine (../shared/ARCHITECTURE.md). */
  HYPRE_StructPFMGSetRAPType(s, 1);
  HYPRE_StructPFMGSetRelaxType(s, 2);
  HYPRE_StructPFMGSetNumPreRelax(s, 1);
  HYPRE_StructPFMGSetNumPostRelax(s, 1);
  HYPRE_StructPFMGSetSkipRelax(s, 0);
}

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  problem pb;
  memset(&pb, 0, sizeof pb);
  if (argc < 2 || !read_problem(argv[1], &pb)) {
    if (rank == 0) fprintf(stderr, "diffusion_hypre_peer: cannot read the problem file\n");
    MPI_Finalize();
    return 2;
  }
  const double tol = argc > 2 ? atof(argv[2]) : 1e-6;
  HYPRE_Init();
  const int nx = pb.n[0], ny = pb.n[1], nz = pb.n[2];
  const size_t n = (size_t)nx * ny * nz, sy = (size_t)nx, sz = (size_t)nx * ny;
  /* Each rank owns a slab of z layers. */
  int lo[3] = {0, 0, nz * rank / size}, hi[3] = {nx - 1, ny - 1, nz * (rank + 1) / size - 1};
  const size_t box = (size_t)nx * ny * (size_t)(hi[2] - lo[2] + 1);

  double t0 = MPI_Wtime();
  HYPRE_StructGrid grid;
  HYPRE_StructGridCreate(MPI_COMM_WORLD, 3, &grid);
  HYPRE_StructGridSetExtents(grid, lo, hi);
  HYPRE_StructGridAssemble(grid);
  int offsets[7][3] = {{0, 0, 0}, {-1, 0, 0}, {1, 0, 0}, {0, -1, 0},
                       {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
  HYPRE_StructStencil stencil;
  HYPRE_StructStencilCreate(3, 7, &stencil);
  for (int e = 0; e < 7; e++)
    HYPRE_StructStencilSetElement(stencil, e, offsets[e]);
  HYPRE_StructMatrix A;
  HYPRE_StructMatrixCreate(MPI_COMM_WORLD, grid, stencil, &A);
  HYPRE_StructMatrixInitialize(A);
  double *values = malloc(7 * box * sizeof *values), *bv = malloc(box * sizeof *bv),
         *xv = calloc(box, sizeof *xv), *rv = malloc(box * sizeof *rv);
  const float *lx = pb.L, *ly = pb.L + n, *lz = pb.L + 2 * n, *ex = pb.L + 3 * n;
  size_t q = 0;
  for (int k = lo[2]; k <= hi[2]; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++, q++) {
        const size_t p = (size_t)i + sy * j + sz * k;
        const double w = i > 0 ? lx[p - 1] : 0.0, e = lx[p], s = j > 0 ? ly[p - sy] : 0.0,
                     nn = ly[p], d = k > 0 ? lz[p - sz] : 0.0, u = lz[p];
        double *v = values + 7 * q;
        v[0] = ((w + e) + (s + nn)) + ((d + u) + (double)ex[p]);
        v[1] = -w;
        v[2] = -e;
        v[3] = -s;
        v[4] = -nn;
        v[5] = -d;
        v[6] = -u;
        bv[q] = pb.b[p];
      }
  int entries[7] = {0, 1, 2, 3, 4, 5, 6};
  HYPRE_StructMatrixSetBoxValues(A, lo, hi, 7, entries, values);
  HYPRE_StructMatrixAssemble(A);
  HYPRE_StructVector b, x, r;
  HYPRE_StructVectorCreate(MPI_COMM_WORLD, grid, &b);
  HYPRE_StructVectorCreate(MPI_COMM_WORLD, grid, &x);
  HYPRE_StructVectorCreate(MPI_COMM_WORLD, grid, &r);
  HYPRE_StructVectorInitialize(b);
  HYPRE_StructVectorInitialize(x);
  HYPRE_StructVectorInitialize(r);
  HYPRE_StructVectorSetBoxValues(b, lo, hi, bv);
  HYPRE_StructVectorSetBoxValues(x, lo, hi, xv);
  HYPRE_StructVectorAssemble(b);
  HYPRE_StructVectorAssemble(x);
  MPI_Barrier(MPI_COMM_WORLD);
  const double assembly = MPI_Wtime() - t0;

  result res[2];
  for (int which = 0; which < 2; which++) { /* 0: PCG + PFMG, 1: PFMG */
    HYPRE_StructVectorSetBoxValues(x, lo, hi, xv);
    HYPRE_StructVectorAssemble(x);
    HYPRE_StructSolver solver, precond = NULL;
    MPI_Barrier(MPI_COMM_WORLD);
    double s0 = MPI_Wtime(), s1, s2;
    double rel = 0.0;
    int iters = 0;
    if (which == 0) {
      HYPRE_StructPCGCreate(MPI_COMM_WORLD, &solver);
      HYPRE_StructPCGSetMaxIter(solver, 200);
      HYPRE_StructPCGSetTol(solver, tol);
      HYPRE_StructPCGSetTwoNorm(solver, 1);
      HYPRE_StructPCGSetRelChange(solver, 0);
      HYPRE_StructPCGSetLogging(solver, 1);
      HYPRE_StructPFMGCreate(MPI_COMM_WORLD, &precond);
      HYPRE_StructPFMGSetMaxIter(precond, 1);
      HYPRE_StructPFMGSetTol(precond, 0.0);
      HYPRE_StructPFMGSetZeroGuess(precond);
      pfmg_options(precond);
      HYPRE_StructPCGSetPrecond(solver, HYPRE_StructPFMGSolve, HYPRE_StructPFMGSetup, precond);
      HYPRE_StructPCGSetup(solver, A, b, x);
      MPI_Barrier(MPI_COMM_WORLD);
      s1 = MPI_Wtime();
      HYPRE_StructPCGSolve(solver, A, b, x);
      MPI_Barrier(MPI_COMM_WORLD);
      s2 = MPI_Wtime();
      HYPRE_StructPCGGetNumIterations(solver, &iters);
      HYPRE_StructPCGGetFinalRelativeResidualNorm(solver, &rel);
    } else {
      HYPRE_StructPFMGCreate(MPI_COMM_WORLD, &solver);
      HYPRE_StructPFMGSetMaxIter(solver, 200);
      HYPRE_StructPFMGSetTol(solver, tol);
      HYPRE_StructPFMGSetRelChange(solver, 0);
      HYPRE_StructPFMGSetLogging(solver, 1);
      pfmg_options(solver);
      HYPRE_StructPFMGSetup(solver, A, b, x);
      MPI_Barrier(MPI_COMM_WORLD);
      s1 = MPI_Wtime();
      HYPRE_StructPFMGSolve(solver, A, b, x);
      MPI_Barrier(MPI_COMM_WORLD);
      s2 = MPI_Wtime();
      HYPRE_StructPFMGGetNumIterations(solver, &iters);
      HYPRE_StructPFMGGetFinalRelativeResidualNorm(solver, &rel);
    }
    res[which].setup = s1 - s0;
    res[which].solve = s2 - s1;
    res[which].iterations = iters;
    res[which].residual = true_residual(A, x, r, lo, hi, bv, rv, box);
    res[which].factor = iters > 0 ? pow(res[which].residual, 1.0 / iters) : 0.0;
    (void)rel;
    if (which == 0) {
      HYPRE_StructPCGDestroy(solver);
      HYPRE_StructPFMGDestroy(precond);
    } else {
      HYPRE_StructPFMGDestroy(solver);
    }
  }
  if (rank == 0) {
    printf("{\"ranks\": %d, \"assembly_seconds\": %.6f", size, assembly);
    const char *names[2] = {"pcg_pfmg", "pfmg"};
    for (int w = 0; w < 2; w++)
      printf(", \"%s\": {\"setup_seconds\": %.6f, \"solve_seconds\": %.6f, \"iterations\": %d, "
             "\"residual\": %.6g, \"convergence_factor\": %.6g}",
             names[w], res[w].setup, res[w].solve, res[w].iterations, res[w].residual,
             res[w].factor);
    printf("}\n");
  }
  HYPRE_StructVectorDestroy(b);
  HYPRE_StructVectorDestroy(x);
  HYPRE_StructVectorDestroy(r);
  HYPRE_StructMatrixDestroy(A);
  HYPRE_StructStencilDestroy(stencil);
  HYPRE_StructGridDestroy(grid);
  free(values);
  free(bv);
  free(xv);
  free(rv);
  free(pb.L);
  free(pb.b);
  HYPRE_Finalize();
  MPI_Finalize();
  return 0;
}
