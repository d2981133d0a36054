// The contact law of the letter's packing (PHYSICS.md §3), as a stateless function of the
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

namespace granwave::dem {

enum class DampingMode { clipped, textbook };

// Dimensionless damping ratio zeta = gamma_n / (2 omega_0) that gives restitution e_n.
double damping_ratio(double e_n, DampingMode mode);

// Exact restitution and contact duration (in units of 1/omega_0) of a linear spring-dashpot
// contact with damping ratio zeta, with or without clipping F_n >= 0.
struct CollisionOutcome {
  double restitution;
  double duration;  // omega_0 * t_col
};
CollisionOutcome collision_outcome(double zeta, DampingMode mode);

// The same collision integrated as the engine does it (velocity Verlet, damping seeing the
// half-step velocity) with step h = omega_0 dt, averaged over the phase of the first contact
// within a step. At the default dt this differs from the exact restitution by up to 4e-3 for
// the heavily damped wall contact.
CollisionOutcome discrete_collision_outcome(double zeta, DampingMode mode, double h);
// zeta whose discrete collision at step h has restitution e_n.
double discrete_damping_ratio(double e_n, DampingMode mode, double h);

// Per-contact-type coefficients (mobile-mobile, mobile-wall).
struct ContactType {
  double kn = 4000;      // [m g / d]
  double zeta = 0;       // damping ratio
  double gt_ratio = 0.5; // gamma_t / gamma_n
  double mu = 0.1;
  // eta = 2 zeta sqrt(kn mbar) for a pair of reduced mass mbar.
  [[nodiscard]] double eta(double mbar) const;
};

}  // namespace granwave::dem
