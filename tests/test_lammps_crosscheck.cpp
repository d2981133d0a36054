// Opt-in (label "lammps"; needs Debian's lammps). The exported LAMMPS data file gives LAMMPS
// granwave's masses. And the shared 10,000-disk packing driven by the
// shared LAMMPS deck and by granwave's engine with the same (textbook, unclipped) law, dt and
// drive; the kinetic and the elastic energy agree within 1 % over the first 2,000 steps. LAMMPS'
// granular pair styles report no pair energy, so its elastic energy is computed here from its
// dumped positions and radii (1/2 k_n delta^2 over every contact with a mobile disk).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "granwave/dem/engine.hpp"
#include "granwave/dem/packing_io.hpp"
#include "test_packings.hpp"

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

TEST(Lammps, DrivenKineticAndElasticEnergiesAgree) {
  if (std::system("command -v lmp > /dev/null 2>&1") != 0) GTEST_SKIP() << "lmp not installed";
  const auto work = fs::temp_directory_path() / "granwave_lammps";
  fs::remove_all(work);
  fs::create_directories(work / "data");
  for (const char* f : {"run_driven.in", "params.in"}) fs::copy_file(kDeck / f, work / f);
  fs::copy_file(kDeck / "data" / "packed_N10000.data", work / "data" / "packed_N10000.data");
  std::ostringstream cmd;
  cmd << "cd " << work << " && lmp -in run_driven.in -var N 10000 -var L 125 -var nsteps " << kSteps
      << " -var thevery " << kEvery << " -var DUMP " << kEvery << " -var PAIR granular -log log.lammps -screen none";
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

  // Elastic energy of every dumped frame: sort by height, sweep pairs within reach.
  std::vector<double> lmp_el;
  {
    std::ifstream in(work / "dump_run_N10000.lammpstrj");
    std::string line;
    const double L = 125.0;
    while (std::getline(in, line)) {
      if (line.rfind("ITEM: NUMBER OF ATOMS", 0) != 0) continue;
      std::size_t n = 0;
      in >> n;
      while (std::getline(in, line) && line.rfind("ITEM: ATOMS", 0) != 0) {}
      struct A { double x, z, r; int type; };
      std::vector<A> a(n);
      for (auto& q : a) {
        double id, vx, vy, w, fx, fy;
        in >> id >> q.type >> q.r >> q.x >> q.z >> vx >> vy >> w >> fx >> fy;
      }
      std::sort(a.begin(), a.end(), [](const A& u, const A& v) { return u.z < v.z; });
      double el = 0;
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n && a[j].z - a[i].z < a[i].r + 0.55; ++j) {
          if (a[i].type != 1 && a[j].type != 1) continue;
          double dx = a[i].x - a[j].x;
          dx -= L * std::round(dx / L);
          const double dz = a[i].z - a[j].z, rs = a[i].r + a[j].r;
          const double r2 = dx * dx + dz * dz;
          if (r2 < rs * rs) el += 0.5 * 4000.0 * std::pow(rs - std::sqrt(r2), 2);
        }
      lmp_el.push_back(el / 10000.0);
    }
  }
  ASSERT_EQ(lmp_el.size(), lmp_ke.size());

  const auto p = read_lammps_data(kDeck / "data" / "packed_N10000.data");
  auto prm = engine_params(4000, 0.9, 0.1, 0.5, 0.1, 0.9, 0.5, DampingMode::textbook, kDt, 0.2, 0.5);
  Engine e(p, prm, 2);
  WallMotion m;
  m.amplitude = 0.6;
  m.omega = 2 * M_PI * kFreq;
  m.k = 2 * M_PI / p.width;
  e.set_wall_motion(m);
  const double N = static_cast<double>(e.mobile_count());
  double worst_ke = 0, worst_el = 0;
  for (int s = 0; s <= kSteps; s += kEvery) {
    if (s > 0) e.run(kEvery);
    const auto k = static_cast<std::size_t>(s / kEvery);
    if (s > 0) worst_ke = std::max(worst_ke, std::abs(e.kinetic_energy() / N - lmp_ke[k]) / lmp_ke[k]);
    worst_el = std::max(worst_el, std::abs(e.elastic_energy() / N - lmp_el[k]) / lmp_el[k]);
  }
  std::printf("largest relative difference from LAMMPS: kinetic %.3e, elastic %.3e (per disk)\n", worst_ke, worst_el);
  EXPECT_LT(worst_ke, kAgreement) << "kinetic energy per disk";
  EXPECT_LT(worst_el, kAgreement) << "elastic energy per disk";
}

TEST(Lammps, TheExportedDataFileGivesGranwavesMasses) {
  // granwave's disks have m = d^2 (uniform areal density, the mean disk's mass 1); Debian's
  // LAMMPS computes an atom_style sphere mass from the data file's density with the sphere's
  // volume, so each disk's density is written as 6 / (pi d). Masses dumped after read_data.
  if (std::system("command -v lmp > /dev/null 2>&1") != 0) GTEST_SKIP() << "lmp not installed";
  const auto work = fs::temp_directory_path() / "granwave_lammps_masses";
  fs::remove_all(work);
  fs::create_directories(work);
  Packing p;
  p.width = 10;
  p.z_bot = 0;
  p.z_top = 6;
  for (int i = 0; i < 10; ++i) {
    add(p, i + 0.5, 0, 0, 0, 0.5, kBottomWall);
    add(p, i + 0.5, 6, 0, 0, 0.5, kTopWall);
    add(p, i + 0.5, 2 + 0.2 * (i % 3), 0.1, 0, 0.45 + 0.01 * i, kMobile);  // radii 0.45 .. 0.54
  }
  write_lammps_data(work / "p.data", p);
  std::ofstream(work / "in.masses") << "units lj\ndimension 2\natom_style sphere\nboundary p f p\n"
                                       "read_data p.data\ndump d all custom 1 masses.dump id mass radius\n"
                                       "dump_modify d sort id format float %.17g\nrun 0\n";
  const std::string cmd = "cd " + work.string() + " && lmp -in in.masses -log masses.log -screen none";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "see " << (work / "masses.log");
  std::ifstream in(work / "masses.dump");
  std::string line;
  while (std::getline(in, line) && line.rfind("ITEM: ATOMS", 0) != 0) {
  }
  std::size_t n = 0;
  double id = 0, m = 0, r = 0;
  while (in >> id >> m >> r) {
    const double d = 2 * p.radius[static_cast<std::size_t>(id) - 1];
    EXPECT_DOUBLE_EQ(r, d / 2);
    EXPECT_NEAR(m / (d * d), 1.0, 1e-14) << "atom " << id;
    ++n;
  }
  EXPECT_EQ(n, p.size());
}
