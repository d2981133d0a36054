// Time-domain solver: method of lines on the strip DMDA, integrated by ARKODE on PETSc vectors.
//
// State y = (E, V = E_t) at every node; with beta = c^2 / D the semi-discrete system is
//   E_t = V,   V_t = c^2 (L_h E) - beta V,
// L_h the five-point Laplacian. Row j = 0 is the driven boundary: its stored value is not
// used; the stencil of row 1 reads g = A sin(k x) sin(omega t) at the stage time instead, and
// the output fills row 0 with the exact window mean of g. A Dirichlet top row likewise stays 0.
//
// Window means are integrated with Simpson's rule over samples at step ends (fixed-step ERK)
// or at interpolated output times (adaptive ERK, IMEX): for a harmonic the quadrature error
// is (omega h)^4 / 180 per window, h the samples' spacing: below 1e-7 for the ERKs' defaults,
// 8e-6 for the IMEX's two samples a window.
//
// IMEX (integrator = imex): ARKStep with the x part of the Laplacian explicit and the rest
// implicit (Part); the implicit systems are tridiagonal per column and solved exactly
// (ColumnSolver), so the step is set by accuracy, not by the z spacing's stability limit.
#include <petscdmda.h>
#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_erkstep.h>
#include <sundials/sundials_linearsolver.h>
#include <nvector/nvector_petsc.h>

#include <algorithm>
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

// Which part of the right-hand side: all of it (ERK), or for IMEX its x-coupling (explicit,
// the Laplacian's x term alone) and the rest (implicit: E_t = V, the z term, the damping and
// the drive through row 1). The parts add up to the whole in the same operations.
enum class Part { all, x, z };

template <Part part>
PetscErrorCode evaluate_rhs(double t, Vec Y, Vec F, RhsContext& cx) {
  PetscFunctionBeginUser;
  // The z part reads no x neighbours, and its columns are whole on each rank (the IMEX grid
  // is split in x only): it reads the global vector itself, without the ghost update's copy.
  constexpr bool ghosts = part != Part::z;
  if constexpr (ghosts) {
    PetscCall(DMGlobalToLocalBegin(cx.da, Y, INSERT_VALUES, cx.local));
    PetscCall(DMGlobalToLocalEnd(cx.da, Y, INSERT_VALUES, cx.local));
  }
  // Flat arrays with explicit strides: DMDAVecGetArrayDOF rebuilds its pointer tables on
  // every call, which cost as much as a fifth of the right-hand side on the default grid.
  const PetscScalar* u = nullptr;
  PetscScalar* f = nullptr;
  PetscCall(VecGetArrayRead(ghosts ? cx.local : Y, &u));
  PetscCall(VecGetArray(F, &f));
  PetscInt xs, ys, xm, ym, gxs, gys, gxm, gym;
  PetscCall(DMDAGetCorners(cx.da, &xs, &ys, nullptr, &xm, &ym, nullptr));
  PetscCall(DMDAGetGhostCorners(cx.da, &gxs, &gys, nullptr, &gxm, &gym, nullptr));
  if constexpr (!ghosts) gxs = xs, gys = ys, gxm = xm;
  const PetscInt gstride = 2 * gxm;  // one (ghosted) row of (E, V) pairs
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
      if constexpr (part == Part::x) {
        fr[2 * l] = 0.0;
        fr[2 * l + 1] = cx.c2 * ((c[-2] - 2.0 * E + c[2]) * cx.dx2inv);
      } else if constexpr (part == Part::z) {
        fr[2 * l] = V;
        fr[2 * l + 1] = cx.c2 * ((south - 2.0 * E + north) * cx.dz2inv) - cx.beta * V;
      } else {
        const double lap = (c[-2] - 2.0 * E + c[2]) * cx.dx2inv + (south - 2.0 * E + north) * cx.dz2inv;
        fr[2 * l] = V;
        fr[2 * l + 1] = cx.c2 * lap - cx.beta * V;
      }
    }
  }
  PetscCall(VecRestoreArrayRead(ghosts ? cx.local : Y, &u));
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
template <Part part>
int rhs_callback(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto& cx = *static_cast<RhsContext*>(user);
  return evaluate_rhs<part>(t, N_VGetVector_Petsc(y), N_VGetVector_Petsc(ydot), cx) == 0 ? 0 : -1;
}

