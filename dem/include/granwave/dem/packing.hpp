// A packing: the disks of a strip, walls included, in DEM units (docs/physics.md §4), and the
// minimum image of the strip's periodic x.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace granwave::dem {

enum Species : std::uint8_t { kMobile = 0, kBottomWall = 1, kTopWall = 2 };

// Minimum image of an x difference in a strip of width L, for |dx| < L (positions in [0, L)):
// a compare-and-subtract that vectorises (std::round would be a library call per pair).
inline double min_image(double dx, double L) {
  return dx > 0.5 * L ? dx - L : (dx < -0.5 * L ? dx + L : dx);
}

// A packing: every disk, walls included, in DEM units (d, tau). z is wall-normal.
struct Packing {
  double width = 250;         // L [d]
  double z_bot = 0, z_top = 0;  // wall-row centres [d]
  std::vector<double> x, z, vx, vz, w, radius;
  std::vector<std::uint8_t> species;
  // metadata of a prepared packing
  double volume_fraction = 0, pressure = 0, mean_contacts = 0, kinetic_per_disk = 0;
  std::int64_t seed = 0;
  // how the preparation went (0 for a packing from elsewhere): the steps of its compression
  // and of its relaxation, and its time step [tau]
  std::int64_t compression_steps = 0, relaxation_steps = 0;
  double preparation_dt = 0;
  [[nodiscard]] std::size_t size() const { return x.size(); }
  [[nodiscard]] std::size_t mobile_count() const;
  // Free gap between the walls' inner envelopes (wall disks of diameter 1).
  [[nodiscard]] double gap() const { return z_top - z_bot - 1.0; }
  [[nodiscard]] double mobile_area() const;
};

}  // namespace granwave::dem
