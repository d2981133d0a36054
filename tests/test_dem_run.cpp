// DEM preparation, packing files, the driven run and its guards.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <limits>

#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/dem/packing_io.hpp"
#include "granwave/dem/run.hpp"
#include "granwave/fit/analyse.hpp"
#include "test_packings.hpp"

using namespace granwave;
using namespace granwave::dem;
namespace fs = std::filesystem;

namespace {
Case small_case(double speed = 0.5, Relaxation relaxation = Relaxation::dynamics) {
  Case c = parse_case(
      "[system]\nparticles = 300\nwidth_d = 20\nseed = 3\n[drive]\nwavelength_d = 20\nperiods = 3\n"
      "discard_periods = 1\n[sampling]\nnx = 8\nnz = 8\n[preparation]\ninitial_volume_fraction = 0.7\n"
      "relax_ke = 1e-7\n",
      "small.toml");
  c.preparation.compression_speed_d = speed;
  c.preparation.relaxation = relaxation;
  return c;
}
const Packing& small_packing(Relaxation relaxation = Relaxation::dynamics) {
  static const Packing dynamics = prepare_packing(small_case(), 2);
  static const Packing fire = prepare_packing(small_case(0.5, Relaxation::fire), 2);
  return relaxation == Relaxation::fire ? fire : dynamics;
}
}  // namespace

TEST(DemPrepare, ReachesTheTargetVolumeFractionAndRelaxes) {
  const auto& p = small_packing();
  EXPECT_NEAR(p.volume_fraction, 0.9, 1e-4);
  EXPECT_LT(p.kinetic_per_disk, 1e-7);
  EXPECT_GT(p.pressure, 0.0);
  EXPECT_GT(p.mean_contacts, 3.0);  // a jammed 2D packing with friction
  EXPECT_EQ(p.mobile_count(), 300u);
}

TEST(DemPrepare, FireReachesTheSameCriterionInFewerSteps) {
  // FIRE's chunks end when one starts below relax_ke, and the relaxation with a free chunk that
  // ends below it: the same criterion as free relaxation, met in fewer steps (here 4-5 times
  // fewer), after the same compression.
  const auto& free = small_packing();
  const auto& fire = small_packing(Relaxation::fire);
  EXPECT_NEAR(fire.volume_fraction, 0.9, 1e-4);
  EXPECT_LT(fire.kinetic_per_disk, small_case().preparation.relax_ke);
  EXPECT_EQ(fire.compression_steps, free.compression_steps);
  EXPECT_GE(fire.relaxation_steps, 2000);  // at least one FIRE chunk and the free one
  EXPECT_EQ(fire.relaxation_steps % 1000, 0);
  EXPECT_LT(2 * fire.relaxation_steps, free.relaxation_steps) << fire.relaxation_steps << " " << free.relaxation_steps;
  EXPECT_GT(fire.mean_contacts, 3.0);
  EXPECT_NE(packing_key(small_case(0.5, Relaxation::fire)), packing_key(small_case()));
}

TEST(DemPrepare, RecordsItsCompressionAndRelaxation) {
  // The compression runs until the top wall has closed the gap to the target at its speed;
  // the relaxation in whole checks of 1,000 steps until the kinetic energy is below relax_ke.
  const auto& p = small_packing();
  const Case c = small_case();
  EXPECT_EQ(p.preparation_dt, dem_settings(packing_case(c), p).params.dt);
  ASSERT_GT(p.compression_steps, 0);
  EXPECT_GT(p.relaxation_steps, 0);
  EXPECT_EQ(p.relaxation_steps % 1000, 0);
  // Twice the speed, half the steps (each count is ceil(t / dt) + 1 of the same gap).
  Case fast = small_case(1.0);
  fast.preparation.relax_ke = 1e3;  // below it at once: no relaxation
  const Packing q = prepare_packing(fast, 2);
  EXPECT_EQ(q.relaxation_steps, 0);
  EXPECT_NEAR(static_cast<double>(p.compression_steps - 1), 2.0 * static_cast<double>(q.compression_steps - 1), 2.0);
}

