// The one `granwave` command. Subcommands parse their options, call the libraries, and turn
// errors into exit codes: 0 success, 1 the run failed, 2 bad input (docs/cli.md).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <chrono>
#include <optional>
#include <omp.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "granwave/core/atomic_file.hpp"

#include "granwave/continuum/dispersion.hpp"
#include "granwave/continuum/run.hpp"
#include "granwave/continuum/solver.hpp"
#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/format.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/version.hpp"
#include "granwave/dem/dump.hpp"
#include "granwave/dem/packing_io.hpp"
#include "granwave/dem/run.hpp"
#include "granwave/fit/analyse.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/profile_fit.hpp"
#include "fit_json.hpp"
#include "run_log.hpp"
#include "granwave/core/lock.hpp"
#include "granwave/core/resources.hpp"
#include "fitting.hpp"
#include "pipeline.hpp"
#include "progress.hpp"

namespace gw = granwave;
namespace cont = granwave::continuum;
using nlohmann::json;

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;

// Runs a subcommand and turns its errors into the exit codes of docs/cli.md.
template <class F>
int with_exit_codes(F&& f) {
  try {
    return f();
  } catch (const gw::InputError& e) {
    std::fprintf(stderr, "granwave: bad input:\n%s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granwave: run failed: %s\n", e.what());
    return kExitFailed;
  }
}


int cmd_dispersion(double c, double D, double omega, double k, double width_d, bool as_json) {
  std::vector<gw::Problem> problems;
  auto check = [&](bool ok, const char* opt, double v, const char* rule) {
    if (!ok) problems.push_back({"command line", opt, gw::format_number(v), rule});
  };
  check(std::isfinite(c) && c > 0, "--c", c, "must be a finite number > 0");
  check(std::isfinite(D) && D > 0, "--D", D, "must be a finite number > 0");
  check(std::isfinite(omega) && omega > 0, "--omega", omega, "must be a finite number > 0");
  check(std::isfinite(k) && k >= 0, "--k", k, "must be a finite number >= 0");
  check(std::isfinite(width_d) && width_d > 0, "--width-d", width_d, "must be a finite number > 0");
  if (!problems.empty()) throw gw::InputError(problems);
  const auto d = cont::dispersion(omega, k, c, D);
  const auto q2 = cont::q_squared(omega, k, c, D);
  if (as_json) {
    json j;
    j["c"] = c;
    j["D"] = D;
    j["omega"] = omega;
    j["k"] = k;
    j["q"] = {{"re", d.q.real()}, {"im", d.q.imag()}};
    j["q_squared"] = {{"re", q2.real()}, {"im", q2.imag()}};
    j["regime"] = q2.real() > 0 ? "propagating" : "evanescent";
    auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    j["z_wavelength"] = finite_or_null(d.z_wavelength);
    j["decay_length"] = finite_or_null(d.decay_length);
    j["phase_speed"] = finite_or_null(d.phase_speed);
    j["width_d"] = width_d;
    j["z_wavelength_d"] = finite_or_null(d.z_wavelength * width_d);
    j["decay_length_d"] = finite_or_null(d.decay_length * width_d);
    j["units"] = "model: length L, time 1/omega_p";
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("damped wave equation, c = %.6g, D = %.6g, omega = %.6g, k = %.6g (model units)\n",
                c, D, omega, k);
    std::printf("q^2          = %.10g %+.10gi\n", q2.real(), q2.imag());
    std::printf("q            = %.10g %+.10gi   [1/L]  (%s)\n", d.q.real(), d.q.imag(),
                q2.real() > 0 ? "propagating" : "evanescent");
    std::printf("z-wavelength = %.6g L = %.6g d\n", d.z_wavelength, d.z_wavelength * width_d);
    std::printf("decay length = %.6g L = %.6g d\n", d.decay_length, d.decay_length * width_d);
    std::printf("phase speed  = %.6g L omega_p (along z)\n", d.phase_speed);
  }
  return 0;
}

int cmd_continuum(const std::string& case_file, const std::string& out, const std::string& method,
                  bool as_json) {
  auto c = gw::read_case(case_file);
  if (!method.empty()) {
    if (method == "time")
      c.continuum.method = gw::ContinuumMethod::time;
    else if (method == "frequency")
      c.continuum.method = gw::ContinuumMethod::frequency;
    else
      throw gw::InputError({{"command line", "--method", method, "must be time or frequency"}});
  }
  const bool root = cont::PetscSession::rank() == 0;
  gw::check_memory(c, gw::Stages::continuum, case_file);
  const auto p = cont::problem_from_case(c);
  // One writer per folder; under MPI the ranks write one folder together, so rank 0 locks it.
  std::optional<gw::FileLock> lock;
  if (root) lock = gw::lock_output_folder(out);
  if (root)
    std::fprintf(stderr, "granwave continuum: %s, %s method, grid %lldx%lld, c = %g, D = %g, "
                 "omega = %g, k = %g, height = %g L, top %s\n",
                 case_file.c_str(), std::string(gw::to_string(c.continuum.method)).c_str(),
                 static_cast<long long>(p.nx), static_cast<long long>(p.nz), p.c, p.D, p.omega,
                 p.k, p.height, std::string(gw::to_string(p.top)).c_str());
  gw::app::ProgressLine bar("continuum", "periods", static_cast<double>(c.continuum.periods), root);
  const auto r = cont::run_continuum_case(c, out, [&](double f) { return bar(f); });
  if (root) {
    std::fprintf(stderr, "%s\nwall %.3f s; relative L2 distance from the exact strip mode %.3e\n"
                 "wrote %s, %s, %s\n", r.solution.solver.c_str(), r.solution.wall_seconds,
                 r.error_vs_exact, r.fields_file.c_str(), r.profile_file.c_str(),
                 r.summary_file.c_str());
    if (as_json) {
      json j;
      j["fields"] = r.fields_file.string();
      j["profile"] = r.profile_file.string();
      j["summary"] = r.summary_file.string();
      j["wall_seconds"] = r.solution.wall_seconds;
      j["relative_l2_error_vs_exact"] = r.error_vs_exact;
      j["solver"] = r.solution.solver;
      std::cout << j.dump(2) << "\n";
    }
  }
  return 0;
}

