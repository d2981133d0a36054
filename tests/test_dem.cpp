// DEM physics: two-disk collisions against the exact restitution and contact time, a disk
// sliding on a wall spinning up into rolling, energy and momentum conservation of an elastic,
// frictionless gas, and bitwise determinism across thread counts.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <stdexcept>

#include "granwave/core/case.hpp"
#include "granwave/dem/contact.hpp"
#include "granwave/dem/engine.hpp"
#include "engine_probe.hpp"
#include "granwave/dem/measure.hpp"
#include "test_packings.hpp"

using namespace granwave::dem;

namespace {
// t_col / 50 of the textbook disk pair: the preparation's step and the textbook law's default.
constexpr double kDefaultDt = 7.028764201247983e-4;

EngineParams params(DampingMode mode, double dt = kDefaultDt) {
  return engine_params(4000, 0.9, 0.1, 0.5, 0.1, 0.9, 0.5, mode, dt, 0.25, 0.5);
}

Packing empty_box(double width = 50) {
  Packing p;
  p.width = width;
  p.z_bot = -100;
  p.z_top = 100;
  return p;
}

// A jittered block of rows x cols disks (radii 0.5 +- 2.5 %, random velocities) between two
// rows of wall disks at z = 0 and z = height, in a strip of the given width.
Packing walled_gas(int width, double height, int rows, int cols, double spacing, double z0,
                   std::uint64_t seed) {
  Packing p = empty_box(width);
  for (int i = 0; i < width; ++i) {
    add(p, i + 0.5, 0.0, 0, 0, 0.5, kBottomWall);
    add(p, i + 0.5, height, 0, 0, 0.5, kTopWall);
  }
  p.z_bot = 0.0;
  p.z_top = height;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int row = 0; row < rows; ++row)
    for (int col = 0; col < cols; ++col)
      add(p, 0.6 + col * 1.15 + 0.05 * u(rng), z0 + row * spacing, u(rng), u(rng), 0.5 + 0.025 * u(rng));
  return p;
}

// The standing-wave drive of walled_gas(20, ...): one wavelength across the strip, omega 4.
WallMotion gas_drive(double amplitude) {
  WallMotion m;
  m.amplitude = amplitude;
  m.omega = 4.0;
  m.k = 2 * M_PI / 20;
  return m;
}

struct Collision {
  double restitution, duration;
};

// Head-on collision along x; the contact time is interpolated to a fraction of a step from
// the overlap (start), and the overlap or, when clipped, the normal force (end).
Collision collide(DampingMode mode, double speed, bool wall, double r1 = 0.5, double r2 = 0.5,
                  double extra_gap = 0.0, double dt = kDefaultDt) {
  Packing p = empty_box();
  add(p, 10.0, 0.0, wall ? speed : 0.5 * speed, 0.0, r1);
  add(p, 10.0 + r1 + r2 + 0.01 + extra_gap, 0.0, wall ? 0.0 : -0.5 * speed, 0.0, r2, wall ? kBottomWall : kMobile);
  if (wall) p.z_bot = 0.0;
  const auto prm = params(mode, dt);
  Engine e(p, prm);
  // Slots move at neighbour rebuilds: look the two disks up by id each time.
  const double v_before = e.vx()[e.slot(0)] - e.vx()[e.slot(1)];
  const auto& ct = wall ? prm.wall : prm.disk;
  const double m1 = e.mass()[e.slot(0)], m2 = e.mass()[e.slot(1)];
  const double mbar = wall ? m1 : m1 * m2 / (m1 + m2);
  double t_start = -1, t_end = -1, prev_f = 0, prev_t = 0;
  bool in_contact = false;
  for (int s = 0; s < 20000; ++s) {
    e.step();
    const std::size_t a = e.slot(0), b = e.slot(1);
    const double gap = (e.x()[b] - e.x()[a]) - (r1 + r2);
    const double delta = -gap;
    // The damping saw the velocity predicted at the step's end, v_{n+1/2} + (dt/2) a_n, which
    // is the full-step velocity to O(dt^2). With i = 0 on the left, n = (x0 - x1)/r = -x, so
    // v_n = -(v0 - v1).
    const double v0 = e.vx()[a], v1 = e.vx()[b];
    const double vn = -(v0 - v1);
    const double f = ct.kn * delta - ct.eta(mbar) * vn;
    const double ind = mode == DampingMode::clipped ? std::min(delta, f / ct.kn) : delta;
    if (!in_contact && delta > 0) {
      // overlap grows linearly at the start: interpolate its zero
      const double prev_delta = delta - prm.dt * v_before;
      t_start = e.time() - prm.dt * delta / (delta - prev_delta);
      in_contact = true;
    } else if (in_contact && t_end < 0 && ind <= 0) {
      t_end = prev_t + prm.dt * prev_f / (prev_f - ind);
    }
    if (t_end >= 0 && delta < 0) {  // apart: one more step (the second half of a contact-end
      e.step();                        // kick is given with the next step) and the velocities are final
      break;
    }
    prev_f = ind;
    prev_t = e.time();
  }
  return {-(e.vx()[e.slot(0)] - e.vx()[e.slot(1)]) / v_before, t_end - t_start};
}

// One collision per phase of the first contact within a step (16 phases). Plain velocity
// Verlet restitutes with a spread over that phase of +-2e-3 for disk pairs and +-6e-3 for
// wall contacts at the default dt; the contact-event kick takes it below 1e-5 (docs/dem.md).
struct PhaseSweep {
  Collision mean{0, 0};
  double e_min = 1e9, e_max = -1e9;
};
PhaseSweep collide_over_phases(DampingMode mode, double speed, bool wall, double dt) {
  constexpr int kPhases = 16;
  PhaseSweep s;
  for (int k = 0; k < kPhases; ++k) {
    const auto c = collide(mode, speed, wall, 0.5, 0.5, (k + 0.5) / kPhases * speed * dt, dt);
    s.mean.restitution += c.restitution / kPhases;
    s.mean.duration += c.duration / kPhases;
    s.e_min = std::min(s.e_min, c.restitution);
    s.e_max = std::max(s.e_max, c.restitution);
  }
  return s;
}

