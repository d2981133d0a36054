#include "granwave/dem/packing_io.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <type_traits>
#include <iterator>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/checksum.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/version.hpp"

namespace granwave::dem {

namespace {
constexpr const char* kMagic = "granwave-packing 2";    // the header with payload_bytes and crc32
constexpr const char* kMagicV1 = "granwave-packing 1";  // without them
constexpr const char* kMagicSlab = "granwave-packing 3";  // version 2's, with depth and y, vy, wx, wz

void check_consistent(const Packing& p, const std::string& where) {
  const std::size_t n = p.x.size();
  if (p.z.size() != n || p.vx.size() != n || p.vz.size() != n || p.w.size() != n ||
      p.radius.size() != n || p.species.size() != n)
    throw InputError({{where, "", "", "inconsistent array sizes"}});
  if (p.is_slab() ? (p.y.size() != n || p.vy.size() != n || p.wx.size() != n || p.wz.size() != n)
                  : !(p.y.empty() && p.vy.empty() && p.wx.empty() && p.wz.empty()))
    throw InputError({{where, "", "", "inconsistent array sizes (a slab's y, vy, wx, wz)"}});
  if (!(p.depth >= 0 && std::isfinite(p.depth))) throw InputError({{where, "depth", std::to_string(p.depth), "must be finite and >= 0"}});
  if (!(p.width > 0 && std::isfinite(p.width))) throw InputError({{where, "width", std::to_string(p.width), "must be finite and > 0"}});
  for (std::size_t i = 0; i < n; ++i) {
    if (!(p.radius[i] > 0 && p.radius[i] < p.width) || !std::isfinite(p.x[i]) || !std::isfinite(p.z[i]) ||
        !std::isfinite(p.vx[i]) || !std::isfinite(p.vz[i]) || !std::isfinite(p.w[i]))
      throw InputError({{where, "particle " + std::to_string(i), "",
                         "radius must be > 0 and below the width, positions and velocities finite"}});
    // (the engine's own bound for a disk that left the strip)
    if (!(p.z[i] >= p.z_bot - 2.0 && p.z[i] <= p.z_top + 2.0))
      throw InputError({{where, "particle " + std::to_string(i), "z = " + std::to_string(p.z[i]),
                         "must lie between the walls (z_bot = " + std::to_string(p.z_bot) + ", z_top = " +
                             std::to_string(p.z_top) + ", 2 d of slack)"}});
    if (p.species[i] > kTopWall)
      throw InputError({{where, "particle " + std::to_string(i), std::to_string(p.species[i]), "species must be 0, 1 or 2"}});
  }
  if (p.mobile_count() == 0) throw InputError({{where, "", "", "the packing has no mobile disks"}});
}
}  // namespace

void write_packing(const std::filesystem::path& file, const Packing& p) {
  std::string payload;
  payload.append(reinterpret_cast<const char*>(p.species.data()), p.size());
  for (const auto* v : {&p.radius, &p.x, &p.z, &p.vx, &p.vz, &p.w, &p.y, &p.vy, &p.wx, &p.wz})
    payload.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));  // (a strip's last four: empty)
  nlohmann::json j{{"width", p.width}, {"z_bot", p.z_bot}, {"z_top", p.z_top}, {"count", p.size()},
                   {"mobile", p.mobile_count()}, {"volume_fraction", p.volume_fraction},
                   {"pressure", p.pressure}, {"mean_contacts", p.mean_contacts},
                   {"kinetic_per_disk", p.kinetic_per_disk}, {"seed", p.seed},
                   {"compression_steps", p.compression_steps}, {"relaxation_steps", p.relaxation_steps},
                   {"preparation_dt", p.preparation_dt}, {"version", version_string()},
                   {"payload_bytes", payload.size()}, {"crc32", crc32(payload.data(), payload.size())}};
  if (p.is_slab()) j["depth"] = p.depth;
  if (p.relaxation_dt > 0) j["relaxation_dt"] = p.relaxation_dt;
  write_file_atomic(file, std::string(p.is_slab() ? kMagicSlab : kMagic) + "\n" + j.dump() + "\n" + payload);
}

