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
  n = pk.size();
  n_mobile = pk.mobile_count();
  if (n >= std::numeric_limits<std::uint32_t>::max()) throw InputError("too many particles");
  x = pk.x;
  z = pk.z;
  vx = pk.vx;
  vz = pk.vz;
  w = pk.w;
  radius = pk.radius;
  species = pk.species;
  fx.assign(n, 0.0);
  fz.assign(n, 0.0);
  tq.assign(n, 0.0);
  mass.resize(n);
  inv_mass.resize(n);
  inv_inertia.resize(n);
  id.resize(n);
  slot_.resize(n);
  drive_shape_.assign(n, 0.0);
  x0 = x;
  z0 = z;
  for (std::size_t i = 0; i < n; ++i) {
    id[i] = slot_[i] = static_cast<std::uint32_t>(i);
    // Uniform areal density: m = m_d (d_i / d)^2 = 4 R^2; I = m R^2 / 2. Walls: infinite mass.
    mass[i] = 4.0 * radius[i] * radius[i];
    const bool mobile = species[i] == kMobile;
    inv_mass[i] = mobile ? 1.0 / mass[i] : 0.0;
    inv_inertia[i] = mobile ? 2.0 / (mass[i] * radius[i] * radius[i]) : 0.0;
    if (!mobile) {
      vx[i] = vz[i] = w[i] = 0.0;
      z0[i] = species[i] == kBottomWall ? z_bot_ : z_top0_;
    } else {
      x[i] -= width_ * std::floor(x[i] / width_);
    }
  }
  vxh_ = vx;  // the first force evaluation, before any step, sees the packing's velocities
  vzh_ = vz;
  wh_ = w;
  kin_.resize(n);
  for (std::size_t i = 0; i < n; ++i) kin_[i] = Kin{vx[i], vz[i], w[i], radius[i]};
  set_wall_motion(motion_);
  build_neighbours();
  forces_and_kick(false);
}

