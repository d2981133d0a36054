// What the driven run's two engines and the dump reader share (run.cpp, lammps_run.cpp, dump.cpp).
#pragma once

#include <cmath>
#include <cstdint>

#include "granwave/core/case.hpp"
#include "granwave/core/fields.hpp"
#include "granwave/dem/run.hpp"

namespace granwave::dem {

// x brought into the periodic strip [0, L) (another code's atom, or LAMMPS' between its
// rebuilds, may sit just outside it; fmod's L - epsilon + rounding may give L itself: 0).
inline double wrap_periodic(double x, double L) {
  double w = std::fmod(x, L);
  if (w < 0) w += L;
  return w < L ? w : 0.0;
}

// InputError where the packing cannot be driven by the case (its width, the drive's amplitude
// against its gap).
void check_dem_run(const Case& c, const Packing& packing, const DemSettings& settings);
// The run's steps (the case's periods, or --steps); InputError below one window.
std::int64_t dem_total_steps(const Case& c, const DemSettings& settings, const DemRunOptions& opt);
// fields.nc's layout: cells between the wall rows' inner envelopes at rest, the windows'
// times at their samples' mean time, the attributes the analysis reads.
FieldsLayout dem_fields_layout(const Case& c, const Packing& packing, const DemSettings& settings, std::int64_t windows);
// The driven run through LAMMPS' library (dem.engine = "lammps"); without it in the build,
// InputError naming the key and how to enable it.
DemRunSummary run_dem_lammps(const Case& c, const Packing& packing, const std::filesystem::path& out,
                             const DemRunOptions& opt, const Progress& progress);

}  // namespace granwave::dem