// The rules every two-disk collision keeps at a step dt, at three speeds: every collision,
// whatever its phase within a step, restitutes alike (spread < 2e-4) and within 1e-3 of e_n;
// the 2D engine reproduces the 1D reference integration (discrete_collision_outcome); and the
// contact lasts its exact (continuous) time to 1 %, or, where `excess` is given, that much
// longer to 0.2 %.
void expect_collision_rules(DampingMode mode, bool wall, double dt, double excess = std::nan("")) {
  const double e_target = wall ? 0.1 : 0.9;
  const double mbar = wall ? 1.0 : 0.5, w0 = std::sqrt(4000 / mbar);
  const auto prm = params(mode, dt);
  const double zeta = (wall ? prm.wall : prm.disk).zeta;
  const double t_exact = collision_outcome(zeta, mode).duration / w0;
  const auto discrete = discrete_collision_outcome(zeta, mode, w0 * prm.dt);
  for (double speed : {0.05, 0.5, 2.0}) {
    const auto sweep = collide_over_phases(mode, speed, wall, prm.dt);
    const auto& c = sweep.mean;
    const std::string at = std::string(wall ? "wall" : "pair") + ", dt " + std::to_string(dt) + ", speed " +
                           std::to_string(speed);
    EXPECT_LT(sweep.e_max - sweep.e_min, 2e-4) << at;
    EXPECT_NEAR(c.restitution, discrete.restitution, 1e-4) << at;
    EXPECT_NEAR(c.duration, discrete.duration / w0, 0.01 * t_exact) << at;
    EXPECT_NEAR(sweep.e_min, e_target, 1e-3) << at;
    EXPECT_NEAR(sweep.e_max, e_target, 1e-3) << at;
    if (std::isnan(excess)) {
      EXPECT_NEAR(c.duration, t_exact, 0.01 * t_exact) << at;
    } else {
      EXPECT_NEAR(c.duration / t_exact - 1.0, excess, 0.002) << at;
    }
  }
}
}  // namespace

TEST(DemContact, DampingCoefficientsOfTheLetter) {
  // docs/physics.md §3: textbook gamma_n = 5.996 / tau for the mean pair (mbar = 1/2), 74.78 / tau
  // for a wall contact (mbar = 1); clipped restitution with textbook damping 0.902 and 0.25;
  // clipped calibration puts the wall gamma_n near 155 / tau.
  const double w_pair = std::sqrt(4000 / 0.5), w_wall = std::sqrt(4000.0);
  EXPECT_NEAR(2 * damping_ratio(0.9, DampingMode::textbook) * w_pair, 5.996, 1e-3);
  EXPECT_NEAR(2 * damping_ratio(0.1, DampingMode::textbook) * w_wall, 74.776, 1e-3);
  EXPECT_NEAR(collision_outcome(damping_ratio(0.9, DampingMode::textbook), DampingMode::clipped).restitution, 0.902, 5e-4);
  EXPECT_NEAR(collision_outcome(damping_ratio(0.1, DampingMode::textbook), DampingMode::clipped).restitution, 0.25, 5e-3);
  EXPECT_NEAR(2 * damping_ratio(0.1, DampingMode::clipped) * w_wall, 155, 3);
  EXPECT_NEAR(collision_outcome(damping_ratio(0.9, DampingMode::textbook), DampingMode::textbook).duration / w_pair,
              0.0351, 5e-5);
  for (double e : {0.1, 0.5, 0.9, 0.99})
    EXPECT_NEAR(collision_outcome(damping_ratio(e, DampingMode::clipped), DampingMode::clipped).restitution, e, 1e-10);
}

class DemCollision : public ::testing::TestWithParam<std::tuple<DampingMode, bool>> {};

TEST_P(DemCollision, RestitutionAndContactTimeAtFiftyStepsPerCollision) {
  // e_n to 1e-3 for every single collision (each phase of the first contact within a step)
  // and the contact time to 1 % of the exact (continuous) values at t_col / 50, for
  // disk pairs and wall contacts in both modes. The heavily damped wall contact (zeta ~
  // 0.6-1.2, about 42 steps) is what needs the damping to see the velocity predicted at the
  // step's end: with the half-step velocity (LAMMPS' velocity Verlet) it lasted ~4 % less and
  // the textbook one restituted 0.0953 (LAMMPS with the shared deck: 0.096).
  const auto [mode, wall] = GetParam();
  expect_collision_rules(mode, wall, kDefaultDt);
}

// The clipped law's driven-run default, t_col/25, and the time-step study's t_col/20
// (bench/results/timestep-fig3-20261224/), under the rules at t_col/50: every
// collision restitutes within 1e-3 of e_n whatever its phase, the 2D engine follows the 1D
// reference integration at that dt, and a disk pair's contact lasts its exact time to 1 %.
// The heavily damped wall contact outlasts its exact time by 1.8 % at t_col/25 and 2.7 % at
// t_col/20 (as the 1D reference does: the integrator's, not the engine's); the textbook law
// misses 1e-3 at t_col/25 for the wall contact and at t_col/20 for the pair (docs/dem.md).
TEST(DemCollision, TheClippedLawAtItsDefaultStepAndAtTwenty) {
  for (const bool wall : {false, true})
    for (const double n : {25.0, 20.0})
      expect_collision_rules(DampingMode::clipped, wall, kDefaultDt * 50.0 / n,
                             wall ? (n == 25.0 ? 0.018 : 0.027) : std::nan(""));
}

INSTANTIATE_TEST_SUITE_P(Modes, DemCollision,
                         ::testing::Combine(::testing::Values(DampingMode::clipped, DampingMode::textbook),
                                            ::testing::Bool()),
                         [](const ::testing::TestParamInfo<std::tuple<DampingMode, bool>>& param_info) {
                           return std::string(std::get<0>(param_info.param) == DampingMode::clipped ? "clipped" : "textbook") +
                                  (std::get<1>(param_info.param) ? "_wall" : "_pair");
                         });

TEST(DemContact, UnequalDisksUseTheirReducedMass) {
  // mbar = 0.4489 instead of 1/2: same zeta, so the same restitution.
  const auto c = collide(DampingMode::clipped, 0.5, false, 0.475, 0.525);
  EXPECT_NEAR(c.restitution, 0.9, 1e-3);
}

TEST(DemContact, SlidingDiskSpinsUpAndRolls) {
  // A disk pressed onto a wall disk so large (R = 200 d) that it is a floor, sliding in +x
  // without spin: friction must spin it clockwise (w < 0) until v_x = -R w (rolling).
  Packing p = empty_box(1000);
  add(p, 500.0, -200.0, 0, 0, 200.0, kBottomWall);
  p.z_bot = -200.0;
  add(p, 500.0, 0.499, 1.0, 0.0, 0.5);
  auto prm = params(DampingMode::clipped);
  prm.skin = 0.25;
  Engine e(p, prm);
  const std::size_t disk = e.size() - 1;
  bool spun_right_way = true;
  for (int s = 0; s < 4000; ++s) {
    e.step();
    e.add_velocity(e.slot(disk), 0.0, -10.0 * prm.dt);  // a steady push onto the floor (10 m g), as gravity would
    spun_right_way = spun_right_way && e.w()[e.slot(disk)] <= 0.0;
  }
  const std::size_t d = e.slot(disk);
  EXPECT_TRUE(spun_right_way);
  EXPECT_LT(e.w()[d], -0.5);
  EXPECT_GT(e.vx()[d], 0.3);
  EXPECT_NEAR(e.vx()[d] + 0.5 * e.w()[d], 0.0, 0.02 * e.vx()[d]);  // rolling: contact point at rest
}

