// Frequency-domain solver: the steady periodic state E = Re[P(x, z) e^{i omega t}] of the same
// semi-discrete system as the time-domain solver,
//   L_h P + kappa^2 P = 0,   kappa^2 = omega^2 / c^2 - i omega / D,
// with P = -i A sin(kx) at z = 0, written in real 2x2 block form for P = u + i v:
//   L_h u + kr u - ki v = 0,   L_h v + kr v + ki u = 0   (kappa^2 = kr + i ki).
// The top ghost node follows the time-domain condition with E_t -> i omega P, so the two
// solvers share their discretisation error and differ only by time-stepping and transient.
// The Helmholtz-type operator is indefinite, so the default is a direct LU factorisation
// (PETSc's own on one rank, MUMPS on several); -ksp_type/-pc_type override it.
#include <chrono>
#include <cmath>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/core/mode_projection.hpp"
#include "petsc_util.hpp"

namespace granwave::continuum {

Solution solve_frequency_domain(const StripProblem& prob, Communicator which) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  MPI_Comm comm = detail::mpi_comm(which);
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);

  detail::DMHandle da;
  // Block AIJ with 2x2 blocks: the LU factorisation runs about 30 % faster than on plain AIJ.
  *&da = detail::create_strip_dm(comm, prob, 2, MATBAIJ);
  detail::MatHandle A;
  GW_PETSC(DMCreateMatrix(da, &A));
  detail::VecHandle b, P;
  GW_PETSC(DMCreateGlobalVector(da, &b));
  GW_PETSC(VecDuplicate(b, &P));

  const double dx = 1.0 / static_cast<double>(prob.nx);
  const double dz = prob.height / static_cast<double>(prob.nz);
  const double ax = 1.0 / (dx * dx), az = 1.0 / (dz * dz);
  const double kr = (prob.omega / prob.c) * (prob.omega / prob.c), ki = -prob.omega / prob.D;
  const auto q = wavenumber(prob.omega, prob.k, prob.c, prob.D);
  const PetscInt nz = static_cast<PetscInt>(prob.nz);
  const bool reflect_top = prob.top != TopBoundary::dirichlet;

  PetscInt xs, ys, xm, ym;
  GW_PETSC(DMDAGetCorners(da, &xs, &ys, nullptr, &xm, &ym, nullptr));
  PetscScalar*** rhs = nullptr;
  GW_PETSC(DMDAVecGetArrayDOF(da, b, &rhs));
  for (PetscInt j = ys; j < ys + ym; ++j) {
    for (PetscInt i = xs; i < xs + xm; ++i) {
      const double x = static_cast<double>(i) * dx;
      const double s = prob.k == 0.0 ? 1.0 : std::sin(prob.k * x);
      for (PetscInt d = 0; d < 2; ++d) {
        MatStencil row{};
        row.i = i;
        row.j = j;
        row.c = d;
        rhs[j][i][d] = 0.0;
        if (j == 0 || (j == nz && !reflect_top)) {
          // P(0) = -i A sin(kx): u = 0, v = -A sin(kx); Dirichlet top: P = 0.
          const PetscScalar one = 1.0;
          GW_PETSC(MatSetValuesStencil(A, 1, &row, 1, &row, &one, INSERT_VALUES));
          if (j == 0 && d == 1) rhs[j][i][d] = -prob.amplitude * s;
          continue;
        }
        const PetscInt other = 1 - d;
        // Diagonal block: kr on its own part, -ki (for u) or +ki (for v) on the other.
        MatStencil cols[7];
        PetscScalar vals[7];
        int n = 0;
        auto add = [&](PetscInt ci, PetscInt cj, PetscInt cd, double v) {
          cols[n].i = ci;
          cols[n].j = cj;
          cols[n].k = 0;
          cols[n].c = cd;
          vals[n] = v;
          ++n;
        };
        add(i, j, d, -2.0 * ax - 2.0 * az + kr);
        add(i, j, other, d == 0 ? -ki : ki);
        add(i - 1, j, d, ax);
        add(i + 1, j, d, ax);
        if (j < nz) {
          add(i, j - 1, d, az);
          add(i, j + 1, d, az);
        } else {
          // Ghost: P_{n+1} = P_{n-1} + 2 dz * (i q P_n) for absorbing, P_{n-1} for Neumann.
          add(i, j - 1, d, 2.0 * az);
          if (prob.top == TopBoundary::absorbing) {
            // i q P = (-qi u - qr v) + i (qr u - qi v)
            const double self = -q.imag(), cross = d == 0 ? -q.real() : q.real();
            vals[0] += 2.0 * dz * az * self;
            vals[1] += 2.0 * dz * az * cross;
          }
        }
        GW_PETSC(MatSetValuesStencil(A, 1, &row, n, cols, vals, INSERT_VALUES));
      }
    }
  }
  GW_PETSC(DMDAVecRestoreArrayDOF(da, b, &rhs));
  GW_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  GW_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));

  detail::KSPHandle ksp;
  GW_PETSC(KSPCreate(comm, &ksp));
  GW_PETSC(KSPSetOperators(ksp, A, A));
  GW_PETSC(KSPSetType(ksp, KSPPREONLY));
  PC pc = nullptr;
  GW_PETSC(KSPGetPC(ksp, &pc));
  GW_PETSC(PCSetType(pc, PCLU));
  if (size > 1) GW_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
  GW_PETSC(KSPSetFromOptions(ksp));
  GW_PETSC(KSPSolve(ksp, b, P));
  KSPConvergedReason reason;
  GW_PETSC(KSPGetConvergedReason(ksp, &reason));
  if (reason < 0)
    throw RunError(std::string("frequency-domain KSP diverged: ") + KSPConvergedReasons[reason] +
                   " (try -ksp_type preonly -pc_type lu)");
  PetscInt its = 0;
  GW_PETSC(KSPGetIterationNumber(ksp, &its));
  KSPType kt;
  PCType pt;
  GW_PETSC(KSPGetType(ksp, &kt));
  GW_PETSC(PCGetType(pc, &pt));

  Solution sol;
  sol.solver = std::string("PETSc KSP ") + kt + " / PC " + pt;
  sol.ksp_iterations = its;
  strip_nodes(prob, sol.x, sol.z);
  detail::GatherToZero gather(da);
  const PetscScalar* a = gather.gather(P);
  if (rank == 0) {
    const std::size_t nxn = sol.x.size();
    std::vector<double> ur(nxn), vr(nxn);
    sol.field_re.resize(sol.z.size() * nxn);
    sol.field_im.resize(sol.z.size() * nxn);
    for (std::size_t j = 0; j < sol.z.size(); ++j) {
      for (std::size_t i = 0; i < nxn; ++i) {
        ur[i] = sol.field_re[j * nxn + i] = a[2 * (j * nxn + i)];
        vr[i] = sol.field_im[j * nxn + i] = a[2 * (j * nxn + i) + 1];
      }
      sol.p.emplace_back(sin_mode_amplitude(ur.data(), sol.x, prob.k),
                         sin_mode_amplitude(vr.data(), sol.x, prob.k));
    }
  }
  sol.wall_seconds = std::chrono::duration<double>(clock::now() - start).count();
  return sol;
}

}  // namespace granwave::continuum
