// Fitting: the variable-projection Jacobian against finite differences and against a
// brute-force fit, recovery of known (c, D) from synthetic profiles with honest errors, the
// joint fit, and analyse on synthetic fields with known P(z) and known mode powers.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <tuple>
#include <unsupported/Eigen/NumericalDiff>
#include <unsupported/Eigen/LevenbergMarquardt>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/continuum/exact.hpp"
#include "granwave/continuum/run.hpp"
#include "granwave/core/errors.hpp"
#include "test_names.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/fit/analyse.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/profile_fit.hpp"
#include <nlohmann/json.hpp>

using namespace granwave;
using namespace granwave::fit;
namespace fs = std::filesystem;

namespace {
constexpr double kTwoPi = 6.283185307179586;

// Exact strip mode sampled on n points of [z0, z1], with Gaussian noise sigma (and error
// columns) if sigma > 0.
ProfileData synthetic(double c, double D, TopBoundary top, double sigma, std::mt19937_64& rng,
                      std::size_t n = 60, double omega = 1.0, double k = kTwoPi) {
  const double h = 0.559;
  const auto m = continuum::exact_strip_mode(omega, k, c, D, h, top, {0.0, -1.0});
  std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
  ProfileData d;
  d.omega = omega;
  d.k = k;
  d.weighted = sigma > 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 0.02 + (h - 0.04) * static_cast<double>(i) / static_cast<double>(n - 1);
    cplx p = m(z);
    if (sigma > 0) p += cplx(noise(rng), noise(rng));
    d.z.push_back(z);
    d.p.push_back(p);
    d.w.push_back(sigma > 0 ? 1.0 / sigma : 1.0);
  }
  d.z_min = d.z.front();
  d.z_max = d.z.back();
  return d;
}
Model model_for(TopBoundary top) { return top == TopBoundary::absorbing ? Model::plane : Model::two_wave; }
// The window for an honest 1-sigma interval over 200 realisations: covered in 120-152.
void expect_honest_coverage(int covered_c, int covered_D) {
  EXPECT_GE(covered_c, 120);
  EXPECT_LE(covered_c, 152);
  EXPECT_GE(covered_D, 120);
  EXPECT_LE(covered_D, 152);
}
}  // namespace

TEST(Fit, JacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(1);
  for (auto model : {Model::plane, Model::two_wave}) {
    const auto d = synthetic(0.025, 0.01, TopBoundary::dirichlet, 0.01, rng);
    const cplx q(-38.0, 1.7);  // away from the optimum, where the second term matters
    std::vector<double> r, jr, ji, rp, rm, dummy1, dummy2;
    projected_residual(d, model, q, r, jr, ji);
    const double h = 1e-6;
    for (int t = 0; t < 2; ++t) {
      const cplx dq = t == 0 ? cplx(h, 0) : cplx(0, h);
      projected_residual(d, model, q + dq, rp, dummy1, dummy2);
      projected_residual(d, model, q - dq, rm, dummy1, dummy2);
      double worst = 0, scale = 0;
      for (std::size_t i = 0; i < r.size(); ++i) {
        const double fd = (rp[i] - rm[i]) / (2 * h);
        const double an = t == 0 ? jr[i] : ji[i];
        worst = std::max(worst, std::abs(fd - an));
        scale = std::max(scale, std::abs(an));
      }
      // Central differences at h = 1e-6 are good to ~1e-8 relative here.
      EXPECT_LT(worst, 1e-6 * scale) << to_string(model) << " parameter " << t;
    }
  }
}

namespace {
// Brute force: LM over (Re q, Im q, Re a, Im a) of the plane model with numerical derivatives.
struct BruteForce {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  using QRSolver = Eigen::ColPivHouseholderQR<Eigen::MatrixXd>;
  const ProfileData* d;
  int inputs() const { return 4; }
  int values() const { return static_cast<int>(2 * d->z.size()); }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const cplx q(x(0), x(1)), a(x(2), x(3));
    const std::size_t n = d->z.size();
    for (std::size_t i = 0; i < n; ++i) {
      const cplx r = d->p[i] - a * std::exp(cplx(0, 1) * q * d->z[i]);
      f(static_cast<Eigen::Index>(i)) = d->w[i] * r.real();
      f(static_cast<Eigen::Index>(n + i)) = d->w[i] * r.imag();
    }
    return 0;
  }
};
}  // namespace

TEST(Fit, VariableProjectionAgreesWithBruteForce) {
  std::mt19937_64 rng(2);
  const auto d = synthetic(0.025, 0.01, TopBoundary::absorbing, 0.02, rng);
  const auto vp = fit_profile(d, Model::plane);
  ASSERT_TRUE(vp.summary.converged()) << vp.summary.message;
  Eigen::NumericalDiff<BruteForce> functor;
  functor.d = &d;
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<BruteForce>> lm(functor);
  Eigen::VectorXd x(4);
  x << vp.q.real() * 1.01, vp.q.imag() * 0.9, vp.amplitudes[0].real() + 0.05, vp.amplitudes[0].imag();
  lm.setXtol(1e-14);
  lm.setFtol(1e-14);
  lm.minimize(x);
  EXPECT_NEAR(x(0), vp.q.real(), 1e-7 * std::abs(vp.q));
  EXPECT_NEAR(x(1), vp.q.imag(), 1e-7 * std::abs(vp.q));
  EXPECT_NEAR(x(2), vp.amplitudes[0].real(), 1e-7);
  EXPECT_NEAR(x(3), vp.amplitudes[0].imag(), 1e-7);
}

class FitTops : public ::testing::TestWithParam<TopBoundary> {};

TEST_P(FitTops, NoiseFreeRecoveryTo1e8) {
  std::mt19937_64 rng(3);
  const auto d = synthetic(0.025, 0.01, GetParam(), 0.0, rng);
  const auto f = fit_profile(d, model_for(GetParam()));
  ASSERT_TRUE(f.summary.converged()) << f.summary.message;
  EXPECT_NEAR(f.c, 0.025, 1e-8 * 0.025);
  EXPECT_NEAR(f.D, 0.01, 1e-8 * 0.01);
}

