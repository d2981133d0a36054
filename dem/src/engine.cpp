// DEM engine (see engine.hpp).
#include "granwave/dem/engine.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "granwave/core/errors.hpp"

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
  // 0.8999 for disk pairs and 0.096 for wall contacts.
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
  x0 = x;
  z0 = z;
  for (std::size_t i = 0; i < n; ++i) {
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
  place_walls(0.0);
  build_neighbours();
  compute_forces();
}

void Engine::place_walls(double t) {
  const auto& m = motion_;
  const double td = t - m.drive_start;
  const double s = std::sin(m.omega * td), c = std::cos(m.omega * td);
  double ztop = z_top0_;
  double vtop = 0;
  if (m.top_speed != 0) {
    const double tt = std::max(0.0, t - m.top_start_time);
    ztop = std::max(m.top_stop, z_top0_ - m.top_speed * tt);
    vtop = ztop > m.top_stop ? -m.top_speed : 0.0;
  }
  z_top_now_ = ztop;
  for (std::size_t i = 0; i < n; ++i) {
    if (species[i] == kBottomWall) {
      const double sk = m.k == 0 ? 1.0 : std::sin(m.k * x0[i]);
      z[i] = z_bot_ + (m.amplitude != 0 && td >= 0 ? m.amplitude * s * sk : 0.0);
      vz[i] = m.amplitude != 0 && td >= 0 ? m.amplitude * m.omega * c * sk : 0.0;
    } else if (species[i] == kTopWall) {
      z[i] = ztop;
      vz[i] = vtop;
    }
  }
}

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
  std::vector<int> head(static_cast<std::size_t>(ncx * ncz), -1), next(n, -1), cell(n);
  for (std::size_t k = n; k-- > 0;) {
    int cx = static_cast<int>(std::floor(x[k] / cw));
    cx = ((cx % ncx) + ncx) % ncx;
    const int cz = std::min(ncz - 1, static_cast<int>((z[k] - zmin) / ch));
    const int c = cz * ncx + cx;
    cell[k] = c;
    next[k] = head[static_cast<std::size_t>(c)];
    head[static_cast<std::size_t>(c)] = static_cast<int>(k);
  }
  pi.clear();
  pj.clear();
  p_rsum_.clear();
  p_eta_.clear();
  p_etat_.clear();
  p_mu_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = cell[i] % ncx, cz = cell[i] / ncx;
    for (int dz = -1; dz <= 1; ++dz) {
      const int zz = cz + dz;
      if (zz < 0 || zz >= ncz) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = ((cx + dx) % ncx + ncx) % ncx;
        for (int j = head[static_cast<std::size_t>(zz * ncx + xx)]; j >= 0; j = next[static_cast<std::size_t>(j)]) {
          const auto ju = static_cast<std::size_t>(j);
          if (ju <= i) continue;
          if (species[i] != kMobile && species[ju] != kMobile) continue;  // rigid rows
          double ddx = x[i] - x[ju];
          ddx -= width_ * std::round(ddx / width_);
          const double ddz = z[i] - z[ju];
          const double cut = radius[i] + radius[ju] + params_.skin;
          if (ddx * ddx + ddz * ddz >= cut * cut) continue;
          const bool wall = species[i] != kMobile || species[ju] != kMobile;
          const double mbar = wall ? (species[i] == kMobile ? mass[i] : mass[ju])
                                   : mass[i] * mass[ju] / (mass[i] + mass[ju]);
          const ContactType& ct = wall ? params_.wall : params_.disk;
          const double eta = ct.eta(mbar);
          pi.push_back(static_cast<std::uint32_t>(i));
          pj.push_back(static_cast<std::uint32_t>(ju));
          p_rsum_.push_back(radius[i] + radius[ju]);
          p_eta_.push_back(eta);
          p_etat_.push_back(ct.gt_ratio * eta);
          p_mu_.push_back(ct.mu);
        }
      }
    }
  }
  const std::size_t np = pi.size();
  pfx.assign(np, 0.0);
  pfz.assign(np, 0.0);
  pft.assign(np, 0.0);
  pdelta.assign(np, 0.0);
  // Incidence lists in pair order: deterministic summation order per particle.
  inc_start_.assign(n + 1, 0);
  for (std::size_t p = 0; p < np; ++p) {
    ++inc_start_[pi[p] + 1];
    ++inc_start_[pj[p] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) inc_start_[i + 1] += inc_start_[i];
  inc_pair_.resize(2 * np);
  inc_sign_.resize(2 * np);
  std::vector<std::uint32_t> fill(inc_start_.begin(), inc_start_.end() - 1);
  for (std::size_t p = 0; p < np; ++p) {
    inc_pair_[fill[pi[p]]] = static_cast<std::uint32_t>(p);
    inc_sign_[fill[pi[p]]++] = 1;
    inc_pair_[fill[pj[p]]] = static_cast<std::uint32_t>(p);
    inc_sign_[fill[pj[p]]++] = -1;
  }
  xb_ = x;
  zb_ = z;
  ++profile.rebuilds;
  profile.neighbour_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool Engine::needs_rebuild() const {
  const double lim = 0.25 * params_.skin * params_.skin;  // (skin/2)^2
  bool rebuild = false;
#pragma omp parallel for num_threads(threads_) reduction(|| : rebuild) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    double dx = x[i] - xb_[i];
    dx = dx > 0.5 * width_ ? dx - width_ : (dx < -0.5 * width_ ? dx + width_ : dx);
    const double dz = z[i] - zb_[i];
    rebuild = rebuild || dx * dx + dz * dz > lim;
  }
  return rebuild;
}

