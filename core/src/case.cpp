// Case files: one schema (section, key, type, default, rule, doc) drives parsing, validation,
// the resolved output and the key documentation, so the four can never disagree.
#include "granwave/core/case.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "case_table.hpp"

#include "granwave/core/atomic_file.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/units.hpp"
#include "granwave/core/version.hpp"

namespace granwave {

std::string_view to_string(TopBoundary b) {
  switch (b) {
    case TopBoundary::dirichlet: return "dirichlet";
    case TopBoundary::neumann: return "neumann";
    case TopBoundary::absorbing: return "absorbing";
  }
  return "?";
}
std::string_view to_string(ContinuumMethod m) {
  return m == ContinuumMethod::time ? "time" : "frequency";
}
std::string_view to_string(Relaxation r) { return r == Relaxation::dynamics ? "dynamics" : "fire"; }
std::string_view to_string(DemEngine e) { return e == DemEngine::granwave ? "granwave" : "lammps"; }
std::string_view to_string(Integrator i) {
  switch (i) {
    case Integrator::fixed: return "fixed";
    case Integrator::adaptive: return "adaptive";
    case Integrator::imex: return "imex";
  }
  return "?";
}
std::string_view to_string(DampingMode d) { return d == DampingMode::clipped ? "clipped" : "textbook"; }
std::string_view to_string(FitModel m) { return m == FitModel::plane ? "plane" : "two-wave"; }

namespace {

std::string format_real(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back to v
  return std::string(buf, res.ptr);
}

// An interval rule on a number; open or closed at each end, infinite ends allowed.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  [[nodiscard]] bool contains(double v) const {
    if (!std::isfinite(v)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
  [[nodiscard]] std::string describe() const {
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && !has_hi) return std::string("must be ") + (lo_open ? "> " : ">= ") + format_real(lo);
    if (!has_lo && has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + format_real(hi);
    return "must be in " + std::string(lo_open ? "(" : "[") + format_real(lo) + ", " +
           format_real(hi) + (hi_open ? ")" : "]");
  }
};
Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }

// One key of the schema. `set` parses a TOML node into the case and returns the violated rule,
// `get` prints the current value as TOML.
struct Entry {
  std::string section;
  std::string key;
  std::string doc;
  std::function<std::optional<std::string>(Case&, const toml::node&)> set;
  std::function<std::string(const Case&)> get;
  // A key added after the digests were first kept: at its default it stays out of the digest
  // (case_digest), so that adding it keeps every run's and packing's key.
  bool added_later = false;
};

std::string node_text(const toml::node& n) {
  std::ostringstream os;
  if (auto s = n.as_string()) {
    os << '"' << s->get() << '"';
  } else if (auto d = n.as_floating_point()) {
    os << format_real(d->get());  // the shortest text that reads back (not 300 digits)
  } else {
    n.visit([&](auto&& v) { os << v; });
  }
  return os.str();
}


template <class Get>
Entry real(std::string section, std::string key, Get ref, Range range, std::string doc) {
  return {std::move(section), std::move(key), std::move(doc),
          [ref, range](Case& c, const toml::node& n) -> std::optional<std::string> {
            std::optional<double> v;
            if (auto d = n.as_floating_point()) v = d->get();
            if (auto i = n.as_integer()) v = static_cast<double>(i->get());
            if (!v) return "must be a number";
            if (!range.contains(*v)) return range.describe();
            ref(c) = *v;
            return std::nullopt;
          },
          [ref](const Case& c) { return format_real(ref(const_cast<Case&>(c))); }};
}

// A whole number in [lo, hi]. Every count has an upper bound, so that no product the runs make
// of them (steps, windows, cells, memory) can overflow.
template <class Get>
Entry integer(std::string section, std::string key, Get ref, std::int64_t lo, std::int64_t hi, std::string doc) {
  return {std::move(section), std::move(key), std::move(doc),
          [ref, lo, hi](Case& c, const toml::node& n) -> std::optional<std::string> {
            auto i = n.as_integer();
            if (!i) return "must be a whole number";
            if (i->get() < lo || i->get() > hi)
              return "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
            ref(c) = i->get();
            return std::nullopt;
          },
          [ref](const Case& c) { return std::to_string(ref(const_cast<Case&>(c))); }};
}

template <class E, class Get>
Entry choice(std::string section, std::string key, Get ref, std::vector<E> values,
             std::string doc) {
  return {std::move(section), std::move(key), std::move(doc),
          [ref, values](Case& c, const toml::node& n) -> std::optional<std::string> {
            std::string allowed;
            for (auto v : values) allowed += (allowed.empty() ? "" : ", ") + std::string(to_string(v));
            auto s = n.as_string();
            if (s) {
              for (auto v : values)
                if (s->get() == to_string(v)) {
                  ref(c) = v;
                  return std::nullopt;
                }
            }
            return "must be one of " + allowed;
          },
          [ref](const Case& c) {
            return '"' + std::string(to_string(ref(const_cast<Case&>(c)))) + '"';
          }};
}

#define GW_REF(path) [](Case& c) -> auto& { return c.path; }

const std::vector<Entry>& schema() {
  static const std::vector<Entry> entries = [] {
    std::vector<Entry> e;
    // [system]
    e.push_back(integer("system", "particles", GW_REF(system.particles), 1, 100000000,
                        "number of mobile disks"));
    e.push_back(real("system", "width_d", GW_REF(system.width_d), positive(),
                     "strip width L, periodic in x [d]"));
    e.push_back(real("system", "volume_fraction", GW_REF(system.volume_fraction),
                     {0.0, 0.95, true, false},
                     "target area fraction between the walls' inner envelopes"));
    e.push_back(real("system", "polydispersity", GW_REF(system.polydispersity),
                     {0.0, 0.5, false, true},
                     "radii uniform in mean*(1 +- polydispersity)"));
    e.push_back(integer("system", "seed", GW_REF(system.seed), 0, 4000000000, "random seed of the packing"));
    e.push_back(real("system", "diameter_mm", GW_REF(system.diameter_mm), positive(),
                     "physical mean diameter d_phys; sets tau = sqrt(d_phys/g) [mm]"));
    e.push_back(integer("system", "dimension", GW_REF(system.dimension), 2, 3,
                        "2: disks in a strip; 3: spheres in a slab periodic in x and y (LAMMPS engine only)"));
    e.back().added_later = true;
    e.push_back(real("system", "depth_d", GW_REF(system.depth_d), at_least(3.0),
                     "dimension 3: the slab's depth in y, a whole number of wall spheres [d]"));
    e.back().added_later = true;
    // [drive]
    e.push_back(real("drive", "amplitude_d", GW_REF(drive.amplitude_d), positive(),
                     "bottom-wall displacement amplitude A [d]"));
    e.push_back(real("drive", "frequency_hz", GW_REF(drive.frequency_hz), positive(),
                     "drive frequency f [Hz]"));
    e.push_back(real("drive", "wavelength_d", GW_REF(drive.wavelength_d), at_least(0.0),
                     "drive wavelength lambda [d]; 0 = flat piston (k = 0)"));
    e.push_back(real("drive", "reference_frequency_hz", GW_REF(drive.reference_frequency_hz),
                     positive(), "f_p of the model time unit 1/(2 pi f_p) [Hz]"));
    e.push_back(integer("drive", "periods", GW_REF(drive.periods), 1, 1000000,
                        "drive periods of the DEM run"));
    e.push_back(integer("drive", "discard_periods", GW_REF(drive.discard_periods), 0, 1000000,
                        "transient periods left out of the analysis"));
    // [sampling]
    e.push_back(integer("sampling", "nx", GW_REF(sampling.nx), 4, 4096, "cells across the strip"));
    e.push_back(integer("sampling", "nz", GW_REF(sampling.nz), 4, 4096, "cells between the walls"));
    e.push_back(integer("sampling", "windows_per_period", GW_REF(sampling.windows_per_period), 4, 4096,
                        "averaging windows per drive period"));
    e.push_back(integer("sampling", "blocks", GW_REF(sampling.blocks), 2, 10000,
                        "blocks of whole periods for the standard errors"));
    // [continuum]
    e.push_back(real("continuum", "c", GW_REF(continuum.c), positive(),
                     "propagation speed [L omega_p]"));
    e.push_back(real("continuum", "D", GW_REF(continuum.D), positive(),
                     "diffusivity [L^2 omega_p]"));
    e.push_back(real("continuum", "amplitude", GW_REF(continuum.amplitude), positive(),
                     "drive amplitude at z = 0 (linear model: any scale)"));
    e.push_back(real("continuum", "height", GW_REF(continuum.height), {0.0, 100.0, false, false},
                     "strip height [L]; 0 = the DEM strip's expected free gap"));
    e.push_back(integer("continuum", "nx", GW_REF(continuum.nx), 4, 65536, "grid intervals in x"));
    e.push_back(integer("continuum", "nz", GW_REF(continuum.nz), 4, 65536, "grid intervals in z"));
    e.push_back(choice("continuum", "top_boundary", GW_REF(continuum.top_boundary),
                       std::vector{TopBoundary::dirichlet, TopBoundary::neumann,
                                   TopBoundary::absorbing},
                       "condition at the top wall"));
    e.push_back(choice("continuum", "method", GW_REF(continuum.method),
                       std::vector{ContinuumMethod::time, ContinuumMethod::frequency},
                       "time-domain (SUNDIALS) or frequency-domain (PETSc KSP) solve"));
    e.push_back(integer("continuum", "periods", GW_REF(continuum.periods), 1, 100000,
                        "time domain: periods integrated from rest"));
    e.push_back(integer("continuum", "discard_periods", GW_REF(continuum.discard_periods), 0, 100000,
                        "time domain: transient periods not projected"));
    e.push_back(choice("continuum", "integrator", GW_REF(continuum.integrator),
                       std::vector{Integrator::fixed, Integrator::adaptive, Integrator::imex},
                       "fixed-step or adaptive order-4 ERK (ARKODE Zonneveld 5-3-4), or fixed-step IMEX ARK5(4)8L (z implicit)"));
    e.push_back(integer("continuum", "steps_per_period", GW_REF(continuum.steps_per_period), 0, 100000000,
                        "imex, fixed: steps per period (fixed: a multiple of 2*windows_per_period); 0 = 12 (imex), the CFL limit's (fixed)"));
    e.push_back(real("continuum", "cfl", GW_REF(continuum.cfl), {0.0, 1.0, true, false},
                     "fixed, auto step: fraction of the ERK stability limit"));
    e.push_back(integer("continuum", "samples_per_window", GW_REF(continuum.samples_per_window),
                        2, 10000, "adaptive: Simpson samples per window (even)"));
    e.push_back(real("continuum", "rtol", GW_REF(continuum.rtol), {0.0, 1e-2, true, false},
                     "adaptive: relative tolerance"));
    e.push_back(real("continuum", "atol", GW_REF(continuum.atol), positive(),
                     "adaptive: absolute tolerance"));
    // [contact]
    e.push_back(real("contact", "kn", GW_REF(contact.kn), positive(), "normal stiffness [m g / d]"));
    e.push_back(real("contact", "en", GW_REF(contact.en), {0.0, 1.0, true, false},
                     "restitution of disk-disk contacts"));
    e.push_back(real("contact", "mu", GW_REF(contact.mu), at_least(0.0), "friction of disk-disk contacts"));
    e.push_back(real("contact", "gt_over_gn", GW_REF(contact.gt_over_gn), at_least(0.0),
                     "gamma_t / gamma_n of disk-disk contacts"));
    e.push_back(real("contact", "wall_en", GW_REF(contact.wall_en), {0.0, 1.0, true, false},
                     "restitution of any contact with a wall disk"));
    e.push_back(real("contact", "wall_mu", GW_REF(contact.wall_mu), at_least(0.0),
                     "friction of any contact with a wall disk"));
    e.push_back(real("contact", "wall_gt_over_gn", GW_REF(contact.wall_gt_over_gn), at_least(0.0),
                     "gamma_t / gamma_n of wall contacts"));
    e.push_back(choice("contact", "damping", GW_REF(contact.damping),
                       std::vector{DampingMode::clipped, DampingMode::textbook},
                       "clipped: F_n >= 0, calibrated gamma_n; textbook: LAMMPS' unclipped law"));
    // [dem]
    e.push_back(real("dem", "dt", GW_REF(dem.dt), at_least(0.0),
                     "time step [tau]; 0 = t_col / steps_per_collision; either moved to fit whole sampling intervals in a window"));
    e.push_back(real("dem", "steps_per_collision", GW_REF(dem.steps_per_collision), {0.0, 1e6, false, false},
                     "auto dt: steps per shortest textbook contact time (>= 10); 0 = the damping law's: 25 clipped, 50 textbook"));
    e.push_back(real("dem", "skin_d", GW_REF(dem.skin_d), positive(),
                     "Verlet skin of the driven run [d] (preparation.skin_d: the preparation's)"));
    e.push_back(real("dem", "max_overlap_d", GW_REF(dem.max_overlap_d), {0.0, 1.0, true, false},
                     "sanity guard: a larger overlap stops the run [d]"));
    e.push_back(integer("dem", "sample_interval", GW_REF(dem.sample_interval), 0, 1000000,
                        "steps between field samples; 0 = auto: the largest of 16, 8, 4 dividing a window's steps fitted to 4"));
    e.push_back(integer("dem", "checkpoint_periods", GW_REF(dem.checkpoint_periods), 0, 1000000,
                        "drive periods between checkpoints; 0 = none"));
    e.push_back(real("dem", "snapshot_period", GW_REF(dem.snapshot_period), {-1.0, 1e9, false, false},
                     "first particle snapshot, in drive periods after the start; < 0 = none"));
    e.push_back(integer("dem", "snapshot_every_periods", GW_REF(dem.snapshot_every_periods), 0, 1000000,
                        "further snapshots every N periods; 0 = none"));
    e.push_back(integer("dem", "dump_interval", GW_REF(dem.dump_interval), 0, 1000000000,
                        "steps between frames of a LAMMPS text dump of the particles (dem/dump/, gzip); 0 = none"));
    e.back().added_later = true;
    e.push_back(choice("dem", "engine", GW_REF(dem.engine), std::vector{DemEngine::granwave, DemEngine::lammps},
                       "the driven run's engine: granwave (its own) or lammps (LAMMPS through its library; docs/lammps.md)"));
    e.back().added_later = true;
    // [preparation]
    e.push_back(real("preparation", "initial_volume_fraction", GW_REF(preparation.initial_volume_fraction),
                     {0.0, 0.75, true, false}, "area fraction of the random start"));
    e.push_back(real("preparation", "compression_speed_d", GW_REF(preparation.compression_speed_d),
                     positive(), "top-wall speed during compression [d / tau]"));
    e.push_back(real("preparation", "relax_ke", GW_REF(preparation.relax_ke), positive(),
                     "relaxation ends below this translational kinetic energy per disk [m g d]"));
    e.push_back(real("preparation", "max_relax_time", GW_REF(preparation.max_relax_time), positive(),
                     "relaxation gives up after this time [tau]"));
    e.push_back(real("preparation", "skin_d", GW_REF(preparation.skin_d), positive(),
                     "Verlet skin during the preparation [d]"));
    e.push_back(real("preparation", "steps_per_collision", GW_REF(preparation.steps_per_collision), {0.0, 1e6, false, false},
                     "the preparation's step t_col / this (>= 10); 0 = the driven run's (dem.dt or dem.steps_per_collision)"));
    e.push_back(real("preparation", "relax_steps_per_collision", GW_REF(preparation.relax_steps_per_collision),
                     {0.0, 1e6, false, false},
                     "the relaxation's step t_col / this (>= 10); 0 = the compression's (preparation.steps_per_collision)"));
    e.back().added_later = true;
    e.push_back(choice("preparation", "relaxation", GW_REF(preparation.relaxation),
                       std::vector{Relaxation::dynamics, Relaxation::fire},
                       "dynamics: free, damped by the contacts; fire: FIRE's mixing and freezes until below relax_ke, then free"));
    e.push_back(choice("preparation", "engine", GW_REF(preparation.engine), std::vector{DemEngine::granwave, DemEngine::lammps},
                       "the preparation's engine: granwave (its own) or lammps (LAMMPS through its library; docs/lammps.md)"));
    e.back().added_later = true;
    // [fit]
    e.push_back(choice("fit", "model", GW_REF(fit.model), std::vector{FitModel::two_wave, FitModel::plane},
                       "profile model whose c, D the run's continuum stage uses (both are fitted)"));
    e.push_back(real("fit", "wall_margin_d", GW_REF(fit.wall_margin_d), at_least(0.0),
                     "fit only z at least this far from each wall [d]"));
    return e;
  }();
  return entries;
}

#undef GW_REF

// The driven run's step plan, as the DEM derives it (dem_settings: the shortest textbook
// contact time of the lightest disks, t_col / steps_per_collision or dem.dt fitted to whole
// sampling intervals per window), made in doubles so that no value of the case can overflow
// the integers derived from it, nor give a step that is not a step. Limits: a period of at
// most kMaxStepsPerPeriod steps and a run of at most kMaxRunSteps.
constexpr double kMaxStepsPerPeriod = 1e8, kMaxRunSteps = 1e12;
void plan_checks(const Case& c, const std::string& src, std::vector<Problem>& problems) {
  const auto g = [](double v) {  // a derived number, to four digits
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return std::string(buf);
  };
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  const double omega_tau = u.omega_dem(c.drive.frequency_hz);
  const double period = 2.0 * kPi / omega_tau;
  if (!std::isfinite(omega_tau) || !std::isfinite(period) || !(period > 0.0)) {
    problems.push_back({src, "drive.frequency_hz", format_real(c.drive.frequency_hz),
                        "gives no finite drive period in DEM units (omega tau = " + g(omega_tau) +
                            " with system.diameter_mm = " + format_real(c.system.diameter_mm) + ")"});
    return;
  }
  if (c.dem.steps_per_collision > 0.0 && c.dem.steps_per_collision < 10.0) {
    problems.push_back({src, "dem.steps_per_collision", format_real(c.dem.steps_per_collision),
                        "must be 0 (the damping law's validated step) or at least 10 for a resolved contact"});
    return;  // the plan below would only repeat it
  }
  if (c.preparation.relax_steps_per_collision > 0.0 && c.preparation.relax_steps_per_collision < 10.0)
    problems.push_back({src, "preparation.relax_steps_per_collision", format_real(c.preparation.relax_steps_per_collision),
                        "must be 0 (the compression's step) or at least 10, as dem.steps_per_collision"});
  if (c.preparation.relax_steps_per_collision > 0.0 && c.preparation.engine == DemEngine::lammps)
    problems.push_back({src, "preparation.relax_steps_per_collision", format_real(c.preparation.relax_steps_per_collision),
                        "must be 0 with preparation.engine = \"lammps\" (its preparation keeps one step)"});
  if (c.preparation.steps_per_collision > 0.0 && c.preparation.steps_per_collision < 10.0)
    problems.push_back({src, "preparation.steps_per_collision", format_real(c.preparation.steps_per_collision),
                        "must be 0 (the driven run's step) or at least 10, as dem.steps_per_collision"});
  const double rmin = 0.5 * (1.0 - c.system.polydispersity), mmin = particle_mass(c.system.dimension, rmin);
  auto t_col = [&](double e, double mbar) {  // textbook: pi / (omega_0 sqrt(1 - zeta^2))
    const double l = std::log(e), zeta = -l / std::sqrt(kPi * kPi + l * l);
    return kPi / std::sqrt(1.0 - zeta * zeta) / std::sqrt(c.contact.kn / mbar);
  };
  const double t_min = std::min(t_col(c.contact.en, 0.5 * mmin), t_col(c.contact.wall_en, mmin));
  const auto W = static_cast<double>(c.sampling.windows_per_period);
  const auto si = static_cast<double>(fitted_sample_interval(c));
  const bool given = c.dem.dt > 0.0;
  if (given && c.dem.dt > t_min / 10.0) {
    problems.push_back({src, "dem.dt", format_real(c.dem.dt),
                        "must be <= t_col / 10 = " + g(t_min / 10.0) +
                            " tau for a stable, resolved contact (0 picks t_col / dem.steps_per_collision)"});
    return;
  }
  const double per_window =
      given ? std::max(si, std::round(period / (c.dem.dt * W) / si) * si)
            : std::ceil(period / (t_min / driven_steps_per_collision(c) * W) / si) * si;
  const double per_period = per_window * W, dt = period / per_period;
  const std::string plan = " (drive.frequency_hz = " + format_real(c.drive.frequency_hz) +
                           ", sampling.windows_per_period = " + std::to_string(c.sampling.windows_per_period) +
                           ", dem.sample_interval = " + std::to_string(c.dem.sample_interval) +
                           (c.dem.sample_interval == 0 ? " (auto: windows fitted to 4 steps)" : "") +
                           (given ? ", dem.dt = " + format_real(c.dem.dt) : "") + ")";
  const std::string key = given ? "dem.dt" : "drive.frequency_hz";
  const std::string value = given ? format_real(c.dem.dt) : format_real(c.drive.frequency_hz);
  if (!std::isfinite(per_period) || per_period > kMaxStepsPerPeriod) {
    problems.push_back({src, key, value,
                        "gives " + g(per_period) + " DEM steps per drive period, more than " +
                            g(kMaxStepsPerPeriod) + plan});
    return;
  }
  if (!(dt > 0.0) || dt > t_min / 10.0)
    problems.push_back({src, "dem.sample_interval", std::to_string(c.dem.sample_interval),
                        "gives a time step of " + g(dt) + " tau, above t_col / 10 = " +
                            g(t_min / 10.0) + " tau: a window must hold several samples" + plan});
  const double run = per_period * static_cast<double>(c.drive.periods);
  if (run > kMaxRunSteps)
    problems.push_back({src, "drive.periods", std::to_string(c.drive.periods),
                        "gives " + g(run) + " DEM steps, more than " + g(kMaxRunSteps) + plan});
}

void cross_checks(const Case& c, const std::string& src, std::vector<Problem>& problems) {
  const auto& d = c.drive;
  if (d.discard_periods >= d.periods)
    problems.push_back({src, "drive.discard_periods", std::to_string(d.discard_periods),
                        "must be below drive.periods = " + std::to_string(d.periods) +
                            " (at least one period must remain for the analysis)"});
  if (d.wavelength_d > 0.0) {
    const double m = c.system.width_d / d.wavelength_d;
    // (m beyond both grids' Nyquist index is refused before any integer is made of it)
    if (!(m <= 0.5 * static_cast<double>(std::max(c.sampling.nx, c.continuum.nx))))
      problems.push_back({src, "drive.wavelength_d", format_real(d.wavelength_d),
                          "gives width_d / wavelength_d = " + format_real(m) +
                              ", beyond what sampling.nx or continuum.nx can resolve"});
    else if (std::abs(m - std::round(m)) > 1e-9 * std::max(1.0, m) || std::round(m) < 1.0)
      problems.push_back({src, "drive.wavelength_d", format_real(d.wavelength_d),
                          "width_d / wavelength_d must be a whole number >= 1 (the strip is "
                          "periodic in x; width_d = " + format_real(c.system.width_d) + ")"});
    else if (2 * std::llround(m) >= c.sampling.nx)
      problems.push_back({src, "sampling.nx", std::to_string(c.sampling.nx),
                          "must exceed 2 * width_d / wavelength_d = " +
                              std::to_string(2 * std::llround(m)) +
                              " to resolve the drive mode"});
  }
  if (c.system.dimension == 3) {
    // granwave's own engine is 2D; a slab is prepared and driven by LAMMPS.
    if (c.dem.engine != DemEngine::lammps)
      problems.push_back({src, "dem.engine", std::string(to_string(c.dem.engine)),
                          "must be \"lammps\" with system.dimension = 3 (granwave's own engine is 2D)"});
    if (c.preparation.engine != DemEngine::lammps)
      problems.push_back({src, "preparation.engine", std::string(to_string(c.preparation.engine)),
                          "must be \"lammps\" with system.dimension = 3 (granwave's own engine is 2D)"});
    const double D = c.system.depth_d;
    if (std::abs(D - std::round(D)) > 1e-9)
      problems.push_back({src, "system.depth_d", format_real(D),
                          "must be a whole number of wall-sphere diameters (the walls are square lattices of touching unit spheres)"});
  }
  const auto& k = c.continuum;
  if (k.discard_periods >= k.periods)
    problems.push_back({src, "continuum.discard_periods", std::to_string(k.discard_periods),
                        "must be below continuum.periods = " + std::to_string(k.periods)});
  if (k.integrator == Integrator::fixed && k.steps_per_period != 0 &&
      k.steps_per_period % (2 * c.sampling.windows_per_period) != 0)
    problems.push_back({src, "continuum.steps_per_period", std::to_string(k.steps_per_period),
                        "must be 0 (auto) or a multiple of 2 * sampling.windows_per_period = " +
                            std::to_string(2 * c.sampling.windows_per_period) +
                            " (Simpson's rule over each window, sampled at the fixed ERK's step ends)"});
  if (k.samples_per_window % 2 != 0)
    problems.push_back({src, "continuum.samples_per_window", std::to_string(k.samples_per_window),
                        "must be even (Simpson's rule)"});
  if (d.wavelength_d > 0.0 &&
      c.system.width_d / d.wavelength_d <= 0.5 * static_cast<double>(std::max(c.sampling.nx, k.nx)) &&
      2.0 * std::round(c.system.width_d / d.wavelength_d) >= static_cast<double>(k.nx))
    problems.push_back({src, "continuum.nx", std::to_string(k.nx),
                        "must exceed 2 * width_d / wavelength_d to resolve the drive mode"});
  if (problems.empty()) plan_checks(c, src, problems);
  if (problems.empty()) {
    const auto der = derive(c);
    if (d.amplitude_d >= der.gap_d)
      problems.push_back({src, "drive.amplitude_d", format_real(d.amplitude_d),
                          "must be below the free gap " + format_real(der.gap_d) + " d"});
    if (2.0 * c.fit.wall_margin_d >= der.gap_d)
      problems.push_back({src, "fit.wall_margin_d", format_real(c.fit.wall_margin_d),
                          "must be below half the free gap " + format_real(der.gap_d) +
                              " d (the fit needs an interior)"});
  }
}

}  // namespace

