// Neighbour lists: the cell sort of the slots, the search for pairs within the skin, the
// per-pair constants and the tables the sums read.
#include "engine_kernels.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>
#include <numeric>
#include "granwave/core/errors.hpp"
#include "team.hpp"

namespace granwave::dem {

namespace {
// Per-pair constants over pairs [b, e), after the rebuild's search (vectorised, apart from the
// search, whose loop would keep the square root and divisions scalar): for a pair of
// disks mbar = m_i m_j / (m_i + m_j), for a disk and a wall disk (inv_mass 0) the disk's mass;
// eta (dashpot, contact.hpp) of the pair's type.
struct PairConstants {
  const double *inv_mass, *mass;
  const std::uint32_t *pi, *pj;
  double *eta, *imb;
  float* wall;
  double kn_disk, zeta_disk, kn_wall, zeta_wall;
};

GW_CLONES void pair_constants(const PairConstants& c, std::size_t b, std::size_t e) {
  const double *__restrict im = c.inv_mass, *__restrict m = c.mass;
  const std::uint32_t *__restrict pi = c.pi, *__restrict pj = c.pj;
  double *__restrict eta = c.eta, *__restrict imb = c.imb;
  float* __restrict wall = c.wall;
  const double kn_d = c.kn_disk, kn_w = c.kn_wall, zeta_d = c.zeta_disk, zeta_w = c.zeta_wall;
#pragma omp simd
  for (std::size_t p = b; p < e; ++p) {
    const std::size_t i = pi[p], j = pj[p];
    const double massi = m[i], massj = m[j];
    const bool mi = im[i] != 0, mj = im[j] != 0;
    const bool wc = !mi | !mj;
    const double mbar = wc ? (mi ? massi : massj) : reduced_mass(massi, massj);
    const double kn = wc ? kn_w : kn_d, zeta = wc ? zeta_w : zeta_d;
    eta[p] = dashpot(zeta, kn, mbar);
    imb[p] = 1.0 / mbar;
    wall[p] = wc ? 1.0f : 0.0f;
  }
}
}  // namespace

// Counting sort of the slots by cell, ties in particle-id order: a pure function of the
// positions, whatever the order before. Leaves cstart_ holding each cell's slot range.
void Engine::sort_by_cell(const std::vector<int>& cell, int cells) {
  cstart_.assign(static_cast<std::size_t>(cells) + 1, 0);
  order_.resize(n_);
  for (std::size_t s = 0; s < n_; ++s) ++cstart_[static_cast<std::size_t>(cell[s]) + 1];
  for (std::size_t c = 0; c < static_cast<std::size_t>(cells); ++c) cstart_[c + 1] += cstart_[c];
  {
    std::vector<std::uint32_t> fill(cstart_.begin(), cstart_.end() - 1);
    for (std::size_t p = 0; p < n_; ++p) {
      const std::uint32_t s = slot_[p];
      order_[fill[static_cast<std::size_t>(cell[s])]++] = s;
    }
  }
  // Permute every per-slot array through one scratch buffer, the arrays split over threads.
  // (The full-step velocities and forces only when they are current: a step that is not full
  // leaves them stale, and the next full one writes them all.)
  std::vector<std::vector<double>*> dbl{&x_, &z_, &radius_, &mass_, &inv_mass_, &inv_inertia_, &x0_, &z0_,
                                        &drive_shape_, &vxh_, &vzh_, &wh_};
  if (full_state_) dbl.insert(dbl.end(), {&vx_, &vz_, &w_, &fx_, &fz_, &tq_});
  scratch_.resize(static_cast<std::size_t>(threads_));
  team(threads_, [&](const Member m) {
    std::vector<double>& tmp = scratch_[m.t];
    tmp.resize(n_);
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, dbl.size() + 3, b, e);
    for (std::size_t a = b; a < e; ++a) {
      if (a < dbl.size()) {
        auto& v = *dbl[a];
        for (std::size_t k = 0; k < n_; ++k) tmp[k] = v[order_[k]];
        v.swap(tmp);
      } else if (a == dbl.size() + 2) {  // the disks' kinematic records (radius included)
        kin_tmp_.resize(n_);
        for (std::size_t k = 0; k < n_; ++k) kin_tmp_[k] = kin_[order_[k]];
        kin_.swap(kin_tmp_);
      } else if (a == dbl.size()) {
        const auto old = species_;
        for (std::size_t k = 0; k < n_; ++k) species_[k] = old[order_[k]];
      } else if (a == dbl.size() + 1) {
        const auto old = id_;
        for (std::size_t k = 0; k < n_; ++k) id_[k] = old[order_[k]];
      }
    }
  });
  for (std::size_t k = 0; k < n_; ++k) slot_[id_[k]] = static_cast<std::uint32_t>(k);
  walls_.clear();
  for (std::size_t k = 0; k < n_; ++k)
    if (species_[k] != kMobile) walls_.push_back(static_cast<std::uint32_t>(k));
}

