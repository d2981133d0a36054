#include "granwave/core/units.hpp"

#include <cmath>

namespace granwave {

Units::Units(double diameter_mm, double width_d, double reference_frequency_hz)
    : width_d_(width_d),
      omega_p_(2.0 * kPi * reference_frequency_hz),
      tau_s_(std::sqrt(diameter_mm * 1e-3 / kGravity)) {}

double Units::omega_dem(double frequency_hz) const { return 2.0 * kPi * frequency_hz * tau_s_; }

double Units::omega_model(double frequency_hz) const {
  return 2.0 * kPi * frequency_hz / omega_p_;
}

double Units::k_model(double wavelength_d) const {
  return wavelength_d > 0.0 ? 2.0 * kPi * width_d_ / wavelength_d : 0.0;
}

double Units::mode_index(double wavelength_d) const {
  return wavelength_d > 0.0 ? width_d_ / wavelength_d : 0.0;
}

// One tau is tau_s seconds, i.e. omega_p * tau_s model time units.
double Units::model_time_per_tau() const { return omega_p_ * tau_s_; }

// v [d/tau] = v * d_phys / tau_s [m/s]; in units of L omega_p = width_d * d_phys * omega_p.
double Units::speed_dem_to_model(double v_d_per_tau) const {
  return v_d_per_tau / (width_d_ * tau_s_ * omega_p_);
}

}  // namespace granwave
