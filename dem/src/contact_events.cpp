// The contact-event kick: the pairs whose contact starts or ends within the step (see
// engine_kernels.hpp, contact.hpp and docs/dem.md).
#include "engine_kernels.hpp"

#include <algorithm>
#include <cmath>
#include "granwave/dem/contact.hpp"

namespace granwave::dem {

namespace {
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
  const double f1 = cs.c1 ? normal_force(k.kn, dl, k.eta[p], vn) : 0.0;  // (> 0 when clipped)
  const bool wc = k.wall[p] != 0.0f;
  const double visc = ((wc ? k.gt_wall : k.gt_disk) * k.eta[p]) * std::abs(vt), m = wc ? k.mu_wall : k.mu_disk;
  const double ft0 = cs.c0 ? friction(visc, m * std::abs(f0), vt) : 0.0;
  const double ft1 = cs.c1 ? friction(visc, m * std::abs(f1), vt) : 0.0;
  const double ft_mean = friction(visc * cs.span, m * std::abs(f_mean), vt);
  const double kft = ft_mean - 0.5 * ft0 + 0.5 * ft1;
  const ContactForce<double> f = contact_force(nx, nz, dl, ri, rj, kfn, kft);
  k.pf[p] = {f.fx, f.fz, f.ti, f.tj};
  // The shares from the kick force (the kernel's came from the plain one); the overlap as the
  // kernel's (touching: r^2 < (R_i + R_j)^2).
  if (k.q != nullptr)
    pair_share(dx * dx + dz * dz < (ri + rj) * (ri + rj) ? dl : 0.0, dx, dz, k.pf[p].fx, k.pf[p].fz, k.kn,
               k.q + 4 * ((p - k.q_base) & k.q_mask), k.qzz[(p - k.q_base) & k.q_mask]);
  return true;
}
}  // namespace

// The kick for the listed marked pairs, in their order; returns how many were events.
std::size_t contact_events(const PairKernel& k, const std::uint32_t* pairs, std::size_t n) {
  std::size_t count = 0;
  for (std::size_t u = 0; u < n; ++u)
    if (event_kick(k, pairs[u])) ++count;
  return count;
}

}  // namespace granwave::dem
