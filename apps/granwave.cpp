// The one `granwave` command. Subcommands parse their options, call the libraries, and turn
// errors into exit codes: 0 success, 1 the run failed, 2 bad input (INTERFACE.md).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/continuum/run.hpp"
#include "granwave/continuum/solver.hpp"
#include "granwave/core/case.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/core/version.hpp"
#include "progress.hpp"

namespace gw = granwave;
namespace cont = granwave::continuum;
using nlohmann::json;

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;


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
  const auto p = cont::problem_from_case(c);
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

int cmd_case(const std::string& case_file, bool keys_markdown) {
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

  CLI::App app{"granwave: signal propagation through dense granular systems"};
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

  bool keys = false;
  auto* case_cmd = app.add_subcommand("case", "print a case fully resolved (defaults if no file)");
  case_cmd->add_option("CASE", case_file, "case file (TOML)");
  case_cmd->add_flag("--keys", keys, "print every key with its default and meaning (Markdown)");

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

  try {
    if (disp->parsed()) return cmd_dispersion(c, D, omega, k, width_d, json_out);
    if (case_cmd->parsed()) return cmd_case(case_file, keys);
    if (cont_cmd->parsed()) {
      gw::app::install_stop_handlers();
      cont::PetscSession session(petsc_argc, petsc.data());
      try {
        return cmd_continuum(case_file, out_dir, method, json_out);
      } catch (const gw::InputError& e) {
        std::fprintf(stderr, "granwave: bad input:\n%s\n", e.what());
        return kExitBadInput;
      } catch (const std::exception& e) {
        std::fprintf(stderr, "granwave: run failed: %s\n", e.what());
        return kExitFailed;
      }
    }
  } catch (const gw::InputError& e) {
    std::fprintf(stderr, "granwave: bad input:\n%s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granwave: run failed: %s\n", e.what());
    return kExitFailed;
  }
  return 0;
}