TEST_P(FitTops, NoisyRecoveryWithinStatedErrorsAndHonestCoverage) {
  std::mt19937_64 rng(4);
  int covered_c = 0, covered_D = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    const auto d = synthetic(0.025, 0.01, GetParam(), 0.03, rng);
    const auto f = fit_profile(d, model_for(GetParam()));
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    EXPECT_LT(std::abs(f.c - 0.025), 5 * f.c_err);  // never wildly off
    covered_c += std::abs(f.c - 0.025) <= f.c_err;
    covered_D += std::abs(f.D - 0.01) <= f.D_err;
  }
  expect_honest_coverage(covered_c, covered_D);
}

// Error columns three times too small (as a profile's misfit or correlated noise makes them
// in effect): reduced chi2 ~ 9, and the errors scaled by its square root cover the truth as
// honest ones do, where the unscaled ones cover it in a third of the trials or fewer.
TEST_P(FitTops, ErrorsScaledByTheMisfitCoverWhenTheErrorColumnsUnderstate) {
  std::mt19937_64 rng(7);
  int covered_c = 0, covered_D = 0, covered_c_raw = 0, covered_D_raw = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    auto d = synthetic(0.025, 0.01, GetParam(), 0.03, rng);
    for (auto& w : d.w) w *= 3.0;
    const auto f = fit_profile(d, model_for(GetParam()));
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    EXPECT_GT(f.misfit_scale, 2.4);
    EXPECT_LT(f.misfit_scale, 3.6);
    EXPECT_DOUBLE_EQ(f.c_err_scaled, f.c_err * f.misfit_scale);
    EXPECT_DOUBLE_EQ(f.D_err_scaled, f.D_err * f.misfit_scale);
    covered_c += std::abs(f.c - 0.025) <= f.c_err_scaled;
    covered_D += std::abs(f.D - 0.01) <= f.D_err_scaled;
    covered_c_raw += std::abs(f.c - 0.025) <= f.c_err;
    covered_D_raw += std::abs(f.D - 0.01) <= f.D_err;
  }
  expect_honest_coverage(covered_c, covered_D);
  EXPECT_LE(covered_c_raw, 67);
  EXPECT_LE(covered_D_raw, 67);
}

// Honest errors: the scale stays near 1 and never below it; unweighted data are scaled by the
// misfit already, and get no second scale.
TEST_P(FitTops, HonestOrUnweightedErrorsAreNotScaledAgain) {
  std::mt19937_64 rng(8);
  for (int t = 0; t < 20; ++t) {
    const auto d = synthetic(0.025, 0.01, GetParam(), 0.03, rng);
    const auto f = fit_profile(d, model_for(GetParam()));
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    EXPECT_GE(f.misfit_scale, 1.0);
    EXPECT_LT(f.misfit_scale, 1.25);
    EXPECT_EQ(f.misfit_scale, f.summary.reduced_chi2 > 1 ? std::sqrt(f.summary.reduced_chi2) : 1.0);
    auto u = d;
    u.weighted = false;
    for (auto& w : u.w) w = 1.0;
    const auto g = fit_profile(u, model_for(GetParam()));
    EXPECT_EQ(g.misfit_scale, 1.0);
    EXPECT_EQ(g.c_err_scaled, g.c_err);
    EXPECT_EQ(g.D_err_scaled, g.D_err);
  }
}

INSTANTIATE_TEST_SUITE_P(TopBoundaries, FitTops,
                         ::testing::Values(TopBoundary::dirichlet, TopBoundary::neumann,
                                           TopBoundary::absorbing),
                         top_boundary_name);

TEST(Fit, JointFitRecoversSharedSpeedAndDiffusivity) {
  std::mt19937_64 rng(5);
  std::vector<ProfileData> data;
  for (auto [omega, k] : {std::pair{1.0, kTwoPi}, std::pair{1.0, 2 * kTwoPi}, std::pair{1.5, kTwoPi}})
    data.push_back(synthetic(0.025, 0.01, TopBoundary::dirichlet, 0.0, rng, 60, omega, k));
  const auto jf = fit_joint(data, Model::two_wave, false);
  ASSERT_TRUE(jf.summary.converged()) << jf.summary.message;
  EXPECT_NEAR(jf.c, 0.025, 1e-8 * 0.025);
  EXPECT_NEAR(jf.D, 0.01, 1e-8 * 0.01);
  EXPECT_EQ(jf.each.size(), 3u);
}

TEST(Fit, JointErrorsScaledByTheMisfit) {
  std::mt19937_64 rng(9);
  std::vector<ProfileData> data;
  for (auto [omega, k] : {std::pair{1.0, kTwoPi}, std::pair{1.5, kTwoPi}}) {
    data.push_back(synthetic(0.025, 0.01, TopBoundary::dirichlet, 0.03, rng, 60, omega, k));
    for (auto& w : data.back().w) w *= 3.0;  // errors three times too small
  }
  for (bool d_power : {false, true}) {
    const auto jf = fit_joint(data, Model::two_wave, d_power);
    ASSERT_TRUE(jf.summary.converged()) << jf.summary.message;
    EXPECT_NEAR(jf.misfit_scale, 3.0, 0.6);
    EXPECT_DOUBLE_EQ(jf.misfit_scale, std::sqrt(jf.summary.reduced_chi2));
    EXPECT_DOUBLE_EQ(jf.c_err_scaled, jf.c_err * jf.misfit_scale);
    EXPECT_DOUBLE_EQ(jf.D_err_scaled, jf.D_err * jf.misfit_scale);
    EXPECT_DOUBLE_EQ(jf.beta_err_scaled, jf.beta_err * jf.misfit_scale);
  }
}

TEST(Fit, NonDecayingProfileIsNotASilentNumber) {
  std::mt19937_64 rng(6);
  auto d = synthetic(0.025, 0.01, TopBoundary::absorbing, 0.0, rng);
  for (std::size_t i = 0; i < d.z.size(); ++i) d.p[i] = std::exp(cplx(0, -40.0) * d.z[i]) * std::exp(2.0 * d.z[i]);
  const auto f = fit_profile(d, Model::plane);  // grows with z: Im q < 0, no D > 0
  EXPECT_FALSE(f.summary.converged());
  EXPECT_NE(f.summary.message.find("no (c, D)"), std::string::npos) << f.summary.message;
}

