// The DEM engine: state, neighbour lists, contact forces and velocity-Verlet integration of
// polydisperse disks between two rough walls of attached disks, periodic in x (docs/physics.md §3-4).
//
// State is structure-of-arrays in *slot* order: at every neighbour rebuild the particles are
// counting-sorted by cell (ties by particle id), so neighbours sit close in memory; `id[slot]`
// is a particle's index in the packing it came from and `slot(id)` finds it again. The sort
// is a pure function of the positions at the rebuild, so a run resumed from a checkpoint
// re-creates the same order. A step is: drift + displacement check (the first half kick was
// made by the last force sums), walls to their prescribed place, neighbour rebuild when a
// disk moved more than skin/2, pair forces (vectorised, in two passes per block of pairs,
// constants per pair precomputed at rebuild, into one 32-byte record per pair; the
// contact-event kick for the few pairs whose contact starts or ends in the step), then
// per-particle sums in a fixed order through a table made at the rebuild, with the second
// half kick, the next step's first half kick and the velocities predicted at its end,
// v_{n+1/2} + (dt/2) a_n, that damping and friction see. No atomics, and results are bitwise
// identical for any number of threads. The engine knows nothing of measurement: it exposes
// its pairs, their last forces and the incidence lists, which dem/measure.hpp turns into
// fields.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "granwave/dem/contact.hpp"
#include "granwave/dem/packing.hpp"

namespace granwave::dem {

namespace detail {
// Per disk, v_{n+1/2} + (dt/2) a_n (the velocities damping and friction see) and the radius:
// one 32-byte record, which the pair kernel loads as one vector per disk.
struct alignas(32) Kin {
  double vx, vz, w, r;
};
}  // namespace detail

struct EngineParams {
  ContactType disk, wall;       // coefficients of disk-disk and disk-wall contacts
  DampingMode mode = DampingMode::clipped;
  double dt = 7e-4;             // [tau]
  double skin = 0.25;           // [d]
  double max_overlap = 0.2;     // [d]
  // On one thread, from this size of the pair list's contact-sum shares (40 bytes per pair)
  // on, the sampling steps' contact sums are made within the force kernel from a ring of the
  // last pairs' shares, not in a pass of their own over the whole list's: the same bits, and
  // the whole list's shares no longer push the plain steps' data out of the cache. Below
  // it, and on more threads, the pass of its own is the faster.
  double contact_ring_bytes = 2.5e6;
};

// Prescribed wall motion: bottom z = z_bot + A sin(omega t) sin(k x) (t from drive_start),
// top z = z_top0 - speed * t until it reaches top_stop.
struct WallMotion {
  double amplitude = 0, omega = 0, k = 0, drive_start = 0;
  double top_speed = 0, top_stop = 0, top_start_time = 0;
};

// Per-particle dynamic state indexed by particle id (packing order), for checkpoints, and the
// run's counts so far (a resumed run reports the whole run's).
struct DynamicState {
  std::vector<double> x, z, vx, vz, w, fx, fz, tq, xb, zb;  // xb, zb: positions at the last rebuild
  std::int64_t rebuilds = 0, contact_events = 0;            // StepProfile's
};

struct StepProfile {
  double force_s = 0, integrate_s = 0, neighbour_s = 0;
  std::int64_t rebuilds = 0;
  std::int64_t contact_events = 0;  // pair-steps given the contact-event kick
  std::size_t pairs = 0;  // in the list at the last rebuild
};

class Engine {
 public:
  Engine(const Packing& packing, const EngineParams& params, int threads = 1);

  void set_wall_motion(const WallMotion& m);
  // What a step writes besides the dynamics, which needs none of it (it runs on the half-step
  // and predicted velocities), as two independent choices:
  //   full: the full-step velocities (vx, vz, w) and forces (fx, fz, tq). Without them they
  //         keep their last values (6 of the force sums' 12 written streams saved),
  //         full_state() is false, and state(), packing(), the energies, top_wall_force() and
  //         the field sampler refuse to read them until a step writes them;
  //   sums: the per-disk contact sums (contact_sums()) and kinetic energies
  //         (kinetic_energies()), made within the force evaluation instead of by passes of
  //         their own afterwards (without full, the force sums write one stream per disk for
  //         them instead of six: all the field sampler reads).
  // The four combinations by name: dynamics (neither), state (full), contacts (both), sample
  // (sums).
  struct Output {
    bool full = true, sums = false;
    static const Output dynamics, state, contacts, sample;
  };
  void step(Output out = Output::state);
  // `steps` steps, the last one writing the state.
  void run(std::int64_t steps) {
    for (std::int64_t s = 0; s < steps; ++s) step(s + 1 == steps ? Output::state : Output::dynamics);
  }
  // Whether vx, vz, w, fx, fz, tq are the current step's (the last step wrote them).
  [[nodiscard]] bool full_state() const { return full_state_; }
  // Throws std::logic_error naming `what` unless full_state().
  void require_full_state(const char* what) const;