// Pair forces (each thread a range of pairs), a barrier, then per-disk sums and the second
// half kick (each thread a range of disks). Each disk sums its pairs in one fixed order and is
// kicked only when every force on it is known, so the result does not depend on the thread
// count.
bool Engine::forces_and_kick(bool kick, Output out, bool drift) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t np = pi.size();
  const bool full = out == Output::state || out == Output::contacts;
  const bool contacts = out == Output::contacts || out == Output::sample;  // and kinetic energies
  // One thread and a long list: the contact sums within the kernel, the shares in a ring
  // (ring_sums; build_neighbours decides), not in the list-long share_ arrays.
  const bool ring = contacts && ring_size_ > 0;
  if (contacts) {
    prepare_contact_sums(!ring);
    kin_e_.resize(n);
  }
  const PairKernel k{x.data(), z.data(), vxh_.data(), vzh_.data(), wh_.data(), radius.data(),
                     kin_.data(), pi.data(), pj.data(),
                     p_eta_.data(), p_imb_.data(), p_wall_.data(), params_.disk.mu, params_.wall.mu,
                     params_.disk.gt_ratio, params_.wall.gt_ratio, pf.data(),
                     params_.disk.kn, width_,
                     kick ? params_.dt : 0.0, kick ? 2.0 * params_.dt * max_half_kick_ + kMarginFloor : 0.0,
                     kick && kick_groups_valid_ ? kick_max2_.data() : nullptr, params_.mode,
                     contacts ? reinterpret_cast<double*>(share_.data()) : nullptr,
                     contacts ? share_zz_.data() : nullptr, 0, ~std::size_t{0}, nullptr};
  if (ring) {
    ring_q_.resize(ring_size_ + 1);
    ring_zz_.resize(ring_size_ + 1);
    ring_q_[ring_size_] = Share{0, 0, 0, 0};  // the zero share of absent entries
    ring_zz_[ring_size_] = 0.0;
  }
  const double h = kick ? 0.5 * params_.dt : 0.0;
  const SumKernel sk{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                     sum_overflow_.data(), pf.data(), inv_mass.data(), inv_inertia.data(), fx.data(),
                     fz.data(), tq.data(), vx.data(), vz.data(), w.data(), mass.data(), radius.data(),
                     kin_e_.data(), vxh_.data(), vzh_.data(),
                     wh_.data(), kin_.data(), kick_max2_.data(), h, 0.5 * params_.dt,
                     reinterpret_cast<const V4*>(share_.data()), share_zz_.data(), csum_.e.data(), csum_.f.data(),
                     csum_.sxx.data(), csum_.sxz.data(), csum_.szz.data()};
  // Each thread's pairs and disks: the shares balance.cut gives (disk cuts on whole groups).
  const auto T = static_cast<std::size_t>(threads_);
  std::vector<std::size_t>& pcut = pair_balance_.cut;
  std::vector<std::size_t>& dcut = disk_balance_.cut;
  pair_balance_.cuts(np, 1, T);
  disk_balance_.cuts(n, kKickGroup, T);
  std::vector<double>& pt = pair_balance_.seconds;
  std::vector<double>& dt_sum = disk_balance_.seconds;
  std::vector<ThreadResult>& res = thread_results_;
  res.assign(T, ThreadResult{});
  SpinBarrier barrier;
  const double skin2 = 0.25 * params_.skin * params_.skin;
  auto moved = [&] {
    double m = 0;
    for (const ThreadResult& r : res) m = std::max(m, r.moved);
    return m;
  };
  double drift_s = 0;  // of the time below, the drift's and the walls' (profile.integrate_s)
  WallPlacement walls{};
  if (drift) {
    walls = wall_placement(time_);
    z_top_now_ = walls.ztop;
  }
  team(threads_, [&](const Member m) {
    const std::size_t t = m.t;
    const auto team_size = static_cast<unsigned>(m.T);
    if (drift) {  // the step's drift (its half kick was made by the last sums), then the walls
      const auto d0 = std::chrono::steady_clock::now();
      std::size_t b = 0, e = 0;
      thread_range(true, n, t, m.T, b, e);
      res[t].moved = drift_range(x.data(), z.data(), vxh_.data(), vzh_.data(), inv_mass.data(), xb_.data(),
                                 zb_.data(), params_.dt, width_, b, e);
      // Each thread places the wall disks among its own slots (their lines are in its cache, and
      // no thread waits for another's), after their drift (which leaves them), and checks their
      // displacements with the rest.
      res[t].moved = std::max(res[t].moved, place_walls(walls, b, e));
      if (t == 0) {
        drift_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        profile.integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - d0).count();
      }
      barrier.wait(team_size);
      if (!(moved() <= skin2)) return;  // every thread alike: a rebuild first
    }
    double worst = 0, dv2 = 0;  // this thread's
    std::size_t events = 0;
    std::size_t pb = pcut[t], pe = pcut[t + 1], db = dcut[t], de = dcut[t + 1];
    if (m.T != T) {                                   // a smaller team than asked
      thread_share(t, m.T, np, pb, pe);               // (OMP_THREAD_LIMIT, nesting):
      thread_share_aligned(t, m.T, n, kKickGroup, db, de);  // equal shares of it
    }
    RingSums rs{};
    PairKernel kr = k;
    if (ring) {  // (one thread: its pairs and disks are all)
      kr.q = reinterpret_cast<double*>(ring_q_.data());
      kr.qzz = ring_zz_.data();
      kr.q_base = pb;
      kr.q_mask = ring_size_ - 1;
      kr.rs = &rs;
      rs = RingSums{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                    sum_overflow_.data(), reinterpret_cast<const V4*>(ring_q_.data()), ring_zz_.data(), pb,
                    ring_size_ - 1, np, csum_.e.data(), csum_.f.data(), csum_.sxx.data(), csum_.sxz.data(),
                    csum_.szz.data(), db, de};
    }
    const auto c0 = std::chrono::steady_clock::now();
    worst = std::max(worst, ring ? pair_forces_shares(kr, pb, pe, events)
                                 : (contacts ? pair_forces_shares(k, pb, pe, events) : pair_forces(k, pb, pe, events)));
    const auto c1 = std::chrono::steady_clock::now();
    barrier.wait(team_size);
    const auto c2 = std::chrono::steady_clock::now();
    dv2 = std::max(dv2, contacts ? (full ? sum_and_kick_full_kin(sk, db, de) : sum_and_kick_kin(sk, db, de))
                                 : (full ? sum_and_kick_full(sk, db, de) : sum_and_kick_half(sk, db, de)));
    // The contact sums in a pass of their own over the same disks: within the kick loop, 17
    // written streams in one loop were slower than the two loops apart.
    if (contacts && !ring) contact_sum_range(sk, db, de);
    const auto c3 = std::chrono::steady_clock::now();
    pt[t] = std::chrono::duration<double>(c1 - c0).count();
    dt_sum[t] = std::chrono::duration<double>(c3 - c2).count();
    res[t].worst = worst;
    res[t].dv2 = dv2;
    res[t].events = events;
  });
  if (drift && !(moved() <= skin2)) return false;
  double worst = 0, dv2 = 0;
  std::size_t events = 0;
  for (const ThreadResult& r : res) {
    worst = std::max(worst, r.worst);
    dv2 = std::max(dv2, r.dv2);
    events += r.events;
  }
  pair_balance_.update();
  disk_balance_.update();
  kick_groups_valid_ = true;  // until a rebuild permutes the slots
  full_state_ = full;
  // The predicted and the half-step velocity of a disk differ by at most this: a pair's start
  // overlap from the predicted velocities is within dt * 2 of it of the step's path.
  max_half_kick_ = std::sqrt(dv2);
  profile.contact_events += static_cast<std::int64_t>(events);
  if (worst > params_.max_overlap) check_sanity(true);
  profile.force_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - drift_s;
  return true;
}

