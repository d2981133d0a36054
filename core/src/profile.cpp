#include "granwave/core/profile.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"

namespace granwave {

std::string format_number(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return std::string(buf, res.ptr);
}

std::optional<std::string> Profile::get(const std::string& key) const {
  for (const auto& [k, v] : meta)
    if (k == key) return v;
  return std::nullopt;
}

void Profile::set(const std::string& key, const std::string& value) {
  for (auto& [k, v] : meta)
    if (k == key) {
      v = value;
      return;
    }
  meta.emplace_back(key, value);
}

void Profile::set(const std::string& key, double value) { set(key, format_number(value)); }

double Profile::number(const std::string& key, const std::string& where) const {
  auto v = get(key);
  if (!v) throw InputError({{where, key, "", "the header must give '# " + key + " = <number>'"}});
  double x = 0.0;
  auto [ptr, ec] = std::from_chars(v->data(), v->data() + v->size(), x);
  if (ec != std::errc() || ptr != v->data() + v->size() || !std::isfinite(x))
    throw InputError({{where, key, *v, "must be a finite number"}});
  return x;
}

void write_profile_csv(const std::filesystem::path& file, const Profile& prof) {
  // The column row first, the '# key = value' header after it: numpy.genfromtxt(names=True,
  // comments='#') takes its names from the first line, and pandas (comment='#') and granwave
  // read the header lines wherever they stand.
  std::ostringstream os;
  os << "z,re,im,re_err,im_err\n";
  for (const auto& [k, v] : prof.meta) os << "# " << k << " = " << v << "\n";
  for (std::size_t i = 0; i < prof.z.size(); ++i) {
    os << format_number(prof.z[i]) << ',' << format_number(prof.p[i].real()) << ','
       << format_number(prof.p[i].imag()) << ',';
    if (prof.has_errors())
      os << format_number(prof.err[i].real()) << ',' << format_number(prof.err[i].imag());
    else
      os << ',';
    os << '\n';
  }
  write_file_atomic(file, os.str());
}

namespace {
std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}
// A whole cell read as a finite number.
bool parse_number(const std::string& s, double& v) {
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && ptr == s.data() + s.size() && std::isfinite(v);
}

// The lines of a profile-like CSV: '# key = value' header lines into `header`, blank lines
// skipped, the column row checked by `columns_ok` (InputError with `columns_rule` otherwise),
// then each data row handed to `row` with its "file:line", its text and its trimmed cells (a
// trailing comma gives an empty last cell). Returns whether a column row was seen.
bool read_csv_rows(std::istream& in, const std::string& where, Profile& header,
                   const std::function<bool(const std::string&)>& columns_ok, const std::string& columns_rule,
                   const std::function<void(const std::string&, const std::string&, std::vector<std::string>&)>& row) {
  std::string line;
  bool columns_seen = false;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const std::string at = where + ":" + std::to_string(lineno);
    if (t[0] == '#') {
      const auto eq = t.find('=');
      if (eq != std::string::npos) {
        const std::string key = trim(t.substr(1, eq - 1));
        // (a second line would silently override the first: an omega twice doubles c)
        if (header.get(key)) throw InputError({{at, key, trim(t.substr(eq + 1)), "the header gives this key twice"}});
        header.set(key, trim(t.substr(eq + 1)));
      }
      continue;
    }
    if (!columns_seen) {
      if (!columns_ok(t)) throw InputError({{at, "", t, columns_rule}});
      columns_seen = true;
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(t);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
    if (t.back() == ',') cells.emplace_back();
    row(at, t, cells);
  }
  return columns_seen;
}
}  // namespace

