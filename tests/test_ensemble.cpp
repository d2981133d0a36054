// Ensembles over replicas (fit/ensemble.hpp): the errors that cover another packing, tested on
// synthetic replicas whose realisation scatter is known.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granwave/continuum/exact.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/fit/ensemble.hpp"

using namespace granwave;
using namespace granwave::fit;

namespace {
constexpr double kTwoPi = 6.283185307179586;
constexpr int kTrials = 200;
// 68.27 % of 200: 136.5, binomial sd 6.6; the window the fit tests use (about +-2.4 sd).
void expect_nominal(int covered, const char* what) {
  EXPECT_GE(covered, 120) << what;
  EXPECT_LE(covered, 152) << what;
}

// One replica: the exact two-wave strip mode of its own (c, D) on the fitted heights, with
// the run's own time noise sigma on each part.
ProfileData replica(double c, double D, double sigma, std::mt19937_64& rng) {
  const double h = 0.559, omega = 1.0, k = kTwoPi;
  const auto m = continuum::exact_strip_mode(omega, k, c, D, h, TopBoundary::neumann, {0.0, -1.0});
  std::normal_distribution<double> noise(0.0, sigma);
  ProfileData d;
  d.omega = omega;
  d.k = k;
  d.weighted = true;
  for (int i = 0; i < 40; ++i) {
    const double z = 0.02 + (h - 0.04) * i / 39.0;
    d.z.push_back(z);
    d.p.push_back(m(z) + cplx(noise(rng), noise(rng)));
    d.w.push_back(1.0 / sigma);
  }
  d.z_min = d.z.front();
  d.z_max = d.z.back();
  return d;
}
}  // namespace

TEST(Ensemble, TheMeanProfilesJackknifeCoversAnotherPacking) {
  // Each replica's own D scatters about the material's by 10 % (as seeds do), its c by 0.2 %,
  // and each carries a smaller time noise. The mean profile, fitted with its scatter as
  // weights, with the jackknife over replicas as its error, covers the material's c and D at
  // the nominal rate; the fit's own errors, which take the heights as independent, do not.
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  const double c0 = 0.025, D0 = 0.01;
  int cov_c = 0, cov_D = 0, own_D = 0;
  for (int t = 0; t < kTrials; ++t) {
    std::vector<ProfileData> reps;
    for (int r = 0; r < 4; ++r) reps.push_back(replica(c0 * (1 + 0.002 * g(rng)), D0 * (1 + 0.10 * g(rng)), 0.003, rng));
    const auto m = fit_mean_profile(reps, {"r0", "r1", "r2", "r3"}, Model::two_wave);
    ASSERT_TRUE(m.fit.summary.converged()) << m.fit.summary.message;
    ASSERT_EQ(m.jackknife_fits, 4u);
    cov_c += std::abs(m.fit.c - c0) <= m.t68 * m.c_err;
    cov_D += std::abs(m.fit.D - D0) <= m.t68 * m.D_err;
    own_D += std::abs(m.fit.D - D0) <= m.t68 * m.fit.D_err_scaled;
  }
  expect_nominal(cov_c, "c, jackknife over replicas");
  expect_nominal(cov_D, "D, jackknife over replicas");
  EXPECT_LT(own_D, 120) << "the fit's own errors were expected to understate the packings' scatter";
}

TEST(Ensemble, ReplicasWhoseSpeedsDifferDephaseInTheMeanProfile) {
  // c scattered by 2 % (fig3's seeds: 1.4 %): the replicas' phases q z part over the strip,
  // their mean decays faster than any of them, and its fitted D is low, while the mean of the
  // replicas' own fits is not. Why a point's estimate is the ensemble of its replicas' fits and
  // the mean profile's fit is beside it (docs/studies.md).
  std::mt19937_64 rng(14);
  std::normal_distribution<double> g(0.0, 1.0);
  const double c0 = 0.025, D0 = 0.01;
  double mean_profile_D = 0, replica_fit_D = 0;
  constexpr int trials = 50;
  for (int t = 0; t < trials; ++t) {
    std::vector<ProfileData> reps;
    for (int r = 0; r < 4; ++r) reps.push_back(replica(c0 * (1 + 0.02 * g(rng)), D0 * (1 + 0.10 * g(rng)), 0.003, rng));
    mean_profile_D += fit_mean_profile(reps, {"r0", "r1", "r2", "r3"}, Model::two_wave).fit.D / trials;
    for (const auto& r : reps) replica_fit_D += fit_profile(r, Model::two_wave).D / (4 * trials);
  }
  // Over 200 replicas the mean of D is good to 10 %/sqrt(200) = 0.7 %.
  EXPECT_NEAR(replica_fit_D, D0, 0.025 * D0);
  EXPECT_LT(mean_profile_D, 0.95 * D0);
}

TEST(Ensemble, ReplicasOnTheirOwnHeightsAreReadOnTheFirstOnes) {
  // Another packing's cells lie elsewhere: a replica on heights shifted by half a spacing, of a
  // profile linear in z, is read exactly on the first's points inside the common range.
  ProfileData a, b;
  a.omega = b.omega = 1.0;
  a.k = b.k = kTwoPi;
  for (int i = 0; i < 12; ++i) {
    const double za = 0.1 * i, zb = 0.1 * i + 0.05;
    a.z.push_back(za), a.p.push_back(cplx(1.0 + za, -2.0 * za)), a.w.push_back(1.0);
    b.z.push_back(zb), b.p.push_back(cplx(3.0 - zb, 4.0 * zb)), b.w.push_back(1.0);
  }
  const auto m = fit_mean_profile({a, b}, {"a", "b"}, Model::plane);
  ASSERT_EQ(m.mean.z.size(), 11u);  // a's 0.1 .. 1.1: inside b's 0.05 .. 1.15
  for (std::size_t j = 0; j < m.mean.z.size(); ++j) {
    const double z = m.mean.z[j];
    EXPECT_NEAR(m.mean.p[j].real(), ((1.0 + z) + (3.0 - z)) / 2, 1e-12);
    EXPECT_NEAR(m.mean.p[j].imag(), (-2.0 * z + 4.0 * z) / 2, 1e-12);
  }
}

TEST(Ensemble, AMeanProfileNeedsTwoReplicasOfOneDriveOnCommonHeights) {
  std::mt19937_64 rng(13);
  auto a = replica(0.025, 0.01, 0.003, rng), b = replica(0.025, 0.01, 0.003, rng);
  auto expect_refused = [&](const std::vector<ProfileData>& r, const std::string& text) {
    try {
      (void)fit_mean_profile(r, {"a", "b"}, Model::two_wave);
      ADD_FAILURE() << "taken: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  expect_refused({a}, "at least 2");
  auto other = b;
  other.omega = 2.0;
  expect_refused({a, other}, "share their drive");
  other = b;
  for (auto& z : other.z) z += 0.5;  // overlaps a's top two points only
  expect_refused({a, other}, "overlap on 2 of its points");
}