// The IMEX implicit systems (I - gamma J_z) x = b, J_z the Jacobian of the z part (Part::z),
// solved exactly. With x_E = b_E + gamma x_V on the rows that move, each column's V is
// tridiagonal in z:
//   (1 + gamma beta + 2 r) x_V,j - r (x_V,j-1 + x_V,j+1) = b_V,j + s (b_E,j-1 - 2 b_E,j + b_E,j+1)
// with s = gamma c^2 / dz^2, r = gamma s; rows that do not move (row 0, a Dirichlet top) keep
// x = b and enter only through b_E. A reflecting top row (ghost = E_{nz-1} + 2 dz (imp_v V -
// imp_e E); Neumann: imp = 0) reads
//   (1 + gamma beta + r (2 + 2 dz imp_e) - 2 s dz imp_v) x_V - 2 r x_V,nz-1
//       = b_V + s (2 b_E,nz-1 - (2 + 2 dz imp_e) b_E).
// The matrix is the same in every column, so its Thomas factors are made once per gamma (one
// gamma for a fixed step) and every solve is one sweep down and one up, all columns at once.
// The columns must be whole on each rank: the IMEX grid is split in x only.
struct ColumnSolver {
  void* arkode = nullptr;
  const RhsContext* cx = nullptr;
  double dz = 0;
  double gamma = std::nan("");
  double imp_v = 0, imp_e = 0;   // the top row's impedance: RhsContext's if absorbing, else 0
  PetscInt first = 1, last = 0;  // rows that move
  std::vector<double> lower, inv_pivot, upper;  // Thomas factors of rows first..last
  std::vector<double> rhs;                      // scratch: the moving rows of every column, row-major
  void factor(double g) {
    gamma = g;
    const RhsContext& c = *cx;
    const double sz = g * c.c2 * c.dz2inv, r = g * sz;
    const auto n = static_cast<std::size_t>(last - first + 1);
    lower.assign(n, -r);
    upper.assign(n, -r);
    std::vector<double> diag(n, 1.0 + g * c.beta + 2.0 * r);
    lower[0] = 0.0;
    if (last == c.nz) {  // reflecting top
      diag[n - 1] = 1.0 + g * c.beta + r * (2.0 + 2.0 * dz * imp_e) - 2.0 * sz * dz * imp_v;
      lower[n - 1] = -2.0 * r;
    }
    upper[n - 1] = 0.0;
    inv_pivot.resize(n);
    double prev_upper = 0.0;  // the eliminated row's upper / pivot
    for (std::size_t j = 0; j < n; ++j) {
      const double pivot = diag[j] - lower[j] * prev_upper;
      inv_pivot[j] = 1.0 / pivot;
      prev_upper = upper[j] * inv_pivot[j];
      upper[j] = prev_upper;  // stored as upper / pivot
    }
  }
  // x = (I - gamma J_z)^{-1} b on this rank's columns [xs, xs + xm), all rows.
  void solve(const PetscScalar* b, PetscScalar* x, PetscInt xm) {
    const RhsContext& c = *cx;
    const double sz = gamma * c.c2 * c.dz2inv;
    const auto W = static_cast<std::size_t>(xm), n = static_cast<std::size_t>(last - first + 1);
    auto at = [&](PetscInt j, std::size_t l, int dof) { return 2 * (static_cast<std::size_t>(j) * W + l) + static_cast<std::size_t>(dof); };
    rhs.resize(n * W);
    const bool reflect = last == c.nz;
    for (std::size_t jj = 0; jj < n; ++jj) {  // right-hand sides and the sweep down
      const PetscInt j = first + static_cast<PetscInt>(jj);
      double* d = &rhs[jj * W];
      const double* dp = jj > 0 ? &rhs[(jj - 1) * W] : nullptr;
      for (std::size_t l = 0; l < W; ++l) {
        const double e = b[at(j, l, 0)], south = b[at(j - 1, l, 0)];
        const double lap = reflect && j == c.nz ? 2.0 * south - (2.0 + 2.0 * dz * imp_e) * e
                                                 : south - 2.0 * e + b[at(j + 1, l, 0)];
        double v = b[at(j, l, 1)] + sz * lap;
        if (dp) v -= lower[jj] * dp[l];
        d[l] = v * inv_pivot[jj];
      }
    }
    for (std::size_t jj = n; jj-- > 0;) {  // the sweep up, then E from V
      const PetscInt j = first + static_cast<PetscInt>(jj);
      double* d = &rhs[jj * W];
      if (jj + 1 < n) {
        const double* dn = &rhs[(jj + 1) * W];
        for (std::size_t l = 0; l < W; ++l) d[l] -= upper[jj] * dn[l];
      }
      for (std::size_t l = 0; l < W; ++l) {
        x[at(j, l, 1)] = d[l];
        x[at(j, l, 0)] = b[at(j, l, 0)] + gamma * d[l];
      }
    }
    for (const PetscInt j : {PetscInt{0}, c.nz})  // rows that do not move
      if (j < first || j > last)
        for (std::size_t l = 0; l < W; ++l) {
          x[at(j, l, 0)] = b[at(j, l, 0)];
          x[at(j, l, 1)] = b[at(j, l, 1)];
        }
  }
};