namespace {
// A profile as analyse makes it: the mean of `blocks` block profiles and their standard errors,
// the blocks being the exact strip mode turned by e^{i phi} plus noise whose part along the
// local signal (amplitude) is `aniso` times the part across it (phase), as in fig3's fields
// (2.2 pooled over z, 8 blocks). The same noise draws for every phi. Block b's mode has
// diffusivity D_of(b) (one period per block).
struct MadeBlocks {
  Profile profile;
  ProfileBlocks blocks;
};
MadeBlocks made_blocks(double phi, double aniso, std::uint64_t seed, double omega = 1.0, double k = kTwoPi,
                       int blocks = 8, std::size_t n = 60, const std::function<double(int)>& D_of = [](int) { return 0.01; },
                       double sigma = 0.05) {
  const double h = 0.559;
  std::vector<continuum::StripMode> modes;
  for (int b = 0; b < blocks; ++b)
    modes.push_back(continuum::exact_strip_mode(omega, k, 0.025, D_of(b), h, TopBoundary::dirichlet, {0.0, -1.0}));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  const cplx turn = std::polar(1.0, phi);
  MadeBlocks out;
  Profile& prof = out.profile;
  prof.set("omega", omega);
  prof.set("k", k);
  out.blocks.p.resize(static_cast<std::size_t>(blocks));
  out.blocks.periods.assign(static_cast<std::size_t>(blocks), 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 0.02 + (h - 0.04) * static_cast<double>(i) / static_cast<double>(n - 1);
    cplx mean = 0;
    for (int bi = 0; bi < blocks; ++bi) {
      const cplx mz = modes[static_cast<std::size_t>(bi)](z) * turn, u = mz / std::abs(mz);
      const double along = aniso * noise(rng), across = noise(rng);
      out.blocks.p[static_cast<std::size_t>(bi)].push_back(mz + u * cplx(along, across));
      mean += out.blocks.p[static_cast<std::size_t>(bi)].back();
    }
    mean /= static_cast<double>(blocks);
    double vr = 0, vi = 0;
    for (const auto& b : out.blocks.p) {
      vr += std::norm(b.back().real() - mean.real());
      vi += std::norm(b.back().imag() - mean.imag());
    }
    const double scale = 1.0 / (static_cast<double>(blocks - 1) * static_cast<double>(blocks));
    prof.z.push_back(z);
    prof.p.push_back(mean);
    prof.err.emplace_back(std::sqrt(vr * scale), std::sqrt(vi * scale));
  }
  out.blocks.z = prof.z;
  return out;
}
Profile block_profile(double phi, double aniso, std::uint64_t seed, double omega = 1.0, double k = kTwoPi) {
  return made_blocks(phi, aniso, seed, omega, k).profile;
}
}  // namespace

// The phase reference of P is a convention (the drive's phase, the time coordinate's origin;
// DEM and continuum fields differ in it by omega si dt / 2): a turned profile is the same wave
// and must fit the same q, c and D, with its amplitudes turned. With anisotropic block errors
// a turn changes each point's re_err and im_err; weighting Re and Im by their own errors (as
// granwave did before) fails this test: c moved by 1.5e-5 to 5.7e-4 and D by 0.7 % to 2 %
// relative, where the stated error of D is ~1.6 %.
TEST(Fit, ATurnedProfileFitsTheSameWave) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    const auto d0 = select_points(block_profile(0.0, 2.2, seed), "p0", 0.0, 1.0, Model::two_wave);
    const auto f0 = fit_profile(d0, Model::two_wave);
    ASSERT_TRUE(f0.summary.converged()) << f0.summary.message;
    for (double phi : {0.3, 1.1, -2.0}) {
      const auto d = select_points(block_profile(phi, 2.2, seed), "p", 0.0, 1.0, Model::two_wave);
      const auto f = fit_profile(d, Model::two_wave);
      ASSERT_TRUE(f.summary.converged()) << f.summary.message;
      EXPECT_NEAR(f.c, f0.c, 1e-10 * f0.c) << "seed " << seed << " phi " << phi;
      EXPECT_NEAR(f.D, f0.D, 1e-9 * f0.D) << "seed " << seed << " phi " << phi;
      EXPECT_NEAR(f.c_err, f0.c_err, 1e-8 * f0.c_err);
      EXPECT_NEAR(f.D_err, f0.D_err, 1e-8 * f0.D_err);
      EXPECT_NEAR(f.summary.chi2, f0.summary.chi2, 1e-8 * f0.summary.chi2);
      for (std::size_t j = 0; j < f.amplitudes.size(); ++j)
        EXPECT_LT(std::abs(f.amplitudes[j] - f0.amplitudes[j] * std::polar(1.0, phi)), 1e-8 * std::abs(f0.amplitudes[j]));
    }
  }
  // The joint fit likewise, each profile turned by its own angle.
  std::vector<ProfileData> a, b;
  for (auto [omega, k, phi] : {std::tuple{1.0, kTwoPi, 0.7}, std::tuple{1.5, kTwoPi, -1.3}}) {
    a.push_back(select_points(block_profile(0.0, 2.2, 21, omega, k), "a", 0.0, 1.0, Model::two_wave));
    b.push_back(select_points(block_profile(phi, 2.2, 21, omega, k), "b", 0.0, 1.0, Model::two_wave));
  }
  const auto ja = fit_joint(a, Model::two_wave, false), jb = fit_joint(b, Model::two_wave, false);
  ASSERT_TRUE(ja.summary.converged() && jb.summary.converged());
  EXPECT_NEAR(jb.c, ja.c, 1e-10 * ja.c);
  EXPECT_NEAR(jb.D, ja.D, 1e-9 * ja.D);
  EXPECT_NEAR(jb.c_err, ja.c_err, 1e-8 * ja.c_err);
  EXPECT_NEAR(jb.D_err, ja.D_err, 1e-8 * ja.D_err);
}

