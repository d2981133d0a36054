// Private helpers: PETSc/SUNDIALS error checks that throw RunError, and RAII handles.
#pragma once

#include <petscdmda.h>
#include <petscksp.h>
#include <sundials/sundials_context.h>

#include <string>

#include "granwave/core/errors.hpp"
#include "granwave/continuum/solver.hpp"

namespace granwave::continuum::detail {

inline void petsc_check(PetscErrorCode ierr, const char* what) {
  if (ierr != 0) {
    const char* text = nullptr;
    PetscErrorMessage(ierr, &text, nullptr);
    throw RunError(std::string("PETSc error in ") + what + ": " + (text ? text : "unknown"));
  }
}
inline void sundials_check(int flag, const char* what) {
  if (flag < 0) throw RunError(std::string("SUNDIALS error in ") + what + " (flag " + std::to_string(flag) + ")");
}

#define GW_PETSC(call) ::granwave::continuum::detail::petsc_check((call), #call)
#define GW_SUN(call) ::granwave::continuum::detail::sundials_check((call), #call)

template <class T, PetscErrorCode (*Destroy)(T*)>
class Handle {
 public:
  Handle() = default;
  ~Handle() {
    if (h_) Destroy(&h_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  T* operator&() { return &h_; }
  operator T() const { return h_; }
  T get() const { return h_; }

 private:
  T h_ = nullptr;
};
using DMHandle = Handle<DM, DMDestroy>;
using VecHandle = Handle<Vec, VecDestroy>;
using MatHandle = Handle<Mat, MatDestroy>;
using KSPHandle = Handle<KSP, KSPDestroy>;
using ScatterHandle = Handle<VecScatter, VecScatterDestroy>;

class SunContext {
 public:
  explicit SunContext(MPI_Comm comm) : comm_(comm) { GW_SUN(SUNContext_Create(&comm_, &ctx_)); }
  ~SunContext() { SUNContext_Free(&ctx_); }
  SunContext(const SunContext&) = delete;
  SunContext& operator=(const SunContext&) = delete;
  operator SUNContext() const { return ctx_; }

 private:
  MPI_Comm comm_;
  SUNContext ctx_ = nullptr;
};

inline MPI_Comm mpi_comm(Communicator c) { return c == Communicator::world ? PETSC_COMM_WORLD : PETSC_COMM_SELF; }

// The strip's DMDA: nx nodes periodic in x, nz + 1 nodes in z, `dof` values per node;
// whole_columns: split over the ranks in x only (the IMEX solver's columns are whole).
DM create_strip_dm(MPI_Comm comm, const StripProblem& prob, PetscInt dof,
                     const char* mat_type = nullptr, bool whole_columns = false);

// Gathers a global DMDA vector to rank 0 in natural (z-major, x fastest, dof innermost) order.
class GatherToZero {
 public:
  explicit GatherToZero(DM da);
  // Returns the gathered values on rank 0 (empty elsewhere).
  const PetscScalar* gather(Vec global);
  [[nodiscard]] PetscInt size() const { return n_; }
  ~GatherToZero();
  GatherToZero(const GatherToZero&) = delete;
  GatherToZero& operator=(const GatherToZero&) = delete;

 private:
  DM da_;
  Vec natural_ = nullptr, zero_ = nullptr;
  VecScatter scatter_ = nullptr;
  const PetscScalar* array_ = nullptr;
  PetscInt n_ = 0;
};

}  // namespace granwave::continuum::detail
