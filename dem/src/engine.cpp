// DEM engine (see engine.hpp).
#include "granwave/dem/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "granwave/core/errors.hpp"
#include "kernels.hpp"

namespace granwave::dem {

std::size_t Packing::mobile_count() const {
  return static_cast<std::size_t>(std::count(species.begin(), species.end(), kMobile));
}

double Packing::mobile_area() const {
  double a = 0;
  for (std::size_t i = 0; i < size(); ++i)
    if (species[i] == kMobile) a += M_PI * radius[i] * radius[i];
  return a;
}

EngineParams engine_params(double kn, double en, double mu, double gt, double wall_en,
                           double wall_mu, double wall_gt, DampingMode mode, double dt,
                           double skin, double max_overlap) {
  EngineParams p;
  p.mode = mode;
  // Clipped (granwave's default): zeta such that the collision as this integrator computes it
  // at this dt has restitution e_n, for the mean disk pair (mbar = 1/2) and a wall contact
  // (mbar = 1). Textbook: LAMMPS' formula, whose discrete restitution at the default dt is
  // 0.8998 for disk pairs and 0.0997 for wall contacts here (LAMMPS' own: 0.096 for walls,
  // its damping seeing the half-step velocity).
  auto zeta = [&](double e, double mbar) {
    return mode == DampingMode::clipped ? discrete_damping_ratio(e, mode, std::sqrt(kn / mbar) * dt)
                                        : damping_ratio(e, mode);
  };
  p.disk = {kn, zeta(en, 0.5), gt, mu};
  p.wall = {kn, zeta(wall_en, 1.0), wall_gt, wall_mu};
  p.dt = dt;
  p.skin = skin;
  p.max_overlap = max_overlap;
  return p;
}

namespace {

struct PairKernel {
  const double *x, *z, *vx, *vz, *w, *r;
  const Engine::Kin* kin;  // velocities predicted at the step's end (damping, friction), radius
  const std::uint32_t *pi, *pj;
  const double *eta, *inv_mbar;
  const float* wall;  // per pair: 1 for a wall contact, 0 between disks (a float, so the kernel stays 8-wide)
  double mu_disk, mu_wall, gt_disk, gt_wall;  // friction coefficient and gamma_t / gamma_n per type
  Engine::PairForce* pf;
  double kn, L;
  double h;       // the step just drifted (0: no previous step, no contact events)
  double margin;  // bound on |start overlap from predicted - from half-step velocities|, all pairs
  // Or null: per group of kKickGroup slots the largest |h a|^2 of the last sums, from which
  // each block of pairs takes its own (smaller) margin over the slots its pairs touch.
  const double* group_max2;
  DampingMode mode;
  // Or null: per pair the shares of the contact sums (pair_share), from the final forces;
  // pair p's at q + 4 ((p - q_base) & q_mask), qzz + ((p - q_base) & q_mask) (a ring of
  // q_mask + 1 pairs, or the whole list: q_base 0, q_mask all ones).
  double *q, *qzz;
  std::size_t q_base, q_mask;
  // Or null: the contact sums of the disks whose pairs are all done, after each block.
  struct RingSums* rs;
};

// One pair's shares of the contact sums (Engine::contact_sums) from its overlap d (0 apart),
// branch vector (rx, rz) = r_i - r_j and force (fx, fz) on i, into q[0..3] (e, |F|, xx, xz)
// and qzz; both disks of the pair get the same (r_ji (x) F_ji = r_ij (x) F_ij).
inline void pair_share(double d, double rx, double rz, double fx, double fz, double kn, double* q, double& qzz) {
  q[0] = 0.25 * kn * d * d;  // half of the spring's energy to each disk
  q[1] = std::sqrt(fx * fx + fz * fz);  // hypot is a slow call
  q[2] = 0.5 * rx * fx;
  q[3] = 0.25 * (rx * fz + rz * fx);
  qzz = 0.5 * rz * fz;
}

// Pairs per block of the pair kernel.
constexpr std::size_t kPairBlock = 128;
// Slots per group of the sums' largest half kick (the contact-event margin's resolution).
constexpr std::size_t kKickGroup = 64;
// Added to every margin: the kernel's start overlap and contact_step's differ in rounding even
// where the two velocities agree (no force), so a pair at the boundary to within it is marked.
constexpr double kMarginFloor = 1e-12;

// Pair forces over [b, e), branch-free so that it vectorises (pairs apart get zero force
// through selects, not an early exit). Per-pair constants: eta (a double) and the wall flag (a
// float): a byte-sized flag would set g++'s vectorisation factor by its size and the doubles
// would spill; 32-bit types keep the factor the 32-bit indices set (8).
// Damping and friction see the velocities predicted at the step's end (the last sums). Marks
// (in the block's bev) the pairs whose contact state may differ between the start and the end of the
// step just drifted: marked_pairs lists them (and prefetches what event_kick reads that the
// kernel did not), and contact_events, one block later, decides on the step's straight path
// and gives those that do the contact-event kick (contact.hpp, docs/dem.md). Returns the
// largest overlap.
inline std::size_t marked_pairs(const PairKernel& k, std::size_t b0, std::size_t nb, const double* marks, std::uint32_t* out);
std::size_t contact_events(const PairKernel& k, const std::uint32_t* pairs, std::size_t n);

// The element `off` bytes past base (the sums' table holds byte offsets: no index shift).
template <class T>
[[gnu::always_inline]] inline const T* at_bytes(const T* base, std::uint32_t off) {
  return reinterpret_cast<const T*>(reinterpret_cast<const char*>(base) + off);
}

// Disk i's contact sums from its pairs' shares (k.q, k.qzz): the table's eight entries, at
// byte offsets u[0..7] (32 times each share's slot; the zero share where absent), in the
// table's tree, then its other pairs (first side, then second) in pair order, pair p at share
// slot slot(p). K: SumKernel (the list's shares, slot the identity) or RingSums (the ring's).
template <class K, class Slot>
[[gnu::always_inline]] inline void disk_contact_sum(const K& k, const std::uint32_t* __restrict u, std::size_t i,
                                                    Slot slot) {
  const V4* __restrict q = k.q;
  const double* __restrict qzz = k.qzz;
  // u: byte offsets of 32-byte shares (the table's, Engine::sum_table); a share's zz (8 bytes)
  // at a quarter of its offset
  static_assert(Engine::kRecordBytes == 4 * sizeof(double), "zz's offset is a quarter of the share's");
  const auto Z = [](std::uint32_t off) { return off >> 2; };
  V4 a = ((*at_bytes(q, u[0]) + *at_bytes(q, u[1])) + (*at_bytes(q, u[2]) + *at_bytes(q, u[3]))) +
         ((*at_bytes(q, u[4]) + *at_bytes(q, u[5])) + (*at_bytes(q, u[6]) + *at_bytes(q, u[7])));
  double zz = ((*at_bytes(qzz, Z(u[0])) + *at_bytes(qzz, Z(u[1]))) + (*at_bytes(qzz, Z(u[2])) + *at_bytes(qzz, Z(u[3])))) +
              ((*at_bytes(qzz, Z(u[4])) + *at_bytes(qzz, Z(u[5]))) + (*at_bytes(qzz, Z(u[6])) + *at_bytes(qzz, Z(u[7]))));
  if (k.overflow[i]) [[unlikely]] {
    for (std::uint32_t p = k.first_start[i] + Engine::kTableSide; p < k.first_start[i + 1]; ++p) {
      a += q[slot(p)];
      zz += qzz[slot(p)];
    }
    for (std::uint32_t r = k.second_start[i] + Engine::kTableSide; r < k.second_start[i + 1]; ++r) {
      a += q[slot(k.second_pair[r])];
      zz += qzz[slot(k.second_pair[r])];
    }
  }
  k.ce[i] = a[0];
  k.cf[i] = a[1];
  k.csxx[i] = a[2];
  k.csxz[i] = a[3];
  k.cszz[i] = zz;
}

// The contact sums made within the force kernel (its sampling variant): after each block of
// pairs, the sums of the disks whose pairs are all done (pairs are ordered by their first disk
// and pi < pj, so disk i's are done once the kernel has passed first_start[i + 1]), read from
// a ring of the last shares small enough for L2 (the whole list's shares had been written by
// the kernel, then read back from L3 by a pass of their own, pushing the plain steps' data out
// of the cache; bench/NOTES step 59). The same shares in the same order: the same bits.
struct RingSums {
  const std::uint32_t *first_start, *second_start, *second_pair, *table;
  const std::uint8_t* overflow;
  const V4* q;  // the ring: q_mask + 1 shares and, at q_mask + 1, the zero share
  const double* qzz;
  std::size_t q_base, q_mask, np;
  double *ce, *cf, *csxx, *csxz, *cszz;
  std::size_t next, end;  // the next disk to sum, and the end of this thread's disks
};

GW_CLONES void ring_sums(RingSums& rs, std::size_t done) {
  typedef std::uint32_t U8 __attribute__((vector_size(32)));
  const auto np = static_cast<std::uint32_t>(rs.np), base = static_cast<std::uint32_t>(rs.q_base),
             mask = static_cast<std::uint32_t>(rs.q_mask), zero = mask + 1;
  auto slot = [=](std::uint32_t p) { return p == np ? zero : ((p - base) & mask); };
  std::size_t i = rs.next;
  for (; i < rs.end && rs.first_start[i + 1] <= done; ++i) {
    // The eight entries' ring slots at once, as byte offsets like the table's (an absent
    // entry: the zero share); with B = kRecordBytes, B ((p - base) & mask) = (B p - B base) & B mask.
    constexpr std::uint32_t B = Engine::kRecordBytes;
    U8 tv;
    __builtin_memcpy(&tv, rs.table + Engine::kTable * i, sizeof tv);
    const U8 uv = tv == B * np ? U8{} + B * zero : (tv - B * base) & (B * mask);
    std::uint32_t u[Engine::kTable];
    __builtin_memcpy(u, &uv, sizeof u);
    disk_contact_sum(rs, u, i, slot);
  }
  rs.next = i;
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
  // of cache (two loads were 70 % of its samples), so they are prefetched a block ahead.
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
      const double g1 = kn * dl - et * vn;
      const double fn = clipped ? std::max(g1, 0.0) : g1;  // clipping: a floor of 0
      const bool wc = wall[p] != 0.0f;
      const double cap = (wc ? mu_w : mu_d) * std::abs(fn);
      const double visc = ((wc ? gt_w : gt_d) * et) * std::abs(vt);
      const double mag = std::min(visc, cap);
      // -sign(v_t) mag, in one bitwise select (was two compares and two blends: step 95); where
      // v_t = 0, mag = 0 too, and only the zero's sign can differ from the old 0.0
      const double ft = std::copysign(mag, -vt);
      // Contact state at the step's start and end (bitwise & and |: short-circuit operators are
      // control flow to g++). The start's overlap from the predicted velocities is within
      // `margin` of the one on the step's straight path (the half-step velocities, which
      // event_kick uses): pairs that near the boundary are marked too, and event_kick decides.
      const double dl0 = dl + h * vn;
      const double g0 = kn * dl0 - et * vn;
      const bool c1 = touching & (!clipped | (g1 > 0.0));
      const bool c0 = (dl0 > 0.0) & (!clipped | (g0 > 0.0));
      const bool near = (std::abs(dl0) < margin) | (clipped & (std::abs(g0) < kn * margin));
      const double ev = (c0 != c1) | near ? 1.0 : 0.0;
      bev[q] = ev;
      marked = std::max(marked, ev);
      // Torques: tau = -(R - delta/2) F_t on both disks.
      const double fx = touching ? fn * nx - ft * nz : 0.0;
      const double fz = touching ? fn * nz + ft * nx : 0.0;
      opf[p].fx = fx;
      opf[p].fz = fz;
      opf[p].ti = touching ? -(ri - 0.5 * dl) * ft : 0.0;
      opf[p].tj = touching ? -(rj - 0.5 * dl) * ft : 0.0;
      worst = std::max(worst, touching ? dl : 0.0);
      if constexpr (kShares) pair_share(touching ? dl : 0.0, bdx[q], bdz[q], fx, fz, kn, oq + 4 * p, oqzz[p]);
    }
    // The few blocks with a marked pair (a scan of every pair's mark cost 4 % of a step); the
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
double pair_forces(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return k.mode == DampingMode::clipped ? pair_forces_clipped(k, b, e, events) : pair_forces_textbook(k, b, e, events);
}
double pair_forces_shares(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events) {
  return k.mode == DampingMode::clipped ? pair_forces_shares_clipped(k, b, e, events)
                                        : pair_forces_shares_textbook(k, b, e, events);
}

// The contact-event kick (contact_step, in the pair's normal coordinate) for a pair that
// pair_forces marked, scalar. Friction takes the step's mean Coulomb
// cap mu |F_mean| and the viscous force over the contact part, less the half kick given at the
// step's start. The kick force replaces the pair's force for both half kicks around the step's
// end: positions and half-step velocities are those of the split kick (the event's share in
// the second half kick, the plain force in the next step's first); only the full-step velocity
// of the two disks at this step differs, by O(h K / m).
bool event_kick(const PairKernel& k, std::size_t p) {
  const std::size_t i = k.pi[p], j = k.pj[p];
  const double dx = min_image(k.x[i] - k.x[j], k.L), dz = k.z[i] - k.z[j];
  const double rr = std::sqrt(dx * dx + dz * dz);
  const double nx = dx / rr, nz = dz / rr;
  // (the radii from the kinematic records the kernel has just read, not the radius array,
  // which nothing else in the step touches: the same values, and no load that misses)
  const double ri = k.kin[i].r, rj = k.kin[j].r, dl = ri + rj - rr;
  // The step's straight path (half-step velocities), and the predicted velocities the damping
  // and friction see.
  const double vn_path = (k.vx[i] - k.vx[j]) * nx + (k.vz[i] - k.vz[j]) * nz;
  const double dvx = k.kin[i].vx - k.kin[j].vx, dvz = k.kin[i].vz - k.kin[j].vz;
  const double vn = dvx * nx + dvz * nz;
  const double vt = -dvx * nz + dvz * nx - (ri * k.kin[i].w + rj * k.kin[j].w);
  // Normal coordinate in units k_n = mbar = 1: time omega_0 t, rates -v_n / omega_0.
  const double w0 = std::sqrt(k.kn * k.inv_mbar[p]);
  const double zeta = 0.5 * k.eta[p] * w0 / k.kn;  // eta = 2 zeta k_n / omega_0
  const ContactStep cs = contact_step(dl, -vn_path / w0, -vn / w0, w0 * k.h, zeta, k.mode);
  if (cs.c0 == cs.c1) return false;  // marked as near, no event: the kernel's force stands
  const double kfn = k.kn * cs.kick, f_mean = k.kn * cs.mean, f0 = k.kn * cs.start;
  const double g1 = k.kn * dl - k.eta[p] * vn;
  const double f1 = cs.c1 ? g1 : 0.0;  // in contact at the end: g1 > 0 when clipped
  const bool wc = k.wall[p] != 0.0f;
  const double visc = ((wc ? k.gt_wall : k.gt_disk) * k.eta[p]) * std::abs(vt), m = wc ? k.mu_wall : k.mu_disk;
  const double sgn = vt > 0 ? -1.0 : (vt < 0 ? 1.0 : 0.0);
  const double ft0 = cs.c0 ? sgn * std::min(visc, m * std::abs(f0)) : 0.0;
  const double ft1 = cs.c1 ? sgn * std::min(visc, m * std::abs(f1)) : 0.0;
  const double ft_mean = sgn * std::min(visc * cs.span, m * std::abs(f_mean));
  const double kft = ft_mean - 0.5 * ft0 + 0.5 * ft1;
  k.pf[p] = {kfn * nx - kft * nz, kfn * nz + kft * nx, -(ri - 0.5 * dl) * kft, -(rj - 0.5 * dl) * kft};
  // The shares from the kick force (the kernel's came from the plain one); the overlap as the
  // kernel's (touching: r^2 < (R_i + R_j)^2).
  if (k.q != nullptr)
    pair_share(dx * dx + dz * dz < (ri + rj) * (ri + rj) ? dl : 0.0, dx, dz, k.pf[p].fx, k.pf[p].fz, k.kn,
               k.q + 4 * ((p - k.q_base) & k.q_mask), k.qzz[(p - k.q_base) & k.q_mask]);
  return true;
}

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

// The kick for the listed marked pairs, in their order; returns how many were events.
std::size_t contact_events(const PairKernel& k, const std::uint32_t* pairs, std::size_t n) {
  std::size_t count = 0;
  for (std::size_t u = 0; u < n; ++u)
    if (event_kick(k, pairs[u])) ++count;
  return count;
}

// Per-pair constants over pairs [b, e), after the rebuild's search (vectorised: the square root
// and divisions of a pair's reduced mass had been a scalar part of the search): for a pair of
// disks mbar = m_i m_j / (m_i + m_j), for a disk and a wall disk (inv_mass 0) the disk's mass;
// eta = 2 zeta sqrt(k_n mbar) (ContactType::eta, the same operations) of the pair's type.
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
    const double mbar = wc ? (mi ? massi : massj) : massi * massj / (massi + massj);
    const double kn = wc ? kn_w : kn_d, zeta = wc ? zeta_w : zeta_d;
    eta[p] = 2.0 * zeta * std::sqrt(kn * mbar);
    imb[p] = 1.0 / mbar;
    wall[p] = wc ? 1.0f : 0.0f;
  }
}

