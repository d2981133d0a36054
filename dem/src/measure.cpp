#include "granwave/dem/measure.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "granwave/core/atomic_file.hpp"

namespace granwave::dem {

const std::vector<FieldSpec>& FieldSampler::specs() {
  static const std::vector<FieldSpec> s{
      {"E", "elastic energy per disk, cell mean (window mean)", "m g d"},
      {"T", "elastic temperature <e^2> - <e>^2 over the cell's disks (window mean)", "(m g d)^2"},
      {"K", "kinetic energy per disk, translational + rotational, cell mean", "m g d"},
      {"F", "contact force magnitude sum_j |F_ij| per disk, cell mean", "m g"},
      {"sxx", "contact stress xx, (1/A_cell) sum 1/2 r_ij F_ij (compression > 0)", "m g / d"},
      {"sxz", "contact stress xz", "m g / d"},
      {"szz", "contact stress zz (compression > 0)", "m g / d"}};
  return s;
}

FieldSampler::FieldSampler(std::size_t nx, std::size_t nz, double width, double z_lo, double z_hi)
    : nx_(nx), nz_(nz), width_(width), z_lo_(z_lo), z_hi_(z_hi),
      area_(width / static_cast<double>(nx) * (z_hi - z_lo) / static_cast<double>(nz)),
      acc_(specs().size() * nx * nz, 0.0), occupied_(nx * nz, 0.0) {}

void FieldSampler::sample(const Engine& en) {
  const std::size_t n = en.n;
  e.assign(n, 0.0);
  k.assign(n, 0.0);
  f.assign(n, 0.0);
  sxx_.assign(n, 0.0);
  sxz_.assign(n, 0.0);
  szz_.assign(n, 0.0);
  const double kn = en.params().disk.kn;
  for (std::size_t p = 0; p < en.pi.size(); ++p) {
    const double d = en.pdelta[p];
    if (d <= 0) continue;
    const std::size_t i = en.pi[p], j = en.pj[p];
    const double quarter = 0.25 * kn * d * d;
    const double fm = std::sqrt(en.pfx[p] * en.pfx[p] + en.pfz[p] * en.pfz[p]);  // hypot is a slow call
    double rx = en.x[i] - en.x[j];
    rx -= width_ * std::round(rx / width_);
    const double rz = en.z[i] - en.z[j];
    // r_ji (x) F_ji = r_ij (x) F_ij: the same half-moment for both disks.
    const double mxx = 0.5 * rx * en.pfx[p], mxz = 0.25 * (rx * en.pfz[p] + rz * en.pfx[p]),
                 mzz = 0.5 * rz * en.pfz[p];
    for (std::size_t q : {i, j}) {
      e[q] += quarter;
      f[q] += fm;
      sxx_[q] += mxx;
      sxz_[q] += mxz;
      szz_[q] += mzz;
    }
  }
  const std::size_t cells = nx_ * nz_;
  std::vector<double> cnt(cells, 0.0), se(cells, 0.0), se2(cells, 0.0), sk(cells, 0.0), sf(cells, 0.0),
      cxx(cells, 0.0), cxz(cells, 0.0), czz(cells, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (en.species[i] != kMobile) continue;
    k[i] = 0.5 * en.mass[i] * (en.vx[i] * en.vx[i] + en.vz[i] * en.vz[i]) +
           0.25 * en.mass[i] * en.radius[i] * en.radius[i] * en.w[i] * en.w[i];
    auto cx = static_cast<long>(en.x[i] / width_ * static_cast<double>(nx_));
    auto cz = static_cast<long>(std::floor((en.z[i] - z_lo_) / (z_hi_ - z_lo_) * static_cast<double>(nz_)));
    cx = std::clamp<long>(cx, 0, static_cast<long>(nx_) - 1);
    cz = std::clamp<long>(cz, 0, static_cast<long>(nz_) - 1);
    const std::size_t c = static_cast<std::size_t>(cz) * nx_ + static_cast<std::size_t>(cx);
    cnt[c] += 1;
    se[c] += e[i];
    se2[c] += e[i] * e[i];
    sk[c] += k[i];
    sf[c] += f[i];
    cxx[c] += sxx_[i];
    cxz[c] += sxz_[i];
    czz[c] += szz_[i];
  }
  for (std::size_t c = 0; c < cells; ++c) {
    if (cnt[c] == 0) continue;
    const double inv = 1.0 / cnt[c];
    const double me = se[c] * inv;
    const double vals[7] = {me, se2[c] * inv - me * me, sk[c] * inv, sf[c] * inv,
                            cxx[c] / area_, cxz[c] / area_, czz[c] / area_};
    for (std::size_t fld = 0; fld < 7; ++fld) acc_[fld * cells + c] += vals[fld];
    occupied_[c] += 1;
  }
  ++samples_;
}

void FieldSampler::finish_window(std::vector<std::vector<double>>& frames) {
  const std::size_t cells = nx_ * nz_;
  frames.assign(specs().size(), std::vector<double>(cells, 0.0));
  for (std::size_t fld = 0; fld < specs().size(); ++fld)
    for (std::size_t c = 0; c < cells; ++c)
      frames[fld][c] = occupied_[c] > 0 ? acc_[fld * cells + c] / occupied_[c] : 0.0;
  std::fill(acc_.begin(), acc_.end(), 0.0);
  std::fill(occupied_.begin(), occupied_.end(), 0.0);
  samples_ = 0;
}

void write_snapshot_vtk(const std::string& file, const Engine& en, const FieldSampler& s) {
  std::ostringstream os;
  os.precision(9);
  std::size_t m = 0;
  double fmean = 0;
  for (std::size_t i = 0; i < en.n; ++i)
    if (en.species[i] == kMobile) {
      ++m;
      fmean += s.f.empty() ? 0.0 : s.f[i];
    }
  fmean = m ? fmean / static_cast<double>(m) : 1.0;
  os << "# vtk DataFile Version 3.0\ngranwave DEM snapshot t = " << en.time() << " tau\nASCII\nDATASET POLYDATA\n";
  os << "POINTS " << en.n << " double\n";
  for (std::size_t i = 0; i < en.n; ++i) os << en.x[i] << " " << en.z[i] << " 0\n";
  os << "POINT_DATA " << en.n << "\n";
  auto scalar = [&](const char* name, auto get) {
    os << "SCALARS " << name << " double 1\nLOOKUP_TABLE default\n";
    for (std::size_t i = 0; i < en.n; ++i) os << get(i) << "\n";
  };
  scalar("radius", [&](std::size_t i) { return en.radius[i]; });
  scalar("species", [&](std::size_t i) { return static_cast<double>(en.species[i]); });
  scalar("force", [&](std::size_t i) { return s.f.empty() ? 0.0 : s.f[i]; });
  scalar("force_over_mean", [&](std::size_t i) { return s.f.empty() || fmean == 0 ? 0.0 : s.f[i] / fmean; });
  scalar("elastic_energy", [&](std::size_t i) { return s.e.empty() ? 0.0 : s.e[i]; });
  scalar("kinetic_energy", [&](std::size_t i) { return s.k.empty() ? 0.0 : s.k[i]; });
  scalar("spin", [&](std::size_t i) { return en.w[i]; });
  os << "VECTORS velocity double\n";
  for (std::size_t i = 0; i < en.n; ++i) os << en.vx[i] << " " << en.vz[i] << " 0\n";
  write_file_atomic(file, os.str());
}

}  // namespace granwave::dem
