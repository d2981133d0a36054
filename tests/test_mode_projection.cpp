// The phase-locked projection returns P(z) exactly from window means of
// sin(kx) Re[P e^{i omega t}], rejects other modes and harmonics, and its block errors are
// zero for a noise-free field and honest for a noisy one.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granwave/core/mode_projection.hpp"

using namespace granwave;
using cplx = std::complex<double>;

namespace {
constexpr double kPi = 3.14159265358979323846;

// Exact window mean of Re[P e^{i w t}] over [t0, t0 + dt].
double window_mean(cplx P, double w, double t0, double dt) {
  const cplx i(0, 1);
  return (P * (std::exp(i * w * (t0 + dt)) - std::exp(i * w * t0)) / (i * w * dt)).real();
}
}  // namespace

TEST(ModeProjection, RecoversTheDriveModeExactly) {
  const std::size_t nx = 32, nz = 5, W = 16, M = 6;
  const double omega = 1.3, m = 2, k = 2 * kPi * m, T = 2 * kPi / omega, dt = T / static_cast<double>(W);
  std::vector<double> x(nx);
  for (std::size_t i = 0; i < nx; ++i) x[i] = (static_cast<double>(i) + 0.5) / static_cast<double>(nx);  // cell centres
  std::vector<cplx> P(nz);
  for (std::size_t j = 0; j < nz; ++j) {
    const double zj = static_cast<double>(j);
    P[j] = cplx(std::cos(zj + 0.3), std::sin(2.0 * zj) - 0.5);
  }
  PhaseLock lock(nz, omega, dt, W, M, 3);
  std::vector<double> row(nx), a(nz);
  const double t_start = 7 * T;  // after discarded periods
  for (std::size_t w = 0; w < W * M; ++w) {
    const double t0 = t_start + static_cast<double>(w) * dt;
    for (std::size_t j = 0; j < nz; ++j) {
      for (std::size_t i = 0; i < nx; ++i) {
        // the drive mode + another mode + a cos(kx) part + the 2 omega harmonic + a mean
        row[i] = std::sin(k * x[i]) * window_mean(P[j], omega, t0, dt) +
                 0.7 * std::sin(2 * k * x[i]) * window_mean(cplx(1, 1), omega, t0, dt) +
                 0.4 * std::cos(k * x[i]) * window_mean(cplx(0.2, 1), omega, t0, dt) +
                 0.9 * std::sin(k * x[i]) * window_mean(cplx(1, -2), 2 * omega, t0, dt) + 3.0;
      }
      a[j] = sin_mode_amplitude(row.data(), x, k);
    }
    lock.add(w, t0 + dt / 2, a.data());
  }
  ASSERT_TRUE(lock.complete());
  const auto p = lock.profile();
  const auto se = lock.standard_error();
  for (std::size_t j = 0; j < nz; ++j) {
    EXPECT_NEAR(std::abs(p[j] - P[j]), 0.0, 1e-13);
    EXPECT_NEAR(se[j].real(), 0.0, 1e-13);
    EXPECT_NEAR(se[j].imag(), 0.0, 1e-13);
  }
  // Each block alone returns P too (two periods of 16 windows each).
  for (std::size_t b = 0; b < 3; ++b) {
    EXPECT_EQ(lock.block_windows(b), 2 * W);
    const auto pb = lock.block_profile(b);
    for (std::size_t j = 0; j < nz; ++j) EXPECT_NEAR(std::abs(pb[j] - P[j]), 0.0, 1e-13) << "block " << b;
  }
  EXPECT_THROW((void)lock.block_profile(3), std::out_of_range);
}

// Unequal blocks (7 periods in 3 blocks: 3, 2, 2) of noisy windows: the profile is the
// blocks' mean weighted by their windows (what the block profiles file's block_periods are
// for), and the block standard error is the spread of the block profiles.
TEST(ModeProjection, TheProfileIsTheWindowWeightedMeanOfItsBlocks) {
  const std::size_t nz = 4, W = 8, M = 7, B = 3;
  const double omega = 0.9, dt = 2 * kPi / omega / static_cast<double>(W);
  PhaseLock lock(nz, omega, dt, W, M, B);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> a(nz);
  for (std::size_t w = 0; w < W * M; ++w) {
    for (auto& v : a) v = noise(rng);
    lock.add(w, (static_cast<double>(w) + 0.5) * dt, a.data());
  }
  const std::size_t periods[B] = {3, 2, 2};
  std::vector<cplx> mean(nz, 0.0);
  std::vector<std::vector<cplx>> blocks;
  for (std::size_t b = 0; b < B; ++b) {
    EXPECT_EQ(lock.block_windows(b), periods[b] * W);
    blocks.push_back(lock.block_profile(b));
    for (std::size_t j = 0; j < nz; ++j) mean[j] += blocks[b][j] * (static_cast<double>(periods[b]) / static_cast<double>(M));
  }
  const auto p = lock.profile();
  const auto se = lock.standard_error();
  for (std::size_t j = 0; j < nz; ++j) {
    EXPECT_NEAR(std::abs(mean[j] - p[j]), 0.0, 1e-14 * std::abs(p[j]) + 1e-15);
    double vr = 0;
    for (std::size_t b = 0; b < B; ++b) vr += std::pow(blocks[b][j].real() - p[j].real(), 2);
    EXPECT_NEAR(se[j].real(), std::sqrt(vr / (B * (B - 1.0))), 1e-13);
  }
}

TEST(ModeProjection, FlatPistonModeIsTheRowMean) {
  std::vector<double> x{0.0, 0.25, 0.5, 0.75}, row{1.0, 2.0, 3.0, 6.0};
  EXPECT_DOUBLE_EQ(sin_mode_amplitude(row.data(), x, 0.0), 3.0);
}

TEST(ModeProjection, BlockErrorsCoverTheTruthAtTheNominalRate) {
  // Independent noise per window; over many trials the 1-sigma block interval covers the
  // truth in about 68 % of cases (t-distribution with 7 degrees of freedom: ~65 %).
  const std::size_t W = 8, M = 16, B = 8;
  const double omega = 1.0, dt = 2 * kPi / omega / static_cast<double>(W);
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.3);
  const cplx P(0.8, -0.4);
  int covered = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    PhaseLock lock(1, omega, dt, W, M, B);
    for (std::size_t w = 0; w < W * M; ++w) {
      const double t0 = static_cast<double>(w) * dt;
      const double a = window_mean(P, omega, t0, dt) + noise(rng);
      lock.add(w, t0 + dt / 2, &a);
    }
    const auto p = lock.profile()[0];
    const auto se = lock.standard_error()[0];
    covered += std::abs(p.real() - P.real()) <= se.real();
  }
  const double rate = static_cast<double>(covered) / trials;
  EXPECT_GT(rate, 0.60);
  EXPECT_LT(rate, 0.72);
}