void Engine::compute_forces() {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t np = pi.size();
  const bool clip = params_.mode == DampingMode::clipped;
  const double kn = params_.disk.kn;
  const double L = width_;
  double worst = 0;
  // Branch-free over the pair list so that g++ vectorises it (with -fno-math-errno for the
  // square root): pairs apart get zero force through selects, not an early exit. The minimum
  // image is a compare-and-subtract (|dx| < L holds for stored positions): std::round was a
  // library call per pair.
  const double half_L = 0.5 * L;
#pragma omp parallel for simd num_threads(threads_) schedule(static) reduction(max : worst)
  for (std::size_t p = 0; p < np; ++p) {
    const std::size_t i = pi[p], j = pj[p];
    double dx = x[i] - x[j];
    dx = dx > half_L ? dx - L : (dx < -half_L ? dx + L : dx);
    const double dz = z[i] - z[j];
    const double r2 = dx * dx + dz * dz;
    const double rs = p_rsum_[p];
    const bool touching = r2 < rs * rs;
    const double r = std::sqrt(r2);
    const double nx = dx / r, nz = dz / r;
    const double delta = rs - r;
    const double dvx = vx[i] - vx[j], dvz = vz[i] - vz[j];
    const double vn = dvx * nx + dvz * nz;
    // t = (-n_z, n_x); v_t includes the surface speeds of both disks.
    const double vt = -dvx * nz + dvz * nx - (radius[i] * w[i] + radius[j] * w[j]);
    double fn = kn * delta - p_eta_[p] * vn;
    fn = clip && fn < 0 ? 0.0 : fn;
    const double cap = p_mu_[p] * std::abs(fn);
    const double visc = p_etat_[p] * std::abs(vt);
    const double mag = std::min(visc, cap);
    const double ft = vt > 0 ? -mag : (vt < 0 ? mag : 0.0);
    pfx[p] = touching ? fn * nx - ft * nz : 0.0;
    pfz[p] = touching ? fn * nz + ft * nx : 0.0;
    pft[p] = touching ? ft : 0.0;
    pdelta[p] = touching ? delta : 0.0;
    worst = std::max(worst, touching ? delta : 0.0);
  }
  if (worst > params_.max_overlap) check_sanity();
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    double sx = 0, sz = 0, st = 0;
    for (std::uint32_t q = inc_start_[i]; q < inc_start_[i + 1]; ++q) {
      const std::uint32_t p = inc_pair_[q];
      const double sg = inc_sign_[q];
      sx += sg * pfx[p];
      sz += sg * pfz[p];
      st += -(radius[i] - 0.5 * pdelta[p]) * pft[p];  // same sign on both disks
    }
    fx[i] = sx;
    fz[i] = sz;
    tq[i] = st;
  }
  profile.force_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Engine::check_sanity() const {
  for (std::size_t p = 0; p < pi.size(); ++p)
    if (pdelta[p] > params_.max_overlap)
      throw RunError("overlap " + std::to_string(pdelta[p]) + " d between particles " +
                     std::to_string(pi[p]) + " and " + std::to_string(pj[p]) + " exceeds dem.max_overlap_d = " +
                     std::to_string(params_.max_overlap) + " at step " + std::to_string(steps_) +
                     ", t = " + std::to_string(time_) + " tau (time step too large or walls too fast?)");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(z[i]) || !std::isfinite(vx[i]) || !std::isfinite(vz[i]))
      throw RunError("non-finite state of particle " + std::to_string(i) + " at step " +
                     std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
    if (species[i] == kMobile && (z[i] < z_bot_ - 2.0 || z[i] > z_top_now_ + 2.0))
      throw RunError("particle " + std::to_string(i) + " left the strip (z = " + std::to_string(z[i]) +
                     " d) at step " + std::to_string(steps_) + ", t = " + std::to_string(time_) + " tau");
  }
}