// The jackknife over the blocks behind a profile: its errors of c and D cover the truth at the
// nominal rate (fig3's anisotropic block noise, 8 blocks: the error has 7 degrees of freedom,
// so ~65 % is expected, inside the window), with or without a turn of the phase
// reference; the blocks are the profile's (check_blocks_match); and in a stationary run the
// trend's standard error is honest too.
TEST(Fit, JackknifeErrorsCoverTheTruth) {
  int covered_c = 0, covered_D = 0, trend_c = 0, trend_D = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    const auto mb = made_blocks(t % 2 == 0 ? 0.0 : 1.1, 2.2, 1000 + static_cast<std::uint64_t>(t));
    check_blocks_match(mb.blocks, "blocks", mb.profile, "profile");
    const auto d = select_points(mb.profile, "profile", 0.0, 1.0, Model::two_wave);
    const auto f = fit_profile(d, Model::two_wave);
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    const auto be = block_errors(mb.profile, mb.blocks, "profile", d.z_min, d.z_max, Model::two_wave);
    ASSERT_EQ(be.blocks, 8u);
    ASSERT_EQ(be.failed, 0u);
    ASSERT_TRUE(std::isfinite(be.c_err) && std::isfinite(be.D_err));
    EXPECT_LT(std::abs(f.c - 0.025), 8 * be.c_err);  // never wildly off
    covered_c += std::abs(f.c - 0.025) <= be.c_err;
    covered_D += std::abs(f.D - 0.01) <= be.D_err;
    trend_c += std::abs(be.c_trend) <= be.c_trend_err;
    trend_D += std::abs(be.D_trend) <= be.D_trend_err;
    ASSERT_EQ(be.block_period.size(), 8u);
    EXPECT_EQ(be.block_period[3], 3.5);
  }
  expect_honest_coverage(covered_c, covered_D);
  // |t| <= 1 for Student's t on 6 degrees of freedom: 64 % (129 of 200). Over 1,000 trials
  // of this test (its first 200 are these) the trend's t stayed within 1 in 65 % for c and
  // 59 % for D: the trend's error of D is a little optimistic (docs/fit.md). The window
  // fails an error wrong by a factor 1.3 either way.
  EXPECT_GE(trend_c, 105);
  EXPECT_LE(trend_c, 150);
  EXPECT_GE(trend_D, 105);
  EXPECT_LE(trend_D, 150);
}

// D drifting by 5 % of itself per period (block; 0.0082 to 0.0118 over the run): the
// single-block fits find the drift, its slope within reach of its standard error; c, which
// does not drift, shows none.
TEST(Fit, JackknifeTrendFindsADriftingDiffusivity) {
  // Noise-free blocks: each block's linearised estimate is its own D, the slope exact.
  const auto exact = made_blocks(0.0, 2.2, 1, 1.0, kTwoPi, 8, 60, [](int b) { return 0.01 * (1.0 + 0.05 * (b - 3.5)); }, 1e-9);
  const auto de = select_points(exact.profile, "profile", 0.0, 1.0, Model::two_wave);
  const auto bx = block_errors(exact.profile, exact.blocks, "profile", de.z_min, de.z_max, Model::two_wave);
  for (int b = 0; b < 8; ++b) EXPECT_NEAR(bx.block_D[static_cast<std::size_t>(b)], 0.01 * (1.0 + 0.05 * (b - 3.5)), 1e-3 * 0.01);
  EXPECT_NEAR(bx.D_trend, 5e-4, 1e-3 * 5e-4);
  EXPECT_NEAR(bx.c_trend, 0.0, 1e-3 * 0.025 / 8);
  int found = 0;
  for (std::uint64_t seed = 40; seed < 50; ++seed) {
    const auto mb = made_blocks(0.0, 2.2, seed, 1.0, kTwoPi, 8, 60, [](int b) { return 0.01 * (1.0 + 0.05 * (b - 3.5)); });
    const auto d = select_points(mb.profile, "profile", 0.0, 1.0, Model::two_wave);
    const auto be = block_errors(mb.profile, mb.blocks, "profile", d.z_min, d.z_max, Model::two_wave);
    ASSERT_EQ(be.failed, 0u);
    EXPECT_NEAR(be.D_trend, 5e-4, 4 * be.D_trend_err) << "seed " << seed;
    found += be.D_trend / be.D_trend_err > 3;
    EXPECT_LT(std::abs(be.c_trend / be.c_trend_err), 4.5) << "seed " << seed;
  }
  EXPECT_GE(found, 8);
}

// Two of three blocks alike at one height: the fit leaving out the third has a zero error
// there, which select_points refuses; the jackknife counts it as failed and gives no errors,
// instead of calling the user's files bad input.
TEST(Fit, JackknifeWithAnUnfittableLeaveOneOutGivesNoErrors) {
  auto mb = made_blocks(0.0, 2.2, 7, 1.0, kTwoPi, 3);
  const std::size_t k = 20;
  mb.blocks.p[1][k] = mb.blocks.p[0][k];
  const auto m = mb.blocks.mean_without(3);
  mb.profile.p = m;
  double vr = 0, vi = 0;
  for (const auto& b : mb.blocks.p) {
    vr += std::norm(b[k].real() - m[k].real());
    vi += std::norm(b[k].imag() - m[k].imag());
  }
  mb.profile.err[k] = {std::sqrt(vr / 6.0), std::sqrt(vi / 6.0)};
  check_blocks_match(mb.blocks, "blocks", mb.profile, "profile");
  BlockErrors be;
  ASSERT_NO_THROW(be = block_errors(mb.profile, mb.blocks, "profile", 0.0, 1.0, Model::two_wave));
  EXPECT_EQ(be.failed, 1u);
  EXPECT_TRUE(std::isnan(be.c_err) && std::isnan(be.D_err));
  EXPECT_EQ(be.block_D.size(), 3u);  // the pseudo-values, with the profile's weights, are there
  EXPECT_TRUE(std::isfinite(be.block_D[2]));
}

