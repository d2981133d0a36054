#include "granwave/continuum/dispersion.hpp"

#include <cmath>
#include <limits>

namespace granwave::continuum {

cplx q_squared(double omega, double k, double c, double D) {
  const double X = (omega / c) * (omega / c) - k * k;
  // -omega/D is -0.0 for D = inf: the signed zero keeps the principal root on the decaying
  // branch when X < 0 (an evanescent wave without damping).
  return {X, -omega / D};
}

cplx wavenumber(double omega, double k, double c, double D) {
  return -std::sqrt(q_squared(omega, k, c, D));
}

Dispersion dispersion(double omega, double k, double c, double D) {
  const double inf = std::numeric_limits<double>::infinity();
  Dispersion d{};
  d.q = wavenumber(omega, k, c, D);
  const double re = std::abs(d.q.real()), im = d.q.imag();
  d.z_wavelength = re > 0.0 ? 2.0 * M_PI / re : inf;
  d.decay_length = im > 0.0 ? 1.0 / im : inf;
  d.phase_speed = re > 0.0 ? omega / re : inf;
  return d;
}

Inversion invert(cplx q, double omega, double k) {
  const cplx q2 = q * q;
  Inversion r;
  const double s = q2.real() + k * k;
  if (!(omega > 0.0)) {
    r.message = "omega must be > 0 to invert q";
    return r;
  }
  if (!(s > 0.0)) {
    r.message = "Re(q^2) + k^2 <= 0: no real propagation speed c fits this q";
    return r;
  }
  if (!(q2.imag() < 0.0)) {
    r.message = "Im(q^2) >= 0: no positive diffusivity D fits this q (the wave does not decay)";
    return r;
  }
  r.ok = true;
  r.c = omega / std::sqrt(s);
  r.D = -omega / q2.imag();
  r.message = "ok";
  return r;
}

}  // namespace granwave::continuum