namespace {
void expect_same_packing(const Packing& a, const Packing& b) {
  EXPECT_EQ(a.x, b.x);  // bitwise
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.vx, b.vx);
  EXPECT_EQ(a.vz, b.vz);
  EXPECT_EQ(a.w, b.w);
  EXPECT_EQ(a.pressure, b.pressure);
  EXPECT_EQ(a.compression_steps, b.compression_steps);
  EXPECT_EQ(a.relaxation_steps, b.relaxation_steps);
}
struct Killed {};  // a preparation stopped without its stop checkpoint, as by kill -9
}  // namespace

TEST(DemPrepare, AnInterruptedPreparationContinuesToTheSamePacking) {
  // Stopped (as by Ctrl-C) in the compression and in the relaxation, continued on another
  // thread count: the packing of the uninterrupted preparation, bit for bit.
  // Progress is called once after each chunk of 1,000 steps, so the chunks run before the
  // stop and after it add up to the uninterrupted preparation's (a restart from the beginning
  // would give the same packing, but run them all again).
  // Both relaxations: FIRE's state starts afresh with each chunk, so a continued one too.
  for (const auto relaxation : {Relaxation::dynamics, Relaxation::fire})
  for (const double stop_at : {0.2, 0.75}) {  // progress fractions: compression, relaxation
    SCOPED_TRACE(std::string(to_string(relaxation)) + " " + std::to_string(stop_at));
    const auto& ref = small_packing(relaxation);
    const Case c = small_case(0.5, relaxation);
    int full = 0;
    prepare_packing(c, 2, [&](double) { return ++full > 0; });
    const auto ck = fs::temp_directory_path() / "granwave_test_prepare.checkpoint";
    fs::remove(ck);
    PrepareOptions o;
    o.checkpoint = ck;
    int before = 0, after = 0;
    EXPECT_THROW(prepare_packing(c, 2, [&](double f) { ++before; return f < stop_at; }, o), RunError);
    ASSERT_TRUE(fs::exists(ck));
    o.resume = true;
    const Packing p = prepare_packing(c, 1, [&](double) { return ++after > 0; }, o);
    expect_same_packing(p, ref);
    EXPECT_GT(before, 1);
    EXPECT_GT(after, 1);
    EXPECT_EQ(before + after, full);
    EXPECT_FALSE(fs::exists(ck));  // removed once the packing is made
  }
}

TEST(DemPrepare, ARelaxationAtItsOwnStepStartsFromTheCompressionAndContinuesBitForBit) {
  // preparation.relax_steps_per_collision: the compression is the default protocol's, step for
  // step; the relaxation runs at t_col/25 in chunks of the same time, to the same criterion.
  Case c = small_case();
  c.preparation.relax_steps_per_collision = 25;
  EXPECT_NE(packing_key(c), packing_key(small_case()));
  const auto& ref = small_packing();
  int full = 0;
  const Packing p = prepare_packing(c, 2, [&](double) { return ++full > 0; });
  EXPECT_EQ(p.compression_steps, ref.compression_steps);
  EXPECT_DOUBLE_EQ(p.preparation_dt, ref.preparation_dt);
  EXPECT_NEAR(p.relaxation_dt / p.preparation_dt, 2.0, 0.05);
  EXPECT_LT(p.kinetic_per_disk, c.preparation.relax_ke);
  EXPECT_NEAR(p.volume_fraction, 0.9, 1e-4);
  // The same relaxed state by another integration: its pressure within a few per cent (the
  // 300 disks' own realisation scatter is larger), its relaxation about half the steps.
  EXPECT_NEAR(p.pressure / ref.pressure, 1.0, 0.1);
  EXPECT_LT(p.relaxation_steps, ref.relaxation_steps * 3 / 4);
  // Stopped in the relaxation and continued on another thread count: bit for bit.
  const auto ck = fs::temp_directory_path() / "granwave_test_prepare_relax_dt.checkpoint";
  fs::remove(ck);
  PrepareOptions o;
  o.checkpoint = ck;
  int before = 0, after = 0;
  EXPECT_THROW(prepare_packing(c, 2, [&](double f) { ++before; return f < 0.75; }, o), RunError);
  ASSERT_TRUE(fs::exists(ck));
  o.resume = true;
  const Packing q = prepare_packing(c, 1, [&](double) { return ++after > 0; }, o);
  expect_same_packing(q, p);
  EXPECT_DOUBLE_EQ(q.relaxation_dt, p.relaxation_dt);
  EXPECT_EQ(before + after, full);
}