// ColumnSolver as a SUNDIALS matrix-embedded linear solver (ARKODE passes no matrix; the
// current gamma comes from the integrator).
SUNLinearSolver_Type column_type(SUNLinearSolver) { return SUNLINEARSOLVER_MATRIX_EMBEDDED; }
SUNLinearSolver_ID column_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int column_setup(SUNLinearSolver S, SUNMatrix) {
  auto& cs = *static_cast<ColumnSolver*>(S->content);
  sunrealtype g = 0;
  if (ARKStepGetCurrentGamma(cs.arkode, &g) != ARK_SUCCESS) return -1;
  if (g != cs.gamma) cs.factor(g);
  return 0;
}
int column_solve(SUNLinearSolver S, SUNMatrix, N_Vector x, N_Vector b, sunrealtype) {
  auto& cs = *static_cast<ColumnSolver*>(S->content);
  sunrealtype g = 0;
  if (ARKStepGetCurrentGamma(cs.arkode, &g) != ARK_SUCCESS) return -1;
  if (g != cs.gamma) cs.factor(g);  // a solve between setups at another gamma
  Vec X = N_VGetVector_Petsc(x), B = N_VGetVector_Petsc(b);
  const PetscScalar* bb = nullptr;
  PetscScalar* xx = nullptr;
  PetscInt n = 0;
  VecGetLocalSize(B, &n);
  VecGetArrayRead(B, &bb);
  VecGetArray(X, &xx);
  cs.solve(bb, xx, n / (2 * (cs.cx->nz + 1)));
  VecRestoreArray(X, &xx);
  VecRestoreArrayRead(B, &bb);
  return 0;
}
int column_free(SUNLinearSolver S) {
  S->content = nullptr;  // owned by solve_time_domain
  SUNLinSolFreeEmpty(S);
  return 0;
}

struct ArkMemory {
  void* mem = nullptr;
  SUNLinearSolver ls = nullptr;
  ~ArkMemory() {
    if (mem) ARKStepFree(&mem);
    if (ls) SUNLinSolFree(ls);
  }
};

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

// The IMEX step, set by accuracy alone: its implicit part has no stability limit and its
// explicit x part is far inside its own (c h 2/dx = 1.7 on the default grid at 12 steps per
// period). On the reference case's default grid, from rest over 50 periods (the distance from
// the exact strip mode: 8.20e-4 with the ERK at 224 steps per period, all of it the grid's):
//   ARK5(4)8L[2]SA   12 steps/period 8.68e-4,  8: 2.8e-2
//   ARK4(3)7L[2]SA   16 steps/period 9.40e-4, 12: 1.2e-3
//   ARK4(3)6L[2]SA   32 steps/period 8.52e-4, 16: 1.4e-3
//   ARK3(2)4L[2]SA   32 steps/period 5.6e-3
// ARK5(4)8L at 12 costs the least for the accuracy (bench/NOTES.md). Windows are sampled
// between steps from ARKODE's interpolant, kImexSamplesPerWindow per window (Simpson's rule:
// (omega h)^4 / 180 = 8e-6 at 2 for 16 windows per period).
constexpr std::int64_t kImexStepsPerPeriod = 12, kImexSamplesPerWindow = 2;

}  // namespace

