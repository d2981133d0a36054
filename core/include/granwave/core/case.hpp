// A case file (TOML) describes one case completely. This header holds the typed options,
// one plain struct per concern with its documented defaults, and the reader/writer.
//
// Units: the case file speaks the letter's units (lengths in mean diameters d, frequencies in
// Hz, a physical diameter in mm), except [continuum], whose c, D, amplitude and height are in
// the model units of the letter (length L, time 1/omega_p). See docs/case-files.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "granwave/core/models.hpp"

namespace granwave {

enum class TopBoundary { dirichlet, neumann, absorbing };
enum class ContinuumMethod { time, frequency };
// The time-domain integrator: fixed-step or adaptive explicit ERK, or fixed-step IMEX ARK (the
// z-coupling implicit, solved exactly per column; the x-coupling explicit).
enum class Integrator { fixed, adaptive, imex };
// How the preparation relaxes the compressed packing: free dynamics (contact damping only),
// or FIRE's velocity mixing and freezes while the kinetic energy is above the threshold
// (dem/src/prepare.cpp).
enum class Relaxation { dynamics, fire };
// The driven run's engine: granwave's own, or LAMMPS through its library (dem/src/lammps_run.cpp,
// where the build found liblammps-dev).
enum class DemEngine { granwave, lammps };

std::string_view to_string(TopBoundary b);
std::string_view to_string(Relaxation r);
std::string_view to_string(DemEngine e);
std::string_view to_string(ContinuumMethod m);
std::string_view to_string(Integrator i);

struct SystemOptions {
  std::int64_t particles = 40000;  // number of mobile disks, >= 1
  double width_d = 250.0;          // strip width L [d], > 0
  double volume_fraction = 0.9;    // target nu between the walls' inner envelopes, (0, 0.95]
  double polydispersity = 0.05;    // radii uniform in mean*(1 +- polydispersity), [0, 0.5)
  std::int64_t seed = 1;           // random seed of the initial configuration, >= 0
  double diameter_mm = 6.0;        // physical mean diameter d_phys [mm], > 0
  // 3: spheres in a slab periodic in x and y (depth_d deep), through LAMMPS only; 2: disks.
  std::int64_t dimension = 2;
  double depth_d = 10.0;  // the slab's depth in y [d] (dimension 3), a whole number >= 3
};

struct DriveOptions {
  double amplitude_d = 0.6;              // wall displacement amplitude A [d], > 0
  double frequency_hz = 30.0;            // drive frequency f [Hz], > 0
  double wavelength_d = 250.0;           // lambda [d]; 0 = flat piston (k = 0)
  double reference_frequency_hz = 30.0;  // f_p of the model time unit 1/(2 pi f_p) [Hz], > 0
  std::int64_t periods = 200;            // driven periods of the DEM run, >= 1
  std::int64_t discard_periods = 10;     // transient periods left out of the analysis
};

struct SamplingOptions {
  std::int64_t nx = 64;                  // cells across the strip, >= 4
  std::int64_t nz = 64;                  // cells between the walls, >= 4
  std::int64_t windows_per_period = 16;  // time windows per drive period, >= 4
  std::int64_t blocks = 8;               // blocks of periods for standard errors, >= 2
};

struct ContinuumOptions {
  double c = 0.025;          // propagation speed [L omega_p], > 0
  double D = 0.01;           // diffusivity [L^2 omega_p], > 0
  double amplitude = 1.0;    // drive amplitude at z = 0 (the equation is linear), > 0
  double height = 0.0;       // strip height [L]; 0 = the DEM strip's free gap H / L
  std::int64_t nx = 64;      // grid intervals in x (periodic), >= 4
  std::int64_t nz = 960;     // grid intervals in z, >= 4
  TopBoundary top_boundary = TopBoundary::dirichlet;
  ContinuumMethod method = ContinuumMethod::time;
  std::int64_t periods = 50;          // time domain: periods integrated from rest, >= 1
  std::int64_t discard_periods = 42;  // time domain: transient periods not projected
  Integrator integrator = Integrator::imex;
  std::int64_t steps_per_period = 0;   // imex, fixed: steps per period; 0 = 12 (imex), the CFL limit's (fixed)
  double cfl = 0.9;                    // fixed, auto step: fraction of the ERK stability limit
  std::int64_t samples_per_window = 8;  // adaptive: Simpson samples per window (even)
  double rtol = 1e-9;                  // adaptive: relative tolerance
  double atol = 1e-12;                 // adaptive: absolute tolerance (amplitude units)
};

struct ContactOptions {
  double kn = 4000.0;          // normal stiffness [m g / d], > 0
  double en = 0.9;             // restitution, mobile-mobile, (0, 1]
  double mu = 0.1;             // Coulomb friction, mobile-mobile, >= 0
  double gt_over_gn = 0.5;     // gamma_t / gamma_n, mobile-mobile, >= 0
  double wall_en = 0.1;        // restitution of any contact with a wall disk
  double wall_mu = 0.9;        // friction of any contact with a wall disk
  double wall_gt_over_gn = 0.5;
  DampingMode damping = DampingMode::clipped;  // docs/physics.md §3
};

struct DemOptions {
  double dt = 0.0;               // time step [tau]; 0 = t_col/steps_per_collision, fitted to windows
  // Auto dt: steps per shortest textbook contact time; 0 = the damping law's validated value
  // (driven_steps_per_collision).
  double steps_per_collision = 0;
  double skin_d = 0.5;           // Verlet skin of the driven run [d]
  double max_overlap_d = 0.2;    // sanity guard: a larger overlap stops the run [d]
  // Steps between samples inside a window (must divide it); 0 = auto (sample_interval_for).
  std::int64_t sample_interval = 0;
  std::int64_t checkpoint_periods = 10;  // periods between checkpoints; 0 = none
  double snapshot_period = 0.25; // drive periods after the start of the first snapshot; < 0 = none
  std::int64_t snapshot_every_periods = 0;  // later snapshots every N periods; 0 = none
  std::int64_t dump_interval = 0;  // steps between LAMMPS text dump frames (dem/dump/); 0 = none
  DemEngine engine = DemEngine::granwave;  // the driven run's engine
};

struct PreparationOptions {
  double initial_volume_fraction = 0.6;  // random start, (0, 0.75]
  double compression_speed_d = 0.05;     // top-wall speed [d / tau], > 0
  double relax_ke = 1e-7;                // stop relaxing below this translational KE per disk [m g d]
  double max_relax_time = 2000;          // give up relaxing after this time [tau]
  double skin_d = 0.25;                  // Verlet skin during the preparation [d]
  // The preparation's own step, t_col / this; 0: the driven run's (dem.dt or
  // dem.steps_per_collision). Lets the driven run's step change with the packing kept.
  double steps_per_collision = 50;
  // The relaxation's own step, t_col / this; 0: the compression's (steps_per_collision above).
  double relax_steps_per_collision = 0;
  Relaxation relaxation = Relaxation::dynamics;
  // The preparation's engine: granwave's own, or LAMMPS through its library (the same random
  // start, compression and free relaxation; dem/src/lammps_prepare.cpp). Part of the packing
  // key: the two engines' packings are two realisations.
  DemEngine engine = DemEngine::granwave;
};

struct FitOptions {
  FitModel model = FitModel::two_wave;  // the fit whose c, D drive the continuum stage of `run`
  double wall_margin_d = 5.0;           // fit z-range: leave out this much next to each wall [d]
};

struct Case {
  std::string source = "<defaults>";  // file the case came from (for messages)
  SystemOptions system;
  DriveOptions drive;
  SamplingOptions sampling;
  ContinuumOptions continuum;
  ContactOptions contact;
  DemOptions dem;
  PreparationOptions preparation;
  FitOptions fit;
};

// Values derived once from a validated case; never stored beside the inputs.
struct CaseDerived {
  double gap_d;         // expected free gap H between the walls' inner envelopes [d]
  double height_L;      // continuum strip height [L] (continuum.height or gap_d / width_d)
  double omega;         // drive angular frequency [omega_p]
  double k;             // drive wavenumber 2 pi L / lambda [1/L]
  std::int64_t mode;    // x Fourier index L / lambda (0 for the piston)
  double omega_tau;     // drive angular frequency in DEM units [1/tau]
  double tau_seconds;   // DEM time unit [s]
};
CaseDerived derive(const Case& c);

// The driven run's steps per contact time: dem.steps_per_collision where given, else the
// largest that keeps the damping law's two-disk and wall restitution within 1e-3 of its target
// (tests/test_dem.cpp): 25 for the clipped law, whose gamma_n is calibrated at the step, and 50
// for the textbook law, whose wall restitution is off by more at 25.
double driven_steps_per_collision(const Case& c);

// The sampling interval that auto (dem.sample_interval = 0) fits a window's steps to, and that
// a packing's preparation step is always fitted to: the interval's default before auto.
inline constexpr std::int64_t kWindowFitInterval = 4;
// The interval the window's steps are fitted to: dem.sample_interval where given, else
// kWindowFitInterval.
std::int64_t fitted_sample_interval(const Case& c);
// The steps between samples for a window of `steps_per_window` steps (fitted to
// fitted_sample_interval): dem.sample_interval where given; auto (0): the largest of 16, 8 and
// 4 that divides it, so the step is the one a sample every 4 steps gives and only the samples
// thin out (the evidence that this leaves c and D where they were: docs/results.md).
std::int64_t sample_interval_for(const Case& c, std::int64_t steps_per_window);

// A particle's mass in DEM units, m = rho d^dimension with the density that gives the unit
// diameter's particle m = 1: a disk's d^2, a sphere's d^3 (system.dimension).
inline double particle_mass(std::int64_t dimension, double radius) {
  const double d = 2.0 * radius;
  return dimension == 3 ? d * d * d : d * d;
}

// Parse and validate; every problem is collected and thrown as one InputError.
Case parse_case(std::string_view toml_text, const std::string& source_name);
Case read_case(const std::filesystem::path& file);

// The fully resolved case as TOML (every key, with the program version in a comment).
std::string to_toml(const Case& c);
// 16 hex digits identifying the case's values (FNV-1a of to_toml without its version line):
// equal for cases that resolve to the same parameters.
std::string case_digest(const Case& c);
// Writes DIR/case.resolved.toml atomically.
void write_resolved_case(const Case& c, const std::filesystem::path& dir);

// One row per key: section, key, default value, documentation. Source of docs/case-files.md.
struct CaseKeyDoc {
  std::string section, key, default_value, doc;
};
std::vector<CaseKeyDoc> case_key_docs();

}  // namespace granwave