TEST(DemPrepare, AKilledPreparationContinuesFromItsLastPeriodicCheckpoint) {
  const auto& ref = small_packing();
  const Case c = small_case();
  const auto ck = fs::temp_directory_path() / "granwave_test_prepare_killed.checkpoint";
  fs::remove(ck);
  PrepareOptions o;
  o.checkpoint = ck;
  o.checkpoint_every = 3000;
  int full = 0, calls = 0, after = 0;
  prepare_packing(c, 2, [&](double) { return ++full > 0; });
  ASSERT_GT(full, 8);
  EXPECT_THROW(prepare_packing(c, 2, [&](double) { if (++calls == 8) throw Killed{}; return true; }, o), Killed);
  ASSERT_TRUE(fs::exists(ck));  // the periodic one of step 6,000
  o.resume = true;
  expect_same_packing(prepare_packing(c, 2, [&](double) { return ++after > 0; }, o), ref);
  EXPECT_EQ(after, full - 6);  // from the end of the sixth chunk
  // Without resume a stale checkpoint is not used: the preparation starts afresh.
  EXPECT_THROW(prepare_packing(c, 2, [&](double f) { return f < 0.2; }, o), RunError);
  ASSERT_TRUE(fs::exists(ck));
  o.resume = false;
  int afresh = 0;
  expect_same_packing(prepare_packing(c, 2, [&](double) { return ++afresh > 0; }, o), ref);
  EXPECT_EQ(afresh, full);
  EXPECT_FALSE(fs::exists(ck));
}