// The joint fit's jackknife (block b of every profile out together): two profiles at omega =
// 1 and 1.5 with fig3's anisotropic block noise; its errors of c and D, and of beta with
// D = D0 omega^beta (beta = 0 here), cover the truth at the nominal rate. Profiles with
// different block counts get none, and say why.
TEST(Fit, JointJackknifeErrorsCoverTheTruth) {
  int covered_c = 0, covered_D = 0, covered_beta = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    std::vector<Profile> profiles;
    std::vector<ProfileBlocks> blocks;
    std::vector<ProfileData> data;
    std::vector<double> lo, hi;
    for (const double omega : {1.0, 1.5}) {
      auto mb = made_blocks(0.0, 2.2, 5000 + 2 * static_cast<std::uint64_t>(t) + (omega > 1 ? 1 : 0), omega);
      data.push_back(select_points(mb.profile, "p", 0.0, 1.0, Model::two_wave));
      lo.push_back(data.back().z_min);
      hi.push_back(data.back().z_max);
      profiles.push_back(std::move(mb.profile));
      blocks.push_back(std::move(mb.blocks));
    }
    const std::vector<std::string> where{"a", "b"};
    const auto jf = fit_joint(data, Model::two_wave, false);
    ASSERT_TRUE(jf.summary.converged()) << jf.summary.message;
    const auto je = joint_block_errors(profiles, blocks, where, lo, hi, Model::two_wave, false);
    ASSERT_TRUE(je.ok) << je.message;
    ASSERT_EQ(je.blocks, 8u);
    covered_c += std::abs(jf.c - 0.025) <= je.c_err;
    covered_D += std::abs(jf.D - 0.01) <= je.D_err;
    const auto jp = fit_joint(data, Model::two_wave, true);
    ASSERT_TRUE(jp.summary.converged()) << jp.summary.message;
    const auto jq = joint_block_errors(profiles, blocks, where, lo, hi, Model::two_wave, true);
    ASSERT_TRUE(jq.ok) << jq.message;
    covered_beta += std::abs(jp.beta) <= jq.beta_err;
  }
  expect_honest_coverage(covered_c, covered_D);
  EXPECT_GE(covered_beta, 120);
  EXPECT_LE(covered_beta, 152);
  // Other block counts: no joint jackknife, and the reason.
  auto a = made_blocks(0.0, 2.2, 1), b = made_blocks(0.0, 2.2, 2, 1.5, kTwoPi, 4);
  const auto je = joint_block_errors({a.profile, b.profile}, {a.blocks, b.blocks}, {"a.csv", "b.csv"}, {0.0, 0.0},
                                     {1.0, 1.0}, Model::two_wave, false);
  EXPECT_FALSE(je.ok);
  EXPECT_NE(je.message.find("b.csv has 4 blocks, a.csv 8"), std::string::npos) << je.message;
}

TEST(Fit, TooFewPointsIsBadInput) {
  Profile p;
  p.set("omega", 1.0);
  p.set("k", kTwoPi);
  p.z = {0.0, 0.1, 0.2};
  p.p = {1.0, 0.5, 0.25};
  EXPECT_THROW(select_points(p, "p.csv", 0.0, 1.0, Model::two_wave), InputError);
  Profile nok = p;
  nok.meta.clear();
  EXPECT_THROW(select_points(nok, "p.csv", 0.0, 1.0, Model::plane), InputError);
}

TEST(Analyse, SyntheticFieldReturnsItsProfileAndModePower) {
  // sin(kx) Re[P e^{i w t}] plus another mode, a 2 omega harmonic, a mean and noise, as window
  // means on cell centres; 3 discarded periods of junk first.
  const std::size_t nx = 32, nz = 6, W = 16, M = 12, discard = 3;
  const double omega = 1.0, k = 2 * kTwoPi, window = kTwoPi / omega / static_cast<double>(W);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j) lay.z.push_back(0.1 * static_cast<double>(j));
  lay.fields.push_back({"E", "test", "1"});
  lay.attributes = {{"omega", omega}, {"k", k}, {"mode", std::int64_t{2}}, {"windows_per_period", std::int64_t{W}},
                    {"window_length", window}, {"discard_periods", std::int64_t{discard}},
                    {"blocks", std::int64_t{12}}, {"origin", std::string("synthetic")}};
  const auto dir = fs::temp_directory_path() / "granwave_test_analyse";
  fs::create_directories(dir);
  std::vector<cplx> P(nz);
  for (std::size_t j = 0; j < nz; ++j) P[j] = std::polar(1.0 - 0.1 * static_cast<double>(j), -3.0 * static_cast<double>(j));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  auto wm = [&](cplx a, double w, double t0) {
    const cplx I(0, 1);
    return (a * (std::exp(I * w * (t0 + window)) - std::exp(I * w * t0)) / (I * w * window)).real();
  };
  {
    FieldsWriter out(dir / "fields.nc", lay);
    std::vector<double> f(nz * nx);
    for (std::size_t w = 0; w < (discard + M) * W; ++w) {
      const double t0 = static_cast<double>(w) * window;
      for (std::size_t j = 0; j < nz; ++j)
        for (std::size_t i = 0; i < nx; ++i) {
          const double x = lay.x[i];
          f[j * nx + i] = w < discard * W ? 50.0 * noise(rng)
                                          : std::sin(k * x) * wm(P[j], omega, t0) +
                                                0.5 * std::sin(3 * kTwoPi * x) * wm({1, 0}, omega, t0) +
                                                0.3 * std::sin(k * x) * wm({0, 1}, 2 * omega, t0) + 7.0 +
                                                noise(rng);
        }
      out.append(t0, t0 + window, {f.data()});
    }
    out.close();
  }
  const auto a = analyse_fields(dir / "fields.nc", dir / "out");
  ASSERT_EQ(a.fields.size(), 1u);
  EXPECT_EQ(a.periods, static_cast<std::int64_t>(M));
  const auto& prof = a.fields[0].profile;
  ASSERT_TRUE(prof.has_errors());
  // Noise 0.05 per cell and window: sigma of Re P and Im P is 0.05 sqrt(2/nx) sqrt(2/(M W)).
  const double sigma = 0.05 * std::sqrt(2.0 / nx) * std::sqrt(2.0 / (M * W));
  double ratio_sum = 0;
  for (std::size_t j = 0; j < nz; ++j) {
    EXPECT_LT(std::abs(prof.p[j].real() - P[j].real()), 4 * sigma) << "row " << j;
    EXPECT_LT(std::abs(prof.p[j].imag() - P[j].imag()), 4 * sigma) << "row " << j;
    ratio_sum += (prof.err[j].real() + prof.err[j].imag()) / sigma;
  }
  // The block errors (12 blocks: 11 degrees of freedom each, 12 estimates) average to sigma;
  // the mean of 12 such ratios has a spread of about 0.06.
  EXPECT_NEAR(ratio_sum / (2.0 * nz), 1.0, 0.25);
  EXPECT_TRUE(fs::exists(dir / "out" / "profile_E.csv"));
  EXPECT_TRUE(fs::exists(dir / "out" / "spectrum.nc"));
  EXPECT_TRUE(fs::exists(dir / "out" / "analysis.json"));
}

