// `granwave continuum`: one case file -> the continuum solve -> fields.nc, profile_E.csv,
// continuum.json and case.resolved.toml in the output directory.
#pragma once

#include <filesystem>

#include "granwave/core/case.hpp"
#include "granwave/continuum/solver.hpp"

namespace granwave::continuum {

StripProblem problem_from_case(const Case& c);
TimeOptions time_options_from_case(const Case& c);

struct RunResult {
  StripProblem problem;
  Solution solution;
  double error_vs_exact = 0.0;  // relative L2 distance of P(z) from the exact strip mode
  std::filesystem::path fields_file, profile_file, summary_file;
};

// Collective over `comm` (world: every rank of PETSC_COMM_WORLD, files written by rank 0;
// self: this rank alone, as a study's run on one of the ranks it is spread over).
RunResult run_continuum_case(const Case& c, const std::filesystem::path& out_dir,
                             const Progress& progress = {}, Communicator comm = Communicator::world);

}  // namespace granwave::continuum
