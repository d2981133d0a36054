// A study file's results (apps/study_results.hpp) from synthetic replicas of a known damped
// wave: each point's ensemble, the dispersion map over the drive's frequency and wavelength
// with the AIC's choice of D(omega, k), and a one-axis sweep.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include "granwave/continuum/exact.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/study.hpp"
#include "study_results.hpp"

using namespace granwave;
namespace fs = std::filesystem;
using fit::cplx;

namespace {
constexpr double kTwoPi = 6.283185307179586;

struct Synthetic {
  std::vector<fit::ProfileData> data;
  std::vector<app::ReplicaResult> runs;
};

// Every replica of the study: the exact two-wave strip mode at its case's (omega, k) of a
// (c, D) scattered about (c0, D0 omega^beta) as packings scatter, with time noise; its profile
// written where the run's would be, and its primary fit made as a run makes it.
Synthetic replicas(const Study& st, const fs::path& out, double c0, double D0, double beta, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Synthetic s;
  s.data.reserve(st.runs());
  for (std::size_t p = 0; p < st.points.size(); ++p)
    for (const auto& c : st.points[p].replicas) {
      const double omega = c.drive.frequency_hz / c.drive.reference_frequency_hz;
      const double k = kTwoPi * c.system.width_d / c.drive.wavelength_d;
      const double cr = c0 * (1 + 0.01 * g(rng)), Dr = D0 * std::pow(omega, beta) * (1 + 0.05 * g(rng));
      const auto m = continuum::exact_strip_mode(omega, k, cr, Dr, 0.559, TopBoundary::neumann, {0.0, -1.0});
      fit::ProfileData d;
      d.omega = omega, d.k = k, d.weighted = true;
      Profile prof;
      prof.set("omega", omega);
      prof.set("k", k);
      for (int i = 0; i < 60; ++i) {
        const double z = 0.02 + 0.519 * i / 59.0;
        d.z.push_back(z);
        d.p.push_back(m(z) + cplx(0.003 * g(rng), 0.003 * g(rng)));
        d.w.push_back(1.0 / 0.003);
        prof.z.push_back(z), prof.p.push_back(d.p.back()), prof.err.emplace_back(0.003, 0.003);
      }
      d.z_min = d.z.front(), d.z_max = d.z.back();
      s.data.push_back(d);
      const fs::path dir = out / (st.points[p].name + "_s" + std::to_string(c.system.seed));
      fs::create_directories(dir / "analysis");
      write_profile_csv(dir / "analysis" / "profile_E.csv", prof);
      app::ReplicaResult r;
      r.point = p, r.dir = dir, r.e_profile = dir / "analysis" / "profile_E.csv", r.c = &c;
      const auto f = fit::fit_profile(d, fit::Model::two_wave);
      if (f.summary.converged() && f.inversion_ok) r.primary = f;
      s.runs.push_back(r);
    }
  for (std::size_t i = 0; i < s.runs.size(); ++i) s.runs[i].data = &s.data[i];
  return s;
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}
}  // namespace

TEST(StudyResults, TheDispersionMapFindsTheDampedWaveItWasMadeOf) {
  const auto dir = fs::temp_directory_path() / "granwave_study_results_map";
  fs::remove_all(dir);
  write(dir, "base.toml", "[system]\nparticles = 500\nseed = 7\nwidth_d = 20\n[drive]\nwavelength_d = 20\n");
  const Study st = read_study(write(dir, "map.toml",
                                    "[study]\nbase = \"base.toml\"\nseeds = 4\n[sweep]\n"
                                    "\"drive.frequency_hz\" = [15, 30, 60]\n\"drive.wavelength_d\" = [20, 10]\n"));
  std::mt19937_64 rng(31);
  const double c0 = 0.025, D0 = 0.01;
  auto check = [&](double beta, const std::string& preferred) {
    const auto s = replicas(st, dir / ("out" + preferred), c0, D0, beta, rng);
    const auto j = app::study_results_json(st, s.runs, dir / ("out" + preferred));
    ASSERT_EQ(j["points"].size(), 6u);
    EXPECT_FALSE(j.contains("sweep"));  // two axes
    const auto& m = j["dispersion_map"];
    EXPECT_EQ(m["points"].size(), 6u);
    EXPECT_NE(m["errors"].get<std::string>().find("ensemble over seeds"), std::string::npos);
    ASSERT_EQ(m["models"].size(), 3u);
    EXPECT_EQ(m["preferred"], preferred) << m.dump(1);
    for (const auto& jm : m["models"]) {
      if (jm["D_model"] != preferred) continue;
      EXPECT_NEAR(jm["c"].get<double>(), c0, 4 * jm["c_err"].get<double>() * jm["misfit_scale"].get<double>());
      EXPECT_NEAR(jm["D0"].get<double>(), D0, 4 * jm["D0_err"].get<double>() * jm["misfit_scale"].get<double>());
      if (beta != 0) {
        EXPECT_NEAR(jm["beta"].get<double>(), beta, 4 * jm["beta_err"].get<double>() * jm["misfit_scale"].get<double>());
      }
      EXPECT_EQ(jm["residual_re"].size(), 6u);
      EXPECT_LT(jm["reduced_chi2"].get<double>(), 3.0);
    }
    // Each point: its four replicas' mean and their scatter, and the point's omega and k.
    for (const auto& p : j["points"]) {
      EXPECT_EQ(p["ensemble"]["fitted_replicas"], 4u);
      EXPECT_GT(p["ensemble"]["c_err"].get<double>(), 0.0);
      EXPECT_GT(p["omega"].get<double>(), 0.0);
      EXPECT_EQ(p["mean_profile"]["status"], "converged");
    }
  };
  check(0.0, "constant");
  check(0.5, "omega^beta");
}