// Per-disk sums of the pair forces and torques, then the half kick, over slots [b, e): each
// disk adds its pair records in a fixed order (as first disk, then as second), one 4-wide
// vector (fx, fz, ti, tj) per pair (V4, kernels.hpp). The first four pairs on each side come
// from the rebuild's table (an absent one is the zero record): no loop exits, which
// mispredict on the varying counts, and no index arithmetic.

// From a disk's full-step velocity component v and its force component F (inverse mass or
// inertia im): the next half-step velocity and the one predicted at that step's end. The
// force sums and a restored checkpoint use it alike, so a resumed run stays bit for bit.
// The half kick h F im in a. T: a double, or four disks' values as a V4 (the sums' vectorised
// kick: the same operations per lane; results through references, as a 32-byte vector
// returned by value would have the baseline clone warn of its ABI).
template <class T>
[[gnu::always_inline]] inline void half_kick(const T& v, const T& F, const T& im, double h, T& vh, T& vp, T& a) {
  a = h * F * im;
  vh = v + a;
  vp = vh + a;
}
// The full-step velocity v from the half-step one vh and the force F: vh + h_end F im (T and
// the result by reference as for half_kick; the sums' vector path and its scalar tail share it,
// so their lanes do the same operations).
template <class T>
[[gnu::always_inline]] inline void full_kick(const T& vh, const T& F, const T& im, double h_end, T& v) {
  v = vh + h_end * F * im;
}
inline double next_half_kick(double v, double F, double im, double h, double& vh, double& vp) {
  double a;
  half_kick(v, F, im, h, vh, vp, a);
  return a;
}