TEST(DemPrepare, ACheckpointOfAnotherCaseIsRefused) {
  const auto ck = fs::temp_directory_path() / "granwave_test_prepare_other.checkpoint";
  fs::remove(ck);
  PrepareOptions o;
  o.checkpoint = ck;
  EXPECT_THROW(prepare_packing(small_case(), 2, [&](double f) { return f < 0.2; }, o), RunError);
  o.resume = true;
  try {
    prepare_packing(small_case(1.0), 2, {}, o);
    FAIL() << "a checkpoint of another packing case was used";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("different packing case"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(ck));  // left for its own case
  fs::remove(ck);
}

TEST(DemPrepare, UsesThePreparationsSkinNotTheDrivenRuns) {
  // The packing (and its cache key) follows preparation.skin_d; the driven run's dem.skin_d
  // changes neither, so cases that differ only in it share a packing.
  Case c = small_case();
  const std::string key = packing_key(c);
  EXPECT_EQ(packing_case(c).dem.skin_d, c.preparation.skin_d);
  c.dem.skin_d = 2 * c.dem.skin_d;
  EXPECT_EQ(packing_key(c), key);
  const Packing other_driven_skin = prepare_packing(c, 2);
  const auto& p = small_packing();
  EXPECT_EQ(other_driven_skin.x, p.x);  // bitwise: the same preparation
  EXPECT_EQ(other_driven_skin.vz, p.vz);
  c.preparation.skin_d = 0.4;
  EXPECT_NE(packing_key(c), key);
  EXPECT_EQ(packing_case(c).dem.skin_d, 0.4);
}

TEST(DemPrepare, ItsOwnStepKeepsThePackingWhileTheDrivenStepChanges) {
  // By default the preparation runs at t_col / 50 and the driven run at its damping law's step;
  // the driven run's step then changes without changing the packing or its key, and a
  // preparation that follows the driven step (0) shares the packing of one naming that step.
  Case c = small_case();
  ASSERT_EQ(c.preparation.steps_per_collision, 50);
  const std::string key = packing_key(c);
  c.dem.steps_per_collision = 35;
  EXPECT_EQ(packing_key(c), key);
  EXPECT_EQ(packing_case(c).dem.steps_per_collision, 50);
  c.preparation.steps_per_collision = 0;  // the preparation follows the driven step: 35
  EXPECT_NE(packing_key(c), key);
  EXPECT_EQ(packing_case(c).dem.steps_per_collision, 35);
  c.dem.steps_per_collision = 0;  // ... which is now the clipped law's 25
  EXPECT_EQ(packing_case(c).dem.steps_per_collision, 25);
  EXPECT_EQ(packing_key(c), packing_key([&] { Case d = c; d.preparation.steps_per_collision = 25; return d; }()));
  c.dem.steps_per_collision = 50;  // the old default's packing, named either way
  EXPECT_EQ(packing_key(c), key);
}

TEST(DemPrepare, AKeyAddedLaterKeepsEveryDigestAtItsDefault) {
  // dem.dump_interval came after the caches were keyed: at its default it is in no digest, so
  // the default case's packing key is the one granwave gave before it (a cache keeps its
  // packings across versions); set, it keys the run but not its packing.
  const Case c;
  EXPECT_EQ(packing_key(c), "e6b9c5fa5dc61ddf");
  Case d = c;
  d.dem.dump_interval = 8;
  EXPECT_EQ(packing_key(d), packing_key(c));
  EXPECT_NE(case_digest(d), case_digest(c));
  EXPECT_NE(to_toml(d).find("dump_interval = 8"), std::string::npos);
}

TEST(DemSettings, TheAutoSampleIntervalThinsTheSamplesAndKeepsTheStep) {
  // dem.sample_interval = 0 (the default): the windows are fitted to 4-step intervals, so the
  // step is the one an interval of 4 gives, and the interval is the largest of 16, 8 and 4
  // that divides the window's steps.
  Case c = small_case();
  Case four = c;
  four.dem.sample_interval = 4;
  ASSERT_EQ(c.dem.sample_interval, 0);
  for (const double hz : {30.0, 22.5, 45.0, 17.0, 61.0}) {
    SCOPED_TRACE(hz);
    c.drive.frequency_hz = four.drive.frequency_hz = hz;
    const auto a = dem_settings(c, small_packing()), b = dem_settings(four, small_packing());
    EXPECT_EQ(a.params.dt, b.params.dt);  // bitwise: the same trajectory
    EXPECT_EQ(a.steps_per_window, b.steps_per_window);
    EXPECT_EQ(b.sample_interval, 4);
    const auto n = a.steps_per_window;
    const std::int64_t want = n % 16 == 0 ? 16 : n % 8 == 0 ? 8 : 4;
    EXPECT_EQ(a.sample_interval, want) << n << " steps a window";
  }
  // A given interval is kept, and fits the windows itself.
  c.dem.sample_interval = 12;
  const auto g = dem_settings(c, small_packing());
  EXPECT_EQ(g.sample_interval, 12);
  EXPECT_EQ(g.steps_per_window % 12, 0);
  // The packing does not depend on it.
  EXPECT_EQ(packing_key(c), packing_key(four));
}

TEST(DemSettings, TheDrivenStepIsTheDampingLawsUnlessGiven) {
  // The defaults the two-disk tests validate (DemCollision.TheClippedLawAtItsDefaultStepAndAtTwenty):
  // the clipped law keeps its restitution at t_col / 25, the textbook law needs t_col / 50.
  Case c = small_case();
  c.dem.steps_per_collision = 0;
  c.contact.damping = DampingMode::clipped;
  EXPECT_EQ(driven_steps_per_collision(c), 25);
  const auto clipped = dem_settings(c, small_packing());
  c.contact.damping = DampingMode::textbook;
  EXPECT_EQ(driven_steps_per_collision(c), 50);
  const auto textbook = dem_settings(c, small_packing());
  // Twice the steps, up to the rounding to whole sampling intervals per window.
  EXPECT_NEAR(static_cast<double>(textbook.steps_per_period) / static_cast<double>(clipped.steps_per_period), 2.0, 0.1);
  c.dem.steps_per_collision = 35;
  EXPECT_EQ(driven_steps_per_collision(c), 35);
}

TEST(Validation, DemCompressionSpeedsFourApartGiveTheSamePressure) {
  // Long (about 4 minutes): 2,000 disks (cases/validation/compression_dem.toml) compressed at
  // 0.5 and 0.125 d/tau, the mean pressure over the packings of twelve seeds (7-18) at each
  // speed. The pressure of one packing at nu = 0.9 scatters by 9-17 % (sd) from seed to seed,
  // and a round-off change of the engine re-draws every packing: with four seeds the test
  // passed at 1.9 % with one build and failed at 9.5 % with the next, whose trajectories agree
  // with the former's to 1e-13 over 300 steps. Twelve seeds: means 57.1 and 59.2 m g/d, 3.7 %
  // apart, with a standard error of that difference of about 6 % (docs/validation.md): the
  // 5 % limit is the issue's, the statistics behind it are only this good.
  // (300 disks are too few: their pressures differ by 27 % from packing to packing.)
  auto c = read_case(fs::path(GRANWAVE_SOURCE_DIR) / "cases" / "validation" / "compression_dem.toml");
  double fast = 0, slow = 0;
  for (std::int64_t seed = 7; seed <= 18; ++seed) {
    c.system.seed = seed;
    c.preparation.compression_speed_d = 0.5;
    fast += prepare_packing(c, 2).pressure / 12;
    c.preparation.compression_speed_d = 0.125;
    slow += prepare_packing(c, 2).pressure / 12;
  }
  EXPECT_NEAR(slow / fast, 1.0, 0.05) << "mean pressures " << slow << " and " << fast;
}

TEST(DemPackingIo, OwnFormatRoundTripsExactly) {
  const auto& p = small_packing();
  const auto f = fs::temp_directory_path() / "granwave_test.gwp";
  write_packing(f, p);
  const auto q = read_packing(f);
  ASSERT_EQ(q.size(), p.size());
  EXPECT_EQ(q.x, p.x);
  EXPECT_EQ(q.vz, p.vz);
  EXPECT_EQ(q.w, p.w);
  EXPECT_EQ(q.species, p.species);
  EXPECT_EQ(q.volume_fraction, p.volume_fraction);
  EXPECT_EQ(q.compression_steps, p.compression_steps);
  EXPECT_EQ(q.relaxation_steps, p.relaxation_steps);
  EXPECT_EQ(q.preparation_dt, p.preparation_dt);
}

TEST(DemPackingIo, ASlabsStartRoundTripsAndItsGeometryIsTheProtocols) {
  // A slab's start (system.dimension = 3): walls square lattices of touching unit spheres,
  // every sphere between them and inside the periodic box, the target gap from the spheres'
  // volume; written as format 3 and read back bit for bit; the own engine refuses it.
  Case c;
  c.system.dimension = 3;
  c.system.depth_d = 4;
  c.system.width_d = 6;
  c.system.particles = 300;
  c.system.volume_fraction = 0.62;
  c.preparation.initial_volume_fraction = 0.4;
  const auto [p, z_target] = starting_packing(c);
  ASSERT_TRUE(p.is_slab());
  EXPECT_EQ(p.size(), 300u + 2u * 24u);
  EXPECT_EQ(p.mobile_count(), 300u);
  double volume = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.species[i] != kMobile) {
      EXPECT_EQ(p.radius[i], 0.5);
      EXPECT_EQ(p.z[i], p.species[i] == kBottomWall ? p.z_bot : p.z_top);
      EXPECT_EQ(p.x[i] - std::floor(p.x[i]), 0.5);
      EXPECT_EQ(p.y[i] - std::floor(p.y[i]), 0.5);
      continue;
    }
    volume += 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
    EXPECT_GT(p.z[i] - p.radius[i], p.z_bot + 0.5);
    EXPECT_LT(p.z[i] + p.radius[i], p.z_top - 0.5);
    EXPECT_TRUE(p.x[i] >= 0 && p.x[i] < 6 && p.y[i] >= 0 && p.y[i] < 4) << i;
  }
  EXPECT_NEAR(volume / (6.0 * 4.0 * (z_target - p.z_bot - 1.0)), 0.62, 1e-12);
  const auto f = fs::temp_directory_path() / "granwave_test_slab.gwp";
  write_packing(f, p);
  const auto q = read_any_packing(f);
  EXPECT_EQ(q.depth, 4.0);
  EXPECT_EQ(q.y, p.y);
  EXPECT_EQ(q.vy, p.vy);
  EXPECT_EQ(q.wx, p.wx);
  EXPECT_EQ(q.wz, p.wz);
  EXPECT_EQ(q.z, p.z);
  EXPECT_THROW(Engine(q, dem_settings(c, q).params, 1), InputError);
}