  // Per-disk contact sums at the current step, in slot order, over each disk's pairs j:
  // e = sum (1/2)(1/2) k_n delta_ij^2 (half of each spring), f = sum |F_ij|, and the stress
  // half-moment sum (1/2) r_ij (x) F_ij (xx, xz, zz; r_ij = r_i - r_j, F_ij the force on i).
  // From the step's force evaluation if it was asked for them (Output::contacts, sample), else
  // computed here from the stored pair forces: the same operations, so the same bits.
  struct ContactSums {
    std::vector<double> e, f, sxx, sxz, szz;
  };
  [[nodiscard]] const ContactSums& contact_sums() const;
  // Per-disk kinetic energy m v^2 / 2 + I w^2 / 2 (I = m R^2 / 2) at the current step, in slot
  // order, from the full-step velocities: made by the step's force sums if it was asked for
  // them (Output::sample, contacts), else computed here (std::logic_error unless
  // full_state()). The same operations either way, so the same bits.
  [[nodiscard]] const std::vector<double>& kinetic_energies() const;

  // Current state as a packing (walls included), in the packing's particle order.
  [[nodiscard]] Packing packing() const;
  [[nodiscard]] double time() const { return time_; }
  [[nodiscard]] std::int64_t steps() const { return steps_; }
  [[nodiscard]] const EngineParams& params() const { return params_; }
  [[nodiscard]] double width() const { return width_; }
  [[nodiscard]] double z_bot() const { return z_bot_; }
  [[nodiscard]] double z_top() const { return z_top_now_; }
  [[nodiscard]] int threads() const { return threads_; }
  [[nodiscard]] std::size_t slot(std::size_t particle_id) const { return slot_[particle_id]; }

  // Energies of the mobile disks: translational + rotational kinetic, and elastic.
  [[nodiscard]] double kinetic_energy() const;
  [[nodiscard]] double translational_kinetic_energy() const;
  [[nodiscard]] double elastic_energy() const;
  [[nodiscard]] double momentum_x() const;
  // Force of the mobile disks on the top wall, along -z (compression positive) [m g].
  [[nodiscard]] double top_wall_force() const;
  [[nodiscard]] double mean_contacts() const;  // contacts per mobile disk (walls count)
  // Each thread's share of the pairs (or of the disks) in the force evaluation, as balanced
  // to the threads' measured speeds (equal shares before the first step).
  [[nodiscard]] std::vector<double> thread_shares(bool disks) const {
    const auto& s = (disks ? disk_balance_ : pair_balance_).share;
    return s.empty() ? std::vector<double>(static_cast<std::size_t>(threads_), 1.0 / threads_) : s;
  }
  // Thread t's range [b, e) of `items` by those shares (pairs' or disks'), in a team of `team`
  // threads (equal shares if that is not the engine's thread count): for other passes over the
  // pairs or disks, so that they balance as the force evaluation does.
  void thread_range(bool disks, std::size_t items, std::size_t t, std::size_t team, std::size_t& b,
                    std::size_t& e) const;
  // Sets those shares (one per thread, summing to 1; they go on adapting from there): for
  // tests that the results do not depend on the split, and for experiments.
  void set_thread_shares(const std::vector<double>& pairs, const std::vector<double>& disks);

  // An impulse between steps: changes a disk's velocity by (dvx, dvz, dw) at the current step
  // (the full-step velocity and the half-step one the next drift uses). The arrays below are
  // read-only: writing a velocity there would not reach the next step.
  void add_velocity(std::size_t slot, double dvx, double dvz, double dw = 0);

