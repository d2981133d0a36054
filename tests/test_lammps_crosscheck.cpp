// Opt-in (label "lammps"; needs Debian's lammps): the shared 10,000-disk packing driven by the
// shared LAMMPS deck and by granwave's engine with the same (textbook, unclipped) law, dt and
// drive; the kinetic energy per disk agrees within 1 % over the first 2,000 steps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "granwave/dem/engine.hpp"
#include "granwave/dem/packing_io.hpp"

using namespace granwave::dem;
namespace fs = std::filesystem;

namespace {
const fs::path kDeck = fs::path(GRANWAVE_SOURCE_DIR) / ".." / "shared" / "anchors" / "lammps";
constexpr double kDt = 7.028764201247983e-4;  // the deck's dt = t_col / 50
constexpr double kFreq = 0.3;                 // the deck's drive frequency [1/tau]
constexpr int kSteps = 2000, kEvery = 100;
// The deck sets one gamma_n for the mean pair (mbar = 1/2) while granwave derives it per pair
// from the pair's own reduced mass; over 2,000 steps that leaves a few 1e-3.
constexpr double kAgreement = 0.01;
}  // namespace

TEST(Lammps, DrivenKineticEnergyAgrees) {
  if (std::system("command -v lmp > /dev/null 2>&1") != 0) GTEST_SKIP() << "lmp not installed";
  const auto work = fs::temp_directory_path() / "granwave_lammps";
  fs::remove_all(work);
  fs::create_directories(work / "data");
  for (const char* f : {"run_driven.in", "params.in"}) fs::copy_file(kDeck / f, work / f);
  fs::copy_file(kDeck / "data" / "packed_N10000.data", work / "data" / "packed_N10000.data");
  std::ostringstream cmd;
  cmd << "cd " << work << " && lmp -in run_driven.in -var N 10000 -var L 125 -var nsteps " << kSteps
      << " -var thevery " << kEvery << " -var PAIR granular -log log.lammps -screen none";
  ASSERT_EQ(std::system(cmd.str().c_str()), 0);
  std::vector<double> lmp_ke;
  {
    std::ifstream in(work / "log.lammps");
    std::string line;
    bool table = false;
    while (std::getline(in, line)) {
      if (line.rfind("   Step", 0) == 0 || line.find("Step Time v_kep") != std::string::npos) { table = true; continue; }
      if (table && line.rfind("Loop time", 0) == 0) break;
      if (table) {
        std::istringstream ss(line);
        double step, t, kep;
        if (ss >> step >> t >> kep) lmp_ke.push_back(kep);
      }
    }
  }
  ASSERT_EQ(lmp_ke.size(), static_cast<std::size_t>(kSteps / kEvery + 1));

  const auto p = read_lammps_data(kDeck / "data" / "packed_N10000.data");
  auto prm = engine_params(4000, 0.9, 0.1, 0.5, 0.1, 0.9, 0.5, DampingMode::textbook, kDt, 0.2, 0.5);
  Engine e(p, prm, 2);
  WallMotion m;
  m.amplitude = 0.6;
  m.omega = 2 * M_PI * kFreq;
  m.k = 2 * M_PI / p.width;
  e.set_wall_motion(m);
  const double N = static_cast<double>(e.n_mobile);
  double worst = 0, scale = 0;
  for (int s = 0; s <= kSteps; s += kEvery) {
    if (s > 0) e.run(kEvery);
    const double ke = e.kinetic_energy() / N;
    const double ref = lmp_ke[static_cast<std::size_t>(s / kEvery)];
    scale = std::max(scale, ref);
    if (s > 0) worst = std::max(worst, std::abs(ke - ref) / ref);
  }
  std::printf("kinetic energy per disk: largest relative difference from LAMMPS %.3e\n", worst);
  EXPECT_LT(worst, kAgreement) << "largest relative difference of the kinetic energy per disk";
}
