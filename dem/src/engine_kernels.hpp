// The engine's kernels and the records they work on (internal to dem/). Each pass of a step
// over the pairs or the disks is a function over a range [b, e) of them, called by one
// thread of the team with a record of the arrays it reads and writes: the pair kernel
// (pair_kernel.cpp), the contact-event kick (contact_events.cpp), the per-disk sums with the
// half kicks (sums.cpp), the drift (integrate.cpp).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "granwave/dem/engine.hpp"
#include "simd.hpp"

namespace granwave::dem {

struct PairKernel {
  const double *x, *z, *vx, *vz, *w, *r;
  const detail::Kin* kin;  // velocities predicted at the step's end (damping, friction), radius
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
  q[0] = 0.5 * spring_energy(kn, d);  // half of the spring's energy to each disk
  q[1] = std::sqrt(fx * fx + fz * fz);  // hypot is a slow call
  q[2] = 0.5 * rx * fx;
  q[3] = 0.25 * (rx * fz + rz * fx);
  qzz = 0.5 * rz * fz;
}

// Pairs per block of the pair kernel.
constexpr std::size_t kPairBlock = 128;
// The sums' table (Engine::sum_table_): per slot its first kTableSide pairs as first disk,
// then its first kTableSide as second disk, each the byte offset of a 32-byte record.
constexpr std::uint32_t kRecordBytes = 32;
constexpr std::uint32_t kTableSide = 4;
constexpr std::size_t kTable = 2 * kTableSide;
// Slots per group of the sums' largest half kick (the contact-event margin's resolution).
constexpr std::size_t kKickGroup = 64;
// Added to every margin: the kernel's start overlap and contact_step's differ in rounding even
// where the two velocities agree (no force), so a pair at the boundary to within it is marked.
constexpr double kMarginFloor = 1e-12;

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
  static_assert(kRecordBytes == 4 * sizeof(double), "zz's offset is a quarter of the share's");
  const auto Z = [](std::uint32_t off) { return off >> 2; };
  V4 a = ((*at_bytes(q, u[0]) + *at_bytes(q, u[1])) + (*at_bytes(q, u[2]) + *at_bytes(q, u[3]))) +
         ((*at_bytes(q, u[4]) + *at_bytes(q, u[5])) + (*at_bytes(q, u[6]) + *at_bytes(q, u[7])));
  double zz = ((*at_bytes(qzz, Z(u[0])) + *at_bytes(qzz, Z(u[1]))) + (*at_bytes(qzz, Z(u[2])) + *at_bytes(qzz, Z(u[3])))) +
              ((*at_bytes(qzz, Z(u[4])) + *at_bytes(qzz, Z(u[5]))) + (*at_bytes(qzz, Z(u[6])) + *at_bytes(qzz, Z(u[7]))));
  if (k.overflow[i]) [[unlikely]] {
    for (std::uint32_t p = k.first_start[i] + kTableSide; p < k.first_start[i + 1]; ++p) {
      a += q[slot(p)];
      zz += qzz[slot(p)];
    }
    for (std::uint32_t r = k.second_start[i] + kTableSide; r < k.second_start[i + 1]; ++r) {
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
// a ring of the last shares small enough for L2, so that a long list's shares are not written
// out and read back by a pass of their own, pushing the plain steps' data out of the cache.
// The same shares in the same order: the same bits.
struct RingSums {
  const std::uint32_t *first_start, *second_start, *second_pair, *table;
  const std::uint8_t* overflow;
  const V4* q;  // the ring: q_mask + 1 shares and, at q_mask + 1, the zero share
  const double* qzz;
  std::size_t q_base, q_mask, np;
  double *ce, *cf, *csxx, *csxz, *cszz;
  std::size_t next, end;  // the next disk to sum, and the end of this thread's disks
};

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
  detail::Kin* kin;                   // out: v_{n+1/2} + (dt/2) a_n, for damping and friction
  double* group_max2;  // out: per kKickGroup slots the largest |h a|^2 (the event margins)
  double h_end;   // dt/2, or 0 for the first evaluation (the full-step velocities are given)
  double h;       // dt/2
  // The contact sums: per-pair shares in (np + 1 entries, the last zero), per-disk sums out.
  const V4* q;
  const double* qzz;
  double *ce, *cf, *csxx, *csxz, *cszz;
};

// Pair forces and torques over pairs [b, e) into k.pf (pair_kernel.cpp), with the
// contact-event kick for the pairs whose contact starts or ends in the step; `events` counts
// those. pair_forces_shares also writes each pair's shares of the contact sums (k.q, k.qzz).
// Both return the largest overlap.
double pair_forces(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events);
double pair_forces_shares(const PairKernel& k, std::size_t b, std::size_t e, std::size_t& events);
// The contact-event kick for the listed pairs, which the kernel marked, in their order; returns
// how many were events (contact_events.cpp).
std::size_t contact_events(const PairKernel& k, const std::uint32_t* pairs, std::size_t n);
// The contact sums of the disks whose pairs are all done, up to pair `done` (sums.cpp).
void ring_sums(RingSums& rs, std::size_t done);

// Per-disk sums of the pair forces, then the half kicks, over slots [b, e) (sums.cpp); each
// returns the largest |h a|^2. full: also the full-step velocities and forces; kin: also the
// full-step kinetic energies.
double sum_and_kick_full(const SumKernel& k, std::size_t b, std::size_t e);
double sum_and_kick_half(const SumKernel& k, std::size_t b, std::size_t e);
double sum_and_kick_full_kin(const SumKernel& k, std::size_t b, std::size_t e);
double sum_and_kick_kin(const SumKernel& k, std::size_t b, std::size_t e);
// The contact sums alone over slots [b, e), and the pairs' shares alone over pairs [b, e).
void contact_sum_range(const SumKernel& k, std::size_t b, std::size_t e);
void pair_share_range(const PairKernel& k, std::size_t b, std::size_t e);

// The drift over slots [b, e); returns the largest squared displacement since the last
// rebuild (integrate.cpp).
double drift_range(double* __restrict x, double* __restrict z, const double* __restrict vxh,
                   const double* __restrict vzh, const double* __restrict inv_mass,
                   const double* __restrict xb, const double* __restrict zb, double dt, double L,
                   std::size_t b, std::size_t e);

}  // namespace granwave::dem
