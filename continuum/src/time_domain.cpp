// Time-domain solver: method of lines on the strip DMDA, integrated by ARKODE on PETSc vectors.
//
// State y = (E, V = E_t) at every node; with beta = c^2 / D the semi-discrete system is
//   E_t = V,   V_t = c^2 (L_h E) - beta V,
// L_h the five-point Laplacian. Row j = 0 is the driven boundary: its stored value is not
// used; the stencil of row 1 reads g = A sin(k x) sin(omega t) at the stage time instead, and
// the output fills row 0 with the exact window mean of g. A Dirichlet top row likewise stays 0.
//
// Window means are integrated with Simpson's rule over samples at step ends (fixed step) or
// at interpolated output times (adaptive ERK): for a harmonic the quadrature error is
// (omega h)^4 / 180 per window, below 1e-7 at the defaults.
#include <petscdmda.h>
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_petsc.h>

#include <chrono>
#include <cmath>

#include "granwave/core/mode_projection.hpp"
#include "granwave/continuum/dispersion.hpp"
#include "petsc_util.hpp"

namespace granwave::continuum {

namespace {

struct RhsContext {
  DM da = nullptr;
  Vec local = nullptr;
  double c2 = 0, beta = 0, dx2inv = 0, dz2inv = 0, two_dz = 0;
  double amplitude = 0, omega = 0;
  double imp_v = 0, imp_e = 0;  // absorbing: ghost = E_{n-1} + 2 dz (imp_v V - imp_e E)
  PetscInt nz = 0;
  TopBoundary top = TopBoundary::dirichlet;
  std::vector<double> sinkx;  // sin(k x_i) for every global i
};

PetscErrorCode evaluate_rhs(double t, Vec Y, Vec F, RhsContext& cx) {
  PetscFunctionBeginUser;
  PetscCall(DMGlobalToLocalBegin(cx.da, Y, INSERT_VALUES, cx.local));
  PetscCall(DMGlobalToLocalEnd(cx.da, Y, INSERT_VALUES, cx.local));
  // Flat arrays with explicit strides: DMDAVecGetArrayDOF rebuilds its pointer tables on
  // every call, which cost as much as a fifth of the right-hand side on the default grid.
  const PetscScalar* u = nullptr;
  PetscScalar* f = nullptr;
  PetscCall(VecGetArrayRead(cx.local, &u));
  PetscCall(VecGetArray(F, &f));
  PetscInt xs, ys, xm, ym, gxs, gys, gxm, gym;
  PetscCall(DMDAGetCorners(cx.da, &xs, &ys, nullptr, &xm, &ym, nullptr));
  PetscCall(DMDAGetGhostCorners(cx.da, &gxs, &gys, nullptr, &gxm, &gym, nullptr));
  const PetscInt gstride = 2 * gxm;  // one ghosted row of (E, V) pairs
  const double g = cx.amplitude * std::sin(cx.omega * t);
  const bool reflect_top = cx.top != TopBoundary::dirichlet;
  for (PetscInt j = ys; j < ys + ym; ++j) {
    PetscScalar* fr = f + 2 * (j - ys) * xm;
    const PetscScalar* ur = u + (j - gys) * gstride + 2 * (xs - gxs);  // (i = xs, j)
    if (j == 0 || (j == cx.nz && !reflect_top)) {
      for (PetscInt n = 0; n < 2 * xm; ++n) fr[n] = 0.0;
      continue;
    }
    for (PetscInt l = 0; l < xm; ++l) {
      const PetscScalar* c = ur + 2 * l;
      const double E = c[0], V = c[1];
      const double south = j == 1 ? g * cx.sinkx[static_cast<std::size_t>(xs + l)] : c[-gstride];
      double north;
      if (j < cx.nz)
        north = c[gstride];
      else if (cx.top == TopBoundary::neumann)
        north = south;
      else
        north = south + cx.two_dz * (cx.imp_v * V - cx.imp_e * E);
      const double lap = (c[-2] - 2.0 * E + c[2]) * cx.dx2inv + (south - 2.0 * E + north) * cx.dz2inv;
      fr[2 * l] = V;
      fr[2 * l + 1] = cx.c2 * lap - cx.beta * V;
    }
  }
  PetscCall(VecRestoreArrayRead(cx.local, &u));
  PetscCall(VecRestoreArray(F, &f));
  PetscFunctionReturn(0);
}

// Weighted RMS norm on the local arrays. ARKODE takes one per step even at a fixed step, and
// the PETSc N_Vector's version cost as much as all five right-hand sides of the step; this
// one is a single pass and one MPI_Allreduce.
sunrealtype fast_wrms_norm(N_Vector x, N_Vector w) {
  Vec X = N_VGetVector_Petsc(x), Wt = N_VGetVector_Petsc(w);
  const PetscScalar *a = nullptr, *b = nullptr;
  PetscInt n = 0, N = 0;
  VecGetLocalSize(X, &n);
  VecGetSize(X, &N);
  VecGetArrayRead(X, &a);
  VecGetArrayRead(Wt, &b);
  double s = 0.0;
  for (PetscInt i = 0; i < n; ++i) {
    const double v = a[i] * b[i];
    s += v * v;
  }
  VecRestoreArrayRead(X, &a);
  VecRestoreArrayRead(Wt, &b);
  MPI_Comm comm;
  PetscObjectGetComm(reinterpret_cast<PetscObject>(X), &comm);
  double total = 0.0;
  MPI_Allreduce(&s, &total, 1, MPI_DOUBLE, MPI_SUM, comm);
  return std::sqrt(total / static_cast<double>(N));
}

// ARKODE callback: no exception may cross it; a PETSc error becomes a recoverable failure flag.
int rhs_callback(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto& cx = *static_cast<RhsContext*>(user);
  return evaluate_rhs(t, N_VGetVector_Petsc(y), N_VGetVector_Petsc(ydot), cx) == 0 ? 0 : -1;
}

struct ErkMemory {
  void* mem = nullptr;
  ~ErkMemory() {
    if (mem) ERKStepFree(&mem);
  }
};

// The fixed integrator is ARKODE's Zonneveld 5-stage 4th-order ERK. Its stability interval
// on the imaginary axis, measured on y'' = -y with ARKODE 6.4.1 (decay at |lambda h| = 2.8,
// growth at 2.85): we take 2.8. (A hand-made classical RK4 table ran with three right-hand
// sides per step and third-order accuracy in this ARKODE build, so it is not used.)
constexpr double kErkImaginaryStability = 2.8;

}  // namespace

std::int64_t fixed_steps_per_period(const StripProblem& prob, const TimeOptions& opt) {
  if (opt.steps_per_period > 0) return opt.steps_per_period;
  const double dx = 1.0 / static_cast<double>(prob.nx);
  const double dz = prob.height / static_cast<double>(prob.nz);
  // Largest frequency of the semi-discrete operator: c sqrt(4/dx^2 + 4/dz^2).
  const double lambda_max = prob.c * std::sqrt(4.0 / (dx * dx) + 4.0 / (dz * dz));
  const double dt = opt.cfl * kErkImaginaryStability / lambda_max;
  const double period = 2.0 * M_PI / prob.omega;
  const std::int64_t quantum = 2 * opt.windows_per_period;  // even Simpson panels per window
  auto n = static_cast<std::int64_t>(std::ceil(period / dt));
  return ((n + quantum - 1) / quantum) * quantum;
}

Solution solve_time_domain(const StripProblem& prob, const TimeOptions& opt, Communicator which,
                           const FrameSink& sink, const Progress& progress) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  MPI_Comm comm = detail::mpi_comm(which);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);

  detail::DMHandle da;
  *&da = detail::create_strip_dm(comm, prob, 2);
  RhsContext cx;
  cx.da = da;
  const double dx = 1.0 / static_cast<double>(prob.nx);
  const double dz = prob.height / static_cast<double>(prob.nz);
  cx.c2 = prob.c * prob.c;
  cx.beta = cx.c2 / prob.D;
  cx.dx2inv = 1.0 / (dx * dx);
  cx.dz2inv = 1.0 / (dz * dz);
  cx.two_dz = 2.0 * dz;
  cx.amplitude = prob.amplitude;
  cx.omega = prob.omega;
  cx.nz = static_cast<PetscInt>(prob.nz);
  cx.top = prob.top;
  const auto q = wavenumber(prob.omega, prob.k, prob.c, prob.D);
  cx.imp_v = q.real() / prob.omega;
  cx.imp_e = q.imag();
  Solution sol;
  strip_nodes(prob, sol.x, sol.z);
  cx.sinkx.resize(sol.x.size());
  for (std::size_t i = 0; i < sol.x.size(); ++i)
    cx.sinkx[i] = prob.k == 0.0 ? 1.0 : std::sin(prob.k * sol.x[i]);

  detail::VecHandle local, Y, acc;
  GW_PETSC(DMCreateLocalVector(da, &local));
  cx.local = local;
  GW_PETSC(DMCreateGlobalVector(da, &Y));
  GW_PETSC(VecDuplicate(Y, &acc));
  GW_PETSC(VecSet(Y, 0.0));  // from rest
  GW_PETSC(VecSet(acc, 0.0));

  detail::SunContext sunctx(comm);
  N_Vector y = N_VMake_Petsc(Y, sunctx);
  if (!y) throw RunError("N_VMake_Petsc failed");
  struct NVecGuard {
    N_Vector v;
    ~NVecGuard() { N_VDestroy(v); }
  } yguard{y};
  N_VEnableFusedOps_Petsc(y, SUNTRUE);
  y->ops->nvwrmsnorm = fast_wrms_norm;  // inherited by ARKODE's clones of y

  ErkMemory erk;
  erk.mem = ERKStepCreate(rhs_callback, 0.0, y, sunctx);
  if (!erk.mem) throw RunError("ERKStepCreate failed");
  GW_SUN(ERKStepSetUserData(erk.mem, &cx));
  GW_SUN(ERKStepSetMaxNumSteps(erk.mem, -1));  // no limit: the loop below bounds the work

  const double period = 2.0 * M_PI / prob.omega;
  const std::int64_t W = opt.windows_per_period;
  const double window = period / static_cast<double>(W);
  std::int64_t S = 0;  // samples per window
  double h = 0.0;
  if (opt.integrator == Integrator::fixed) {
    const std::int64_t spp = fixed_steps_per_period(prob, opt);
    S = spp / W;
    h = period / static_cast<double>(spp);
    GW_SUN(ERKStepSetTableNum(erk.mem, ARKODE_ZONNEVELD_5_3_4));
    GW_SUN(ERKStepSetFixedStep(erk.mem, h));
    sol.solver = "ARKODE ERKStep, Zonneveld 5-stage order-4 ERK, fixed dt = " + std::to_string(h) + " (" +
                 std::to_string(spp) + " steps/period)";
  } else {
    S = opt.samples_per_window;
    GW_SUN(ERKStepSStolerances(erk.mem, opt.rtol, opt.atol));
    sol.solver = "ARKODE ERKStep, adaptive order-4 ERK, rtol = " + std::to_string(opt.rtol) +
                 ", atol = " + std::to_string(opt.atol);
  }
  sol.dt = h;

  const std::int64_t windows_total = opt.periods * W;
  const std::int64_t first_kept = opt.discard_periods * W;
  const std::size_t nzn = sol.z.size(), nxn = sol.x.size();
  PhaseLock lock(nzn, prob.omega, window, static_cast<std::size_t>(W),
                 static_cast<std::size_t>(opt.periods - opt.discard_periods),
                 static_cast<std::size_t>(opt.blocks));
  detail::GatherToZero gather(da);
  std::vector<double> frame(rank == 0 ? nzn * nxn : 0), amps(nzn);

  const double w_end = 1.0 / (3.0 * static_cast<double>(S));
  auto finish_window = [&](std::int64_t w) {
    const PetscScalar* a = gather.gather(acc);
    if (rank == 0) {
      const double t0 = static_cast<double>(w) * window, t1 = t0 + window;
      const double gmean = prob.amplitude * (std::cos(prob.omega * t0) - std::cos(prob.omega * t1)) /
                           (prob.omega * window);
      for (std::size_t j = 0; j < nzn; ++j)
        for (std::size_t i = 0; i < nxn; ++i)
          frame[j * nxn + i] = j == 0 ? gmean * cx.sinkx[i] : a[2 * (j * nxn + i)];
      if (sink) sink(w, t0, t1, frame);
      if (w >= first_kept) {
        for (std::size_t j = 0; j < nzn; ++j)
          amps[j] = sin_mode_amplitude(&frame[j * nxn], sol.x, prob.k);
        lock.add(static_cast<std::size_t>(w - first_kept), 0.5 * (t0 + t1), amps.data());
      }
    }
    GW_PETSC(VecSet(acc, 0.0));
  };

  GW_PETSC(VecAXPY(acc, w_end, Y));
  const std::int64_t samples_total = windows_total * S;
  const double dt_sample = window / static_cast<double>(S);
  double t = 0.0;
  for (std::int64_t s = 1; s <= samples_total; ++s) {
    if (opt.integrator == Integrator::fixed) {
      GW_SUN(ERKStepEvolve(erk.mem, static_cast<double>(s) * h, y, &t, ARK_ONE_STEP));
    } else {
      GW_SUN(ERKStepEvolve(erk.mem, static_cast<double>(s) * dt_sample, y, &t, ARK_NORMAL));
    }
    const std::int64_t r = s % S;
    if (r == 0) {
      GW_PETSC(VecAXPY(acc, w_end, Y));
      finish_window(s / S - 1);
      if (s < samples_total) GW_PETSC(VecAXPY(acc, w_end, Y));
      if (progress && !progress(static_cast<double>(s) / static_cast<double>(samples_total)))
        throw RunError("interrupted at t = " + std::to_string(t) + " (window " +
                       std::to_string(s / S) + " of " + std::to_string(windows_total) + ")");
    } else {
      GW_PETSC(VecAXPY(acc, (r % 2 ? 4.0 : 2.0) * w_end, Y));
    }
  }
  PetscReal norm = 0.0;
  GW_PETSC(VecNorm(Y, NORM_INFINITY, &norm));
  if (!std::isfinite(norm))
    throw RunError("time-domain solution is not finite at t = " + std::to_string(t) +
                   " (step too large for stability? lower continuum.cfl)");

  long nsteps = 0, nfe = 0;
  ERKStepGetNumSteps(erk.mem, &nsteps);
  ERKStepGetNumRhsEvals(erk.mem, &nfe);
  if (opt.integrator == Integrator::adaptive) {
    sunrealtype last = 0.0;
    ERKStepGetLastStep(erk.mem, &last);
    sol.dt = last;
  }
  sol.steps = nsteps;
  sol.rhs_evaluations = nfe;
  if (rank == 0) sol.p = lock.profile();
  sol.wall_seconds = std::chrono::duration<double>(clock::now() - start).count();
  return sol;
}

}  // namespace granwave::continuum
