// Dominant-mode profiles P(z) and their CSV format (docs/cli.md, "profile_<field>.csv"):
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

// The block profiles behind a profile's block errors (profile_<field>_blocks.csv beside
// profile_<field>.csv), so that anything derived from P(z) can have a block error too (the
// jackknife of granwave fit):
//   # key = value          the profile's header, then `blocks` and `block_periods` (the
//                          periods of each block, spaces between)
//   block,z,re,im          column row; then each block's rows in turn, block 0 first, each
//   ...                    on the profile's heights
// P of block b is the mean over its periods alone; the profile is the period-weighted mean
// of the blocks.
struct ProfileBlocks {
  std::vector<std::pair<std::string, std::string>> meta;  // header, in file order
  std::vector<double> z;                                  // [L], increasing, as the profile's
  std::vector<double> periods;                            // per block (weights of the mean)
  std::vector<std::vector<std::complex<double>>> p;       // [block][height]

  [[nodiscard]] std::size_t blocks() const { return p.size(); }
  // The period-weighted mean of every block but `left_out` (every block for left_out >= blocks()).
  [[nodiscard]] std::vector<std::complex<double>> mean_without(std::size_t left_out) const;
};

// profile_E.csv -> profile_E_blocks.csv (the same folder).
std::filesystem::path blocks_file_for(const std::filesystem::path& profile_file);
// Writes atomically; `meta` must hold the profile's header (blocks and block_periods are set).
void write_profile_blocks_csv(const std::filesystem::path& file, const ProfileBlocks& blocks);
// Reads and validates (at least 2 blocks, each on the same increasing heights, periods > 0
// and one per block, finite values); throws InputError naming the file, line and rule.
ProfileBlocks read_profile_blocks_csv(const std::filesystem::path& file);
// Checks that `blocks` belong to `profile`: the same heights, and the blocks' period-weighted
// mean equal to its P (to 1e-9 of its largest |P|: the numbers round-trip); InputError
// naming both files otherwise (e.g. blocks left from another run).
void check_blocks_match(const ProfileBlocks& blocks, const std::string& blocks_where, const Profile& profile,
                        const std::string& profile_where);

// Shortest decimal text that reads back to exactly v.
std::string format_number(double v);

}  // namespace granwave
