#include "granwave/fit/ensemble.hpp"

#include <cmath>
#include <limits>

namespace granwave::fit {

namespace {
// The two-sided 68.27 % quantile of Student's t with `dof` degrees of freedom: tabulated to
// 30 (to 1e-3), then its expansion 1 + (1 + z^2) / (4 dof) at z = 1 (within 1e-3 from 30 on).
double t68_quantile(std::size_t dof) {
  static const double table[] = {0,     1.837, 1.321, 1.197, 1.142, 1.111, 1.091, 1.077, 1.067, 1.059, 1.053,
                                 1.048, 1.044, 1.040, 1.037, 1.035, 1.033, 1.031, 1.029, 1.027, 1.026,
                                 1.025, 1.024, 1.023, 1.022, 1.021, 1.020, 1.020, 1.019, 1.018, 1.018};
  if (dof < std::size(table)) return table[dof];
  return 1.0 + 0.5 / static_cast<double>(dof);
}
}  // namespace

Ensemble ensemble(const std::vector<double>& values) {
  Ensemble e;
  double sum = 0;
  for (const double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++e.n;
    }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (e.n == 0) return {0, nan, nan, nan};
  e.mean = sum / static_cast<double>(e.n);
  if (e.n < 2) {
    e.standard_error = e.t68 = nan;
    return e;
  }
  double ss = 0;
  for (const double v : values)
    if (std::isfinite(v)) ss += (v - e.mean) * (v - e.mean);
  e.standard_error = std::sqrt(ss / static_cast<double>(e.n - 1) / static_cast<double>(e.n));
  e.t68 = t68_quantile(e.n - 1);
  return e;
}

}  // namespace granwave::fit
