#include "granwave/dem/packing.hpp"

#include <algorithm>
#include <cmath>

namespace granwave::dem {

std::size_t Packing::mobile_count() const {
  return static_cast<std::size_t>(std::count(species.begin(), species.end(), kMobile));
}

double Packing::mobile_area() const {
  double a = 0;
  for (std::size_t i = 0; i < size(); ++i)
    if (species[i] == kMobile) a += is_slab() ? 4.0 / 3.0 * M_PI * radius[i] * radius[i] * radius[i] : M_PI * radius[i] * radius[i];
  return a;
}

}  // namespace granwave::dem
