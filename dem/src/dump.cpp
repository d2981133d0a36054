#include "granwave/dem/dump.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>

#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/engine.hpp"
#include "granwave/dem/measure.hpp"
#include "run_internal.hpp"

namespace granwave::dem {

int DumpFrame::column(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

DumpReader::DumpReader(const std::filesystem::path& file) : file_(file), buf_(1 << 16) {
  gz_ = gzopen(file.c_str(), "rb");  // a plain file reads through unchanged
  if (!gz_) throw InputError({{file.string(), "", "", std::string("cannot be opened: ") + std::strerror(errno)}});
  gzbuffer(static_cast<gzFile>(gz_), 1 << 18);
}

DumpReader::~DumpReader() {
  if (gz_) gzclose(static_cast<gzFile>(gz_));
}

std::uintmax_t DumpReader::offset() const {
  const auto o = gzoffset(static_cast<gzFile>(gz_));
  return o > 0 ? static_cast<std::uintmax_t>(o) : 0;
}

std::string DumpReader::where() const { return file_.string() + ":" + std::to_string(lineno_); }

bool DumpReader::line(std::string& out) {
  out.clear();
  auto* gz = static_cast<gzFile>(gz_);
  for (;;) {
    if (!gzgets(gz, buf_.data(), static_cast<int>(buf_.size()))) {
      int err = 0;
      const char* msg = gzerror(gz, &err);
      if (err != Z_OK && err != Z_STREAM_END)
        throw InputError({{file_.string(), "", "", std::string("cannot be read (") + msg + "): a truncated or corrupt gzip file?"}});
      if (out.empty()) return false;
      break;
    }
    out += buf_.data();
    if (!out.empty() && out.back() == '\n') break;
  }
  ++lineno_;
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return true;
}

namespace {

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// Every whitespace-separated number of a line, all of each token; false if one is not a number.
bool numbers(const std::string& s, std::vector<double>& out) {
  out.clear();
  const char* p = s.c_str();
  for (;;) {
    while (*p == ' ' || *p == '\t') ++p;
    if (!*p) return true;
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p || (*end && *end != ' ' && *end != '\t') || !std::isfinite(v)) return false;
    out.push_back(v);
    p = end;
  }
}

std::int64_t whole(const std::string& s, bool& ok) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  ok = end != s.c_str() && errno == 0;
  while (ok && *end) ok = *end == ' ' || *end == '\t', ++end;
  return v;
}

}  // namespace