TEST(DemPackingIo, ALammpsDataFilesStateIsMeasuredNotTakenAsZero) {
  // A LAMMPS data file carries no pressure nor contacts: read back, they are 0 until measured
  // under the case's law at the file's positions and velocities, and then they are the
  // preparation's own (the contacts exactly; the pressure up to the damping of the residual
  // velocities, which the preparation's last step saw at other velocities: 1e-3 at most).
  const auto& p = small_packing();
  const auto f = fs::temp_directory_path() / "granwave_test_measured.data";
  write_lammps_data(f, p);
  auto q = read_any_packing(f);
  EXPECT_EQ(q.pressure, 0.0);
  EXPECT_EQ(q.mean_contacts, 0.0);
  EXPECT_TRUE(measure_packing(q, small_case()));
  EXPECT_EQ(q.mean_contacts, p.mean_contacts);
  EXPECT_NEAR(q.pressure / p.pressure, 1.0, 1e-3);
  EXPECT_NEAR(q.kinetic_per_disk / p.kinetic_per_disk, 1.0, 1e-9);
  const double measured = q.pressure;
  EXPECT_FALSE(measure_packing(q, small_case()));  // a packing that carries its state keeps it
  EXPECT_EQ(q.pressure, measured);
}

TEST(DemPackingIo, LammpsDataRoundTripAndTheSharedPacking) {
  const auto& p = small_packing();
  const auto f = fs::temp_directory_path() / "granwave_test.data";
  write_lammps_data(f, p);
  const auto q = read_any_packing(f);
  ASSERT_EQ(q.size(), p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(q.x[i], p.x[i], 1e-14 * p.width);
    EXPECT_EQ(q.species[i], p.species[i]);
    EXPECT_DOUBLE_EQ(q.radius[i], p.radius[i]);
  }
  const fs::path shared = fs::path(GRANWAVE_SOURCE_DIR) / ".." / "shared" / "anchors" / "lammps" / "data" / "packed_N10000.data";
  if (!fs::exists(shared)) GTEST_SKIP() << "shared LAMMPS packing not found at " << shared;
  const auto l = read_any_packing(shared);
  EXPECT_EQ(l.mobile_count(), 10000u);
  EXPECT_DOUBLE_EQ(l.width, 125.0);
  EXPECT_NEAR(l.gap(), 69.84, 0.01);  // its README
  EXPECT_NEAR(l.volume_fraction, 0.9, 1e-3);
}

