// Profile CSV: exact round trip and a clear error for each malformed input. fields.nc: neither
// writing nor reading it grows the resident size with the number of frames. release_free_memory
// hands freed heap pages back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "granwave/core/errors.hpp"
#include "granwave/core/format.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/memory.hpp"
#include "granwave/core/profile.hpp"

using namespace granwave;
namespace fs = std::filesystem;
using cplx = std::complex<double>;

namespace {
fs::path write_text(const std::string& name, const std::string& text) {
  const auto p = fs::temp_directory_path() / ("granwave_test_" + name);
  std::ofstream(p) << text;
  return p;
}
// The InputError message f throws, or "" if it throws none.
template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
std::string error_of(const fs::path& p) {
  return message_of([&] { read_profile_csv(p); });
}
// This process's resident set size now, in bytes (Linux: /proc/self/status).
double resident_bytes() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) {
      std::istringstream v(line.substr(6));
      double kb = 0;
      v >> kb;
      return kb * 1024.0;
    }
  return -1;
}
}  // namespace

TEST(ProfileCsv, RoundTripIsExact) {
  Profile p;
  p.set("field", "E");
  p.set("omega", 1.0);
  p.set("k", 6.283185307179586);
  for (int j = 0; j < 17; ++j) {
    p.z.push_back(j * 0.1 / 3.0);
    p.p.emplace_back(std::sin(j * 0.7) / 3.0, std::cos(j * 1.3) * 1e-7);
    p.err.emplace_back(1e-3 / (j + 1), 2e-3 / (j + 1));
  }
  const auto f = fs::temp_directory_path() / "granwave_test_roundtrip.csv";
  write_profile_csv(f, p);
  const auto q = read_profile_csv(f);
  ASSERT_EQ(q.z.size(), p.z.size());
  for (std::size_t j = 0; j < p.z.size(); ++j) {
    EXPECT_EQ(q.z[j], p.z[j]);
    EXPECT_EQ(q.p[j], p.p[j]);
    EXPECT_EQ(q.err[j], p.err[j]);
  }
  EXPECT_EQ(q.number("k", "f"), 6.283185307179586);
  EXPECT_EQ(*q.get("field"), "E");
}

TEST(ProfileCsv, ErrorColumnsMayBeEmpty) {
  const auto f = write_text("noerr.csv", "# omega = 1\n# k = 0\nz,re,im,re_err,im_err\n0,1,0,,\n0.1,0.5,0.1,,\n");
  const auto q = read_profile_csv(f);
  EXPECT_FALSE(q.has_errors());
  EXPECT_EQ(q.z.size(), 2u);
}

TEST(ProfileCsv, MalformedInputsNameFileLineAndRule) {
  EXPECT_NE(error_of("/nonexistent.csv").find("cannot open"), std::string::npos);
  auto f = write_text("nohdr.csv", "# omega = 1\n0,1,0\n");
  EXPECT_NE(error_of(f).find(f.string() + ":2"), std::string::npos);
  f = write_text("nan.csv", "z,re,im,re_err,im_err\n0,nan,0,,\n");
  EXPECT_NE(error_of(f).find("finite number"), std::string::npos);
  f = write_text("order.csv", "z,re,im,re_err,im_err\n0.2,1,0,,\n0.1,1,0,,\n");
  EXPECT_NE(error_of(f).find("z must increase"), std::string::npos);
  f = write_text("mixed.csv", "z,re,im,re_err,im_err\n0,1,0,0.1,0.1\n0.1,1,0,,\n");
  EXPECT_NE(error_of(f).find("every row or in none"), std::string::npos);
  f = write_text("half.csv", "z,re,im,re_err,im_err\n0,1,0,0.1,\n");
  EXPECT_NE(error_of(f).find("both re_err and im_err"), std::string::npos);
  f = write_text("empty.csv", "# omega = 1\nz,re,im,re_err,im_err\n");
  EXPECT_NE(error_of(f).find("no data rows"), std::string::npos);
  f = write_text("missing.csv", "z,re,im,re_err,im_err\n0,1,,,\n");
  EXPECT_NE(error_of(f).find("z, re and im are required"), std::string::npos);
}