void Engine::require_full_state(const char* what) const {
  if (!full_state_)
    throw std::logic_error(std::string(what) + ": the last step did not write the full-step velocities and forces "
                           "(step(Output::state) does)");
}

void Engine::check_sanity(bool pairs) const {
  for (std::size_t p = 0; pairs && p < pi.size(); ++p)
    if (overlap(p) > params_.max_overlap)
      throw RunError("overlap " + std::to_string(overlap(p)) + " d between particles " +
                     std::to_string(id[pi[p]]) + " and " + std::to_string(id[pj[p]]) + " exceeds dem.max_overlap_d = " +
                     std::to_string(params_.max_overlap) + " at step " + std::to_string(steps_) +
                     ", t = " + std::to_string(time_) + " tau (time step too large or walls too fast?)");
  for (std::size_t i = 0; i < n; ++i) {
    // The half-step velocities: the full-step ones may be a few steps old (Output::dynamics).
    if (!std::isfinite(x[i]) || !std::isfinite(z[i]) || !std::isfinite(vxh_[i]) || !std::isfinite(vzh_[i]))
      throw RunError("non-finite state of particle " + std::to_string(id[i]) + " at step " +
                     std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
    if (species[i] == kMobile && (z[i] < z_bot_ - 2.0 || z[i] > z_top_now_ + 2.0))
      throw RunError("particle " + std::to_string(id[i]) + " left the strip (z = " + std::to_string(z[i]) +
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
  csum_step_ = kin_e_step_ = out == Output::contacts || out == Output::sample ? steps_ : -1;
  // A non-finite velocity reaches the displacement test only with the next drift, and the
  // walls' placement is not in it: check the whole state every 1,024 steps as well.
  if (steps_ % 1024 == 0) check_sanity(false);
}

DynamicState Engine::state() const {
  require_full_state("Engine::state");
  DynamicState s;
  auto by_id = [&](const std::vector<double>& v) {
    std::vector<double> o(n);
    for (std::size_t k = 0; k < n; ++k) o[id[k]] = v[k];
    return o;
  };
  s.x = by_id(x);
  s.z = by_id(z);
  s.vx = by_id(vx);
  s.vz = by_id(vz);
  s.w = by_id(w);
  s.fx = by_id(fx);
  s.fz = by_id(fz);
  s.tq = by_id(tq);
  s.xb = by_id(xb_);
  s.zb = by_id(zb_);
  return s;
}

void Engine::restore(double time, std::int64_t steps, const DynamicState& s) {
  for (const auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.xb, &s.zb})
    if (v->size() != n) throw InputError("checkpoint holds " + std::to_string(v->size()) + " particles, the packing " + std::to_string(n));
  time_ = time;
  steps_ = steps;
  full_state_ = true;  // the checkpoint's full-step velocities and forces, set below
  csum_step_ = kin_e_step_ = -1;
  auto from_id = [&](std::vector<double>& v, const std::vector<double>& src) {
    for (std::size_t k = 0; k < n; ++k) v[k] = src[id[k]];
  };
  // Rebuild the neighbour list and slot order exactly as they were, from the positions of
  // the last rebuild; then put the current positions back.
  from_id(x, s.xb);
  from_id(z, s.zb);
  from_id(vx, s.vx);
  from_id(vz, s.vz);
  from_id(w, s.w);
  from_id(fx, s.fx);
  from_id(fz, s.fz);
  from_id(tq, s.tq);
  build_neighbours();
  from_id(x, s.x);
  from_id(z, s.z);
  // The next half kick and prediction, as the last force sums made them (same operations).
  const double h = 0.5 * params_.dt;
  double dv2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double ax = next_half_kick(vx[i], fx[i], inv_mass[i], h, vxh_[i], kin_[i].vx);
    const double az = next_half_kick(vz[i], fz[i], inv_mass[i], h, vzh_[i], kin_[i].vz);
    next_half_kick(w[i], tq[i], inv_inertia[i], h, wh_[i], kin_[i].w);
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
  for (auto* v : {&p.x, &p.z, &p.vx, &p.vz, &p.w, &p.radius}) v->resize(n);
  p.species.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = id[k];
    p.x[i] = x[k];
    p.z[i] = z[k];
    p.vx[i] = vx[k];
    p.vz[i] = vz[k];
    p.w[i] = w[k];
    p.radius[i] = radius[k];
    p.species[i] = species[k];
    // Wall rows at rest positions (the drive displacement is not part of a packing).
    if (species[k] == kBottomWall) {
      p.z[i] = z_bot_;
      p.vz[i] = 0;
    }
  }
  return p;
}

double Engine::kinetic_energy() const {
  require_full_state("Engine::kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) e += disk_kinetic_energy(mass[i], radius[i], vx[i], vz[i], w[i]);
  return e;
}

double Engine::translational_kinetic_energy() const {
  require_full_state("Engine::translational_kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) e += 0.5 * mass[i] * (vx[i] * vx[i] + vz[i] * vz[i]);
  return e;
}

double Engine::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pi.size(); ++p) {
    const double d = overlap(p);
    e += 0.5 * params_.disk.kn * d * d;
  }
  return e;
}

double Engine::momentum_x() const {
  require_full_state("Engine::momentum_x");
  double m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) m += mass[i] * vx[i];
  return m;
}

double Engine::top_wall_force() const {
  require_full_state("Engine::top_wall_force");
  double f = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kTopWall) f += fz[i];  // pushed up by the packing: compression > 0
  return f;
}

double Engine::mean_contacts() const {
  std::size_t c = 0;
  for (std::size_t p = 0; p < pi.size(); ++p)
    if (overlap(p) > 0) c += (species[pi[p]] == kMobile) + (species[pj[p]] == kMobile);
  return n_mobile ? static_cast<double>(c) / static_cast<double>(n_mobile) : 0.0;
}


}  // namespace granwave::dem