TEST(DemPackingIo, MalformedFilesAreBadInput) {
  const auto f = fs::temp_directory_path() / "granwave_bad.gwp";
  { std::ofstream(f) << "granwave-packing 1\n{\"count\": 5, \"width\": 10, \"z_bot\": 0, \"z_top\": 5}\nxx"; }
  EXPECT_THROW(read_packing(f), InputError);
  EXPECT_THROW(read_any_packing("/nonexistent.gwp"), InputError);
}

TEST(DemRun, DrivenRunWritesFieldsAndIsThreadIndependent) {
  const auto c = small_case();
  const auto dir1 = fs::temp_directory_path() / "granwave_dem_t1", dir2 = fs::temp_directory_path() / "granwave_dem_t2";
  DemRunOptions o1, o2;
  o1.threads = 1;
  o2.threads = 2;
  const auto r1 = run_dem(c, small_packing(), dir1, o1);
  run_dem(c, small_packing(), dir2, o2);
  EXPECT_EQ(r1.windows, 3 * c.sampling.windows_per_period);
  FieldsReader a(dir1 / "fields.nc"), b(dir2 / "fields.nc");
  ASSERT_EQ(a.time().size(), b.time().size());
  EXPECT_EQ(a.fields().size(), 7u);
  std::vector<double> fa, fb;
  for (const auto& f : a.fields())
    for (std::size_t t = 0; t < a.time().size(); t += 7) {
      a.read_frame(f.name, t, fa);
      b.read_frame(f.name, t, fb);
      ASSERT_EQ(fa, fb) << f.name << " frame " << t;
    }
  EXPECT_NEAR(a.number("omega"), 1.0, 1e-12);
  EXPECT_TRUE(fs::exists(dir1 / "dem.json"));
  EXPECT_TRUE(fs::exists(dir1 / "case.resolved.toml"));
}