bool DumpReader::next(DumpFrame& f) {
  std::string s;
  if (!line(s)) return false;
  const auto expect = [&](const char* head) {
    if (!line(s)) throw InputError({{where(), "", "", std::string("the dump ends inside a frame, before '") + head + "'"}});
    if (!starts_with(s, head)) throw InputError({{where(), "", s.substr(0, 60), std::string("expected '") + head + "'"}});
  };
  const auto value_line = [&](const char* what) {
    if (!line(s)) throw InputError({{where(), "", "", std::string("the dump ends inside a frame, before its ") + what}});
  };
  if (!starts_with(s, "ITEM: TIMESTEP"))
    throw InputError({{where(), "", s.substr(0, 60), "expected 'ITEM: TIMESTEP' (is this a LAMMPS text dump, `dump custom`?)"}});
  value_line("time step");
  bool ok = false;
  f.step = whole(s, ok);
  if (!ok) throw InputError({{where(), "TIMESTEP", s.substr(0, 60), "must be a whole number"}});
  expect("ITEM: NUMBER OF ATOMS");
  value_line("number of atoms");
  const std::int64_t n = whole(s, ok);
  if (!ok || n < 0) throw InputError({{where(), "NUMBER OF ATOMS", s.substr(0, 60), "must be a whole number >= 0"}});
  expect("ITEM: BOX BOUNDS");
  std::vector<double> v;
  for (auto& axis : f.box) {
    value_line("box bounds");
    if (!numbers(s, v) || v.size() < 2 || !(v[0] < v[1]))
      throw InputError({{where(), "BOX BOUNDS", s.substr(0, 60), "must be two numbers lo < hi (and a tilt factor if triclinic)"}});
    axis[0] = v[0];
    axis[1] = v[1];
  }
  expect("ITEM: ATOMS");
  f.names.clear();
  {
    std::size_t p = std::strlen("ITEM: ATOMS");
    while (p < s.size()) {
      while (p < s.size() && (s[p] == ' ' || s[p] == '\t')) ++p;
      const std::size_t q = std::min(s.find_first_of(" \t", p), s.size());
      if (q > p) f.names.push_back(s.substr(p, q - p));
      p = q;
    }
  }
  if (f.names.empty()) throw InputError({{where(), "ITEM: ATOMS", "", "names no columns"}});
  const std::size_t cols = f.names.size();
  f.rows = static_cast<std::size_t>(n);
  f.values.resize(f.rows * cols);
  for (std::size_t r = 0; r < f.rows; ++r) {
    value_line("atoms");
    if (!numbers(s, v) || v.size() != cols)
      throw InputError({{where(), "ITEM: ATOMS", s.substr(0, 60),
                         "must be " + std::to_string(cols) + " numbers, one per column (" + std::to_string(n) +
                             " atoms; the dump ends or a row is cut short?)"}});
    std::copy(v.begin(), v.end(), f.values.begin() + static_cast<std::ptrdiff_t>(r * cols));
  }
  // LAMMPS writes atoms in each rank's order: by id, the sums run in one order.
  if (const int id = f.column("id"); id >= 0) {
    std::vector<std::size_t> order(f.rows);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return f.at(a, id) < f.at(b, id); });
    std::vector<double> sorted(f.values.size());
    for (std::size_t r = 0; r < f.rows; ++r)
      std::copy_n(f.values.begin() + static_cast<std::ptrdiff_t>(order[r] * cols), cols, sorted.begin() + static_cast<std::ptrdiff_t>(r * cols));
    f.values.swap(sorted);
  }
  return true;
}

DumpWriter::DumpWriter(const std::filesystem::path& dir, std::int64_t first_step) {
  std::filesystem::create_directories(dir);
  char name[64];
  std::snprintf(name, sizeof name, "dump_%012lld.lammpstrj.gz", static_cast<long long>(first_step));
  file_ = dir / name;
  part_ = dir / (std::string(name) + ".part");
  gz_ = gzopen(part_.c_str(), "wb1");  // level 1: the dump's digits compress about 2x at any level
  if (!gz_) throw RunError("cannot write " + part_.string() + ": " + std::strerror(errno));
}

DumpWriter::~DumpWriter() {
  if (gz_) gzclose(static_cast<gzFile>(gz_));
}

void DumpWriter::write(const Engine& e, std::int64_t step) {
  const std::size_t n = e.size();
  const auto x = e.x(), z = e.z(), vx = e.vx(), vz = e.vz(), w = e.w(), r = e.radius(), m = e.mass();
  const auto sp = e.species();
  const auto id = e.id();
  double zlo = 0, zhi = 1;
  for (std::size_t i = 0; i < n; ++i) {
    zlo = i ? std::min(zlo, z[i] - r[i]) : z[i] - r[i];
    zhi = i ? std::max(zhi, z[i] + r[i]) : z[i] + r[i];
  }
  // The masses the engine integrates; a wall disk's (infinite: it is moved, not pushed) as a
  // mobile disk of its size would have, m = d^2.
  buf_.clear();
  char line[512];
  std::snprintf(line, sizeof line, "ITEM: TIMESTEP\n%lld\nITEM: NUMBER OF ATOMS\n%zu\nITEM: BOX BOUNDS pp ff pp\n%.17g %.17g\n%.17g %.17g\n-0.5 0.5\n"
                "ITEM: ATOMS id type radius x y vx vy omegaz mass\n",
                static_cast<long long>(step), n, 0.0, e.width(), zlo, zhi);
  buf_ += line;
  for (std::size_t i = 0; i < n; ++i) {
    const double mass = e.inv_mass()[i] != 0 ? m[i] : 4.0 * r[i] * r[i];
    std::snprintf(line, sizeof line, "%u %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", static_cast<unsigned>(id[i]) + 1,
                  static_cast<int>(sp[i]) + 1, r[i], x[i], z[i], vx[i], vz[i], w[i], mass);
    buf_ += line;
  }
  if (gzwrite(static_cast<gzFile>(gz_), buf_.data(), static_cast<unsigned>(buf_.size())) != static_cast<int>(buf_.size()))
    throw RunError("write failed for " + part_.string() + " (a full disk?)");
}

