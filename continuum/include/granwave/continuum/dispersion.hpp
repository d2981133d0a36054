// Plane waves of the damped wave equation  lap E - E_tt / c^2 - E_t / D = 0  (model units,
// docs/physics.md §7). With E = E0 e^{i omega t} e^{i k x} e^{i q z}:
//   q^2 = X - i omega / D,   X = (omega / c)^2 - k^2.
// The physical root is q = -sqrt(q^2) (principal complex square root): Re q <= 0, so phase
// moves away from the driven wall at z = 0, and Im q > 0, so the wave decays with z. The
// letter's Eq. (2) lacks the square root in |q^2| and uses the principal arctan, which picks
// a growing wave for X < 0; neither misprint is reproduced here.
#pragma once

#include <complex>

namespace granwave::continuum {

using cplx = std::complex<double>;

// q^2 for omega >= 0, k real, c > 0 (may be +inf: diffusion), D > 0 (may be +inf: pure wave).
cplx q_squared(double omega, double k, double c, double D);
// The physical root q = -sqrt(q^2).
cplx wavenumber(double omega, double k, double c, double D);

struct Dispersion {
  cplx q;               // complex z-wavenumber [1/L]
  double z_wavelength;  // 2 pi / |Re q| [L] (inf if Re q = 0)
  double decay_length;  // 1 / Im q [L] (inf if Im q = 0)
  double phase_speed;   // omega / |Re q|: phase speed along z [L omega_p]
};
Dispersion dispersion(double omega, double k, double c, double D);

// Inversion of one measured q (docs/physics.md §7): c = omega / sqrt(Re(q^2) + k^2),
// D = -omega / Im(q^2). Requires Re(q^2) + k^2 > 0 and Im(q^2) < 0; otherwise `ok` is false
// and `message` says which condition failed.
struct Inversion {
  bool ok = false;
  double c = 0.0;
  double D = 0.0;
  const char* message = "";
};
Inversion invert(cplx q, double omega, double k);

}  // namespace granwave::continuum
