// The pair kernel: every listed pair's force and torque in one branch-free, vectorised pass
// per block of pairs (see engine_kernels.hpp).
#include "engine_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace granwave::dem {

// The marked pairs of the block [b0, b0 + nb) (marks[q] for pair b0 + q) into out, in pair
// order, their disks' half-step velocities prefetched; returns how many. Inlined into the
// cloned kernels.
[[gnu::always_inline]] inline std::size_t marked_pairs(const PairKernel& k, std::size_t b0, std::size_t nb,
                                                       const double* marks, std::uint32_t* out) {
  std::size_t n = 0;  // (1.5e-4 of the pair-steps of the driven 40,000-disk packing)
  constexpr std::size_t kScan = 8;  // a marked block holds a mark or two: skip eight at a time
  for (std::size_t q0 = 0; q0 < nb; q0 += kScan) {
    const std::size_t q1 = std::min(nb, q0 + kScan);
    double any = 0;
    for (std::size_t q = q0; q < q1; ++q) any += marks[q];
    if (any == 0.0) continue;
    for (std::size_t q = q0; q < q1; ++q)
      if (marks[q] != 0.0) {
        const std::size_t p = b0 + q, i = k.pi[p], j = k.pj[p];
        __builtin_prefetch(k.inv_mbar + p);  // read by event_kick only
        __builtin_prefetch(k.vx + i);
        __builtin_prefetch(k.vz + i);
        __builtin_prefetch(k.vx + j);
        __builtin_prefetch(k.vz + j);
        out[n++] = static_cast<std::uint32_t>(p);
      }
  }
  return n;
}

