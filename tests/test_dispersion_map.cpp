// The dispersion map fit (fit/dispersion_map.hpp): exact recovery, honest errors, the AIC's
// choice of D(omega, k), and its refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/fit/dispersion_map.hpp"

using namespace granwave;
using namespace granwave::fit;

namespace {
constexpr double kTwoPi = 6.283185307179586;
// The letter's grid in model units: f/f_p in {0.5, 0.75, 1, 1.5, 2}, lambda = L, L/2, L/4.
std::vector<MapPoint> grid(double c, double D0, double beta, double gamma, double rel_err, std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<MapPoint> pts;
  for (const double w : {0.5, 0.75, 1.0, 1.5, 2.0})
    for (const double k : {kTwoPi, 2 * kTwoPi, 4 * kTwoPi}) {
      const double kref = 2 * kTwoPi;  // the geometric mean of the three
      const double D = D0 * std::pow(w, beta) * std::pow(k / kref, gamma);
      MapPoint p{w, k, continuum::wavenumber(w, k, c, D), 0, 0};
      p.q_re_err = rel_err * std::abs(p.q.real());
      p.q_im_err = rel_err * std::abs(p.q.imag());
      if (rng) p.q += cplx(p.q_re_err * g(*rng), p.q_im_err * g(*rng));
      pts.push_back(p);
    }
  return pts;
}
}  // namespace

TEST(DispersionMap, ExactPointsGiveTheirParametersBack) {
  const auto pts = grid(0.041, 0.0072, 0.4, 0.0, 0.01, nullptr);
  const auto f = fit_dispersion_map(pts, DiffusivityModel::omega_power);
  ASSERT_TRUE(f.summary.converged()) << f.summary.message;
  EXPECT_NEAR(f.c, 0.041, 1e-8 * 0.041);
  EXPECT_NEAR(f.D0, 0.0072, 1e-7 * 0.0072);
  EXPECT_NEAR(f.beta, 0.4, 1e-7);
  EXPECT_LT(f.summary.chi2, 1e-10);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(f.residual_re[i], 0.0, 1e-5);
    EXPECT_NEAR(f.residual_im[i], 0.0, 1e-5);
  }
  // One (c, D) cannot follow D ~ omega^0.4: its residuals are many errors, and the AIC says so.
  const auto flat = fit_dispersion_map(pts, DiffusivityModel::constant);
  ASSERT_TRUE(flat.summary.converged()) << flat.summary.message;
  EXPECT_GT(flat.summary.reduced_chi2, 10.0);
  EXPECT_LT(f.summary.aic, flat.summary.aic - 10.0);
}

TEST(DispersionMap, ErrorsCoverTheTruthAtTheNominalRate) {
  std::mt19937_64 rng(21);
  int cov_c = 0, cov_D = 0, cov_beta = 0;
  for (int t = 0; t < 200; ++t) {
    const auto pts = grid(0.041, 0.0072, 0.4, 0.0, 0.02, &rng);
    const auto f = fit_dispersion_map(pts, DiffusivityModel::omega_power);
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    cov_c += std::abs(f.c - 0.041) <= f.c_err;
    cov_D += std::abs(f.D0 - 0.0072) <= f.D0_err;
    cov_beta += std::abs(f.beta - 0.4) <= f.beta_err;
  }
  for (const int c : {cov_c, cov_D, cov_beta}) {
    EXPECT_GE(c, 120);
    EXPECT_LE(c, 152);
  }
}

TEST(DispersionMap, TheAicAsksForAKDependenceOnlyWhereThereIsOne) {
  std::mt19937_64 rng(22);
  const auto with_k = grid(0.041, 0.0072, 0.0, -0.5, 0.01, &rng);
  const auto a = fit_dispersion_map(with_k, DiffusivityModel::omega_power);
  const auto b = fit_dispersion_map(with_k, DiffusivityModel::omega_k_power);
  ASSERT_TRUE(b.summary.converged()) << b.summary.message;
  EXPECT_LT(b.summary.aic, a.summary.aic - 10.0);
  EXPECT_NEAR(b.gamma, -0.5, 4 * b.gamma_err);
  // Without one, gamma comes out within its error of 0 and costs its 2 in the AIC.
  const auto none = grid(0.041, 0.0072, 0.0, 0.0, 0.01, &rng);
  const auto c = fit_dispersion_map(none, DiffusivityModel::omega_k_power);
  EXPECT_NEAR(c.gamma, 0.0, 4 * c.gamma_err);
  EXPECT_EQ(models_for(none).size(), 3u);
}

TEST(DispersionMap, TooFewPointsOrNoErrorsAreRefused) {
  auto pts = grid(0.041, 0.0072, 0.0, 0.0, 0.01, nullptr);
  EXPECT_THROW((void)fit_dispersion_map({pts[0]}, DiffusivityModel::constant), InputError);
  pts[3].q_im_err = 0;
  EXPECT_THROW((void)fit_dispersion_map(pts, DiffusivityModel::constant), InputError);
  // One frequency: no omega power; a piston (k = 0): no k power.
  std::vector<MapPoint> one_w{pts[0], pts[1], pts[2]};
  EXPECT_EQ(models_for(one_w).size(), 1u);
  auto piston = pts;
  piston[0].k = 0;
  EXPECT_EQ(models_for(piston).size(), 2u);
}
