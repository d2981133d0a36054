// Run under mpiexec -n 2: each solver on PETSC_COMM_WORLD (2 ranks) against the same solve on
// PETSC_COMM_SELF (1 rank) on rank 0.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>

#include "granwave/continuum/solver.hpp"

using namespace granwave;
using namespace granwave::continuum;

namespace {
// Fixed time steps do the same arithmetic on any decomposition; only the order of the
// (unused) norm's reduction differs. The issue asks for 1e-10 relative.
constexpr double kFixedStepAgreement = 1e-10;
// The direct solves differ in pivot order (PETSc LU on one rank, MUMPS on two).
constexpr double kDirectSolveAgreement = 1e-10;

StripProblem problem(TopBoundary top) {
  StripProblem p;
  p.c = 0.04;
  p.D = 0.004;
  p.k = 6.283185307179586;
  p.height = 0.3;
  p.top = top;
  p.nx = 16;
  p.nz = 80;
  return p;
}

double rel_diff(const std::vector<std::complex<double>>& a, const std::vector<std::complex<double>>& b) {
  double num = 0, den = 0;
  for (std::size_t j = 0; j < a.size(); ++j) {
    num += std::norm(a[j] - b[j]);
    den += std::norm(b[j]);
  }
  return std::sqrt(num / den);
}
int rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
}  // namespace

TEST(TwoRanks, RunsOnTwoRanks) {
  int size = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  EXPECT_EQ(size, 2) << "start this test with mpiexec -n 2";
}

TEST(TwoRanks, TimeDomainFixedStepMatchesOneRank) {
  // Both fixed-step integrators; the IMEX splits the grid in x only (whole columns per rank).
  for (auto integrator : {Integrator::imex, Integrator::fixed})
  for (auto top : {TopBoundary::dirichlet, TopBoundary::absorbing}) {
    SCOPED_TRACE(std::string(to_string(integrator)) + " " + std::string(to_string(top)));
    TimeOptions opt;
    opt.integrator = integrator;
    opt.periods = 4;
    opt.discard_periods = 2;
    opt.blocks = 2;
    const auto two = solve_time_domain(problem(top), opt, Communicator::world);
    if (rank() == 0) {
      const auto one = solve_time_domain(problem(top), opt, Communicator::self);
      EXPECT_LT(rel_diff(two.p, one.p), kFixedStepAgreement);
    }
  }
}

TEST(TwoRanks, FrequencyDomainMatchesOneRank) {
  for (auto top : {TopBoundary::neumann, TopBoundary::absorbing}) {
    const auto two = solve_frequency_domain(problem(top), Communicator::world);
    if (rank() == 0) {
      const auto one = solve_frequency_domain(problem(top), Communicator::self);
      EXPECT_LT(rel_diff(two.p, one.p), kDirectSolveAgreement);
    }
  }
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  PetscSession petsc(argc, argv);
  // Only rank 0 reports, so the log reads as one run.
  if (rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int rc = RUN_ALL_TESTS();
  int worst = rc;
  MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return worst;
}
