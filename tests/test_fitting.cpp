// The fits of apps/ as typed results (apps/fitting.cpp): both models on one profile's points,
// the AIC's choice, the jackknife over the profile's blocks and the drift warning `granwave
// run` and `granwave fit` give, on block profiles made from exact strip modes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "fitting.hpp"
#include "granwave/fit/ensemble.hpp"
#include "granwave/continuum/exact.hpp"

using namespace granwave;
using granwave::app::fit_both_models;

namespace {
constexpr double kTwoPi = 6.283185307179586;
constexpr double kHeight = 0.559;  // [L]: the letter's strip, L = 250 d

// B block profiles of the exact two-wave mode (Dirichlet top) with c = 0.025 and D growing
// by `d_step` (relative) from one block to the next, each with Gaussian noise sigma on Re and
// Im; the profile is their mean, its errors their standard error.
struct Blocks {
  Profile profile;
  ProfileBlocks blocks;
};
Blocks drifting_blocks(double d_step, std::uint64_t seed, std::size_t B = 8, std::size_t n = 50) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.002);
  Blocks r;
  for (std::size_t i = 0; i < n; ++i) r.blocks.z.push_back(kHeight * static_cast<double>(i) / static_cast<double>(n - 1));
  for (std::size_t b = 0; b < B; ++b) {
    const double D = 0.01 * (1.0 + d_step * static_cast<double>(b));
    const auto m = continuum::exact_strip_mode(1.0, kTwoPi, 0.025, D, kHeight, TopBoundary::dirichlet, {0.0, -1.0});
    std::vector<std::complex<double>> p;
    for (const double z : r.blocks.z) p.push_back(m(z) + std::complex<double>(noise(rng), noise(rng)));
    r.blocks.p.push_back(p);
    r.blocks.periods.push_back(10.0);
  }
  r.profile.z = r.blocks.z;
  r.profile.p = r.blocks.mean_without(B);
  for (std::size_t i = 0; i < n; ++i) {
    double sr = 0, si = 0;
    for (std::size_t b = 0; b < B; ++b) {
      const auto d = r.blocks.p[b][i] - r.profile.p[i];
      sr += d.real() * d.real();
      si += d.imag() * d.imag();
    }
    const double norm = static_cast<double>(B) * static_cast<double>(B - 1);
    r.profile.err.emplace_back(std::sqrt(sr / norm), std::sqrt(si / norm));
  }
  for (auto* meta : {&r.profile.meta, &r.blocks.meta}) {
    meta->push_back({"omega", "1"});
    meta->push_back({"k", format_number(kTwoPi)});
  }
  return r;
}
}  // namespace

TEST(Fitting, BothModelsOnTheSamePointsAndTheAicPrefersTheReflection) {
  const auto b = drifting_blocks(0.0, 1);
  const auto f = fit_both_models(b.profile, "synthetic", b.blocks, "synthetic_blocks", 5.0, 250.0);
  // 5 d from each wall of a 250 d strip: z in [0.02, h - 0.02] L.
  EXPECT_NEAR(f.two_wave.data.z_min, 0.02, kHeight / 49);
  EXPECT_NEAR(f.two_wave.data.z_max, kHeight - 0.02, kHeight / 49);
  EXPECT_EQ(f.plane.data.z, f.two_wave.data.z);
  EXPECT_EQ(f.preferred, fit::Model::two_wave);  // the mode has a reflection from the top
  ASSERT_TRUE(app::has_c_and_D(f.two_wave.fit));
  EXPECT_NEAR(f.two_wave.fit.c, 0.025, 5 * f.two_wave.fit.c_err_scaled);
  EXPECT_NEAR(f.two_wave.fit.D, 0.01, 5 * f.two_wave.fit.D_err_scaled);
  ASSERT_TRUE(f.two_wave.blocks.has_value());
  EXPECT_EQ(f.two_wave.blocks->blocks, 8u);
  EXPECT_EQ(f.blocks_file, "synthetic_blocks");
  // A stationary run: no warning.
  EXPECT_EQ(app::drift_warning(f.two_wave), "");
  const std::string brief = fit::brief_report(f.two_wave.fit);
  EXPECT_EQ(brief.rfind("two-wave fit: converged", 0), 0u) << brief;
  EXPECT_NE(brief.find("; c = 0.02"), std::string::npos) << brief;
  EXPECT_NE(brief.find(", D = 0.01"), std::string::npos) << brief;
}