Profile read_profile_csv(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file);
  if (!in) throw InputError({{where, "", "", "cannot open the profile file"}});
  Profile prof;
  int with_err = -1;  // unknown until the first data row
  auto row = [&](const std::string& at, const std::string& t, std::vector<std::string>& cells) {
    while (cells.size() < 5) cells.emplace_back();
    if (cells.size() > 5) throw InputError({{at, "", t, "a row has at most 5 columns"}});
    double v[5] = {0, 0, 0, 0, 0};
    bool present[5] = {false, false, false, false, false};
    for (int c = 0; c < 5; ++c) {
      const auto& s = cells[static_cast<std::size_t>(c)];
      if (s.empty()) continue;
      if (!parse_number(s, v[c]))
        throw InputError({{at, "column " + std::to_string(c + 1), s, "must be a finite number"}});
      present[c] = true;
    }
    if (!present[0] || !present[1] || !present[2])
      throw InputError({{at, "", t, "z, re and im are required in every row"}});
    const int e = present[3] && present[4] ? 1 : (!present[3] && !present[4] ? 0 : 2);
    if (e == 2) throw InputError({{at, "", t, "give both re_err and im_err, or neither"}});
    if (with_err == -1) with_err = e;
    if (e != with_err)
      throw InputError({{at, "", t, "error columns must be given in every row or in none"}});
    if (!prof.z.empty() && !(v[0] > prof.z.back()))
      throw InputError({{at, "z", cells[0], "z must increase from row to row"}});
    if (e == 1 && (v[3] < 0 || v[4] < 0))
      throw InputError({{at, "re_err/im_err", cells[3] + "," + cells[4], "errors must be >= 0"}});
    prof.z.push_back(v[0]);
    prof.p.emplace_back(v[1], v[2]);
    if (e == 1) prof.err.emplace_back(v[3], v[4]);
  };
  const bool header_seen = read_csv_rows(
      in, where, prof,
      [](const std::string& t) {  // columns matched by name, not by prefix or position
        std::string names;
        for (const char ch : t)
          if (ch != ' ' && ch != '\t') names += ch;
        return names == "z,re,im,re_err,im_err" || names == "z,re,im";
      },
      "expected the column row 'z,re,im,re_err,im_err' (or 'z,re,im' without errors), these names in this order", row);
  if (!header_seen) throw InputError({{where, "", "", "no column row 'z,re,im,re_err,im_err'"}});
  if (prof.z.empty()) throw InputError({{where, "", "", "the profile has no data rows"}});
  return prof;
}

std::vector<std::complex<double>> ProfileBlocks::mean_without(std::size_t left_out) const {
  std::vector<std::complex<double>> m(z.size(), {0.0, 0.0});
  double total = 0;
  for (std::size_t b = 0; b < p.size(); ++b) {
    if (b == left_out) continue;
    total += periods[b];
    for (std::size_t j = 0; j < z.size(); ++j) m[j] += periods[b] * p[b][j];
  }
  for (auto& v : m) v /= total;
  return m;
}

std::filesystem::path blocks_file_for(const std::filesystem::path& profile_file) {
  auto f = profile_file;
  return f.replace_filename(profile_file.stem().string() + "_blocks" + profile_file.extension().string());
}

void write_profile_blocks_csv(const std::filesystem::path& file, const ProfileBlocks& blocks) {
  Profile header;
  header.meta = blocks.meta;
  header.set("blocks", static_cast<double>(blocks.blocks()));
  std::string per;
  for (const double n : blocks.periods) {
    if (!per.empty()) per += ' ';
    per += format_number(n);
  }
  header.set("block_periods", per);
  std::ostringstream os;  // (as write_profile_csv: the column row first)
  os << "block,z,re,im\n";
  for (const auto& [k, v] : header.meta) os << "# " << k << " = " << v << "\n";
  for (std::size_t b = 0; b < blocks.blocks(); ++b)
    for (std::size_t j = 0; j < blocks.z.size(); ++j)
      os << b << ',' << format_number(blocks.z[j]) << ',' << format_number(blocks.p[b][j].real()) << ','
         << format_number(blocks.p[b][j].imag()) << '\n';
  write_file_atomic(file, os.str());
}