  // Read-only views for measurement, in slot order (the full-step velocities and forces are
  // those of the last step that wrote them: full_state()).
  using View = std::span<const double>;
  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] std::size_t mobile_count() const { return n_mobile_; }
  [[nodiscard]] View x() const { return x_; }
  [[nodiscard]] View z() const { return z_; }
  [[nodiscard]] View vx() const { return vx_; }
  [[nodiscard]] View vz() const { return vz_; }
  [[nodiscard]] View w() const { return w_; }
  [[nodiscard]] View fx() const { return fx_; }
  [[nodiscard]] View fz() const { return fz_; }
  [[nodiscard]] View tq() const { return tq_; }
  [[nodiscard]] View radius() const { return radius_; }
  [[nodiscard]] View mass() const { return mass_; }
  [[nodiscard]] View inv_mass() const { return inv_mass_; }
  [[nodiscard]] View x0() const { return x0_; }  // wall disks' rest positions (mobile: initial)
  [[nodiscard]] View z0() const { return z0_; }
  [[nodiscard]] std::span<const std::uint8_t> species() const { return species_; }
  [[nodiscard]] std::span<const std::uint32_t> id() const { return id_; }  // particle id of each slot
  // Pairs (i < j, slots) within R_i + R_j + skin, ordered by i, and their last forces: on i
  // (fx, fz) = F_n n + F_t t (on j the opposite), and the torques ti, tj on i and j (zero
  // apart).
  struct alignas(32) PairForce {
    double fx, fz, ti, tj;
  };
  [[nodiscard]] std::size_t pair_count() const { return pi_.size(); }
  [[nodiscard]] std::span<const std::uint32_t> pair_i() const { return pi_; }
  [[nodiscard]] std::span<const std::uint32_t> pair_j() const { return pj_; }
  [[nodiscard]] std::span<const PairForce> pair_forces() const { return {pf_.data(), pi_.size()}; }
  [[nodiscard]] const StepProfile& profile() const { return profile_; }
  // Overlap R_i + R_j - |r_ij| of pair p at the current positions (0 when apart).
  [[nodiscard]] double overlap(std::size_t p) const {
    const double dx = min_image(x_[pi_[p]] - x_[pj_[p]], width_);
    const double dz = z_[pi_[p]] - z_[pj_[p]], rs = radius_[pi_[p]] + radius_[pj_[p]];
    const double r2 = dx * dx + dz * dz;
    return r2 < rs * rs ? rs - std::sqrt(r2) : 0.0;
  }
  // Pair lists per slot: pairs with pair_i() == i are [first_start[i], first_start[i+1]);
  // pairs with pair_j() == i are second_pair[second_start[i] .. second_start[i+1]), in pair
  // order.
  [[nodiscard]] std::span<const std::uint32_t> first_start() const { return first_start_; }
  [[nodiscard]] std::span<const std::uint32_t> second_start() const { return second_start_; }
  [[nodiscard]] std::span<const std::uint32_t> second_pair() const { return second_pair_; }

  // Checkpoints: the dynamic state by particle id, and its restoration (the neighbour list
  // and slot order are rebuilt exactly as they were, from the positions of the last rebuild).
  [[nodiscard]] DynamicState state() const;
  void restore(double time, std::int64_t steps, const DynamicState& s);

 private:
  // The walls at time t: the bottom row's drive (z = z_bot + s sin(k x0), v_z = c sin(k x0)) and
  // the top row's height and speed.
  struct WallPlacement {
    double s, c, ztop, vtop;
  };
  [[nodiscard]] WallPlacement wall_placement(double t) const;
  void place_walls(double t);  // every wall disk, and z_top()
  // The wall disks of slots [b, e) (z_top() untouched), returning the largest squared
  // displacement among them since the last rebuild (0 before the first).
  double place_walls(const WallPlacement& wp, std::size_t b, std::size_t e);
  void build_neighbours();
  void sort_by_cell(const std::vector<int>& cell, int cells);
  // Pair forces, per-particle sums, then (if kick) a half kick; the full-step velocities and
  // forces written unless out is dynamics, the contact sums too if it is contacts. drift: first
  // the step's drift and the walls' placement, and false (no forces) if that calls for a
  // rebuild. Its stages (engine.cpp) share one StepContext.
  bool forces_and_kick(bool kick, Output out = Output::state, bool drift = false);
  struct StepContext;
  void plan_stages(StepContext& c, bool kick, Output out, bool drift);
  void stage_ranges(std::size_t t, std::size_t T, std::size_t& pb, std::size_t& pe, std::size_t& db,
                    std::size_t& de) const;
  bool drift_stage(StepContext& c, std::size_t t, std::size_t T);
  void pair_stage(StepContext& c, std::size_t t, std::size_t T);
  void sum_stage(StepContext& c, std::size_t t, std::size_t T);
  bool finish_stage(const StepContext& c);
  void check_sanity(bool pairs) const;  // pairs: also every pair's overlap
  void prepare_contact_sums(bool shares) const;  // sizes the contact sums' arrays (shares: and the list's shares)

  using Kin = detail::Kin;
  friend struct EngineProbe;  // dem/src/engine_probe.hpp: the tables and ring, for tests

