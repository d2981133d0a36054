// The JSON form of a profile fit, shared by `granwave fit` and `granwave run`.
#pragma once

#include <nlohmann/json.hpp>

#include "granwave/fit/derived.hpp"
#include "granwave/fit/profile_fit.hpp"

namespace granwave::app {

// q, c, D with errors, the residual, the amplitudes and the derived c / c_L (and c / c*
// when c_star_material > 0), l.
nlohmann::json fit_json(const fit::ProfileFit& f, const fit::ProfileData& d, const fit::Reference& ref,
                        double c_star_material = 0);

}  // namespace granwave::app