int cmd_analyse(const std::string& fields, const std::string& out, std::int64_t blocks, std::int64_t discard,
                bool as_json) {
  const auto lock = gw::lock_output_folder(out);
  const auto a = granwave::fit::analyse_fields(fields, out, blocks, discard, [] { return !gw::app::g_stop_requested; });
  json j;
  for (const auto& f : a.fields) {
    std::fprintf(stderr, "%-6s drive mode holds %.4f of the power (2k: %.2e, 2 omega: %.2e) -> %s\n",
                 f.field.c_str(), f.mode_power_fraction, f.k2_power_fraction,
                 f.omega2_power_fraction, f.profile_file.c_str());
    if (!f.response.warning.empty()) std::fprintf(stderr, "warning: %s: %s\n", f.field.c_str(), f.response.warning.c_str());
    j["fields"][f.field] = {{"profile", f.profile_file.string()},
                            {"mode_power_fraction", f.mode_power_fraction},
                            {"k2_power_fraction", f.k2_power_fraction},
                            {"omega2_power_fraction", f.omega2_power_fraction}};
  }
  std::fprintf(stderr, "%lld periods analysed after %lld discarded, %lld blocks; wrote %s, %s\n",
               static_cast<long long>(a.periods), static_cast<long long>(a.discard_periods),
               static_cast<long long>(a.blocks), a.spectrum_file.c_str(), a.summary_file.c_str());
  if (as_json) {
    j["spectrum"] = a.spectrum_file.string();
    j["summary"] = a.summary_file.string();
    j["periods"] = a.periods;
    std::cout << j.dump(2) << "\n";
  }
  return 0;
}

namespace gf = granwave::fit;

struct FitArgs {
  std::vector<std::string> files;
  std::string model = "two-wave", out;
  std::vector<double> z_range;
  std::string blocks;  // block profiles for the jackknife; default: the profile's sibling
  bool json = false, d_power = false, no_blocks = false;
  double youngs = 0, poisson = 0, density = 0, kn = 4000;
};

