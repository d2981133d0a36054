// The dispersion relation against the letter's corrected Eq. (2), computed independently
// through modulus and phase, and its limits and inversion.
#include <gtest/gtest.h>

#include <cmath>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/continuum/exact.hpp"

using namespace granwave::continuum;

namespace {
constexpr double kTwoPi = 6.283185307179586;
// Round-off of a few operations on numbers of order 40: well below the 1e-12 the issue asks.
constexpr double kRoundOff = 1e-12;

// docs/physics.md §7 in polar form: |q^2| = sqrt(X^2 + (omega/D)^2), phi = atan2(-omega/D, X),
// q = -sqrt(|q^2|) e^{i phi / 2}.
cplx polar_form(double omega, double k, double c, double D) {
  const double X = (omega / c) * (omega / c) - k * k;
  const double mod = std::sqrt(X * X + (omega / D) * (omega / D));
  const double phi = std::atan2(-omega / D, X);
  return -std::sqrt(mod) * cplx(std::cos(phi / 2), std::sin(phi / 2));
}
}  // namespace

TEST(Dispersion, ReferenceCaseMatchesPolarFormAndPublishedDigits) {
  const auto q = wavenumber(1.0, kTwoPi, 0.025, 0.01);
  const auto p = polar_form(1.0, kTwoPi, 0.025, 0.01);
  EXPECT_NEAR(q.real(), p.real(), kRoundOff * std::abs(p));
  EXPECT_NEAR(q.imag(), p.imag(), kRoundOff * std::abs(p));
  // docs/physics.md §7: q = -39.52 + 1.265i, z-wavelength 39.7 d, decay length 198 d (L = 250 d).
  EXPECT_NEAR(q.real(), -39.52, 0.005);
  EXPECT_NEAR(q.imag(), 1.265, 0.0005);
  const auto d = dispersion(1.0, kTwoPi, 0.025, 0.01);
  EXPECT_NEAR(d.z_wavelength * 250.0, 39.7, 0.05);
  EXPECT_NEAR(d.decay_length * 250.0, 198.0, 0.5);
}

TEST(Dispersion, PhysicalRootPropagatesAwayAndDecaysOverATable) {
  for (double omega : {0.25, 0.5, 1.0, 2.0})
    for (double k : {0.0, kTwoPi, 2 * kTwoPi, 4 * kTwoPi})
      for (double c : {0.01, 0.025, 0.1})
        for (double D : {0.001, 0.01, 0.1}) {
          const auto q = wavenumber(omega, k, c, D);
          const auto p = polar_form(omega, k, c, D);
          EXPECT_NEAR(std::abs(q - p), 0.0, kRoundOff * std::abs(p));
          EXPECT_LE(q.real(), 0.0);
          EXPECT_GT(q.imag(), 0.0);
          // q solves the plane-wave equation: q^2 + k^2 - omega^2/c^2 + i omega / D = 0.
          const cplx residual = q * q + k * k - omega * omega / (c * c) + cplx(0, omega / D);
          EXPECT_LT(std::abs(residual), kRoundOff * (omega * omega / (c * c) + k * k));
        }
}

TEST(Dispersion, EvanescentBranchDecaysWithSmallPhase) {
  // X = (0.25/0.025)^2 - (4 pi)^2 = 100 - 157.9 < 0.
  const double omega = 0.25, k = 2 * kTwoPi, c = 0.025, D = 0.01;
  const auto q = wavenumber(omega, k, c, D);
  const auto p = polar_form(omega, k, c, D);
  EXPECT_NEAR(std::abs(q - p), 0.0, kRoundOff * std::abs(p));
  EXPECT_GT(q.imag(), 0.0);
  EXPECT_LT(std::abs(q.real()), 0.5 * q.imag());  // mostly decay, little phase
  // The letter's printed phase, arctan(-omega/(D X)), would pick the growing root here.
  const double X = (omega / c) * (omega / c) - k * k;
  const double printed_phi = std::atan(-omega / (D * X));
  const cplx printed = -std::sqrt(std::sqrt(X * X + omega * omega / (D * D))) *
                       cplx(std::cos(printed_phi / 2), std::sin(printed_phi / 2));
  EXPECT_LT(printed.imag(), 0.0);
}

