#include "granwave/dem/packing_io.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/version.hpp"

namespace granwave::dem {

namespace {
constexpr const char* kMagic = "granwave-packing 1";

void check_consistent(const Packing& p, const std::string& where) {
  const std::size_t n = p.x.size();
  if (p.z.size() != n || p.vx.size() != n || p.vz.size() != n || p.w.size() != n ||
      p.radius.size() != n || p.species.size() != n)
    throw InputError({{where, "", "", "inconsistent array sizes"}});
  if (!(p.width > 0)) throw InputError({{where, "width", std::to_string(p.width), "must be > 0"}});
  for (std::size_t i = 0; i < n; ++i) {
    if (!(p.radius[i] > 0) || !std::isfinite(p.x[i]) || !std::isfinite(p.z[i]))
      throw InputError({{where, "particle " + std::to_string(i), "", "radius must be > 0 and positions finite"}});
    if (p.species[i] > kTopWall)
      throw InputError({{where, "particle " + std::to_string(i), std::to_string(p.species[i]), "species must be 0, 1 or 2"}});
  }
  if (p.mobile_count() == 0) throw InputError({{where, "", "", "the packing has no mobile disks"}});
}
}  // namespace

void write_packing(const std::filesystem::path& file, const Packing& p) {
  nlohmann::json j{{"width", p.width}, {"z_bot", p.z_bot}, {"z_top", p.z_top}, {"count", p.size()},
                   {"mobile", p.mobile_count()}, {"volume_fraction", p.volume_fraction},
                   {"pressure", p.pressure}, {"mean_contacts", p.mean_contacts},
                   {"kinetic_per_disk", p.kinetic_per_disk}, {"seed", p.seed},
                   {"compression_steps", p.compression_steps}, {"relaxation_steps", p.relaxation_steps},
                   {"preparation_dt", p.preparation_dt}, {"version", version_string()}};
  std::ostringstream os;
  os << kMagic << "\n" << j.dump() << "\n";
  os.write(reinterpret_cast<const char*>(p.species.data()), static_cast<std::streamsize>(p.size()));
  for (const auto* v : {&p.radius, &p.x, &p.z, &p.vx, &p.vz, &p.w})
    os.write(reinterpret_cast<const char*>(v->data()), static_cast<std::streamsize>(v->size() * sizeof(double)));
  write_file_atomic(file, os.str());
}

std::string describe_preparation(const Packing& p) {
  if (p.compression_steps <= 0) return {};
  char line[200];
  std::snprintf(line, sizeof line, "compression %.4g tau (%lld steps), relaxation %.4g tau (%lld steps), dt %.4g tau",
                static_cast<double>(p.compression_steps) * p.preparation_dt, static_cast<long long>(p.compression_steps),
                static_cast<double>(p.relaxation_steps) * p.preparation_dt, static_cast<long long>(p.relaxation_steps),
                p.preparation_dt);
  return line;
}

Packing read_packing(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{where, "", "", "cannot open the packing file"}});
  std::string magic, meta;
  std::getline(in, magic);
  if (magic != kMagic) throw InputError({{where, "", magic.substr(0, 40), "not a granwave packing (first line must be '" + std::string(kMagic) + "')"}});
  std::getline(in, meta);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(meta);
  } catch (const std::exception& e) {
    throw InputError({{where, "metadata", "", std::string("not JSON: ") + e.what()}});
  }
  Packing p;
  const auto n = j.at("count").get<std::size_t>();
  p.width = j.at("width");
  p.z_bot = j.at("z_bot");
  p.z_top = j.at("z_top");
  p.volume_fraction = j.value("volume_fraction", 0.0);
  p.pressure = j.value("pressure", 0.0);
  p.mean_contacts = j.value("mean_contacts", 0.0);
  p.kinetic_per_disk = j.value("kinetic_per_disk", 0.0);
  p.seed = j.value("seed", std::int64_t{0});
  p.compression_steps = j.value("compression_steps", std::int64_t{0});
  p.relaxation_steps = j.value("relaxation_steps", std::int64_t{0});
  p.preparation_dt = j.value("preparation_dt", 0.0);
  p.species.resize(n);
  in.read(reinterpret_cast<char*>(p.species.data()), static_cast<std::streamsize>(n));
  for (auto* v : {&p.radius, &p.x, &p.z, &p.vx, &p.vz, &p.w}) {
    v->resize(n);
    in.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(double)));
  }
  if (!in) throw InputError({{where, "", "", "truncated: fewer particles than the header's count"}});
  check_consistent(p, where);
  return p;
}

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
    if (tok.size() >= 2 && tok[1] == "atoms") natoms = std::stoul(tok[0]);
    else if (tok.size() >= 4 && tok[2] == "xlo") { xlo = std::stod(tok[0]); xhi = std::stod(tok[1]); }
    else if (tok[0] == "Atoms" || tok[0] == "Velocities" || tok[0] == "Masses" || tok[0] == "Bonds") section = tok[0];
    else if (section == "Atoms") {
      if (tok.size() < 7) throw InputError({{where + ":" + std::to_string(lineno), "Atoms", body, "atom_style sphere needs: id type diameter density x y z"}});
      const long id = std::stol(tok[0]);
      const int type = std::stoi(tok[1]);
      if (type < 1 || type > 3) throw InputError({{where + ":" + std::to_string(lineno), "type", tok[1], "atom types must be 1 (disks), 2 (bottom wall) or 3 (top wall)"}});
      index[id] = p.x.size();
      p.species.push_back(static_cast<std::uint8_t>(type - 1));
      p.radius.push_back(0.5 * std::stod(tok[2]));
      p.x.push_back(std::stod(tok[4]) - xlo);
      p.z.push_back(std::stod(tok[5]));
      p.vx.push_back(0);
      p.vz.push_back(0);
      p.w.push_back(0);
    } else if (section == "Velocities") {
      if (tok.size() < 7) throw InputError({{where + ":" + std::to_string(lineno), "Velocities", body, "atom_style sphere needs: id vx vy vz wx wy wz"}});
      const auto it = index.find(std::stol(tok[0]));
      if (it == index.end()) throw InputError({{where + ":" + std::to_string(lineno), "Velocities", tok[0], "velocity of an atom that is not in Atoms"}});
      p.vx[it->second] = std::stod(tok[1]);
      p.vz[it->second] = std::stod(tok[2]);
      p.w[it->second] = std::stod(tok[6]);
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

void write_lammps_data(const std::filesystem::path& file, const Packing& p) {
  std::ostringstream os;
  os.precision(17);
  os << "LAMMPS data file written by " << version_string() << " (atom_style sphere; types: 1 disks, 2 bottom wall, 3 top wall)\n\n";
  os << p.size() << " atoms\n3 atom types\n\n";
  os << 0.0 << " " << p.width << " xlo xhi\n" << p.z_bot - 2.0 << " " << p.z_top + 2.0 << " ylo yhi\n-0.5 0.5 zlo zhi\n\n";
  os << "Atoms # sphere\n\n";
  for (std::size_t i = 0; i < p.size(); ++i)
    os << i + 1 << " " << int(p.species[i]) + 1 << " " << 2 * p.radius[i] << " " << 6.0 / M_PI << " " << p.x[i] << " " << p.z[i] << " 0 0 0 0\n";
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
  return first == kMagic ? read_packing(file) : read_lammps_data(file);
}

}  // namespace granwave::dem
