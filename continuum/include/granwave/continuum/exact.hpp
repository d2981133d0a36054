// Exact single-mode solutions in the strip 0 <= z <= h (docs/physics.md §7). The steady state
// driven as E(x, 0, t) = sin(kx) Re[P0 e^{i omega t}] is E = sin(kx) Re[P(z) e^{i omega t}],
//   P(z) = a e^{iqz} + b e^{-iqz},   a + b = P0,
// with, at the top z = h:
//   dirichlet  P(h) = 0:        a e^{iqh} + b e^{-iqh} = 0
//   neumann    P'(h) = 0:       a e^{iqh} - b e^{-iqh} = 0
//   absorbing  no reflection:   b = 0
#pragma once

#include <complex>

#include "granwave/core/case.hpp"

namespace granwave::continuum {

struct StripMode {
  std::complex<double> q, a, b;
  [[nodiscard]] std::complex<double> operator()(double z) const;
};

StripMode exact_strip_mode(double omega, double k, double c, double D, double height,
                           TopBoundary top, std::complex<double> p0);

// The drive E(x,0,t) = A sin(kx) sin(omega t) has P0 = -i A.
inline std::complex<double> drive_p0(double amplitude) { return {0.0, -amplitude}; }

}  // namespace granwave::continuum
