#include "granwave/fit/derived.hpp"

#include <cmath>

#include "granwave/core/units.hpp"

namespace granwave::fit {

double spring_network_speed(const Reference& r) {
  const Units u(r.diameter_mm, r.width_d, r.reference_frequency_hz);
  // [d/tau] -> [L omega_p]
  return u.speed_dem_to_model(std::sqrt((r.dimension == 3 ? 6.0 / 5.0 : 9.0 / 8.0) * r.kn));
}

double material_speed(const Reference& r, double youngs_pa, double poisson, double density) {
  const double v = std::sqrt(youngs_pa / ((1.0 - poisson * poisson) * density));  // [m/s]
  const double L_m = r.width_d * r.diameter_mm * 1e-3;
  return v / (L_m * 2.0 * kPi * r.reference_frequency_hz);
}

}  // namespace granwave::fit
