// The one place where physical and model units meet (docs/physics.md §2).
//
// DEM units:       length d (mean diameter), mass m (a disk of diameter d), time tau = sqrt(d/g).
// Model units:     length L (strip width), time 1/omega_p with omega_p = 2 pi f_p.
// Physical inputs: diameter d_phys [mm], drive frequency f [Hz], reference frequency f_p [Hz].
// No other code converts units; everything else is nondimensional in one of the two systems.
#pragma once

namespace granwave {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kGravity = 9.81;  // m/s^2; only sets the DEM time unit

class Units {
 public:
  // diameter_mm > 0, width_d > 0 (strip width L in d), reference_frequency_hz > 0.
  Units(double diameter_mm, double width_d, double reference_frequency_hz);

  [[nodiscard]] double tau_seconds() const { return tau_s_; }  // sqrt(d_phys / g) [s]
  [[nodiscard]] double width_d() const { return width_d_; }    // L [d]

  // Drive frequency f [Hz] as an angular frequency in DEM units, omega*tau = 2 pi f tau.
  [[nodiscard]] double omega_dem(double frequency_hz) const;
  // ... and in model units, omega / omega_p = f / f_p.
  [[nodiscard]] double omega_model(double frequency_hz) const;
  // Wavenumber k = 2 pi L / lambda in model units; lambda_d = 0 means a flat piston (k = 0).
  [[nodiscard]] double k_model(double wavelength_d) const;
  // Index of the x Fourier mode, L / lambda (0 for the piston).
  [[nodiscard]] double mode_index(double wavelength_d) const;

  [[nodiscard]] double length_d_to_model(double length_d) const { return length_d / width_d_; }
  [[nodiscard]] double length_model_to_d(double length_L) const { return length_L * width_d_; }
  // Model time 1/omega_p per DEM time tau: t_model = t_tau * model_time_per_tau().
  [[nodiscard]] double model_time_per_tau() const;
  // Speed in model units (L omega_p) from DEM units (d / tau), and diffusivity likewise.
  [[nodiscard]] double speed_dem_to_model(double v_d_per_tau) const;

 private:
  double width_d_;
  double omega_p_;  // 2 pi f_p [1/s]
  double tau_s_;
};

}  // namespace granwave
