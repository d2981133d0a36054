// Per-disk sums: the forces and torques of each disk's pairs in a fixed order, with the
// half kicks, and the contact sums the field sampler reads (see engine_kernels.hpp).
#include "engine_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include "team.hpp"

namespace granwave::dem {

GW_CLONES void ring_sums(RingSums& rs, std::size_t done) {
  typedef std::uint32_t U8 __attribute__((vector_size(32)));
  const auto np = static_cast<std::uint32_t>(rs.np), base = static_cast<std::uint32_t>(rs.q_base),
             mask = static_cast<std::uint32_t>(rs.q_mask), zero = mask + 1;
  auto slot = [=](std::uint32_t p) { return p == np ? zero : ((p - base) & mask); };
  std::size_t i = rs.next;
  for (; i < rs.end && rs.first_start[i + 1] <= done; ++i) {
    // The eight entries' ring slots at once, as byte offsets like the table's (an absent
    // entry: the zero share); with B = kRecordBytes, B ((p - base) & mask) = (B p - B base) & B mask.
    constexpr std::uint32_t B = kRecordBytes;
    U8 tv;
    __builtin_memcpy(&tv, rs.table + kTable * i, sizeof tv);
    const U8 uv = tv == B * np ? U8{} + B * zero : (tv - B * base) & (B * mask);
    std::uint32_t u[kTable];
    __builtin_memcpy(u, &uv, sizeof u);
    disk_contact_sum(rs, u, i, slot);
  }
  rs.next = i;
}

// Per-disk sums of the pair forces and torques, then the half kick, over slots [b, e): each
// disk adds its pair records in a fixed order (as first disk, then as second), one 4-wide
// vector (fx, fz, ti, tj) per pair (V4, simd.hpp). The first four pairs on each side come
// from the rebuild's table (an absent one is the zero record): no loop exits, which
// mispredict on the varying counts, and no index arithmetic.

// Disk i's contact sums (Engine::contact_sums) from its pairs' shares, through the table t of
// its first four pairs per side, then its other pairs (first side, then second) in pair order.
[[gnu::always_inline]] inline void contact_sum(const SumKernel& k, const std::uint32_t* __restrict t, std::size_t i) {
  disk_contact_sum(k, t, i, [](std::uint32_t p) { return p; });
}

// The contact sums alone over slots [b, e) (Engine::contact_sums on demand).
GW_CLONES void contact_sum_range(const SumKernel& k, std::size_t b, std::size_t e) {
  for (std::size_t i = b; i < e; ++i) contact_sum(k, k.table + kTable * i, i);
}

// The shares alone over pairs [b, e), from the current positions and stored forces (vectorised;
// the overlap as the kernel's).
GW_CLONES void pair_share_range(const PairKernel& k, std::size_t b, std::size_t e) {
  const double L = k.L, kn = k.kn;
  const double *__restrict x = k.x, *__restrict z = k.z, *__restrict r = k.r;
  const Engine::PairForce* __restrict pf = k.pf;
  const std::uint32_t *__restrict pi = k.pi, *__restrict pj = k.pj;
  double *__restrict q = k.q, *__restrict qzz = k.qzz;
#pragma omp simd
  for (std::size_t p = b; p < e; ++p) {
    const std::size_t i = pi[p], j = pj[p];
    const double dx = min_image(x[i] - x[j], L);
    const double dz = z[i] - z[j];
    const double r2 = dx * dx + dz * dz, rs = r[i] + r[j];
    const double d = r2 < rs * rs ? rs - std::sqrt(r2) : 0.0;
    pair_share(d, dx, dz, pf[p].fx, pf[p].fz, kn, q + 4 * p, qzz[p]);
  }
}

// Disk i's sums of its pair records pf, first side a and second side c (the table's tree, then
// its other pairs in pair order): (F_x, F_z, T) = (a_x - c_x, a_z - c_z, a_ti + c_tj), in the
// first three lanes.
[[gnu::always_inline]] inline void force_sum(const SumKernel& k, const V4* __restrict pf, std::size_t i, V4& out) {
  const std::uint32_t* __restrict t = k.table + kTable * i;  // byte offsets of records
  V4 a = (*at_bytes(pf, t[0]) + *at_bytes(pf, t[1])) + (*at_bytes(pf, t[2]) + *at_bytes(pf, t[3]));
  V4 c = (*at_bytes(pf, t[4]) + *at_bytes(pf, t[5])) + (*at_bytes(pf, t[6]) + *at_bytes(pf, t[7]));
  if (k.overflow[i]) [[unlikely]] {  // more than four pairs on a side
    for (std::uint32_t p = k.first_start[i] + kTableSide; p < k.first_start[i + 1]; ++p) a += pf[p];
    for (std::uint32_t q = k.second_start[i] + kTableSide; q < k.second_start[i + 1]; ++q)
      c += pf[k.second_pair[q]];
  }
  const V4 d = a - c, u = a + __builtin_shuffle(c, V4i{0, 1, 3, 2});
  out = __builtin_shuffle(d, u, V4i{0, 1, 6, 3});
}
// Four doubles from p into v, and from v to p (no alignment asked).
[[gnu::always_inline]] inline void load4(const double* p, V4& v) { __builtin_memcpy(&v, p, sizeof v); }
[[gnu::always_inline]] inline void store4(double* p, const V4& v) { __builtin_memcpy(p, &v, sizeof v); }

// Also the next step's first half kick and the velocities predicted at its end (written here,
// beside the full-step ones, so the step's first pass only drifts); returns the largest |h a|^2, and
// writes each group's into group_max2 (b is a multiple of kKickGroup). kFull: also write the
// full-step velocities and the forces (the same arithmetic either way). kKin: also write the
// full-step kinetic energies (the field sampler's; one stream instead of the three velocities,
// which it would read back with the masses and radii).
template <bool kFull, bool kKin>
[[gnu::always_inline]] inline double sum_and_kick_body(const SumKernel& k, std::size_t b, std::size_t e) {
  const auto* __restrict pf = reinterpret_cast<const V4*>(k.pf);
  const double *__restrict im = k.inv_mass, *__restrict ii = k.inv_inertia;
  double *__restrict Fx = k.Fx, *__restrict Fz = k.Fz, *__restrict T = k.T, *__restrict vx = k.vx,
                     *__restrict vz = k.vz, *__restrict w = k.w, *__restrict vxh = k.vxh, *__restrict vzh = k.vzh,
                     *__restrict wh = k.wh;
  detail::Kin* __restrict kin = k.kin;
  const double *__restrict mass = k.mass, *__restrict rad = k.radius;
  double* __restrict ke = k.ke;
  const double h_end = k.h_end, h = k.h;
  double dv2 = 0;
  for (std::size_t g0 = b; g0 < e; g0 += kKickGroup) {
    const std::size_t ge = std::min(e, g0 + kKickGroup);
    // Four disks at a time: their sums transposed into rows (F_x, F_z, T) of four disks, the
    // kick on the rows (the same operations per disk as the scalar loop below), the predicted
    // velocities transposed back into the disks' records (with their radii, unchanged).
    V4 gm4{};
    std::size_t i = g0;
    for (; i + 4 <= ge; i += 4) {
      V4 s4[4], f[4];
      for (int u = 0; u < 4; ++u) force_sum(k, pf, i + static_cast<std::size_t>(u), s4[u]);
      transpose4(s4[0], s4[1], s4[2], s4[3], f);
      const V4 sx = f[0], sz = f[1], st = f[2];
      if constexpr (kFull) {
        store4(Fx + i, sx);
        store4(Fz + i, sz);
        store4(T + i, st);
      }
      V4 imi, iii, hx, hz, hw;
      load4(im + i, imi);
      load4(ii + i, iii);
      load4(vxh + i, hx);
      load4(vzh + i, hz);
      load4(wh + i, hw);
      V4 fvx, fvz, fw;
      full_kick(hx, sx, imi, h_end, fvx);
      full_kick(hz, sz, imi, h_end, fvz);
      full_kick(hw, st, iii, h_end, fw);
      if constexpr (kFull) {
        store4(vx + i, fvx);
        store4(vz + i, fvz);
        store4(w + i, fw);
      }
      V4 r4;
      load4(rad + i, r4);
      if constexpr (kKin) {
        V4 m4, e4;
        load4(mass + i, m4);
        kinetic_energy_of(m4, r4, fvx, fvz, fw, e4);
        store4(ke + i, e4);
      }
      V4 px, pz, pw, ax, az, aw;
      half_kick(fvx, sx, imi, h, hx, px, ax);
      half_kick(fvz, sz, imi, h, hz, pz, az);
      half_kick(fw, st, iii, h, hw, pw, aw);
      store4(vxh + i, hx);
      store4(vzh + i, hz);
      store4(wh + i, hw);
      V4 rec[4];
      transpose4(px, pz, pw, r4, rec);  // Kin{vx, vz, w, R}
      for (int u = 0; u < 4; ++u) __builtin_memcpy(&kin[i + u], &rec[u], sizeof(V4));
      const V4 a2 = ax * ax + az * az;
      gm4 = gm4 < a2 ? a2 : gm4;
    }
    double gm = std::max(std::max(gm4[0], gm4[1]), std::max(gm4[2], gm4[3]));
    for (; i < ge; ++i) {
      V4 f;
      force_sum(k, pf, i, f);
      const double sx = f[0], sz = f[1], st = f[2];
      if constexpr (kFull) {
        Fx[i] = sx;
        Fz[i] = sz;
        T[i] = st;
      }
      // v_n = v_{n-1/2} + (h_end F) / m (walls: inv_mass = 0, their velocities set by place_walls);
      // then v_{n+1/2} = v_n + a and the prediction v_{n+1/2} + a, a = (h F) / m: the same
      // operations, in the same order, as two separate kicks.
      double fvx, fvz, fw;
      full_kick(vxh[i], sx, im[i], h_end, fvx);
      full_kick(vzh[i], sz, im[i], h_end, fvz);
      full_kick(wh[i], st, ii[i], h_end, fw);
      if constexpr (kFull) {
        vx[i] = fvx;
        vz[i] = fvz;
        w[i] = fw;
      }
      if constexpr (kKin) ke[i] = disk_kinetic_energy(mass[i], rad[i], fvx, fvz, fw);
      const double ax = next_half_kick(fvx, sx, im[i], h, vxh[i], kin[i].vx);
      const double az = next_half_kick(fvz, sz, im[i], h, vzh[i], kin[i].vz);
      next_half_kick(fw, st, ii[i], h, wh[i], kin[i].w);
      gm = std::max(gm, ax * ax + az * az);
    }
    k.group_max2[g0 / kKickGroup] = gm;
    dv2 = std::max(dv2, gm);
  }
  return dv2;
}

// The four variants (half, full, and each with the kinetic energies), each with the AVX2 and
// AVX-512 clones (an always-inline body takes its caller's target).
GW_CLONES double sum_and_kick_full(const SumKernel& k, std::size_t b, std::size_t e) {
  return sum_and_kick_body<true, false>(k, b, e);
}
GW_CLONES double sum_and_kick_half(const SumKernel& k, std::size_t b, std::size_t e) {
  return sum_and_kick_body<false, false>(k, b, e);
}
GW_CLONES double sum_and_kick_full_kin(const SumKernel& k, std::size_t b, std::size_t e) {
  return sum_and_kick_body<true, true>(k, b, e);
}
GW_CLONES double sum_and_kick_kin(const SumKernel& k, std::size_t b, std::size_t e) {
  return sum_and_kick_body<false, true>(k, b, e);
}

void Engine::prepare_contact_sums(bool shares) const {
  for (auto* v : {&csum_.e, &csum_.f, &csum_.sxx, &csum_.sxz, &csum_.szz}) v->resize(n_);
  if (!shares) return;
  const std::size_t np = pi_.size();
  share_.resize(np + 1);
  share_zz_.resize(np + 1);
  share_[np] = Share{0, 0, 0, 0};  // the zero share of absent table entries
  share_zz_[np] = 0.0;
}

const Engine::ContactSums& Engine::contact_sums() const {
  if (csum_step_ == steps_) return csum_;  // made by this step's force evaluation
  // The same shares and sums from the stored forces: per pair, then per disk over its pairs in
  // a fixed order (independent of the thread count), split as the force evaluation is.
  prepare_contact_sums(true);
  PairKernel k{};
  k.x = x_.data();
  k.z = z_.data();
  k.r = radius_.data();
  k.pi = pi_.data();
  k.pj = pj_.data();
  k.pf = const_cast<PairForce*>(pf_.data());  // read only here
  k.kn = params_.disk.kn;
  k.L = width_;
  k.q = reinterpret_cast<double*>(share_.data());
  k.qzz = share_zz_.data();
  SumKernel sk{};
  sk.first_start = first_start_.data();
  sk.second_start = second_start_.data();
  sk.second_pair = second_pair_.data();
  sk.table = sum_table_.data();
  sk.overflow = sum_overflow_.data();
  sk.q = reinterpret_cast<const V4*>(share_.data());
  sk.qzz = share_zz_.data();
  sk.ce = csum_.e.data();
  sk.cf = csum_.f.data();
  sk.csxx = csum_.sxx.data();
  sk.csxz = csum_.sxz.data();
  sk.cszz = csum_.szz.data();
  const std::size_t np = pi_.size();
  SpinBarrier barrier;
  team(threads_, [&](const Member m) {
    std::size_t lo = 0, hi = 0;
    thread_range(false, np, m.t, m.T, lo, hi);
    pair_share_range(k, lo, hi);
    barrier.wait(static_cast<unsigned>(m.T));
    thread_range(true, n_, m.t, m.T, lo, hi);
    contact_sum_range(sk, lo, hi);
  });
  csum_step_ = steps_;
  return csum_;
}

const std::vector<double>& Engine::kinetic_energies() const {
  if (kin_e_step_ == steps_) return kin_e_;  // made by this step's force sums
  require_full_state("Engine::kinetic_energies");
  kin_e_.resize(n_);
  for (std::size_t i = 0; i < n_; ++i)
    kin_e_[i] = disk_kinetic_energy(mass_[i], radius_[i], vx_[i], vz_[i], w_[i]);
  kin_e_step_ = steps_;
  return kin_e_;
}

}  // namespace granwave::dem
