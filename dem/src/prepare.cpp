// Preparation (docs/physics.md §4): disks on a jittered square lattice with random vacancies at low
// density, the top wall moving down at a constant slow speed until the target volume fraction,
// then relaxation with both walls fixed until the kinetic energy per disk is below a threshold.
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

#include "checkpoint.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/dem/run.hpp"

namespace granwave::dem {

namespace {

// FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201 (2006)) over `steps` steps of the engine's
// own dynamics: every kFireInterval steps, with P = F . v over the mobile disks, a positive P
// turns the velocities towards the forces, v <- (1 - a) v + a |v| F / |F|, and a non-positive
// one freezes every mobile disk (spin included) and resets a. a starts at 0.1 and shrinks by
// 0.99 after 5 turns in a row; the step stays the preparation's, which the contacts set (FIRE's
// growing step is left out), so the only change to the dynamics is these velocity updates.
// Its state (a, the run of turns) starts afresh with each call, and the chunk ends with the
// engine's own steps (no update after the last ones), so that a chunk's outcome depends only
// on the state at its start and a checkpoint between chunks holds all of it (a checkpoint
// right after an update would not: restored, the half-step velocities are rebuilt from the
// full-step ones, and (v + dv) + (dt/2) a is not always v + (dt/2) a + dv).
constexpr std::int64_t kFireInterval = 10;
void fire_chunk(Engine& e, std::int64_t steps) {
  constexpr double a0 = 0.1, f_a = 0.99;
  constexpr int n_min = 5;
  double a = a0;
  int turns = 0;
  const auto sp = e.species();
  for (std::int64_t done = 0; done < steps; done += kFireInterval) {
    e.run(std::min(kFireInterval, steps - done));  // its last step writes forces and velocities
    if (done + kFireInterval >= steps) break;
    const auto vx = e.vx(), vz = e.vz(), fx = e.fx(), fz = e.fz(), w = e.w();
    double p = 0, v2 = 0, f2 = 0;
    for (std::size_t i = 0; i < e.size(); ++i) {
      if (sp[i] != kMobile) continue;
      p += fx[i] * vx[i] + fz[i] * vz[i];
      v2 += vx[i] * vx[i] + vz[i] * vz[i];
      f2 += fx[i] * fx[i] + fz[i] * fz[i];
    }
    if (p > 0 && f2 > 0) {
      const double mix = a * std::sqrt(v2 / f2);
      for (std::size_t i = 0; i < e.size(); ++i)
        if (sp[i] == kMobile) e.add_velocity(i, -a * vx[i] + mix * fx[i], -a * vz[i] + mix * fz[i]);
      if (++turns > n_min) a *= f_a;
    } else {
      for (std::size_t i = 0; i < e.size(); ++i)
        if (sp[i] == kMobile) e.add_velocity(i, -vx[i], -vz[i], -w[i]);
      a = a0;
      turns = 0;
    }
  }
}

}  // namespace

Case packing_case(const Case& c) {
  Case p;
  p.source = c.source;
  p.system = c.system;
  // The physical diameter only converts the drive's Hz to 1/tau (and so the dt fitted to its
  // windows); a packing in DEM units does not depend on it.
  p.system.diameter_mm = SystemOptions{}.diameter_mm;
  p.contact = c.contact;
  p.preparation = c.preparation;
  // The preparation's step: its own where given (t_col / 50 by default), else the driven run's.
  // Normalised to the step it gives, so that cases naming the same step share their packing.
  if (c.preparation.steps_per_collision > 0) {
    p.dem.dt = 0;
    p.dem.steps_per_collision = c.preparation.steps_per_collision;
  } else {
    p.dem.dt = c.dem.dt;
    p.dem.steps_per_collision = c.dem.dt > 0 ? 0.0 : driven_steps_per_collision(c);
  }
  p.preparation.steps_per_collision = 0;
  // The preparation's step is fitted to windows of kWindowFitInterval-step sampling intervals,
  // whatever the driven run samples, as it always was: so the packings keep their keys in
  // every cache.
  p.dem.sample_interval = kWindowFitInterval;
  // The preparation's own skin: its compression starts from loose packings, where a wider
  // skin lists many more pairs; the driven run's dense packing has hardly any pair between
  // its contacts and its second shell, and a wider skin there mostly saves rebuilds.
  p.dem.skin_d = c.preparation.skin_d;
  return p;
}

std::string packing_key(const Case& c) { return case_digest(packing_case(c)); }

bool measure_packing(Packing& p, const Case& c) {
  // (a slab's are measured by LAMMPS, which prepares it: the own engine is 2D)
  if (p.pressure != 0.0 || p.mean_contacts != 0.0 || p.is_slab()) return false;
  const Engine e(p, dem_settings(c, p).params, 1);  // its constructor evaluates the forces
  p.pressure = e.top_wall_force() / p.width;
  p.mean_contacts = e.mean_contacts();
  p.kinetic_per_disk = e.translational_kinetic_energy() / static_cast<double>(p.mobile_count());
  return true;
}

// The start's first draws from the seed's generator: the radii, uniform in R(1 +- p), and
// the mobile particles' total area (a strip's disks) or volume (a slab's spheres); and the
// walls' count of unit particles across the width, which must be whole.
struct StartRadii {
  std::vector<double> r;
  double measure = 0;
  std::size_t n_wall = 0;
};
StartRadii start_radii(const Case& c, std::mt19937_64& rng) {
  const auto& s = c.system;
  const bool slab = s.dimension == 3;
  StartRadii out;
  out.n_wall = static_cast<std::size_t>(std::llround(s.width_d));
  if (std::abs(static_cast<double>(out.n_wall) - s.width_d) > 1e-9)
    throw InputError({{c.source, "system.width_d", std::to_string(s.width_d),
                       slab ? "must be a whole number of wall-sphere diameters (walls are lattices of touching unit spheres)"
                            : "must be a whole number of wall-disk diameters (walls are rows of touching unit disks)"}});
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  out.r.resize(static_cast<std::size_t>(s.particles));
  for (auto& r : out.r) {
    r = 0.5 * (1.0 + s.polydispersity * (2.0 * uni(rng) - 1.0));
    out.measure += slab ? 4.0 / 3.0 * M_PI * r * r * r : M_PI * r * r;
  }
  return out;
}

// N lattice sites of rows (layers) of `per_row`, with some vacancies to randomise the
// structure: a shuffle of one row more than N needs where fewer than a quarter row would be
// left empty; in lattice order, with the number of rows.
struct LatticeSites {
  std::vector<std::size_t> sites;
  std::size_t rows = 0;
};
LatticeSites vacant_lattice_sites(std::size_t N, std::size_t per_row, std::mt19937_64& rng) {
  LatticeSites out;
  out.rows = (N + per_row - 1) / per_row;
  if (out.rows * per_row - N < per_row / 4) ++out.rows;
  auto& sites = out.sites;
  sites.resize(out.rows * per_row);
  for (std::size_t i = 0; i < sites.size(); ++i) sites[i] = i;
  std::shuffle(sites.begin(), sites.end(), rng);
  sites.resize(N);
  std::sort(sites.begin(), sites.end());
  return out;
}

// A slab's start (system.dimension = 3), as the strip's in one more direction: spheres on a
// jittered simple cubic lattice with random vacancies, between walls that are square lattices
// of touching unit spheres (the rough walls' 3D form).
StartingPacking starting_slab(const Case& c) {
  const auto& s = c.system;
  const double L = s.width_d, D = s.depth_d;
  std::mt19937_64 rng(static_cast<std::uint64_t>(s.seed));
  const auto [radii, volume, n_wx] = start_radii(c, rng);
  const auto n_wy = static_cast<std::size_t>(std::llround(D));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 0.05);
  const auto N = radii.size();
  const double dmax = 1.0 + s.polydispersity;
  const double a = std::max(dmax * 1.02, std::cbrt(volume / c.preparation.initial_volume_fraction / static_cast<double>(N)));
  const auto ncx = static_cast<std::size_t>(std::floor(L / a)), ncy = static_cast<std::size_t>(std::floor(D / a));
  if (ncx == 0 || ncy == 0)
    throw InputError({{c.source, "system.depth_d", std::to_string(D), "leaves no room for a column of spheres"}});
  const double ax = L / static_cast<double>(ncx), ay = D / static_cast<double>(ncy);
  const std::size_t layer = ncx * ncy;
  const auto [sites, nlayers] = vacant_lattice_sites(N, layer, rng);
  Packing p;
  p.width = L;
  p.depth = D;
  p.seed = s.seed;
  p.z_bot = 0.0;
  const double z0 = 0.5 + 0.5 * dmax + 0.02;
  p.z_top = z0 + static_cast<double>(nlayers - 1) * a + 0.5 * dmax + 0.52;
  auto add = [&](double x, double y, double z, double r, Species sp, double vx, double vy, double vz) {
    p.x.push_back(x), p.y.push_back(y), p.z.push_back(z);
    p.vx.push_back(vx), p.vy.push_back(vy), p.vz.push_back(vz);
    p.w.push_back(0), p.wx.push_back(0), p.wz.push_back(0);
    p.radius.push_back(r);
    p.species.push_back(sp);
  };
  for (std::size_t j = 0; j < n_wy; ++j)
    for (std::size_t i = 0; i < n_wx; ++i)
      for (auto [zw, sp] : {std::pair{p.z_bot, kBottomWall}, std::pair{p.z_top, kTopWall}})
        add(static_cast<double>(i) + 0.5, static_cast<double>(j) + 0.5, zw, 0.5, sp, 0, 0, 0);
  const double jit = 0.45 * (std::min({ax, ay, a}) - dmax);
  for (std::size_t k = 0; k < N; ++k) {
    const std::size_t lz = sites[k] / layer, in = sites[k] % layer, row = in / ncx, col = in % ncx;
    const double x = (static_cast<double>(col) + 0.5) * ax + jit * (2 * uni(rng) - 1);
    const double y = (static_cast<double>(row) + 0.5) * ay + jit * (2 * uni(rng) - 1);
    const double z = z0 + static_cast<double>(lz) * a + jit * (2 * uni(rng) - 1);
    const double vx = gauss(rng), vy = gauss(rng), vz = gauss(rng);
    add(x, y, z, radii[k], kMobile, vx, vy, vz);
  }
  const double gap_target = volume / (L * D * s.volume_fraction);
  const double z_target = p.z_bot + 1.0 + gap_target;
  if (z_target > p.z_top)
    throw InputError({{c.source, "preparation.initial_volume_fraction", std::to_string(c.preparation.initial_volume_fraction),
                       "must be below system.volume_fraction"}});
  return {std::move(p), z_target};
}