// Columns are matched by their names in order (the error columns swapped would be read as each
// other), and a header key given twice is an error (a second omega would silently win).
TEST(ProfileCsv, ColumnsAreMatchedByNameAndAHeaderKeyOnce) {
  auto f = write_text("swapped.csv", "# omega = 1\nz,re,im,im_err,re_err\n0,1,0,0.1,0.2\n");
  EXPECT_NE(error_of(f).find(f.string() + ":2"), std::string::npos) << error_of(f);
  EXPECT_NE(error_of(f).find("these names in this order"), std::string::npos);
  f = write_text("renamed.csv", "# omega = 1\nz,re,imaginary,foo,bar\n0,1,0,0.1,0.2\n");
  EXPECT_NE(error_of(f).find("these names in this order"), std::string::npos) << error_of(f);
  f = write_text("twice.csv", "# omega = 1\n# omega = 2\nz,re,im,re_err,im_err\n0,1,0,,\n");
  EXPECT_NE(error_of(f).find(f.string() + ":2: omega = 2: the header gives this key twice"), std::string::npos)
      << error_of(f);
  f = write_text("spaced.csv", "# omega = 1\nz, re, im\n0,1,0\n");
  EXPECT_EQ(error_of(f), "");
  EXPECT_EQ(read_profile_csv(f).p.size(), 1u);
}

TEST(ProfileCsv, MissingHeaderNumberIsAnInputError) {
  const auto f = write_text("nok.csv", "# omega = 1\nz,re,im,re_err,im_err\n0,1,0,,\n");
  const auto q = read_profile_csv(f);
  EXPECT_THROW((void)q.number("k", f.string()), InputError);
  const auto g = write_text("badk.csv", "# k = abc\nz,re,im,re_err,im_err\n0,1,0,,\n");
  EXPECT_THROW((void)read_profile_csv(g).number("k", g.string()), InputError);
}

namespace {
std::string blocks_error_of(const fs::path& p) {
  return message_of([&] { read_profile_blocks_csv(p); });
}
const std::string kBlocksHead = "# omega = 1\n# block_periods = 2 3\nblock,z,re,im\n";
}  // namespace

TEST(ProfileBlocksCsv, RoundTripIsExactAndTheMeanIsPeriodWeighted) {
  ProfileBlocks b;
  b.meta = {{"field", "E"}, {"omega", "1"}, {"k", "6.283185307179586"}};
  b.z = {0.0, 0.1 / 3.0, 0.2};
  b.periods = {24, 23, 24};
  for (int k = 0; k < 3; ++k) {
    b.p.emplace_back();
    for (int j = 0; j < 3; ++j) b.p.back().emplace_back(std::sin(j + 0.3 * k) / 7.0, std::cos(j * k) * 1e-9);
  }
  const auto f = fs::temp_directory_path() / "granwave_test_blocks.csv";
  write_profile_blocks_csv(f, b);
  const auto q = read_profile_blocks_csv(f);
  ASSERT_EQ(q.blocks(), 3u);
  EXPECT_EQ(q.z, b.z);
  EXPECT_EQ(q.periods, b.periods);
  EXPECT_EQ(q.p, b.p);
  Profile h;
  h.meta = q.meta;
  EXPECT_EQ(*h.get("field"), "E");
  EXPECT_EQ(*h.get("blocks"), "3");
  EXPECT_EQ(*h.get("block_periods"), "24 23 24");
  // The mean without block 1 weighs blocks 0 and 2 equally; the full mean by 24 : 23 : 24.
  const auto m1 = q.mean_without(1), m = q.mean_without(3);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(std::abs(m1[j] - 0.5 * (b.p[0][j] + b.p[2][j])), 0.0, 1e-16);
    EXPECT_NEAR(std::abs(m[j] - (24.0 * b.p[0][j] + 23.0 * b.p[1][j] + 24.0 * b.p[2][j]) / 71.0), 0.0, 1e-16);
  }
  EXPECT_EQ(blocks_file_for("/a/b/profile_E.csv"), fs::path("/a/b/profile_E_blocks.csv"));
}

