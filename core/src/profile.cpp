#include "granwave/core/profile.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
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
  std::ostringstream os;
  for (const auto& [k, v] : prof.meta) os << "# " << k << " = " << v << "\n";
  os << "z,re,im,re_err,im_err\n";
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
}  // namespace

Profile read_profile_csv(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file);
  if (!in) throw InputError({{where, "", "", "cannot open the profile file"}});
  Profile prof;
  std::string line;
  bool header_seen = false;
  int lineno = 0;
  int with_err = -1;  // unknown until the first data row
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const std::string at = where + ":" + std::to_string(lineno);
    if (t[0] == '#') {
      const auto eq = t.find('=');
      if (eq != std::string::npos) prof.set(trim(t.substr(1, eq - 1)), trim(t.substr(eq + 1)));
      continue;
    }
    if (!header_seen) {
      if (t.rfind("z,re,im", 0) != 0)
        throw InputError({{at, "", t, "expected the column row 'z,re,im,re_err,im_err'"}});
      header_seen = true;
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(t);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
    if (!t.empty() && t.back() == ',') cells.emplace_back();
    while (cells.size() < 5) cells.emplace_back();
    if (cells.size() > 5) throw InputError({{at, "", t, "a row has at most 5 columns"}});
    double v[5] = {0, 0, 0, 0, 0};
    bool present[5] = {false, false, false, false, false};
    for (int c = 0; c < 5; ++c) {
      const auto& s = cells[static_cast<std::size_t>(c)];
      if (s.empty()) continue;
      auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v[c]);
      if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v[c]))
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
  }
  if (!header_seen) throw InputError({{where, "", "", "no column row 'z,re,im,re_err,im_err'"}});
  if (prof.z.empty()) throw InputError({{where, "", "", "the profile has no data rows"}});
  return prof;
}

}  // namespace granwave
