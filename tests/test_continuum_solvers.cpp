// Both continuum solvers against the exact strip mode: second-order convergence for every top
// condition, the default grid's accuracy on the letter's reference case, and agreement of the
// time-domain steady state with the frequency-domain solution on the same grid.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include "granwave/continuum/exact.hpp"
#include "granwave/continuum/solver.hpp"
#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "test_names.hpp"

using namespace granwave;
using namespace granwave::continuum;

namespace {
constexpr double kTwoPi = 6.283185307179586;
// The window for the observed order of a second-order scheme.
constexpr double kOrderMin = 1.8, kOrderMax = 2.2;

// The letter's reference case in the 40,000-disk strip.
StripProblem reference(TopBoundary top) {
  StripProblem p;
  p.c = 0.025;
  p.D = 0.01;
  p.omega = 1.0;
  p.k = kTwoPi;
  p.height = derive(Case{}).height_L;
  p.top = top;
  return p;
}

// A strongly damped case whose start-up transient dies within ten periods
// (rate c^2 / 2D = 0.2 per unit time), so the time-domain error is the spatial one.
StripProblem damped(TopBoundary top, std::int64_t nx, std::int64_t nz) {
  StripProblem p;
  p.c = 0.04;
  p.D = 0.004;
  p.omega = 1.0;
  p.k = kTwoPi;
  p.height = 0.3;
  p.top = top;
  p.nx = nx;
  p.nz = nz;
  return p;
}

// The IMEX at 48 steps per period, where its time-stepping error (1e-7 here) is far below
// these grids' discretisation error: the tests of the space discretisation see only it. Its
// default step's own error is tested apart (TimeDomain.TheImexConvergesInTimeAtItsOrder).
TimeOptions damped_time(Integrator integrator = Integrator::imex) {
  TimeOptions t;
  t.integrator = integrator;
  if (integrator == Integrator::imex) t.steps_per_period = 48;
  t.periods = 12;
  t.discard_periods = 10;
  t.windows_per_period = 16;
  t.blocks = 2;
  return t;
}

double observed_order(double e_coarse, double e_fine) { return std::log2(e_coarse / e_fine); }

class BothTops : public ::testing::TestWithParam<TopBoundary> {};

}  // namespace

TEST_P(BothTops, FrequencyDomainConvergesAtSecondOrder) {
  double errors[3];
  const std::int64_t nz[3] = {160, 320, 640};
  for (int g = 0; g < 3; ++g) {
    auto p = reference(GetParam());
    p.nx = 16 << g;
    p.nz = nz[g];
    const auto s = solve_frequency_domain(p, Communicator::self);
    errors[g] = relative_l2_error(s.z, s.p, p);
  }
  for (int g = 0; g < 2; ++g) {
    const double order = observed_order(errors[g], errors[g + 1]);
    EXPECT_GT(order, kOrderMin) << "grids " << g << "," << g + 1 << " errors " << errors[g] << " " << errors[g + 1];
    EXPECT_LT(order, kOrderMax) << "grids " << g << "," << g + 1 << " errors " << errors[g] << " " << errors[g + 1];
  }
}

TEST_P(BothTops, DefaultGridMeetsTheAccuracyTarget) {
  // The issue: relative L2 error <= 1e-3 on the default grid for the reference case. The
  // frequency-domain solution is the time-domain one's periodic limit on the same grid.
  const auto p = reference(GetParam());
  ASSERT_EQ(p.nx, ContinuumOptions{}.nx);
  ASSERT_EQ(p.nz, ContinuumOptions{}.nz);
  const auto s = solve_frequency_domain(p, Communicator::self);
  EXPECT_LE(relative_l2_error(s.z, s.p, p), 1e-3);
}

// Both fixed-step integrators: the IMEX (the default) and the ERK.
constexpr Integrator kFixedStepIntegrators[] = {Integrator::imex, Integrator::fixed};