int cmd_fit(const FitArgs& args) {
  std::vector<gw::Problem> problems;
  gf::Model model = gf::Model::two_wave;
  if (args.model == "plane")
    model = gf::Model::plane;
  else if (args.model != "two-wave")
    problems.push_back({"command line", "--model", args.model, "must be plane or two-wave"});
  if (!args.z_range.empty() && (args.z_range.size() != 2 || !(args.z_range[0] < args.z_range[1])))
    problems.push_back({"command line", "--z-range", "", "takes two numbers A < B (in L)"});
  if (args.youngs > 0 && !(args.density > 0 && args.poisson >= 0 && args.poisson < 0.5))
    problems.push_back({"command line", "--density/--poisson", "", "give --density > 0 and 0 <= --poisson < 0.5 with --youngs-modulus"});
  if (!args.blocks.empty() && args.files.size() != 1)
    problems.push_back({"command line", "--blocks", args.blocks, "takes the block profiles of one profile: give one PROFILE"});
  if (!args.blocks.empty() && args.no_blocks)
    problems.push_back({"command line", "--blocks/--no-blocks", "", "give one or the other"});
  if (!problems.empty()) throw gw::InputError(problems);

  std::vector<gw::Profile> profiles;
  std::vector<gf::ProfileData> data;
  gf::Reference ref;
  ref.kn = args.kn;
  for (const auto& file : args.files) {
    profiles.push_back(gw::read_profile_csv(file));
    const auto& p = profiles.back();
    if (p.get("width_d")) ref.width_d = p.number("width_d", file);
    if (p.get("diameter_mm")) ref.diameter_mm = p.number("diameter_mm", file);
    if (p.get("reference_frequency_hz")) ref.reference_frequency_hz = p.number("reference_frequency_hz", file);
    if (p.get("kn")) ref.kn = p.number("kn", file);
    if (p.get("dimension")) ref.dimension = static_cast<int>(p.number("dimension", file));  // (a slab's)
    // Default z-range: leave out the case files' default wall margin next to each wall
    // (docs/physics.md §8).
    data.push_back(args.z_range.empty()
                       ? gw::app::fit_points(p, file, gw::FitOptions{}.wall_margin_d, ref.width_d, model)
                       : gf::select_points(p, file, args.z_range[0], args.z_range[1], model));
  }
  const double c_star = args.youngs > 0 ? gf::material_speed(ref, args.youngs, args.poisson, args.density) : 0.0;
  json out;
  bool ok = true;
  std::string fit_message;
  if (data.size() == 1) {
    const auto f = gf::fit_profile(data[0], model);
    // The comparison fits the other model on the same points (when there are enough for it).
    const auto other = model == gf::Model::plane ? gf::Model::two_wave : gf::Model::plane;
    const bool comparable = data[0].z.size() > 3;  // two-wave: 6 parameters, 2 values per point
    const auto g = comparable ? gf::fit_profile(data[0], other) : gf::ProfileFit{};
    out = gw::app::fit_json(f, data[0], ref, c_star);
    out["file"] = args.files[0];
    const auto& plane = model == gf::Model::plane ? f : g;
    const auto& two = model == gf::Model::plane ? g : f;
    const auto cmp = [](const gf::ProfileFit& x) {
      return json{{"chi2", x.summary.chi2}, {"aic", x.summary.aic}, {"status", gf::to_string(x.summary.status)}};
    };
    const auto preferred = comparable ? gw::app::preferred_model(plane, two) : model;
    out["comparison"] = {{"plane", cmp(plane)},
                         {"two-wave", cmp(two)},
                         {"preferred", std::string(gf::to_string(preferred))},
                         {"delta_aic", plane.summary.aic - two.summary.aic}};
    ok = f.summary.converged();
    fit_message = f.summary.message;
    std::fprintf(stderr, "%s: %s\n  q = (%s) + (%s)i\n", args.files[0].c_str(), gf::brief_report(f).c_str(),
                 gw::with_error(f.q.real(), f.q_re_err).c_str(), gw::with_error(f.q.imag(), f.q_im_err).c_str());
    if (comparable)
      std::fprintf(stderr, "  AIC plane %.4g vs two-wave %.4g -> %s preferred\n", plane.summary.aic, two.summary.aic,
                   std::string(gf::to_string(preferred)).c_str());
    // The jackknife over the profile's blocks: given with --blocks, or the file granwave
    // analyse writes beside the profile.
    const std::string bfile = !args.blocks.empty() ? args.blocks
                              : args.no_blocks   ? std::string()
                                                 : gw::blocks_file_for(args.files[0]).string();
    if (!bfile.empty() && (!args.blocks.empty() || std::filesystem::exists(bfile)) && gw::app::has_c_and_D(f)) {
      const auto blocks = gw::app::read_matching_blocks(bfile, profiles[0], args.files[0]);
      const auto be = gf::block_errors(profiles[0], blocks, args.files[0], data[0].z_min, data[0].z_max, model);
      out["block_errors"] = gw::app::block_errors_json(be, bfile);
      std::fprintf(stderr, "  jackknife over %zu blocks: c ± %.2g   D ± %.2g", be.blocks, be.c_err, be.D_err);
      if (be.failed > 0) std::fprintf(stderr, " (%zu leave-one-out fits failed)", be.failed);
      if (std::isfinite(be.c_trend_t()) && std::isfinite(be.D_trend_t()))
        std::fprintf(stderr, "; drift over the run: c %.2g per period (t = %.2g), D %.2g per period (t = %.2g)",
                     be.c_trend, be.c_trend_t(), be.D_trend, be.D_trend_t());
      std::fprintf(stderr, "\n");
    }
  } else {
    const auto jf = gf::fit_joint(data, model, args.d_power);
    out["model"] = gf::to_string(model);
    out["status"] = gf::to_string(jf.summary.status);
    out["summary"] = gf::brief_report(jf);
    out["message"] = jf.summary.message;
    out["c"] = jf.c;
    out["D"] = jf.D;
    out["c_err"] = jf.c_err;
    out["D_err"] = jf.D_err;
    out["misfit_scale"] = jf.misfit_scale;
    out["c_err_scaled"] = jf.c_err_scaled;
    out["D_err_scaled"] = jf.D_err_scaled;
    if (args.d_power) {
      out["D_model"] = "D(omega) = D0 omega^beta, D = D0";
      out["beta"] = jf.beta;
      out["beta_err"] = jf.beta_err;
      out["beta_err_scaled"] = jf.beta_err_scaled;
    }
    const auto je = args.no_blocks || !jf.summary.converged()
                        ? std::nullopt
                        : gw::app::joint_block_errors_of(args.files, data, model, args.d_power);
    if (je) out["block_errors"] = gw::app::joint_block_errors_json(*je, args.d_power, "D");
    out["residual"] = {{"chi2", jf.summary.chi2}, {"dof", jf.summary.dof}, {"reduced_chi2", jf.summary.reduced_chi2}};
    json each = json::array();
    for (std::size_t i = 0; i < data.size(); ++i) {
      auto e = gw::app::fit_json(jf.each[i], data[i], ref, c_star);
      e["file"] = args.files[i];
      e["q_joint"] = {{"re", jf.q[i].real()}, {"im", jf.q[i].imag()}};
      each.push_back(e);
    }
    out["profiles"] = each;
    ok = jf.summary.converged();
    fit_message = jf.summary.message;
    std::fprintf(stderr, "%s\n", gf::brief_report(jf).c_str());
    if (je) {
      if (!je->ok)
        std::fprintf(stderr, "  no jackknife: %s\n", je->message.c_str());
      else {
        std::fprintf(stderr, "  jackknife over %zu blocks of each profile: c ± %.2g   D ± %.2g", je->blocks,
                     je->c_err, je->D_err);
        if (args.d_power) std::fprintf(stderr, "   beta ± %.2g", je->beta_err);
        std::fprintf(stderr, "\n");
      }
    }
  }
  out["version"] = gw::version_string();
  if (!args.out.empty()) {
    std::filesystem::create_directories(args.out);
    gw::write_file_atomic(std::filesystem::path(args.out) / "fit.json", out.dump(2) + "\n");
  }
  if (args.json) std::cout << out.dump(2) << "\n";
  if (!ok) std::fprintf(stderr, "granwave: fit failed: %s\n", fit_message.c_str());
  return ok ? 0 : kExitFailed;
}

namespace gd = granwave::dem;

