// Integration outside the kernels: the drift, the walls' prescribed motion and impulses
// between steps.
#include "engine_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granwave::dem {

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

void Engine::set_wall_motion(const WallMotion& m) {
  motion_ = m;
  csum_step_ = kin_e_step_ = -1;  // the walls move below: sums made at this step no longer hold
  for (std::size_t i = 0; i < n_; ++i)
    drive_shape_[i] = species_[i] != kBottomWall ? 0.0 : (m.k == 0 ? 1.0 : std::sin(m.k * x0_[i]));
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
  place_walls(wp, 0, n_);
}

double Engine::place_walls(const WallPlacement& wp, std::size_t b, std::size_t e) {
  double moved = 0;
  const bool built = xb_.size() == n_;  // a neighbour list to have moved from
  const auto first = std::lower_bound(walls_.begin(), walls_.end(), static_cast<std::uint32_t>(b));
  for (auto it = first; it != walls_.end() && *it < e; ++it) {
    const std::uint32_t i = *it;
    if (species_[i] == kBottomWall) {
      z_[i] = z_bot_ + wp.s * drive_shape_[i];
      vz_[i] = vzh_[i] = kin_[i].vz = wp.c * drive_shape_[i];
    } else {
      z_[i] = wp.ztop;
      vz_[i] = vzh_[i] = kin_[i].vz = wp.vtop;
    }
    if (!built) continue;
    const double dx = min_image(x_[i] - xb_[i], width_);
    const double dz = z_[i] - zb_[i];
    moved = std::max(moved, dx * dx + dz * dz);
  }
  return moved;
}

void Engine::add_velocity(std::size_t i, double dvx, double dvz, double dw) {
  require_full_state("Engine::add_velocity");
  vx_[i] += dvx;
  vz_[i] += dvz;
  w_[i] += dw;
  vxh_[i] += dvx;
  vzh_[i] += dvz;
  wh_[i] += dw;
  kin_[i].vx += dvx;
  kin_[i].vz += dvz;
  kin_[i].w += dw;
}

}  // namespace granwave::dem
