#include "granwave/continuum/exact.hpp"

#include "granwave/continuum/dispersion.hpp"

namespace granwave::continuum {

std::complex<double> StripMode::operator()(double z) const {
  const std::complex<double> i(0.0, 1.0);
  return a * std::exp(i * q * z) + b * std::exp(-i * q * z);
}

StripMode exact_strip_mode(double omega, double k, double c, double D, double height,
                           TopBoundary top, std::complex<double> p0) {
  const std::complex<double> i(0.0, 1.0);
  StripMode m{wavenumber(omega, k, c, D), p0, 0.0};
  if (top == TopBoundary::absorbing) return m;
  // r = b/a from the top condition; e^{2iqh} is tiny-safe since Im q > 0 makes it decay.
  const std::complex<double> e2 = std::exp(2.0 * i * m.q * height);
  const std::complex<double> r = top == TopBoundary::dirichlet ? -e2 : e2;
  m.a = p0 / (1.0 + r);
  m.b = r * m.a;
  return m;
}

}  // namespace granwave::continuum