void DumpWriter::close() {
  if (!gz_) return;
  const int rc = gzclose(static_cast<gzFile>(gz_));
  gz_ = nullptr;
  if (rc != Z_OK) throw RunError("write failed for " + part_.string() + " (a full disk?)");
  std::filesystem::rename(part_, file_);
}

void remove_dumps_after(const std::filesystem::path& dir, std::int64_t step) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return;
  std::vector<std::filesystem::path> gone;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("dump_", 0) != 0) continue;
    const bool part = name.size() > 5 && name.substr(name.size() - 5) == ".part";
    if (part || std::strtoll(name.c_str() + 5, nullptr, 10) >= step) gone.push_back(entry.path());
  }
  for (const auto& f : gone) std::filesystem::remove(f, ec);
}

void truncate_dump_at(const std::filesystem::path& file, std::int64_t step) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return;
  std::string line;
  std::uintmax_t offset = 0, cut = 0;
  bool found = false, head = false;
  std::uintmax_t head_at = 0;
  while (std::getline(in, line)) {
    const std::uintmax_t here = offset;
    offset += line.size() + 1;
    if (head) {
      head = false;
      if (std::strtoll(line.c_str(), nullptr, 10) >= step) {
        cut = head_at;
        found = true;
        break;
      }
    }
    if (line.rfind("ITEM: TIMESTEP", 0) == 0) head = true, head_at = here;
  }
  in.close();
  if (found) std::filesystem::resize_file(file, cut);
}

