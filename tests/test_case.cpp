// Case reader: one test per rule, each checking that the message names file, key, value, rule.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/resources.hpp"
#include "granwave/core/study.hpp"
#include "granwave/core/atomic_file.hpp"
#include "granwave/core/lock.hpp"
#include <unistd.h>

using namespace granwave;

namespace {

// Parses and returns the single problem reported (fails the test otherwise).
Problem only_problem(const std::string& text) {
  try {
    parse_case(text, "cases/x.toml");
  } catch (const InputError& e) {
    EXPECT_EQ(e.problems().size(), 1u) << e.what();
    if (!e.problems().empty()) return e.problems().front();
  }
  ADD_FAILURE() << "expected an InputError for:\n" << text;
  return {};
}

void expect_problem(const std::string& text, const std::string& key, const std::string& value,
                    const std::string& rule_part) {
  const auto p = only_problem(text);
  EXPECT_EQ(p.where, "cases/x.toml");
  EXPECT_EQ(p.key, key);
  EXPECT_EQ(p.value, value);
  EXPECT_NE(p.rule.find(rule_part), std::string::npos) << p.rule;
}

}  // namespace

TEST(CaseReader, EmptyFileGivesDocumentedDefaults) {
  const auto c = parse_case("", "empty.toml");
  EXPECT_EQ(c.system.particles, 40000);
  EXPECT_DOUBLE_EQ(c.system.width_d, 250.0);
  EXPECT_DOUBLE_EQ(c.system.volume_fraction, 0.9);
  EXPECT_DOUBLE_EQ(c.drive.amplitude_d, 0.6);
  EXPECT_DOUBLE_EQ(c.drive.frequency_hz, 30.0);
  EXPECT_EQ(c.sampling.nx, 64);
  EXPECT_EQ(c.sampling.windows_per_period, 16);
  EXPECT_EQ(c.continuum.top_boundary, TopBoundary::dirichlet);
  const auto d = derive(c);
  EXPECT_NEAR(d.gap_d, 139.7, 0.05);  // docs/physics.md §4
  EXPECT_NEAR(d.omega, 1.0, 1e-15);
  EXPECT_NEAR(d.k, 2 * 3.14159265358979323846, 1e-15);
  EXPECT_EQ(d.mode, 1);
  // At 6 mm one 30 Hz period is 1.35 tau (docs/physics.md §2).
  EXPECT_NEAR(2 * 3.14159265358979323846 / d.omega_tau, 1.35, 0.005);
}

TEST(CaseReader, UnknownKeyIsAnErrorListingTheKnownOnes) {
  expect_problem("[drive]\namplitude = 0.5\n", "drive.amplitude", "0.5", "unknown key in [drive]");
  const auto p = only_problem("[drive]\namplitude = 0.5\n");
  EXPECT_NE(p.rule.find("amplitude_d"), std::string::npos);
}

TEST(CaseReader, UnknownSectionIsAnError) {
  expect_problem("[drives]\nperiods = 3\n", "[drives]", "", "unknown section");
}

TEST(CaseReader, SectionMustBeATable) {
  expect_problem("drive = 3\n", "drive", "3", "must be a table");
}

TEST(CaseReader, WrongTypeIsAnError) {
  expect_problem("[system]\nparticles = 1.5\n", "system.particles", "1.5", "whole number");
  expect_problem("[drive]\nfrequency_hz = \"fast\"\n", "drive.frequency_hz", "\"fast\"", "number");
}