// A disk's kinetic energy m v^2 / 2 + I w^2 / 2 (uniform disk: I = m R^2 / 2), one expression
// for the force sums' (sampling steps; four disks at a time as a V4), kinetic_energies()' and
// kinetic_energy()'s, so that they agree to the bit.
template <class T>
[[gnu::always_inline]] inline void kinetic_energy_of(const T& m, const T& r, const T& vx, const T& vz, const T& w, T& out) {
  out = 0.5 * m * (vx * vx + vz * vz) + 0.25 * m * r * r * w * w;
}
[[gnu::always_inline]] inline double disk_kinetic_energy(double m, double r, double vx, double vz, double w) {
  double out;
  kinetic_energy_of(m, r, vx, vz, w, out);
  return out;
}

struct SumKernel {
  const std::uint32_t *first_start, *second_start, *second_pair, *table;
  const std::uint8_t* overflow;
  const Engine::PairForce* pf;
  const double *inv_mass, *inv_inertia;
  double *Fx, *Fz, *T, *vx, *vz, *w;  // full-step velocities
  const double *mass, *radius;
  double* ke;                         // out (kKin): the full-step kinetic energies
  double *vxh, *vzh, *wh;             // half-step velocities (in: v_{n-1/2}; out: v_{n+1/2})
  Engine::Kin* kin;                   // out: v_{n+1/2} + (dt/2) a_n, for damping and friction
  double* group_max2;  // out: per kKickGroup slots the largest |h a|^2 (the event margins)
  double h_end;   // dt/2, or 0 for the first evaluation (the full-step velocities are given)
  double h;       // dt/2
  // The contact sums: per-pair shares in (np + 1 entries, the last zero), per-disk sums out.
  const V4* q;
  const double* qzz;
  double *ce, *cf, *csxx, *csxz, *cszz;
};

// Disk i's contact sums (Engine::contact_sums) from its pairs' shares, through the table t of
// its first four pairs per side, then its other pairs (first side, then second) in pair order.
[[gnu::always_inline]] inline void contact_sum(const SumKernel& k, const std::uint32_t* __restrict t, std::size_t i) {
  disk_contact_sum(k, t, i, [](std::uint32_t p) { return p; });
}