// A stop asked for during the analysis (SIGINT/SIGTERM set the flag keep_going reads) ends it
// with RunError, and writes none of its results: they appear together, after every field.
TEST(Analyse, AStoppedAnalysisWritesNothing) {
  const std::size_t nx = 8, nz = 3, W = 8, M = 40;
  const double omega = 1.0, window = kTwoPi / static_cast<double>(W);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j) lay.z.push_back(0.1 * static_cast<double>(j));
  lay.fields = {{"E", "test", "1"}, {"T", "test", "1"}};
  lay.attributes = {{"omega", omega}, {"k", kTwoPi}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{W}},
                    {"window_length", window}, {"discard_periods", std::int64_t{0}}, {"blocks", std::int64_t{4}},
                    {"origin", std::string("synthetic")}};
  const auto dir = fs::temp_directory_path() / "granwave_test_analyse_stop";
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    FieldsWriter out(dir / "fields.nc", lay);
    std::vector<double> f(nz * nx), g(nz * nx);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0.0, 1.0);
    for (std::size_t w = 0; w < M * W; ++w) {
      for (std::size_t c = 0; c < nz * nx; ++c) f[c] = noise(rng), g[c] = noise(rng);
      out.append(static_cast<double>(w) * window, static_cast<double>(w + 1) * window, {f.data(), g.data()});
    }
    out.close();
  }
  // Stopped at the second field's first chunk: E is analysed, nothing is written.
  int asked = 0;
  EXPECT_THROW(analyse_fields(dir / "fields.nc", dir / "out", 0, -1, [&] { return ++asked < 4; }), RunError);
  EXPECT_EQ(asked, 4);  // (3 chunks of 128 frames of 320 per field)
  for (const char* f : {"profile_E.csv", "profile_E_blocks.csv", "profile_T.csv", "spectrum.nc", "analysis.json"})
    EXPECT_FALSE(fs::exists(dir / "out" / f)) << f;
  std::size_t left = 0;
  for (const auto& e : fs::directory_iterator(dir / "out")) left += e.path().filename().string().rfind(".tmp.", 0) == 0;
  EXPECT_EQ(left, 0u) << "a temporary is left";
  // Not stopped: all of them.
  const auto a = analyse_fields(dir / "fields.nc", dir / "out", 0, -1, [] { return true; });
  EXPECT_EQ(a.fields.size(), 2u);
  for (const char* f : {"profile_E.csv", "profile_E_blocks.csv", "profile_T.csv", "spectrum.nc", "analysis.json"})
    EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
}

TEST(Analyse, ModePowerFractionOfKnownModes) {
  // Noise-free: the drive mode sin(kx) cos(wt) has power A^2/4 per row... Exact fractions:
  // power of a sin(k x) cos(w t) term with amplitude A is A^2/4 (four bins of A^2/16).
  const std::size_t nx = 16, nz = 2, W = 8, M = 4;
  const double omega = 1.0, k = kTwoPi, window = kTwoPi / static_cast<double>(W);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back(static_cast<double>(i) / static_cast<double>(nx));
  lay.z = {0.0, 0.1};
  lay.fields.push_back({"E", "test", "1"});
  lay.attributes = {{"omega", omega}, {"k", k}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{W}},
                    {"window_length", window}, {"discard_periods", std::int64_t{0}}, {"origin", std::string("continuum")}};
  const auto dir = fs::temp_directory_path() / "granwave_test_power";
  fs::create_directories(dir);
  // Sampled point values (not window means): exact bins. Drive A = 2, mode 2k A = 1, 2w A = 1.
  {
    FieldsWriter out(dir / "fields.nc", lay);
    std::vector<double> f(nz * nx);
    for (std::size_t w = 0; w < M * W; ++w) {
      const double t = (static_cast<double>(w) + 0.5) * window;
      for (std::size_t j = 0; j < nz; ++j)
        for (std::size_t i = 0; i < nx; ++i) {
          const double x = lay.x[i];
          f[j * nx + i] = 2.0 * std::sin(k * x) * std::cos(omega * t) + std::sin(2 * k * x) * std::cos(omega * t) +
                          std::sin(k * x) * std::cos(2 * omega * t) + 3.0;
        }
      out.append(t - window / 2, t + window / 2, {f.data()});
    }
    out.close();
  }
  const auto a = analyse_fields(dir / "fields.nc", dir / "out");
  // Powers 4/4 : 1/4 : 1/4 -> fractions 4/6, 1/6, 1/6 (the constant 3 is the excluded mean).
  EXPECT_NEAR(a.fields[0].mode_power_fraction, 4.0 / 6.0, 1e-12);
  EXPECT_NEAR(a.fields[0].k2_power_fraction, 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(a.fields[0].omega2_power_fraction, 1.0 / 6.0, 1e-12);
}

