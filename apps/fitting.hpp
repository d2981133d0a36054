// The fits `granwave fit` and `granwave run` make of a profile, as typed results: the points
// they use, both models on those points, the model the AIC prefers, and the jackknife over the
// profile's blocks where there is a (c, D) to take it of. JSON only where a file is written
// (fit_json.hpp).
#pragma once

#include <optional>
#include <string>

#include "granwave/core/case.hpp"
#include "granwave/core/profile.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/profile_fit.hpp"

namespace granwave::app {

// The points of `p` (read from `where`) with z at least margin_d [d] from each wall (the
// profile's ends), in a strip of width width_d [d].
fit::ProfileData fit_points(const Profile& p, const std::string& where, double margin_d, double width_d,
                            fit::Model model);

// What the derived quantities (c/c_L, l) of a case's fits take from the case.
fit::Reference reference(const Case& c);

// Whether a fit gave a (c, D): the jackknife and the continuum stage need one.
bool has_c_and_D(const fit::ProfileFit& f);

// The model the AIC prefers of two fits to the same points (two-wave where it is lower).
fit::Model preferred_model(const fit::ProfileFit& plane, const fit::ProfileFit& two_wave);

struct ModelFit {
  fit::ProfileData data;
  fit::ProfileFit fit;
  std::optional<fit::BlockErrors> blocks;  // where the profile has blocks and the fit a (c, D)
};

// Both models fitted to one profile on the same points.
struct ProfileFits {
  std::string blocks_file;  // where the blocks were read from; empty for none
  ModelFit plane, two_wave;
  fit::Model preferred = fit::Model::two_wave;
  [[nodiscard]] const ModelFit& of(fit::Model m) const { return m == fit::Model::plane ? plane : two_wave; }
};

// `blocks`: the profile's block profiles (checked to match), read from blocks_file, or none.
ProfileFits fit_both_models(const Profile& profile, const std::string& where,
                            const std::optional<ProfileBlocks>& blocks, const std::string& blocks_file,
                            double margin_d, double width_d);

// The drift warning of a fit's jackknife: the quantities ("c", "D") whose trend over the run
// exceeds 3 of its errors, with their t; empty where there is none or no jackknife.
std::string drift_warning(const ModelFit& f);

}  // namespace granwave::app