TEST_P(BothTops, TimeDomainConvergesAtSecondOrder) {
  for (const auto integrator : kFixedStepIntegrators) {
    SCOPED_TRACE(std::string(to_string(integrator)));
    double errors[3];
    for (int g = 0; g < 3; ++g) {
      const auto p = damped(GetParam(), 8 << g, 40 << g);
      const auto s = solve_time_domain(p, damped_time(integrator), Communicator::self);
      errors[g] = relative_l2_error(s.z, s.p, p);
    }
    for (int g = 0; g < 2; ++g) {
      const double order = observed_order(errors[g], errors[g + 1]);
      EXPECT_GT(order, kOrderMin) << errors[g] << " -> " << errors[g + 1];
      EXPECT_LT(order, kOrderMax) << errors[g] << " -> " << errors[g + 1];
    }
  }
}

TEST_P(BothTops, TimeDomainSteadyStateMatchesFrequencyDomain) {
  // Same grid, same discretisation: the two differ only by time stepping, window quadrature
  // and the remains of the transient, all far below the discretisation error.
  // For the IMEX this also checks its implicit solve per column: a system solved inexactly
  // would leave its one Newton iteration short, every stage (the top rows included).
  const auto p = damped(GetParam(), 16, 80);
  const auto fd = solve_frequency_domain(p, Communicator::self);
  const double discretisation = relative_l2_error(fd.z, fd.p, p);
  for (const auto integrator : kFixedStepIntegrators) {
    const auto td = solve_time_domain(p, damped_time(integrator), Communicator::self);
    double num = 0, den = 0;
    for (std::size_t j = 0; j < td.p.size(); ++j) {
      num += std::norm(td.p[j] - fd.p[j]);
      den += std::norm(fd.p[j]);
    }
    const double gap = std::sqrt(num / den);
    EXPECT_LT(gap, 0.02 * discretisation) << to_string(integrator) << ": gap " << gap << ", discretisation " << discretisation;
  }
}

INSTANTIATE_TEST_SUITE_P(TopBoundaries, BothTops,
                         ::testing::Values(TopBoundary::dirichlet, TopBoundary::neumann,
                                           TopBoundary::absorbing),
                         top_boundary_name);

TEST(TimeDomain, AdaptiveIntegratorReachesTheSameSteadyState) {
  // Both integrators against the frequency-domain solution of the same semi-discrete system:
  // what remains is time-stepping error and the transient's remains (about 1e-6 here), far
  // below the discretisation error; tighter tolerances take more steps.
  const auto p = damped(TopBoundary::dirichlet, 16, 80);
  const auto fd = solve_frequency_domain(p, Communicator::self);
  auto gap_to_fd = [&](const Solution& s) {
    double num = 0, den = 0;
    for (std::size_t j = 0; j < s.p.size(); ++j) {
      num += std::norm(s.p[j] - fd.p[j]);
      den += std::norm(fd.p[j]);
    }
    return std::sqrt(num / den);
  };
  auto opt = damped_time();
  opt.integrator = Integrator::adaptive;
  opt.rtol = 1e-6;
  opt.atol = 1e-9;
  const auto loose = solve_time_domain(p, opt, Communicator::self);
  opt.rtol = 1e-9;
  opt.atol = 1e-12;
  const auto tight = solve_time_domain(p, opt, Communicator::self);
  const auto fixed = solve_time_domain(p, damped_time(Integrator::fixed), Communicator::self);
  const double discretisation = relative_l2_error(fd.z, fd.p, p);
  EXPECT_LT(gap_to_fd(loose), 0.02 * discretisation);
  EXPECT_LT(gap_to_fd(tight), 0.02 * discretisation);
  EXPECT_LT(gap_to_fd(fixed), 0.02 * discretisation);
  EXPECT_GT(tight.steps, loose.steps);
}