std::int64_t fitted_sample_interval(const Case& c) {
  return c.dem.sample_interval > 0 ? c.dem.sample_interval : kWindowFitInterval;
}

std::int64_t sample_interval_for(const Case& c, std::int64_t steps_per_window) {
  if (c.dem.sample_interval > 0) return c.dem.sample_interval;
  for (const std::int64_t si : {16, 8})
    if (steps_per_window % si == 0) return si;
  return kWindowFitInterval;
}

double driven_steps_per_collision(const Case& c) {
  if (c.dem.steps_per_collision > 0.0) return c.dem.steps_per_collision;
  return c.contact.damping == DampingMode::clipped ? 25.0 : 50.0;
}

CaseDerived derive(const Case& c) {
  const Units u(c.system.diameter_mm, c.system.width_d, c.drive.reference_frequency_hz);
  const double p = c.system.polydispersity;
  // Radii uniform in R(1 +- p): <R^2> = R^2 (1 + p^2/3), <R^3> = R^3 (1 + p^2);
  // H = sum(pi R_i^2) / (L nu) in 2D, sum(4/3 pi R_i^3) / (L D nu) in 3D.
  const double n = static_cast<double>(c.system.particles);
  const bool slab = c.system.dimension == 3;
  const double solid = slab ? n * kPi / 6.0 * (1.0 + p * p) : n * kPi / 4.0 * (1.0 + p * p / 3.0);
  CaseDerived d{};
  d.gap_d = solid / (c.system.width_d * (slab ? c.system.depth_d : 1.0) * c.system.volume_fraction);
  d.height_L = c.continuum.height > 0.0 ? c.continuum.height : u.length_d_to_model(d.gap_d);
  d.omega = u.omega_model(c.drive.frequency_hz);
  d.k = u.k_model(c.drive.wavelength_d);
  d.mode = std::llround(u.mode_index(c.drive.wavelength_d));
  d.omega_tau = u.omega_dem(c.drive.frequency_hz);
  d.tau_seconds = u.tau_seconds();
  return d;
}