  // Per-disk state in slot order (see the views above).
  std::size_t n_ = 0, n_mobile_ = 0;
  std::vector<double> x_, z_, vx_, vz_, w_, fx_, fz_, tq_;
  std::vector<double> radius_, mass_, inv_mass_, inv_inertia_, x0_, z0_;
  std::vector<std::uint8_t> species_;
  std::vector<std::uint32_t> id_;
  // The pairs and their forces: one 32-byte record per pair, so that a disk's sum reads one
  // vector per pair; pf_ holds np + 1 records, the last one zero (the absent entries of the
  // sums' table).
  std::vector<std::uint32_t> pi_, pj_;
  std::vector<PairForce> pf_;
  StepProfile profile_;
  EngineParams params_;
  WallMotion motion_;
  int threads_;
  double width_, z_bot_, z_top0_, z_top_now_;
  double time_ = 0;
  std::int64_t steps_ = 0;
  std::vector<double> xb_, zb_;  // positions at the last neighbour build
  std::vector<double> drive_shape_;  // sin(k x0) of bottom-wall slots (1 when k = 0), else 0
  std::vector<std::uint32_t> slot_, walls_;  // slot of each particle id; slots of wall disks
  std::vector<std::uint32_t> cstart_, order_;  // rebuild scratch: cell slot ranges, sort order
  std::vector<int> cell_;                     // rebuild scratch: cell of each slot
  std::vector<std::vector<double>> scratch_;  // rebuild scratch: one permutation buffer per thread
  struct alignas(64) Chunk {                  // rebuild scratch: one thread's pairs (a cache line
                                              // apart: their headers would false-share)
    std::vector<std::uint32_t> pi, pj;  // the first `count` entries; the rest is room, kept
    std::size_t count = 0;              // between rebuilds (grown, never zeroed again)
  };
  std::vector<Chunk> chunks_;  // rebuild scratch: one per thread
  std::vector<double> p_eta_, p_imb_;  // per pair: eta = gamma_n mbar, 1 / mbar
  std::vector<float> p_wall_;           // per pair: 1 for a wall contact (mu, gamma_t / gamma_n by type)
  std::vector<double> vxh_, vzh_, wh_;  // half-step velocities v_{n+1/2}, from the last force sums
  std::vector<Kin> kin_, kin_tmp_;  // (kin_tmp_: rebuild scratch for its permutation)
  double max_half_kick_ = 0;             // largest |v_pred - v_{n+1/2}| of the last force sums
  std::vector<double> kick_max2_;        // the same squared, per group of 64 slots (event margins)
  // The force evaluation's split of pairs and of disks over the threads, by shares that follow
  // each thread's measured speed (the cores of a shared machine can differ); the
  // results do not depend on the split.
  struct Balance {
    std::vector<double> share, seconds;
    std::vector<std::size_t> cut;
    void cuts(std::size_t items, std::size_t align, std::size_t T);
    static std::size_t share_cut(const std::vector<double>& share, std::size_t t, std::size_t items, std::size_t align);
    void update();
  };
  Balance pair_balance_, disk_balance_;
  struct alignas(64) ThreadResult {  // one thread's part of a parallel section's result
    double moved = 0, worst = 0, dv2 = 0;
    std::size_t events = 0;
  };
  std::vector<ThreadResult> thread_results_;
  bool kick_groups_valid_ = false;       // kick_max2_ is of the current slot order
  bool full_state_ = true;               // vx, vz, w, fx, fz, tq are of the current step
  // Contact sums and the per-pair shares they sum ((e, |F|, xx, xz) per pair, zz beside; np + 1
  // entries, the last zero), and the step they are of (-1: none). Mutable: contact_sums()
  // computes them on demand.
  struct alignas(32) Share {
    double e, f, xx, xz;
  };
  mutable ContactSums csum_;
  mutable std::vector<Share> share_;
  mutable std::vector<double> share_zz_;
  std::vector<Share> ring_q_;
  std::vector<double> ring_zz_;
  std::size_t ring_size_ = 0;
  mutable std::int64_t csum_step_ = -1;
  mutable std::vector<double> kin_e_;   // kinetic_energies()
  mutable std::int64_t kin_e_step_ = -1;  // the step they are of (-1: none)
  // The pair lists per slot (first_start() ...), and the sums' table: kTable entries per slot
  // (engine_kernels.hpp), its first pairs as first disk, then as second disk, each the byte
  // offset of the pair's force record (absent: the zero record pf_[np]); a flag per slot with
  // more pairs on a side than the table holds (the rest are in the lists).
  std::vector<std::uint32_t> first_start_, second_start_, second_pair_, sum_table_;
  std::vector<std::uint8_t> sum_overflow_;
};

inline constexpr Engine::Output Engine::Output::dynamics{false, false};
inline constexpr Engine::Output Engine::Output::state{true, false};
inline constexpr Engine::Output Engine::Output::contacts{true, true};
inline constexpr Engine::Output Engine::Output::sample{false, true};

// Coefficients from the case's restitution and friction (per contact type).
EngineParams engine_params(double kn, double en, double mu, double gt, double wall_en,
                           double wall_mu, double wall_gt, DampingMode mode, double dt,
                           double skin, double max_overlap);

}  // namespace granwave::dem