namespace {

// One frame's per-particle values for the sampler.
struct FrameValues {
  std::vector<double> x, y, z, r, inv_mass, e, k, f, sxx, sxz, szz;  // (y: a slab's only)
  void resize(std::size_t n) {
    for (auto* a : {&x, &y, &z, &r, &inv_mass, &k}) a->resize(n);
    for (auto* a : {&e, &f, &sxx, &sxz, &szz}) a->assign(n, 0.0);  // contacts() adds to them
  }
  [[nodiscard]] ParticleValues view() const {
    return {x.size(), x.data(), z.data(), inv_mass.data(), e.data(), k.data(), f.data(), sxx.data(), sxz.data(), szz.data()};
  }
};

// One contact's shares, the same for both particles (r and F both change sign): half the
// spring's energy, the spring force kn delta for F, and half of r_ij (x) F_ij.
void add_contact(FrameValues& v, std::size_t i, std::size_t u, double dx, double dz, double dist, double delta, double kn) {
  const double half = 0.25 * kn * delta * delta, force = kn * delta;
  const double fx = force * dx / dist, fz = force * dz / dist;
  for (const std::size_t a : {i, u}) {
    v.e[a] += half;
    v.f[a] += force;
    v.sxx[a] += 0.5 * dx * fx;
    v.sxz[a] += 0.5 * dx * fz;
    v.szz[a] += 0.5 * dz * fz;
  }
}

// The contacts of every pair with at least one disk (walls are frozen: their mutual overlaps
// belong to no disk), on a grid of bins at least a largest diameter wide, periodic in x and, in
// a slab (depth > 0), in y; a strip (depth 0) has one bin across y, where every y is 0. Each
// pair once, its shares as the engine's force evaluation gives them (add_contact).
void contacts(FrameValues& v, const std::vector<char>& wall, double width, double depth, double kn) {
  const std::size_t n = v.x.size();
  if (n == 0) return;
  const bool slab = depth > 0;
  const double rmax = *std::max_element(v.r.begin(), v.r.end());
  const double zmin = *std::min_element(v.z.begin(), v.z.end()), zmax = *std::max_element(v.z.begin(), v.z.end());
  const double bin = std::max(2.0 * rmax, 1e-12);
  const auto nbx = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(width / bin)));
  const auto nby = slab ? std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(depth / bin))) : std::int64_t{1};
  const auto nbz = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor((zmax - zmin) / bin)) + 1);
  const double bx = width / static_cast<double>(nbx), by = slab ? depth / static_cast<double>(nby) : 1.0;
  std::vector<std::int64_t> head(static_cast<std::size_t>(nbx * nby * nbz), -1), nxt(n, -1), bi(n), bj(n), bk(n);
  const auto slot = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return static_cast<std::size_t>((k * nby + j) * nbx + i); };
  for (std::size_t i = 0; i < n; ++i) {
    bi[i] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(v.x[i] / bx)), 0, nbx - 1);
    bj[i] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(v.y[i] / by)), 0, nby - 1);
    bk[i] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((v.z[i] - zmin) / bin)), 0, nbz - 1);
    const auto b = slot(bi[i], bj[i], bk[i]);
    nxt[i] = head[b];
    head[b] = static_cast<std::int64_t>(i);
  }
  // (fewer than three bins across a periodic direction: each distinct bin once)
  const std::int64_t sx = std::min<std::int64_t>(nbx, 3), sy = std::min<std::int64_t>(nby, 3);
  for (std::size_t i = 0; i < n; ++i)
    for (std::int64_t dk = -1; dk <= 1; ++dk) {
      const std::int64_t k0 = bk[i] + dk;
      if (k0 < 0 || k0 >= nbz) continue;
      for (std::int64_t dj = 0; dj < sy; ++dj) {
        const std::int64_t j0 = ((bj[i] + dj - (sy == 3 ? 1 : 0)) % nby + nby) % nby;
        for (std::int64_t di = 0; di < sx; ++di) {
          const std::int64_t i0 = ((bi[i] + di - (sx == 3 ? 1 : 0)) % nbx + nbx) % nbx;
          for (std::int64_t j = head[slot(i0, j0, k0)]; j >= 0; j = nxt[static_cast<std::size_t>(j)]) {
            const auto u = static_cast<std::size_t>(j);
            if (u <= i || (wall[i] && wall[u])) continue;  // each pair once
            double dx = v.x[i] - v.x[u], dy = v.y[i] - v.y[u];
            dx -= width * std::round(dx / width);
            if (slab) dy -= depth * std::round(dy / depth);
            const double dz = v.z[i] - v.z[u];
            // (a strip's dy is 0: its d2 is dx^2 + dz^2 to the bit)
            const double reach = v.r[i] + v.r[u], d2 = dx * dx + dy * dy + dz * dz;
            if (d2 >= reach * reach || d2 == 0) continue;
            const double dist = std::sqrt(d2);
            add_contact(v, i, u, dx, dz, dist, reach - dist, kn);
          }
        }
      }
    }
}

std::string num(double v) { return format_number(v); }

// The frames of several dump files as one stream.
class DumpStream {
 public:
  explicit DumpStream(const std::vector<std::filesystem::path>& files) : files_(files) {}
  bool next(DumpFrame& f) {
    for (;;) {
      if (!rd_) {
        if (at_ >= files_.size()) return false;
        rd_ = std::make_unique<DumpReader>(files_[at_]);
      }
      if (rd_->next(f)) return true;
      done_ += std::filesystem::file_size(files_[at_]);
      rd_.reset();
      ++at_;
    }
  }
  [[nodiscard]] std::string where() const { return rd_ ? rd_->where() : files_.back().string(); }
  [[nodiscard]] std::uintmax_t done_bytes() const { return done_ + (rd_ ? rd_->offset() : 0); }

 private:
  const std::vector<std::filesystem::path>& files_;
  std::size_t at_ = 0;
  std::unique_ptr<DumpReader> rd_;
  std::uintmax_t done_ = 0;
};

}  // namespace