StartingPacking starting_packing(const Case& c) {
  if (c.system.dimension == 3) return starting_slab(c);
  const auto& s = c.system;
  const double L = s.width_d;
  std::mt19937_64 rng(static_cast<std::uint64_t>(s.seed));
  const auto [radii, area, n_wall] = start_radii(c, rng);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 0.05);
  const auto N = radii.size();
  const double dmax = 1.0 + s.polydispersity;
  const double a = std::max(dmax * 1.02, std::sqrt(L * (area / (L * c.preparation.initial_volume_fraction)) / static_cast<double>(N)));
  const auto ncols = static_cast<std::size_t>(std::floor(L / a));
  const double ax = L / static_cast<double>(ncols);
  const auto [sites, nrows] = vacant_lattice_sites(N, ncols, rng);
  Packing p;
  p.width = L;
  p.seed = s.seed;
  p.z_bot = 0.0;
  const double z0 = 0.5 + 0.5 * dmax + 0.02;
  p.z_top = z0 + static_cast<double>(nrows - 1) * a + 0.5 * dmax + 0.52;
  for (std::size_t i = 0; i < n_wall; ++i) {
    for (auto [zw, sp] : {std::pair{p.z_bot, kBottomWall}, std::pair{p.z_top, kTopWall}}) {
      p.x.push_back(static_cast<double>(i) + 0.5);
      p.z.push_back(zw);
      p.vx.push_back(0);
      p.vz.push_back(0);
      p.w.push_back(0);
      p.radius.push_back(0.5);
      p.species.push_back(sp);
    }
  }
  const double jit = 0.45 * (std::min(ax, a) - dmax);
  for (std::size_t k = 0; k < N; ++k) {
    const std::size_t row = sites[k] / ncols, col = sites[k] % ncols;
    p.x.push_back((static_cast<double>(col) + 0.5) * ax + jit * (2 * uni(rng) - 1));
    p.z.push_back(z0 + static_cast<double>(row) * a + jit * (2 * uni(rng) - 1));
    p.vx.push_back(gauss(rng));
    p.vz.push_back(gauss(rng));
    p.w.push_back(0);
    p.radius.push_back(radii[k]);
    p.species.push_back(kMobile);
  }
  const double gap_target = area / (L * s.volume_fraction);
  const double z_target = p.z_bot + 1.0 + gap_target;
  if (z_target > p.z_top)
    throw InputError({{c.source, "preparation.initial_volume_fraction", std::to_string(c.preparation.initial_volume_fraction),
                       "must be below system.volume_fraction"}});
  return {std::move(p), z_target};
}

