// Values with their errors (see format.hpp).
#include "granwave/core/format.hpp"

#include <cmath>
#include <cstdio>

namespace granwave {

std::string with_error(double v, double e) {
  char buf[96];
  if (!std::isfinite(v)) {
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
  }
  if (!std::isfinite(e) || !(e > 0)) {
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
  }
  // The error's second significant digit sets the place: 10^last.
  int last = static_cast<int>(std::floor(std::log10(e))) - 1;
  if (std::round(e / std::pow(10.0, last)) >= 100) ++last;  // 0.0996 -> 0.10, not 0.100
  const double place = std::pow(10.0, last);
  const double er = std::round(e / place) * place, vr = std::round(v / place) * place;
  const double mag = std::max(std::abs(vr), er);
  const int top = static_cast<int>(std::floor(std::log10(mag)));
  if (last < 0 && last >= -8 && top >= -3 && top < 6) {  // plain decimals, at most 8 of them
    std::snprintf(buf, sizeof buf, "%.*f ± %.*f", -last, vr, -last, er);
  } else if (last >= 0 && top < 6) {  // whole numbers
    std::snprintf(buf, sizeof buf, "%.0f ± %.0f", vr, er);
  } else {  // a shared power of ten: the value's
    const int ex = top;
    const double s = std::pow(10.0, ex);
    const int dec = std::max(0, ex - last);
    std::snprintf(buf, sizeof buf, "(%.*f ± %.*f)e%+03d", dec, vr / s, dec, er / s, ex);
  }
  return buf;
}

}  // namespace granwave
