// Restitution and duration of a linear spring-dashpot contact, in closed form.
//
// With x the overlap, x'' + 2 zeta x' + x = 0 (omega_0 = 1), x(0) = 0, x'(0) = 1:
//   x = e^{-zeta t} sin(w t) / w,   w = sqrt(1 - zeta^2)   (complex for zeta > 1: sinh)
// The textbook contact ends when x returns to 0 (t = pi / w, e = exp(-zeta pi / w)); the
// clipped one when the normal force x + 2 zeta x' first reaches 0, after which the disk leaves
// at constant speed: e = |x'(t*)|. That contact is found by scanning for the sign change and
// bisecting; complex arithmetic covers under- and overdamped contacts alike.
#include "granwave/dem/contact.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

namespace granwave::dem {

namespace {
using cplx = std::complex<double>;

struct Trajectory {
  cplx w;
  double zeta;
  explicit Trajectory(double z) : w(std::sqrt(cplx(1.0 - z * z, 0.0))), zeta(z) {
    if (std::abs(w) < 1e-7) w = cplx(1e-7, 0.0);  // critical damping: the limit is smooth
  }
  [[nodiscard]] double x(double t) const { return (std::exp(-zeta * t) * std::sin(w * t) / w).real(); }
  [[nodiscard]] double v(double t) const {
    return (std::exp(-zeta * t) * (std::cos(w * t) - zeta * std::sin(w * t) / w)).real();
  }
  [[nodiscard]] double force(double t) const { return x(t) + 2.0 * zeta * v(t); }
};
}  // namespace

CollisionOutcome collision_outcome(double zeta, DampingMode mode) {
  if (!(zeta >= 0)) throw std::invalid_argument("damping ratio must be >= 0");
  const Trajectory tr(zeta);
  if (mode == DampingMode::textbook) {
    if (zeta >= 1) return {0.0, std::numeric_limits<double>::infinity()};  // never separates
    const double w = std::sqrt(1 - zeta * zeta);
    return {std::exp(-zeta * M_PI / w), M_PI / w};
  }
  if (zeta == 0) return {1.0, M_PI};
  // The force starts at 2 zeta > 0 and turns negative before x returns to 0.
  const double step = 1e-3;
  double lo = 0, hi = step;
  while (tr.force(hi) > 0) {
    lo = hi;
    hi += step;
    if (hi > 1e4) throw std::runtime_error("collision_outcome: no end of contact found");
  }
  for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
    const double mid = 0.5 * (lo + hi);
    (tr.force(mid) > 0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  return {std::abs(tr.v(t)), t};
}

double damping_ratio(double e_n, DampingMode mode) {
  if (!(e_n > 0 && e_n <= 1)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e_n == 1) return 0.0;
  const double le = std::log(e_n);
  const double textbook = -le / std::sqrt(M_PI * M_PI + le * le);
  if (mode == DampingMode::textbook) return textbook;
  // Clipping raises the restitution, so the clipped zeta lies above the textbook one; the
  // clipped restitution decreases monotonically with zeta.
  double lo = textbook, hi = textbook;
  while (collision_outcome(hi, mode).restitution > e_n) hi = 2 * hi + 0.1;
  for (int it = 0; it < 100 && hi - lo > 1e-14; ++it) {
    const double mid = 0.5 * (lo + hi);
    (collision_outcome(mid, mode).restitution > e_n ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ContactStep contact_step(double x, double v, double vd, double h, double zeta, DampingMode mode) {
  const bool clipped = mode == DampingMode::clipped;
  const double x0 = x - h * v;
  // The law in these units: k_n = 1, eta = 2 zeta, v_n = -vd.
  const double g1 = normal_force(1.0, x, 2 * zeta, -vd), g0 = normal_force(1.0, x0, 2 * zeta, -vd);
  ContactStep c;
  c.c1 = x > 0 && (!clipped || g1 > 0);
  c.c0 = x0 > 0 && (!clipped || g0 > 0);
  const double f1 = c.c1 ? g1 : 0.0;
  c.start = c.c0 ? g0 : 0.0;
  if (c.c0 == c.c1) {  // plain velocity Verlet
    c.kick = c.mean = f1;
    c.span = c.c1 ? 1.0 : 0.0;
    return c;
  }
  const bool rising = x > x0;
  // The contact's part [lo, hi] of the step s in [0, 1], x and g linear in s.
  const double rd = std::clamp(x0 / (x0 - x), 0.0, 1.0);
  const double rg = clipped ? std::clamp(g0 / (g0 - g1), 0.0, 1.0) : (rising ? 0.0 : 1.0);
  const double lo = rising ? std::max(rd, rg) : 0.0, hi = rising ? 1.0 : std::min(rd, rg);
  c.span = std::max(hi - lo, 0.0);
  c.mean = c.span * 0.5 * ((g0 + (g1 - g0) * lo) + (g0 + (g1 - g0) * hi));
  const bool overlap_event = (x0 > 0) != (x > 0) && !(clipped && !rising && zeta > 0);
  if (overlap_event) {
    // Spring: the rate u' after the kick keeps velocity Verlet's discrete energy of the spring,
    // u^2 + x_n x_{n+1} inside a contact and u^2 outside: entering, u'^2 + x (x + h u') = v^2;
    // leaving, u'^2 = v^2 + x0 x. (v - u') / h written without cancellation. Dashpot: its
    // exact impulse over the contact part.
    const double spring = rising
        ? 2 * x * (v * h + x) / (h * (2 * v + h * x + std::sqrt(std::max(h * h * x * x - 4 * (x * x - v * v), 0.0))))
        : x0 * x / (h * (std::sqrt(std::max(v * v + x0 * x, 0.0)) - v));
    c.kick = spring + 2 * zeta * vd * (c.span - 0.5 * (c.c0 ? 1.0 : 0.0) + 0.5 * (c.c1 ? 1.0 : 0.0));
  } else {
    // Exact mean force over the step's contact part, less the half kick given at its start.
    c.kick = c.mean - 0.5 * c.start + 0.5 * f1;
  }
  return c;
}

CollisionOutcome discrete_collision_outcome(double zeta, DampingMode mode, double h) {
  // Overlap x, its rate v = x' (= -v_n); force on the pair F = x + 2 zeta v (clipped >= 0),
  // integrated as the engine does it: velocity Verlet with the contact-event kick.
  constexpr int kPhases = 16;
  double e_sum = 0, t_sum = 0;
  for (int ph = 0; ph < kPhases; ++ph) {
    const double phase = (ph + 0.5) / kPhases;
    double x = -phase * h, v = 1.0, a = 0.0;
    const double t_start = phase * h;
    double t = 0, t_end = -1, prev_f = 0;
    bool touched = false;
    for (int s = 0; s < 1000000; ++s) {
      v += 0.5 * h * a;
      x += h * v;
      t += h;
      const double vd = v + 0.5 * h * a;  // the damping sees the velocity predicted at the step's end
      const double unclipped = x > 0 ? normal_force(1.0, x, 2 * zeta, -vd) : 0.0;
      a = -contact_step(x, v, vd, h, zeta, mode).kick;
      v += 0.5 * h * a;
      if (x > 0) touched = true;
      const double end_ind = mode == DampingMode::clipped ? std::min(x, unclipped) : x;
      if (touched && t_end < 0 && end_ind <= 0) t_end = t - h + h * prev_f / (prev_f - end_ind);
      prev_f = end_ind;
      if (touched && x <= 0 && v < 0) {
        v += 0.5 * h * a;  // a contact-end kick's second half comes with the next step
        break;
      }
    }
    e_sum += -v;
    t_sum += t_end - t_start;
  }
  return {e_sum / kPhases, t_sum / kPhases};
}

double discrete_damping_ratio(double e_n, DampingMode mode, double h) {
  if (e_n == 1) return 0.0;
  const double guess = damping_ratio(e_n, mode);
  double lo = 0.0, hi = 2.0 * guess + 0.5;
  for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (discrete_collision_outcome(mid, mode, h).restitution > e_n ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}


}  // namespace granwave::dem
