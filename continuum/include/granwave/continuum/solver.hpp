// Numerical solutions of the damped wave equation in the strip x in [0, 1) (periodic),
// z in [0, h] (docs/physics.md §7), driven at z = 0 by E = A sin(kx) sin(omega t).
//
// Both solvers use the same second-order finite differences on a PETSc DMDA of
// nx x (nz + 1) nodes (x_i = i/nx, z_j = j h/nz), with the top condition at z = h:
//   dirichlet  E = 0
//   neumann    E_z = 0                          (ghost node, second order)
//   absorbing  E_z = (Re q / omega) E_t - (Im q) E   (ghost node)
// The absorbing condition is an impedance matched to the driven (k, omega): the outgoing
// mode e^{iqz} satisfies it exactly, so the steady state has no reflection; other
// frequencies in the start-up transient are partly reflected (docs/continuum.md).
//   time       method of lines, y = (E, E_t), integrated from rest by ARKODE (SUNDIALS) on
//              PETSc vectors: fixed-step IMEX ARK5(4)8L (z implicit, solved exactly per
//              column; x explicit), or fixed-step or adaptive order-4 ERK (Zonneveld 5-3-4).
//   frequency  the steady state as a boundary value problem, real 2x2 block form
//              (Re P, Im P), solved with a PETSc KSP (default: direct LU; MUMPS in parallel).
// PETSc and SUNDIALS stay behind this header.
#pragma once

#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "granwave/core/case.hpp"

namespace granwave::continuum {

// PETSc (and MPI) for the life of the object. Options after "--" on the command line go here.
class PetscSession {
 public:
  PetscSession(int argc, char** argv);
  ~PetscSession();
  PetscSession(const PetscSession&) = delete;
  PetscSession& operator=(const PetscSession&) = delete;
  [[nodiscard]] static int rank();  // in PETSC_COMM_WORLD
  [[nodiscard]] static int size();
};

enum class Communicator { world, self };

struct StripProblem {
  double c = 0.025, D = 0.01;  // model units
  double omega = 1.0;          // [omega_p]
  double k = 6.283185307179586;  // 2 pi m
  double height = 0.559;       // [L]
  double amplitude = 1.0;
  TopBoundary top = TopBoundary::dirichlet;
  std::int64_t nx = 64, nz = 960;
};

struct TimeOptions {
  std::int64_t periods = 50, discard_periods = 42;
  std::int64_t windows_per_period = 16, blocks = 8;
  Integrator integrator = Integrator::imex;
  std::int64_t steps_per_period = 0;  // 0 = imex: 12; fixed: from the CFL limit
  double cfl = 0.9;
  std::int64_t samples_per_window = 8;
  double rtol = 1e-9, atol = 1e-12;
};

// A window-mean frame of E on all (nz + 1) x nx nodes, z-major, handed over on rank 0.
using FrameSink = std::function<void(std::int64_t window, double t0, double t1,
                                     const std::vector<double>& frame)>;
// Progress: fraction done in [0, 1]; return false to stop the run (RunError "interrupted").
using Progress = std::function<bool(double fraction)>;

struct Solution {
  std::vector<double> x, z;                // node coordinates [L]
  std::vector<std::complex<double>> p;     // phase-locked drive-mode profile P(z_j)
  std::int64_t steps = 0;                  // time steps taken (time domain)
  std::int64_t rhs_evaluations = 0;
  double dt = 0.0;                         // fixed step, or the last adaptive step
  double wall_seconds = 0.0;
  std::int64_t ksp_iterations = 0;         // frequency domain
  std::vector<double> field_re, field_im;  // frequency domain: complex field P(x_i, z_j), z-major
  std::string solver;                      // what ran, for logs and reports
};

// The grid's nodes: x_i = i / nx (i < nx), z_j = j h / nz (j <= nz), in L.
void strip_nodes(const StripProblem& prob, std::vector<double>& x, std::vector<double>& z);

// The number of steps per period that the fixed integrator uses for `opt`.
std::int64_t fixed_steps_per_period(const StripProblem& prob, const TimeOptions& opt);

// Valid on rank 0 of the communicator (other ranks get x, z and solver only).
Solution solve_time_domain(const StripProblem& prob, const TimeOptions& opt, Communicator comm,
                           const FrameSink& sink = {}, const Progress& progress = {});
Solution solve_frequency_domain(const StripProblem& prob, Communicator comm);

// Relative L2 distance between a profile and the exact strip mode on the same nodes.
double relative_l2_error(const std::vector<double>& z, const std::vector<std::complex<double>>& p,
                         const StripProblem& prob);

}  // namespace granwave::continuum