double energy_drift(double dt, std::uint64_t seed = 3) {
  const Packing p = walled_gas(12, 9.0, 6, 10, 1.2, 1.4, seed);
  auto prm = engine_params(4000, 1.0, 0.0, 0.5, 1.0, 0.0, 0.5, DampingMode::clipped, dt, 0.25, 0.5);
  Engine e(p, prm);
  const double t_col = 0.0351;
  const auto steps = static_cast<std::int64_t>(1e4 * t_col / dt);
  const std::int64_t every = 25, samples = steps / every, tenth = samples / 10;
  double first = 0, last = 0, E0 = 0;
  for (std::int64_t k = 0; k < samples; ++k) {
    e.run(every);
    const double E = e.kinetic_energy() + e.elastic_energy();
    if (k == 0) E0 = E;
    if (k < tenth) first += E / static_cast<double>(tenth);
    if (k >= samples - tenth) last += E / static_cast<double>(tenth);
  }
  return std::abs(last - first) / E0;
}

TEST(DemConservation, ElasticFrictionlessGasConservesEnergy) {
  // e_n = 1, mu = 0 everywhere, walls at rest, over 10^4 collision times (~1e5 collisions of
  // this 60-disk gas). Velocity Verlet's energy oscillates by O((omega_0 dt)^2) ~ 1e-3 while
  // contacts are open, so the drift is taken between the mean energies of the first and last
  // tenth of the run. Plain velocity Verlet leaves each collision an O((omega_0 dt)^2) energy
  // error of either sign (the force is not smooth at contact) and the energy random-walks to
  // ~2e-3; the contact-event kick carries the spring's discrete energy across the start and
  // end of each contact, and this gas drifts 3.3e-6 (Validation.DemEnergyDriftOfSixGases).
  EXPECT_LE(energy_drift(kDefaultDt), 1e-4);
}

TEST(DemConservation, IsolatedElasticCollisionsConserveEnergyToRoundOff) {
  // Head-on, any phase of the first contact within a step: the event kick is exact for an
  // isolated linear spring (without it the error is up to 1.4e-4 of the collision's energy).
  for (int k = 0; k < 16; ++k) {
    Packing p = empty_box();
    add(p, 10.0, 0.0, 0.5, 0.0, 0.5);
    add(p, 11.01 + (k + 0.5) / 16 * kDefaultDt, 0.0, -0.5, 0.0, 0.5);
    Engine e(p, engine_params(4000, 1.0, 0.0, 0.5, 1.0, 0.0, 0.5, DampingMode::clipped, kDefaultDt, 0.25, 0.5));
    const double E0 = e.kinetic_energy();
    e.run(400);
    EXPECT_EQ(e.elastic_energy(), 0.0);
    EXPECT_NEAR(e.kinetic_energy() / E0, 1.0, 1e-10) << "phase " << k;
  }
}

TEST(Validation, DemEnergyDriftOfSixGases) {
  // The requirement over six gases rather than one (about 30 s).
  for (std::uint64_t seed = 1; seed <= 6; ++seed) EXPECT_LE(energy_drift(kDefaultDt, seed), 1e-4) << "seed " << seed;
}

TEST(DemConservation, MomentumOfAnIsolatedGas) {
  Packing p = empty_box(10);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int row = 0; row < 6; ++row)
    for (int col = 0; col < 8; ++col)
      add(p, 0.6 + col * 1.2 + 0.05 * u(rng), row * 1.2, u(rng), u(rng), 0.5 + 0.025 * u(rng), kMobile, u(rng));
  Engine e(p, params(DampingMode::clipped));
  const double P0 = e.momentum_x();
  e.run(20000);
  EXPECT_NEAR(e.momentum_x(), P0, 1e-12 * (1 + std::abs(P0)) * 48);
}

TEST(DemNeighbours, TheListHoldsEveryTouchingPairAtEveryStep) {
  // Brute force at every step of a strongly driven gas (the wall moves 0.5 d, disks fly at
  // ~1 d/tau, the list is rebuilt when a disk moved more than skin/2): every touching pair is
  // in the pair list, at the preparation's default skin (0.25 d) and the driven run's (0.5 d).
  for (const double skin : {granwave::PreparationOptions{}.skin_d, granwave::DemOptions{}.skin_d}) {
    SCOPED_TRACE("skin " + std::to_string(skin));
    const Packing p = walled_gas(20, 12.0, 9, 17, 1.15, 1.3, 5);
    const WallMotion m = gas_drive(0.5);
    auto prm = params(DampingMode::clipped);
    prm.skin = skin;
    Engine e(p, prm, 2);
    e.set_wall_motion(m);
    std::size_t touching = 0;
    for (int s = 0; s < 3000; ++s) {
      e.step();
      std::vector<std::pair<std::uint32_t, std::uint32_t>> listed;
      for (std::size_t q = 0; q < e.pair_i().size(); ++q) listed.emplace_back(e.pair_i()[q], e.pair_j()[q]);
      std::sort(listed.begin(), listed.end());
      for (std::uint32_t i = 0; i < e.size(); ++i)
        for (std::uint32_t j = i + 1; j < e.size(); ++j) {
          if (e.species()[i] != kMobile && e.species()[j] != kMobile) continue;
          const double dx = min_image(e.x()[i] - e.x()[j], e.width()), dz = e.z()[i] - e.z()[j];
          const double rs = e.radius()[i] + e.radius()[j];
          if (dx * dx + dz * dz >= rs * rs) continue;
          ++touching;
          ASSERT_TRUE(std::binary_search(listed.begin(), listed.end(), std::pair{i, j}))
              << "touching pair of slots " << i << ", " << j << " missing at step " << s + 1;
        }
    }
    EXPECT_GT(touching, 3000u);
    EXPECT_GT(e.profile().rebuilds, 5);
  }
}

// The 40-disk walled gas of the determinism tests (seed `seed`), driven at 0.3 d, clipped
// damping, on `threads` threads.
static Engine driven_gas(std::uint64_t seed, int threads) {
  Engine e(walled_gas(40, 24.0, 18, 34, 1.15, 1.3, seed), params(DampingMode::clipped), threads);
  e.set_wall_motion(gas_drive(0.3));
  return e;
}

// Two engines' states (positions, velocities, spins, in particle order) equal bit for bit.
static ::testing::AssertionResult same_state(const Engine& a, const Engine& b) {
  const Packing pa = a.packing(), pb = b.packing();
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (pa.x[i] != pb.x[i] || pa.z[i] != pb.z[i] || pa.vx[i] != pb.vx[i] || pa.vz[i] != pb.vz[i] || pa.w[i] != pb.w[i])
      return ::testing::AssertionFailure() << "particle " << i << " differs";
  return ::testing::AssertionSuccess();
}