TEST(TimeDomain, TheImexConvergesInTimeAtItsOrder) {
  // Its time-stepping error alone, on one grid: the profiles at 12 (the default) and 24 steps
  // per period against the one at 48 (the window quadrature, the same at every step, cancels)
  // shrink at the order of ARK5(4)8L; and at the default step its distance from the
  // frequency-domain solution of the same semi-discrete system (its periodic limit; the
  // transient's remains are 1e-8 here) is a tenth of this coarse grid's discretisation error
  // (on the reference case's default grid: 5e-5 beside 8.2e-4).
  const auto p = damped(TopBoundary::absorbing, 16, 80);
  std::vector<std::complex<double>> prof[3];
  for (int g = 0; g < 3; ++g) {
    auto opt = damped_time();
    opt.steps_per_period = 12 << g;
    prof[g] = solve_time_domain(p, opt, Communicator::self).p;
  }
  auto distance = [](const auto& a, const auto& b) {
    double num = 0, den = 0;
    for (std::size_t j = 0; j < a.size(); ++j) {
      num += std::norm(a[j] - b[j]);
      den += std::norm(b[j]);
    }
    return std::sqrt(num / den);
  };
  const double d12 = distance(prof[0], prof[2]), d24 = distance(prof[1], prof[2]);
  // (With the error C h^p, 12 vs 48 is (1 - 4^-p) and 24 vs 48 (1 - 2^-p) 2^-p of the
  // 12-step error: their ratio is 2^p + 1.)
  EXPECT_GT(observed_order(d12, d24), 4.0) << d12 << " -> " << d24;
  const auto fd = solve_frequency_domain(p, Communicator::self);
  EXPECT_LT(distance(prof[0], fd.p), 0.15 * relative_l2_error(fd.z, fd.p, p));
}

TEST(TimeDomain, TooLargeAFixedStepIsReportedNotReturned) {
  auto p = damped(TopBoundary::dirichlet, 16, 80);
  auto opt = damped_time(Integrator::fixed);
  opt.steps_per_period = 32;  // far beyond the ERK's stability limit on this grid
  EXPECT_THROW(solve_time_domain(p, opt, Communicator::self), RunError);
  // ... which the IMEX, whose z part is implicit, does not have: there 32 steps are stable.
  opt.integrator = Integrator::imex;
  const auto s = solve_time_domain(p, opt, Communicator::self);
  EXPECT_LT(relative_l2_error(s.z, s.p, p), 0.05);
}

TEST(TimeDomain, FramesArriveOncePerWindowWithTheDriveOnRowZero) {
  const auto p = damped(TopBoundary::neumann, 8, 40);
  auto opt = damped_time();
  opt.periods = 2;
  opt.discard_periods = 1;
  std::int64_t frames = 0;
  double max_row0_error = 0;
  const double window = kTwoPi / static_cast<double>(opt.windows_per_period);
  solve_time_domain(p, opt, Communicator::self,
                    [&](std::int64_t w, double t0, double t1, const std::vector<double>& f) {
                      EXPECT_EQ(w, frames);
                      EXPECT_NEAR(t1 - t0, window, 1e-12);
                      // Row 0 is the exact window mean of A sin(kx) sin(omega t) at x = 1/4.
                      const double mean = (std::cos(t0) - std::cos(t1)) / (t1 - t0);
                      max_row0_error = std::max(max_row0_error, std::abs(f[2] - mean));
                      ++frames;
                    });
  EXPECT_EQ(frames, 2 * opt.windows_per_period);
  EXPECT_LT(max_row0_error, 1e-14);
}

TEST(Validation, TimeDomainDefaultGridMeetsTheAccuracyTarget) {
  // Long (about 30 s): the reference case from rest to its periodic state on the default grid,
  // with the default IMEX (12 steps per period) and the ERK at its stability limit (224).
  const auto p = reference(TopBoundary::dirichlet);
  for (const auto integrator : kFixedStepIntegrators) {
    TimeOptions opt;
    opt.integrator = integrator;
    const auto s = solve_time_domain(p, opt, Communicator::self);
    EXPECT_LE(relative_l2_error(s.z, s.p, p), 1e-3) << to_string(integrator);
  }
}
