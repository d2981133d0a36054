// The contact law of the letter's packing (docs/physics.md §3), as a stateless function of the
// contact geometry and coefficients derived once from validated inputs.
//
// Disks i, j: n = (r_i - r_j)/|r_i - r_j|, t = (-n_z, n_x), overlap delta = R_i + R_j - |r_ij|.
//   normal      F_n = k_n delta - eta v_n,             v_n = (v_i - v_j).n
//               eta = gamma_n mbar = 2 zeta sqrt(k_n mbar), zeta from the restitution e_n
//               clipped mode: F_n = max(F_n, 0), zeta chosen so the clipped contact's exact
//               restitution is e_n; textbook mode: zeta = -ln e / sqrt(pi^2 + ln^2 e), F_n
//               may turn attractive (LAMMPS' default)
//   tangential  F_t = -min(eta_t |v_t|, mu |F_n|) sign(v_t),   eta_t = (gamma_t/gamma_n) eta,
//               v_t = (v_i - v_j).t - (R_i w_i + R_j w_j)      (dynamic friction, no spring)
//   on i: F = F_n n + F_t t (on j: -F); torques tau_i = -l_i F_t, tau_j = -l_j F_t,
//   lever l = R - delta/2. Wall particles: infinite mass (mbar = m_i), prescribed velocity.
// Units: DEM (d, m, tau); k_n in m g / d.
#pragma once

#include <algorithm>
#include <cmath>

#include "granwave/core/models.hpp"

namespace granwave::dem {

using granwave::DampingMode;

// The law, written once: the engine's vectorised pair kernel (inside `omp simd` loops, one
// lane per pair), its scalar contact-event kick, the collision calibration below and the
// reports of energy all call these. T is the floating type (double here).

// Reduced mass of two disks; a disk against a wall disk (infinite mass) has its own mass.
template <class T>
[[gnu::always_inline]] inline T reduced_mass(T m_i, T m_j) {
  return m_i * m_j / (m_i + m_j);
}
// eta = 2 zeta sqrt(k_n mbar): the dashpot coefficient of a pair of reduced mass mbar.
template <class T>
[[gnu::always_inline]] inline T dashpot(T zeta, T kn, T mbar) {
  return T(2) * zeta * std::sqrt(kn * mbar);
}
// k_n delta - eta v_n before clipping (v_n = (v_i - v_j).n, negative approaching); the
// clipped law's force is its max with 0, and its contact lasts while it is positive.
template <class T>
[[gnu::always_inline]] inline T normal_force(T kn, T overlap, T eta, T vn) {
  return kn * overlap - eta * vn;
}
template <class T>
[[gnu::always_inline]] inline T clip(T g, bool clipped) {
  return clipped ? std::max(g, T(0)) : g;
}
// -sign(v_t) min(viscous, cap): dynamic friction, viscous = eta_t |v_t| (times the part of a
// step over which it acts), cap = mu |F_n|. One bitwise select of the sign; where v_t = 0 the
// viscous part, and so the force, is 0 too.
template <class T>
[[gnu::always_inline]] inline T friction(T viscous, T cap, T vt) {
  return std::copysign(std::min(viscous, cap), -vt);
}
// The force on i, F_n n + F_t t with t = (-n_z, n_x), and the torques -(R - delta/2) F_t on
// each disk.
template <class T>
struct ContactForce {
  T fx, fz, ti, tj;
};
template <class T>
[[gnu::always_inline]] inline ContactForce<T> contact_force(T nx, T nz, T overlap, T r_i, T r_j, T fn, T ft) {
  return {fn * nx - ft * nz, fn * nz + ft * nx, -(r_i - T(0.5) * overlap) * ft, -(r_j - T(0.5) * overlap) * ft};
}
// The spring's elastic energy k_n delta^2 / 2.
template <class T>
[[gnu::always_inline]] inline T spring_energy(T kn, T overlap) {
  return T(0.5) * kn * overlap * overlap;
}

// Dimensionless damping ratio zeta = gamma_n / (2 omega_0) that gives restitution e_n.
double damping_ratio(double e_n, DampingMode mode);

// Exact restitution and contact duration (in units of 1/omega_0) of a linear spring-dashpot
// contact with damping ratio zeta, with or without clipping F_n >= 0.
struct CollisionOutcome {
  double restitution;
  double duration;  // omega_0 * t_col
};
CollisionOutcome collision_outcome(double zeta, DampingMode mode);

// The same collision integrated as the engine does it (velocity Verlet with the contact-event
// kick of contact_step, damping seeing the velocity predicted at the step's end) with step
// h = omega_0 dt, averaged over the phase of the first contact within a step. At the default
// dt this differs from the exact restitution by 2.6e-4 for the heavily damped textbook wall
// contact (0.0997; with the half-step velocity in the damping it was 0.0953).
CollisionOutcome discrete_collision_outcome(double zeta, DampingMode mode, double h);
// One step of a contact in its normal coordinate, in units k_n = mbar = 1 (omega_0 = 1): the
// overlap x at the end of the step just drifted, its rate v over the step (x grew by h v),
// the rate vd the damping sees (predicted at the step's end), step h, damping ratio zeta.
// The damping force 2 zeta vd is taken as constant over the step. Where the contact state (overlap > 0, and clipped force > 0 when
// clipped) is the same at both ends of the step, the kick force is the plain one (velocity
// Verlet). Where it differs (the contact-event kick, docs/dem.md), kick is the force to use
// for both half kicks around the step's end: across a sign change of the overlap its spring
// share keeps velocity Verlet's discrete energy of the spring, u_{n+1/2}^2 + x_n x_{n+1}
// inside a contact and u^2 outside, continuous, and its dashpot share is the exact impulse;
// across the end of a damped clipped contact (the force, not the overlap, reaching 0) it gives
// the exact impulse of the clipped force along the step's straight path.
struct ContactStep {
  double kick = 0;   // the kick force
  double mean = 0;   // the step's mean normal force on its straight path
  double start = 0;  // the force at the step's start
  double span = 0;   // the part of the step in contact
  bool c0 = false, c1 = false;  // in contact at the start, at the end
};
ContactStep contact_step(double x, double v, double vd, double h, double zeta, DampingMode mode);

// zeta whose discrete collision at step h has restitution e_n.
double discrete_damping_ratio(double e_n, DampingMode mode, double h);

// Per-contact-type coefficients (mobile-mobile, mobile-wall).
struct ContactType {
  double kn = 4000;      // [m g / d]
  double zeta = 0;       // damping ratio
  double gt_ratio = 0.5; // gamma_t / gamma_n
  double mu = 0.1;
  // The dashpot coefficient eta of a pair of reduced mass mbar.
  [[nodiscard]] double eta(double mbar) const { return dashpot(zeta, kn, mbar); }
};

}  // namespace granwave::dem