Packing prepare_packing(const Case& case_in, int threads, const Progress& progress, const PrepareOptions& options) {
  const Case c = packing_case(case_in);
  if (c.preparation.engine == DemEngine::lammps) return prepare_packing_lammps(c, progress, options);
  const auto& s = c.system;
  const double L = s.width_d;
  const auto N = static_cast<std::size_t>(s.particles);
  auto [p, z_target] = starting_packing(c);
  const auto settings = dem_settings(c, p);
  Engine e(p, settings.params, threads);
  WallMotion m;
  m.top_speed = c.preparation.compression_speed_d;
  m.top_stop = z_target;
  e.set_wall_motion(m);
  const double t_compress = (p.z_top - z_target) / m.top_speed;
  const double dt = settings.params.dt;
  const auto compress_steps = static_cast<std::int64_t>(std::ceil(t_compress / dt)) + 1;
  const std::int64_t chunk = 1000;
  // The relaxation's own step (preparation.relax_steps_per_collision): its chunks span the
  // time of the compression's, so the kinetic energy is checked at the same times.
  const bool own_relax_step = c.preparation.relax_steps_per_collision > 0;
  DemSettings relax_settings = settings;
  if (own_relax_step) {
    Case rc = c;
    rc.dem.dt = 0;
    rc.dem.steps_per_collision = c.preparation.relax_steps_per_collision;
    relax_settings = dem_settings(rc, p);
  }
  const double relax_dt = relax_settings.params.dt;
  const std::int64_t relax_chunk = std::max<std::int64_t>(1, std::llround(static_cast<double>(chunk) * dt / relax_dt));
  const auto relax_max = static_cast<std::int64_t>(c.preparation.max_relax_time / relax_dt);
  // Checkpoints (PrepareOptions): the engine's state at the end of a chunk (whose last step
  // writes the full state), by particle id, with the packing case's text. The chunks restart
  // where they stopped, so a continued preparation takes the same steps.
  const std::string case_text = to_toml(c);
  const auto& ck_file = options.checkpoint;
  std::int64_t last_ck = 0;
  if (!ck_file.empty()) {
    if (options.resume && std::filesystem::exists(ck_file)) {
      const Checkpoint ck = read_checkpoint(ck_file);
      if (!same_case(ck.case_text, case_text))
        throw InputError({{ck_file.string(), "", "", "was written for a different packing case; remove it or prepare without --resume"}});
      if (ck.windows != 0)
        throw InputError({{ck_file.string(), "", "", "is a driven run's checkpoint (it holds field windows), not a preparation's"}});
      if (ck.st.x.size() != p.size())
        throw InputError({{ck_file.string(), "", "", "holds " + std::to_string(ck.st.x.size()) + " particles, this preparation " +
                                                         std::to_string(p.size())}});
      e.restore(ck.time, ck.step, ck.st);
      last_ck = ck.step;
    } else {
      std::error_code ec;
      std::filesystem::remove(ck_file, ec);
    }
  }
  Engine* active = &e;  // the engine of the phase under way (the relaxation may have its own)
  auto save = [&] {
    if (ck_file.empty()) return;
    write_checkpoint(ck_file, Checkpoint{case_text, active->steps(), active->time(), 0, 0, active->state()});
    last_ck = active->steps();
  };
  auto stop = [&](const char* phase) {
    save();
    throw RunError(std::string("preparation interrupted during ") + phase +
                   (ck_file.empty() ? std::string()
                                    : " at step " + std::to_string(active->steps()) + "; its state is in " + ck_file.string() +
                                          ": continue with --resume"));
  };
  auto periodic = [&] {
    if (!ck_file.empty() && options.checkpoint_every > 0 && active->steps() - last_ck >= options.checkpoint_every) save();
  };
  for (std::int64_t st = std::min(e.steps(), compress_steps); st < compress_steps; st += chunk) {
    e.run(std::min(chunk, compress_steps - st));
    periodic();
    if (progress && !progress(0.5 * static_cast<double>(st) / static_cast<double>(compress_steps))) stop("compression");
  }
  // Relaxation, walls fixed at the target, until the translational kinetic energy per disk is
  // below the threshold: a rattler spinning in its cage touches nothing and keeps its spin
  // forever (no rolling resistance in this model), so rotation is left out of the criterion.
  // relaxation = dynamics: free chunks until one ends below it (none if the compression did).
  // relaxation = fire: a chunk that starts above it is a FIRE chunk (fire_chunk), one that
  // starts below it is free, and the relaxation ends with a free chunk that ends below it, so
  // the packing meets the same criterion after free dynamics. The kind of a chunk is a function
  // of the state at its start, and nothing is checkpointed after the last chunk, so a continued
  // relaxation takes the same steps.
  // Progress: the larger of the time used and the kinetic energy's way down to the threshold on
  // a log scale (the time fraction alone stood near 5 % of max_relax_time until the end), never
  // going back when the kinetic energy rises again.
  // (A continued relaxation's progress counts its kinetic energy's way from where it resumed.)
  // With its own step the relaxation runs in an engine of that step, from the compression's
  // last full state (a checkpoint's, if continued; both engines' steps count on from it).
  std::optional<Engine> relax_engine;
  if (own_relax_step) {
    relax_engine.emplace(p, relax_settings.params, threads);
    relax_engine->set_wall_motion(m);
    relax_engine->restore(e.time(), e.steps(), e.state());
  }
  Engine& r = relax_engine ? *relax_engine : e;
  active = &r;
  std::int64_t relaxed = r.steps() - compress_steps;
  double ke = r.translational_kinetic_energy() / static_cast<double>(N);
  const double ke_start = ke, thr = c.preparation.relax_ke;
  const bool fire = c.preparation.relaxation == Relaxation::fire;
  double shown = 0;
  bool last_fire = false;  // the last chunk was FIRE's: the criterion is not met after one
  if (fire || ke > thr) {
    while (relaxed < relax_max) {
      const bool fire_now = fire && ke > thr;
      last_fire = fire_now;
      if (fire_now)
        fire_chunk(r, relax_chunk);
      else
        r.run(relax_chunk);
      relaxed += relax_chunk;
      ke = r.translational_kinetic_energy() / static_cast<double>(N);
      if (!fire_now && ke <= thr) break;
      periodic();
      const double by_time = static_cast<double>(relaxed) / static_cast<double>(relax_max);
      const double by_ke = ke_start > thr && ke > 0 ? std::log(ke_start / ke) / std::log(ke_start / thr) : 0.0;
      shown = std::max(shown, std::clamp(std::max(by_time, by_ke), 0.0, 0.999));
      if (progress && !progress(0.5 + 0.5 * shown)) stop("relaxation");
    }
  }
  if (ke > c.preparation.relax_ke || last_fire)
    throw RunError("relaxation did not reach preparation.relax_ke = " + std::to_string(c.preparation.relax_ke) +
                   " (translational kinetic energy per disk " + std::to_string(ke) + " after " +
                   std::to_string(c.preparation.max_relax_time) + " tau" +
                   (last_fire ? ", at the end of a FIRE chunk: no free chunk has ended below it" : "") +
                   "); raise preparation.max_relax_time");
  Packing out = r.packing();
  out.seed = s.seed;
  out.z_top = z_target;
  out.volume_fraction = out.packing_fraction();
  out.pressure = r.top_wall_force() / L;
  out.mean_contacts = r.mean_contacts();
  out.kinetic_per_disk = ke;
  out.compression_steps = compress_steps;
  out.relaxation_steps = relaxed;
  out.preparation_dt = dt;
  if (own_relax_step) out.relaxation_dt = relax_dt;
  if (!ck_file.empty()) {
    std::error_code ec;
    std::filesystem::remove(ck_file, ec);
  }
  return out;
}

}  // namespace granwave::dem
