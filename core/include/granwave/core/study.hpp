// Study files: one base case, axes of case keys to sweep, and replicas over seeds, checked
// completely before any work starts (docs/studies.md).
//
//   [study]
//   base = "fig3.toml"   # a case file, relative to the study file
//   seeds = 4            # replicas per point: system.seed = the base's seed + 0 .. seeds-1
//   combine = "grid"     # "grid": every combination of the axes; "zip": their i-th values together
//   [sweep]
//   "drive.frequency_hz" = [15, 22.5, 30, 45, 60]
//   "drive.wavelength_d" = [250, 125, 62.5]
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "granwave/core/case.hpp"

namespace granwave {

struct StudyPoint {
  std::string name;  // "p00", "p01", ... in the order of the axes (the last axis fastest)
  std::vector<std::pair<std::string, std::string>> parameters;  // axis, its value as TOML text
  std::vector<Case> replicas;  // one per seed, each a whole validated case
};

struct Study {
  std::filesystem::path file, base;
  std::int64_t seeds = 1;
  bool zip = false;
  std::vector<std::string> axes;  // dotted case keys, in the file's order
  std::vector<StudyPoint> points;
  [[nodiscard]] std::size_t runs() const { return points.size() * static_cast<std::size_t>(seeds); }
};

// Whether `file` is a study file: TOML with a [study] table (a case file has none).
bool is_study_file(const std::filesystem::path& file);

// Reads and checks the study and every case it makes; every problem (an unknown key of
// [study], a base that is not a case, an axis that is not a case key, a value of the wrong
// type or out of its key's range, unequal axes under "zip") is collected into one InputError
// naming the study file, the axis and the value.
Study read_study(const std::filesystem::path& file);

}  // namespace granwave