TEST(Fitting, ADriftingDiffusivityIsNamedAndTheJackknifeNeedsACAndD) {
  // D grows by 4 % per block: the blocks' pseudo-values trend far beyond their scatter.
  const auto b = drifting_blocks(0.04, 2);
  const auto f = fit_both_models(b.profile, "synthetic", b.blocks, "synthetic_blocks", 5.0, 250.0);
  ASSERT_TRUE(f.two_wave.blocks.has_value());
  EXPECT_GT(f.two_wave.blocks->D_trend, 0);
  const std::string w = app::drift_warning(f.two_wave);
  EXPECT_NE(w.find("D drifts over the run (t = "), std::string::npos) << w;
  // Without blocks, or without a (c, D), there is no jackknife and so no warning.
  const auto nb = fit_both_models(b.profile, "synthetic", std::nullopt, "", 5.0, 250.0);
  EXPECT_FALSE(nb.two_wave.blocks.has_value());
  EXPECT_EQ(nb.blocks_file, "");
  EXPECT_EQ(app::drift_warning(nb.two_wave), "");
  app::ModelFit failed = f.two_wave;
  failed.fit.summary.status = fit::FitStatus::no_convergence;
  EXPECT_FALSE(app::has_c_and_D(failed.fit));
}

TEST(Fitting, TheDriftWarningNamesEachQuantityBeyondThreeErrors) {
  app::ModelFit f;
  f.blocks = fit::BlockErrors{};
  f.blocks->c_trend = 1e-6;
  f.blocks->c_trend_err = 2e-6;   // t = 0.5
  f.blocks->D_trend = -2e-5;
  f.blocks->D_trend_err = 4e-6;   // t = -5
  EXPECT_EQ(app::drift_warning(f), "D drifts over the run (t = -5 over its blocks)");
  f.blocks->c_trend = 7.5e-6;     // t = 3.75
  EXPECT_EQ(app::drift_warning(f), "c drifts over the run (t = 3.8 over its blocks); D drifts over the run (t = -5 over its blocks)");
  f.blocks->D_trend_err = 0;      // no error: no t
  EXPECT_EQ(app::drift_warning(f), "c drifts over the run (t = 3.8 over its blocks)");
}

// The ensemble over a point's replicas: on synthetic replicas of a known scatter, mean ± t68
// standard errors covers the truth in about 68 % of 200 trials (inside the binomial window),
// mean ± 1 standard error less often at few replicas (Student's t), and one replica gives no
// error at all.
TEST(Ensemble, CoversTheTruthAtTheNominalRate) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> packing(0.041, 0.0005);  // fig3's c over seeds
  for (const std::size_t n : {4u, 8u}) {
    int covered_t = 0, covered_1 = 0;
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<double> c(n);
      for (auto& v : c) v = packing(rng);
      const auto e = fit::ensemble(c);
      ASSERT_EQ(e.n, n);
      covered_t += std::abs(e.mean - 0.041) <= e.t68 * e.standard_error;
      covered_1 += std::abs(e.mean - 0.041) <= e.standard_error;
    }
    EXPECT_GE(covered_t, 120) << n << " replicas";
    EXPECT_LE(covered_t, 152) << n << " replicas";
    EXPECT_LT(covered_1, covered_t) << n << " replicas";
  }
  const auto one = fit::ensemble({0.041});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.mean, 0.041);
  EXPECT_TRUE(std::isnan(one.standard_error));
  // A replica whose fit gave no value (NaN) is left out.
  const auto some = fit::ensemble({1.0, std::nan(""), 3.0});
  EXPECT_EQ(some.n, 2u);
  EXPECT_DOUBLE_EQ(some.mean, 2.0);
  EXPECT_DOUBLE_EQ(some.standard_error, 1.0);  // sd sqrt(2), over sqrt(2)
  EXPECT_DOUBLE_EQ(some.t68, 1.837);
}
