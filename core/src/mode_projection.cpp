#include "granwave/core/mode_projection.hpp"

#include <cmath>
#include <stdexcept>

namespace granwave {

double sin_mode_amplitude(const double* row, const std::vector<double>& x, double k) {
  const std::size_t n = x.size();
  double s = 0.0;
  if (k == 0.0) {
    for (std::size_t i = 0; i < n; ++i) s += row[i];
    return s / static_cast<double>(n);
  }
  for (std::size_t i = 0; i < n; ++i) s += row[i] * std::sin(k * x[i]);
  return 2.0 * s / static_cast<double>(n);
}

PhaseLock::PhaseLock(std::size_t nz, double omega, double window_length,
                     std::size_t windows_per_period, std::size_t periods, std::size_t blocks)
    : nz_(nz),
      wpp_(windows_per_period),
      periods_(periods),
      blocks_(std::min(blocks, periods)),
      windows_total_(windows_per_period * periods),
      omega_(omega),
      sums_(blocks_ * nz, {0.0, 0.0}),
      block_windows_(blocks_, 0) {
  if (periods == 0 || windows_per_period < 3 || blocks == 0)
    throw std::invalid_argument("PhaseLock: need periods >= 1, windows >= 3, blocks >= 1");
  const double h = 0.5 * omega * window_length;
  inv_sinc_ = h == 0.0 ? 1.0 : h / std::sin(h);
}

void PhaseLock::add(std::size_t index, double t_centre, const double* a) {
  const std::size_t period = index / wpp_;
  const std::size_t b = period * blocks_ / periods_;  // blocks of whole periods
  const std::complex<double> phase = std::polar(1.0, -omega_ * t_centre);
  auto* s = &sums_[b * nz_];
  for (std::size_t j = 0; j < nz_; ++j) s[j] += a[j] * phase;
  ++block_windows_[b];
  ++added_;
}

std::vector<std::complex<double>> PhaseLock::profile() const {
  std::vector<std::complex<double>> p(nz_, {0.0, 0.0});
  for (std::size_t b = 0; b < blocks_; ++b)
    for (std::size_t j = 0; j < nz_; ++j) p[j] += sums_[b * nz_ + j];
  const double norm = 2.0 * inv_sinc_ / static_cast<double>(added_);
  for (auto& v : p) v *= norm;
  return p;
}

std::vector<std::complex<double>> PhaseLock::block_profile(std::size_t b) const {
  if (b >= blocks_) throw std::out_of_range("PhaseLock::block_profile: no such block");
  std::vector<std::complex<double>> p(sums_.begin() + static_cast<std::ptrdiff_t>(b * nz_),
                                      sums_.begin() + static_cast<std::ptrdiff_t>((b + 1) * nz_));
  const double norm = block_windows_[b] == 0 ? 0.0 : 2.0 * inv_sinc_ / static_cast<double>(block_windows_[b]);
  for (auto& v : p) v *= norm;
  return p;
}

std::vector<std::complex<double>> PhaseLock::standard_error() const {
  std::vector<std::complex<double>> se(nz_, {0.0, 0.0});
  if (blocks_ < 2) return se;
  const auto mean = profile();
  for (std::size_t j = 0; j < nz_; ++j) {
    double vr = 0.0, vi = 0.0;
    for (std::size_t b = 0; b < blocks_; ++b) {
      const auto pb = sums_[b * nz_ + j] * (2.0 * inv_sinc_ / static_cast<double>(block_windows_[b]));
      vr += std::pow(pb.real() - mean[j].real(), 2);
      vi += std::pow(pb.imag() - mean[j].imag(), 2);
    }
    const double nb = static_cast<double>(blocks_);
    se[j] = {std::sqrt(vr / (nb * (nb - 1.0))), std::sqrt(vi / (nb * (nb - 1.0)))};
  }
  return se;
}

}  // namespace granwave