TEST(ProfileBlocksCsv, MalformedInputsNameFileLineAndRule) {
  EXPECT_NE(blocks_error_of("/nonexistent_blocks.csv").find("cannot open"), std::string::npos);
  const struct {
    const char* name;
    std::string text, message;
  } cases[] = {
      {"b_cols.csv", "# block_periods = 1 1\nz,re,im\n", "expected the column row 'block,z,re,im'"},
      {"b_one.csv", kBlocksHead + "0,0,1,0\n0,0.1,1,0\n", "at least 2 blocks"},
      {"b_skip.csv", kBlocksHead + "0,0,1,0\n2,0,1,0\n", "b_skip.csv:5: block = 2: blocks are numbered 0, 1, ..."},
      {"b_short.csv", kBlocksHead + "0,0,1,0\n0,0.1,1,0\n1,0,1,0\n", "the last block has 1 heights, block 0 has 2"},
      {"b_z.csv", kBlocksHead + "0,0,1,0\n0,0.1,1,0\n1,0,1,0\n1,0.2,1,0\n", "block 0's heights"},
      {"b_order.csv", kBlocksHead + "0,0.1,1,0\n0,0,1,0\n1,0.1,1,0\n1,0,1,0\n", "z must increase"},
      {"b_nan.csv", kBlocksHead + "0,0,nan,0\n1,0,1,0\n", "finite number"},
      {"b_cells.csv", kBlocksHead + "0,0,1\n1,0,1,0\n", "4 columns"},
      {"b_noper.csv", "block,z,re,im\n0,0,1,0\n1,0,1,0\n", "block_periods"},
      {"b_count.csv", "# block_periods = 2 3 4\nblock,z,re,im\n0,0,1,0\n1,0,1,0\n", "one number per block (2 blocks"},
      {"b_zero.csv", "# block_periods = 2 0\nblock,z,re,im\n0,0,1,0\n1,0,1,0\n", "> 0"},
  };
  for (const auto& c : cases) {
    const auto f = write_text(c.name, c.text);
    const auto m = blocks_error_of(f);
    EXPECT_NE(m.find(c.message), std::string::npos) << c.name << ": " << m;
    EXPECT_NE(m.find(f.string()), std::string::npos) << c.name << ": " << m;
  }
}

TEST(ProfileBlocksCsv, BlocksOfAnotherProfileAreRefused) {
  ProfileBlocks b;
  b.z = {0.0, 0.1};
  b.periods = {1, 3};
  b.p = {{{1.0, 0.0}, {0.0, 1.0}}, {{3.0, 0.0}, {0.0, -1.0}}};
  Profile p;
  p.z = b.z;
  p.p = {{2.5, 0.0}, {0.0, -0.5}};  // (1 b0 + 3 b1) / 4
  EXPECT_NO_THROW(check_blocks_match(b, "blocks.csv", p, "profile.csv"));
  auto message = [&](const Profile& q) { return message_of([&] { check_blocks_match(b, "blocks.csv", q, "profile.csv"); }); };
  Profile other = p;
  other.p[1] += cplx(0.0, 1e-6);  // another run's profile
  EXPECT_NE(message(other).find("another run's or another field's blocks"), std::string::npos);
  EXPECT_NE(message(other).find("blocks.csv"), std::string::npos);
  Profile moved = p;
  moved.z[1] = 0.11;
  EXPECT_NE(message(moved).find("heights of profile.csv"), std::string::npos);
  Profile longer = p;
  longer.z.push_back(0.2);
  longer.p.emplace_back(0.0, 0.0);
  EXPECT_NE(message(longer).find("heights of profile.csv"), std::string::npos);
}

