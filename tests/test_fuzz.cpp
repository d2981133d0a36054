// Seeded mutation fuzzing of every reader of user files: case files, profile and block CSVs,
// packings (.gwp and LAMMPS data), checkpoints and fields.nc. Each trial mutates a valid file
// (bit flips, overwritten, deleted, repeated or inserted bytes, truncation, a number replaced
// by an extreme one) and reads it: the reader must accept it or throw InputError (bad input,
// exit 2) — never another exception, an allocation past the file's size, or a crash. The
// seeds (the repository's case files, and files the writers make) are the corpus; the
// mutations are a fixed sequence (seed 1), so a finding reproduces. Run longer with
// GRANWAVE_FUZZ_TRIALS (trials per reader).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <regex>
#include <sstream>
#include <typeinfo>
#include <unistd.h>
#include <string>
#include <vector>

#include "checkpoint.hpp"
#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/dem/packing_io.hpp"
#include "test_packings.hpp"

using namespace granwave;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void spit(const fs::path& f, const std::string& s) {
  std::ofstream out(f, std::ios::binary | std::ios::trunc);
  out << s;
}

// One mutation of `s`.
std::string mutate(std::string s, std::mt19937_64& rng) {
  static const char* extremes[] = {"1e308", "-1e308", "1e-300", "0", "-1", "nan", "inf", "-inf",
                                   "9223372036854775807", "18446744073709551615", "-9223372036854775808",
                                   "2000000000", "1e19", "0.0", "1e15", "\"x\"", ""};
  auto pos = [&](std::size_t n) { return n == 0 ? std::size_t{0} : static_cast<std::size_t>(rng() % n); };
  const int kind = static_cast<int>(rng() % 8);
  switch (kind) {
    case 0:  // flip 1-8 bits
      for (int k = 0, n = 1 + static_cast<int>(rng() % 8); k < n && !s.empty(); ++k) s[pos(s.size())] ^= static_cast<char>(1u << (rng() % 8));
      break;
    case 1:  // overwrite a byte
      if (!s.empty()) s[pos(s.size())] = static_cast<char>(rng() % 256);
      break;
    case 2: {  // delete a range
      const std::size_t a = pos(s.size()), n = 1 + pos(std::min<std::size_t>(64, s.size() - a + 1));
      s.erase(a, n);
      break;
    }
    case 3: {  // repeat a range
      const std::size_t a = pos(s.size()), n = 1 + pos(std::min<std::size_t>(256, s.size() - a + 1));
      s.insert(a, s.substr(a, n));
      break;
    }
    case 4:  // truncate
      s.resize(pos(s.size()));
      break;
    case 5: {  // insert random bytes
      std::string r(1 + pos(16), '\0');
      for (auto& c : r) c = static_cast<char>(rng() % 256);
      s.insert(pos(s.size() + 1), r);
      break;
    }
    default: {  // a number (in the text part) replaced by an extreme one
      static const std::regex number(R"([-+]?[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?)");
      const std::string head = s.substr(0, std::min<std::size_t>(s.size(), 4096));
      std::vector<std::pair<std::size_t, std::size_t>> found;
      for (auto it = std::sregex_iterator(head.begin(), head.end(), number); it != std::sregex_iterator(); ++it)
        found.emplace_back(static_cast<std::size_t>(it->position()), static_cast<std::size_t>(it->length()));
      if (found.empty()) break;
      const auto [a, n] = found[pos(found.size())];
      s.replace(a, n, extremes[pos(std::size(extremes))]);
      break;
    }
  }
  return s;
}

int trials(int fallback) {
  const char* e = std::getenv("GRANWAVE_FUZZ_TRIALS");
  return e ? std::max(1, std::atoi(e)) : fallback;
}

struct Outcomes {
  int accepted = 0, bad_input = 0;
  std::vector<std::string> other;  // what else was thrown, with the trial
};

// `n` mutations of each seed, each written to `file` and read by `read`.
Outcomes fuzz(const std::vector<std::string>& seeds, const fs::path& file, int n,
              const std::function<void(const fs::path&)>& read, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  Outcomes o;
  for (int t = 0; t < n; ++t) {
    std::string m = seeds[static_cast<std::size_t>(t) % seeds.size()];
    for (int k = 0, rounds = 1 + static_cast<int>(rng() % 3); k < rounds; ++k) m = mutate(m, rng);
    spit(file, m);
    try {
      read(file);
      ++o.accepted;
    } catch (const InputError&) {
      ++o.bad_input;
    } catch (const std::exception& e) {
      o.other.push_back("trial " + std::to_string(t) + ": " + typeid(e).name() + ": " + e.what());
    }
  }
  return o;
}

void expect_only_bad_input(const char* reader, const Outcomes& o, int n) {
  std::fprintf(stderr, "[fuzz] %-16s %5d trials: %5d accepted, %5d bad input, %zu other\n", reader, n, o.accepted,
               o.bad_input, o.other.size());
  EXPECT_EQ(o.accepted + o.bad_input + static_cast<int>(o.other.size()), n);
  EXPECT_GT(o.bad_input, n / 10) << reader << ": the mutations should break most files";
  for (const auto& w : o.other) ADD_FAILURE() << reader << ": " << w;
}

dem::Packing tiny_packing() {
  dem::Packing p;
  p.width = 6;
  p.z_bot = 0;
  p.z_top = 4;
  for (int i = 0; i < 6; ++i) {
    add(p, 0.5 + i, 0, 0, 0, 0.5, dem::kBottomWall);
    add(p, 0.5 + i, 4, 0, 0, 0.5, dem::kTopWall);
  }
  for (int i = 0; i < 5; ++i) add(p, 0.7 + i * 1.1, 1.5 + 0.3 * (i % 2), 0.01 * i, -0.02, 0.48, dem::kMobile, 0.1);
  return p;
}