void Engine::half_kick() {
  const double h = 0.5 * params_.dt;
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (inv_mass[i] == 0) continue;
    vx[i] += h * fx[i] * inv_mass[i];
    vz[i] += h * fz[i] * inv_mass[i];
    w[i] += h * tq[i] * inv_inertia[i];
  }
}

void Engine::step() {
  const auto t0 = std::chrono::steady_clock::now();
  const double dt = params_.dt;
  const double L = width_;
  half_kick();
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (inv_mass[i] == 0) continue;
    x[i] += dt * vx[i];
    z[i] += dt * vz[i];
    if (x[i] >= L) x[i] -= L;
    if (x[i] < 0) x[i] += L;
  }
  time_ = static_cast<double>(steps_ + 1) * dt;  // no drift from summing dt
  place_walls(time_);
  profile.integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (needs_rebuild()) {
    check_sanity();
    build_neighbours();
  }
  compute_forces();
  const auto t1 = std::chrono::steady_clock::now();
  half_kick();
  ++steps_;
  profile.integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
}

void Engine::restore(double time, std::int64_t steps, const std::vector<double>& xbuild,
                     const std::vector<double>& zbuild) {
  time_ = time;
  steps_ = steps;
  // Rebuild the neighbour list exactly as it was, from the positions of its last build.
  auto xs = x, zs = z;
  x = xbuild;
  z = zbuild;
  build_neighbours();
  x = xs;
  z = zs;
  place_walls(time_);
}

Packing Engine::packing() const {
  Packing p;
  p.width = width_;
  p.z_bot = z_bot_;
  p.z_top = z_top_now_;
  p.x = x;
  p.z = z;
  p.vx = vx;
  p.vz = vz;
  p.w = w;
  p.radius = radius;
  p.species = species;
  // Wall rows at rest positions (the drive displacement is not part of a packing).
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kBottomWall) {
      p.z[i] = z_bot_;
      p.vz[i] = 0;
    }
  return p;
}

double Engine::kinetic_energy() const {
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile)
      e += 0.5 * mass[i] * (vx[i] * vx[i] + vz[i] * vz[i]) +
           0.25 * mass[i] * radius[i] * radius[i] * w[i] * w[i];
  return e;
}

double Engine::translational_kinetic_energy() const {
  double e = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) e += 0.5 * mass[i] * (vx[i] * vx[i] + vz[i] * vz[i]);
  return e;
}

double Engine::elastic_energy() const {
  double e = 0;
  for (std::size_t p = 0; p < pi.size(); ++p) e += 0.5 * params_.disk.kn * pdelta[p] * pdelta[p];
  return e;
}

double Engine::momentum_x() const {
  double m = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kMobile) m += mass[i] * vx[i];
  return m;
}

double Engine::top_wall_force() const {
  double f = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (species[i] == kTopWall) f += fz[i];  // pushed up by the packing: compression > 0
  return f;
}

double Engine::mean_contacts() const {
  std::size_t c = 0;
  for (std::size_t p = 0; p < pi.size(); ++p)
    if (pdelta[p] > 0) c += (species[pi[p]] == kMobile) + (species[pj[p]] == kMobile);
  return n_mobile ? static_cast<double>(c) / static_cast<double>(n_mobile) : 0.0;
}

}  // namespace granwave::dem