TEST(Dispersion, InversionRoundTrip) {
  for (double omega : {0.5, 1.0, 2.0})
    for (double k : {0.0, kTwoPi, 4 * kTwoPi})
      for (double c : {0.01, 0.025, 0.05})
        for (double D : {0.002, 0.01, 0.05}) {
          const auto inv = invert(wavenumber(omega, k, c, D), omega, k);
          ASSERT_TRUE(inv.ok) << inv.message;
          EXPECT_NEAR(inv.c, c, 1e-12 * c);
          EXPECT_NEAR(inv.D, D, 1e-10 * D);
        }
}

TEST(Dispersion, InversionRefusesImpossibleWavenumbers) {
  EXPECT_FALSE(invert(cplx(-1.0, -0.5), 1.0, 0.0).ok);  // growing: Im(q^2) > 0
  EXPECT_FALSE(invert(cplx(0.0, 5.0), 1.0, 1.0).ok);    // Re(q^2) + k^2 < 0
  EXPECT_FALSE(invert(cplx(-1.0, 0.1), 0.0, 1.0).ok);   // omega = 0
}

TEST(Dispersion, UndampedLimitIsTheWaveEquation) {
  const double inf = std::numeric_limits<double>::infinity();
  const double omega = 1.0, k = kTwoPi, c = 0.025;
  const auto q = wavenumber(omega, k, c, inf);
  EXPECT_DOUBLE_EQ(q.real(), -std::sqrt(omega * omega / (c * c) - k * k));
  EXPECT_EQ(q.imag(), 0.0);
  // Evanescent without damping: purely imaginary and decaying, on the signed-zero branch.
  const auto e = wavenumber(0.1, k, c, inf);
  EXPECT_EQ(e.real(), 0.0);
  EXPECT_DOUBLE_EQ(e.imag(), std::sqrt(k * k - 16.0));
  // Large D approaches the limit continuously.
  const auto near = wavenumber(omega, k, c, 1e8);
  EXPECT_NEAR(std::abs(near - q), 0.0, 1e-6);
}

TEST(Dispersion, InfiniteSpeedLimitIsDiffusion) {
  const double inf = std::numeric_limits<double>::infinity();
  const double omega = 1.0, k = kTwoPi, D = 0.01;
  const auto q = wavenumber(omega, k, inf, D);
  const auto diffusion = -std::sqrt(cplx(-k * k, -omega / D));
  EXPECT_NEAR(std::abs(q - diffusion), 0.0, kRoundOff * std::abs(q));
  // Pure diffusion at k = 0: q = -(1 - i) sqrt(omega / (2D)), equal phase and decay rates.
  const auto q0 = wavenumber(omega, 0.0, inf, D);
  EXPECT_NEAR(q0.real(), -std::sqrt(omega / (2 * D)), 1e-12);
  EXPECT_NEAR(q0.imag(), std::sqrt(omega / (2 * D)), 1e-12);
}

TEST(ExactStrip, SatisfiesDriveAndTopConditions) {
  const double omega = 1.0, k = kTwoPi, c = 0.025, D = 0.01, h = 0.559;
  const cplx p0 = drive_p0(1.0);
  const cplx i(0, 1);
  for (auto top : {granwave::TopBoundary::dirichlet, granwave::TopBoundary::neumann,
                   granwave::TopBoundary::absorbing}) {
    const auto m = exact_strip_mode(omega, k, c, D, h, top, p0);
    EXPECT_NEAR(std::abs(m(0.0) - p0), 0.0, 1e-14);
    const cplx slope = i * m.q * (m.a * std::exp(i * m.q * h) - m.b * std::exp(-i * m.q * h));
    if (top == granwave::TopBoundary::dirichlet) {
      EXPECT_NEAR(std::abs(m(h)), 0.0, 1e-14);
    }
    if (top == granwave::TopBoundary::neumann) {
      EXPECT_NEAR(std::abs(slope), 0.0, 1e-12);
    }
    if (top == granwave::TopBoundary::absorbing) {
      EXPECT_EQ(m.b, cplx(0.0));
      EXPECT_NEAR(std::abs(slope - i * m.q * m(h)), 0.0, 1e-12);  // outgoing only
    }
    // P'' = -q^2 P: check by central differences at mid-height.
    const double dz = 1e-4, z = 0.3;
    const cplx second = (m(z + dz) - 2.0 * m(z) + m(z - dz)) / (dz * dz);
    EXPECT_NEAR(std::abs(second + m.q * m.q * m(z)) / std::abs(m.q * m.q * m(z)), 0.0, 1e-5);
  }
}