// The fields' time coordinate, checked where the answer is exact: one disk (R = 0.49) in each
// pocket between two rows of wall disks, touching only the four wall disks around it (overlap
// delta0 each), the bottom row driven as u = A sin(omega t) sin(k x). To first order in u each
// contact's overlap changes by n_c . (its two disks' displacements), and over the disk's four
// contacts its own displacement cancels: its elastic energy kn sum_c delta_c^2 / 4 has the part
// kn delta0 cos(theta) (u_i + u_{i+1}) / 2 at omega, in phase with the drive whatever the disk
// does. In the cells (one disk each, at x = i + 1/2) that is sin(k x) Re[P e^{i omega t}] with
// P = -i kn delta0 cos(theta) cos(k / 2) A. A window's samples are the states after steps
// wS + si, ..., wS + S; with the time coordinate at the window's centre, not at their mean
// time, a sampling interval of 128 steps put P's phase ahead by omega si dt / 2 = 0.033 rad.
TEST(DemRun, TheEnergyProfileHasTheDrivesPhaseWhereItIsExact) {
  const double R = 0.49, delta0 = 0.005, A = 0.001, L = 8;
  const double contact = 0.5 + R - delta0, h = std::sqrt(contact * contact - 0.25), cos_theta = h / contact;
  Packing p;
  p.width = L;
  p.z_bot = 0;
  p.z_top = 2 * h;
  for (int i = 0; i < 8; ++i) {
    add(p, i, 0, 0, 0, 0.5, kBottomWall);
    add(p, i, 2 * h, 0, 0, 0.5, kTopWall);
    add(p, i + 0.5, h, 0, 0, R, kMobile);
  }
  for (const std::int64_t si : {std::int64_t{1}, std::int64_t{128}}) {
    SCOPED_TRACE(si);
    Case c = parse_case(
        "[system]\nparticles = 8\nwidth_d = 8\n[drive]\nwavelength_d = 8\nfrequency_hz = 5\namplitude_d = 0.001\n"
        "periods = 5\ndiscard_periods = 1\n[contact]\nwall_en = 0.9\nwall_mu = 0.1\n[sampling]\nnx = 8\nnz = 5\n"
        "blocks = 2\n[dem]\nsteps_per_collision = 50\ncheckpoint_periods = 0\nsnapshot_period = -1\nsample_interval = " + std::to_string(si) +
            "\n[fit]\nwall_margin_d = 0\n",  // (its gap of 0.87 d leaves no interior at 5 d)
        "pockets.toml");
    const auto dir = fs::temp_directory_path() / ("granwave_dem_pockets_" + std::to_string(si));
    fs::remove_all(dir);
    DemRunOptions o;
    o.threads = 1;
    run_dem(c, p, dir, o);
    const auto a = fit::analyse_fields(dir / "fields.nc", dir / "analysis");
    const auto e = std::find_if(a.fields.begin(), a.fields.end(), [](const auto& f) { return f.field == "E"; });
    ASSERT_NE(e, a.fields.end());
    ASSERT_EQ(e->profile.p.size(), 5u);
    const std::complex<double> expected(0.0, -c.contact.kn * delta0 * cos_theta * std::cos(M_PI / L) * A);
    const auto P = e->profile.p[2];  // the middle row holds the disks
    // (measured at t_col / 50: 4e-13 rad at both intervals; the modulus 6e-6 and, with six
    // samples a window instead of the time mean that the phase lock's sinc correction assumes,
    // 1.7e-4 off; at t_col / 25 three samples a window put it 7e-4 off)
    EXPECT_NEAR(std::arg(P / expected), 0.0, 1e-6) << "P = " << P << ", expected " << expected;
    EXPECT_NEAR(std::abs(P) / std::abs(expected), 1.0, 5e-4) << "P = " << P << ", expected " << expected;
    for (const std::size_t j : {0, 1, 3, 4}) EXPECT_EQ(std::abs(e->profile.p[j]), 0.0) << "row " << j;  // no disks there
    fs::remove_all(dir);
  }
}