// More threads than the machine has: the results are the same, but the engine's threads then
// wait for each other's cores at every barrier.
constexpr int kMaxThreads = 4096;
void warn_oversubscription(int threads) {
  const int cpus = omp_get_num_procs();
  if (threads > cpus)
    std::fprintf(stderr, "granwave: warning: %d threads on %d CPUs: they will share cores and wait for each other, "
                 "which is much slower (the results are the same)\n", threads, cpus);
}

// Prints the packing's state (and its preparation's), each line also into the log.
void print_packing(const gd::Packing& p, const std::string& label, gw::app::RunLog* log = nullptr) {
  char b[512];
  // (a slab's pressure is a force per area of the wall)
  const bool slab = p.is_slab();
  const char* one = slab ? "sphere" : "disk";
  char depth[48] = "";
  if (slab) std::snprintf(depth, sizeof depth, ", depth %g d", p.depth);
  std::snprintf(b, sizeof b, "%s: %zu %ss, L = %g d%s, gap %.4f d, nu = %.6f, pressure %.4g m g/d%s, %.3f contacts per %s, KE/%s %.3g",
                label.c_str(), p.mobile_count(), one, p.width, depth, p.gap(), p.volume_fraction, p.pressure,
                slab ? "^2" : "", p.mean_contacts, one, one, p.kinetic_per_disk);
  std::fprintf(stderr, "%s\n", b);
  if (log) log->line(b);
  if (const auto prep = gd::describe_preparation(p); !prep.empty()) {
    std::fprintf(stderr, "%s: %s\n", label.c_str(), prep.c_str());
    if (log) log->line(label + ": " + prep);
  }
}

// --engine's value: none where not given; a name other than the engines' exits 2.
std::optional<gw::DemEngine> parse_engine(const std::string& engine) {
  if (engine.empty()) return std::nullopt;
  for (const auto e : {gw::DemEngine::granwave, gw::DemEngine::lammps})
    if (engine == gw::to_string(e)) return e;
  throw gw::InputError({{"command line", "--engine", engine, "must be granwave or lammps"}});
}

// A subcommand's log (OUT/granwave.log, as granwave run's): how it ended, an error's message
// included, written as the error passes on.
template <class F>
int logged(gw::app::RunLog& log, F body) {
  try {
    const int rc = body();
    log.line(rc == 0 ? "finished: ok" : "finished: exit " + std::to_string(rc));
    log.close();
    return rc;
  } catch (const std::exception& e) {
    log.line(std::string("stopped: ") + e.what());
    log.close();
    throw;
  }
}

int cmd_prepare(const std::string& case_file, const std::string& out, int threads, bool resume, bool as_json,
                const std::string& engine) {
  auto c = gw::read_case(case_file);
  if (const auto e = parse_engine(engine)) c.preparation.engine = *e;
  gw::check_memory(c, gw::Stages::dem, case_file);
  gd::PrepareOptions popt;
  popt.checkpoint = std::filesystem::path(out) / "prepare.checkpoint";
  popt.resume = resume;
  // Through LAMMPS: on every rank under mpiexec (rank 0 alone writes and prints), its data file
  // and log in OUT/lammps/.
  const bool lammps = c.preparation.engine == gw::DemEngine::lammps;
  popt.lammps_dir = std::filesystem::path(out) / "lammps";
  popt.lammps_world = true;
  const bool root = gd::engine_rank(c.preparation.engine) == 0;
  if (resume && !lammps && !std::filesystem::exists(popt.checkpoint))
    throw gw::InputError({{popt.checkpoint.string(), "", "", "no checkpoint to resume from (prepare without --resume)"}});
  std::optional<gw::FileLock> lock;
  gw::app::RunLog log;
  if (root) {
    lock = gw::lock_output_folder(out);
    gw::write_resolved_case(c, out);
    log.open(out, c, threads, resume);
    log.line(std::string("preparation: ") + std::string(gw::to_string(c.preparation.engine)) + "'s engine");
  }
  return logged(log, [&] {
  gw::app::ProgressLine bar("prepare", "%", 100.0, root);
  const auto t0 = std::chrono::steady_clock::now();
  const auto p = gd::prepare_packing(c, threads, [&](double f) { return bar(f); }, popt);
  bar(1.0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!root) return 0;
  const auto file = std::filesystem::path(out) / "packing.gwp";
  gd::write_packing(file, p);
  gd::write_lammps_data(std::filesystem::path(out) / "packing.data", p);
  print_packing(p, file.string(), &log);
  log.line("wall time " + std::to_string(wall) + " s");
  if (as_json) {
    json j{{"packing", file.string()}, {"particles", p.mobile_count()}, {"volume_fraction", p.volume_fraction},
           {"pressure", p.pressure}, {"mean_contacts", p.mean_contacts}, {"kinetic_per_disk", p.kinetic_per_disk},
           {"gap_d", p.gap()}, {"compression_steps", p.compression_steps}, {"relaxation_steps", p.relaxation_steps},
           {"preparation_dt", p.preparation_dt}, {"wall_seconds", wall}};
    if (p.relaxation_dt > 0) j["relaxation_dt"] = p.relaxation_dt;  // as run.json has it
    std::cout << j.dump(2) << "\n";
  }
  return 0;
  });
}