TEST(CaseReader, RangeRulesNameTheBound) {
  expect_problem("[drive]\nfrequency_hz = -3\n", "drive.frequency_hz", "-3", "must be > 0");
  expect_problem("[system]\nvolume_fraction = 1.2\n", "system.volume_fraction", "1.2",
                 "must be in (0, 0.95]");
  expect_problem("[system]\npolydispersity = 0.5\n", "system.polydispersity", "0.5",
                 "must be in [0, 0.5)");
  expect_problem("[sampling]\nnx = 2\n", "sampling.nx", "2", "must be in [4, 4096]");
  expect_problem("[continuum]\ncfl = 1.5\n", "continuum.cfl", "1.5", "must be in (0, 1]");
  expect_problem("[continuum]\nD = nan\n", "continuum.D", "nan", "must be > 0");
  expect_problem("[continuum]\nc = inf\n", "continuum.c", "inf", "must be > 0");
}

TEST(CaseReader, ChoiceListsTheAllowedValues) {
  expect_problem("[continuum]\ntop_boundary = \"open\"\n", "continuum.top_boundary", "\"open\"",
                 "one of dirichlet, neumann, absorbing");
  expect_problem("[continuum]\nmethod = 3\n", "continuum.method", "3", "one of time, frequency");
}

TEST(CaseReader, DiscardMustLeaveAPeriod) {
  expect_problem("[drive]\nperiods = 10\ndiscard_periods = 10\n", "drive.discard_periods", "10",
                 "must be below drive.periods = 10");
  expect_problem("[continuum]\nperiods = 5\ndiscard_periods = 7\n", "continuum.discard_periods",
                 "7", "must be below continuum.periods = 5");
}

TEST(CaseReader, WavelengthMustDivideTheWidth) {
  expect_problem("[drive]\nwavelength_d = 100\n", "drive.wavelength_d", "100",
                 "width_d / wavelength_d must be a whole number");
  expect_problem("[drive]\nwavelength_d = 500\n", "drive.wavelength_d", "500", "whole number >= 1");
  EXPECT_EQ(derive(parse_case("[drive]\nwavelength_d = 62.5\n", "x")).mode, 4);
  EXPECT_EQ(derive(parse_case("[drive]\nwavelength_d = 0\n", "x")).k, 0.0);  // flat piston
}

TEST(CaseReader, GridsMustResolveTheDriveMode) {
  expect_problem("[drive]\nwavelength_d = 62.5\n[sampling]\nnx = 8\n", "sampling.nx", "8",
                 "must exceed 2 * width_d / wavelength_d = 8");
  expect_problem("[drive]\nwavelength_d = 62.5\n[continuum]\nnx = 8\n", "continuum.nx", "8",
                 "resolve the drive mode");
}

TEST(CaseReader, StepsPerPeriodMustFitSimpsonWindows) {
  // The fixed ERK samples the windows at its step ends; the IMEX between them, any step.
  expect_problem("[continuum]\nintegrator = \"fixed\"\nsteps_per_period = 100\n", "continuum.steps_per_period", "100",
                 "multiple of 2 * sampling.windows_per_period = 32");
  EXPECT_EQ(parse_case("[continuum]\nintegrator = \"imex\"\nsteps_per_period = 100\n", "x.toml").continuum.steps_per_period, 100);
  expect_problem("[continuum]\nsamples_per_window = 5\n", "continuum.samples_per_window", "5",
                 "must be even");
}

TEST(CaseReader, AmplitudeMustBeBelowTheGap) {
  expect_problem("[system]\nparticles = 100\nwidth_d = 10\n[drive]\nwavelength_d = 10\n"
                 "amplitude_d = 12\n[fit]\nwall_margin_d = 1\n",
                 "drive.amplitude_d", "12", "must be below the free gap");
}

TEST(CaseReader, SyntaxErrorGivesLineAndColumn) {
  const auto p = only_problem("[drive]\nperiods = = 3\n");
  EXPECT_EQ(p.where.rfind("cases/x.toml:2:", 0), 0u) << p.where;
  EXPECT_NE(p.rule.find("not valid TOML"), std::string::npos);
}

