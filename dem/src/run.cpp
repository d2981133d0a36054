// The driven DEM run and the settings it derives from a case (see run.hpp).
#include "granwave/dem/run.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/units.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/measure.hpp"

namespace granwave::dem {

DemSettings dem_settings(const Case& c, const Packing& p) {
  const auto& k = c.contact;
  const auto mode = k.damping == NormalDamping::clipped ? DampingMode::clipped : DampingMode::textbook;
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  DemSettings s;
  s.omega = u.omega_dem(c.drive.frequency_hz);
  s.period = 2 * M_PI / s.omega;
  s.k = c.drive.wavelength_d > 0 ? 2 * M_PI / c.drive.wavelength_d : 0.0;
  s.amplitude = c.drive.amplitude_d;
  // The stiffest contacts: the lightest pair and the lightest disk on a wall.
  double rmin = 0.5;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.species[i] == kMobile) rmin = std::min(rmin, p.radius[i]);
  if (p.size() == 0) rmin = 0.5 * (1 - c.system.polydispersity);
  const double mmin = 4 * rmin * rmin;
  auto t_col = [&](double e, double mbar) {
    const double z = damping_ratio(e, DampingMode::textbook);
    return collision_outcome(z, DampingMode::textbook).duration / std::sqrt(k.kn / mbar);
  };
  s.t_col_pair = t_col(k.en, 0.5 * mmin);
  s.t_col_wall = t_col(k.wall_en, mmin);
  const double t_min = std::min(s.t_col_pair, s.t_col_wall);
  const auto W = c.sampling.windows_per_period;
  const auto si = c.dem.sample_interval;
  double dt = c.dem.dt;
  if (dt > 0) {
    if (dt > t_min / 10)
      throw InputError({{c.source, "dem.dt", std::to_string(dt),
                         "must be <= t_col / 10 = " + std::to_string(t_min / 10) +
                             " tau for a stable, resolved contact (0 picks t_col / " +
                             std::to_string(c.dem.steps_per_collision) + ")"}});
    s.steps_per_window = std::max<std::int64_t>(si, static_cast<std::int64_t>(std::llround(s.period / (dt * static_cast<double>(W)) / static_cast<double>(si))) * si);
  } else {
    const double target = t_min / c.dem.steps_per_collision;
    s.steps_per_window = static_cast<std::int64_t>(std::ceil(s.period / (target * static_cast<double>(W)) / static_cast<double>(si))) * si;
  }
  s.steps_per_period = s.steps_per_window * W;
  dt = s.period / static_cast<double>(s.steps_per_period);  // windows hold whole steps
  s.params = engine_params(k.kn, k.en, k.mu, k.gt_over_gn, k.wall_en, k.wall_mu, k.wall_gt_over_gn, mode, dt,
                           c.dem.skin_d, c.dem.max_overlap_d);
  s.gamma_n_pair = 2 * s.params.disk.zeta * std::sqrt(k.kn / 0.5);
  s.gamma_n_wall = 2 * s.params.wall.zeta * std::sqrt(k.kn / 1.0);
  s.e_pair = discrete_collision_outcome(s.params.disk.zeta, mode, std::sqrt(k.kn / 0.5) * dt).restitution;
  s.e_wall = discrete_collision_outcome(s.params.wall.zeta, mode, std::sqrt(k.kn) * dt).restitution;
  s.e_pair_exact = collision_outcome(s.params.disk.zeta, mode).restitution;
  s.e_wall_exact = collision_outcome(s.params.wall.zeta, mode).restitution;
  return s;
}