std::int64_t fixed_steps_per_period(const StripProblem& prob, const TimeOptions& opt) {
  if (opt.steps_per_period > 0) return opt.steps_per_period;
  const std::int64_t quantum = 2 * opt.windows_per_period;  // even Simpson panels per window
  if (opt.integrator == Integrator::imex) return kImexStepsPerPeriod;
  const double dx = 1.0 / static_cast<double>(prob.nx);
  const double dz = prob.height / static_cast<double>(prob.nz);
  // Largest frequency of the semi-discrete operator: c sqrt(4/dx^2 + 4/dz^2).
  const double lambda_max = prob.c * std::sqrt(4.0 / (dx * dx) + 4.0 / (dz * dz));
  const double dt = opt.cfl * kErkImaginaryStability / lambda_max;
  const double period = 2.0 * M_PI / prob.omega;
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
  const bool imex = opt.integrator == Integrator::imex;
  *&da = detail::create_strip_dm(comm, prob, 2, nullptr, imex);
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
  ArkMemory ark;
  ColumnSolver columns;
  if (imex) {
    ark.mem = ARKStepCreate(rhs_callback<Part::x>, rhs_callback<Part::z>, 0.0, y, sunctx);
    if (!ark.mem) throw RunError("ARKStepCreate failed");
    GW_SUN(ARKStepSetUserData(ark.mem, &cx));
    GW_SUN(ARKStepSetMaxNumSteps(ark.mem, -1));
    columns.arkode = ark.mem;
    columns.cx = &cx;
    columns.dz = dz;
    columns.first = 1;
    columns.last = prob.top == TopBoundary::dirichlet ? cx.nz - 1 : cx.nz;
    if (prob.top == TopBoundary::absorbing) columns.imp_v = cx.imp_v, columns.imp_e = cx.imp_e;
    ark.ls = SUNLinSolNewEmpty(sunctx);
    if (!ark.ls) throw RunError("SUNLinSolNewEmpty failed");
    ark.ls->content = &columns;
    ark.ls->ops->gettype = column_type;
    ark.ls->ops->getid = column_id;
    ark.ls->ops->setup = column_setup;
    ark.ls->ops->solve = column_solve;
    ark.ls->ops->free = column_free;
    GW_SUN(ARKStepSetLinearSolver(ark.mem, ark.ls, nullptr));
    GW_SUN(ARKStepSetLinear(ark.mem, 0));  // linear, its Jacobian constant: one Newton iteration
    GW_SUN(ARKStepSetDeduceImplicitRhs(ark.mem, SUNTRUE));  // f_i of a stage from its solve
  } else {
    erk.mem = ERKStepCreate(rhs_callback<Part::all>, 0.0, y, sunctx);
    if (!erk.mem) throw RunError("ERKStepCreate failed");
    GW_SUN(ERKStepSetUserData(erk.mem, &cx));
    GW_SUN(ERKStepSetMaxNumSteps(erk.mem, -1));  // no limit: the loop below bounds the work
  }

  const double period = 2.0 * M_PI / prob.omega;
  const std::int64_t W = opt.windows_per_period;
  const double window = period / static_cast<double>(W);
  std::int64_t S = 0;  // samples per window
  double h = 0.0;
  if (imex) {
    const std::int64_t spp = fixed_steps_per_period(prob, opt);
    S = kImexSamplesPerWindow;
    h = period / static_cast<double>(spp);
    GW_SUN(ARKStepSetTableNum(ark.mem, ARKODE_ARK548L2SA_DIRK_8_4_5, ARKODE_ARK548L2SA_ERK_8_4_5));
    GW_SUN(ARKStepSetFixedStep(ark.mem, h));
    sol.solver = "ARKODE ARKStep, IMEX ARK5(4)8L[2]SA (z implicit, solved per column; x explicit), fixed dt = " +
                 std::to_string(h) + " (" + std::to_string(spp) + " steps/period)";
  } else if (opt.integrator == Integrator::fixed) {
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
    if (imex) {
      GW_SUN(ARKStepEvolve(ark.mem, static_cast<double>(s) * dt_sample, y, &t, ARK_NORMAL));
    } else if (opt.integrator == Integrator::fixed) {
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
  if (imex) {
    long nfi = 0;
    ARKStepGetNumSteps(ark.mem, &nsteps);
    ARKStepGetNumRhsEvals(ark.mem, &nfe, &nfi);
    nfe += nfi;
  } else {
    ERKStepGetNumSteps(erk.mem, &nsteps);
    ERKStepGetNumRhsEvals(erk.mem, &nfe);
  }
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
