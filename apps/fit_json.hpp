// The JSON form of a profile fit, shared by `granwave fit` and `granwave run`.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>

#include "granwave/core/profile.hpp"
#include "granwave/fit/derived.hpp"
#include "granwave/fit/profile_fit.hpp"

namespace granwave::app {

// q, c, D with errors, the residual, the amplitudes and the derived c / c_L (and c / c*
// when c_star_material > 0), l.
nlohmann::json fit_json(const fit::ProfileFit& f, const fit::ProfileData& d, const fit::Reference& ref,
                        double c_star_material = 0);

// The block profiles in `file`, checked to belong to `profile` (read from `profile_file`):
// InputError naming both otherwise.
ProfileBlocks read_matching_blocks(const std::string& file, const Profile& profile, const std::string& profile_file);

// The jackknife block errors (fit.json's "block_errors"): c, D and q errors, each block's c
// and D (pseudo-values), their trends over the run; `file` is the block profiles' file.
nlohmann::json block_errors_json(const fit::BlockErrors& b, const std::string& file);

// The joint fit's jackknife where every profile in `files` has its block profiles beside it
// (profile_<field>_blocks.csv); none where one lacks them. `data` are the joint fit's points
// of each profile.
std::optional<fit::JointBlockErrors> joint_block_errors_of(const std::vector<std::string>& files,
                                                           const std::vector<fit::ProfileData>& data, fit::Model model,
                                                           bool d_power);
// Its JSON (a joint fit's "block_errors"); `d_name` names D's error key ("D", or "D0" for the
// fit with D = D0 omega^beta, which also gets beta_err).
nlohmann::json joint_block_errors_json(const fit::JointBlockErrors& je, bool d_power, const std::string& d_name);

}  // namespace granwave::app