ProfileBlocks read_profile_blocks_csv(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file);
  if (!in) throw InputError({{where, "", "", "cannot open the block profiles file"}});
  ProfileBlocks out;
  Profile header;
  std::size_t row = 0;  // within the current block
  auto block_row = [&](const std::string& at, const std::string& t, std::vector<std::string>& cells) {
    if (cells.size() != 4) throw InputError({{at, "", t, "a row has 4 columns: block,z,re,im"}});
    double v[4];
    for (int c = 0; c < 4; ++c)
      if (!parse_number(cells[static_cast<std::size_t>(c)], v[c]))
        throw InputError({{at, "column " + std::to_string(c + 1), cells[static_cast<std::size_t>(c)], "must be a finite number"}});
    const std::size_t nb = out.p.size();
    const bool next_block = v[0] == static_cast<double>(nb);  // the first row of a new block
    if (!(next_block || (nb > 0 && v[0] == static_cast<double>(nb - 1))))
      throw InputError({{at, "block", cells[0],
                         "blocks are numbered 0, 1, ... and each block's rows follow one another (expected " +
                             (nb == 0 ? std::string("0") : std::to_string(nb - 1) + " or " + std::to_string(nb)) + ")"}});
    if (next_block) {
      if (nb > 0 && row != out.z.size())
        throw InputError({{at, "block", cells[0], "block " + std::to_string(nb - 1) + " has " + std::to_string(row) +
                                                      " heights, block 0 has " + std::to_string(out.z.size())}});
      out.p.emplace_back();
      row = 0;
    }
    if (out.p.size() == 1) {
      if (!out.z.empty() && !(v[1] > out.z.back()))
        throw InputError({{at, "z", cells[1], "z must increase from row to row within a block"}});
      out.z.push_back(v[1]);
    } else if (row >= out.z.size() || v[1] != out.z[row]) {
      throw InputError({{at, "z", cells[1], "each block must list block 0's heights, in its order"}});
    }
    out.p.back().emplace_back(v[2], v[3]);
    ++row;
  };
  const bool columns_seen = read_csv_rows(
      in, where, header, [](const std::string& t) { return t == "block,z,re,im"; },
      "expected the column row 'block,z,re,im'", block_row);
  if (!columns_seen) throw InputError({{where, "", "", "no column row 'block,z,re,im'"}});
  if (out.p.size() < 2) throw InputError({{where, "blocks", std::to_string(out.p.size()), "at least 2 blocks are needed"}});
  if (row != out.z.size())
    throw InputError({{where, "block", std::to_string(out.p.size() - 1),
                       "the last block has " + std::to_string(row) + " heights, block 0 has " + std::to_string(out.z.size())}});
  const auto per = header.get("block_periods");
  if (!per) throw InputError({{where, "block_periods", "", "the header must give '# block_periods = n0 n1 ...' (each block's periods)"}});
  std::stringstream ps(*per);
  std::string word;
  while (ps >> word) {
    double n = 0;
    if (!parse_number(word, n) || !(n > 0)) throw InputError({{where, "block_periods", *per, "each block's periods must be a number > 0"}});
    out.periods.push_back(n);
  }
  if (out.periods.size() != out.p.size())
    throw InputError({{where, "block_periods", *per,
                       "must give one number per block (" + std::to_string(out.p.size()) + " blocks in the rows)"}});
  out.meta = header.meta;
  return out;
}

void check_blocks_match(const ProfileBlocks& blocks, const std::string& blocks_where, const Profile& profile,
                        const std::string& profile_where) {
  if (blocks.z.size() != profile.z.size())
    throw InputError({{blocks_where, "z", std::to_string(blocks.z.size()) + " heights",
                       "the blocks must be on the heights of " + profile_where + " (" + std::to_string(profile.z.size()) + ")"}});
  double scale = 0, worst = 0;
  for (const auto& v : profile.p) scale = std::max(scale, std::abs(v));
  const auto mean = blocks.mean_without(blocks.blocks());
  for (std::size_t j = 0; j < profile.z.size(); ++j) {
    if (std::abs(blocks.z[j] - profile.z[j]) > 1e-12 * std::max(1.0, std::abs(profile.z[j])))
      throw InputError({{blocks_where, "z", format_number(blocks.z[j]),
                         "the blocks must be on the heights of " + profile_where + " (row " + std::to_string(j + 1) +
                             " there: " + format_number(profile.z[j]) + ")"}});
    worst = std::max(worst, std::abs(mean[j] - profile.p[j]));
  }
  if (!(worst <= 1e-9 * scale))
    throw InputError({{blocks_where, "re,im", "their period-weighted mean differs from P by " + format_number(worst),
                       "the blocks must average to the P of " + profile_where +
                           " (to 1e-9 of its largest |P|): are they another run's or another field's blocks?"}});
}

}  // namespace granwave