std::string describe_preparation(const Packing& p) {
  if (p.compression_steps <= 0) return {};
  char line[200];
  std::snprintf(line, sizeof line, "compression %.4g tau (%lld steps), relaxation %.4g tau (%lld steps), dt %.4g tau",
                static_cast<double>(p.compression_steps) * p.preparation_dt, static_cast<long long>(p.compression_steps),
                static_cast<double>(p.relaxation_steps) * p.relaxation_step(), static_cast<long long>(p.relaxation_steps),
                p.preparation_dt);
  if (p.relaxation_dt > 0) {
    char more[80];
    std::snprintf(more, sizeof more, " (the relaxation's %.4g tau)", p.relaxation_dt);
    return line + std::string(more);
  }
  return line;
}

Packing read_packing(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{where, "", "", "cannot open the packing file"}});
  std::string magic, meta;
  std::getline(in, magic);
  // Version 1 (before the checksum) is read as well: packings cached by earlier revisions.
  const bool v1 = magic == kMagicV1, slab = magic == kMagicSlab;
  if (magic != kMagic && !v1 && !slab)
    throw InputError({{where, "", magic.substr(0, 40), "not a granwave packing (first line must be '" + std::string(kMagic) + "')"}});
  std::getline(in, meta);
  const std::string payload((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(meta);
  } catch (const std::exception& e) {
    throw InputError({{where, "metadata", "", std::string("not JSON: ") + e.what()}});
  }
  // Every value the header must hold, of its type; the count no more than the payload holds.
  auto number = [&](const char* key, bool required) -> const nlohmann::json* {
    if (!j.is_object() || !j.contains(key)) {
      if (required) throw InputError({{where, key, "", "missing from the packing's header"}});
      return nullptr;
    }
    const auto& v = j[key];
    if (!v.is_number()) throw InputError({{where, key, v.dump().substr(0, 40), "must be a number"}});
    return &v;
  };
  const std::size_t kBytesPerDisk = 1 + (slab ? 10 : 6) * sizeof(double);
  const auto& count = *number("count", true);
  if (!count.is_number_unsigned() || count.get<std::uint64_t>() != payload.size() / kBytesPerDisk ||
      payload.size() % kBytesPerDisk != 0)
    throw InputError({{where, "count", count.dump().substr(0, 40),
                       "must be the number of disks the file holds (" + std::to_string(payload.size()) + " bytes after the header, " +
                           std::to_string(kBytesPerDisk) + " per disk): truncated, or not written by granwave"}});
  if (!v1) {
    const auto* bytes = number("payload_bytes", true);
    const auto* crc = number("crc32", true);
    if (!bytes->is_number_unsigned() || bytes->get<std::uint64_t>() != payload.size())
      throw InputError({{where, "payload_bytes", bytes->dump().substr(0, 40),
                         "must be the file's length after the header, " + std::to_string(payload.size()) + " (truncated?)"}});
    if (!crc->is_number_unsigned() || crc->get<std::uint64_t>() != crc32(payload.data(), payload.size()))
      throw InputError({{where, "crc32", crc->dump().substr(0, 40), "does not match the file's contents: the file is corrupt"}});
  }
  const std::size_t n = count.get<std::size_t>();
  auto real = [&](const char* key, bool required, double def = 0.0) {
    const auto* v = number(key, required);
    return v ? v->get<double>() : def;
  };
  auto integer = [&](const char* key) {
    const auto* v = number(key, false);
    if (v && !v->is_number_integer()) throw InputError({{where, key, v->dump().substr(0, 40), "must be an integer"}});
    return v ? v->get<std::int64_t>() : std::int64_t{0};
  };
  Packing p;
  p.width = real("width", true);
  p.z_bot = real("z_bot", true);
  p.z_top = real("z_top", true);
  p.volume_fraction = real("volume_fraction", false);
  p.pressure = real("pressure", false);
  p.mean_contacts = real("mean_contacts", false);
  p.kinetic_per_disk = real("kinetic_per_disk", false);
  p.seed = integer("seed");
  p.compression_steps = integer("compression_steps");
  p.relaxation_steps = integer("relaxation_steps");
  p.preparation_dt = real("preparation_dt", false);
  p.relaxation_dt = real("relaxation_dt", false);
  if (slab) {
    p.depth = real("depth", true);
    if (!(p.depth > 0)) throw InputError({{where, "depth", std::to_string(p.depth), "must be > 0 in a slab's packing (version 3)"}});
  }
  if (!std::isfinite(p.z_bot) || !std::isfinite(p.z_top) || !(p.z_top > p.z_bot))
    throw InputError({{where, "z_bot, z_top", std::to_string(p.z_bot) + ", " + std::to_string(p.z_top), "must be finite, z_top > z_bot"}});
  p.species.assign(payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(n));
  std::size_t off = n;
  std::vector<std::vector<double>*> arrays{&p.radius, &p.x, &p.z, &p.vx, &p.vz, &p.w};
  if (slab) arrays.insert(arrays.end(), {&p.y, &p.vy, &p.wx, &p.wz});
  for (auto* v : arrays) {
    v->resize(n);
    std::memcpy(v->data(), payload.data() + off, n * sizeof(double));
    off += n * sizeof(double);
  }
  check_consistent(p, where);
  return p;
}