toml::table parse_toml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& err) {
    const auto& b = err.source().begin;
    throw InputError({{source + ":" + std::to_string(b.line) + ":" + std::to_string(b.column),
                       "", "", "not valid TOML: " + std::string(err.description())}});
  }
}

Case parse_case(std::string_view text, const std::string& source) {
  return parse_case_table(parse_toml(text, source), source);
}

std::string toml_value_text(const toml::node& n) { return node_text(n); }

Case parse_case_table(const toml::table& root, const std::string& source) {
  Case c;
  c.source = source;
  std::vector<Problem> problems;
  std::map<std::string, std::set<std::string>> known;
  for (const auto& e : schema()) known[e.section].insert(e.key);

  for (auto&& [section_key, section_node] : root) {
    const std::string section(section_key.str());
    if (!known.count(section)) {
      std::string list;
      for (auto& [s, _] : known) list += (list.empty() ? "" : ", ") + ("[" + s + "]");
      problems.push_back({source, "[" + section + "]", "", "unknown section; known: " + list});
      continue;
    }
    auto* table = section_node.as_table();
    if (!table) {
      problems.push_back({source, section, node_text(section_node), "must be a table [" + section + "]"});
      continue;
    }
    for (auto&& [key, node] : *table) {
      const std::string k(key.str());
      if (!known[section].count(k)) {
        std::string list;
        for (auto& kk : known[section]) list += (list.empty() ? "" : ", ") + kk;
        problems.push_back({source, section + "." + k, node_text(node),
                            "unknown key in [" + section + "]; known: " + list});
      }
    }
  }
  for (const auto& e : schema()) {
    const toml::node* n = root[e.section][e.key].node();
    if (!n) continue;
    if (auto rule = e.set(c, *n))
      problems.push_back({source, e.section + "." + e.key, node_text(*n), *rule});
  }
  if (problems.empty()) cross_checks(c, source, problems);
  if (!problems.empty()) throw InputError(std::move(problems));
  return c;
}

