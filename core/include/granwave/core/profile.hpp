// Dominant-mode profiles P(z) and their CSV format (INTERFACE.md "profile_<field>.csv"):
//   # key = value          header lines; at least omega, k, field, source
//   z,re,im,re_err,im_err  column row; z in L from the driven wall's inner envelope
//   ...                    one row per height; the error columns may be empty
#pragma once

#include <complex>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace granwave {

struct Profile {
  std::vector<std::pair<std::string, std::string>> meta;  // header, in file order
  std::vector<double> z;                                  // [L], increasing
  std::vector<std::complex<double>> p;                    // P(z)
  std::vector<std::complex<double>> err;                  // block standard errors; empty if none

  [[nodiscard]] std::optional<std::string> get(const std::string& key) const;
  void set(const std::string& key, const std::string& value);
  void set(const std::string& key, double value);
  // A required numeric header value; throws InputError naming `where` if absent or malformed.
  [[nodiscard]] double number(const std::string& key, const std::string& where) const;
  [[nodiscard]] bool has_errors() const { return !err.empty(); }
};

// Writes atomically. Numbers are printed to round-trip exactly.
void write_profile_csv(const std::filesystem::path& file, const Profile& profile);
// Reads and validates (monotone z, finite values, complete rows); throws InputError.
Profile read_profile_csv(const std::filesystem::path& file);

// Shortest decimal text that reads back to exactly v.
std::string format_number(double v);

}  // namespace granwave