namespace {
// One token of a data file as a number of type T, all of it; InputError naming the file and
// line, the field and the token otherwise.
template <class T>
T token(const std::string& tok, const std::string& at, const char* field) {
  T v{};
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (ec != std::errc() || end != tok.data() + tok.size())
    throw InputError({{at, field, tok.substr(0, 40), std::is_integral_v<T> ? "must be an integer in range" : "must be a number"}});
  return v;
}
}  // namespace

Packing read_lammps_data(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file);
  if (!in) throw InputError({{where, "", "", "cannot open the LAMMPS data file"}});
  std::string line;
  double xlo = 0, xhi = 0;
  std::size_t natoms = 0;
  std::map<long, std::size_t> index;
  Packing p;
  std::string section;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    std::string body = line.substr(0, hash);
    std::istringstream ss(body);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string at = where + ":" + std::to_string(lineno);
    if (tok.size() >= 2 && tok[1] == "atoms") natoms = token<std::size_t>(tok[0], at, "atoms");
    else if (tok.size() >= 4 && tok[2] == "xlo") { xlo = token<double>(tok[0], at, "xlo"); xhi = token<double>(tok[1], at, "xhi"); }
    else if (tok.size() >= 4 && tok[2] == "zlo" && token<double>(tok[1], at, "zhi") - token<double>(tok[0], at, "zlo") > 1.0)
      throw InputError({{at, "zlo zhi", tok[0] + " " + tok[1],
                         "a 2D data file's z range is at most 1 d (LAMMPS y is granwave's z); a 3D slab is read from its "
                         "granwave packing (.gwp)"}});
    else if (tok[0] == "Atoms" || tok[0] == "Velocities" || tok[0] == "Masses" || tok[0] == "Bonds") section = tok[0];
    else if (section == "Atoms") {
      if (tok.size() < 7) throw InputError({{where + ":" + std::to_string(lineno), "Atoms", body, "atom_style sphere needs: id type diameter density x y z"}});
      const long id = token<long>(tok[0], at, "id");
      const int type = token<int>(tok[1], at, "type");
      if (type < 1 || type > 3) throw InputError({{where + ":" + std::to_string(lineno), "type", tok[1], "atom types must be 1 (disks), 2 (bottom wall) or 3 (top wall)"}});
      index[id] = p.x.size();
      p.species.push_back(static_cast<std::uint8_t>(type - 1));
      p.radius.push_back(0.5 * token<double>(tok[2], at, "diameter"));
      p.x.push_back(token<double>(tok[4], at, "x") - xlo);
      p.z.push_back(token<double>(tok[5], at, "y"));
      p.vx.push_back(0);
      p.vz.push_back(0);
      p.w.push_back(0);
    } else if (section == "Velocities") {
      if (tok.size() < 7) throw InputError({{where + ":" + std::to_string(lineno), "Velocities", body, "atom_style sphere needs: id vx vy vz wx wy wz"}});
      const auto it = index.find(token<long>(tok[0], at, "id"));
      if (it == index.end()) throw InputError({{where + ":" + std::to_string(lineno), "Velocities", tok[0], "velocity of an atom that is not in Atoms"}});
      p.vx[it->second] = token<double>(tok[1], at, "vx");
      p.vz[it->second] = token<double>(tok[2], at, "vy");
      p.w[it->second] = token<double>(tok[6], at, "wz");
    }
  }
  if (p.x.size() != natoms || natoms == 0)
    throw InputError({{where, "atoms", std::to_string(natoms), "the Atoms section holds " + std::to_string(p.x.size()) + " atoms"}});
  p.width = xhi - xlo;
  double zb = 0, zt = 0;
  std::size_t nb = 0, nt = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.species[i] == kBottomWall) { zb += p.z[i]; ++nb; }
    if (p.species[i] == kTopWall) { zt += p.z[i]; ++nt; }
  }
  if (!nb || !nt) throw InputError({{where, "types", "", "needs wall rows of type 2 (bottom) and 3 (top)"}});
  p.z_bot = zb / static_cast<double>(nb);
  p.z_top = zt / static_cast<double>(nt);
  p.volume_fraction = p.mobile_area() / (p.width * p.gap());
  check_consistent(p, where);
  return p;
}