TEST(FieldsFile, NeitherWritingNorReadingKeepsFramesInMemory) {
  // A DEM run streams its windows into fields.nc after the loop; a letter-scale run writes
  // 3,200 frames of 7 fields on 64 x 64 cells (735 MB). netCDF's default chunk cache (16 MB
  // per variable) would keep the last 16 MB of each field resident until close, so the
  // writer's resident size would grow with the run up to ~115 MB. Here 320 frames (73 MB,
  // 10.5 MB per field, all of which that cache would have kept) may add at most 8 MB, in
  // writing and in reading them all back (exactly).
  const std::size_t nx = 64, nz = 64, nt = 320;
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j) lay.z.push_back(0.01 * static_cast<double>(j));
  for (const char* name : {"E", "T", "K", "F", "sxx", "sxz", "szz"}) lay.fields.push_back({name, "test", "1"});
  lay.attributes = {{"origin", std::string("synthetic")}};
  const auto dir = fs::temp_directory_path() / "granwave_test_fields_memory";
  fs::create_directories(dir);
  std::vector<std::vector<double>> frame(lay.fields.size(), std::vector<double>(nx * nz));
  auto fill = [&](std::size_t t) {
    for (std::size_t f = 0; f < frame.size(); ++f)
      for (std::size_t c = 0; c < nx * nz; ++c)
        frame[f][c] = static_cast<double>(t) + 1e-3 * static_cast<double>(f) + 1e-7 * static_cast<double>(c);
  };
  std::vector<const double*> ptrs;
  for (const auto& f : frame) ptrs.push_back(f.data());
  double before = 0, after = 0;
  {
    FieldsWriter out(dir / "fields.nc", lay);
    for (std::size_t t = 0; t < nt; ++t) {
      if (t == 8) before = resident_bytes();  // the library's own set-up is behind us
      fill(t);
      out.append(static_cast<double>(t), static_cast<double>(t + 1), ptrs);
    }
    after = resident_bytes();
    out.close();
  }
  ASSERT_GT(before, 0) << "no VmRSS in /proc/self/status";
  EXPECT_LT(after - before, 8.0 * 1024 * 1024) << "resident size grew by " << (after - before) / 1048576 << " MB";
  // Reading every frame in order (as the analysis does) keeps none of them either.
  FieldsReader in(dir / "fields.nc");
  ASSERT_EQ(in.time().size(), nt);
  std::vector<double> got;
  for (std::size_t t = 0; t < nt; ++t) {
    if (t == 8) before = resident_bytes();
    fill(t);
    for (std::size_t f = 0; f < frame.size(); ++f) {
      in.read_frame(lay.fields[f].name, t, got);
      ASSERT_EQ(got, frame[f]) << lay.fields[f].name << " frame " << t;
    }
  }
  after = resident_bytes();
  EXPECT_LT(after - before, 8.0 * 1024 * 1024) << "reading: resident size grew by " << (after - before) / 1048576 << " MB";
  fs::remove_all(dir);
}

// 128 MB in 64 KB blocks (below glibc's mmap threshold: from the heap), all freed but the last,
// which pins the heap's top so that free() alone cannot shrink it: the freed pages stay
// resident until release_free_memory, which must return most of them. (It did nothing when its
// file tested __GLIBC__ before any libc header had defined it.)
TEST(Memory, ReleaseFreeMemoryHandsFreedHeapPagesBack) {
#ifdef __GLIBC__
  constexpr std::size_t block = 64 * 1024, count = 2048;
  std::vector<char*> blocks;
  for (std::size_t i = 0; i < count; ++i) {
    blocks.push_back(static_cast<char*>(std::malloc(block)));
    ASSERT_NE(blocks.back(), nullptr);
    for (std::size_t b = 0; b < block; b += 4096) blocks.back()[b] = 1;  // resident
  }
  for (std::size_t i = 0; i + 1 < count; ++i) std::free(blocks[i]);
  const double before = resident_bytes();
  release_free_memory();
  const double after = resident_bytes();
  std::free(blocks.back());
  EXPECT_GT(before - after, 100e6) << "resident " << before / 1e6 << " MB before, " << after / 1e6 << " after";
#else
  GTEST_SKIP() << "not glibc: release_free_memory is a no-op";
#endif
}

TEST(Format, AValueWithItsErrorRoundedToTheErrorsTwoDigits) {
  EXPECT_EQ(with_error(0.5400645231078186, 0.00106), "0.5401 ± 0.0011");
  EXPECT_EQ(with_error(0.78001, 0.0074), "0.7800 ± 0.0074");  // the trailing zero is a digit
  EXPECT_EQ(with_error(1.0689882, 0.0788), "1.069 ± 0.079");
  EXPECT_EQ(with_error(0.0996, 0.0996), "0.10 ± 0.10");        // rounds up to the next digit
  EXPECT_EQ(with_error(-1.868, 0.25), "-1.87 ± 0.25");
  EXPECT_EQ(with_error(12345.6, 123), "12350 ± 120");
  EXPECT_EQ(with_error(5.4012e-5, 1.1e-7), "(5.401 ± 0.011)e-05");
  EXPECT_EQ(with_error(3.2e7, 4.1e5), "(3.200 ± 0.041)e+07");
  EXPECT_EQ(with_error(0.041, 0.0), "0.041");  // no error: six digits
  EXPECT_EQ(with_error(0.041, std::nan("")), "0.041");
}
