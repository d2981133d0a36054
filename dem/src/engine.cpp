// The engine: construction, the step as its stages, the state for checkpoints and the
// energies (see engine.hpp).
#include "granwave/dem/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>
#include "granwave/core/errors.hpp"
#include "engine_kernels.hpp"
#include "team.hpp"

namespace granwave::dem {

EngineParams engine_params(double kn, double en, double mu, double gt, double wall_en,
                           double wall_mu, double wall_gt, DampingMode mode, double dt,
                           double skin, double max_overlap) {
  EngineParams p;
  p.mode = mode;
  // Clipped (granwave's default): zeta such that the collision as this integrator computes it
  // at this dt has restitution e_n, for the mean disk pair (mbar = 1/2) and a wall contact
  // (mbar = 1). Textbook: LAMMPS' formula, whose discrete restitution at the default dt is
  // 0.8998 for disk pairs and 0.0997 for wall contacts here (LAMMPS' own: 0.096 for walls,
  // its damping seeing the half-step velocity).
  auto zeta = [&](double e, double mbar) {
    return mode == DampingMode::clipped ? discrete_damping_ratio(e, mode, std::sqrt(kn / mbar) * dt)
                                        : damping_ratio(e, mode);
  };
  p.disk = {kn, zeta(en, 0.5), gt, mu};
  p.wall = {kn, zeta(wall_en, 1.0), wall_gt, wall_mu};
  p.dt = dt;
  p.skin = skin;
  p.max_overlap = max_overlap;
  return p;
}

Engine::Engine(const Packing& pk, const EngineParams& params, int threads)
    : params_(params), threads_(std::max(1, threads)), width_(pk.width), z_bot_(pk.z_bot),
      z_top0_(pk.z_top), z_top_now_(pk.z_top) {
  n_ = pk.size();
  n_mobile_ = pk.mobile_count();
  if (n_ >= std::numeric_limits<std::uint32_t>::max()) throw InputError("too many particles");
  if (pk.is_slab()) throw InputError("granwave's own engine is 2D: a slab of spheres runs through LAMMPS (dem.engine = \"lammps\")");
  x_ = pk.x;
  z_ = pk.z;
  vx_ = pk.vx;
  vz_ = pk.vz;
  w_ = pk.w;
  radius_ = pk.radius;
  species_ = pk.species;
  fx_.assign(n_, 0.0);
  fz_.assign(n_, 0.0);
  tq_.assign(n_, 0.0);
  mass_.resize(n_);
  inv_mass_.resize(n_);
  inv_inertia_.resize(n_);
  id_.resize(n_);
  slot_.resize(n_);
  drive_shape_.assign(n_, 0.0);
  x0_ = x_;
  z0_ = z_;
  for (std::size_t i = 0; i < n_; ++i) {
    id_[i] = slot_[i] = static_cast<std::uint32_t>(i);
    // Uniform areal density: m = m_d (d_i / d)^2 = 4 R^2; I = m R^2 / 2. Walls: infinite mass.
    mass_[i] = 4.0 * radius_[i] * radius_[i];
    const bool mobile = species_[i] == kMobile;
    inv_mass_[i] = mobile ? 1.0 / mass_[i] : 0.0;
    inv_inertia_[i] = mobile ? 2.0 / (mass_[i] * radius_[i] * radius_[i]) : 0.0;
    if (!mobile) {
      vx_[i] = vz_[i] = w_[i] = 0.0;
      z0_[i] = species_[i] == kBottomWall ? z_bot_ : z_top0_;
    } else {
      x_[i] -= width_ * std::floor(x_[i] / width_);
    }
  }
  vxh_ = vx_;  // the first force evaluation, before any step, sees the packing's velocities
  vzh_ = vz_;
  wh_ = w_;
  kin_.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) kin_[i] = Kin{vx_[i], vz_[i], w_[i], radius_[i]};
  set_wall_motion(motion_);
  build_neighbours();
  forces_and_kick(false);
}

// What one force evaluation's stages share: the plan (what the step writes), the kernels'
// records, and the timing the profile and the balance take.
struct Engine::StepContext {
  bool kick = false, drift = false, full = false, contacts = false, ring = false;
  PairKernel k{};
  SumKernel sk{};
  WallPlacement walls{};
  SpinBarrier barrier;
  double skin2 = 0;
  std::chrono::steady_clock::time_point t0;
  double drift_s = 0;  // of the evaluation's time, the drift's and the walls' (profile.integrate_s)
  [[nodiscard]] double moved(const std::vector<ThreadResult>& res) const {
    double m = 0;
    for (const ThreadResult& r : res) m = std::max(m, r.moved);
    return m;
  }
};

