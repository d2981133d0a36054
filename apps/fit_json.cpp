#include "fit_json.hpp"

#include <cmath>
#include <filesystem>

#include "granwave/core/profile.hpp"

namespace granwave::app {

nlohmann::json fit_json(const fit::ProfileFit& f, const fit::ProfileData& d, const fit::Reference& ref,
                        double c_star_material) {
  namespace gf = granwave::fit;
  using nlohmann::json;
  json j;
  j["model"] = gf::to_string(f.model);
  j["status"] = gf::to_string(f.summary.status);
  j["summary"] = gf::brief_report(f);
  j["message"] = f.summary.message;
  j["q"] = {{"re", f.q.real()}, {"im", f.q.imag()}};
  j["q_err"] = {{"re", f.q_re_err}, {"im", f.q_im_err}, {"correlation", f.q_corr}};
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  j["c"] = num(f.c);
  j["D"] = num(f.D);
  j["c_err"] = num(f.c_err);
  j["D_err"] = num(f.D_err);
  j["omega"] = d.omega;
  j["k"] = d.k;
  j["z_range"] = {d.z_min, d.z_max};
  j["points"] = d.z.size();
  j["weighted"] = d.weighted;
  j["error_scale"] = f.error_scale;
  j["misfit_scale"] = f.misfit_scale;
  j["c_err_scaled"] = num(f.c_err_scaled);
  j["D_err_scaled"] = num(f.D_err_scaled);
  j["residual"] = {{"chi2", f.summary.chi2}, {"dof", f.summary.dof},
                   {"reduced_chi2", f.summary.reduced_chi2}, {"aic", f.summary.aic}};
  j["iterations"] = f.summary.iterations;
  json amps = json::array();
  for (const auto& a : f.amplitudes) amps.push_back({{"re", a.real()}, {"im", a.imag()}});
  j["amplitudes"] = amps;
  if (f.inversion_ok) {
    const double cL = gf::spring_network_speed(ref);
    j["derived"] = {{"c_spring_network", cL},
                    {"c_over_c_spring_network", f.c / cL},
                    {"mean_free_path_spring_network_d", gf::mean_free_path(f.D, cL) * ref.width_d}};
    if (c_star_material > 0) {
      j["derived"]["c_star_material"] = c_star_material;
      j["derived"]["c_over_c_star_material"] = f.c / c_star_material;
      j["derived"]["mean_free_path_material_d"] = gf::mean_free_path(f.D, c_star_material) * ref.width_d;
    }
  }
  return j;
}

ProfileBlocks read_matching_blocks(const std::string& file, const Profile& profile, const std::string& profile_file) {
  auto blocks = read_profile_blocks_csv(file);
  check_blocks_match(blocks, file, profile, profile_file);
  return blocks;
}

nlohmann::json block_errors_json(const fit::BlockErrors& b, const std::string& file) {
  using nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  auto nums = [&](const std::vector<double>& v) {
    json a = json::array();
    for (const double x : v) a.push_back(num(x));
    return a;
  };
  return {{"method", "delete-one-block jackknife"},
          {"file", file},
          {"blocks", b.blocks},
          {"failed", b.failed},
          {"c_err", num(b.c_err)},
          {"D_err", num(b.D_err)},
          {"q_err", {{"re", num(b.q_re_err)}, {"im", num(b.q_im_err)}}},
          {"block_period", nums(b.block_period)},
          {"block_c", nums(b.block_c)},
          {"block_D", nums(b.block_D)},
          {"c_trend_per_period", num(b.c_trend)},
          {"c_trend_err", num(b.c_trend_err)},
          {"c_trend_t", num(b.c_trend_t())},
          {"D_trend_per_period", num(b.D_trend)},
          {"D_trend_err", num(b.D_trend_err)},
          {"D_trend_t", num(b.D_trend_t())}};
}

std::optional<fit::JointBlockErrors> joint_block_errors_of(const std::vector<std::string>& files,
                                                           const std::vector<fit::ProfileData>& data, fit::Model model,
                                                           bool d_power) {
  std::vector<Profile> profiles;
  std::vector<ProfileBlocks> blocks;
  std::vector<double> lo, hi;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const auto bfile = blocks_file_for(files[i]);
    if (!std::filesystem::exists(bfile)) return std::nullopt;
    profiles.push_back(read_profile_csv(files[i]));
    blocks.push_back(read_matching_blocks(bfile.string(), profiles.back(), files[i]));
    lo.push_back(data[i].z_min);
    hi.push_back(data[i].z_max);
  }
  return fit::joint_block_errors(profiles, blocks, files, lo, hi, model, d_power);
}

nlohmann::json joint_block_errors_json(const fit::JointBlockErrors& je, bool d_power, const std::string& d_name) {
  using nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json j{{"method", "delete-one-block jackknife, block b of every profile left out together"},
         {"blocks", je.blocks},
         {"failed", je.failed},
         {"c_err", num(je.c_err)},
         {d_name + "_err", num(je.D_err)}};
  if (d_power) j["beta_err"] = num(je.beta_err);
  if (!je.ok) j["message"] = je.message;
  return j;
}

}  // namespace granwave::app