TEST(CaseReader, EveryProblemIsReportedAtOnce) {
  try {
    parse_case("[drive]\nfrequency_hz = -1\nperiods = 0\nbogus = 1\n", "x.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.problems().size(), 3u) << e.what();
  }
}

TEST(CaseReader, MissingFileNamesIt) {
  try {
    read_case("/nonexistent/case.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/case.toml"), std::string::npos);
  }
}

TEST(CaseReader, ResolvedCaseReadsBackIdentically) {
  const auto c = parse_case(
      "[system]\nparticles = 10000\nwidth_d = 125\n[drive]\nwavelength_d = 62.5\n"
      "frequency_hz = 17.3\n[continuum]\nD = 0.0123456789012345\ntop_boundary = \"absorbing\"\n"
      "method = \"frequency\"\nintegrator = \"adaptive\"\n",
      "x.toml");
  const auto back = parse_case(to_toml(c), "resolved.toml");
  EXPECT_EQ(to_toml(back).substr(to_toml(back).find('[')), to_toml(c).substr(to_toml(c).find('[')));
  EXPECT_EQ(back.continuum.D, c.continuum.D);
  EXPECT_EQ(back.drive.frequency_hz, 17.3);
  EXPECT_EQ(back.continuum.top_boundary, TopBoundary::absorbing);
  EXPECT_EQ(back.continuum.integrator, Integrator::adaptive);
}

// Every case file and study file under cases/ reads without a problem (a study file with every
// case it makes).
TEST(CaseReader, ShippedCasesAreValid) {
  namespace fs = std::filesystem;
  int cases = 0, studies = 0;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(GRANWAVE_SOURCE_DIR) / "cases"))
    if (e.path().extension() == ".toml") {
      if (is_study_file(e.path())) {
        EXPECT_NO_THROW(read_study(e.path())) << e.path();
        ++studies;
      } else {
        EXPECT_NO_THROW(read_case(e.path())) << e.path();
        ++cases;
      }
    }
  EXPECT_GE(cases, 4);
  EXPECT_GE(studies, 3);
}

// Values that pass their own range but would overflow what the runs derive from them are
// refused when the case is read, naming the key (the DEM's step plan made in doubles).
TEST(CaseReader, AFrequencyWithoutAFiniteDrivePeriodIsRefused) {
  expect_problem("[drive]\nfrequency_hz = 1e308\n", "drive.frequency_hz", "1e+308", "no finite drive period");
}

TEST(CaseReader, AFrequencyNeedingTooManyStepsPerPeriodIsRefused) {
  expect_problem("[drive]\nfrequency_hz = 1e-300\n", "drive.frequency_hz", "1e-300", "DEM steps per drive period");
}

TEST(CaseReader, ADrivenStepIsZeroOrAtLeastTenPerCollision) {
  expect_problem("[dem]\nsteps_per_collision = 5\n", "dem.steps_per_collision", "5",
                 "must be 0 (the damping law's validated step) or at least 10");
  expect_problem("[dem]\nsteps_per_collision = -1\n", "dem.steps_per_collision", "-1", "must be in [0, 1e+06]");
}

TEST(CaseReader, APreparationStepIsZeroOrAtLeastTenPerCollision) {
  expect_problem("[preparation]\nsteps_per_collision = 5\n", "preparation.steps_per_collision", "5",
                 "must be 0 (the driven run's step) or at least 10");
  expect_problem("[preparation]\nsteps_per_collision = -1\n", "preparation.steps_per_collision", "-1", "must be in [0, 1e+06]");
}

TEST(CaseReader, ARelaxationStepIsZeroOrAtLeastTenPerCollisionAndTheOwnEnginesOnly) {
  expect_problem("[preparation]\nrelax_steps_per_collision = 5\n", "preparation.relax_steps_per_collision", "5",
                 "must be 0 (the compression's step) or at least 10");
  expect_problem("[preparation]\nrelax_steps_per_collision = 25\nengine = \"lammps\"\n",
                 "preparation.relax_steps_per_collision", "25", "must be 0 with preparation.engine = \"lammps\"");
  EXPECT_EQ(parse_case("[preparation]\nrelax_steps_per_collision = 25\n", "x.toml").preparation.relax_steps_per_collision, 25);
}

