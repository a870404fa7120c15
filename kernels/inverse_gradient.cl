/* The per-node sums of the discrete adjoint gradient (include/coh/inverse.h):
 *   gk_p -= sum_{q ~ p} (a_pq / h_pq) 2 kappa_q^2 / (kappa_p + kappa_q)^2 (phi_p - phi_q)(psi_p -
 * psi_q) gm_p -= V_p phi_p psi_p for one measurement's forward field phi and adjoint field psi
 * (doubles: the solver's iterates), accumulated over measurements in double. One work item per
 * node; each node sums its own six links, so no two work items write the same value and the result
 * is deterministic. */
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

/* d/dkappa_p of the harmonic face kappa 2 kp kq / (kp + kq). */
static double coh_dharmonic(double kp, double kq) {
  const double s = kp + kq;
  return s > 0.0 ? 2.0 * kq * kq / (s * s) : 0.0;
}

__kernel void coh_inverse_gradient(__global const float *kappa, __global const double *phi,
                                   __global const double *psi, __global double *gk,
                                   __global double *gm, int nx, int ny, int nz, double hx,
                                   double hy, double hz) {
  const int i = (int)get_global_id(0), j = (int)get_global_id(1), k = (int)get_global_id(2);
  if (i >= nx || j >= ny || k >= nz) return;
  const size_t sy = (size_t)nx, sz = (size_t)nx * (size_t)ny;
  const size_t p = (size_t)i + sy * (size_t)j + sz * (size_t)k;
  const double ex = hx * ((i == 0 || i == nx - 1) ? 0.5 : 1.0);
  const double ey = hy * ((j == 0 || j == ny - 1) ? 0.5 : 1.0);
  const double ez = hz * ((k == 0 || k == nz - 1) ? 0.5 : 1.0);
  const double cx = ey * ez / hx, cy = ex * ez / hy, cz = ex * ey / hz;
  const double kp = kappa[p], fp = phi[p], sp = psi[p];
  double s = 0.0;
  if (i > 0) s += cx * coh_dharmonic(kp, kappa[p - 1]) * (fp - phi[p - 1]) * (sp - psi[p - 1]);
  if (i < nx - 1) s += cx * coh_dharmonic(kp, kappa[p + 1]) * (fp - phi[p + 1]) * (sp - psi[p + 1]);
  if (j > 0) s += cy * coh_dharmonic(kp, kappa[p - sy]) * (fp - phi[p - sy]) * (sp - psi[p - sy]);
  if (j < ny - 1)
    s += cy * coh_dharmonic(kp, kappa[p + sy]) * (fp - phi[p + sy]) * (sp - psi[p + sy]);
  if (k > 0) s += cz * coh_dharmonic(kp, kappa[p - sz]) * (fp - phi[p - sz]) * (sp - psi[p - sz]);
  if (k < nz - 1)
    s += cz * coh_dharmonic(kp, kappa[p + sz]) * (fp - phi[p + sz]) * (sp - psi[p + sz]);
  gk[p] -= s;
  gm[p] -= ex * ey * ez * fp * sp;
}