namespace {
struct CellGrid {
  const double *x, *z;
  int* cell;
  double cw, ch, zmin;
  int ncx, ncz;
};

// The neighbour-list cell of slots [b, e): column floor(x / w) wrapped into [0, ncx) (as
// ((c % ncx) + ncx) % ncx; x in [0, L) gives c in [0, ncx], ncx where x / w rounds up to it),
// row (z - zmin) / h truncated, at most ncz - 1. The wrap by compares, with the modulo kept
// for columns beyond [-ncx, 2 ncx) (none for positions in the strip), and a function of its
// own, cloned: in the OpenMP region's baseline body the loop makes two integer divisions and
// a scalar floor per disk. The same cells.
GW_CLONES void cells_range(const CellGrid& g, std::size_t b, std::size_t e) {
  const double *__restrict x = g.x, *__restrict z = g.z;
  int* __restrict cell = g.cell;
  const double cw = g.cw, ch = g.ch, zmin = g.zmin;
  const int ncx = g.ncx, ncz = g.ncz;
  int outside = 0;
#pragma omp simd reduction(| : outside)
  for (std::size_t k = b; k < e; ++k) {
    int cx = static_cast<int>(std::floor(x[k] / cw));
    outside |= (cx < -ncx) | (cx >= 2 * ncx);
    cx = cx >= ncx ? cx - ncx : (cx < 0 ? cx + ncx : cx);
    const int cz = std::min(ncz - 1, static_cast<int>((z[k] - zmin) / ch));
    cell[k] = cz * ncx + cx;
  }
  if (outside == 0) [[likely]]
    return;
  for (std::size_t k = b; k < e; ++k) {
    int cx = static_cast<int>(std::floor(x[k] / cw));
    if (cx >= -ncx && cx < 2 * ncx) continue;
    cx = ((cx % ncx) + ncx) % ncx;
    cell[k] = std::min(ncz - 1, static_cast<int>((z[k] - zmin) / ch)) * ncx + cx;
  }
}
}  // namespace

namespace {
// The neighbour search over cells [cb, ce) of the rebuild's grid (slots sorted by cell): for
// each slot i in slot order, the pairs (i, j), j > i in its cell's half stencil, within
// R_i + R_j + skin, the rigid rows' pairs left out; appended to the chunk in that order (each
// disk's summation order). Every candidate is stored and the count advanced by whether it
// is kept, without a branch: the kept ones are about a third, in no pattern a branch
// predictor learns. A function of its own, so that it gets
// the clones.
struct SearchGrid {
  const double *x, *z, *radius;
  const std::uint8_t* species;
  const std::uint32_t* cstart;
  double skin, L;
  int ncx, ncz;
};

GW_CLONES void search_cells(const SearchGrid& g, std::size_t cb, std::size_t ce, std::vector<std::uint32_t>& out_pi,
                            std::vector<std::uint32_t>& out_pj, std::size_t& count) {
  const double *__restrict x = g.x, *__restrict z = g.z, *__restrict radius = g.radius;
  const std::uint8_t* __restrict species = g.species;
  const std::uint32_t* cstart = g.cstart;
  const int ncx = g.ncx, ncz = g.ncz;
  const double skin = g.skin, L = g.L;
  std::size_t cnt = count;
  // (cx, cz) advanced with c and the stencil's columns wrapped by compares: the integer
  // divisions c % ncx, c / ncx and (cx + dx) % ncx (14 per cell, ~1.9 disks per cell) had
  // been a seventh of the search's time.
  int cx = static_cast<int>(cb % static_cast<std::size_t>(ncx)), cz = static_cast<int>(cb / static_cast<std::size_t>(ncx));
  for (std::size_t c = cb; c < ce; ++c, cx = cx + 1 == ncx ? 0 : cx + 1, cz += cx == 0) {
    const int cols[3] = {cx == 0 ? ncx - 1 : cx - 1, cx, cx + 1 == ncx ? 0 : cx + 1};
    // The cell's half stencil, once per cell (in the order the pairs are generated: that
    // order is each disk's summation order). Cells next to each other in that order hold
    // consecutive slots: they are merged into one slot range (the same pairs in the same
    // order, fewer loops over one or two disks each).
    std::uint32_t rb[9], re[9];
    int m = 0;
    std::size_t last = 0, span = 0;
    for (int dz = -1; dz <= 1; ++dz) {
      const int zz = cz + dz;
      if (zz < 0 || zz >= ncz) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        const auto nc = static_cast<std::size_t>(zz * ncx + cols[dx + 1]);
        if (nc < c) continue;  // a cell below holds slots below i: those pairs are its
        if (m > 0 && nc == last + 1) {
          re[m - 1] = cstart[nc + 1];
        } else {
          rb[m] = cstart[nc];
          re[m++] = cstart[nc + 1];
        }
        last = nc;
      }
    }
    for (int u = 0; u < m; ++u) span += re[u] - rb[u];
    const std::size_t room = (cstart[c + 1] - cstart[c]) * span;  // candidates at most
    if (cnt + room > out_pi.size()) {
      const std::size_t grow = std::max(2 * out_pi.size(), cnt + room);
      out_pi.resize(grow);
      out_pj.resize(grow);
    }
    std::uint32_t *__restrict opi = out_pi.data(), *__restrict opj = out_pj.data();
    for (std::uint32_t i = cstart[c]; i < cstart[c + 1]; ++i) {
      const bool mi = species[i] == kMobile;
      const double xi = x[i], zi = z[i], ri = radius[i];
      for (int u = 0; u < m; ++u) {
        for (std::uint32_t j = std::max(rb[u], i + 1); j < re[u]; ++j) {
          const double ddx = min_image(xi - x[j], L);
          const double ddz = zi - z[j];
          const double cut = ri + radius[j] + skin;
          // kept unless both are wall disks (rigid rows) or they are beyond the cut (a NaN
          // distance is kept, as before: the force evaluation's sanity check names it)
          const bool keep = (mi | (species[j] == kMobile)) & !(ddx * ddx + ddz * ddz >= cut * cut);
          opi[cnt] = i;
          opj[cnt] = j;
          cnt += keep;
        }
      }
    }
  }
  count = cnt;
}
}  // namespace