// Two engines' contact sums (all five per-disk arrays) equal bit for bit.
static ::testing::AssertionResult same_contact_sums(const Engine::ContactSums& a, const Engine::ContactSums& b) {
  const std::pair<const char*, const std::vector<double> Engine::ContactSums::*> fields[] = {
      {"e", &Engine::ContactSums::e}, {"f", &Engine::ContactSums::f}, {"sxx", &Engine::ContactSums::sxx},
      {"sxz", &Engine::ContactSums::sxz}, {"szz", &Engine::ContactSums::szz}};
  for (const auto& [name, v] : fields) {
    const std::vector<double> &va = a.*v, &vb = b.*v;
    if (va.size() != vb.size()) return ::testing::AssertionFailure() << name << ": sizes differ";
    for (std::size_t i = 0; i < va.size(); ++i)
      if (va[i] != vb[i]) return ::testing::AssertionFailure() << name << " of slot " << i << ": " << va[i] << " vs " << vb[i];
  }
  return ::testing::AssertionSuccess();
}

// The force evaluation splits pairs and disks over threads by shares that follow the threads'
// measured speeds: forced to lopsided and changing splits (one thread with nothing, too), two
// threads still give the one-thread state bit for bit.
TEST(DemDeterminism, AnySplitOfTheForceWorkGivesTheSameState) {
  Engine a = driven_gas(11, 1), b = driven_gas(11, 2);
  const std::vector<std::vector<double>> splits{{0.9, 0.1}, {0.1, 0.9}, {1.0, 0.0}, {0.37, 0.63}};
  for (std::size_t k = 0; k < 8; ++k) {
    b.set_thread_shares(splits[k % splits.size()], splits[(k + 1) % splits.size()]);
    a.run(400);
    b.run(400);
  }
  EXPECT_GT(b.profile().contact_events, 0);
  EXPECT_GT(b.profile().rebuilds, 3);
  ASSERT_TRUE(same_state(a, b));
}

// An engine asked for two threads that gets a team of one (here: called from inside a parallel
// region with nesting off; OMP_THREAD_LIMIT does the same) still covers every pair and disk.
TEST(DemDeterminism, ASmallerTeamThanAskedGivesTheSameState) {
  Engine a = driven_gas(13, 1), b = driven_gas(13, 2);
  a.run(1500);
  b.run(500);  // two threads, shares balanced to them
  const int levels = omp_get_max_active_levels();
  omp_set_max_active_levels(1);
#pragma omp parallel num_threads(2)
#pragma omp single
  b.run(1000);  // its regions get one thread each
  omp_set_max_active_levels(levels);
  EXPECT_GT(b.profile().rebuilds, 2);
  ASSERT_TRUE(same_state(a, b));
}

// Steps that leave out the full-step velocities and forces (Output::dynamics; run() does all
// but its last so) change nothing else: after a full step the whole checkpoint state (forces and
// rebuild positions too) equals that of an engine that wrote them at every step, across
// rebuilds made while they were stale. In between, reading them is refused.
TEST(DemDeterminism, StepsWithoutTheFullStepStateChangeNothing) {
  Engine a = driven_gas(17, 1), b = driven_gas(17, 2);
  for (int s = 0; s < 3000; ++s) a.step();
  b.run(1000);
  for (int s = 0; s < 1999; ++s) b.step(s % 7 == 3 && s < 1990 ? Engine::Output::state : Engine::Output::dynamics);
  EXPECT_FALSE(b.full_state());
  EXPECT_THROW((void)b.state(), std::logic_error);
  EXPECT_THROW((void)b.kinetic_energy(), std::logic_error);
  EXPECT_THROW(b.add_velocity(0, 1.0, 0.0), std::logic_error);
  FieldSampler sampler(4, 4, b.width(), b.z_bot(), b.z_top());
  EXPECT_THROW(sampler.sample(b), std::logic_error);
  b.step();
  ASSERT_TRUE(b.full_state());
  EXPECT_GT(b.profile().rebuilds, 5);
  const DynamicState sa = a.state(), sb = b.state();
  EXPECT_EQ(sa.x, sb.x);
  EXPECT_EQ(sa.z, sb.z);
  EXPECT_EQ(sa.vx, sb.vx);
  EXPECT_EQ(sa.vz, sb.vz);
  EXPECT_EQ(sa.w, sb.w);
  EXPECT_EQ(sa.fx, sb.fx);
  EXPECT_EQ(sa.fz, sb.fz);
  EXPECT_EQ(sa.tq, sb.tq);
  EXPECT_EQ(sa.xb, sb.xb);
  EXPECT_EQ(sa.zb, sb.zb);
}

// One-thread engines run side by side from an outer OpenMP region (a study of several cases
// at once), each with its field sampler: each gives the state and fields it gives alone. (A
// one-thread engine runs its parallel sections directly on the calling thread, whose number
// in the outer team is not its own.)
TEST(DemDeterminism, OneThreadEnginesSideBySideInAnOuterRegionGiveTheirOwnResults) {
  auto run = [](Engine& e, std::vector<std::vector<double>>& frames) {
    FieldSampler sampler(8, 6, e.width(), e.z_bot(), e.z_top());
    for (int s = 1; s <= 1200; ++s) {
      e.step(s % 4 == 0 ? Engine::Output::contacts : (s == 1200 ? Engine::Output::state : Engine::Output::dynamics));
      if (s % 4 == 0) sampler.sample(e);
    }
    sampler.finish_window(frames);
  };
  Engine ref = driven_gas(31, 1);
  std::vector<std::vector<double>> ref_frames;
  run(ref, ref_frames);
  ASSERT_GT(ref.profile().rebuilds, 2);
  std::vector<Packing> packings(2);
  std::vector<std::vector<std::vector<double>>> frames(2);
#pragma omp parallel num_threads(2)
  {
    Engine e = driven_gas(31, 1);
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    run(e, frames[t]);
    packings[t] = e.packing();
  }
  const Packing pr = ref.packing();
  for (std::size_t t = 0; t < 2; ++t) {
    EXPECT_EQ(packings[t].x, pr.x) << "engine of outer thread " << t;
    EXPECT_EQ(packings[t].vz, pr.vz) << "engine of outer thread " << t;
    EXPECT_EQ(frames[t], ref_frames) << "engine of outer thread " << t;
  }
}