// A force evaluation, as the team of threads runs it (one parallel region: each costs system
// calls on this machine):
//   1. drift_stage: the step's drift and the walls' placement, and the rebuild test (drift);
//   2. pair_stage: every pair's force, with the contact-event kicks (each thread its pairs);
//   3. sum_stage: every disk's sums and half kicks (each thread its disks), after a barrier;
//   4. finish_stage: the threads' results reduced, the balance and the event margins updated.
// Each disk sums its pairs in one fixed order and is kicked only when every force on it is
// known, so the result does not depend on the thread count. Returns false, with no forces,
// when the drift calls for a rebuild first.
bool Engine::forces_and_kick(bool kick, Output out, bool drift) {
  StepContext c;
  plan_stages(c, kick, out, drift);
  team(threads_, [&](const Member m) {
    if (drift && !drift_stage(c, m.t, m.T)) return;
    pair_stage(c, m.t, m.T);
    c.barrier.wait(static_cast<unsigned>(m.T));
    sum_stage(c, m.t, m.T);
  });
  return finish_stage(c);
}

// The evaluation's plan and records, and each thread's share of the pairs and disks.
void Engine::plan_stages(StepContext& c, bool kick, Output out, bool drift) {
  c.t0 = std::chrono::steady_clock::now();
  const bool full = out.full;
  const bool contacts = out.sums;  // and kinetic energies
  // One thread and a long list: the contact sums within the kernel, the shares in a ring
  // (ring_sums; build_neighbours decides), not in the list-long share_ arrays.
  const bool ring = contacts && ring_size_ > 0;
  if (contacts) {
    prepare_contact_sums(!ring);
    kin_e_.resize(n_);
  }
  if (ring) {
    ring_q_.resize(ring_size_ + 1);
    ring_zz_.resize(ring_size_ + 1);
    ring_q_[ring_size_] = Share{0, 0, 0, 0};  // the zero share of absent entries
    ring_zz_[ring_size_] = 0.0;
  }
  const double h = kick ? 0.5 * params_.dt : 0.0;
  c.kick = kick;
  c.drift = drift;
  c.full = full;
  c.contacts = contacts;
  c.ring = ring;
  c.skin2 = 0.25 * params_.skin * params_.skin;
  c.k = PairKernel{x_.data(), z_.data(), vxh_.data(), vzh_.data(), wh_.data(), radius_.data(),
                           kin_.data(), pi_.data(), pj_.data(),
                           p_eta_.data(), p_imb_.data(), p_wall_.data(), params_.disk.mu, params_.wall.mu,
                           params_.disk.gt_ratio, params_.wall.gt_ratio, pf_.data(),
                           params_.disk.kn, width_,
                           kick ? params_.dt : 0.0, kick ? 2.0 * params_.dt * max_half_kick_ + kMarginFloor : 0.0,
                           kick && kick_groups_valid_ ? kick_max2_.data() : nullptr, params_.mode,
                           contacts ? reinterpret_cast<double*>(share_.data()) : nullptr,
                           contacts ? share_zz_.data() : nullptr, 0, ~std::size_t{0}, nullptr};
  c.sk = SumKernel{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                          sum_overflow_.data(), pf_.data(), inv_mass_.data(), inv_inertia_.data(), fx_.data(),
                          fz_.data(), tq_.data(), vx_.data(), vz_.data(), w_.data(), mass_.data(), radius_.data(),
                          kin_e_.data(), vxh_.data(), vzh_.data(),
                          wh_.data(), kin_.data(), kick_max2_.data(), h, 0.5 * params_.dt,
                          reinterpret_cast<const V4*>(share_.data()), share_zz_.data(), csum_.e.data(), csum_.f.data(),
                          csum_.sxx.data(), csum_.sxz.data(), csum_.szz.data()};
  // Each thread's pairs and disks: the shares the balance gives (disk cuts on whole groups).
  const auto T = static_cast<std::size_t>(threads_);
  pair_balance_.cuts(pi_.size(), 1, T);
  disk_balance_.cuts(n_, kKickGroup, T);
  thread_results_.assign(T, ThreadResult{});
  if (drift) {
    c.walls = wall_placement(time_);
    z_top_now_ = c.walls.ztop;
  }
}