TEST(Analyse, ResponseSpectrumOfKnownLines) {
  // The drive mode with lines at omega, 3/4 omega, 1/2 omega and 2 omega, and a 3 k mode at
  // 3/4 omega that must not count (another x mode): the fractions are the lines' A^2 shares,
  // over the middle half of the rows, where the rows outside carry a different mix.
  const std::size_t nx = 16, nz = 8, W = 8, M = 8;
  const double omega = 1.0, k = kTwoPi, window = kTwoPi / static_cast<double>(W);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back(static_cast<double>(i) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j) lay.z.push_back(0.1 * static_cast<double>(j));
  lay.fields.push_back({"E", "test", "1"});
  lay.attributes = {{"omega", omega}, {"k", k}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{W}},
                    {"window_length", window}, {"discard_periods", std::int64_t{0}}, {"origin", std::string("continuum")}};
  const auto dir = fs::temp_directory_path() / "granwave_test_response";
  fs::create_directories(dir);
  {
    FieldsWriter out(dir / "fields.nc", lay);
    std::vector<double> f(nz * nx);
    for (std::size_t w = 0; w < M * W; ++w) {
      const double t = (static_cast<double>(w) + 0.5) * window;
      for (std::size_t j = 0; j < nz; ++j) {
        const bool middle = j >= nz / 4 && j < 3 * nz / 4;
        const double a1 = 1.0, a34 = middle ? 1.5 : 0.0, a12 = middle ? 0.5 : 0.0, a2 = 0.5;
        for (std::size_t i = 0; i < nx; ++i) {
          const double x = lay.x[i];
          f[j * nx + i] = std::sin(k * x) * (a1 * std::cos(omega * t) + a34 * std::cos(0.75 * omega * t + 0.3) +
                                             a12 * std::cos(0.5 * omega * t) + a2 * std::cos(2 * omega * t)) +
                          std::sin(3 * k * x) * std::cos(0.75 * omega * t) + 2.0;
        }
      }
      out.append(t - window / 2, t + window / 2, {f.data()});
    }
    out.close();
  }
  const auto a = analyse_fields(dir / "fields.nc", dir / "out");
  const auto& r = a.fields[0].response;
  EXPECT_EQ(r.first_row, 2u);
  EXPECT_EQ(r.rows, 4u);
  EXPECT_DOUBLE_EQ(r.resolution, 1.0 / 8.0);
  const double sum = 1.0 + 2.25 + 0.25 + 0.25;
  EXPECT_NEAR(r.drive, 1.0 / sum, 1e-12);
  ASSERT_EQ(r.harmonics.size(), 3u);  // 2, 3 and 4 omega (the last the Nyquist bin of 8 windows a period)
  EXPECT_NEAR(r.harmonics[0].fraction, 0.25 / sum, 1e-12);
  EXPECT_NEAR(r.harmonics[1].fraction, 0.0, 1e-12);
  EXPECT_EQ(r.largest_subharmonic.a, 3);
  EXPECT_EQ(r.largest_subharmonic.b, 4);
  EXPECT_NEAR(r.largest_subharmonic.fraction, 2.25 / sum, 1e-12);
  bool half = false;
  for (const auto& l : r.subharmonics)
    if (l.a == 1 && l.b == 2) {
      half = true;
      EXPECT_NEAR(l.fraction, 0.25 / sum, 1e-12);
    }
  EXPECT_TRUE(half);
  // 27 % at omega and 60 % at 3/4 omega: both rules fire, and the file says it.
  EXPECT_NE(r.warning.find("27 %"), std::string::npos) << r.warning;
  EXPECT_NE(r.warning.find("60 % at 3/4 omega"), std::string::npos) << r.warning;
  const auto j = nlohmann::json::parse(std::ifstream(dir / "out" / "analysis.json"));
  EXPECT_NEAR(j["fields"]["E"]["response"]["drive"].get<double>(), 1.0 / sum, 1e-12);
  EXPECT_EQ(j["fields"]["E"]["response"]["warning"].get<std::string>(), r.warning);
}

TEST(Analyse, ResponseSpectrumBinsAndRules) {
  // M = 8 periods: 1/3 omega falls between bins (nearest: 3/8), 3/8 omega on one; the time
  // mean and whole multiples of omega are never a subharmonic's bin.
  std::vector<double> p(33, 0.0);
  p[0] = 100.0;  // the time mean: excluded from the total
  p[8] = 0.7, p[3] = 0.2, p[16] = 0.1;
  auto r = response_spectrum(p, 8);
  EXPECT_NEAR(r.drive, 0.7, 1e-12);
  EXPECT_TRUE(r.warning.empty()) << r.warning;
  bool third = false;
  for (const auto& l : r.subharmonics) {
    EXPECT_NE(static_cast<std::size_t>(std::lround(l.bin_frequency * 8)) % 8, 0u);
    if (l.a == 1 && l.b == 3) {
      third = true;
      EXPECT_FALSE(l.on_bin);
      EXPECT_DOUBLE_EQ(l.bin_frequency, 3.0 / 8.0);
    }
    if (l.a == 3 && l.b == 8) {
      EXPECT_TRUE(l.on_bin);
    }
  }
  EXPECT_TRUE(third);
  // Half at omega is enough; a quarter at one subharmonic is not too much, just above is.
  p[8] = 0.5, p[3] = 0.25, p[16] = 0.25;
  EXPECT_TRUE(response_spectrum(p, 8).warning.empty());
  p[8] = 0.49, p[3] = 0.26, p[16] = 0.25;
  r = response_spectrum(p, 8);
  EXPECT_NE(r.warning.find("49 %"), std::string::npos) << r.warning;
  EXPECT_NE(r.warning.find("26 % at"), std::string::npos) << r.warning;
}