// The field sampler's window means against their definition (measure.hpp, docs/physics.md §5),
// computed here from the pairs and disks alone: per sample and cell, the means over the
// cell's mobile disks of e_i = sum_j k_n delta_ij^2 / 4, the kinetic energy and |F| sums, the
// variance of e_i, and (1/A_cell) sum_i sum_j r_ij (x) F_ij / 2; per window, the mean over the
// samples in which the cell held a disk. One and two threads alike; cells of ~35 disks (the
// variance) and of about one (cells empty in some samples).
TEST(DemSampler, WindowMeansAreTheirDefinitionFromThePairsAndDisks) {
  for (const auto& [nx, nz] : {std::pair<std::size_t, std::size_t>{5, 4}, {40, 24}})
  for (const int threads : {1, 2}) {
    Engine e = driven_gas(37, threads);
    e.run(300);
    const std::size_t cells = nx * nz;
    const double z_lo = e.z_bot() + 0.5, z_hi = e.z_top() - 0.5, W = e.width();
    const double dnx = static_cast<double>(nx), dnz = static_cast<double>(nz);
    const double area = W / dnx * (z_hi - z_lo) / dnz;
    FieldSampler sampler(nx, nz, W, z_lo, z_hi);
    std::vector<std::vector<double>> want(7, std::vector<double>(cells, 0.0));
    std::vector<double> occupied(cells, 0.0);
    std::size_t touching = 0, partly_empty = 0;
    for (int s = 1; s <= 160; ++s) {
      if (s % 4 != 0) {
        e.step(Engine::Output::dynamics);
        continue;
      }
      e.step(Engine::Output::contacts);
      sampler.sample(e);
      // Per disk, from the pairs: e from the overlap, |F| and the stress moment from the
      // step's force record (r_ij = r_i - r_j, F_ij the force on i: the pair's record is the
      // force on its first disk; zero for a pair apart).
      std::vector<double> ed(e.size(), 0.0), fd(e.size(), 0.0), xx(e.size(), 0.0), xz(e.size(), 0.0), zz(e.size(), 0.0);
      for (std::size_t q = 0; q < e.pair_i().size(); ++q) {
        const std::uint32_t i = e.pair_i()[q], j = e.pair_j()[q];
        const double d = std::max(0.0, e.overlap(q));
        touching += d > 0;
        const double rx = min_image(e.x()[i] - e.x()[j], W);
        const double rz = e.z()[i] - e.z()[j], fx = e.pair_forces()[q].fx, fz = e.pair_forces()[q].fz;
        for (const std::uint32_t a : {i, j}) {  // r_ji (x) F_ji = r_ij (x) F_ij
          ed[a] += 0.25 * e.params().disk.kn * d * d;
          fd[a] += std::hypot(fx, fz);
          xx[a] += 0.5 * rx * fx;
          xz[a] += 0.25 * (rx * fz + rz * fx);
          zz[a] += 0.5 * rz * fz;
        }
      }
      std::vector<std::vector<double>> sum(8, std::vector<double>(cells, 0.0));
      for (std::size_t i = 0; i < e.size(); ++i) {
        if (e.species()[i] != kMobile) continue;
        const double sx = dnx / W, sz = dnz / (z_hi - z_lo);
        const auto cx = static_cast<std::size_t>(std::clamp(std::floor(e.x()[i] * sx), 0.0, dnx - 1.0));
        const auto cz = static_cast<std::size_t>(std::clamp(std::floor((e.z()[i] - z_lo) * sz), 0.0, dnz - 1.0));
        const std::size_t c = cz * nx + cx;
        const double m = e.mass()[i], r = e.radius()[i];
        const double kin = 0.5 * m * (e.vx()[i] * e.vx()[i] + e.vz()[i] * e.vz()[i]) + 0.5 * (0.5 * m * r * r) * e.w()[i] * e.w()[i];
        const double v[8] = {1, ed[i], ed[i] * ed[i], kin, fd[i], xx[i], xz[i], zz[i]};
        for (int k = 0; k < 8; ++k) sum[k][c] += v[k];
      }
      for (std::size_t c = 0; c < cells; ++c) {
        const double count = sum[0][c];
        if (count == 0) {
          ++partly_empty;
          continue;
        }
        const double me = sum[1][c] / count;
        const double v[7] = {me, sum[2][c] / count - me * me, sum[3][c] / count, sum[4][c] / count,
                             sum[5][c] / area, sum[6][c] / area, sum[7][c] / area};
        for (int k = 0; k < 7; ++k) want[k][c] += v[k];
        occupied[c] += 1;
      }
    }
    ASSERT_EQ(sampler.samples(), 40u);
    std::vector<std::vector<double>> frames;
    sampler.finish_window(frames);
    ASSERT_EQ(frames.size(), 7u);
    EXPECT_GT(touching, 40u * 40u);
    for (std::size_t k = 0; k < 7; ++k)
      for (std::size_t c = 0; c < cells; ++c) {
        const double w = occupied[c] > 0 ? want[k][c] / occupied[c] : 0.0;
        EXPECT_NEAR(frames[k][c], w, 1e-12 * (std::abs(w) + 1e-3)) << FieldSampler::specs()[k].name << " cell " << c
                                                                   << " of " << nx << " x " << nz << ", "
                                                                   << threads << " thread(s)";
      }
    if (nx == 5) {  // the variance of many disks' e_i is not zero
      EXPECT_GT(*std::min_element(frames[1].begin(), frames[1].end()), 0.0);
    } else {  // some cells empty in some samples: the mean over occupied samples is exercised
      EXPECT_GT(partly_empty, 0u);
      EXPECT_GT(std::count_if(occupied.begin(), occupied.end(), [](double o) { return o > 0 && o < 40; }), 10);
    }
    EXPECT_GT(*std::max_element(frames[0].begin(), frames[0].end()), 0.0);  // disks touch
    EXPECT_GT(*std::max_element(frames[6].begin(), frames[6].end()), 0.0);
    sampler.finish_window(frames);  // a window with no sample: zeros
    EXPECT_EQ(*std::max_element(frames[0].begin(), frames[0].end()), 0.0);
  }
}