// The contact sums alone over slots [b, e) (Engine::contact_sums on demand).
GW_CLONES void contact_sum_range(const SumKernel& k, std::size_t b, std::size_t e) {
  for (std::size_t i = b; i < e; ++i) contact_sum(k, k.table + Engine::kTable * i, i);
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
  const std::uint32_t* __restrict t = k.table + Engine::kTable * i;  // byte offsets of records
  V4 a = (*at_bytes(pf, t[0]) + *at_bytes(pf, t[1])) + (*at_bytes(pf, t[2]) + *at_bytes(pf, t[3]));
  V4 c = (*at_bytes(pf, t[4]) + *at_bytes(pf, t[5])) + (*at_bytes(pf, t[6]) + *at_bytes(pf, t[7]));
  if (k.overflow[i]) [[unlikely]] {  // more than four pairs on a side
    for (std::uint32_t p = k.first_start[i] + Engine::kTableSide; p < k.first_start[i + 1]; ++p) a += pf[p];
    for (std::uint32_t q = k.second_start[i] + Engine::kTableSide; q < k.second_start[i + 1]; ++q)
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
  Engine::Kin* __restrict kin = k.kin;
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

}  // namespace

Engine::Engine(const Packing& pk, const EngineParams& params, int threads)
    : params_(params), threads_(std::max(1, threads)), width_(pk.width), z_bot_(pk.z_bot),
      z_top0_(pk.z_top), z_top_now_(pk.z_top) {
  n = pk.size();
  n_mobile = pk.mobile_count();
  if (n >= std::numeric_limits<std::uint32_t>::max()) throw InputError("too many particles");
  x = pk.x;
  z = pk.z;
  vx = pk.vx;
  vz = pk.vz;
  w = pk.w;
  radius = pk.radius;
  species = pk.species;
  fx.assign(n, 0.0);
  fz.assign(n, 0.0);
  tq.assign(n, 0.0);
  mass.resize(n);
  inv_mass.resize(n);
  inv_inertia.resize(n);
  id.resize(n);
  slot_.resize(n);
  drive_shape_.assign(n, 0.0);
  x0 = x;
  z0 = z;
  for (std::size_t i = 0; i < n; ++i) {
    id[i] = slot_[i] = static_cast<std::uint32_t>(i);
    // Uniform areal density: m = m_d (d_i / d)^2 = 4 R^2; I = m R^2 / 2. Walls: infinite mass.
    mass[i] = 4.0 * radius[i] * radius[i];
    const bool mobile = species[i] == kMobile;
    inv_mass[i] = mobile ? 1.0 / mass[i] : 0.0;
    inv_inertia[i] = mobile ? 2.0 / (mass[i] * radius[i] * radius[i]) : 0.0;
    if (!mobile) {
      vx[i] = vz[i] = w[i] = 0.0;
      z0[i] = species[i] == kBottomWall ? z_bot_ : z_top0_;
    } else {
      x[i] -= width_ * std::floor(x[i] / width_);
    }
  }
  vxh_ = vx;  // the first force evaluation, before any step, sees the packing's velocities
  vzh_ = vz;
  wh_ = w;
  kin_.resize(n);
  for (std::size_t i = 0; i < n; ++i) kin_[i] = Kin{vx[i], vz[i], w[i], radius[i]};
  set_wall_motion(motion_);
  build_neighbours();
  forces_and_kick(false);
}

void Engine::set_wall_motion(const WallMotion& m) {
  motion_ = m;
  csum_step_ = kin_e_step_ = -1;  // the walls move below: sums made at this step no longer hold
  for (std::size_t i = 0; i < n; ++i)
    drive_shape_[i] = species[i] != kBottomWall ? 0.0 : (m.k == 0 ? 1.0 : std::sin(m.k * x0[i]));
  place_walls(time_);
}

Engine::WallPlacement Engine::wall_placement(double t) const {
  const auto& m = motion_;
  const double td = t - m.drive_start;
  const bool driven = m.amplitude != 0 && td >= 0;
  WallPlacement wp{driven ? m.amplitude * std::sin(m.omega * td) : 0.0,
                   driven ? m.amplitude * m.omega * std::cos(m.omega * td) : 0.0, z_top0_, 0.0};
  if (m.top_speed != 0) {
    const double tt = std::max(0.0, t - m.top_start_time);
    wp.ztop = std::max(m.top_stop, z_top0_ - m.top_speed * tt);
    wp.vtop = wp.ztop > m.top_stop ? -m.top_speed : 0.0;
  }
  return wp;
}

void Engine::place_walls(double t) {
  const WallPlacement wp = wall_placement(t);
  z_top_now_ = wp.ztop;
  place_walls(wp, 0, n);
}

double Engine::place_walls(const WallPlacement& wp, std::size_t b, std::size_t e) {
  double moved = 0;
  const bool built = xb_.size() == n;  // a neighbour list to have moved from
  const auto first = std::lower_bound(walls_.begin(), walls_.end(), static_cast<std::uint32_t>(b));
  for (auto it = first; it != walls_.end() && *it < e; ++it) {
    const std::uint32_t i = *it;
    if (species[i] == kBottomWall) {
      z[i] = z_bot_ + wp.s * drive_shape_[i];
      vz[i] = vzh_[i] = kin_[i].vz = wp.c * drive_shape_[i];
    } else {
      z[i] = wp.ztop;
      vz[i] = vzh_[i] = kin_[i].vz = wp.vtop;
    }
    if (!built) continue;
    const double dx = min_image(x[i] - xb_[i], width_);
    const double dz = z[i] - zb_[i];
    moved = std::max(moved, dx * dx + dz * dz);
  }
  return moved;
}

// Counting sort of the slots by cell, ties in particle-id order: a pure function of the
// positions, whatever the order before. Leaves cstart_ holding each cell's slot range.
void Engine::sort_by_cell(const std::vector<int>& cell, int cells) {
  cstart_.assign(static_cast<std::size_t>(cells) + 1, 0);
  order_.resize(n);
  for (std::size_t s = 0; s < n; ++s) ++cstart_[static_cast<std::size_t>(cell[s]) + 1];
  for (std::size_t c = 0; c < static_cast<std::size_t>(cells); ++c) cstart_[c + 1] += cstart_[c];
  {
    std::vector<std::uint32_t> fill(cstart_.begin(), cstart_.end() - 1);
    for (std::size_t p = 0; p < n; ++p) {
      const std::uint32_t s = slot_[p];
      order_[fill[static_cast<std::size_t>(cell[s])]++] = s;
    }
  }
  // Permute every per-slot array through one scratch buffer, the arrays split over threads.
  // (The full-step velocities and forces only when they are current: a step that is not full
  // leaves them stale, and the next full one writes them all.)
  std::vector<std::vector<double>*> dbl{&x, &z, &radius, &mass, &inv_mass, &inv_inertia, &x0, &z0,
                                        &drive_shape_, &vxh_, &vzh_, &wh_};
  if (full_state_) dbl.insert(dbl.end(), {&vx, &vz, &w, &fx, &fz, &tq});
  scratch_.resize(static_cast<std::size_t>(threads_));
  team(threads_, [&](const Member m) {
    std::vector<double>& tmp = scratch_[m.t];
    tmp.resize(n);
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, dbl.size() + 3, b, e);
    for (std::size_t a = b; a < e; ++a) {
      if (a < dbl.size()) {
        auto& v = *dbl[a];
        for (std::size_t k = 0; k < n; ++k) tmp[k] = v[order_[k]];
        v.swap(tmp);
      } else if (a == dbl.size() + 2) {  // the disks' kinematic records (radius included)
        kin_tmp_.resize(n);
        for (std::size_t k = 0; k < n; ++k) kin_tmp_[k] = kin_[order_[k]];
        kin_.swap(kin_tmp_);
      } else if (a == dbl.size()) {
        const auto old = species;
        for (std::size_t k = 0; k < n; ++k) species[k] = old[order_[k]];
      } else if (a == dbl.size() + 1) {
        const auto old = id;
        for (std::size_t k = 0; k < n; ++k) id[k] = old[order_[k]];
      }
    }
  });
  for (std::size_t k = 0; k < n; ++k) slot_[id[k]] = static_cast<std::uint32_t>(k);
  walls_.clear();
  for (std::size_t k = 0; k < n; ++k)
    if (species[k] != kMobile) walls_.push_back(static_cast<std::uint32_t>(k));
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
// own, cloned: in the OpenMP region's baseline body the loop had made two integer divisions
// and an inlined scalar floor per disk, 130-240 us per rebuild of 40,000 disks (bench/NOTES
// step 70). The same cells.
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
// is kept, without a branch: the kept ones are about a third, in no predictable pattern, and
// the mispredicted branch had cost a quarter of the search's time (~5 ns per candidate; 1.2
// -> 0.7 ms per rebuild of 40,000 disks on two threads, bench/NOTES step 87; what is left is
// the arithmetic and the short inner loops' exits). A function of its own, so that it gets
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
  for (std::size_t i = 0; i < n; ++i) {
    rmax = std::max(rmax, radius[i]);
    zmin = std::min(zmin, z[i]);
    zmax = std::max(zmax, z[i]);
  }
  const double reach = 2 * rmax + params_.skin;
  const int ncx = std::max(3, static_cast<int>(std::floor(width_ / reach)));
  const double cw = width_ / ncx;
  const int ncz = std::max(1, static_cast<int>(std::floor((zmax - zmin) / reach)) + 1);
  const double ch = std::max(reach, (zmax - zmin) / ncz + 1e-12);
  const int cells = ncx * ncz;
  std::vector<int>& cell = cell_;
  cell.resize(n);
  const CellGrid grid{x.data(), z.data(), cell.data(), cw, ch, zmin, ncx, ncz};
  team(threads_, [&](const Member m) {
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, n, b, e);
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
  const SearchGrid sg{x.data(), z.data(), radius.data(), species.data(), cstart.data(), params_.skin, width_, ncx, ncz};
  team(threads_, [&](const Member mem) {
    // The cells whose slots start in the thread's share of the disks (balanced by the threads'
    // measured speeds, as the force evaluation): any contiguous split gives the same list.
    std::size_t sb = 0, se = 0;
    const std::size_t tid = mem.t;
    thread_range(true, n, tid, mem.T, sb, se);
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
  pi.resize(total);
  pj.resize(total);
  p_eta_.resize(total);
  p_wall_.resize(total);
  p_imb_.resize(total);
  const PairConstants pc{inv_mass.data(), mass.data(), pi.data(), pj.data(), p_eta_.data(), p_imb_.data(),
                         p_wall_.data(), params_.disk.kn, params_.disk.zeta, params_.wall.kn, params_.wall.zeta};
  team(threads_, [&](const Member m) {
    const Chunk& c = chunks_[m.t];
    const auto o = static_cast<std::ptrdiff_t>(offset[m.t]);
    const auto k = static_cast<std::ptrdiff_t>(c.count);
    std::copy(c.pi.begin(), c.pi.begin() + k, pi.begin() + o);
    std::copy(c.pj.begin(), c.pj.begin() + k, pj.begin() + o);
    pair_constants(pc, offset[m.t], offset[m.t + 1]);
  });
  const std::size_t np = pi.size();
  pf.resize(np + 1);  // written in full by every force evaluation
  pf[np] = Engine::PairForce{0, 0, 0, 0};  // the zero record of absent entries
  // Pair lists per slot (pairs are ordered by pi): a fixed summation order per particle.
  first_start_.assign(n + 1, 0);
  second_start_.assign(n + 1, 0);
  for (std::size_t p = 0; p < np; ++p) {
    ++first_start_[pi[p] + 1];
    ++second_start_[pj[p] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) {
    first_start_[i + 1] += first_start_[i];
    second_start_[i + 1] += second_start_[i];
  }
  second_pair_.assign(np, 0);
  std::vector<std::uint32_t> fill(second_start_.begin(), second_start_.end() - 1);
  for (std::size_t p = 0; p < np; ++p) second_pair_[fill[pj[p]]++] = static_cast<std::uint32_t>(p);
  // The sums' table: each slot's first four pairs as first disk, then as second (np: absent),
  // as byte offsets of their 32-byte records (the sums' loads take no index shift), so np + 1
  // records must lie within 4 GiB.
  static_assert(sizeof(PairForce) == kRecordBytes && sizeof(Share) == kRecordBytes, "the table's offsets");
  if (np >= (std::size_t{1} << 32) / kRecordBytes - 1)
    throw InputError("too many contact pairs for the sums' table: " + std::to_string(np) + " (at most " +
                     std::to_string((std::size_t{1} << 32) / kRecordBytes - 2) + ")");
  // (every entry written in the parallel loop: no serial fill of the 1.3 MB first)
  sum_table_.resize(kTable * n);
  sum_overflow_.resize(n);
  const auto absent = static_cast<std::uint32_t>(np);
  team(threads_, [&](const Member m) {
    std::size_t b = 0, e = 0;
    thread_share(m.t, m.T, n, b, e);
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
  // would be large: on two threads the ring lost to the separate pass, and so it did on one with
  // a list whose shares fit the cache (bench/NOTES step 59). Disk i is summed at the first
  // block start at or past first_start[i + 1], so within a block of it; its oldest pair is
  // `lag` before that at most, and the ring must reach it from the end of the block just done.
  ring_size_ = 0;
  if (threads_ == 1 && static_cast<double>(np) * (sizeof(Share) + sizeof(double)) >= params_.contact_ring_bytes) {
    std::size_t lag = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t oldest = second_start_[i] < second_start_[i + 1] ? second_pair_[second_start_[i]] : first_start_[i];
      lag = std::max<std::size_t>(lag, first_start_[i + 1] - oldest);
    }
    ring_size_ = 2 * kPairBlock;  // a power of two, a whole number of kernel blocks
    while (ring_size_ < lag + 4 * kPairBlock) ring_size_ *= 2;
  }
  kick_max2_.assign((n + kKickGroup - 1) / kKickGroup, 0.0);
  kick_groups_valid_ = false;  // slots permuted: the next force evaluation takes the global margin
  xb_ = x;
  zb_ = z;
  ++profile.rebuilds;
  profile.pairs = np;
  profile.neighbour_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

namespace {
// The drift over slots [b, e) (the first half kick and the prediction were made with the last
// force sums); returns the largest squared displacement since the last rebuild. A function of
// its own so that it gets the AVX2 clone (an OpenMP region's body does not) and vectorises.
GW_CLONES double drift_range(double* __restrict x, double* __restrict z, const double* __restrict vxh,
                             const double* __restrict vzh, const double* __restrict inv_mass,
                             const double* __restrict xb, const double* __restrict zb, double dt, double L,
                             std::size_t b, std::size_t e) {
  double worst = 0;
#pragma omp simd reduction(max : worst)
  for (std::size_t i = b; i < e; ++i) {
    const double mob = inv_mass[i] != 0 ? 1.0 : 0.0;
    double xi = x[i] + mob * dt * vxh[i];
    xi = xi >= L ? xi - L : (xi < 0 ? xi + L : xi);
    x[i] = xi;
    const double zi = z[i] + mob * dt * vzh[i];
    z[i] = zi;
    const double dx = min_image(xi - xb[i], L);
    const double dz = zi - zb[i];
    const double d2 = dx * dx + dz * dz;
    // A NaN counts as infinitely far (max would drop it): the step's test then sends the
    // state to check_sanity, which names the particle, in the step the NaN reaches a position.
    worst = std::max(worst, d2 == d2 ? d2 : std::numeric_limits<double>::infinity());
  }
  return worst;
}
}  // namespace

// Pair forces (each thread a range of pairs), a barrier, then per-disk sums and the second
// half kick (each thread a range of disks). Each disk sums its pairs in one fixed order and is
// kicked only when every force on it is known, so the result does not depend on the thread
// count.
bool Engine::forces_and_kick(bool kick, Output out, bool drift) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t np = pi.size();
  const bool full = out == Output::state || out == Output::contacts;
  const bool contacts = out == Output::contacts || out == Output::sample;  // and kinetic energies
  // One thread and a long list: the contact sums within the kernel, the shares in a ring
  // (ring_sums; build_neighbours decides), not in the list-long share_ arrays.
  const bool ring = contacts && ring_size_ > 0;
  if (contacts) {
    prepare_contact_sums(!ring);
    kin_e_.resize(n);
  }
  const PairKernel k{x.data(), z.data(), vxh_.data(), vzh_.data(), wh_.data(), radius.data(),
                     kin_.data(), pi.data(), pj.data(),
                     p_eta_.data(), p_imb_.data(), p_wall_.data(), params_.disk.mu, params_.wall.mu,
                     params_.disk.gt_ratio, params_.wall.gt_ratio, pf.data(),
                     params_.disk.kn, width_,
                     kick ? params_.dt : 0.0, kick ? 2.0 * params_.dt * max_half_kick_ + kMarginFloor : 0.0,
                     kick && kick_groups_valid_ ? kick_max2_.data() : nullptr, params_.mode,
                     contacts ? reinterpret_cast<double*>(share_.data()) : nullptr,
                     contacts ? share_zz_.data() : nullptr, 0, ~std::size_t{0}, nullptr};
  if (ring) {
    ring_q_.resize(ring_size_ + 1);
    ring_zz_.resize(ring_size_ + 1);
    ring_q_[ring_size_] = Share{0, 0, 0, 0};  // the zero share of absent entries
    ring_zz_[ring_size_] = 0.0;
  }
  const double h = kick ? 0.5 * params_.dt : 0.0;
  const SumKernel sk{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                     sum_overflow_.data(), pf.data(), inv_mass.data(), inv_inertia.data(), fx.data(),
                     fz.data(), tq.data(), vx.data(), vz.data(), w.data(), mass.data(), radius.data(),
                     kin_e_.data(), vxh_.data(), vzh_.data(),
                     wh_.data(), kin_.data(), kick_max2_.data(), h, 0.5 * params_.dt,
                     reinterpret_cast<const V4*>(share_.data()), share_zz_.data(), csum_.e.data(), csum_.f.data(),
                     csum_.sxx.data(), csum_.sxz.data(), csum_.szz.data()};
  // Each thread's pairs and disks: the shares balance.cut gives (disk cuts on whole groups).
  const auto T = static_cast<std::size_t>(threads_);
  std::vector<std::size_t>& pcut = pair_balance_.cut;
  std::vector<std::size_t>& dcut = disk_balance_.cut;
  pair_balance_.cuts(np, 1, T);
  disk_balance_.cuts(n, kKickGroup, T);
  std::vector<double>& pt = pair_balance_.seconds;
  std::vector<double>& dt_sum = disk_balance_.seconds;
  std::vector<ThreadResult>& res = thread_results_;
  res.assign(T, ThreadResult{});
  SpinBarrier barrier;
  const double skin2 = 0.25 * params_.skin * params_.skin;
  auto moved = [&] {
    double m = 0;
    for (const ThreadResult& r : res) m = std::max(m, r.moved);
    return m;
  };
  double drift_s = 0;  // of the time below, the drift's and the walls' (profile.integrate_s)
  WallPlacement walls{};
  if (drift) {
    walls = wall_placement(time_);
    z_top_now_ = walls.ztop;
  }
  team(threads_, [&](const Member m) {
    const std::size_t t = m.t;
    const auto team_size = static_cast<unsigned>(m.T);
    if (drift) {  // the step's drift (its half kick was made by the last sums), then the walls
      const auto d0 = std::chrono::steady_clock::now();
      std::size_t b = 0, e = 0;
      thread_range(true, n, t, m.T, b, e);
      res[t].moved = drift_range(x.data(), z.data(), vxh_.data(), vzh_.data(), inv_mass.data(), xb_.data(),
                                 zb_.data(), params_.dt, width_, b, e);
      // Each thread the wall disks among its own slots (their lines are in its cache; placed by
      // one thread, the other's had waited ~4 us a step at 10,000 disks, bench/NOTES step 85),
      // after their drift (which leaves them), and their displacements checked with the rest.
      res[t].moved = std::max(res[t].moved, place_walls(walls, b, e));
      if (t == 0) {
        drift_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        profile.integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - d0).count();
      }
      barrier.wait(team_size);
      if (!(moved() <= skin2)) return;  // every thread alike: a rebuild first
    }
    double worst = 0, dv2 = 0;  // this thread's
    std::size_t events = 0;
    std::size_t pb = pcut[t], pe = pcut[t + 1], db = dcut[t], de = dcut[t + 1];
    if (m.T != T) {                                   // a smaller team than asked
      thread_share(t, m.T, np, pb, pe);               // (OMP_THREAD_LIMIT, nesting):
      thread_share_aligned(t, m.T, n, kKickGroup, db, de);  // equal shares of it
    }
    RingSums rs{};
    PairKernel kr = k;
    if (ring) {  // (one thread: its pairs and disks are all)
      kr.q = reinterpret_cast<double*>(ring_q_.data());
      kr.qzz = ring_zz_.data();
      kr.q_base = pb;
      kr.q_mask = ring_size_ - 1;
      kr.rs = &rs;
      rs = RingSums{first_start_.data(), second_start_.data(), second_pair_.data(), sum_table_.data(),
                    sum_overflow_.data(), reinterpret_cast<const V4*>(ring_q_.data()), ring_zz_.data(), pb,
                    ring_size_ - 1, np, csum_.e.data(), csum_.f.data(), csum_.sxx.data(), csum_.sxz.data(),
                    csum_.szz.data(), db, de};
    }
    const auto c0 = std::chrono::steady_clock::now();
    worst = std::max(worst, ring ? pair_forces_shares(kr, pb, pe, events)
                                 : (contacts ? pair_forces_shares(k, pb, pe, events) : pair_forces(k, pb, pe, events)));
    const auto c1 = std::chrono::steady_clock::now();
    barrier.wait(team_size);
    const auto c2 = std::chrono::steady_clock::now();
    dv2 = std::max(dv2, contacts ? (full ? sum_and_kick_full_kin(sk, db, de) : sum_and_kick_kin(sk, db, de))
                                 : (full ? sum_and_kick_full(sk, db, de) : sum_and_kick_half(sk, db, de)));
    // The contact sums in a pass of their own over the same disks: within the kick loop they
    // were slower than apart (17 written streams in one loop; bench/NOTES step 35).
    if (contacts && !ring) contact_sum_range(sk, db, de);
    const auto c3 = std::chrono::steady_clock::now();
    pt[t] = std::chrono::duration<double>(c1 - c0).count();
    dt_sum[t] = std::chrono::duration<double>(c3 - c2).count();
    res[t].worst = worst;
    res[t].dv2 = dv2;
    res[t].events = events;
  });
  if (drift && !(moved() <= skin2)) return false;
  double worst = 0, dv2 = 0;
  std::size_t events = 0;
  for (const ThreadResult& r : res) {
    worst = std::max(worst, r.worst);
    dv2 = std::max(dv2, r.dv2);
    events += r.events;
  }
  pair_balance_.update();
  disk_balance_.update();
  kick_groups_valid_ = true;  // until a rebuild permutes the slots
  full_state_ = full;
  // The predicted and the half-step velocity of a disk differ by at most this: a pair's start
  // overlap from the predicted velocities is within dt * 2 of it of the step's path.
  max_half_kick_ = std::sqrt(dv2);
  profile.contact_events += static_cast<std::int64_t>(events);
  if (worst > params_.max_overlap) check_sanity(true);
  profile.force_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - drift_s;
  return true;
}

void Engine::require_full_state(const char* what) const {
  if (!full_state_)
    throw std::logic_error(std::string(what) + ": the last step did not write the full-step velocities and forces "
                           "(step(Output::state) does)");
}

void Engine::prepare_contact_sums(bool shares) const {
  for (auto* v : {&csum_.e, &csum_.f, &csum_.sxx, &csum_.sxz, &csum_.szz}) v->resize(n);
  if (!shares) return;
  const std::size_t np = pi.size();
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
  k.x = x.data();
  k.z = z.data();
  k.r = radius.data();
  k.pi = pi.data();
  k.pj = pj.data();
  k.pf = const_cast<PairForce*>(pf.data());  // read only here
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
  const std::size_t np = pi.size();
  SpinBarrier barrier;
  team(threads_, [&](const Member m) {
    std::size_t lo = 0, hi = 0;
    thread_range(false, np, m.t, m.T, lo, hi);
    pair_share_range(k, lo, hi);
    barrier.wait(static_cast<unsigned>(m.T));
    thread_range(true, n, m.t, m.T, lo, hi);
    contact_sum_range(sk, lo, hi);
  });
  csum_step_ = steps_;
  return csum_;
}

const std::vector<double>& Engine::kinetic_energies() const {
  if (kin_e_step_ == steps_) return kin_e_;  // made by this step's force sums
  require_full_state("Engine::kinetic_energies");
  kin_e_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    kin_e_[i] = disk_kinetic_energy(mass[i], radius[i], vx[i], vz[i], w[i]);
  kin_e_step_ = steps_;
  return kin_e_;
}

void Engine::set_thread_shares(const std::vector<double>& pairs, const std::vector<double>& disks) {
  const auto T = static_cast<std::size_t>(threads_);
  if (pairs.size() != T || disks.size() != T) throw InputError("set_thread_shares: one share per thread");
  pair_balance_.share = pairs;
  disk_balance_.share = disks;
}

void Engine::thread_range(bool disks, std::size_t items, std::size_t t, std::size_t team, std::size_t& b,
                          std::size_t& e) const {
  const std::vector<double>& s = (disks ? disk_balance_ : pair_balance_).share;
  if (team != s.size()) {  // a smaller team than asked, or before the first step
    thread_share(t, team, items, b, e);
    return;
  }
  b = Balance::share_cut(s, t, items, 1);
  e = std::max(b, Balance::share_cut(s, t + 1, items, 1));
}

// Where thread t's range of `items` starts when the threads take them by `share`, cut on a
// multiple of `align` (t = share.size(): items).
std::size_t Engine::Balance::share_cut(const std::vector<double>& share, std::size_t t, std::size_t items,
                                       std::size_t align) {
  if (t == 0) return 0;
  if (t >= share.size()) return items;
  double acc = 0;
  for (std::size_t u = 0; u < t; ++u) acc += share[u];
  const std::size_t groups = (items + align - 1) / align;
  return std::min(items, static_cast<std::size_t>(std::llround(acc * static_cast<double>(groups))) * align);
}

// The split of n items over T threads by shares (equal at first), cut on multiples of `align`.
void Engine::Balance::cuts(std::size_t items, std::size_t align, std::size_t T) {
  if (share.size() != T) share.assign(T, 1.0 / static_cast<double>(T));
  seconds.assign(T, 0.0);
  cut.resize(T + 1);
  for (std::size_t t = 0; t <= T; ++t) cut[t] = t == 0 ? 0 : std::max(cut[t - 1], share_cut(share, t, items, align));
}

// After a parallel section: each thread's speed (items per second) this time, and the shares
// moved a tenth of the way to the ones that would have made every thread finish together. The
// shares only decide who computes what: each item's result does not depend on them.
void Engine::Balance::update() {
  const std::size_t T = share.size();
  if (T < 2) return;
  const auto speed = [&](std::size_t t) { return static_cast<double>(cut[t + 1] - cut[t]) / seconds[t]; };
  double total = 0;
  for (std::size_t t = 0; t < T; ++t) {
    if (cut[t + 1] <= cut[t]) {  // a thread with nothing (set so, or too few items): back towards equal
      for (double& v : share) v = 0.9 * v + 0.1 / static_cast<double>(T);
      return;
    }
    if (!(seconds[t] > 0)) return;  // a coarse clock: keep
    total += speed(t);
  }
  double norm = 0;
  for (std::size_t t = 0; t < T; ++t) {
    // at least a twentieth of an equal share each, so that every thread keeps measuring
    share[t] = std::max(0.05 / static_cast<double>(T), 0.9 * share[t] + 0.1 * speed(t) / total);
    norm += share[t];
  }
  for (double& v : share) v /= norm;
}

void Engine::check_sanity(bool pairs) const {
  for (std::size_t p = 0; pairs && p < pi.size(); ++p)
    if (overlap(p) > params_.max_overlap)
      throw RunError("overlap " + std::to_string(overlap(p)) + " d between particles " +
                     std::to_string(id[pi[p]]) + " and " + std::to_string(id[pj[p]]) + " exceeds dem.max_overlap_d = " +
                     std::to_string(params_.max_overlap) + " at step " + std::to_string(steps_) +
                     ", t = " + std::to_string(time_) + " tau (time step too large or walls too fast?)");
  for (std::size_t i = 0; i < n; ++i) {
    // The half-step velocities: the full-step ones may be a few steps old (Output::dynamics).
    if (!std::isfinite(x[i]) || !std::isfinite(z[i]) || !std::isfinite(vxh_[i]) || !std::isfinite(vzh_[i]))
      throw RunError("non-finite state of particle " + std::to_string(id[i]) + " at step " +
                     std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
    if (species[i] == kMobile && (z[i] < z_bot_ - 2.0 || z[i] > z_top_now_ + 2.0))
      throw RunError("particle " + std::to_string(id[i]) + " left the strip (z = " + std::to_string(z[i]) +
                     " d) at step " + std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
  }
}

void Engine::step(Output out) {
  time_ = static_cast<double>(steps_ + 1) * params_.dt;  // no drift from summing dt
  // The drift, the walls' placement and the rebuild test run in the force evaluation's
  // parallel region (one region per step: each costs system calls on this machine), which
  // stops before the forces when someone moved more than skin/2 (a non-finite displacement
  // counts as infinite, so it goes to the rebuild's check, which names the particle).
  if (!forces_and_kick(true, out, true)) {
    check_sanity(false);  // overlaps are checked by every force evaluation
    build_neighbours();
    forces_and_kick(true, out);
  }
  ++steps_;
  csum_step_ = kin_e_step_ = out == Output::contacts || out == Output::sample ? steps_ : -1;
  // A non-finite velocity reaches the displacement test only with the next drift, and the
  // walls' placement is not in it: check the whole state every 1,024 steps as well.
  if (steps_ % 1024 == 0) check_sanity(false);
}

void Engine::add_velocity(std::size_t i, double dvx, double dvz, double dw) {
  require_full_state("Engine::add_velocity");
  vx[i] += dvx;
  vz[i] += dvz;
  w[i] += dw;
  vxh_[i] += dvx;
  vzh_[i] += dvz;
  wh_[i] += dw;
  kin_[i].vx += dvx;
  kin_[i].vz += dvz;
  kin_[i].w += dw;
}

DynamicState Engine::state() const {
  require_full_state("Engine::state");
  DynamicState s;
  auto by_id = [&](const std::vector<double>& v) {
    std::vector<double> o(n);
    for (std::size_t k = 0; k < n; ++k) o[id[k]] = v[k];
    return o;
  };
  s.x = by_id(x);
  s.z = by_id(z);
  s.vx = by_id(vx);
  s.vz = by_id(vz);
  s.w = by_id(w);
  s.fx = by_id(fx);
  s.fz = by_id(fz);
  s.tq = by_id(tq);
  s.xb = by_id(xb_);
  s.zb = by_id(zb_);
  return s;
}

void Engine::restore(double time, std::int64_t steps, const DynamicState& s) {
  for (const auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.xb, &s.zb})
    if (v->size() != n) throw InputError("checkpoint holds " + std::to_string(v->size()) + " particles, the packing " + std::to_string(n));
  time_ = time;
  steps_ = steps;
  full_state_ = true;  // the checkpoint's full-step velocities and forces, set below
  csum_step_ = kin_e_step_ = -1;
  auto from_id = [&](std::vector<double>& v, const std::vector<double>& src) {
    for (std::size_t k = 0; k < n; ++k) v[k] = src[id[k]];
  };
  // Rebuild the neighbour list and slot order exactly as they were, from the positions of
  // the last rebuild; then put the current positions back.
  from_id(x, s.xb);
  from_id(z, s.zb);
  from_id(vx, s.vx);
  from_id(vz, s.vz);
  from_id(w, s.w);
  from_id(fx, s.fx);
  from_id(fz, s.fz);
  from_id(tq, s.tq);
  build_neighbours();
  from_id(x, s.x);
  from_id(z, s.z);
  // The next half kick and prediction, as the last force sums made them (same operations).
  const double h = 0.5 * params_.dt;
  double dv2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double ax = next_half_kick(vx[i], fx[i], inv_mass[i], h, vxh_[i], kin_[i].vx);
    const double az = next_half_kick(vz[i], fz[i], inv_mass[i], h, vzh_[i], kin_[i].vz);
    next_half_kick(w[i], tq[i], inv_inertia[i], h, wh_[i], kin_[i].w);
    dv2 = std::max(dv2, ax * ax + az * az);
  }
  max_half_kick_ = std::sqrt(dv2);
  place_walls(time_);
}

Packing Engine::packing() const {
  require_full_state("Engine::packing");
  Packing p;
  p.width = width_;
  p.z_bot = z_bot_;
  p.z_top = z_top_now_;
  for (auto* v : {&p.x, &p.z, &p.vx, &p.vz, &p.w, &p.radius}) v->resize(n);
  p.species.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = id[k];
    p.x[i] = x[k];
    p.z[i] = z[k];
    p.vx[i] = vx[k];
    p.vz[i] = vz[k];
    p.w[i] = w[k];
    p.radius[i] = radius[k];
    p.species[i] = species[k];
    // Wall rows at rest positions (the drive displacement is not part of a packing).
    if (species[k] == kBottomWall) {
      p.z[i] = z_bot_;
      p.vz[i] = 0;
    }
  }
  return p;
}

double Engine::kinetic_energy() const {
  require_full_state("Engine::kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) e += disk_kinetic_energy(mass[i], radius[i], vx[i], vz[i], w[i]);
  return e;
}

double Engine::translational_kinetic_energy() const {
  require_full_state("Engine::translational_kinetic_energy");
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) e += 0.5 * mass[i] * (vx[i] * vx[i] + vz[i] * vz[i]);
  return e;
}

double Engine::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pi.size(); ++p) {
    const double d = overlap(p);
    e += 0.5 * params_.disk.kn * d * d;
  }
  return e;
}

double Engine::momentum_x() const {
  require_full_state("Engine::momentum_x");
  double m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) m += mass[i] * vx[i];
  return m;
}

double Engine::top_wall_force() const {
  require_full_state("Engine::top_wall_force");
  double f = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kTopWall) f += fz[i];  // pushed up by the packing: compression > 0
  return f;
}

double Engine::mean_contacts() const {
  std::size_t c = 0;
  for (std::size_t p = 0; p < pi.size(); ++p)
    if (overlap(p) > 0) c += (species[pi[p]] == kMobile) + (species[pj[p]] == kMobile);
  return n_mobile ? static_cast<double>(c) / static_cast<double>(n_mobile) : 0.0;
}

}  // namespace granwave::dem
