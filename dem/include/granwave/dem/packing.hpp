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
// A 3D slab (depth > 0: spheres, periodic in x and y) also has y, vy and the spin's x and z
// parts; w is the spin about y in both (a disk's spin, in the x-z plane).
struct Packing {
  double width = 250;         // L [d]
  double z_bot = 0, z_top = 0;  // wall-row centres [d]
  std::vector<double> x, z, vx, vz, w, radius;
  std::vector<std::uint8_t> species;
  double depth = 0;                  // the slab's depth D in y [d]; 0: a 2D strip
  std::vector<double> y, vy, wx, wz;  // 3D only (empty in 2D)
  [[nodiscard]] bool is_slab() const { return depth > 0; }
  [[nodiscard]] int dimension() const { return is_slab() ? 3 : 2; }
  // metadata of a prepared packing
  double volume_fraction = 0, pressure = 0, mean_contacts = 0, kinetic_per_disk = 0;
  std::int64_t seed = 0;
  // how the preparation went (0 for a packing from elsewhere): the steps of its compression
  // and of its relaxation, and its time step [tau]; relaxation_dt the relaxation's where it
  // had its own (preparation.relax_steps_per_collision), else 0: preparation_dt
  std::int64_t compression_steps = 0, relaxation_steps = 0;
  double preparation_dt = 0, relaxation_dt = 0;
  [[nodiscard]] double relaxation_step() const { return relaxation_dt > 0 ? relaxation_dt : preparation_dt; }
  [[nodiscard]] std::size_t size() const { return x.size(); }
  [[nodiscard]] std::size_t mobile_count() const;
  // Free gap between the walls' inner envelopes (wall disks of diameter 1).
  [[nodiscard]] double gap() const { return z_top - z_bot - 1.0; }
  [[nodiscard]] double mobile_area() const;  // sum of pi r^2 (2D) or 4/3 pi r^3 (3D)
  // The mobile particles' share of the space between the walls' inner envelopes.
  [[nodiscard]] double packing_fraction() const { return mobile_area() / (width * (is_slab() ? depth : 1.0) * gap()); }
};

}  // namespace granwave::dem