TEST(Analyse, AttributesThatDisagreeWithTheTimeAxisAreBadInput) {
  // A file from another program: k must be 2 pi mode, windows_per_period windows of
  // window_length must make one period, and the windows must follow each other evenly.
  const std::size_t nx = 8, nz = 2, W = 8, M = 3;
  const double omega = 2.0, period = kTwoPi / omega;
  const auto dir = fs::temp_directory_path() / "granwave_test_consistency";
  fs::create_directories(dir);
  auto attempt = [&](double k, double window_attr, std::size_t gap_at) -> std::string {
    FieldsLayout lay;
    for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
    lay.z = {0.0, 0.1};
    lay.fields.push_back({"E", "test", "1"});
    lay.attributes = {{"omega", omega}, {"k", k}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{W}},
                      {"window_length", window_attr}, {"discard_periods", std::int64_t{0}}};
    const double window = period / static_cast<double>(W);
    {
      FieldsWriter out(dir / "fields.nc", lay);
      std::vector<double> f(nz * nx);
      for (std::size_t w = 0; w < M * W; ++w) {
        const double t0 = (static_cast<double>(w) + (w >= gap_at ? 1.0 : 0.0)) * window;
        for (std::size_t j = 0; j < nz; ++j)
          for (std::size_t i = 0; i < nx; ++i)
            f[j * nx + i] = std::sin(kTwoPi * lay.x[i]) * std::cos(omega * (t0 + 0.5 * window));
        out.append(t0, t0 + window, {f.data()});
      }
      out.close();
    }
    try {
      analyse_fields(dir / "fields.nc", dir / "out");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const double window = period / static_cast<double>(W);
  constexpr std::size_t kNoGap = ~std::size_t{0};
  EXPECT_EQ(attempt(kTwoPi, window, kNoGap), "");  // consistent: accepted
  EXPECT_NE(attempt(kTwoPi * 1.01, window, kNoGap).find("attribute k"), std::string::npos);
  EXPECT_NE(attempt(2.0, window, kNoGap).find("must be 2 pi mode"), std::string::npos);  // k in 1/d or 1/lambda
  EXPECT_NE(attempt(kTwoPi, 1.1 * window, kNoGap).find("attribute window_length"), std::string::npos);
  EXPECT_NE(attempt(kTwoPi, 0.0, kNoGap).find("attribute window_length"), std::string::npos);
  const std::string gap = attempt(kTwoPi, window, 11);
  EXPECT_NE(gap.find("windows 10 and 11"), std::string::npos) << gap;
  EXPECT_NE(gap.find("evenly spaced"), std::string::npos) << gap;
  // Both attribute problems at once are both reported.
  const std::string both = attempt(3.0, 2.0 * window, kNoGap);
  EXPECT_NE(both.find("attribute k"), std::string::npos) << both;
  EXPECT_NE(both.find("attribute window_length"), std::string::npos) << both;
}

TEST(Analyse, ANonFiniteValueIsBadInputNamingWindowAndCell) {
  // A cell no particle visited in a window, written as NaN by another program: the profile
  // and spectrum would be NaN throughout.
  const std::size_t nx = 8, nz = 3, W = 8, M = 2;
  const double omega = 1.0, window = kTwoPi / static_cast<double>(W);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  lay.z = {0.0, 0.1, 0.2};
  lay.fields.push_back({"E", "test", "1"});
  lay.attributes = {{"omega", omega}, {"k", kTwoPi}, {"mode", std::int64_t{1}}, {"windows_per_period", std::int64_t{W}},
                    {"window_length", window}, {"discard_periods", std::int64_t{0}}};
  const auto dir = fs::temp_directory_path() / "granwave_test_nan";
  fs::create_directories(dir);
  {
    FieldsWriter out(dir / "fields.nc", lay);
    std::vector<double> f(nz * nx, 1.0);
    for (std::size_t w = 0; w < M * W; ++w) {
      f[2 * nx + 5] = w == 11 ? std::nan("") : 1.0;
      out.append(static_cast<double>(w) * window, static_cast<double>(w + 1) * window, {f.data()});
    }
    out.close();
  }
  try {
    analyse_fields(dir / "fields.nc", dir / "out");
    ADD_FAILURE() << "a NaN was analysed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("in window 11, cell (z 2, x 5): must be finite"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "profile_E.csv"));
}

TEST(EndToEnd, ContinuumOutputFitsBackToItsSpeedAndDiffusivity) {
  // granwave continuum -> analyse -> fit returns the c, D it was given within 0.5 %.
  for (auto method : {ContinuumMethod::time, ContinuumMethod::frequency}) {
    Case c;
    c.continuum.c = 0.04;
    c.continuum.D = 0.004;
    c.continuum.height = 0.3;
    c.continuum.nx = 32;
    c.continuum.nz = 320;
    c.continuum.periods = 12;
    c.continuum.discard_periods = 10;
    c.continuum.method = method;
    c.continuum.top_boundary = TopBoundary::dirichlet;
    c.sampling.nz = 64;
    const auto dir = fs::temp_directory_path() / ("granwave_test_e2e_" + std::string(to_string(method)));
    continuum::run_continuum_case(c, dir);
    const auto a = analyse_fields(dir / "fields.nc", dir / "an");
    const auto& prof = a.fields[0].profile;
    const auto d = select_points(prof, "e2e", 0.02, 0.28, Model::two_wave);
    const auto f = fit_profile(d, Model::two_wave);
    ASSERT_TRUE(f.summary.converged()) << f.summary.message;
    EXPECT_NEAR(f.c, 0.04, 0.005 * 0.04) << to_string(method);
    EXPECT_NEAR(f.D, 0.004, 0.005 * 0.004) << to_string(method);
  }
}

// The spring-network speed against the lattices' elastic constants summed bond by bond: the
// triangular lattice (disks) and the fcc lattice (spheres) of touching unit particles of mass 1
// with nearest-neighbour springs k, C_ijkl = (1 / (2 Omega)) sum_bonds k r_i r_j r_k r_l / r^2
// over one particle's bonds (Omega its volume), made isotropic by the Voigt average, then
// c_L = sqrt((lambda + 2 mu) / rho).
TEST(Derived, SpringNetworkSpeedIsTheLatticesLongitudinalSpeed) {
  const double k = 4000;
  auto voigt_cl = [&](const std::vector<Eigen::Vector3d>& bonds, double omega, int dim) {
    auto C = [&](int i, int j, int a, int b) {
      double s = 0;
      for (const auto& r : bonds) s += k * r[i] * r[j] * r[a] * r[b] / r.squaredNorm();
      return s / (2.0 * omega);
    };
    double lambda = 0, mu = 0;
    if (dim == 2) {  // (a triangular lattice is isotropic: C11 = lambda + 2 mu, C12 = lambda)
      lambda = C(0, 0, 1, 1);
      mu = 0.5 * (C(0, 0, 0, 0) - lambda);
    } else {
      const double c11 = C(0, 0, 0, 0), c12 = C(0, 0, 1, 1), c44 = C(0, 1, 0, 1);
      lambda = (c11 + 4 * c12 - 2 * c44) / 5;
      mu = (c11 - c12 + 3 * c44) / 5;
    }
    return std::sqrt((lambda + 2 * mu) * omega);  // rho = 1 / omega
  };
  std::vector<Eigen::Vector3d> tri, fcc;
  for (int n = 0; n < 6; ++n) tri.emplace_back(std::cos(n * M_PI / 3), std::sin(n * M_PI / 3), 0.0);
  for (int a = 0; a < 3; ++a)
    for (int sa : {-1, 1})
      for (int sb : {-1, 1}) {
        Eigen::Vector3d r = Eigen::Vector3d::Zero();
        r[a] = sa / std::sqrt(2.0), r[(a + 1) % 3] = sb / std::sqrt(2.0);
        fcc.push_back(r);
      }
  const double tri_cell = std::sqrt(3.0) / 2, fcc_cell = 1 / std::sqrt(2.0);  // area, volume per particle
  granwave::fit::Reference r2, r3;
  r2.kn = r3.kn = k;
  r3.dimension = 3;
  // (model units: the same factor for both)
  const double unit = granwave::fit::spring_network_speed(r2) / std::sqrt(9.0 / 8.0 * k);
  EXPECT_NEAR(granwave::fit::spring_network_speed(r2) / unit, voigt_cl(tri, tri_cell, 2), 1e-9);
  EXPECT_NEAR(granwave::fit::spring_network_speed(r3) / unit, voigt_cl(fcc, fcc_cell, 3), 1e-9);
}
