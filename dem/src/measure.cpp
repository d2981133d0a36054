#include "granwave/dem/measure.hpp"

#include <algorithm>
#include <bit>
#include <filesystem>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "granwave/core/atomic_file.hpp"
#include "simd.hpp"
#include "team.hpp"

namespace granwave::dem {

namespace {


struct DiskCells {
  const double *x, *z, *inv_mass;
  std::int32_t *cell, *block_lo, *block_hi;
  double sx, sz, z_lo, cx_max, cz_max;
  std::int32_t nx;
};

// Slots per block of the binning's scan (FieldSampler::sample).
constexpr std::size_t kBinBlock = 64;

// Per disk over slots [b, e): its sampling cell (-1: a wall disk). The cell's coordinates are
// clamped as doubles and converted to 32-bit integers, which vectorises. Then per block of
// kBinBlock slots in [b, e) (b a multiple of kBinBlock, e too or the last slot) the least and
// the largest cell of its mobile disks (INT32_MAX and -1 for a block of walls), so that the
// binning can pass over the blocks that hold none of a thread's cells.
GW_CLONES void disk_cells(const DiskCells& s, std::size_t b, std::size_t e) {
  const double *__restrict x = s.x, *__restrict z = s.z, *__restrict im = s.inv_mass;
  std::int32_t* __restrict cell = s.cell;
  const double sx = s.sx, sz = s.sz, z_lo = s.z_lo, cx_max = s.cx_max, cz_max = s.cz_max;
  const std::int32_t nx = s.nx;
#pragma omp simd
  for (std::size_t i = b; i < e; ++i) {
    const double fx = std::clamp(std::floor(x[i] * sx), 0.0, cx_max);
    const double fz = std::clamp(std::floor((z[i] - z_lo) * sz), 0.0, cz_max);
    const auto c = static_cast<std::int32_t>(fz) * nx + static_cast<std::int32_t>(fx);
    cell[i] = im[i] != 0 ? c : -1;  // walls have inv_mass 0
  }
  for (std::size_t k = b; k < e; k += kBinBlock) {
    const std::size_t ke = std::min(e, k + kBinBlock);
    std::int32_t lo = INT32_MAX, hi = -1;
#pragma omp simd reduction(min : lo) reduction(max : hi)
    for (std::size_t i = k; i < ke; ++i) {
      const std::int32_t c = cell[i];
      lo = std::min(lo, c < 0 ? INT32_MAX : c);
      hi = std::max(hi, c);
    }
    s.block_lo[k / kBinBlock] = lo;
    s.block_hi[k / kBinBlock] = hi;
  }
}

struct BinDisks {
  const std::int32_t *cell, *block_lo, *block_hi;
  const double *e, *k, *f, *sxx, *sxz, *szz;
  double* sums;  // per cell: count, e, e^2, k, f, sxx, sxz, szz
  std::size_t n;
};

// Adds, in slot order, each disk whose cell lies in [c0, c1) to its cell's sums, passing over
// the blocks of slots that hold no such disk (a thread's rows of cells lie in about its own
// share of the slots, which are ordered by the neighbour grid's rows). A cell's sums stay in two vector
// registers while consecutive disks fall in it (2.8 in a row in the letter's packing: slots
// run along x within each neighbour-list row, which straddles two rows of cells) and go to
// memory when the cell changes: the same additions in the same order as adding each disk to
// the sums in memory, with fewer of the store-to-load round trips that chained them. Cloned: in the lambda's baseline build g++ kept the two vectors (two SSE halves
// each) on the stack, and it was slower than the scalar sums.
GW_CLONES void bin_disks(const BinDisks& b, std::int64_t c0, std::int64_t c1) {
  const std::int32_t* __restrict cell = b.cell;
  const double *__restrict pe = b.e, *__restrict pk = b.k, *__restrict pf = b.f, *__restrict pxx = b.sxx,
                           *__restrict pxz = b.sxz, *__restrict pzz = b.szz;
  double* __restrict sums = b.sums;
  std::int64_t cur = -1;
  V4 r_lo{}, r_hi{};  // the current cell's (count, e, e^2, k) and (f, sxx, sxz, szz)
  for (std::size_t k = 0; k < b.n; k += kBinBlock) {
    if (b.block_hi[k / kBinBlock] < c0 || b.block_lo[k / kBinBlock] >= c1) continue;
    const std::size_t ke = std::min(b.n, k + kBinBlock);
    for (std::size_t i = k; i < ke; ++i) {
      const std::int64_t ci = cell[i];
      if (ci < c0 || ci >= c1) continue;  // a wall disk (-1) or another thread's cell
      if (ci != cur) {
        if (cur >= 0) {
          __builtin_memcpy(sums + 8 * cur, &r_lo, sizeof r_lo);
          __builtin_memcpy(sums + 8 * cur + 4, &r_hi, sizeof r_hi);
        }
        cur = ci;
        __builtin_memcpy(&r_lo, sums + 8 * cur, sizeof r_lo);
        __builtin_memcpy(&r_hi, sums + 8 * cur + 4, sizeof r_hi);
      }
      const double ei = pe[i];
      r_lo += V4{1.0, ei, ei * ei, pk[i]};
      r_hi += V4{pf[i], pxx[i], pxz[i], pzz[i]};
    }
  }
  if (cur >= 0) {
    __builtin_memcpy(sums + 8 * cur, &r_lo, sizeof r_lo);
    __builtin_memcpy(sums + 8 * cur + 4, &r_hi, sizeof r_hi);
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
      acc_(8 * nx * nz, 0.0) {}

void FieldSampler::sample(const Engine& en) {
  const std::size_t n = en.size();
  // Per disk: the contact sums and the kinetic energy (the engine's force evaluation makes them
  // on a step that asks, Output::sample or contacts; else the engine computes them, the
  // kinetic energies only from a full-step state: std::logic_error otherwise), and its cell.
  const std::vector<double>& k = en.kinetic_energies();
  const Engine::ContactSums& cs = en.contact_sums();
  const std::vector<double>&e = cs.e, &f = cs.f, &sxx = cs.sxx, &sxz = cs.sxz, &szz = cs.szz;
  cell_.resize(n);
  const std::size_t blocks = (n + kBinBlock - 1) / kBinBlock;
  block_lo_.resize(blocks);
  block_hi_.resize(blocks);
  const double sx = static_cast<double>(nx_) / width_, sz = static_cast<double>(nz_) / (z_hi_ - z_lo_);
  const DiskCells dc{en.x().data(), en.z().data(), en.inv_mass().data(), cell_.data(), block_lo_.data(), block_hi_.data(), sx, sz, z_lo_,
                     static_cast<double>(nx_ - 1), static_cast<double>(nz_ - 1), static_cast<std::int32_t>(nx_)};
  const std::size_t cells = nx_ * nz_;
  sums_.resize(8 * cells);  // count, e, e^2, k, f, sxx, sxz, szz per cell
  SpinBarrier barrier;  // (one region with a barrier of its own: libgomp's make system calls)
  team(en.threads(), [&](const Member m) {
    std::size_t lo = 0, hi = 0;
    en.thread_range(true, n, m.t, m.T, lo, hi);
    // cut on whole blocks, so that each block's least and largest cell are one thread's
    const auto cut = [&](std::size_t s) { return s == n ? n : s / kBinBlock * kBinBlock; };
    lo = cut(lo);
    hi = cut(hi);
    disk_cells(dc, lo, hi);
    barrier.wait(static_cast<unsigned>(m.T));
    // Cells by rows to threads: each thread adds, in slot order, the disks whose cell it owns,
    // so every cell's sums run in one order whatever the thread count and whatever the split.
    // The rows split as the engine splits the disks, by the threads' measured speeds (the two
    // cores of a shared machine can differ).
    std::size_t r0 = 0, r1 = 0;
    en.thread_range(true, nz_, m.t, m.T, r0, r1);
    const auto c0 = static_cast<std::int64_t>(r0 * nx_), c1 = static_cast<std::int64_t>(r1 * nx_);
    std::fill(sums_.begin() + static_cast<std::ptrdiff_t>(8 * c0), sums_.begin() + static_cast<std::ptrdiff_t>(8 * c1), 0.0);
    const BinDisks bd{cell_.data(), block_lo_.data(), block_hi_.data(), e.data(), k.data(), f.data(), sxx.data(), sxz.data(), szz.data(), sums_.data(), n};
    bin_disks(bd, c0, c1);
    accumulate(static_cast<std::size_t>(c0), static_cast<std::size_t>(c1), 1.0);
  });
  ++samples_;
}

void FieldSampler::sample(const ParticleValues& p, double weight, const std::function<void(std::vector<double>&)>& reduce) {
  const std::size_t n = p.n;
  cell_.resize(n);
  const std::size_t blocks = (n + kBinBlock - 1) / kBinBlock;
  block_lo_.resize(blocks);
  block_hi_.resize(blocks);
  const double sx = static_cast<double>(nx_) / width_, sz = static_cast<double>(nz_) / (z_hi_ - z_lo_);
  const DiskCells dc{p.x, p.z, p.inv_mass, cell_.data(), block_lo_.data(), block_hi_.data(), sx, sz, z_lo_,
                     static_cast<double>(nx_ - 1), static_cast<double>(nz_ - 1), static_cast<std::int32_t>(nx_)};
  disk_cells(dc, 0, n);
  const std::size_t cells = nx_ * nz_;
  sums_.assign(8 * cells, 0.0);
  const BinDisks bd{cell_.data(), block_lo_.data(), block_hi_.data(), p.e, p.k, p.f, p.sxx, p.sxz, p.szz, sums_.data(), n};
  bin_disks(bd, 0, static_cast<std::int64_t>(cells));
  if (reduce) reduce(sums_);
  accumulate(0, cells, weight);
  ++samples_;
}

// Each cell's sample values from its sums (two rows of four: one division by the area for the
// three stress components), added with weight w to its window sums beside its samples' weight.
// (w = 1 multiplies exactly: the engine's windows are plain means.)
void FieldSampler::accumulate(std::size_t c0, std::size_t c1, double w) {
  const double* __restrict sums = sums_.data();
  double* __restrict acc = acc_.data();
  for (std::size_t c = c0; c < c1; ++c) {
    const double* sc = sums + 8 * c;
    if (sc[0] == 0) continue;
    const double inv = 1.0 / sc[0];
    V4 s_lo, s_hi, a_lo, a_hi;
    __builtin_memcpy(&s_lo, sc, sizeof s_lo);      // count, e, e^2, k
    __builtin_memcpy(&s_hi, sc + 4, sizeof s_hi);  // f, sxx, sxz, szz
    const V4 mean = s_lo * inv;
    const V4 stress = s_hi / area_;
    const double me = mean[1];
    __builtin_memcpy(&a_lo, acc + 8 * c, sizeof a_lo);
    __builtin_memcpy(&a_hi, acc + 8 * c + 4, sizeof a_hi);
    a_lo += V4{me, mean[2] - me * me, mean[3], s_hi[0] * inv} * w;  // E, T, K, F
    a_hi += V4{stress[1], stress[2], stress[3], 1.0} * w;          // sxx, sxz, szz, samples
    __builtin_memcpy(acc + 8 * c, &a_lo, sizeof a_lo);
    __builtin_memcpy(acc + 8 * c + 4, &a_hi, sizeof a_hi);
  }
}

void FieldSampler::finish_window(std::vector<std::vector<double>>& frames) {
  const std::size_t cells = nx_ * nz_;
  frames.assign(specs().size(), std::vector<double>(cells, 0.0));
  for (std::size_t fld = 0; fld < specs().size(); ++fld)
    for (std::size_t c = 0; c < cells; ++c) {
      const double samples = acc_[8 * c + 7];
      frames[fld][c] = samples > 0 ? acc_[8 * c + fld] / samples : 0.0;
    }
  std::fill(acc_.begin(), acc_.end(), 0.0);
  samples_ = 0;
}

namespace {
}  // namespace

// VTK XML PolyData with the arrays' bytes appended raw (little-endian, exact; each block its
// UInt64 byte count first): formatting ASCII numbers would cost hundreds of steps per
// 40,000-disk snapshot while the other thread waits. The header is written last, once every
// block's offset is known.
void write_snapshot_vtp(const std::string& file, const Engine& en) {
  static_assert(std::endian::native == std::endian::little, "the appended data is declared LittleEndian");
  en.require_full_state("write_snapshot_vtp");
  const Engine::ContactSums& cs = en.contact_sums();
  const std::vector<double>& ke = en.kinetic_energies();
  const std::size_t n = en.size();
  std::size_t m = 0;
  double fmean = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (en.species()[i] == kMobile) {
      ++m;
      fmean += cs.f[i];
    }
  fmean = m ? fmean / static_cast<double>(m) : 1.0;
  std::string blocks, arrays;
  blocks.reserve(n * 20 * sizeof(double) + 64);
  auto block = [&](const void* data, std::size_t bytes) {
    const std::size_t offset = blocks.size();
    const std::uint64_t count = bytes;
    blocks.append(reinterpret_cast<const char*>(&count), sizeof count);
    blocks.append(static_cast<const char*>(data), bytes);
    return offset;
  };
  auto declare = [](const char* type, const std::string& name, int components, std::size_t offset) {
    return "<DataArray type=\"" + std::string(type) + "\" Name=\"" + name + "\" NumberOfComponents=\"" +
           std::to_string(components) + "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
  };
  std::vector<double> d(3 * n);
  auto scalar = [&](const char* name, auto get) {
    for (std::size_t i = 0; i < n; ++i) d[i] = get(i);
    arrays += declare("Float64", name, 1, block(d.data(), n * sizeof(double)));
  };
  auto vector = [&](const char* name, Engine::View a, Engine::View b) {  // (a, b, 0) per disk
    for (std::size_t i = 0; i < n; ++i) d[3 * i] = a[i], d[3 * i + 1] = b[i], d[3 * i + 2] = 0.0;
    return declare("Float64", name, 3, block(d.data(), 3 * n * sizeof(double)));
  };
  const double t = en.time();
  std::string time_array = declare("Float64", "TimeValue", 1, block(&t, sizeof t));
  time_array.insert(time_array.find(" format="), " NumberOfTuples=\"1\"");  // (field data need it)
  scalar("radius", [&](std::size_t i) { return en.radius()[i]; });
  std::vector<std::int64_t> ints(n);
  for (std::size_t i = 0; i < n; ++i) ints[i] = en.id()[i];
  arrays += declare("Int64", "id", 1, block(ints.data(), n * sizeof(std::int64_t)));
  std::vector<std::int32_t> species(n);
  for (std::size_t i = 0; i < n; ++i) species[i] = en.species()[i];
  arrays += declare("Int32", "species", 1, block(species.data(), n * sizeof(std::int32_t)));
  arrays += vector("velocity", en.vx(), en.vz());
  scalar("spin", [&](std::size_t i) { return en.w()[i]; });
  arrays += vector("force", en.fx(), en.fz());
  scalar("contact_force_sum", [&](std::size_t i) { return cs.f[i]; });
  scalar("force_over_mean", [&](std::size_t i) { return fmean == 0 ? 0.0 : cs.f[i] / fmean; });
  scalar("elastic_energy", [&](std::size_t i) { return cs.e[i]; });
  scalar("kinetic_energy", [&](std::size_t i) { return ke[i]; });
  const std::string points = vector("Points", en.x(), en.z());
  for (std::size_t i = 0; i < n; ++i) ints[i] = static_cast<std::int64_t>(i);  // one vertex per disk
  const std::string connectivity = declare("Int64", "connectivity", 1, block(ints.data(), n * sizeof(std::int64_t)));
  for (std::size_t i = 0; i < n; ++i) ints[i] = static_cast<std::int64_t>(i + 1);
  const std::string offsets = declare("Int64", "offsets", 1, block(ints.data(), n * sizeof(std::int64_t)));
  std::ostringstream head;
  head.precision(17);
  head << "<?xml version=\"1.0\"?>\n<!-- granwave DEM snapshot, t = " << t
       << " tau: one vertex per disk (walls too: species 1 bottom, 2 top); lengths in d, time in tau -->\n"
       << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n"
       << "<FieldData>\n" << time_array << "</FieldData>\n"
       << "<Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
       << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
       << "<PointData Scalars=\"radius\" Vectors=\"velocity\">\n" << arrays << "</PointData>\n"
       << "<Points>\n" << points << "</Points>\n<Verts>\n" << connectivity << offsets << "</Verts>\n"
       << "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  write_file_atomic(file, head.str() + blocks + "\n</AppendedData>\n</VTKFile>\n");
}

void write_snapshot_collection(const std::filesystem::path& dir, double dt) {
  std::vector<std::int64_t> steps;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    const std::string name = f.path().filename().string();
    if (name.rfind("snapshot_", 0) != 0 || f.path().extension() != ".vtp") continue;
    const std::string digits = name.substr(9, name.size() - 9 - 4);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos) steps.push_back(std::stoll(digits));
  }
  std::sort(steps.begin(), steps.end());
  std::ostringstream out;
  out.precision(17);
  out << "<?xml version=\"1.0\"?>\n<!-- granwave DEM snapshots of this run; timestep in tau -->\n"
      << "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n";
  for (const auto s : steps)
    out << "<DataSet timestep=\"" << static_cast<double>(s) * dt << "\" part=\"0\" file=\"snapshot_" << s << ".vtp\"/>\n";
  out << "</Collection>\n</VTKFile>\n";
  write_file_atomic(dir / "snapshots.pvd", out.str());
}

}  // namespace granwave::dem
