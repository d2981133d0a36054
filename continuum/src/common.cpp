// PETSc session, the strip grid, gathering to rank 0 and the error measure shared by both solvers.
#include <cmath>

#include "granwave/continuum/exact.hpp"
#include "petsc_util.hpp"

namespace granwave::continuum {

PetscSession::PetscSession(int argc, char** argv) {
  GW_PETSC(PetscInitialize(&argc, &argv, nullptr, nullptr));
  // granwave's own handlers turn SIGINT and SIGTERM into a stop between steps; PETSc's
  // default handler would abort the run (or, for the signals it does not catch, leave it
  // running): without it, a crash signal ends the process as it would without PETSc.
  PetscPopSignalHandler();
}
PetscSession::~PetscSession() { PetscFinalize(); }
int PetscSession::rank() {
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}
int PetscSession::size() {
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

void strip_nodes(const StripProblem& prob, std::vector<double>& x, std::vector<double>& z) {
  const double dx = 1.0 / static_cast<double>(prob.nx);
  const double dz = prob.height / static_cast<double>(prob.nz);
  x.resize(static_cast<std::size_t>(prob.nx));
  z.resize(static_cast<std::size_t>(prob.nz + 1));
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>(i) * dx;
  for (std::size_t j = 0; j < z.size(); ++j) z[j] = static_cast<double>(j) * dz;
}

double relative_l2_error(const std::vector<double>& z, const std::vector<std::complex<double>>& p,
                         const StripProblem& prob) {
  const auto exact = exact_strip_mode(prob.omega, prob.k, prob.c, prob.D, prob.height, prob.top,
                                      drive_p0(prob.amplitude));
  double num = 0.0, den = 0.0;
  for (std::size_t j = 0; j < z.size(); ++j) {
    const auto e = exact(z[j]);
    num += std::norm(p[j] - e);
    den += std::norm(e);
  }
  return std::sqrt(num / den);
}

namespace detail {

DM create_strip_dm(MPI_Comm comm, const StripProblem& prob, PetscInt dof, const char* mat_type,
                     bool whole_columns) {
  DM da = nullptr;
  GW_PETSC(DMDACreate2d(comm, DM_BOUNDARY_PERIODIC, DM_BOUNDARY_NONE, DMDA_STENCIL_STAR,
                        static_cast<PetscInt>(prob.nx), static_cast<PetscInt>(prob.nz + 1),
                        PETSC_DECIDE, whole_columns ? 1 : PETSC_DECIDE, dof, 1, nullptr, nullptr, &da));
  if (mat_type) GW_PETSC(DMSetMatType(da, mat_type));  // a default; -dm_mat_type overrides
  GW_PETSC(DMSetFromOptions(da));
  GW_PETSC(DMSetUp(da));
  GW_PETSC(DMDASetUniformCoordinates(da, 0.0, 1.0, 0.0, prob.height, 0.0, 0.0));
  return da;
}

GatherToZero::GatherToZero(DM da) : da_(da) {
  GW_PETSC(DMDACreateNaturalVector(da, &natural_));
  GW_PETSC(VecScatterCreateToZero(natural_, &scatter_, &zero_));
  GW_PETSC(VecGetSize(zero_, &n_));
}

const PetscScalar* GatherToZero::gather(Vec global) {
  if (array_) GW_PETSC(VecRestoreArrayRead(zero_, &array_));
  array_ = nullptr;
  GW_PETSC(DMDAGlobalToNaturalBegin(da_, global, INSERT_VALUES, natural_));
  GW_PETSC(DMDAGlobalToNaturalEnd(da_, global, INSERT_VALUES, natural_));
  GW_PETSC(VecScatterBegin(scatter_, natural_, zero_, INSERT_VALUES, SCATTER_FORWARD));
  GW_PETSC(VecScatterEnd(scatter_, natural_, zero_, INSERT_VALUES, SCATTER_FORWARD));
  GW_PETSC(VecGetArrayRead(zero_, &array_));
  return array_;
}

GatherToZero::~GatherToZero() {
  if (array_) VecRestoreArrayRead(zero_, &array_);
  VecScatterDestroy(&scatter_);
  VecDestroy(&zero_);
  VecDestroy(&natural_);
}

}  // namespace detail
}  // namespace granwave::continuum
