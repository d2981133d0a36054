// Study files (core/study.hpp): the points a grid or a zip of axes makes with their replicas
// over seeds, and one test per rule of the file, each checking that the message names the
// study file, the key or axis, and the value.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "granwave/core/errors.hpp"
#include "granwave/core/study.hpp"

using namespace granwave;
namespace fs = std::filesystem;

namespace {
fs::path dir() {
  static const fs::path d = [] {
    auto p = fs::temp_directory_path() / "granwave_study_test";
    fs::create_directories(p);
    std::ofstream(p / "base.toml") << "[system]\nparticles = 500\nseed = 7\nwidth_d = 20\n[drive]\nwavelength_d = 20\n";
    return p;
  }();
  return d;
}
fs::path study(const std::string& name, const std::string& text) {
  const auto f = dir() / name;
  std::ofstream(f) << text;
  return f;
}
// The one message of a study that must fail, and that it names `key` and `value` and says `rule`.
void expect_problem(const std::string& text, const std::string& key, const std::string& value, const std::string& rule) {
  const auto f = study("bad.toml", text);
  try {
    (void)read_study(f);
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(f.string()), std::string::npos) << m;
    EXPECT_NE(m.find(key), std::string::npos) << m;
    EXPECT_NE(m.find(value), std::string::npos) << m;
    EXPECT_NE(m.find(rule), std::string::npos) << m;
  }
}
}  // namespace

TEST(Study, AGridMakesEveryCombinationWithItsSeeds) {
  const auto f = study("grid.toml",
                       "[study]\nbase = \"base.toml\"\nseeds = 3\n[sweep]\n\"drive.frequency_hz\" = [15, 30]\n"
                       "\"drive.amplitude_d\" = [0.1, 0.3, 0.6]\n");
  ASSERT_TRUE(is_study_file(f));
  EXPECT_FALSE(is_study_file(dir() / "base.toml"));
  const Study st = read_study(f);
  EXPECT_EQ(st.axes, (std::vector<std::string>{"drive.frequency_hz", "drive.amplitude_d"}));  // the file's order
  ASSERT_EQ(st.points.size(), 6u);
  EXPECT_EQ(st.runs(), 18u);
  // The last axis fastest.
  EXPECT_EQ(st.points[1].name, "p01");
  EXPECT_EQ(st.points[1].parameters[0].second, "15");
  EXPECT_EQ(st.points[1].parameters[1].second, "0.3");
  EXPECT_EQ(st.points[5].parameters[0].second, "30");
  for (const auto& pt : st.points) {
    ASSERT_EQ(pt.replicas.size(), 3u);
    for (std::size_t r = 0; r < 3; ++r) {
      EXPECT_EQ(pt.replicas[r].system.seed, 7 + static_cast<std::int64_t>(r));  // the base's seed + r
      EXPECT_EQ(pt.replicas[r].system.particles, 500);                         // the base's, kept
    }
  }
  EXPECT_DOUBLE_EQ(st.points[4].replicas[0].drive.frequency_hz, 30.0);
  EXPECT_DOUBLE_EQ(st.points[4].replicas[0].drive.amplitude_d, 0.3);
  EXPECT_NE(st.points[4].replicas[2].source.find("p04, drive.frequency_hz = 30, drive.amplitude_d = 0.3, seed 9"),
            std::string::npos)
      << st.points[4].replicas[2].source;
}

TEST(Study, AZipTakesTheAxesValuesTogether) {
  const Study st = read_study(study("zip.toml",
                                    "[study]\nbase = \"base.toml\"\ncombine = \"zip\"\n[sweep]\n"
                                    "\"drive.frequency_hz\" = [15, 30, 60]\n\"sampling.windows_per_period\" = [8, 16, 32]\n"));
  ASSERT_EQ(st.points.size(), 3u);
  EXPECT_EQ(st.seeds, 1);
  EXPECT_DOUBLE_EQ(st.points[2].replicas[0].drive.frequency_hz, 60.0);
  EXPECT_EQ(st.points[2].replicas[0].sampling.windows_per_period, 32);
  // No axes: the base alone, over its seeds.
  const Study seeds = read_study(study("seeds.toml", "[study]\nbase = \"base.toml\"\nseeds = 2\n"));
  ASSERT_EQ(seeds.points.size(), 1u);
  EXPECT_EQ(seeds.runs(), 2u);
}

TEST(Study, EachRuleNamesTheFileTheKeyAndTheValue) {
  const std::string head = "[study]\nbase = \"base.toml\"\n";
  expect_problem(head + "colour = 1\n", "study.colour", "1", "unknown key");
  expect_problem(head + "seeds = 0\n", "study.seeds", "0", "from 1 to 1000");
  expect_problem(head + "seeds = 2.5\n", "study.seeds", "2.5", "integer");
  expect_problem(head + "combine = \"all\"\n", "study.combine", "\"all\"", "\"grid\" or \"zip\"");
  expect_problem("[study]\nseeds = 2\n", "study.base", "", "is required");
  expect_problem("[study]\nbase = \"nothere.toml\"\n", "study.base", "nothere.toml", "no such case file");
  expect_problem("[sweep]\n\"drive.frequency_hz\" = [15]\n", "[study]", "", "needs a [study] table");
  expect_problem(head + "[extra]\nx = 1\n", "[extra]", "", "unknown section");
  expect_problem(head + "[sweep]\n\"drive.colour\" = [1]\n", "sweep.drive.colour", "", "is not a case key");
  expect_problem(head + "[sweep]\nfrequency = [1]\n", "sweep.frequency", "", "section.key");
  expect_problem(head + "[sweep]\n\"system.seed\" = [1, 2]\n", "sweep.system.seed", "", "study.seeds");
  expect_problem(head + "[sweep]\n\"drive.frequency_hz\" = 30\n", "sweep.drive.frequency_hz", "30", "an array");
  expect_problem(head + "[sweep]\n\"drive.frequency_hz\" = []\n", "sweep.drive.frequency_hz", "", "an array of 1 to");
  expect_problem(head + "combine = \"zip\"\n[sweep]\n\"drive.frequency_hz\" = [15, 30]\n\"drive.amplitude_d\" = [0.1]\n",
                 "sweep.drive.amplitude_d", "1 values", "as many values as drive.frequency_hz (2)");
  // A value its key refuses: the point, the axis and the value, and the key's own rule.
  expect_problem(head + "[sweep]\n\"drive.amplitude_d\" = [0.3, -0.6]\n", "p01, drive.amplitude_d = -0.6", "-0.6", "> 0");
  expect_problem(head + "[sweep]\n\"drive.frequency_hz\" = [\"fast\"]\n", "drive.frequency_hz", "\"fast\"", "number");
}