TEST(CaseReader, ATimeStepGivingTooManyStepsPerPeriodIsRefused) {
  expect_problem("[dem]\ndt = 1e-300\n", "dem.dt", "1e-300", "DEM steps per drive period, more than 1e+08");
}

TEST(CaseReader, ATimeStepAboveATenthOfTheContactTimeIsRefused) {
  expect_problem("[dem]\ndt = 0.01\n", "dem.dt", "0.01", "t_col / 10");
}

TEST(CaseReader, ASamplingIntervalThatStretchesTheStepIsRefused) {
  // At 150 Hz a period is 0.27 tau, 1.4 sampling intervals of dt = 0.003 tau per window: the
  // window's whole intervals round to one, so the step would grow to 0.0042 tau, above the
  // t_col / 10 that dt itself respects.
  expect_problem("[drive]\nfrequency_hz = 150\n[dem]\ndt = 0.003\n", "dem.sample_interval", "0",
                 "above t_col / 10");
  expect_problem("[drive]\nfrequency_hz = 150\n[dem]\ndt = 0.003\nsample_interval = 4\n", "dem.sample_interval", "4",
                 "above t_col / 10");
}

TEST(CaseReader, ARunOfTooManyStepsIsRefused) {
  expect_problem("[drive]\nperiods = 1000000\nfrequency_hz = 0.001\n", "drive.periods", "1000000",
                 "DEM steps, more than 1e+12");
}

TEST(CaseReader, AWavelengthBeyondTheGridIsRefusedBeforeItsModeNumberIsMade) {
  expect_problem("[drive]\nwavelength_d = 1e-300\n", "drive.wavelength_d", "1e-300", "beyond what sampling.nx or continuum.nx can resolve");
}

TEST(CaseReader, CountsHaveUpperBounds) {
  expect_problem("[system]\nparticles = 1000000000000\n", "system.particles", "1000000000000",
                 "must be in [1, 100000000]");
  expect_problem("[sampling]\nnx = 1000000000\n", "sampling.nx", "1000000000", "must be in [4, 4096]");
  expect_problem("[sampling]\nwindows_per_period = 9223372036854775807\n", "sampling.windows_per_period",
                 "9223372036854775807", "must be in [4, 4096]");
  expect_problem("[dem]\nsample_interval = 1000000000000000000\n", "dem.sample_interval",
                 "1000000000000000000", "must be in [0, 1000000]");
  expect_problem("[continuum]\nheight = 1e300\n", "continuum.height", "1e+300", "must be in [0, 100]");
}

TEST(CaseReader, AWallMarginLeavingNoInteriorIsRefusedByTheReader) {
  expect_problem("[fit]\nwall_margin_d = 1000\n", "fit.wall_margin_d", "1000", "the fit needs an interior");
}

