// The phase-locked projection of a sampled field onto the drive mode (docs/physics.md §6).
//
// A field f(x, z, t) = sin(k x) Re[P(z) e^{i omega t}] is sampled as window means: each
// sample is the mean over [t_c - dt/2, t_c + dt/2], which turns Re[P e^{i omega t_c}] into
// Re[P e^{i omega t_c}] sinc(omega dt / 2). With
//   a(z, t) = (2/N) sum_i f(x_i, z, t) sin(k x_i)   (k > 0;  (1/N) sum_i f for k = 0)
//   P(z)    = (2 / (M W)) sum_w a(z, t_w) e^{-i omega t_w} / sinc(omega dt / 2)
// over M whole periods of W windows each, the field above returns P(z) exactly: the x-sum
// is exact on any uniform grid with N > 2m, the time sum on W >= 3 equally spaced windows.
// Splitting the M periods into B blocks gives the block standard error of P(z).
#pragma once

#include <complex>
#include <cstddef>
#include <vector>

namespace granwave {

// Amplitude a of the sin(k x) part of one row (k = 2 pi m in units of 1/L, x in L).
double sin_mode_amplitude(const double* row, const std::vector<double>& x, double k);

class PhaseLock {
 public:
  // nz rows; windows of length window_length [1/omega_p]; `periods` whole periods of
  // `windows_per_period` windows will be added, split into `blocks` blocks (2 <= blocks).
  PhaseLock(std::size_t nz, double omega, double window_length, std::size_t windows_per_period,
            std::size_t periods, std::size_t blocks);

  // Window `index` (0-based among the projected windows) with centre t_c and one mode
  // amplitude per row.
  void add(std::size_t index, double t_centre, const double* amplitudes);

  [[nodiscard]] std::size_t windows_added() const { return added_; }
  [[nodiscard]] bool complete() const { return added_ == windows_total_; }
  [[nodiscard]] std::vector<std::complex<double>> profile() const;
  // Block standard error of Re P and Im P separately (as a complex number re_err + i im_err).
  [[nodiscard]] std::vector<std::complex<double>> standard_error() const;
  [[nodiscard]] std::size_t blocks() const { return blocks_; }
  // P(z) of block b alone (its windows' mean, normalised as profile()); profile() is the
  // mean of these weighted by their windows.
  [[nodiscard]] std::vector<std::complex<double>> block_profile(std::size_t b) const;
  [[nodiscard]] std::size_t block_windows(std::size_t b) const { return block_windows_.at(b); }

 private:
  std::size_t nz_, wpp_, periods_, blocks_, windows_total_, added_ = 0;
  double omega_, inv_sinc_;
  std::vector<std::complex<double>> sums_;  // [block][z]
  std::vector<std::size_t> block_windows_;  // windows per block
};

}  // namespace granwave
