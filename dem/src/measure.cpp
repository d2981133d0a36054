#include "granwave/dem/measure.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "granwave/core/atomic_file.hpp"
#include "kernels.hpp"

namespace granwave::dem {

namespace {


struct PairShares {
  const double *x, *z, *r;
  const Engine::PairForce* pf;
  const std::uint32_t *pi, *pj;
  V4* q;  // (e, f, xx, xz) per pair
  double* qzz;
  double kn, L;
};

// Per pair over [b, e) (vectorised; pairs apart give zero): the spring energy, |F| and the
// stress half-moment r_ij (x) F_ij / 2.
GW_CLONES void pair_shares(const PairShares& s, std::size_t b, std::size_t e) {
  const double L = s.L, kn = s.kn;
  const double *__restrict x = s.x, *__restrict z = s.z, *__restrict r = s.r;
  const Engine::PairForce* __restrict pf = s.pf;
  const std::uint32_t *__restrict pi = s.pi, *__restrict pj = s.pj;
  double *__restrict q = reinterpret_cast<double*>(s.q), *__restrict qzz = s.qzz;
#pragma omp simd
  for (std::size_t p = b; p < e; ++p) {
    const std::size_t i = pi[p], j = pj[p];
    const double rx = min_image(x[i] - x[j], L);
    const double rz = z[i] - z[j];
    const double r2 = rx * rx + rz * rz, rs = r[i] + r[j];
    const double d = r2 < rs * rs ? rs - std::sqrt(r2) : 0.0;
    const double fx = pf[p].fx, fz = pf[p].fz;
    q[4 * p] = 0.25 * kn * d * d;  // half of the spring's energy to each disk
    q[4 * p + 1] = std::sqrt(fx * fx + fz * fz);  // hypot is a slow call
    q[4 * p + 2] = 0.5 * rx * fx;
    q[4 * p + 3] = 0.25 * (rx * fz + rz * fx);
    qzz[p] = 0.5 * rz * fz;
  }
}

struct DiskShares {
  const std::uint32_t *first_start, *second_start, *second_pair, *table;
  const std::uint8_t* overflow;
  const V4* q;
  const double* qzz;
  double *e, *f, *sxx, *sxz, *szz;
};

// Per disk over slots [b, e): the sum of its pairs' shares (both disks of a pair get the same),
// in a fixed order, through the engine's table as its force sums.
GW_CLONES void disk_shares(const DiskShares& s, std::size_t b, std::size_t e) {
  const std::uint32_t* __restrict tab = s.table;
  const V4* __restrict q = s.q;
  const double* __restrict qzz = s.qzz;
  for (std::size_t i = b; i < e; ++i) {
    const std::uint32_t* t = tab + Engine::kTable * i;
    V4 a = ((q[t[0]] + q[t[1]]) + (q[t[2]] + q[t[3]])) + ((q[t[4]] + q[t[5]]) + (q[t[6]] + q[t[7]]));
    double zz = ((qzz[t[0]] + qzz[t[1]]) + (qzz[t[2]] + qzz[t[3]])) + ((qzz[t[4]] + qzz[t[5]]) + (qzz[t[6]] + qzz[t[7]]));
    if (s.overflow[i]) [[unlikely]] {
      for (std::uint32_t p = s.first_start[i] + Engine::kTableSide; p < s.first_start[i + 1]; ++p) {
        a += q[p];
        zz += qzz[p];
      }
      for (std::uint32_t r = s.second_start[i] + Engine::kTableSide; r < s.second_start[i + 1]; ++r) {
        a += q[s.second_pair[r]];
        zz += qzz[s.second_pair[r]];
      }
    }
    s.e[i] = a[0];
    s.f[i] = a[1];
    s.sxx[i] = a[2];
    s.sxz[i] = a[3];
    s.szz[i] = zz;
  }
}

struct DiskCells {
  const double *mass, *radius, *vx, *vz, *w, *x, *z, *inv_mass;
  double* k;
  std::int32_t* cell;
  double sx, sz, z_lo, cx_max, cz_max;
  std::int32_t nx;
};

// Per disk over slots [b, e): its kinetic energy and its sampling cell (-1: a wall disk). The
// cell's coordinates are clamped as doubles and converted to 32-bit integers, which vectorises.
GW_CLONES void disk_cells(const DiskCells& s, std::size_t b, std::size_t e) {
  const double *__restrict m = s.mass, *__restrict r = s.radius, *__restrict vx = s.vx, *__restrict vz = s.vz,
                           *__restrict w = s.w, *__restrict x = s.x, *__restrict z = s.z, *__restrict im = s.inv_mass;
  double* __restrict k = s.k;
  std::int32_t* __restrict cell = s.cell;
  const double sx = s.sx, sz = s.sz, z_lo = s.z_lo, cx_max = s.cx_max, cz_max = s.cz_max;
  const std::int32_t nx = s.nx;
#pragma omp simd
  for (std::size_t i = b; i < e; ++i) {
    k[i] = 0.5 * m[i] * (vx[i] * vx[i] + vz[i] * vz[i]) + 0.25 * m[i] * r[i] * r[i] * w[i] * w[i];
    const double fx = std::clamp(std::floor(x[i] * sx), 0.0, cx_max);
    const double fz = std::clamp(std::floor((z[i] - z_lo) * sz), 0.0, cz_max);
    const auto c = static_cast<std::int32_t>(fz) * nx + static_cast<std::int32_t>(fx);
    cell[i] = im[i] != 0 ? c : -1;  // walls have inv_mass 0
  }
}

}  // namespace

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
  en.require_full_state("FieldSampler::sample");
  const std::size_t n = en.n;
  e.resize(n);
  k.resize(n);
  f.resize(n);
  sxx_.resize(n);
  sxz_.resize(n);
  szz_.resize(n);
  const double kn = en.params().disk.kn, L = width_;
  // Per pair (vectorised; pairs apart give zero): the spring energy, |F| and the stress
  // half-moment r_ij (x) F_ij / 2, which r_ji (x) F_ji equals, so both disks get the same.
  const std::size_t np = en.pi.size();
  q_.resize(np + 1);  // index np: the zero share
  q_zz_.resize(np + 1);
  q_[np] = Share{0, 0, 0, 0};
  q_zz_[np] = 0.0;
  static_assert(sizeof(Share) == sizeof(V4));
  const PairShares ps{en.x.data(), en.z.data(), en.radius.data(), en.pf.data(), en.pi.data(), en.pj.data(),
                      reinterpret_cast<V4*>(q_.data()), q_zz_.data(), kn, L};
  const DiskShares ds{en.first_start().data(), en.second_start().data(), en.second_pair().data(),
                      en.sum_table().data(), en.sum_overflow().data(), reinterpret_cast<const V4*>(q_.data()),
                      q_zz_.data(), e.data(), f.data(), sxx_.data(), sxz_.data(), szz_.data()};
  cell_.resize(n);
  const double sx = static_cast<double>(nx_) / width_, sz = static_cast<double>(nz_) / (z_hi_ - z_lo_);
  // Per pair, then per disk over its pairs in a fixed order: independent of the thread count.
#pragma omp parallel num_threads(en.threads())
  {
    // Split as the engine's force evaluation is, by its threads' measured speeds.
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    std::size_t lo = 0, hi = 0;
    en.thread_range(false, np, t, lo, hi);
    pair_shares(ps, lo, hi);
#pragma omp barrier
    en.thread_range(true, n, t, lo, hi);
    disk_shares(ds, lo, hi);
  }
  const DiskCells dc{en.mass.data(), en.radius.data(), en.vx.data(), en.vz.data(), en.w.data(), en.x.data(),
                     en.z.data(), en.inv_mass.data(), k.data(), cell_.data(), sx, sz, z_lo_,
                     static_cast<double>(nx_ - 1), static_cast<double>(nz_ - 1), static_cast<std::int32_t>(nx_)};
#pragma omp parallel num_threads(en.threads())
  {
    std::size_t lo = 0, hi = 0;
    en.thread_range(true, n, static_cast<std::size_t>(omp_get_thread_num()), lo, hi);
    disk_cells(dc, lo, hi);
  }
  const std::size_t cells = nx_ * nz_;
  sums_.resize(8 * cells);  // count, e, e^2, k, f, sxx, sxz, szz per cell
  // Cells by rows to threads: each thread adds, in slot order, the disks whose cell it owns,
  // so every cell's sums run in one order whatever the thread count.
#pragma omp parallel num_threads(en.threads())
  {
    std::size_t r0 = 0, r1 = 0;
    thread_share(nz_, r0, r1);
    const auto c0 = static_cast<std::int64_t>(r0 * nx_), c1 = static_cast<std::int64_t>(r1 * nx_);
    std::fill(sums_.begin() + static_cast<std::ptrdiff_t>(8 * c0), sums_.begin() + static_cast<std::ptrdiff_t>(8 * c1), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t ci = cell_[i];
      if (ci < c0 || ci >= c1) continue;  // a wall disk (-1) or another thread's cell
      double* c = sums_.data() + 8 * ci;
      c[0] += 1;
      c[1] += e[i];
      c[2] += e[i] * e[i];
      c[3] += k[i];
      c[4] += f[i];
      c[5] += sxx_[i];
      c[6] += sxz_[i];
      c[7] += szz_[i];
    }
    for (auto c = static_cast<std::size_t>(c0); c < static_cast<std::size_t>(c1); ++c) {
      const double* sc = sums_.data() + 8 * c;
      if (sc[0] == 0) continue;
      const double inv = 1.0 / sc[0];
      const double me = sc[1] * inv;
      const double vals[7] = {me, sc[2] * inv - me * me, sc[3] * inv, sc[4] * inv, sc[5] / area_, sc[6] / area_, sc[7] / area_};
      for (std::size_t fld = 0; fld < 7; ++fld) acc_[fld * cells + c] += vals[fld];
      occupied_[c] += 1;
    }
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
  en.require_full_state("write_snapshot_vtk");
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
  scalar("id", [&](std::size_t i) { return static_cast<double>(en.id[i]); });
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