// The sampler splits its rows of cells over the threads as the engine splits the disks (by
// the threads' measured speeds): forced to lopsided and changing splits, a thread with no rows
// among them, two threads still give the one-thread window means bit for bit.
TEST(DemSampler, AnySplitOfTheRowsGivesTheSameWindowMeans) {
  Engine a = driven_gas(41, 1), b = driven_gas(41, 2);
  a.run(300);
  b.run(300);
  const double z_lo = a.z_bot() + 0.5, z_hi = a.z_top() - 0.5;
  FieldSampler sa(12, 10, a.width(), z_lo, z_hi), sb(12, 10, b.width(), z_lo, z_hi);
  const std::vector<std::vector<double>> splits{{1.0, 0.0}, {0.0, 1.0}, {0.9, 0.1}, {0.23, 0.77}};
  std::vector<std::vector<double>> fa, fb;
  for (int window = 0; window < 2; ++window) {
    for (int s = 1; s <= 64; ++s) {
      const bool sample = s % 4 == 0;
      a.step(sample ? Engine::Output::contacts : Engine::Output::dynamics);
      b.step(sample ? Engine::Output::contacts : Engine::Output::dynamics);
      if (!sample) continue;
      const std::vector<double>& split = splits[static_cast<std::size_t>(s / 4) % splits.size()];
      b.set_thread_shares(split, split);
      std::size_t r0 = 0, r1 = 0;
      b.thread_range(true, 10, 1, 2, r0, r1);
      EXPECT_EQ(r1 - r0, static_cast<std::size_t>(std::llround(10 * split[1])));  // the split is the rows'
      sa.sample(a);
      sb.sample(b);
    }
    sa.finish_window(fa);
    sb.finish_window(fb);
    ASSERT_EQ(fa.size(), fb.size());
    for (std::size_t k = 0; k < fa.size(); ++k)
      for (std::size_t c = 0; c < fa[k].size(); ++c)
        ASSERT_EQ(fa[k][c], fb[k][c]) << FieldSampler::specs()[k].name << " cell " << c << ", window " << window;
  }
  EXPECT_GT(*std::max_element(fa[0].begin(), fa[0].end()), 0.0);  // disks touch
}

// The binning passes over the blocks of slots that hold none of a thread's cells, judged by
// each block's least and largest cell: on one column of cells (a cell per row, so that a
// block's least or largest cell is often a thread's first or last) and on three, with the
// threads' cut at every row in turn, each window's means are the one-thread ones bit for bit.
TEST(DemSampler, EveryCutOfTheRowsBinsTheSameDisks) {
  Engine a = driven_gas(43, 1), b = driven_gas(43, 2);
  a.run(200);
  b.run(200);
  const double z_lo = a.z_bot() + 0.5, z_hi = a.z_top() - 0.5;
  constexpr std::size_t kRows = 24;
  for (const std::size_t nx : {1, 3}) {
    FieldSampler sa(nx, kRows, a.width(), z_lo, z_hi), sb(nx, kRows, b.width(), z_lo, z_hi);
    for (std::size_t cut = 0; cut <= kRows; ++cut) {
      const double s0 = static_cast<double>(cut) / kRows;
      b.set_thread_shares({s0, 1 - s0}, {s0, 1 - s0});
      a.step(Engine::Output::contacts);
      b.step(Engine::Output::contacts);
      b.set_thread_shares({s0, 1 - s0}, {s0, 1 - s0});  // (the step moved them)
      std::size_t r0 = 0, r1 = 0;
      b.thread_range(true, kRows, 0, 2, r0, r1);
      ASSERT_EQ(r1, cut);
      sa.sample(a);
      sb.sample(b);
      std::vector<std::vector<double>> fa, fb;
      sa.finish_window(fa);
      sb.finish_window(fb);
      for (std::size_t k = 0; k < fa.size(); ++k)
        for (std::size_t c = 0; c < fa[k].size(); ++c)
          ASSERT_EQ(fa[k][c], fb[k][c]) << FieldSampler::specs()[k].name << " cell " << c << ", " << nx
                                        << " columns, cut after row " << cut;
      EXPECT_GT(*std::max_element(fa[2].begin(), fa[2].end()), 0.0);  // disks move
    }
  }
}

// The contact sums made within the force evaluation (Output::contacts: shares from the
// kernel's block geometry, recomputed for pairs given the contact-event kick, summed by the
// force sums) equal those computed afterwards from the stored forces, bit for bit, at every
// step of a driven gas with contact events; one and two threads alike.
TEST(DemContactSums, MadeInTheForceEvaluationOrAfterwardsTheyAreTheSame) {
  Engine a = driven_gas(19, 2), b = driven_gas(19, 1);
  a.run(500);
  b.run(500);
  const std::int64_t events0 = a.profile().contact_events;
  std::size_t touching = 0;
  for (int s = 0; s < 600; ++s) {
    a.step(Engine::Output::contacts);
    b.step(Engine::Output::state);
    const Engine::ContactSums &ca = a.contact_sums(), &cb = b.contact_sums();
    ASSERT_TRUE(same_contact_sums(ca, cb)) << "step " << s;
    for (const double e : ca.e) touching += e > 0;
  }
  EXPECT_GT(a.profile().contact_events - events0, 20);
  EXPECT_GT(touching, 600u * 100u);
  // And they are what their definition gives, pair by pair, at the last step.
  const Engine::ContactSums& cs = a.contact_sums();
  std::vector<double> e(a.size(), 0.0), f(a.size(), 0.0);
  for (std::size_t q = 0; q < a.pair_i().size(); ++q) {
    const double d = a.overlap(q);
    const double fm = std::hypot(a.pair_forces()[q].fx, a.pair_forces()[q].fz);
    for (const std::uint32_t i : {a.pair_i()[q], a.pair_j()[q]}) {
      e[i] += 0.25 * a.params().disk.kn * d * d;
      f[i] += fm;
    }
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(cs.e[i], e[i], 1e-12 * (1 + e[i]));
    EXPECT_NEAR(cs.f[i], f[i], 1e-12 * (1 + f[i]));
  }
}

