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

// The jackknife block errors (fit.json's "block_errors"): c, D and q errors, each block's c
// and D (pseudo-values), their trends over the run; `file` is the block profiles' file.
nlohmann::json block_errors_json(const fit::BlockErrors& b, const std::string& file);

}  // namespace granwave::app
