// The DEM engine: state, neighbour lists, contact forces and velocity-Verlet integration of
// polydisperse disks between two rough walls of attached disks, periodic in x (PHYSICS.md §3-4).
//
// State is structure-of-arrays, hot (positions, velocities, spins, forces) apart from cold
// (radii, inverse masses, species). A step is: half kick, drift, walls to their prescribed
// place, neighbour check, pair forces, per-particle sums, half kick. Pair forces go to a
// per-pair buffer and are summed per particle over a fixed incidence list, so results are
// bitwise identical for any number of threads. The engine knows nothing of measurement: it
// exposes its pairs and their last forces, which dem/measure.hpp turns into fields.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "granwave/dem/contact.hpp"

namespace granwave::dem {

enum Species : std::uint8_t { kMobile = 0, kBottomWall = 1, kTopWall = 2 };

// A packing: every disk, walls included, in DEM units (d, tau). z is wall-normal.
struct Packing {
  double width = 250;         // L [d]
  double z_bot = 0, z_top = 0;  // wall-row centres [d]
  std::vector<double> x, z, vx, vz, w, radius;
  std::vector<std::uint8_t> species;
  // metadata of a prepared packing
  double volume_fraction = 0, pressure = 0, mean_contacts = 0, kinetic_per_disk = 0;
  std::int64_t seed = 0;
  [[nodiscard]] std::size_t size() const { return x.size(); }
  [[nodiscard]] std::size_t mobile_count() const;
  // Free gap between the walls' inner envelopes (wall disks of diameter 1).
  [[nodiscard]] double gap() const { return z_top - z_bot - 1.0; }
  [[nodiscard]] double mobile_area() const;
};

struct EngineParams {
  ContactType disk, wall;       // coefficients of disk-disk and disk-wall contacts
  DampingMode mode = DampingMode::clipped;
  double dt = 7e-4;             // [tau]
  double skin = 0.25;           // [d]
  double max_overlap = 0.2;     // [d]
};

// Prescribed wall motion: bottom z = z_bot + A sin(omega t) sin(k x) (t from drive_start),
// top z = z_top0 - speed * t until it reaches top_stop.
struct WallMotion {
  double amplitude = 0, omega = 0, k = 0, drive_start = 0;
  double top_speed = 0, top_stop = 0, top_start_time = 0;
};

struct StepProfile {
  double force_s = 0, integrate_s = 0, neighbour_s = 0;
  std::int64_t rebuilds = 0;
};

class Engine {
 public:
  Engine(const Packing& packing, const EngineParams& params, int threads = 1);

  void set_wall_motion(const WallMotion& m) { motion_ = m; }
  void step();
  void run(std::int64_t steps) {
    for (std::int64_t s = 0; s < steps; ++s) step();
  }

  // Current state as a packing (walls included).
  [[nodiscard]] Packing packing() const;
  [[nodiscard]] double time() const { return time_; }
  [[nodiscard]] std::int64_t steps() const { return steps_; }
  [[nodiscard]] const EngineParams& params() const { return params_; }
  [[nodiscard]] double width() const { return width_; }
  [[nodiscard]] double z_bot() const { return z_bot_; }
  [[nodiscard]] double z_top() const { return z_top_now_; }

  // Energies of the mobile disks: translational + rotational kinetic, and elastic.
  [[nodiscard]] double kinetic_energy() const;
  [[nodiscard]] double translational_kinetic_energy() const;
  [[nodiscard]] double elastic_energy() const;
  [[nodiscard]] double momentum_x() const;
  // Force of the mobile disks on the top wall, along -z (compression positive) [m g].
  [[nodiscard]] double top_wall_force() const;
  [[nodiscard]] double mean_contacts() const;  // contacts per mobile disk (walls count)

  // Read access for measurement.
  std::size_t n = 0, n_mobile = 0;
  std::vector<double> x, z, vx, vz, w, fx, fz, tq;
  std::vector<double> radius, mass, inv_mass, inv_inertia, x0, z0;
  std::vector<std::uint8_t> species;
  // Pairs (i < j) within rsum + skin, and the last forces on i: (pfx, pfz) = F_n n + F_t t,
  // pft = F_t, pdelta = overlap (0 when apart).
  std::vector<std::uint32_t> pi, pj;
  std::vector<double> pfx, pfz, pft, pdelta;
  StepProfile profile;

  // Restores dynamic state from a checkpoint (see dem/checkpoint.hpp).
  void restore(double time, std::int64_t steps, const std::vector<double>& xbuild,
               const std::vector<double>& zbuild);
  [[nodiscard]] const std::vector<double>& x_at_build() const { return xb_; }
  [[nodiscard]] const std::vector<double>& z_at_build() const { return zb_; }

 private:
  void place_walls(double t);
  void half_kick();  // v += (dt/2) F/m, w += (dt/2) tau/I for the mobile disks
  void build_neighbours();
  bool needs_rebuild() const;
  void compute_forces();
  void check_sanity() const;

  EngineParams params_;
  WallMotion motion_;
  int threads_;
  double width_, z_bot_, z_top0_, z_top_now_;
  double time_ = 0;
  std::int64_t steps_ = 0;
  std::vector<double> xb_, zb_;  // positions at the last neighbour build
  std::vector<double> p_rsum_, p_eta_, p_etat_, p_mu_;
  std::vector<std::uint32_t> inc_start_, inc_pair_;  // CSR: pairs touching each particle
  std::vector<std::int8_t> inc_sign_;
};

// Coefficients from the case's restitution and friction (per contact type).
EngineParams engine_params(double kn, double en, double mu, double gt, double wall_en,
                           double wall_mu, double wall_gt, DampingMode mode, double dt,
                           double skin, double max_overlap);

}  // namespace granwave::dem