TEST(DemRun, TooLargeATimeStepIsRejectedWithItsBound) {
  auto c = small_case();
  c.dem.dt = 0.01;
  try {
    dem_settings(c, small_packing());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dem.dt"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("t_col / 10"), std::string::npos);
  }
}

TEST(DemRun, ExcessiveOverlapStopsTheRunNamingTheParticles) {
  auto p = small_packing();
  // push one disk deep into its neighbour
  std::size_t i = 0;
  while (p.species[i] != kMobile) ++i;
  std::size_t j = i + 1;
  while (p.species[j] != kMobile) ++j;
  p.x[i] = p.x[j];
  p.z[i] = p.z[j] + 0.3;
  try {
    Engine e(p, dem_settings(small_case(), p).params);
    e.run(10);
    FAIL() << "expected a RunError";
  } catch (const RunError& err) {
    EXPECT_NE(std::string(err.what()).find("exceeds dem.max_overlap_d"), std::string::npos) << err.what();
  }
}

// A non-finite velocity stops the run in the next step, when the drift makes the position
// non-finite (the displacement test counts it as infinite), naming the particle, also when the
// steps do not write the full-step velocities (the check reads the half-step ones). (The
// displacement's largest value had been a max, which drops a NaN: the run went on, spreading
// NaN to the neighbours, until the periodic check 1,019 steps later.)
TEST(DemRun, ANonFiniteVelocityStopsTheRunNamingTheParticle) {
  const auto p = small_packing();
  std::size_t i = 0;
  while (p.species[i] != kMobile) ++i;
  Engine e(p, dem_settings(small_case(), p).params);
  e.run(5);
  const std::size_t s = e.slot(i);
  e.add_velocity(s, std::numeric_limits<double>::quiet_NaN(), 0.0);
  try {
    for (int k = 0; k < 2000; ++k) e.step(Engine::Output::dynamics);
    FAIL() << "expected a RunError";
  } catch (const RunError& err) {
    const std::string what = err.what();
    EXPECT_NE(what.find("non-finite state of particle " + std::to_string(i)), std::string::npos) << what;
    EXPECT_EQ(e.steps(), 5);  // stopped within the next step
  }
}