CoarseGrainResult coarse_grain_dumps(const CoarseGrainOptions& o, const std::filesystem::path& out,
                                     const std::function<bool(double)>& progress) {
  std::vector<Problem> problems;
  const auto bad = [&](const char* opt, const std::string& value, const std::string& rule) {
    problems.push_back({"command line", opt, value, rule});
  };
  if (o.dumps.empty()) bad("DUMP", "", "give at least one dump file");
  if (!(std::isfinite(o.period_steps) && o.period_steps > 0))
    bad("--period-steps", num(o.period_steps), "must be a number > 0 (the drive's period in time steps, 1 / (f dt))");
  if (!(std::isfinite(o.omega) && o.omega > 0)) bad("--omega", num(o.omega), "must be a number > 0");
  if (o.windows_per_period < 3) bad("--windows-per-period", std::to_string(o.windows_per_period), "must be >= 3");
  if (o.discard_periods < 0) bad("--discard-periods", std::to_string(o.discard_periods), "must be >= 0");
  if (o.blocks < 2) bad("--blocks", std::to_string(o.blocks), "must be >= 2");
  if (o.nx < 1 || o.nx > 100000) bad("--nx", std::to_string(o.nx), "must be 1 ... 100000");
  if (o.nz < 1 || o.nz > 100000) bad("--nz", std::to_string(o.nz), "must be 1 ... 100000");
  if (o.mode < 0 || 2 * o.mode >= o.nx)
    bad("--mode", std::to_string(o.mode),
        "must be >= 0 and below nx / 2 = " + num(static_cast<double>(o.nx) / 2) + " (the cells must resolve it)");
  if (!(std::isfinite(o.kn) && o.kn > 0)) bad("--kn", num(o.kn), "must be a number > 0");
  if (!(std::isfinite(o.density) && o.density >= 0)) bad("--density", num(o.density), "must be a number > 0");
  if (o.bottom_type == o.top_type)
    bad("--wall-types", std::to_string(o.bottom_type) + " " + std::to_string(o.top_type),
        "must be two different atom types, the bottom wall row's and the top one's");
  for (const auto& d : o.dumps)
    if (!std::filesystem::is_regular_file(d)) bad("DUMP", d.string(), "must be a dump file that exists");
  if (!problems.empty()) throw InputError(problems);

  const double P = o.period_steps, S = P / static_cast<double>(o.windows_per_period);
  const auto nx = static_cast<std::size_t>(o.nx), nz = static_cast<std::size_t>(o.nz);
  std::uintmax_t total_bytes = 0;
  for (const auto& d : o.dumps) total_bytes += std::filesystem::file_size(d);

  DumpStream st(o.dumps);
  DumpFrame first, fr;
  if (!st.next(first)) throw InputError({{o.dumps.front().string(), "", "", "holds no frame"}});
  const std::string fname = o.dumps.front().string();

  // The first frame sets the columns, the box, the wall rows and so the cells. A slab's dump
  // (3D: a z column that is not constant) is wall-normal in z and periodic in x and y; its
  // cells are columns through the depth, the fields y averages.
  CoarseGrainResult res;
  const int c_z = first.column("z");
  bool slab = false;
  if (c_z >= 0 && first.rows > 0) {
    double lo = first.at(0, c_z), hi = lo;
    for (std::size_t r = 0; r < first.rows; ++r) lo = std::min(lo, first.at(r, c_z)), hi = std::max(hi, first.at(r, c_z));
    slab = hi - lo > 1e-9;
  }
  res.depth = slab ? first.box[1][1] - first.box[1][0] : 0.0;
  const int cx = first.column("x"), cz = slab ? c_z : first.column("y"), cy = slab ? first.column("y") : -1,
            crad = first.column("radius"), cdiam = first.column("diameter"), ctype = first.column("type");
  {
    std::string need;
    for (const auto& [c, name] : {std::pair{cx, "x"}, {cz, "y"}, {ctype, "type"}})
      if (c < 0) need += std::string(need.empty() ? "" : ", ") + name;
    if (crad < 0 && cdiam < 0) need += std::string(need.empty() ? "" : ", ") + "radius (or diameter)";
    if (!need.empty())
      throw InputError({{fname, "ITEM: ATOMS", "", "the dump has no column(s) " + need +
                                                       " (dump custom ... id type radius x y [vx vy omegaz mass])"}});
  }
  // (a slab's spin: omegax omegay omegaz, all three or none)
  const int cvx = first.column("vx"), cvz = first.column(slab ? "vz" : "vy"), cvy = slab ? first.column("vy") : -1,
            cw = first.column("omegaz"), cwx = first.column("omegax"), cwy = first.column("omegay"), cmass = first.column("mass");
  const bool velocities = cvx >= 0 && cvz >= 0 && (!slab || cvy >= 0);
  if (o.density > 0 && !velocities)
    throw InputError({{"command line", "--density", num(o.density), "is for the kinetic energy, and " + fname + " has no columns vx vy"}});
  if (o.density > 0 && cmass >= 0)
    throw InputError({{"command line", "--density", num(o.density), "is for a dump without masses, and " + fname + " has a mass column"}});
  const bool kinetic = velocities && (cmass >= 0 || o.density > 0),
             rotation = kinetic && cw >= 0 && (!slab || (cwx >= 0 && cwy >= 0));
  res.kinetic_note = !velocities ? (slab ? "K left out: the dump has no columns vx vy vz" : "K left out: the dump has no columns vx vy")
                     : !kinetic  ? "K left out: the dump has velocities but no mass column (give --density)"
                                 : std::string("K from ") + (cmass >= 0 ? "the mass column" : "--density " + num(o.density)) +
                                      (rotation ? "" : slab ? ", translational only (the dump has no omegax omegay omegaz columns)"
                                                            : ", translational only (the dump has no omegaz column)");
  const auto radius = [&](const DumpFrame& f, std::size_t r) { return crad >= 0 ? f.at(r, crad) : 0.5 * f.at(r, cdiam); };
  res.width = first.box[0][1] - first.box[0][0];
  {
    double zb = 0, rb = 0, zt = 0, rt = 0, dsum = 0;
    std::size_t nb = 0, nt = 0, nm = 0;
    for (std::size_t r = 0; r < first.rows; ++r) {
      const auto type = static_cast<int>(first.at(r, ctype));
      const double rad = radius(first, r);
      if (type == o.bottom_type)
        zb += first.at(r, cz), rb += rad, ++nb;
      else if (type == o.top_type)
        zt += first.at(r, cz), rt += rad, ++nt;
      else
        dsum += 2 * rad, ++nm;
    }
    if (nb == 0 || nt == 0 || nm == 0)
      throw InputError({{fname, "type", "", "needs wall rows of types " + std::to_string(o.bottom_type) + " (bottom) and " +
                                                std::to_string(o.top_type) + " (top) (--wall-types) and disks of other types"}});
    // The cells span the walls' inner envelopes in the first frame, the drive at rest there.
    res.z_lo = zb / static_cast<double>(nb) + rb / static_cast<double>(nb);
    res.z_hi = zt / static_cast<double>(nt) - rt / static_cast<double>(nt);
    res.diameter = dsum / static_cast<double>(nm);
    if (!(res.z_lo < res.z_hi))
      throw InputError({{fname, "y", "", "the bottom wall row (type " + std::to_string(o.bottom_type) +
                                             ") must lie below the top one (type " + std::to_string(o.top_type) + ")"}});
  }
  res.particles = first.rows;
  const std::int64_t start = o.start_step >= 0 ? o.start_step : first.step;

  // The second frame gives the dump's interval, which the time coordinate needs.
  std::vector<DumpFrame> ahead(1, first);
  if (st.next(fr)) ahead.push_back(fr);
  if (ahead.size() < 2) throw InputError({{fname, "", "", "needs at least two frames (the dump's interval sets the windows' weights)"}});
  const std::int64_t I = ahead[1].step - ahead[0].step;
  if (I <= 0)
    throw InputError({{st.where(), "TIMESTEP", std::to_string(ahead[1].step),
                       "must increase: the frame before is at step " + std::to_string(ahead[0].step)}});
  if (static_cast<double>(I) > S + 1e-9)
    throw InputError({{"command line", "--windows-per-period", std::to_string(o.windows_per_period),
                       "the dump interval of " + std::to_string(I) + " steps is longer than a window (" + num(S) +
                           " steps): dump more often or use fewer windows per period"}});
  res.interval = I;

  const auto& specs = FieldSampler::specs();
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j)
    lay.z.push_back((static_cast<double>(j) + 0.5) / static_cast<double>(nz) * (res.z_hi - res.z_lo) / res.width);
  // In the dump's own units (the energies kn times a length squared).
  const std::string stress_units = slab ? "dump force / length^2" : "dump force / length";
  const std::vector<std::string> units{"dump energy", "dump energy^2", "dump energy", "dump force",
                                       stress_units, stress_units, stress_units};
  const std::vector<std::string> note{"", "", "", " (the springs kn delta: a dump has no tangential or damping forces)",
                                      " (the springs only)", " (the springs only)", " (the springs only)"};
  std::vector<std::size_t> field_index;
  for (std::size_t fi = 0; fi < specs.size(); ++fi) {
    if (specs[fi].name == "K" && !kinetic) continue;
    field_index.push_back(fi);
    lay.fields.push_back({specs[fi].name, specs[fi].long_name + note[fi], units[fi]});
    res.fields.push_back(specs[fi].name);
  }
  const double t_step = 2.0 * M_PI / (o.omega * P);  // one step in 1/omega_p
  const double wl = S * t_step;
  lay.time_offset = 0.5 * static_cast<double>(I) * t_step;
  std::string sources;
  for (const auto& d : o.dumps) {
    if (!sources.empty()) sources.push_back(' ');
    sources.append(d.string());
  }
  lay.attributes = {{"title", std::string("granwave coarse-grained fields of a particle dump")},
                    {"origin", std::string("lammps dump")},
                    {"source", sources},
                    {"granwave_version", version_string()},
                    {"omega", o.omega},
                    {"k", 2.0 * M_PI * static_cast<double>(o.mode)},
                    {"mode", o.mode},
                    {"windows_per_period", o.windows_per_period},
                    {"window_length", wl},
                    {"discard_periods", o.discard_periods},
                    {"blocks", o.blocks},
                    {"width_d", res.width / res.diameter},
                    {"height", (res.z_hi - res.z_lo) / res.width},
                    {"kn", o.kn},
                    {"period_steps", P},
                    {"start_step", start},
                    {"dump_interval_steps", I},
                    {"temperature_sign", std::string("T = <e^2> - <e>^2 (the variance; the letter prints its negative)")}};
  if (slab) {
    lay.attributes["dimension"] = std::int64_t{3};
    lay.attributes["depth_d"] = res.depth / res.diameter;
  }
  res.fields_file = out / "fields.nc";
  std::filesystem::create_directories(out);
  FieldsWriter writer(res.fields_file, lay);
  FieldSampler sampler(nx, nz, res.width, res.z_lo, res.z_hi);

  FrameValues fv;
  std::vector<char> wall;
  std::vector<std::vector<double>> frames;
  std::vector<const double*> ptrs;
  std::int64_t cur = -1, prev_step = 0;  // the open window; the previous frame's step
  double covered = 0;                    // the frames so far stand for time up to here [steps after start]
  bool any = false;
  const auto close_window = [&]() {
    sampler.finish_window(frames);
    ptrs.clear();
    for (const std::size_t fi : field_index) ptrs.push_back(frames[fi].data());
    writer.append(static_cast<double>(cur) * wl, static_cast<double>(cur + 1) * wl, ptrs);
    if (res.windows == 0) res.first_window = cur;
    ++res.windows;
  };
  const auto process = [&](const DumpFrame& f, const std::string& where) {
    if (f.names != first.names)
      throw InputError({{where, "ITEM: ATOMS", "", "the frame at step " + std::to_string(f.step) +
                                                       " has other columns than the first frame's"}});
    if (f.rows != first.rows)
      throw InputError({{where, "NUMBER OF ATOMS", std::to_string(f.rows),
                         "must stay the first frame's " + std::to_string(first.rows) + " (the step " + std::to_string(f.step) + ")"}});
    if (any && f.step - prev_step != I)
      throw InputError({{where, "TIMESTEP", std::to_string(f.step),
                         "frames at steps " + std::to_string(prev_step) + " and " + std::to_string(f.step) + ": " +
                             std::to_string(f.step - prev_step) + " steps apart where the dump's interval is " +
                             std::to_string(I) + ": frames are missing (or repeated)"}});
    any = true;
    prev_step = f.step;
    ++res.frames;
    const double u = static_cast<double>(f.step - start), lo = u - static_cast<double>(I);
    if (u <= 0) return;  // all of its interval before the drive's phase zero
    const std::size_t n = f.rows;
    fv.resize(n);
    wall.resize(n);
    const double x0 = first.box[0][0], y0 = first.box[1][0];
    for (std::size_t r = 0; r < n; ++r) {
      const auto type = static_cast<int>(f.at(r, ctype));
      wall[r] = type == o.bottom_type || type == o.top_type;
      fv.x[r] = wrap_periodic(f.at(r, cx) - x0, res.width);
      fv.y[r] = slab ? wrap_periodic(f.at(r, cy) - y0, res.depth) : 0.0;
      fv.z[r] = f.at(r, cz);
      fv.r[r] = radius(f, r);
      double m = 1;
      if (kinetic)
        m = cmass >= 0 ? f.at(r, cmass)
                       : o.density * M_PI * fv.r[r] * fv.r[r] * (slab ? 4.0 / 3.0 * fv.r[r] : 1.0);
      if (!wall[r] && !(m > 0))
        throw InputError({{where, "mass", num(m), "must be > 0 (a disk of the frame at step " + std::to_string(f.step) + ")"}});
      fv.inv_mass[r] = wall[r] ? 0.0 : 1.0 / m;
      fv.k[r] = 0;
      if (kinetic && !wall[r] && slab) {  // a sphere's I = 2 m R^2 / 5
        const double vx = f.at(r, cvx), vy = f.at(r, cvy), vz = f.at(r, cvz);
        const double w2 = rotation ? f.at(r, cwx) * f.at(r, cwx) + f.at(r, cwy) * f.at(r, cwy) + f.at(r, cw) * f.at(r, cw) : 0.0;
        fv.k[r] = 0.5 * m * (vx * vx + vy * vy + vz * vz) + 0.2 * m * fv.r[r] * fv.r[r] * w2;
      } else if (kinetic && !wall[r]) {
        const double vx = f.at(r, cvx), vz = f.at(r, cvz), w = rotation ? f.at(r, cw) : 0.0;
        fv.k[r] = 0.5 * m * (vx * vx + vz * vz) + 0.25 * m * fv.r[r] * fv.r[r] * w * w;
      }
    }
    contacts(fv, wall, res.width, res.depth, o.kn);
    if (slab)  // per unit depth, so that the cells' stress is per volume of their column
      for (auto* a : {&fv.sxx, &fv.sxz, &fv.szz})
        for (auto& val : *a) val /= res.depth;
    // The first window written is the first that the frames cover whole.
    const auto w_first = static_cast<std::int64_t>(std::ceil(std::max(lo, 0.0) / S - 1e-9));
    for (auto w = static_cast<std::int64_t>(std::floor(std::max(lo, 0.0) / S + 1e-9)); static_cast<double>(w) * S < u - 1e-9; ++w) {
      const double weight = std::min(u, static_cast<double>(w + 1) * S) - std::max(lo, static_cast<double>(w) * S);
      if ((cur < 0 && w < w_first) || weight <= 1e-9) continue;
      if (w > cur) {
        if (cur >= 0) close_window();
        cur = w;
      }
      sampler.sample(fv.view(), weight);
    }
    covered = u;
  };
  process(ahead[0], fname);
  process(ahead[1], st.where());
  ahead.clear();
  while (st.next(fr)) {
    // (below 1: the caller says when it is done)
    if (progress && !progress(std::min(0.999, static_cast<double>(st.done_bytes()) / static_cast<double>(std::max<std::uintmax_t>(1, total_bytes)))))
      throw RunError("interrupted: the coarse-graining stopped; " + res.fields_file.string() + " was not written");
    process(fr, st.where());
  }
  if (cur >= 0 && covered >= static_cast<double>(cur + 1) * S - 1e-9) close_window();
  if (res.windows == 0)
    throw InputError({{fname, "", "", "no whole window (" + num(S) + " steps) in the frames at or after the start step " +
                                          std::to_string(start)}});
  writer.close();
  return res;
}

}  // namespace granwave::dem