Case read_case(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw InputError({{file.string(), "", "", "is a directory, not a case file"}});
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError({{file.string(), "", "", "cannot open the case file"}});
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_case(ss.str(), file.string());
}

std::string to_toml(const Case& c) {
  std::ostringstream os;
  os << "# Fully resolved case, written by " << version_string() << "\n";
  os << "# source = " << c.source << "\n";
  std::string section;
  for (const auto& e : schema()) {
    if (e.section != section) {
      section = e.section;
      os << "\n[" << section << "]\n";
    }
    os << e.key << " = " << e.get(c) << "  # " << e.doc << "\n";
  }
  return os.str();
}

std::string case_digest(const Case& c) {
  // Of the keys and their values only: neither the version line nor the keys' descriptions,
  // so that rewording a description keeps every run's and packing's key; nor a key added later
  // while it is at its default, so that adding a key keeps them too.
  static const Case defaults{};
  std::string body;
  for (const auto& e : schema()) {
    const std::string v = e.get(c);
    if (e.added_later && v == e.get(defaults)) continue;
    body += e.section + "." + e.key + " = " + v + "\n";
  }
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char ch : body) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void write_resolved_case(const Case& c, const std::filesystem::path& dir) {
  write_file_atomic(dir / "case.resolved.toml", to_toml(c));
}

std::vector<CaseKeyDoc> case_key_docs() {
  const Case defaults;
  std::vector<CaseKeyDoc> rows;
  for (const auto& e : schema()) rows.push_back({e.section, e.key, e.get(defaults), e.doc});
  return rows;
}

}  // namespace granwave