// A sampling step that leaves out the full-step velocities and forces (Output::sample: the
// force sums write each disk's kinetic energy instead) gives the contact sums, kinetic
// energies and window means of one that writes them (Output::contacts), bit for bit, and the
// kinetic energies are m v^2 / 2 + I w^2 / 2 of that twin's full-step velocities; on one
// thread (the ring's contact sums too) and on two. Reading the full-step state after it is
// refused, as after Output::dynamics; the dynamics are the same.
TEST(DemContactSums, ASampleWithoutTheFullStepStateReadsTheSame) {
  for (const int threads : {1, 2})
    for (const double ring_bytes : {1e300, 0.0}) {
      if (threads == 2 && ring_bytes == 0.0) continue;  // the ring is one thread's
      EngineParams ep = params(DampingMode::clipped);
      ep.contact_ring_bytes = ring_bytes;
      Engine a(walled_gas(40, 24.0, 18, 34, 1.15, 1.3, 43), ep, threads);
      Engine b(walled_gas(40, 24.0, 18, 34, 1.15, 1.3, 43), ep, threads);
      for (Engine* e : {&a, &b}) {
        e->set_wall_motion(gas_drive(0.3));
        e->run(300);
      }
      ASSERT_EQ(EngineProbe::contact_ring(a) > 0, ring_bytes == 0.0);
      const double z_lo = a.z_bot() + 0.5, z_hi = a.z_top() - 0.5;
      FieldSampler sa(6, 5, a.width(), z_lo, z_hi), sb(6, 5, b.width(), z_lo, z_hi);
      const std::int64_t rebuilds0 = a.profile().rebuilds, events0 = a.profile().contact_events;
      double moving = 0;
      for (int s = 1; s <= 400; ++s) {
        if (s % 4 != 0) {
          a.step(Engine::Output::dynamics);
          b.step(Engine::Output::dynamics);
          continue;
        }
        a.step(Engine::Output::sample);
        b.step(Engine::Output::contacts);
        ASSERT_FALSE(a.full_state());
        ASSERT_TRUE(same_contact_sums(a.contact_sums(), b.contact_sums())) << "step " << s;
        const std::vector<double>&ka = a.kinetic_energies(), &kb = b.kinetic_energies();
        ASSERT_EQ(ka.size(), b.size());
        for (std::size_t i = 0; i < b.size(); ++i) {
          const double want = 0.5 * b.mass()[i] * (b.vx()[i] * b.vx()[i] + b.vz()[i] * b.vz()[i]) +
                              0.25 * b.mass()[i] * b.radius()[i] * b.radius()[i] * b.w()[i] * b.w()[i];
          ASSERT_EQ(ka[i], want) << "slot " << i << ", step " << s << ", " << threads << " thread(s)";
          ASSERT_EQ(kb[i], want) << "slot " << i << ", step " << s;
          if (b.species()[i] == kMobile) moving += want;
        }
        sa.sample(a);
        sb.sample(b);
      }
      EXPECT_THROW((void)a.state(), std::logic_error);
      EXPECT_THROW((void)a.kinetic_energy(), std::logic_error);
      a.step(Engine::Output::dynamics);
      EXPECT_THROW((void)a.kinetic_energies(), std::logic_error);
      EXPECT_THROW(sa.sample(a), std::logic_error);
      b.step(Engine::Output::dynamics);
      std::vector<std::vector<double>> fa, fb;
      sa.finish_window(fa);
      sb.finish_window(fb);
      EXPECT_EQ(fa, fb);
      EXPECT_GT(moving, 0.0);
      EXPECT_GT(a.profile().rebuilds - rebuilds0, 2);
      EXPECT_GT(a.profile().contact_events - events0, 5);
      a.step();
      b.step();
      EXPECT_TRUE(same_state(a, b));
    }
}

// A particle snapshot is VTK XML PolyData with its arrays appended raw: read back as the format
// defines it (each DataArray's type, components and offset in the header; at offset + the
// appended section's start a UInt64 byte count, then the values), it holds the engine's
// positions, velocities, forces, spins, radii, ids, species and per-disk sums exactly, in slot
// order, one vertex per disk, and its time as field data.
TEST(DemSnapshot, VtpHoldsTheStateExactly) {
  Engine e = driven_gas(47, 2);
  e.run(300);
  e.step(Engine::Output::contacts);
  const auto file = std::filesystem::temp_directory_path() / "granwave_test_snapshot.vtp";
  write_snapshot_vtp(file.string(), e);
  std::ifstream in(file, std::ios::binary);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(file);
  const std::size_t start = data.find("<AppendedData encoding=\"raw\">\n_");
  ASSERT_NE(start, std::string::npos);
  const std::string head = data.substr(0, start);
  const std::size_t base = start + std::string("<AppendedData encoding=\"raw\">\n_").size();
  EXPECT_NE(head.find("byte_order=\"LittleEndian\" header_type=\"UInt64\""), std::string::npos);
  const std::string n = std::to_string(e.size());
  EXPECT_NE(head.find("NumberOfPoints=\"" + n + "\" NumberOfVerts=\"" + n + "\""), std::string::npos);
  auto attr = [](const std::string& tag, const std::string& key) {
    const std::size_t p = tag.find(key + "=\"");
    if (p == std::string::npos) return std::string();
    const std::size_t q = p + key.size() + 2;
    return tag.substr(q, tag.find('"', q) - q);
  };
  // name -> values (as doubles) and components
  std::map<std::string, std::pair<std::vector<double>, int>> arrays;
  for (std::size_t p = head.find("<DataArray "); p != std::string::npos; p = head.find("<DataArray ", p + 1)) {
    const std::string tag = head.substr(p, head.find("/>", p) - p);
    const std::string type = attr(tag, "type"), name = attr(tag, "Name");
    const int comps = std::stoi(attr(tag, "NumberOfComponents"));
    const std::size_t at = base + std::stoull(attr(tag, "offset"));
    std::uint64_t bytes = 0;
    ASSERT_LE(at + 8, data.size()) << name;
    std::memcpy(&bytes, data.data() + at, 8);
    const std::size_t size = type == "Int32" ? 4 : 8;
    ASSERT_EQ(bytes % size, 0u) << name;
    ASSERT_LE(at + 8 + bytes, data.size()) << name;
    std::vector<double> v(bytes / size);
    for (std::size_t k = 0; k < v.size(); ++k) {
      const char* src = data.data() + at + 8 + k * size;
      if (type == "Float64") {
        std::memcpy(&v[k], src, 8);
      } else if (type == "Int64") {
        std::int64_t i = 0;
        std::memcpy(&i, src, 8);
        v[k] = static_cast<double>(i);
      } else {
        ASSERT_EQ(type, "Int32") << name;
        std::int32_t i = 0;
        std::memcpy(&i, src, 4);
        v[k] = static_cast<double>(i);
      }
    }
    arrays[name] = {v, comps};
  }
  ASSERT_EQ(arrays.size(), 14u);  // TimeValue, 10 point arrays, Points, connectivity, offsets
  ASSERT_EQ(arrays["TimeValue"].first.size(), 1u);
  EXPECT_EQ(arrays["TimeValue"].first[0], e.time());
  const Engine::ContactSums& cs = e.contact_sums();
  const std::vector<double>& ke = e.kinetic_energies();
  const auto& pts = arrays["Points"].first;
  const auto& vel = arrays["velocity"].first;
  const auto& force = arrays["force"].first;
  ASSERT_EQ(arrays["Points"].second, 3);
  ASSERT_EQ(pts.size(), 3 * e.size());
  ASSERT_EQ(vel.size(), 3 * e.size());
  ASSERT_EQ(force.size(), 3 * e.size());
  double touching = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_EQ(pts[3 * i], e.x()[i]) << i;
    ASSERT_EQ(pts[3 * i + 1], e.z()[i]) << i;
    ASSERT_EQ(pts[3 * i + 2], 0.0) << i;
    ASSERT_EQ(vel[3 * i], e.vx()[i]) << i;
    ASSERT_EQ(vel[3 * i + 1], e.vz()[i]) << i;
    ASSERT_EQ(force[3 * i], e.fx()[i]) << i;
    ASSERT_EQ(force[3 * i + 1], e.fz()[i]) << i;
    ASSERT_EQ(arrays["spin"].first[i], e.w()[i]) << i;
    ASSERT_EQ(arrays["radius"].first[i], e.radius()[i]) << i;
    ASSERT_EQ(arrays["id"].first[i], static_cast<double>(e.id()[i])) << i;
    ASSERT_EQ(arrays["species"].first[i], static_cast<double>(e.species()[i])) << i;
    ASSERT_EQ(arrays["contact_force_sum"].first[i], cs.f[i]) << i;
    ASSERT_EQ(arrays["elastic_energy"].first[i], cs.e[i]) << i;
    ASSERT_EQ(arrays["kinetic_energy"].first[i], ke[i]) << i;
    ASSERT_EQ(arrays["connectivity"].first[i], static_cast<double>(i)) << i;
    ASSERT_EQ(arrays["offsets"].first[i], static_cast<double>(i + 1)) << i;
    touching += cs.f[i];
  }
  EXPECT_GT(touching, 0.0);
  EXPECT_EQ(arrays["force_over_mean"].first.size(), e.size());
}

