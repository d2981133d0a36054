// `granwave run` and `granwave report`: the paired case end to end (docs/physics.md §1, §9).
//
// One case, in OUT:
//   case.resolved.toml   the case as run
//   dem/                 granwave dem: fields.nc, dem.json, packing.gwp, final.gwp, snapshots
//   analysis/            granwave analyse of dem/fields.nc: profile_<field>.csv, spectrum.nc
//   fit/fit.json         plane and two-wave fits of the E and T profiles; the primary one
//   continuum/           the continuum solve with the primary fit's c, D in the DEM's strip,
//     analysis/            analysed and fitted like the DEM (closing the loop)
//   loop.json            continuum fit vs the c, D it was given
//   run.json             stages, wall times, the packing used
//   report.html, figures/*.png
// Every stage ends by writing its stage.json (with a hash of the case); a stage whose
// stage.json matches the case is not redone. The packing comes from a cache keyed by
// dem::packing_key, so all cases of a study that differ only in the drive share it.
//
// Several cases (files, or a folder of them) form a study: each case runs in OUT/<name>/,
// then one joint (c, D) fit over their E profiles goes to OUT/study.json and one report to
// OUT/report.html.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "granwave/core/case.hpp"

namespace granwave::app {

// The command line as given, for the logs (set by main).
inline std::string g_command_line;

struct RunOptions {
  std::filesystem::path out;            // empty: out/<case name> or out/<folder name>
  int threads = 0;                      // 0: every core
  bool resume = false;                  // also continue an interrupted preparation or DEM from its checkpoint
  std::filesystem::path packing_cache;  // empty: $GRANWAVE_CACHE or ~/.cache/granwave/packings
  std::filesystem::path packing;        // use this packing file instead of the cache
  bool report = true;
  bool dry_run = false;                 // print the runs and their cost, run nothing
  int jobs = 0;                         // a study's runs at once, each its own granwave process;
                                        // 0: as many as threads, one thread each, as memory allows
  int shard_index = 0, shard_count = 0; // --shard I/N: only the runs with index % N == I (0: all)
  bool gather = false;                  // run nothing: study.json from the finished runs, naming the rest
  bool drop_fields = false;             // remove each run's dem/fields.nc once its analysis is made
  std::optional<DemEngine> engine;      // --engine: every run's dem.engine, over its case's
};

// Returns the exit code (0, or 1 when a stage failed in a way that is not bad input).
int run_cases(const std::vector<std::filesystem::path>& case_files, const RunOptions& options);

// report.html and figures/*.png for a finished run or study directory (matplotlib through
// /usr/bin/python3 and the report script; $GRANWAVE_REPORT_SCRIPT overrides its location).
void make_report(const std::filesystem::path& dir);

// `granwave report DIR`: a study's folder (DIR/study-plan.json, written when the study starts)
// is gathered first: study.json made again from the runs finished so far, naming the others
// (shards or a job array still at work, or killed), then the report. Returns the exit code: 0
// when the study is complete, 1 when runs are missing (the report is made either way).
int report_dir(const std::filesystem::path& dir);

}  // namespace granwave::app