// Thread t's pairs [pb, pe) and disks [db, de): the balance's cuts, or equal shares of a
// smaller team than asked for (OMP_THREAD_LIMIT, nesting).
void Engine::stage_ranges(std::size_t t, std::size_t T, std::size_t& pb, std::size_t& pe, std::size_t& db,
                          std::size_t& de) const {
  pb = pair_balance_.cut[t], pe = pair_balance_.cut[t + 1], db = disk_balance_.cut[t], de = disk_balance_.cut[t + 1];
  if (T != static_cast<std::size_t>(threads_)) {
    thread_share(t, T, pi_.size(), pb, pe);
    thread_share_aligned(t, T, n_, kKickGroup, db, de);
  }
}

// Stage 1: thread t drifts its disks (their half kick was made by the last sums) and places
// the wall disks among them (their lines are in its cache, and no thread waits for another's),
// then, after a barrier, every thread alike returns false if someone moved more than skin/2
// since the last rebuild.
bool Engine::drift_stage(StepContext& c, std::size_t t, std::size_t T) {
  const auto d0 = std::chrono::steady_clock::now();
  std::size_t b = 0, e = 0;
  thread_range(true, n_, t, T, b, e);
  ThreadResult& r = thread_results_[t];
  r.moved = drift_range(x_.data(), z_.data(), vxh_.data(), vzh_.data(), inv_mass_.data(), xb_.data(), zb_.data(),
                        params_.dt, width_, b, e);
  r.moved = std::max(r.moved, place_walls(c.walls, b, e));  // after their drift, which leaves them
  if (t == 0) {
    c.drift_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - c.t0).count();
    profile_.integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - d0).count();
  }
  c.barrier.wait(static_cast<unsigned>(T));
  return c.moved(thread_results_) <= c.skin2;  // (a non-finite displacement: false)
}

// Stage 2: thread t's pairs' forces and contact-event kicks; on one thread with the ring, the
// contact sums of the disks whose pairs are done, block by block.
void Engine::pair_stage(StepContext& c, std::size_t t, std::size_t T) {
  std::size_t pb = 0, pe = 0, db = 0, de = 0;
  stage_ranges(t, T, pb, pe, db, de);
  RingSums rs{};
  PairKernel kr = c.k;
  if (c.ring) {  // (one thread: its pairs and disks are all)
    kr.q = reinterpret_cast<double*>(ring_q_.data());
    kr.qzz = ring_zz_.data();
    kr.q_base = pb;
    kr.q_mask = ring_size_ - 1;
    kr.rs = &rs;
    rs = RingSums{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                  sum_overflow_.data(), reinterpret_cast<const V4*>(ring_q_.data()), ring_zz_.data(), pb,
                  ring_size_ - 1, pi_.size(), csum_.e.data(), csum_.f.data(), csum_.sxx.data(), csum_.sxz.data(),
                  csum_.szz.data(), db, de};
  }
  std::size_t events = 0;
  const auto c0 = std::chrono::steady_clock::now();
  const double worst = c.ring ? dem::pair_forces_shares(kr, pb, pe, events)
                              : (c.contacts ? dem::pair_forces_shares(c.k, pb, pe, events)
                                            : dem::pair_forces(c.k, pb, pe, events));
  pair_balance_.seconds[t] = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  thread_results_[t].worst = worst;
  thread_results_[t].events = events;
}

// Stage 3: thread t's disks' force sums, the second half kick, the next step's first half kick
// and the predicted velocities; the full-step velocities and forces, the kinetic energies and
// the contact sums as the plan asks.
void Engine::sum_stage(StepContext& c, std::size_t t, std::size_t T) {
  std::size_t pb = 0, pe = 0, db = 0, de = 0;
  stage_ranges(t, T, pb, pe, db, de);
  const SumKernel& sk = c.sk;
  const auto c2 = std::chrono::steady_clock::now();
  thread_results_[t].dv2 = c.contacts ? (c.full ? sum_and_kick_full_kin(sk, db, de) : sum_and_kick_kin(sk, db, de))
                                      : (c.full ? sum_and_kick_full(sk, db, de) : sum_and_kick_half(sk, db, de));
  // The contact sums in a pass of their own over the same disks: within the kick loop, 17
  // written streams in one loop were slower than the two loops apart.
  if (c.contacts && !c.ring) contact_sum_range(sk, db, de);
  disk_balance_.seconds[t] = std::chrono::duration<double>(std::chrono::steady_clock::now() - c2).count();
}