int cmd_dem(const std::string& case_file, const std::string& out, const std::string& packing_file,
            std::int64_t steps, int threads, bool resume, bool as_json, const std::string& engine) {
  auto c = gw::read_case(case_file);
  if (const auto e = parse_engine(engine)) c.dem.engine = *e;
  gw::check_memory(c, gw::Stages::dem, case_file);
  // Under mpiexec with the LAMMPS engine every rank runs this; rank 0 alone writes and prints.
  const bool root = gd::dem_rank(c) == 0;
  std::optional<gw::FileLock> lock;
  gw::app::RunLog log;
  if (root) {
    lock = gw::lock_output_folder(out);  // (which makes the folder)
    log.open(out, c, threads, resume);
    log.line(std::string("engine: ") + std::string(gw::to_string(c.dem.engine)));
  }
  return logged(log, [&] {
  gd::Packing p;
  if (resume) {
    p = gd::read_packing(std::filesystem::path(out) / "packing.gwp");  // the run's own start
  } else if (packing_file.empty()) {
    gw::app::ProgressLine bar("prepare", "%", 100.0);
    p = gd::prepare_packing(c, threads, [&](double f) { return bar(f); });
    std::filesystem::create_directories(out);
    if (root) gd::write_packing(std::filesystem::path(out) / "packing.gwp", p);
  } else {
    p = gd::read_any_packing(packing_file);
    gd::measure_packing(p, c);  // a LAMMPS data file's pressure and contacts
  }
  if (root) print_packing(p, packing_file.empty() ? "prepared" : packing_file, &log);
  gd::DemRunOptions opt;
  opt.steps = steps;
  opt.threads = threads;
  opt.resume = resume;
  const auto settings = gd::dem_settings(c, p);
  if (root) {
    char b[512];
    std::snprintf(b, sizeof b, "engine %s; dt = %.6g tau (%lld steps/period), omega tau = %.5g; gamma_n %.5g (pair) %.5g (wall) 1/tau; "
                  "restitution at dt %.4f (pair) %.4f (wall); textbook t_col %.5g (pair) %.5g (wall) tau",
                  std::string(gw::to_string(c.dem.engine)).c_str(), settings.params.dt,
                  static_cast<long long>(settings.steps_per_period), settings.omega, settings.gamma_n_pair,
                  settings.gamma_n_wall, settings.e_pair, settings.e_wall, settings.t_col_pair, settings.t_col_wall);
    std::fprintf(stderr, "%s\n", b);
    log.line(b);
  }
  const double total = steps >= 0 ? static_cast<double>(steps) : static_cast<double>(c.drive.periods * settings.steps_per_period);
  gw::app::ProgressLine bar("dem", "Mparticle-steps", total * static_cast<double>(p.mobile_count()) * 1e-6, root);
  const auto r = gd::run_dem(c, p, out, opt, [&](double f) { return bar(f); });
  if (!root) return 0;
  char done[512];
  std::snprintf(done, sizeof done, "%zu disks x %lld steps in %.2f s: %.3g particle-steps/s; %lld windows -> %s",
                r.particles, static_cast<long long>(r.steps), r.wall_seconds, r.particle_steps_per_second,
                static_cast<long long>(r.windows), (std::filesystem::path(out) / "fields.nc").c_str());
  std::fprintf(stderr, "%s\n", done);
  log.line(done);
  if (as_json) {
    json j{{"particles", r.particles}, {"steps", r.steps}, {"wall_seconds", r.wall_seconds},
           {"particle_steps_per_second", r.particle_steps_per_second}, {"threads", threads},
           {"windows", r.windows}, {"dt", r.settings.params.dt},
           {"fields", (std::filesystem::path(out) / "fields.nc").string()}};
    std::cout << j.dump(2) << "\n";
  }
  return 0;
  });
}

int cmd_coarse_grain(const gd::CoarseGrainOptions& o, const std::string& out, bool as_json) {
  const auto lock = gw::lock_output_folder(out);
  double mb = 0;  // the dumps' size on disk: the progress is in bytes read
  for (const auto& d : o.dumps) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(d, ec);
    if (!ec) mb += static_cast<double>(size) * 1e-6;
  }
  gw::app::ProgressLine bar("coarse-grain", "MB", mb);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = gd::coarse_grain_dumps(o, out, [&](double f) { return bar(f); });
  bar(1.0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string names;
  for (const auto& f : r.fields) names += (names.empty() ? "" : ", ") + f;
  const double periods = static_cast<double>(r.windows) / static_cast<double>(o.windows_per_period);
  std::fprintf(stderr, "wrote %s: %lld windows (%.4g periods) from %lld frames every %lld steps, %zu particles, "
               "%lld x %lld cells over L = %g (%.4g d) and z in [%g, %g]; fields %s (%s); %.2f s\n",
               r.fields_file.c_str(), static_cast<long long>(r.windows), periods, static_cast<long long>(r.frames),
               static_cast<long long>(r.interval), r.particles, static_cast<long long>(o.nx), static_cast<long long>(o.nz),
               r.width, r.width / r.diameter, r.z_lo, r.z_hi, names.c_str(), r.kinetic_note.c_str(), wall);
  json j{{"fields_file", r.fields_file.string()}, {"fields", r.fields}, {"windows", r.windows}, {"first_window", r.first_window},
         {"periods", periods}, {"frames", r.frames}, {"dump_interval_steps", r.interval}, {"particles", r.particles},
         {"width", r.width}, {"width_d", r.width / r.diameter}, {"z_lo", r.z_lo}, {"z_hi", r.z_hi},
         {"kinetic", r.kinetic_note}, {"period_steps", o.period_steps}, {"omega", o.omega}, {"mode", o.mode},
         {"windows_per_period", o.windows_per_period}, {"nx", o.nx}, {"nz", o.nz}, {"kn", o.kn},
         {"wall_seconds", wall}, {"version", gw::version_string()}};
  json files = json::array();
  for (const auto& d : o.dumps) files.push_back(d.string());
  j["dumps"] = files;
  gw::write_file_atomic(std::filesystem::path(out) / "coarse-grain.json", j.dump(2) + "\n");
  if (as_json) std::cout << j.dump(2) << "\n";
  return 0;
}

