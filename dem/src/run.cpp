// The driven DEM run and the settings it derives from a case (see run.hpp).
#include "granwave/dem/run.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/checksum.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/core/memory.hpp"
#include "granwave/core/units.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/dump.hpp"
#include "granwave/dem/measure.hpp"
#include "granwave/dem/packing_io.hpp"
#include "checkpoint.hpp"
#include "run_internal.hpp"

#include <fstream>
#include <optional>

namespace granwave::dem {

DemSettings dem_settings(const Case& c, const Packing& p) {
  const auto& k = c.contact;
  const auto mode = k.damping;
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
  const double mmin = particle_mass(c.system.dimension, rmin);
  auto t_col = [&](double e, double mbar) {
    const double z = damping_ratio(e, DampingMode::textbook);
    return collision_outcome(z, DampingMode::textbook).duration / std::sqrt(k.kn / mbar);
  };
  s.t_col_pair = t_col(k.en, 0.5 * mmin);
  s.t_col_wall = t_col(k.wall_en, mmin);
  const double t_min = std::min(s.t_col_pair, s.t_col_wall);
  const auto W = c.sampling.windows_per_period;
  const auto si = fitted_sample_interval(c);
  double dt = c.dem.dt;
  if (dt > 0) {
    if (dt > t_min / 10)
      throw InputError({{c.source, "dem.dt", std::to_string(dt),
                         "must be <= t_col / 10 = " + std::to_string(t_min / 10) +
                             " tau for a stable, resolved contact (0 picks t_col / dem.steps_per_collision)"}});
    s.steps_per_window = std::max<std::int64_t>(si, static_cast<std::int64_t>(std::llround(s.period / (dt * static_cast<double>(W)) / static_cast<double>(si))) * si);
  } else {
    const double target = t_min / driven_steps_per_collision(c);
    s.steps_per_window = static_cast<std::int64_t>(std::ceil(s.period / (target * static_cast<double>(W)) / static_cast<double>(si))) * si;
  }
  s.steps_per_period = s.steps_per_window * W;
  s.sample_interval = sample_interval_for(c, s.steps_per_window);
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

void check_dem_run(const Case& c, const Packing& packing, const DemSettings& settings) {
  if (packing.dimension() != c.system.dimension)
    throw InputError({{c.source, "system.dimension", std::to_string(c.system.dimension),
                       "must be the packing's, " + std::to_string(packing.dimension()) +
                           (packing.is_slab() ? " (a slab of spheres)" : " (a strip of disks)")}});
  if (packing.is_slab() && c.dem.engine != DemEngine::lammps)  // (--engine granwave on a slab's case)
    throw InputError({{c.source, "dem.engine", std::string(to_string(c.dem.engine)),
                       "must be \"lammps\" with system.dimension = 3 (granwave's own engine is 2D)"}});
  if (packing.is_slab() && std::abs(packing.depth - c.system.depth_d) > 1e-9)
    throw InputError({{c.source, "system.depth_d", std::to_string(c.system.depth_d),
                       "must equal the packing's depth " + std::to_string(packing.depth) + " d"}});
  if (std::abs(packing.width - c.system.width_d) > 1e-9)
    throw InputError({{c.source, "system.width_d", std::to_string(c.system.width_d),
                       "must equal the packing's width " + std::to_string(packing.width) + " d"}});
  if (settings.amplitude >= packing.gap())
    throw InputError({{c.source, "drive.amplitude_d", std::to_string(settings.amplitude),
                       "must be below the packing's free gap " + std::to_string(packing.gap()) + " d"}});
}

std::int64_t dem_total_steps(const Case& c, const DemSettings& settings, const DemRunOptions& opt) {
  const std::int64_t total_steps = opt.steps >= 0 ? opt.steps : c.drive.periods * settings.steps_per_period;
  if (total_steps / settings.steps_per_window < 1)
    throw InputError({{"command line", "--steps", std::to_string(total_steps),
                       "must be at least one sampling window, " + std::to_string(settings.steps_per_window) +
                           " steps (a period of " + std::to_string(settings.steps_per_period) + " steps over " +
                           std::to_string(c.sampling.windows_per_period) + " windows)"}});
  return total_steps;
}

FieldsLayout dem_fields_layout(const Case& c, const Packing& packing, const DemSettings& settings, std::int64_t windows) {
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  const std::size_t nx = static_cast<std::size_t>(c.sampling.nx), nz = static_cast<std::size_t>(c.sampling.nz);
  const double z_lo = packing.z_bot + 0.5, z_hi = packing.z_top - 0.5;
  const auto d = derive(c);
  FieldsLayout lay;
  for (std::size_t i = 0; i < nx; ++i) lay.x.push_back((static_cast<double>(i) + 0.5) / static_cast<double>(nx));
  for (std::size_t j = 0; j < nz; ++j)
    lay.z.push_back(u.length_d_to_model((static_cast<double>(j) + 0.5) * (z_hi - z_lo) / static_cast<double>(nz)));
  lay.fields = FieldSampler::specs();
  if (packing.is_slab())  // cells are columns through the slab's depth: its stress is per volume
    for (auto& f : lay.fields)
      if (f.name[0] == 's') f.units = "m g / d^2", f.long_name += ", per volume of the cell's column through the depth";
  const double tm = u.model_time_per_tau();
  // A window's samples are the states after steps wS + si, wS + 2 si, ..., wS + S: their mean
  // time is the window's centre plus half a sampling interval, and the time coordinate says so
  // (as the window's centre it put every profile's phase ahead by omega si dt / 2: 0.006 rad at
  // the letter's 30 Hz, 0.05 at si = 32).
  lay.time_offset = 0.5 * static_cast<double>(settings.sample_interval) * settings.params.dt * tm;
  const std::int64_t W = c.sampling.windows_per_period;
  lay.attributes = {{"title", std::string("granwave DEM coarse-grained fields")},
                    {"origin", std::string("dem")},
                    {"engine", std::string(to_string(c.dem.engine))},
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
  if (packing.is_slab()) {  // (a strip's files stay as they were)
    lay.attributes["dimension"] = std::int64_t{3};
    lay.attributes["depth_d"] = packing.depth;
  }
  return lay;
}

DemRunSummary run_dem(const Case& c, const Packing& packing, const std::filesystem::path& out,
                      const DemRunOptions& opt, const Progress& progress) {
  if (c.dem.engine == DemEngine::lammps) return run_dem_lammps(c, packing, out, opt, progress);
  using clock = std::chrono::steady_clock;
  const auto settings = dem_settings(c, packing);
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  check_dem_run(c, packing, settings);
  std::filesystem::create_directories(out);
  write_resolved_case(c, out);
  // (held so that its memory, nearly all of the run's, goes before fields.nc is written)
  auto engine = std::make_unique<Engine>(packing, settings.params, opt.threads);
  Engine& e = *engine;
  WallMotion m;
  m.amplitude = settings.amplitude;
  m.omega = settings.omega;
  m.k = settings.k;
  e.set_wall_motion(m);

  const std::size_t nx = static_cast<std::size_t>(c.sampling.nx), nz = static_cast<std::size_t>(c.sampling.nz);
  FieldSampler sampler(nx, nz, packing.width, packing.z_bot + 0.5, packing.z_top - 0.5);
  const double tm = u.model_time_per_tau();
  const std::int64_t W = c.sampling.windows_per_period;
  const std::int64_t total_steps = dem_total_steps(c, settings, opt);
  const FieldsLayout lay = dem_fields_layout(c, packing, settings, total_steps / settings.steps_per_window);
  const std::int64_t snap_step = c.dem.snapshot_period >= 0
                                     ? static_cast<std::int64_t>(std::llround(c.dem.snapshot_period * static_cast<double>(settings.steps_per_period)))
                                     : -1;
  const std::int64_t snap_every = c.dem.snapshot_every_periods * settings.steps_per_period;
  const std::int64_t ckpt_every = c.dem.checkpoint_periods * settings.steps_per_period;
  const std::size_t frame_values = FieldSampler::specs().size() * nx * nz;
  const std::string case_text = to_toml(c);
  const auto frames_file = out / "frames.bin", ckpt_file = out / "checkpoint.bin";

  std::int64_t start_step = 0, written = 0;
  std::uint32_t frames_crc = 0;  // of the records in frames.bin so far (the checkpoint keeps it)
  const std::size_t record_bytes = (2 + frame_values) * sizeof(double);
  if (opt.resume) {
    const auto ck = read_checkpoint(ckpt_file);
    if (!same_case(ck.case_text, case_text))
      throw InputError({{ckpt_file.string(), "", "", "was written for a different case; resume with the same case file"}});
    if (ck.st.x.size() != e.size()) throw InputError({{ckpt_file.string(), "", "", "was written for a different packing"}});
    if (ck.step > total_steps || ck.step % settings.steps_per_window != 0 || ck.windows != ck.step / settings.steps_per_window)
      throw InputError({{ckpt_file.string(), "step", std::to_string(ck.step),
                         "must be a whole number of windows of " + std::to_string(settings.steps_per_window) +
                             " steps, at most the run's " + std::to_string(total_steps) + ", with windows = " +
                             std::to_string(ck.windows) + " of them; run without --resume"}});
    // frames.bin must hold the checkpoint's windows, as they were written.
    std::error_code ec;
    const auto size = std::filesystem::file_size(frames_file, ec);
    const auto need = static_cast<std::uintmax_t>(ck.windows) * record_bytes;
    if (ec || size < need)
      throw InputError({{frames_file.string(), "", "", "holds " + (ec ? std::string("nothing") : std::to_string(size / record_bytes) + " windows") +
                                                         ", the checkpoint " + std::to_string(ck.windows) + "; run without --resume"}});
    {
      std::ifstream fin(frames_file, std::ios::binary);
      std::vector<char> rec(record_bytes);
      for (std::int64_t wi = 0; wi < ck.windows && fin; ++wi) {
        fin.read(rec.data(), static_cast<std::streamsize>(record_bytes));
        frames_crc = crc32(rec.data(), record_bytes, frames_crc);
      }
      if (!fin || frames_crc != ck.frames_crc)
        throw InputError({{frames_file.string(), "", "", "does not match the checkpoint's CRC-32 of its windows: corrupt; run without --resume"}});
    }
    e.restore(ck.time, ck.step, ck.st);
    start_step = ck.step;
    written = ck.windows;
    std::filesystem::resize_file(frames_file, need);
  } else {
    write_packing(out / "packing.gwp", packing);
    std::ofstream(frames_file, std::ios::binary | std::ios::trunc);
    std::error_code ec;
    std::filesystem::remove(ckpt_file, ec);
  }
  std::ofstream frames_out(frames_file, std::ios::binary | std::ios::app);
  // The particle dump, in segments that end at checkpoints: a resumed run removes the segments
  // after its checkpoint (frames written before an interruption) and writes them again.
  const std::int64_t dump_every = c.dem.dump_interval;
  const auto dump_dir = out / "dump";
  std::optional<DumpWriter> dump;
  if (dump_every > 0) {
    if (opt.resume)
      remove_dumps_after(dump_dir, start_step);
    else
      std::filesystem::remove_all(dump_dir);
    dump.emplace(dump_dir, start_step);
    // The start at rest too: its wall rows give a coarse-graining of the dump the run's cells.
    if (!opt.resume) dump->write(e, 0);
  } else if (!opt.resume) {
    std::error_code ec;
    std::filesystem::remove_all(dump_dir, ec);  // (an earlier run's)
  }
  auto checkpoint = [&]() {
    frames_out.flush();
    if (dump) {
      dump->close();
      dump.emplace(dump_dir, e.steps());
    }
    Checkpoint ck{case_text, e.steps(), e.time(), written, frames_crc, e.state()};
    write_checkpoint(ckpt_file, ck);
  };

  const auto t0 = clock::now();
  std::vector<std::vector<double>> frames;
  for (std::int64_t s = start_step + 1; s <= total_steps; ++s) {
    const bool sample = s % settings.sample_interval == 0;
    const bool snapshot = (snap_step >= 0 && s == std::max<std::int64_t>(1, snap_step)) ||
                          (snap_every > 0 && snap_step >= 0 && s > snap_step && (s - snap_step) % snap_every == 0);
    const bool window_end = s % settings.steps_per_window == 0;  // a checkpoint may follow
    // The full-step velocities and forces only where something reads them (a snapshot, a
    // checkpoint, the final state); on sampling steps the contact sums and kinetic energies,
    // within the force evaluation.
    const bool dump_step = dump_every > 0 && s % dump_every == 0;
    const bool state = snapshot || dump_step || window_end || s == total_steps;
    e.step(sample ? (state ? Engine::Output::contacts : Engine::Output::sample)
                  : (state ? Engine::Output::state : Engine::Output::dynamics));
    if (sample) sampler.sample(e);
    if (snapshot) {
      write_snapshot_vtp((out / ("snapshot_" + std::to_string(s) + ".vtp")).string(), e);
      write_snapshot_collection(out, settings.params.dt);
    }
    if (dump_step) dump->write(e, s);
    if (window_end) {
      sampler.finish_window(frames);
      const double w0 = static_cast<double>(written) * settings.period / static_cast<double>(W);
      const double bounds[2] = {w0 * tm, (w0 + settings.period / static_cast<double>(W)) * tm};
      frames_out.write(reinterpret_cast<const char*>(bounds), sizeof bounds);
      frames_crc = crc32(bounds, sizeof bounds, frames_crc);
      for (const auto& f : frames) {
        frames_out.write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size() * sizeof(double)));
        frames_crc = crc32(f.data(), f.size() * sizeof(double), frames_crc);
      }
      if (!frames_out.flush())
        throw RunError("write failed for " + frames_file.string() + " at window " + std::to_string(written) +
                       free_space_note(frames_file));
      ++written;
      if (ckpt_every > 0 && s % ckpt_every == 0 && s < total_steps) checkpoint();
      if (progress && !progress(static_cast<double>(s) / static_cast<double>(total_steps))) {
        checkpoint();
        throw RunError("interrupted at step " + std::to_string(s) + " (t = " + std::to_string(e.time()) +
                       " tau); a checkpoint is in " + ckpt_file.string() + ": continue with --resume");
      }
    }
  }
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  frames_out.close();
  if (dump) dump->close();
  // The final state and what the summary needs of the engine; then the engine goes, so that
  // fields.nc (netCDF's and HDF5's buffers) is not written beside it: the stage's peak memory
  // stays the loop's.
  const Packing final_state = e.packing();  // (written with fields.nc, below)
  const std::size_t n_mobile = e.mobile_count(), n_slots = e.size();
  const StepProfile profile = e.profile();
  const auto pair_shares = e.thread_shares(false), disk_shares = e.thread_shares(true);
  engine.reset();
  release_free_memory();
  // The run's results appear together or not at all: final.gwp, then fields.nc committed,
  // then dem.json, each atomically; a failure between them (a full disk) removes those already
  // there, and frames.bin and the checkpoint stay until the last, so the run can be resumed.
  struct Uncommit {
    std::vector<std::filesystem::path> files;
    bool kept = false;
    ~Uncommit() {
      std::error_code ec;
      if (!kept)
        for (const auto& f : files) std::filesystem::remove(f, ec);
    }
  } uncommit;
  {
    // fields.nc from the frames, one window at a time: memory stays one frame.
    FieldsWriter writer(out / "fields.nc", lay);
    std::ifstream in(frames_file, std::ios::binary);
    std::vector<double> rec(2 + frame_values);
    std::vector<const double*> ptrs;
    for (std::int64_t wi = 0; wi < written; ++wi) {
      in.read(reinterpret_cast<char*>(rec.data()), static_cast<std::streamsize>(rec.size() * sizeof(double)));
      if (!in) throw RunError(frames_file.string() + ": truncated at window " + std::to_string(wi));
      ptrs.clear();
      for (std::size_t f = 0; f < FieldSampler::specs().size(); ++f) ptrs.push_back(rec.data() + 2 + f * nx * nz);
      writer.append(rec[0], rec[1], ptrs);
    }
    write_packing(out / "final.gwp", final_state);
    uncommit.files.push_back(out / "final.gwp");
    writer.close();
    uncommit.files.push_back(out / "fields.nc");
  }
  DemRunSummary sum;
  sum.particles = n_mobile;
  sum.steps = total_steps;
  sum.windows = written;
  sum.resumed_at_step = start_step;
  sum.wall_seconds = wall;
  // The rate counts the steps this process ran (a resumed run ran fewer than total_steps).
  sum.particle_steps_per_second = wall > 0 ? static_cast<double>(n_mobile) * static_cast<double>(total_steps - start_step) / wall : 0;
  sum.settings = settings;
  sum.profile = profile;
  nlohmann::json j{{"particles", sum.particles}, {"steps", sum.steps}, {"windows", sum.windows},
                   {"resumed_at_step", sum.resumed_at_step},
                   {"wall_seconds", wall}, {"particle_steps_per_second", sum.particle_steps_per_second},
                   {"threads", opt.threads}, {"dt", settings.params.dt}, {"period_tau", settings.period},
                   {"steps_per_period", settings.steps_per_period}, {"sample_interval", settings.sample_interval}, {"omega_tau", settings.omega},
                   {"gamma_n_pair", settings.gamma_n_pair}, {"gamma_n_wall", settings.gamma_n_wall},
                   {"t_col_pair", settings.t_col_pair}, {"t_col_wall", settings.t_col_wall},
                   {"restitution_pair_at_dt", settings.e_pair}, {"restitution_wall_at_dt", settings.e_wall},
                   {"restitution_pair_continuous", settings.e_pair_exact}, {"restitution_wall_continuous", settings.e_wall_exact},
                   {"damping", std::string(to_string(c.contact.damping))},
                   {"neighbour_rebuilds", profile.rebuilds}, {"pairs_per_particle", static_cast<double>(profile.pairs) / static_cast<double>(n_slots)}, {"force_seconds", profile.force_s},
                   {"contact_events_per_pair_step", profile.pairs ? static_cast<double>(profile.contact_events) / (static_cast<double>(profile.pairs) * static_cast<double>(std::max<std::int64_t>(sum.steps, 1))) : 0.0},
                   {"integrate_seconds", profile.integrate_s}, {"neighbour_seconds", profile.neighbour_s},
                   {"thread_pair_shares", pair_shares}, {"thread_disk_shares", disk_shares},
                   {"version", version_string()}};
  write_file_atomic(out / "dem.json", j.dump(2) + "\n");
  uncommit.kept = true;
  {
    std::error_code ec;
    std::filesystem::remove(frames_file, ec);
    std::filesystem::remove(ckpt_file, ec);
  }
  return sum;
}

}  // namespace granwave::dem