TEST(CaseReader, ADirectoryIsNotACaseFile) {
  const auto dir = std::filesystem::temp_directory_path() / "granwave_test_dir.toml";
  std::filesystem::create_directories(dir);
  try {
    read_case(dir);
    ADD_FAILURE() << "a directory was read as a case";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  std::filesystem::remove(dir);
}

// The memory a case needs, against the limit: the largest stage's estimate (not their sum),
// which keys set it, GRANWAVE_MEMORY_LIMIT read with its suffixes, and a refusal naming all.
TEST(Resources, TheLargestStageSetsTheNeedAndTheLimitRefusesIt) {
  Case c;  // the letter's fig3 scale: 40,000 disks, 64 x 64 cells, 190 analysed periods of 16 windows
  const auto dem = memory_need(c, Stages::dem);
  EXPECT_EQ(dem.stage, "the DEM");
  EXPECT_NEAR(dem.bytes, 2048.0 * 40000 + 64.0 * 64 * 64 * 8 + 60e6, 1.0);
  const auto all = memory_need(c, Stages::all);
  // 3,040 windows x 64 x 33 complex values: 103 MB, above the DEM's 84 MB.
  EXPECT_EQ(all.stage, "the analysis of the DEM's fields");
  EXPECT_NEAR(all.bytes, 16.0 * 3040 * 64 * 33 + 8.0 * 128 * 64 * 64 + 60e6, 1.0);
  c.continuum.method = ContinuumMethod::frequency;
  c.continuum.nx = 256;
  const auto fd = memory_need(c, Stages::continuum);
  EXPECT_EQ(fd.keys, "continuum.nx, continuum.nz");
  EXPECT_NEAR(fd.bytes, 1536.0 * 2 * 256 * 961 + 60e6, 1.0);  // 756 MB: the 647 MB measured, and margin

  ::setenv("GRANWAVE_MEMORY_LIMIT", "2G", 1);
  EXPECT_DOUBLE_EQ(memory_limit(), 2e9);
  EXPECT_NO_THROW(check_memory(c, Stages::all, "fig3.toml"));
  ::setenv("GRANWAVE_MEMORY_LIMIT", "500M", 1);
  try {
    check_memory(c, Stages::continuum, "fig3.toml");
    ADD_FAILURE() << "a 756 MB solve passed a 500 MB limit";
  } catch (const InputError& e) {
    const std::string m = e.what();
    for (const char* part : {"fig3.toml", "continuum.nx, continuum.nz", "frequency-domain", "500 MB", "GRANWAVE_MEMORY_LIMIT"})
      EXPECT_NE(m.find(part), std::string::npos) << part << " not in: " << m;
  }
  ::setenv("GRANWAVE_MEMORY_LIMIT", "0", 1);  // no limit
  EXPECT_NO_THROW(check_memory(c, Stages::continuum, "fig3.toml"));
  ::setenv("GRANWAVE_MEMORY_LIMIT", "12 apples", 1);
  EXPECT_THROW(memory_limit(), InputError);
  ::unsetenv("GRANWAVE_MEMORY_LIMIT");
  EXPECT_GT(memory_limit(), 1e8);  // this machine's MemAvailable
}

// A killed writer's temporaries (".tmp.<pid>.<name>", temporary_path_for's) are removed once
// the folder's lock is held, its own and anyone else's files are not.
TEST(AtomicFile, StaleTemporariesOfOtherProcessesAreRemoved) {
  const auto d = std::filesystem::temp_directory_path() / "granwave_stale_tmp";
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d / "dem");
  const std::string own = ".tmp." + std::to_string(::getpid()) + ".mine.nc";
  for (const std::string& f : std::vector<std::string>{"dem/.tmp.12345.fields.nc", ".tmp.99.run.json", own, ".tmp.notapid", "keep.txt"})
    std::ofstream(d / f) << "x";
  EXPECT_EQ(remove_stale_temporaries(d), 2u);
  EXPECT_FALSE(std::filesystem::exists(d / "dem/.tmp.12345.fields.nc"));
  EXPECT_FALSE(std::filesystem::exists(d / ".tmp.99.run.json"));
  for (const std::string& f : std::vector<std::string>{own, ".tmp.notapid", "keep.txt"})
    EXPECT_TRUE(std::filesystem::exists(d / f)) << f;
  // lock_output_folder does it once it holds the lock.
  std::ofstream(d / ".tmp.4242.spectrum.nc") << "x";
  {
    const auto lock = lock_output_folder(d);
    EXPECT_FALSE(std::filesystem::exists(d / ".tmp.4242.spectrum.nc"));
    EXPECT_THROW((void)lock_output_folder(d), InputError);  // a second writer of the folder
  }
  EXPECT_NO_THROW((void)lock_output_folder(d));  // released with the first
}