// Stage 4 (after the team): the threads' results reduced; false if stage 1 called for a rebuild.
bool Engine::finish_stage(const StepContext& c) {
  if (c.drift && !(c.moved(thread_results_) <= c.skin2)) return false;
  double worst = 0, dv2 = 0;
  std::size_t events = 0;
  for (const ThreadResult& r : thread_results_) {
    worst = std::max(worst, r.worst);
    dv2 = std::max(dv2, r.dv2);
    events += r.events;
  }
  pair_balance_.update();
  disk_balance_.update();
  kick_groups_valid_ = true;  // until a rebuild permutes the slots
  full_state_ = c.full;
  // The predicted and the half-step velocity of a disk differ by at most this: a pair's start
  // overlap from the predicted velocities is within dt * 2 of it of the step's path.
  max_half_kick_ = std::sqrt(dv2);
  profile_.contact_events += static_cast<std::int64_t>(events);
  if (worst > params_.max_overlap) check_sanity(true);
  profile_.force_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - c.t0).count() - c.drift_s;
  return true;
}

void Engine::require_full_state(const char* what) const {
  if (!full_state_)
    throw std::logic_error(std::string(what) + ": the last step did not write the full-step velocities and forces "
                           "(step(Output::state) does)");
}

void Engine::check_sanity(bool pairs) const {
  for (std::size_t p = 0; pairs && p < pi_.size(); ++p)
    if (overlap(p) > params_.max_overlap)
      throw RunError("overlap " + std::to_string(overlap(p)) + " d between particles " +
                     std::to_string(id_[pi_[p]]) + " and " + std::to_string(id_[pj_[p]]) + " exceeds dem.max_overlap_d = " +
                     std::to_string(params_.max_overlap) + " at step " + std::to_string(steps_) +
                     ", t = " + std::to_string(time_) + " tau (time step too large or walls too fast?)");
  for (std::size_t i = 0; i < n_; ++i) {
    // The half-step velocities: the full-step ones may be a few steps old (Output::dynamics).
    if (!std::isfinite(x_[i]) || !std::isfinite(z_[i]) || !std::isfinite(vxh_[i]) || !std::isfinite(vzh_[i]))
      throw RunError("non-finite state of particle " + std::to_string(id_[i]) + " at step " +
                     std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
    if (species_[i] == kMobile && (z_[i] < z_bot_ - 2.0 || z_[i] > z_top_now_ + 2.0))
      throw RunError("particle " + std::to_string(id_[i]) + " left the strip (z = " + std::to_string(z_[i]) +
                     " d) at step " + std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
  }
}

void Engine::step(Output out) {
  time_ = static_cast<double>(steps_ + 1) * params_.dt;  // no drift from summing dt
  // The drift, the walls' placement and the rebuild test run in the force evaluation's
  // parallel region (one region per step: each costs system calls on this machine), which
  // stops before the forces when someone moved more than skin/2 (a non-finite displacement
  // counts as infinite, so it goes to the rebuild's check, which names the particle).
  if (!forces_and_kick(true, out, true)) {
    check_sanity(false);  // overlaps are checked by every force evaluation
    build_neighbours();
    forces_and_kick(true, out);
  }
  ++steps_;
  csum_step_ = kin_e_step_ = out.sums ? steps_ : -1;
  // A non-finite velocity reaches the displacement test only with the next drift, and the
  // walls' placement is not in it: check the whole state every 1,024 steps as well.
  if (steps_ % 1024 == 0) check_sanity(false);
}

DynamicState Engine::state() const {
  require_full_state("Engine::state");
  DynamicState s;
  auto by_id = [&](const std::vector<double>& v) {
    std::vector<double> o(n_);
    for (std::size_t k = 0; k < n_; ++k) o[id_[k]] = v[k];
    return o;
  };
  s.x = by_id(x_);
  s.z = by_id(z_);
  s.vx = by_id(vx_);
  s.vz = by_id(vz_);
  s.w = by_id(w_);
  s.fx = by_id(fx_);
  s.fz = by_id(fz_);
  s.tq = by_id(tq_);
  s.xb = by_id(xb_);
  s.zb = by_id(zb_);
  s.rebuilds = profile_.rebuilds;
  s.contact_events = profile_.contact_events;
  return s;
}

void Engine::restore(double time, std::int64_t steps, const DynamicState& s) {
  for (const auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.xb, &s.zb})
    if (v->size() != n_) throw InputError("checkpoint holds " + std::to_string(v->size()) + " particles, the packing " + std::to_string(n_));
  time_ = time;
  steps_ = steps;
  full_state_ = true;  // the checkpoint's full-step velocities and forces, set below
  csum_step_ = kin_e_step_ = -1;
  auto from_id = [&](std::vector<double>& v, const std::vector<double>& src) {
    for (std::size_t k = 0; k < n_; ++k) v[k] = src[id_[k]];
  };
  // Rebuild the neighbour list and slot order exactly as they were, from the positions of
  // the last rebuild; then put the current positions back.
  from_id(x_, s.xb);
  from_id(z_, s.zb);
  from_id(vx_, s.vx);
  from_id(vz_, s.vz);
  from_id(w_, s.w);
  from_id(fx_, s.fx);
  from_id(fz_, s.fz);
  from_id(tq_, s.tq);
  build_neighbours();
  profile_.rebuilds = s.rebuilds;  // (that rebuild re-made the list the run had: not one more)
  profile_.contact_events = s.contact_events;
  from_id(x_, s.x);
  from_id(z_, s.z);
  // The next half kick and prediction, as the last force sums made them (same operations).
  const double h = 0.5 * params_.dt;
  double dv2 = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    const double ax = next_half_kick(vx_[i], fx_[i], inv_mass_[i], h, vxh_[i], kin_[i].vx);
    const double az = next_half_kick(vz_[i], fz_[i], inv_mass_[i], h, vzh_[i], kin_[i].vz);
    next_half_kick(w_[i], tq_[i], inv_inertia_[i], h, wh_[i], kin_[i].w);
    dv2 = std::max(dv2, ax * ax + az * az);
  }
  max_half_kick_ = std::sqrt(dv2);
  place_walls(time_);
}