fs::path scratch(const char* name) {
  const auto d = fs::temp_directory_path() / ("granwave_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

}  // namespace

TEST(Fuzz, CaseFiles) {
  const fs::path src = GRANWAVE_SOURCE_DIR;
  const std::vector<std::string> seeds{slurp(src / "cases/quick.toml"), slurp(src / "cases/letter/fig3.toml"),
                                       slurp(src / "cases/letter/fig4c_15hz.toml")};
  const int n = trials(600);
  const auto o = fuzz(seeds, scratch("case.toml"), n, [](const fs::path& f) { (void)read_case(f); });
  expect_only_bad_input("case file", o, n);
}

TEST(Fuzz, ProfileAndBlockCsv) {
  Profile p;
  p.meta = {{"omega", "1"}, {"k", "6.283185307179586"}, {"field", "E"}, {"source", "dem"}};
  ProfileBlocks b;
  b.meta = p.meta;
  for (int i = 0; i < 12; ++i) {
    const double z = 0.05 * i;
    p.z.push_back(z);
    p.p.emplace_back(std::cos(6 * z), std::sin(6 * z));
    p.err.emplace_back(0.01, 0.02);
  }
  b.z = p.z;
  for (int k = 0; k < 3; ++k) {
    b.p.push_back(p.p);
    b.periods.push_back(10);
  }
  const auto pf = scratch("profile_E.csv"), bf = scratch("profile_E_blocks.csv");
  write_profile_csv(pf, p);
  write_profile_blocks_csv(bf, b);
  const std::vector<std::string> ps{slurp(pf)}, bs{slurp(bf)};
  const int n = trials(400);
  expect_only_bad_input("profile csv", fuzz(ps, scratch("m_profile.csv"), n, [](const fs::path& f) { (void)read_profile_csv(f); }), n);
  expect_only_bad_input("blocks csv", fuzz(bs, scratch("m_blocks.csv"), n, [](const fs::path& f) { (void)read_profile_blocks_csv(f); }), n);
}

TEST(Fuzz, Packings) {
  const auto p = tiny_packing();
  const auto gwp = scratch("p.gwp"), data = scratch("p.data");
  dem::write_packing(gwp, p);
  dem::write_lammps_data(data, p);
  ASSERT_EQ(dem::read_packing(gwp).size(), p.size());
  ASSERT_EQ(dem::read_lammps_data(data).size(), p.size());
  const int n = trials(400);
  expect_only_bad_input(".gwp", fuzz({slurp(gwp)}, scratch("m.gwp"), n, [](const fs::path& f) { (void)dem::read_any_packing(f); }), n);
  expect_only_bad_input("LAMMPS data", fuzz({slurp(data)}, scratch("m.data"), n, [](const fs::path& f) { (void)dem::read_any_packing(f); }), n);
}

TEST(Fuzz, Checkpoints) {
  dem::Checkpoint c;
  c.case_text = slurp(fs::path(GRANWAVE_SOURCE_DIR) / "cases/quick.toml");
  c.step = 4096;
  c.time = 2.7;
  c.windows = 64;
  c.frames_crc = 12345;
  for (auto* v : {&c.st.x, &c.st.z, &c.st.vx, &c.st.vz, &c.st.w, &c.st.fx, &c.st.fz, &c.st.tq, &c.st.xb, &c.st.zb})
    v->assign(40, 0.25);
  const auto f = scratch("checkpoint.bin");
  dem::write_checkpoint(f, c);
  ASSERT_EQ(dem::read_checkpoint(f).st.x.size(), 40u);
  const int n = trials(400);
  const auto o = fuzz({slurp(f)}, scratch("m_checkpoint.bin"), n, [](const fs::path& g) { (void)dem::read_checkpoint(g); });
  expect_only_bad_input("checkpoint", o, n);
  // A checkpoint's every byte is covered: none of the mutations is accepted but by chance of
  // a mutation that changes nothing (a repeated empty range).
  EXPECT_LE(o.accepted, n / 50);
}

TEST(Fuzz, FieldsFiles) {
  FieldsLayout lay;
  lay.x = {0.0, 0.25, 0.5, 0.75};
  lay.z = {0.1, 0.2, 0.3};
  lay.fields = {{"E", "elastic energy", "m g d"}, {"T", "temperature", "(m g d)^2"}};
  lay.attributes = {{"omega", 1.0}, {"k", 6.283185307179586}, {"windows_per_period", std::int64_t{4}},
                    {"periods", std::int64_t{2}}, {"discard_periods", std::int64_t{0}}, {"blocks", std::int64_t{2}}};
  const auto f = scratch("fields.nc");
  {
    FieldsWriter w(f, lay);
    std::vector<double> a(12, 1.0), b(12, 2.0);
    for (int t = 0; t < 8; ++t) w.append(0.25 * t, 0.25 * (t + 1), {a.data(), b.data()});
    w.close();
  }
  const int n = trials(200);
  const auto o = fuzz({slurp(f)}, scratch("m_fields.nc"), n, [](const fs::path& g) {
    FieldsReader r(g);
    std::vector<double> frame;
    for (const auto& spec : r.fields())
      for (std::size_t t = 0; t < r.time().size(); ++t) r.read_frame(spec.name, t, frame);
  });
  expect_only_bad_input("fields.nc", o, n);
}
