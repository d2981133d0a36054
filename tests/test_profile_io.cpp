// Profile CSV: exact round trip and a clear error for each malformed input.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "granwave/core/errors.hpp"
#include "granwave/core/profile.hpp"

using namespace granwave;
namespace fs = std::filesystem;

namespace {
fs::path write_text(const std::string& name, const std::string& text) {
  const auto p = fs::temp_directory_path() / ("granwave_test_" + name);
  std::ofstream(p) << text;
  return p;
}
std::string error_of(const fs::path& p) {
  try {
    read_profile_csv(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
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

TEST(ProfileCsv, MissingHeaderNumberIsAnInputError) {
  const auto f = write_text("nok.csv", "# omega = 1\nz,re,im,re_err,im_err\n0,1,0,,\n");
  const auto q = read_profile_csv(f);
  EXPECT_THROW((void)q.number("k", f.string()), InputError);
  const auto g = write_text("badk.csv", "# k = abc\nz,re,im,re_err,im_err\n0,1,0,,\n");
  EXPECT_THROW((void)read_profile_csv(g).number("k", g.string()), InputError);
}