Packing Engine::packing() const {
  require_full_state("Engine::packing");
  Packing p;
  p.width = width_;
  p.z_bot = z_bot_;
  p.z_top = z_top_now_;
  for (auto* v : {&p.x, &p.z, &p.vx, &p.vz, &p.w, &p.radius}) v->resize(n_);
  p.species.resize(n_);
  for (std::size_t k = 0; k < n_; ++k) {
    const std::uint32_t i = id_[k];
    p.x[i] = x_[k];
    p.z[i] = z_[k];
    p.vx[i] = vx_[k];
    p.vz[i] = vz_[k];
    p.w[i] = w_[k];
    p.radius[i] = radius_[k];
    p.species[i] = species_[k];
    // Wall rows at rest positions (the drive displacement is not part of a packing).
    if (species_[k] == kBottomWall) {
      p.z[i] = z_bot_;
      p.vz[i] = 0;
    }
  }
  return p;
}

double Engine::kinetic_energy() const {
  require_full_state("Engine::kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n_; ++i)
    if (species_[i] == kMobile) e += disk_kinetic_energy(mass_[i], radius_[i], vx_[i], vz_[i], w_[i]);
  return e;
}

double Engine::translational_kinetic_energy() const {
  require_full_state("Engine::translational_kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n_; ++i)
    if (species_[i] == kMobile) e += 0.5 * mass_[i] * (vx_[i] * vx_[i] + vz_[i] * vz_[i]);
  return e;
}

double Engine::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pi_.size(); ++p) {
    const double d = overlap(p);
    e += spring_energy(params_.disk.kn, d);
  }
  return e;
}

double Engine::momentum_x() const {
  require_full_state("Engine::momentum_x");
  double m = 0;
  for (std::size_t i = 0; i < n_; ++i)
    if (species_[i] == kMobile) m += mass_[i] * vx_[i];
  return m;
}

double Engine::top_wall_force() const {
  require_full_state("Engine::top_wall_force");
  double f = 0;
  for (std::size_t i = 0; i < n_; ++i)
    if (species_[i] == kTopWall) f += fz_[i];  // pushed up by the packing: compression > 0
  return f;
}

double Engine::mean_contacts() const {
  std::size_t c = 0;
  for (std::size_t p = 0; p < pi_.size(); ++p)
    if (overlap(p) > 0) c += (species_[pi_[p]] == kMobile) + (species_[pj_[p]] == kMobile);
  return n_mobile_ ? static_cast<double>(c) / static_cast<double>(n_mobile_) : 0.0;
}


}  // namespace granwave::dem