DemRunSummary run_dem(const Case& c, const Packing& packing, const std::filesystem::path& out,
                      const DemRunOptions& opt, const Progress& progress) {
  using clock = std::chrono::steady_clock;
  const auto settings = dem_settings(c, packing);
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  if (std::abs(packing.width - c.system.width_d) > 1e-9)
    throw InputError({{c.source, "system.width_d", std::to_string(c.system.width_d),
                       "must equal the packing's width " + std::to_string(packing.width) + " d"}});
  if (settings.amplitude >= packing.gap())
    throw InputError({{c.source, "drive.amplitude_d", std::to_string(settings.amplitude),
                       "must be below the packing's free gap " + std::to_string(packing.gap()) + " d"}});
  std::filesystem::create_directories(out);
  write_resolved_case(c, out);
  Engine e(packing, settings.params, opt.threads);
  WallMotion m;
  m.amplitude = settings.amplitude;
  m.omega = settings.omega;
  m.k = settings.k;
  e.set_wall_motion(m);

  const std::size_t nx = static_cast<std::size_t>(c.sampling.nx), nz = static_cast<std::size_t>(c.sampling.nz);
  const double z_lo = packing.z_bot + 0.5, z_hi = packing.z_top - 0.5;
  FieldSampler sampler(nx, nz, packing.width, z_lo, z_hi);
  const auto d = derive(c);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j)
    lay.z.push_back(u.length_d_to_model((static_cast<double>(j) + 0.5) * (z_hi - z_lo) / static_cast<double>(nz)));
  lay.fields = FieldSampler::specs();
  const double tm = u.model_time_per_tau();
  const std::int64_t W = c.sampling.windows_per_period;
  const std::int64_t total_steps = opt.steps >= 0 ? opt.steps : c.drive.periods * settings.steps_per_period;
  const std::int64_t windows = total_steps / settings.steps_per_window;
  lay.attributes = {{"title", std::string("granwave DEM coarse-grained fields")},
                    {"origin", std::string("dem")},
                    {"granwave_version", version_string()},
                    {"omega", d.omega},
                    {"k", d.k},
                    {"mode", d.mode},
                    {"windows_per_period", W},
                    {"window_length", settings.period / static_cast<double>(W) * tm},
                    {"periods", windows / W},
                    {"discard_periods", std::min<std::int64_t>(c.drive.discard_periods, std::max<std::int64_t>(0, windows / W - 1))},
                    {"blocks", c.sampling.blocks},
                    {"width_d", c.system.width_d},
                    {"diameter_mm", c.system.diameter_mm},
                    {"reference_frequency_hz", c.drive.reference_frequency_hz},
                    {"kn", c.contact.kn},
                    {"height", u.length_d_to_model(packing.gap())},
                    {"dt_tau", settings.params.dt},
                    {"omega_tau", settings.omega},
                    {"time_unit_tau", 1.0 / tm},
                    {"temperature_sign", std::string("T = <e^2> - <e>^2 (the variance; the letter prints its negative)")},
                    {"case", to_toml(c)}};
  FieldsWriter writer(out / "fields.nc", lay);
  const std::int64_t snap_step = c.dem.snapshot_period >= 0
                                     ? static_cast<std::int64_t>(std::llround(c.dem.snapshot_period * static_cast<double>(settings.steps_per_period)))
                                     : -1;
  const std::int64_t snap_every = c.dem.snapshot_every_periods * settings.steps_per_period;
  const auto t0 = clock::now();
  std::vector<std::vector<double>> frames;
  std::vector<const double*> ptrs(frames.size());
  std::int64_t written = 0;
  for (std::int64_t s = 1; s <= total_steps; ++s) {
    e.step();
    if (s % c.dem.sample_interval == 0) sampler.sample(e);
    const bool snapshot = (snap_step >= 0 && s == std::max<std::int64_t>(1, snap_step)) ||
                          (snap_every > 0 && snap_step >= 0 && s > snap_step && (s - snap_step) % snap_every == 0);
    if (snapshot) {
      if (s % c.dem.sample_interval != 0) sampler.sample(e);
      write_snapshot_vtk((out / ("snapshot_" + std::to_string(s) + ".vtk")).string(), e, sampler);
    }
    if (s % settings.steps_per_window == 0) {
      sampler.finish_window(frames);
      ptrs.clear();
      for (const auto& f : frames) ptrs.push_back(f.data());
      const double w0 = static_cast<double>(written) * settings.period / static_cast<double>(W);
      writer.append(w0 * tm, (w0 + settings.period / static_cast<double>(W)) * tm, ptrs);
      ++written;
      if (progress && !progress(static_cast<double>(s) / static_cast<double>(total_steps)))
        throw RunError("interrupted at step " + std::to_string(s) + " (t = " + std::to_string(e.time()) + " tau)");
    }
  }
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  writer.close();
  DemRunSummary sum;
  sum.particles = e.n_mobile;
  sum.steps = total_steps;
  sum.windows = written;
  sum.wall_seconds = wall;
  sum.particle_steps_per_second = wall > 0 ? static_cast<double>(e.n_mobile) * static_cast<double>(total_steps) / wall : 0;
  sum.settings = settings;
  sum.profile = e.profile;
  nlohmann::json j{{"particles", sum.particles}, {"steps", sum.steps}, {"windows", sum.windows},
                   {"wall_seconds", wall}, {"particle_steps_per_second", sum.particle_steps_per_second},
                   {"threads", opt.threads}, {"dt", settings.params.dt}, {"period_tau", settings.period},
                   {"steps_per_period", settings.steps_per_period}, {"omega_tau", settings.omega},
                   {"gamma_n_pair", settings.gamma_n_pair}, {"gamma_n_wall", settings.gamma_n_wall},
                   {"t_col_pair", settings.t_col_pair}, {"t_col_wall", settings.t_col_wall},
                   {"restitution_pair_at_dt", settings.e_pair}, {"restitution_wall_at_dt", settings.e_wall},
                   {"restitution_pair_continuous", settings.e_pair_exact}, {"restitution_wall_continuous", settings.e_wall_exact},
                   {"damping", std::string(to_string(c.contact.damping))},
                   {"neighbour_rebuilds", e.profile.rebuilds}, {"force_seconds", e.profile.force_s},
                   {"integrate_seconds", e.profile.integrate_s}, {"neighbour_seconds", e.profile.neighbour_s},
                   {"version", version_string()}};
  write_file_atomic(out / "dem.json", j.dump(2) + "\n");
  return sum;
}

}  // namespace granwave::dem