void Engine::build_neighbours() {
  const auto t0 = std::chrono::steady_clock::now();
  double rmax = 0, zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (std::size_t i = 0; i < n_; ++i) {
    rmax = std::max(rmax, radius_[i]);
    zmin = std::min(zmin, z_[i]);
    zmax = std::max(zmax, z_[i]);
  }
  const double reach = 2 * rmax + params_.skin;
  const int ncx = std::max(3, static_cast<int>(std::floor(width_ / reach)));
  const double cw = width_ / ncx;
  const int ncz = std::max(1, static_cast<int>(std::floor((zmax - zmin) / reach)) + 1);
  const double ch = std::max(reach, (zmax - zmin) / ncz + 1e-12);
  const int cells = ncx * ncz;
  std::vector<int>& cell = cell_;
  cell.resize(n_);
  const CellGrid grid{x_.data(), z_.data(), cell.data(), cw, ch, zmin, ncx, ncz};
  team(threads_, [&](const Member m) {
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, n_, b, e);
    cells_range(grid, b, e);
  });
  sort_by_cell(cell, cells);
  const auto& cstart = cstart_;

  // Pairs i < j within R_i + R_j + skin, generated per slot in slot order; each thread takes
  // a contiguous range of cells and the ranges are concatenated in order, so the list is the
  // same for any thread count.
  // Per-thread chunks kept between rebuilds (no allocation, no page faults once grown).
  chunks_.resize(static_cast<std::size_t>(threads_));
  for (Chunk& c : chunks_) c.count = 0;  // all of them: a smaller team than asked leaves some unused
  const SearchGrid sg{x_.data(), z_.data(), radius_.data(), species_.data(), cstart.data(), params_.skin, width_, ncx, ncz};
  team(threads_, [&](const Member mem) {
    // The cells whose slots start in the thread's share of the disks (balanced by the threads'
    // measured speeds, as the force evaluation): any contiguous split gives the same list.
    std::size_t sb = 0, se = 0;
    const std::size_t tid = mem.t;
    thread_range(true, n_, tid, mem.T, sb, se);
    const auto first_cell = [&](std::size_t slot) {
      return static_cast<std::size_t>(std::lower_bound(cstart.begin(), cstart.begin() + cells, slot) - cstart.begin());
    };
    const std::size_t cb = tid == 0 ? 0 : first_cell(sb);
    const std::size_t ce = tid + 1 == mem.T ? static_cast<std::size_t>(cells) : first_cell(se);
    Chunk& out = chunks_[tid];
    search_cells(sg, cb, ce, out.pi, out.pj, out.count);
  });
  // Concatenated in thread order (the same list for any thread count), each thread copying
  // its own chunk.
  std::vector<std::size_t> offset(chunks_.size() + 1, 0);
  for (std::size_t t = 0; t < chunks_.size(); ++t) offset[t + 1] = offset[t] + chunks_[t].count;
  const std::size_t total = offset.back();
  pi_.resize(total);
  pj_.resize(total);
  p_eta_.resize(total);
  p_wall_.resize(total);
  p_imb_.resize(total);
  const PairConstants pc{inv_mass_.data(), mass_.data(), pi_.data(), pj_.data(), p_eta_.data(), p_imb_.data(),
                         p_wall_.data(), params_.disk.kn, params_.disk.zeta, params_.wall.kn, params_.wall.zeta};
  team(threads_, [&](const Member m) {
    const Chunk& c = chunks_[m.t];
    const auto o = static_cast<std::ptrdiff_t>(offset[m.t]);
    const auto k = static_cast<std::ptrdiff_t>(c.count);
    std::copy(c.pi.begin(), c.pi.begin() + k, pi_.begin() + o);
    std::copy(c.pj.begin(), c.pj.begin() + k, pj_.begin() + o);
    pair_constants(pc, offset[m.t], offset[m.t + 1]);
  });
  const std::size_t np = pi_.size();
  pf_.resize(np + 1);  // written in full by every force evaluation
  pf_[np] = Engine::PairForce{0, 0, 0, 0};  // the zero record of absent entries
  // Pair lists per slot (pairs are ordered by pi): a fixed summation order per particle.
  first_start_.assign(n_ + 1, 0);
  second_start_.assign(n_ + 1, 0);
  for (std::size_t p = 0; p < np; ++p) {
    ++first_start_[pi_[p] + 1];
    ++second_start_[pj_[p] + 1];
  }
  for (std::size_t i = 0; i < n_; ++i) {
    first_start_[i + 1] += first_start_[i];
    second_start_[i + 1] += second_start_[i];
  }
  second_pair_.assign(np, 0);
  std::vector<std::uint32_t> fill(second_start_.begin(), second_start_.end() - 1);
  for (std::size_t p = 0; p < np; ++p) second_pair_[fill[pj_[p]]++] = static_cast<std::uint32_t>(p);
  // The sums' table: each slot's first four pairs as first disk, then as second (np: absent),
  // as byte offsets of their 32-byte records (the sums' loads take no index shift), so np + 1
  // records must lie within 4 GiB.
  static_assert(sizeof(PairForce) == kRecordBytes && sizeof(Share) == kRecordBytes, "the table's offsets");
  if (np >= (std::size_t{1} << 32) / kRecordBytes - 1)
    throw InputError("too many contact pairs for the sums' table: " + std::to_string(np) + " (at most " +
                     std::to_string((std::size_t{1} << 32) / kRecordBytes - 2) + ")");
  // (every entry written in the parallel loop: no serial fill of the 1.3 MB first)
  sum_table_.resize(kTable * n_);
  sum_overflow_.resize(n_);
  const auto absent = static_cast<std::uint32_t>(np);
  team(threads_, [&](const Member m) {
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, n_, b, e);
    for (std::size_t i = b; i < e; ++i) {
      std::uint32_t* t = sum_table_.data() + kTable * i;
      const std::uint32_t f0 = first_start_[i], nf = first_start_[i + 1] - f0;
      const std::uint32_t s0 = second_start_[i], ns = second_start_[i + 1] - s0;
      for (std::uint32_t u = 0; u < kTableSide; ++u) t[u] = kRecordBytes * (u < nf ? f0 + u : absent);
      for (std::uint32_t u = 0; u < kTableSide; ++u)
        t[kTableSide + u] = kRecordBytes * (u < ns ? second_pair_[s0 + u] : absent);
      sum_overflow_[i] = nf > kTableSide || ns > kTableSide;
    }
  });
  // The contact sums' ring (forces_and_kick), on one thread only and only if the list's shares
  // would be large: on two threads the separate pass is faster, and so it is on one with a list
  // whose shares fit the cache. Disk i is summed at the first
  // block start at or past first_start[i + 1], so within a block of it; its oldest pair is
  // `lag` before that at most, and the ring must reach it from the end of the block just done.
  ring_size_ = 0;
  if (threads_ == 1 && static_cast<double>(np) * (sizeof(Share) + sizeof(double)) >= params_.contact_ring_bytes) {
    std::size_t lag = 0;
    for (std::size_t i = 0; i < n_; ++i) {
      const std::size_t oldest = second_start_[i] < second_start_[i + 1] ? second_pair_[second_start_[i]] : first_start_[i];
      lag = std::max<std::size_t>(lag, first_start_[i + 1] - oldest);
    }
    ring_size_ = 2 * kPairBlock;  // a power of two, a whole number of kernel blocks
    while (ring_size_ < lag + 4 * kPairBlock) ring_size_ *= 2;
  }
  kick_max2_.assign((n_ + kKickGroup - 1) / kKickGroup, 0.0);
  kick_groups_valid_ = false;  // slots permuted: the next force evaluation takes the global margin
  xb_ = x_;
  zb_ = z_;
  ++profile_.rebuilds;
  profile_.pairs = np;
  profile_.neighbour_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace granwave::dem