namespace {
// A slab (3D) as LAMMPS reads it: x and y periodic, z wall-normal as granwave's; density 6/pi,
// so that a sphere's mass is granwave's m = d^3.
void write_lammps_slab(const std::filesystem::path& file, const Packing& p) {
  std::ostringstream os;
  os.precision(17);
  os << "LAMMPS data file written by " << version_string()
     << " (atom_style sphere, 3D slab: x, y periodic, z wall-normal; types: 1 spheres, 2 bottom wall, 3 top wall; "
        "density 6/pi, so that a sphere's mass is granwave's m = d^3)\n\n";
  os << p.size() << " atoms\n3 atom types\n\n";
  os << 0.0 << " " << p.width << " xlo xhi\n" << 0.0 << " " << p.depth << " ylo yhi\n"
     << p.z_bot - 2.0 << " " << p.z_top + 2.0 << " zlo zhi\n\n";
  os << "Atoms # sphere\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    os << i + 1 << " " << int(p.species[i]) + 1 << " " << 2 * p.radius[i] << " " << 6.0 / M_PI << " " << p.x[i] << " "
       << p.y[i] << " " << p.z[i] << " 0 0 0\n";
  os << "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    os << i + 1 << " " << p.vx[i] << " " << p.vy[i] << " " << p.vz[i] << " " << p.wx[i] << " " << p.w[i] << " " << p.wz[i]
       << "\n";
  write_file_atomic(file, os.str());
}
}  // namespace

void write_lammps_data(const std::filesystem::path& file, const Packing& p) {
  if (p.is_slab()) return write_lammps_slab(file, p);
  std::ostringstream os;
  os.precision(17);
  // The first line is LAMMPS' comment line: it carries the conventions. granwave's disks have
  // mass m = d^2 (uniform areal density); LAMMPS' read_data makes a sphere's mass from its
  // density and the sphere's volume, so the density written is 6 / (pi d): read back, each mass
  // is granwave's (tests/test_lammps_crosscheck.cpp). Walls' masses are granwave's too, though
  // granwave holds them fixed.
  os << "LAMMPS data file written by " << version_string()
     << " (atom_style sphere; types: 1 disks, 2 bottom wall, 3 top wall; density 6/(pi d), so that read_data's "
        "sphere volume gives granwave's disk mass m = d^2; a disk's moment of inertia m R^2/2 needs fix nve/sphere "
        "disc)\n\n";
  os << p.size() << " atoms\n3 atom types\n\n";
  os << 0.0 << " " << p.width << " xlo xhi\n" << p.z_bot - 2.0 << " " << p.z_top + 2.0 << " ylo yhi\n-0.5 0.5 zlo zhi\n\n";
  os << "Atoms # sphere\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    os << i + 1 << " " << int(p.species[i]) + 1 << " " << 2 * p.radius[i] << " " << 6.0 / (M_PI * 2 * p.radius[i]) << " "
       << p.x[i] << " " << p.z[i] << " 0 0 0 0\n";
  os << "\nVelocities\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    os << i + 1 << " " << p.vx[i] << " " << p.vz[i] << " 0 0 0 " << p.w[i] << "\n";
  write_file_atomic(file, os.str());
}

Packing read_any_packing(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{file.string(), "", "", "cannot open the packing file"}});
  std::string first;
  std::getline(in, first);
  return first == kMagic || first == kMagicSlab ? read_packing(file) : read_lammps_data(file);
}

}  // namespace granwave::dem
