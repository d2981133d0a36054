// The choices that several modules share, one enum per concept: the case file names them, the
// DEM engine and the fitter act on them.
#pragma once

#include <string_view>

namespace granwave {

// The contact's normal damping (docs/physics.md §3): clipped (F_n >= 0, the restitution exact
// for the clipped contact) or textbook (F_n may turn attractive; LAMMPS' default).
enum class DampingMode { clipped, textbook };
// The profile model of a fit (docs/physics.md §8): one plane wave, or it and its reflection.
enum class FitModel { plane, two_wave };

std::string_view to_string(DampingMode d);  // "clipped", "textbook"
std::string_view to_string(FitModel m);     // "plane", "two-wave"

}  // namespace granwave