// kShares: also each pair's shares of the contact sums (k.q, k.qzz), from the block's
// geometry in L1 (no gathers of their own). kClipped: k.mode is DampingMode::clipped (the
// floor of 0 and the clipped conditions of the contact-event mark; compiled out of the
// textbook variant, whose floor is -inf and whose conditions are true: the same values).
template <bool kShares, bool kClipped>
[[gnu::always_inline]] inline double pair_forces_body(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  const double L = k.L, kn = k.kn, h = k.h;
  constexpr bool clipped = kClipped;
  const double *__restrict x = k.x, *__restrict z = k.z, *__restrict eta = k.eta;
  const double* __restrict kin = reinterpret_cast<const double*>(k.kin);  // 4 per disk
  const float* __restrict wall = k.wall;
  const double mu_d = k.mu_disk, mu_w = k.mu_wall, gt_d = k.gt_disk, gt_w = k.gt_wall;
  const std::uint32_t *__restrict pi = k.pi, *__restrict pj = k.pj;
  Engine::PairForce* __restrict opf = k.pf;
  double worst = 0;
  // Two passes per block of pairs: the geometry (with the square root and the division, whose
  // latency one long loop body exposes, the reorder window holding about one iteration of it),
  // then the forces from the block's normals kept in L1.
  constexpr std::size_t kBlock = kPairBlock;
  alignas(64) double bnx[kBlock], bnz[kBlock], brr[kBlock], br2[kBlock];
  alignas(64) double bev[kBlock];  // the block's contact-event marks
  alignas(64) double bdvx[kBlock], bdvz[kBlock], bri[kBlock], brj[kBlock], bsw[kBlock];
  alignas(64) double bdx[kShares ? kBlock : 1], bdz[kShares ? kBlock : 1];  // branch vectors
  // The marked pairs of this block and of the one before, whose kicks come after this block's
  // forces: the half-step velocities event_kick reads are not the kernel's and were mostly out
  // of cache, so they are prefetched a block ahead.
  std::uint32_t marks_a[kBlock], marks_b[kBlock];
  std::uint32_t *pending = marks_a, *current = marks_b;
  std::size_t n_pending = 0;
  for (std::size_t b0 = b; b0 < e; b0 += kBlock) {
    const std::size_t nb = std::min(kBlock, e - b0);
    // The block's shares, contiguous in the ring (its size a multiple of kBlock).
    const std::size_t qoff = kShares ? ((b0 - k.q_base) & k.q_mask) - b0 : 0;
    double *__restrict oq = kShares ? k.q + 4 * qoff : nullptr, *__restrict oqzz = kShares ? k.qzz + qoff : nullptr;
#pragma omp simd
    for (std::size_t q = 0; q < nb; ++q) {
      const std::size_t i = pi[b0 + q], j = pj[b0 + q];
      const double dx = min_image(x[i] - x[j], L);
      const double dz = z[i] - z[j];
      const double r2 = dx * dx + dz * dz;
      const double rr = std::sqrt(r2);
      const double inv = 1.0 / rr;
      bnx[q] = dx * inv;
      bnz[q] = dz * inv;
      brr[q] = rr;
      br2[q] = r2;
      if constexpr (kShares) {
        bdx[q] = dx;
        bdz[q] = dz;
      }
    }
    // The block's kinematics from the disks' 32-byte records, one vector load per disk (g++
    // would gather each of the four fields apart): v_x and v_z differences, radii and the
    // surface speeds' sum, into L1 for the force pass.
    // Four pairs at a time: their records transposed into (v_x, v_z, w, R) rows of four pairs
    // (eight shuffles per side), then the rows' arithmetic, as the scalar loop below does it.
    std::size_t q4 = 0;
    for (; q4 + 4 <= nb; q4 += 4) {
      const std::uint32_t *qi = pi + b0 + q4, *qj = pj + b0 + q4;
      const auto* kv = reinterpret_cast<const V4*>(kin);
      V4 ai[4], ac[4];
      transpose4(kv[qi[0]], kv[qi[1]], kv[qi[2]], kv[qi[3]], ai);
      transpose4(kv[qj[0]], kv[qj[1]], kv[qj[2]], kv[qj[3]], ac);
      const V4 dvx = ai[0] - ac[0], dvz = ai[1] - ac[1];
      const V4 sw = ai[3] * ai[2] + ac[3] * ac[2];  // R_i w_i + R_j w_j
      __builtin_memcpy(bdvx + q4, &dvx, sizeof(V4));
      __builtin_memcpy(bdvz + q4, &dvz, sizeof(V4));
      __builtin_memcpy(bri + q4, &ai[3], sizeof(V4));
      __builtin_memcpy(brj + q4, &ac[3], sizeof(V4));
      __builtin_memcpy(bsw + q4, &sw, sizeof(V4));
    }
    for (std::size_t q = q4; q < nb; ++q) {
      const V4 a = *reinterpret_cast<const V4*>(kin + 4 * static_cast<std::size_t>(pi[b0 + q]));
      const V4 c = *reinterpret_cast<const V4*>(kin + 4 * static_cast<std::size_t>(pj[b0 + q]));
      const V4 d = a - c;
      bdvx[q] = d[0];
      bdvz[q] = d[1];
      bri[q] = a[3];
      brj[q] = c[3];
      bsw[q] = a[3] * a[2] + c[3] * c[2];  // R_i w_i + R_j w_j
    }
    // The block's margin: the predicted and the half-step velocity of a disk differ by its
    // half kick |h a|, so a pair's start overlap from the one is within h (|h a_i| + |h a_j|)
    // of the other's; the block's pairs touch slots pi[b0] .. jmax only (pairs ordered by i).
    double margin = k.margin;
    if (k.group_max2 != nullptr) {
      std::uint32_t jmax = 0;
      for (std::size_t q = 0; q < nb; ++q) jmax = std::max(jmax, pj[b0 + q]);
      double gm = 0;
      for (std::size_t g = pi[b0] / kKickGroup; g <= jmax / kKickGroup; ++g) gm = std::max(gm, k.group_max2[g]);
      margin = 2.0 * h * std::sqrt(gm) + kMarginFloor;
    }
    double marked = 0;
#pragma omp simd reduction(max : worst, marked)
    for (std::size_t q = 0; q < nb; ++q) {
      const std::size_t p = b0 + q;
      const double nx = bnx[q], nz = bnz[q], rr = brr[q];
      const double ri = bri[q], rj = brj[q], rs = ri + rj;
      const bool touching = br2[q] < rs * rs;
      const double dl = rs - rr;
      const double dvx = bdvx[q], dvz = bdvz[q];
      const double vn = dvx * nx + dvz * nz;
      // t = (-n_z, n_x); v_t includes the surface speeds of both disks.
      const double vt = -dvx * nz + dvz * nx - bsw[q];
      const double et = eta[p];
      const double g1 = normal_force(kn, dl, et, vn);
      const double fn = clip(g1, clipped);
      const bool wc = wall[p] != 0.0f;
      const double ft = friction(((wc ? gt_w : gt_d) * et) * std::abs(vt), (wc ? mu_w : mu_d) * std::abs(fn), vt);
      // Contact state at the step's start and end (bitwise & and |: short-circuit operators are
      // control flow to g++). The start's overlap from the predicted velocities is within
      // `margin` of the one on the step's straight path (the half-step velocities, which
      // event_kick uses): pairs that near the boundary are marked too, and event_kick decides.
      const double dl0 = dl + h * vn;
      const double g0 = normal_force(kn, dl0, et, vn);
      const bool c1 = touching & (!clipped | (g1 > 0.0));
      const bool c0 = (dl0 > 0.0) & (!clipped | (g0 > 0.0));
      const bool near = (std::abs(dl0) < margin) | (clipped & (std::abs(g0) < kn * margin));
      const double ev = (c0 != c1) | near ? 1.0 : 0.0;
      bev[q] = ev;
      marked = std::max(marked, ev);
      const ContactForce<double> f = contact_force(nx, nz, dl, ri, rj, fn, ft);
      const double fx = touching ? f.fx : 0.0;
      const double fz = touching ? f.fz : 0.0;
      opf[p].fx = fx;
      opf[p].fz = fz;
      opf[p].ti = touching ? f.ti : 0.0;
      opf[p].tj = touching ? f.tj : 0.0;
      worst = std::max(worst, touching ? dl : 0.0);
      if constexpr (kShares) pair_share(touching ? dl : 0.0, bdx[q], bdz[q], fx, fz, kn, oq + 4 * p, oqzz[p]);
    }
    // The few blocks with a marked pair (a scan of every pair's mark would cost more than the kicks); the
    // block before's kicks (each writes its own pair's force and shares only, in pair order:
    // the same bits as right after its block).
    const std::size_t n_current = marked != 0 ? marked_pairs(k, b0, nb, bev, current) : 0;
    if (n_pending != 0) events += contact_events(k, pending, n_pending);
    std::swap(pending, current);
    n_pending = n_current;
    // The disks the blocks before this one completed, their kicks now given (not this block's
    // disks: its kicks come after the next block; DemContactSums.MadeWithinTheKernelThroughARing
    // fails if they are summed here).
    if constexpr (kShares)
      if (k.rs != nullptr) ring_sums(*k.rs, b0);
  }
  if (n_pending != 0) events += contact_events(k, pending, n_pending);
  if constexpr (kShares)
    if (k.rs != nullptr) ring_sums(*k.rs, e);
  return worst;
}

namespace {
GW_CLONES double pair_forces_clipped(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return pair_forces_body<false, true>(k, b, e, events);
}
GW_CLONES double pair_forces_shares_clipped(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return pair_forces_body<true, true>(k, b, e, events);
}
GW_CLONES double pair_forces_textbook(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return pair_forces_body<false, false>(k, b, e, events);
}
GW_CLONES double pair_forces_shares_textbook(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return pair_forces_body<true, false>(k, b, e, events);
}
}  // namespace

double pair_forces(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return k.mode == DampingMode::clipped ? pair_forces_clipped(k, b, e, events) : pair_forces_textbook(k, b, e, events);
}
double pair_forces_shares(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return k.mode == DampingMode::clipped ? pair_forces_shares_clipped(k, b, e, events)
                                        : pair_forces_shares_textbook(k, b, e, events);
}

}  // namespace granwave::dem
