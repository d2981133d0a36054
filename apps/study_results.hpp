// What a study file's runs give together (study.json's "points", "sweep" and
// "dispersion_map"; docs/studies.md): each point's ensemble over its replicas, with the error
// that covers another packing, and its replicas' mean profile; for one axis, the quantities
// against it; for a map over the drive's frequency and wavelength, the measured q against the
// damped wave with one (c, D) and with D(omega, k).
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "granwave/core/case.hpp"
#include "granwave/core/study.hpp"
#include "granwave/fit/profile_fit.hpp"

namespace granwave::app {

// One finished run of a study file, as the runner has it.
struct ReplicaResult {
  std::size_t point = 0;
  std::filesystem::path dir, e_profile;  // its folder (run.json, analysis/analysis.json) and E profile
  const Case* c = nullptr;
  std::optional<fit::ProfileFit> primary;  // its primary E fit, where that gave a (c, D)
  const fit::ProfileData* data = nullptr;  // the points of that fit; null where there is no profile
};

// study.json's "points" (always), "sweep" (one axis) and "dispersion_map" (every axis a drive
// frequency or wavelength, two points or more). Mean profiles go to OUT/points/<point>/.
nlohmann::json study_results_json(const Study& study, const std::vector<ReplicaResult>& runs,
                                  const std::filesystem::path& out);

}  // namespace granwave::app
