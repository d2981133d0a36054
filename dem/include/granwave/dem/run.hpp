// `granwave prepare` and `granwave dem`: a case file -> a packing, and a packing -> the driven
// run's fields.nc, snapshots and dem.json (docs/physics.md §4-5).
#pragma once

#include <filesystem>
#include <functional>

#include "granwave/core/case.hpp"
#include "granwave/dem/engine.hpp"

namespace granwave::dem {

using Progress = std::function<bool(double fraction)>;  // false stops the run

// Everything the DEM derives from a case: coefficients, time step, drive in DEM units.
struct DemSettings {
  EngineParams params;
  double period = 0;                  // drive period [tau]
  std::int64_t steps_per_window = 0;  // a multiple of sample_interval
  std::int64_t steps_per_period = 0;
  std::int64_t sample_interval = 0;   // steps between samples (dem.sample_interval resolved)
  double omega = 0, k = 0, amplitude = 0;  // DEM units: 1/tau, 1/d, d
  double t_col_pair = 0, t_col_wall = 0;   // textbook contact times of the stiffest contacts [tau]
  double gamma_n_pair = 0, gamma_n_wall = 0;  // for the mean pair (mbar 1/2) and a wall contact (mbar 1) [1/tau]
  double e_pair = 0, e_wall = 0;       // restitution the integrator realises at dt (phase mean)
  double e_pair_exact = 0, e_wall_exact = 0;  // the same contacts in continuous time
};
// InputError (naming the key, value and bound) for a dt above the stable bound.
DemSettings dem_settings(const Case& c, const Packing& p);

// The part of a case that determines its packing: [system] (but the physical diameter),
// [contact], [preparation] (its skin_d as the packing case's dem.skin_d) and the preparation's
// step (preparation.steps_per_collision, or where that is 0 the driven run's dem.dt or
// steps_per_collision; never the driven run's skin_d); everything else at its default (the
// overlap guard too)
// (so the drive and the diameter, which set dt through the windows, do not change the packing). prepare_packing uses it, and
// packing_key hashes it: cases of one study that differ only in the drive share a packing.
Case packing_case(const Case& c);
std::string packing_key(const Case& c);  // 16 hex digits

// A preparation that can be interrupted and continued: with a checkpoint file it writes its
// state there every checkpoint_every steps and when progress asks it to stop (then
// throws RunError naming the file); with resume and that file present it continues from it
// (a file written for another packing case is an InputError), to a packing bitwise identical
// to an uninterrupted preparation's. Without resume a stale file is removed first; the file
// is removed when the packing is made.
inline constexpr std::int64_t kPrepareCheckpointSteps = 50'000;  // ~20 s at 40,000 disks
struct PrepareOptions {
  std::filesystem::path checkpoint;  // empty: none
  bool resume = false;
  std::int64_t checkpoint_every = kPrepareCheckpointSteps;  // steps between periodic checkpoints
  // preparation.engine = "lammps": LAMMPS' folder (its data file and log; on every rank's
  // file system), and whether LAMMPS runs on every rank of MPI_COMM_WORLD (granwave prepare
  // under mpiexec) or on this process alone (a packing a run prepares for its cache).
  std::filesystem::path lammps_dir;
  bool lammps_world = false;
};
Packing prepare_packing(const Case& c, int threads, const Progress& progress = {}, const PrepareOptions& options = {});

// The preparation's random start, the walls and the disks on a jittered lattice at
// preparation.initial_volume_fraction with the case's seed, and the top wall's height at the
// target volume fraction (for either engine's compression).
struct StartingPacking {
  Packing packing;
  double z_target = 0;
};
StartingPacking starting_packing(const Case& packing_case);
// preparation.engine = "lammps": the same start, compression and free relaxation through
// LAMMPS' library (no checkpoints: an interrupted one is prepared again); its packing's
// pressure and contacts measured under the case's law.
Packing prepare_packing_lammps(const Case& packing_case, const Progress& progress, const PrepareOptions& options);

// A packing read from a file that does not carry its state (a LAMMPS data file: pressure,
// contacts and kinetic energy 0) gets them measured under the case's contact law, from one
// force evaluation at its positions and velocities (no step): the pressure as the top wall's
// force per length, the contacts per mobile disk and the translational kinetic energy per
// disk. Only where pressure and contacts are both 0: a granwave packing keeps its own.
// Returns whether it measured them.
bool measure_packing(Packing& p, const Case& c);

struct DemRunOptions {
  std::int64_t steps = -1;  // exactly this many steps instead of the case's periods
  int threads = 1;
  bool resume = false;      // continue from OUT/checkpoint.bin (same case, same packing)
};

struct DemRunSummary {
  std::size_t particles = 0;
  std::int64_t steps = 0, windows = 0;
  std::int64_t resumed_at_step = 0;  // > 0: resumed there; wall_seconds is then this part's
  double wall_seconds = 0, particle_steps_per_second = 0;
  DemSettings settings;
  StepProfile profile;
};

// The run directory while a run is under way: packing.gwp (the start), frames.bin (the window
// means written so far, raw doubles), checkpoint.bin (the state at the last checkpoint, at a
// window boundary: engine state, the neighbour list's reference positions, the frame count).
// A run interrupted by SIGINT/SIGTERM writes a checkpoint before it stops; after kill -9 the
// last periodic one is used. --resume continues to a result bitwise identical to an
// uninterrupted run; fields.nc and final.gwp are written only when the run is complete.
DemRunSummary run_dem(const Case& c, const Packing& packing, const std::filesystem::path& out,
                      const DemRunOptions& options, const Progress& progress = {});
// This process's MPI rank for work on an engine: 0 for granwave's; for LAMMPS' (which runs on
// every rank of MPI_COMM_WORLD) the rank, MPI started here if nothing has (finalized at exit).
// Only rank 0 writes and prints. dem_rank: the case's driven run's.
int engine_rank(DemEngine engine);
inline int dem_rank(const Case& c) { return engine_rank(c.dem.engine); }
// Whether out holds a checkpoint of the case's engine to resume from (granwave's checkpoint.bin;
// LAMMPS' lammps/checkpoint.json, written after the restart file it names).
bool dem_checkpoint_exists(const Case& c, const std::filesystem::path& out);

}  // namespace granwave::dem