TEST(StudyResults, OneAxisGivesEachQuantityAgainstIt) {
  const auto dir = fs::temp_directory_path() / "granwave_study_results_sweep";
  fs::remove_all(dir);
  write(dir, "base.toml", "[system]\nparticles = 500\nseed = 7\nwidth_d = 20\n[drive]\nwavelength_d = 20\n");
  const Study st = read_study(write(dir, "amp.toml",
                                    "[study]\nbase = \"base.toml\"\nseeds = 2\n[sweep]\n\"drive.amplitude_d\" = [0.6, 0.2, 0.4]\n"));
  std::mt19937_64 rng(32);
  const auto s = replicas(st, dir / "out", 0.025, 0.01, 0.0, rng);
  const auto j = app::study_results_json(st, s.runs, dir / "out");
  EXPECT_FALSE(j.contains("dispersion_map"));  // the amplitude is no drive frequency or wavelength
  const auto& sw = j["sweep"];
  EXPECT_EQ(sw["axis"], "drive.amplitude_d");
  EXPECT_EQ(sw["values"], nlohmann::json({0.6, 0.2, 0.4}));
  ASSERT_EQ(sw["c"].size(), 3u);
  EXPECT_EQ(sw["c"][1], j["points"][1]["ensemble"]["c"]);
  EXPECT_EQ(sw["D_err"][2], j["points"][2]["ensemble"]["D_err"]);
  // The same synthetic response at every amplitude: per unit amplitude it scales as 1/A,
  // relative to the smallest amplitude's (0.2): 1/3 at 0.6, 1/2 at 0.4, up to the noise.
  EXPECT_DOUBLE_EQ(sw["response_per_amplitude_relative"][1].get<double>(), 1.0);
  EXPECT_NEAR(sw["response_per_amplitude_relative"][0].get<double>(), 1.0 / 3.0, 0.03);
  EXPECT_NEAR(sw["response_per_amplitude_relative"][2].get<double>(), 0.5, 0.05);
  // No run.json here: the packings' pressure is unknown, said as null, not as 0.
  EXPECT_TRUE(sw["pressure"][0].is_null());
  // Each point against the first, seed by seed: D's relative difference as recomputed from
  // the replicas' own fits; none for the unknown pressure.
  const auto& paired = sw["paired"];
  EXPECT_EQ(paired["reference"], 0.6);
  std::map<std::pair<std::size_t, std::int64_t>, double> D;
  for (const auto& r : s.runs) D[{r.point, r.c->system.seed}] = r.primary->D;
  for (std::size_t p = 0; p < 3; ++p) {
    std::vector<double> d;
    for (const std::int64_t seed : {7, 8}) d.push_back(D.at({p, seed}) / D.at({0, seed}) - 1.0);
    EXPECT_EQ(paired["D"]["pairs"][p], 2u);
    EXPECT_NEAR(paired["D"]["difference"][p].get<double>(), 0.5 * (d[0] + d[1]), 1e-15);
    EXPECT_NEAR(paired["D"]["err"][p].get<double>(), 0.5 * std::abs(d[0] - d[1]), 1e-15);
    EXPECT_EQ(paired["pressure"]["pairs"][p], 0u);
  }
  EXPECT_EQ(paired["D"]["difference"][0].get<double>(), 0.0);
}