TEST(DemSums, EveryDiskSumsAllItsPairsPastTheTable) {
  // A disk of radius 2.5 pressed by a ring of sixteen small ones: its sixteen pairs exceed the
  // sums' table (Engine::kTableSide per side), so the rest come from the pair lists. Each
  // disk's force and contact sums are those of all its pairs.
  Packing p = empty_box(20);
  add(p, 10, 0, 0, 0, 2.5);
  for (int k = 0; k < 16; ++k) {
    const double a = 2 * M_PI * k / 16;
    add(p, 10 + 2.98 * std::cos(a), 2.98 * std::sin(a), 0.1 * std::sin(a), 0, 0.5);
  }
  // Both ways of making the contact sums on one thread: a pass of their own, and within the
  // force kernel from the ring of shares (EngineParams::contact_ring_bytes 0: always).
  for (const double ring_bytes : {1e300, 0.0}) {
  EngineParams ep = params(DampingMode::clipped);
  ep.contact_ring_bytes = ring_bytes;
  Engine e(p, ep, 1);
  ASSERT_EQ(EngineProbe::contact_ring(e) > 0, ring_bytes == 0.0);
  std::size_t overflowing = 0;
  for (const std::uint8_t o : EngineProbe::sum_overflow(e)) overflowing += o;
  ASSERT_GE(overflowing, 1u);
  for (int s = 0; s < 20; ++s) {
    e.step(Engine::Output::contacts);
    std::vector<double> fx(e.size(), 0.0), fz(e.size(), 0.0), tq(e.size(), 0.0), en(e.size(), 0.0);
    for (std::size_t q = 0; q < e.pair_i().size(); ++q) {
      const std::uint32_t i = e.pair_i()[q], j = e.pair_j()[q];
      fx[i] += e.pair_forces()[q].fx;
      fz[i] += e.pair_forces()[q].fz;
      tq[i] += e.pair_forces()[q].ti;
      fx[j] -= e.pair_forces()[q].fx;
      fz[j] -= e.pair_forces()[q].fz;
      tq[j] += e.pair_forces()[q].tj;
      const double d = e.overlap(q);
      en[i] += 0.25 * e.params().disk.kn * d * d;
      en[j] += 0.25 * e.params().disk.kn * d * d;
    }
    const Engine::ContactSums& cs = e.contact_sums();
    for (std::size_t i = 0; i < e.size(); ++i) {
      const double scale = 1e-12 * (1 + std::abs(fx[i]) + std::abs(fz[i]));
      ASSERT_NEAR(e.fx()[i], fx[i], scale) << "slot " << i << ", step " << s;
      ASSERT_NEAR(e.fz()[i], fz[i], scale) << "slot " << i << ", step " << s;
      ASSERT_NEAR(e.tq()[i], tq[i], 1e-12 * (1 + std::abs(tq[i]))) << "slot " << i << ", step " << s;
      ASSERT_NEAR(cs.e[i], en[i], 1e-12 * (1 + en[i])) << "slot " << i << ", step " << s;
    }
  }
  // Still all sixteen in contact with the big disk at the end (the sums above were not of
  // zero records).
  std::size_t pressing = 0;
  for (std::size_t q = 0; q < e.pair_i().size(); ++q)
    pressing += (e.radius()[e.pair_i()[q]] > 1 || e.radius()[e.pair_j()[q]] > 1) && e.overlap(q) > 0;
  EXPECT_EQ(pressing, 16u);
  }
}

// On one thread with a long list the sampling steps' contact sums are made within the force
// kernel, from a ring of the last pairs' shares (Engine::contact_ring): forced here on the
// driven gas, with a ring shorter than the list (so it wraps) and contact events (whose kicks
// rewrite shares in it), they are bit for bit those of the separate pass.
TEST(DemContactSums, MadeWithinTheKernelThroughARingTheyAreTheSame) {
  EngineParams ring = params(DampingMode::clipped);
  ring.contact_ring_bytes = 0;
  Engine a(walled_gas(40, 48.0, 36, 34, 1.15, 1.3, 23), ring, 1);
  Engine b(walled_gas(40, 48.0, 36, 34, 1.15, 1.3, 23), params(DampingMode::clipped), 1);
  for (Engine* e : {&a, &b}) {
    e->set_wall_motion(gas_drive(0.3));
    e->run(500);
  }
  ASSERT_EQ(EngineProbe::contact_ring(b), 0u);
  const std::int64_t events0 = a.profile().contact_events, rebuilds0 = a.profile().rebuilds;
  std::size_t wrapped = 0;
  for (int s = 0; s < 600; ++s) {
    a.step(Engine::Output::contacts);
    b.step(Engine::Output::contacts);
    ASSERT_GT(EngineProbe::contact_ring(a), 0u);
    wrapped += EngineProbe::contact_ring(a) < a.pair_i().size();
    const Engine::ContactSums &ca = a.contact_sums(), &cb = b.contact_sums();
    ASSERT_TRUE(same_contact_sums(ca, cb)) << "step " << s;
  }
  EXPECT_EQ(wrapped, 600u) << "ring " << EngineProbe::contact_ring(a) << ", pairs " << a.pair_i().size();
  EXPECT_GT(a.profile().contact_events - events0, 20);
  EXPECT_GT(a.profile().rebuilds - rebuilds0, 2);
  EXPECT_TRUE(same_state(a, b));
}

TEST(DemDeterminism, OneAndTwoThreadsGiveBitwiseIdenticalStates) {
  const Packing p = walled_gas(20, 12.0, 9, 17, 1.15, 1.3, 5);
  const WallMotion m = gas_drive(0.3);
  Engine a(p, params(DampingMode::clipped), 1), b(p, params(DampingMode::clipped), 2);
  a.set_wall_motion(m);
  b.set_wall_motion(m);
  a.run(5000);
  b.run(5000);
  ASSERT_TRUE(same_state(a, b));
}