int cmd_case(const std::string& case_file, bool keys_markdown, bool packing_key) {
  if (packing_key) {
    const auto c = case_file.empty() ? gw::Case{} : gw::read_case(case_file);
    std::cout << granwave::dem::packing_key(c) << "\n";
    return 0;
  }
  if (keys_markdown) {
    std::string section;
    for (const auto& row : gw::case_key_docs()) {
      if (row.section != section) {
        section = row.section;
        std::cout << "\n### [" << section << "]\n\n| key | default | meaning |\n|---|---|---|\n";
      }
      std::cout << "| `" << row.key << "` | `" << row.default_value << "` | " << row.doc << " |\n";
    }
    return 0;
  }
  const auto c = case_file.empty() ? gw::Case{} : gw::read_case(case_file);
  std::cout << gw::to_toml(c);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 0; i < argc; ++i) gw::app::g_command_line += (i ? " " : "") + std::string(argv[i]);
  // Everything after "--" belongs to PETSc, unchanged.
  std::vector<char*> ours{argv[0]}, petsc{argv[0]};
  bool after = false;
  for (int i = 1; i < argc; ++i) {
    if (!after && std::string(argv[i]) == "--") {
      after = true;
      continue;
    }
    (after ? petsc : ours).push_back(argv[i]);
  }
  const int petsc_argc = static_cast<int>(petsc.size());
  petsc.push_back(nullptr);  // MPI_Init walks argv to its terminating null

  CLI::App app{"granwave: signal propagation through dense granular systems", "granwave"};
  app.require_subcommand(1);
  app.set_version_flag("--version", gw::version_string());

  double c = 0, D = 0, omega = 0, k = 0, width_d = 250;
  bool json_out = false;
  auto* disp = app.add_subcommand("dispersion", "analytic complex wavenumber q of the damped wave equation");
  disp->add_option("--c", c, "propagation speed c [L omega_p]")->required();
  disp->add_option("--D", D, "diffusivity D [L^2 omega_p]")->required();
  disp->add_option("--omega", omega, "angular frequency [omega_p] (f / f_p)")->required();
  disp->add_option("--k", k, "x wavenumber 2 pi L / lambda [1/L]")->required();
  disp->add_option("--width-d", width_d, "strip width L in d, for lengths in d")->capture_default_str();
  disp->add_flag("--json", json_out, "print one JSON object on stdout");

  std::string case_file, out_dir, method;
  auto* cont_cmd = app.add_subcommand(
      "continuum", "solve the damped wave equation in the strip (PETSc options after --)");
  cont_cmd->add_option("CASE", case_file, "case file (TOML)")->required();
  cont_cmd->add_option("--out", out_dir, "output directory")->required();
  cont_cmd->add_option("--method", method, "time | frequency (default: the case's continuum.method)");
  cont_cmd->add_flag("--json", json_out, "print a JSON summary on stdout");

  std::string fields_file;
  std::int64_t blocks = 0, discard = -1;
  auto* an = app.add_subcommand("analyse", "fields.nc -> dominant-mode profiles, spectrum and power fractions");
  an->add_option("FIELDS", fields_file, "NetCDF fields file (granwave dem or continuum output)")->required();
  an->add_option("--out", out_dir, "output directory")->required();
  an->add_option("--blocks", blocks, "blocks of periods for standard errors (default: the file's)");
  an->add_option("--discard-periods", discard,
                 "periods to leave out at the start (default: the file's discard_periods), e.g. a transient "
                 "that fit's drift t shows")
      ->check(CLI::Validator(
          [](const std::string& v) { return v.find('-') == std::string::npos ? std::string() : "must be a whole number >= 0"; },
          "N >= 0"));
  an->add_flag("--json", json_out, "print a JSON summary on stdout");

  FitArgs fa;
  auto* fit = app.add_subcommand("fit", "profile(s) -> q, c, D (one profile) or a joint (c, D) (several)");
  fit->add_option("PROFILE", fa.files, "profile CSV file(s)")->required();
  fit->add_option("--model", fa.model, "plane | two-wave")->capture_default_str();
  fit->add_option("--z-range", fa.z_range, "fit only A <= z <= B (in L); default: 5 d from each wall")->expected(2);
  fit->add_flag("--d-power", fa.d_power, "joint fit with D(omega) = D0 omega^beta");
  fit->add_option("--out", fa.out, "also write DIR/fit.json");
  fit->add_option("--youngs-modulus", fa.youngs, "material Young's modulus [Pa] for c*");
  fit->add_option("--poisson", fa.poisson, "material Poisson ratio for c*");
  fit->add_option("--density", fa.density, "material density [kg/m^3] for c*");
  fit->add_option("--kn", fa.kn, "DEM stiffness [m g/d] for the spring-network speed (if the profile lacks it)")->capture_default_str();
  fit->add_option("--blocks", fa.blocks,
                  "block profiles for the jackknife errors (one PROFILE); default: PROFILE's _blocks.csv beside it, if there");
  fit->add_flag("--no-blocks", fa.no_blocks, "no jackknife, even where the block profiles are beside PROFILE");
  fit->add_flag("--json", fa.json, "print one JSON object on stdout");

  int threads = 0;  // 0: every core (as granwave run)
  std::string packing_file;
  std::int64_t dem_steps = -1;
  auto* prep = app.add_subcommand("prepare", "prepare a packing: random start, slow compression, relaxation");
  prep->add_option("CASE", case_file, "case file (TOML)")->required();
  prep->add_option("--out", out_dir, "output directory (packing.gwp, packing.data)")->required();
  prep->add_option("--threads", threads, "OpenMP threads (default: every core)")->check(CLI::Range(1, kMaxThreads));
  bool prep_resume = false;
  prep->add_flag("--resume", prep_resume, "continue an interrupted preparation from OUT/prepare.checkpoint");
  prep->add_flag("--json", json_out, "print a JSON summary on stdout");
  std::string prep_engine;
  prep->add_option("--engine", prep_engine,
                   "granwave | lammps: the preparation's engine over the case's preparation.engine (docs/lammps.md)");
  auto* dem = app.add_subcommand("dem", "driven DEM run -> fields.nc, snapshots, dem.json");
  dem->add_option("CASE", case_file, "case file (TOML)")->required();
  dem->add_option("--out", out_dir, "output directory")->required();
  dem->add_option("--packing", packing_file, "packing (granwave .gwp or LAMMPS data file); default: prepare one");
  dem->add_option("--steps", dem_steps, "run exactly N steps instead of the case's periods")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1000000000000}));
  dem->add_option("--threads", threads, "OpenMP threads (default: every core)")->check(CLI::Range(1, kMaxThreads));
  bool resume = false;
  dem->add_flag("--resume", resume, "continue an interrupted run from OUT/checkpoint.bin");
  std::string engine;
  dem->add_option("--engine", engine, "granwave | lammps: the driven run's engine over the case's dem.engine (docs/lammps.md)");
  dem->add_flag("--json", json_out, "print a JSON summary (particles, steps, wall_seconds, particle_steps_per_second)");

  std::vector<std::string> run_inputs;
  gw::app::RunOptions run_opt;
  std::string run_out, run_cache, run_packing;
  bool no_report = false;
  auto* run_cmd = app.add_subcommand(
      "run", "the paired case end to end: packing -> DEM -> analysis -> fit -> continuum -> report; "
             "several cases (or a folder of them) form a study with one joint fit and one report");
  run_cmd->add_option("CASE", run_inputs, "case file(s) (TOML), a folder of them, or a study file (docs/studies.md)")->required();
  run_cmd->add_option("--out", run_out, "output directory (default out/<case or folder name>)");
  run_cmd->add_option("--threads", run_opt.threads, "OpenMP threads (default: every core)")->check(CLI::Range(1, kMaxThreads));
  run_cmd->add_flag("--resume", run_opt.resume, "continue an interrupted preparation or DEM from its checkpoint (finished stages are always kept)");
  run_cmd->add_option("--packing-cache", run_cache, "packing cache (default $GRANWAVE_CACHE or ~/.cache/granwave/packings)");
  run_cmd->add_option("--packing", run_packing, "use this packing (.gwp or LAMMPS data) instead of the cache");
  run_cmd->add_flag("--no-report", no_report, "skip the report (make it later with granwave report)");
  run_cmd->add_flag("--drop-fields", run_opt.drop_fields,
                    "remove each run's dem/fields.nc (0.7 GB for fig3) once its analysis is made: the profiles, "
                    "spectra and fits stay, the DEM fields and the report's field figures go");
  run_cmd->add_option("--jobs", run_opt.jobs, "a study's runs at once, each its own process, the threads divided between them "
                                              "(default: as many as threads, one thread each, as memory allows)")
      ->check(CLI::Range(1, 256));
  std::string shard;
  run_cmd->add_option("--shard", shard, "I/N: only the study's runs with index % N == I (a job array's task); "
                                        "the last shard to finish makes study.json");
  std::string run_engine;
  run_cmd->add_option("--engine", run_engine, "granwave | lammps: every run's driven engine over its case's dem.engine (docs/lammps.md)");
  run_cmd->add_flag("--dry-run", run_opt.dry_run, "check the cases (or study), print each run, its packing and cost; run nothing");
  gd::CoarseGrainOptions cg;
  std::vector<std::string> cg_dumps;
  std::vector<int> cg_walls{cg.bottom_type, cg.top_type};
  auto* cg_cmd = app.add_subcommand(
      "coarse-grain", "LAMMPS/LIGGGHTS text dumps of a driven 2D strip (plain or gzip) -> OUT/fields.nc for analyse and fit");
  cg_cmd->add_option("DUMP", cg_dumps, "dump file(s), `dump custom ... id type radius x y [vx vy omegaz mass]`, frames in time order")
      ->required();
  cg_cmd->add_option("--out", out_dir, "output directory (fields.nc, coarse-grain.json)")->required();
  cg_cmd->add_option("--period-steps", cg.period_steps, "the drive's period in time steps, 1 / (f dt); need not be whole")->required();
  cg_cmd->add_option("--omega", cg.omega, "the drive's angular frequency [omega_p] (f / f_p)")->capture_default_str();
  cg_cmd->add_option("--mode", cg.mode, "the drive's x mode m, sin(2 pi m x / L); 0: a flat piston")->capture_default_str();
  cg_cmd->add_option("--windows-per-period", cg.windows_per_period, "time windows per drive period")->capture_default_str();
  cg_cmd->add_option("--discard-periods", cg.discard_periods, "periods the analysis leaves out at the start")->capture_default_str();
  cg_cmd->add_option("--blocks", cg.blocks, "blocks of periods for the analysis' standard errors")->capture_default_str();
  cg_cmd->add_option("--nx", cg.nx, "cells across the strip")->capture_default_str();
  cg_cmd->add_option("--nz", cg.nz, "cells between the walls' inner envelopes")->capture_default_str();
  cg_cmd->add_option("--kn", cg.kn, "normal contact stiffness, in the dump's force per length")->capture_default_str();
  cg_cmd->add_option("--density", cg.density, "the disks' area density, for K where the dump has velocities and no mass column (m = rho pi R^2)");
  cg_cmd->add_option("--start-step", cg.start_step, "the step of the drive's phase zero (default: the first frame's)");
  cg_cmd->add_option("--wall-types", cg_walls, "atom types of the bottom (driven) and the top wall rows; every other type is a disk")
      ->expected(2)
      ->capture_default_str();
  cg_cmd->add_flag("--json", json_out, "print the summary (also in OUT/coarse-grain.json) on stdout");
  std::string report_dir;
  auto* report_cmd = app.add_subcommand("report", "report.html with figures for a run or study; a study's folder is gathered first "
                                                     "(study.json from the runs finished so far, naming the rest; exit 1 while runs are missing)");
  report_cmd->add_option("DIR", report_dir, "run or study directory")->required();

  bool keys = false;
  auto* case_cmd = app.add_subcommand("case", "print a case fully resolved (defaults if no file)");
  case_cmd->add_option("CASE", case_file, "case file (TOML)");
  case_cmd->add_flag("--keys", keys, "print every key with its default and meaning (Markdown)");
  bool want_key = false;
  case_cmd->add_flag("--packing-key", want_key, "print the key under which granwave run caches this case's packing");

  // `granwave help [SUBCOMMAND]`, and a word that is no subcommand named as such (CLI11 would
  // say only that a subcommand is required).
  if (ours.size() >= 2 && std::string(ours[1]).rfind('-', 0) != 0) {
    const std::string word = ours[1];
    auto known = [&](const std::string& name) {
      for (const auto* sub : app.get_subcommands({}))
        if (sub->get_name() == name) return true;
      return false;
    };
    if (word == "help") {
      if (ours.size() == 2) {
        std::cout << app.help();
        return 0;
      }
      const std::string what = ours[2];
      if (known(what)) {
        std::cout << app.get_subcommand(what)->help("granwave");
        return 0;
      }
      std::fprintf(stderr, "granwave: no subcommand '%s' to help with (granwave help lists them)\n", what.c_str());
      return kExitBadInput;
    }
    if (!known(word)) {
      std::string list;
      for (const auto* sub : app.get_subcommands({})) list += (list.empty() ? "" : ", ") + sub->get_name();
      std::fprintf(stderr, "granwave: unknown subcommand '%s'; the subcommands are %s, help (granwave help SUBCOMMAND)\n",
                   word.c_str(), list.c_str());
      return kExitBadInput;
    }
  }
  try {
    app.parse(static_cast<int>(ours.size()), ours.data());
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }

  return with_exit_codes([&]() -> int {
    if (disp->parsed()) return cmd_dispersion(c, D, omega, k, width_d, json_out);
    if (case_cmd->parsed()) return cmd_case(case_file, keys, want_key);
    if (an->parsed()) {
      gw::app::install_stop_handlers();
      return cmd_analyse(fields_file, out_dir, blocks, discard, json_out);
    }
    if (threads == 0) threads = std::max(1, omp_get_num_procs());
    if (prep->parsed() || dem->parsed()) {
      gw::app::install_stop_handlers();
      warn_oversubscription(threads);
    }
    if (run_cmd->parsed()) warn_oversubscription(run_opt.threads);
    if (prep->parsed()) return cmd_prepare(case_file, out_dir, threads, prep_resume, json_out, prep_engine);
    if (dem->parsed()) return cmd_dem(case_file, out_dir, packing_file, dem_steps, threads, resume, json_out, engine);
    if (fit->parsed()) return cmd_fit(fa);
    if (cg_cmd->parsed()) {
      gw::app::install_stop_handlers();
      cg.dumps.assign(cg_dumps.begin(), cg_dumps.end());
      cg.bottom_type = cg_walls[0];
      cg.top_type = cg_walls[1];
      return cmd_coarse_grain(cg, out_dir, json_out);
    }
    if (report_cmd->parsed()) return gw::app::report_dir(report_dir);
    if (run_cmd->parsed()) {
      run_opt.out = run_out;
      run_opt.packing_cache = run_cache;
      run_opt.packing = run_packing;
      run_opt.report = !no_report;
      run_opt.engine = parse_engine(run_engine);
      if (!shard.empty()) {
        const auto slash = shard.find('/');
        int i = -1, n = 0;
        try {
          if (slash != std::string::npos) {
            std::size_t a = 0, b = 0;
            i = std::stoi(shard.substr(0, slash), &a);
            n = std::stoi(shard.substr(slash + 1), &b);
            if (a != slash || b != shard.size() - slash - 1) n = 0;
          }
        } catch (const std::exception&) {
          n = 0;
        }
        if (!(n >= 1 && n <= 100000 && i >= 0 && i < n))
          throw gw::InputError({{"command line", "--shard", shard, "must be I/N with 0 <= I < N (e.g. 0/4 ... 3/4)"}});
        run_opt.shard_index = i;
        run_opt.shard_count = n;
      }
      std::vector<std::filesystem::path> inputs(run_inputs.begin(), run_inputs.end());
      // The session outlives the run and is closed after its errors are reported.
      cont::PetscSession session(petsc_argc, petsc.data());
      return with_exit_codes([&] { return gw::app::run_cases(inputs, run_opt); });
    }
    if (cont_cmd->parsed()) {
      cont::PetscSession session(petsc_argc, petsc.data());
      gw::app::install_stop_handlers();  // (after PETSc's start, which would take the signals)
      return with_exit_codes([&] { return cmd_continuum(case_file, out_dir, method, json_out); });
    }
    return 0;
  });
}
