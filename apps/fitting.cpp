#include "fitting.hpp"

#include <cmath>

namespace granwave::app {

fit::ProfileData fit_points(const Profile& p, const std::string& where, double margin_d, double width_d,
                            fit::Model model) {
  const double margin = margin_d / width_d;
  return fit::select_points(p, where, p.z.front() + margin, p.z.back() - margin, model);
}

fit::Reference reference(const Case& c) {
  fit::Reference r;
  r.width_d = c.system.width_d;
  r.diameter_mm = c.system.diameter_mm;
  r.reference_frequency_hz = c.drive.reference_frequency_hz;
  r.kn = c.contact.kn;
  r.dimension = static_cast<int>(c.system.dimension);
  return r;
}

bool has_c_and_D(const fit::ProfileFit& f) {
  return f.summary.converged() && f.inversion_ok && std::isfinite(f.c) && std::isfinite(f.D);
}

fit::Model preferred_model(const fit::ProfileFit& plane, const fit::ProfileFit& two_wave) {
  return two_wave.summary.aic < plane.summary.aic ? fit::Model::two_wave : fit::Model::plane;
}

ProfileFits fit_both_models(const Profile& profile, const std::string& where,
                            const std::optional<ProfileBlocks>& blocks, const std::string& blocks_file,
                            double margin_d, double width_d) {
  ProfileFits r;
  if (blocks) r.blocks_file = blocks_file;
  for (const auto m : {fit::Model::plane, fit::Model::two_wave}) {
    ModelFit& mf = m == fit::Model::plane ? r.plane : r.two_wave;
    mf.data = fit_points(profile, where, margin_d, width_d, m);
    mf.fit = fit::fit_profile(mf.data, m);
    if (blocks && has_c_and_D(mf.fit))
      mf.blocks = fit::block_errors(profile, *blocks, where, mf.data.z_min, mf.data.z_max, m);
  }
  r.preferred = preferred_model(r.plane.fit, r.two_wave.fit);
  return r;
}

std::string drift_warning(const ModelFit& f) {
  if (!f.blocks) return {};
  std::string w;
  for (const auto& [name, t] : {std::pair{"c", f.blocks->c_trend_t()}, std::pair{"D", f.blocks->D_trend_t()}})
    if (std::isfinite(t) && std::abs(t) > 3.0)
      w += std::string(w.empty() ? "" : "; ") + name + " drifts over the run (t = " +
           format_number(std::round(t * 10) / 10) + " over its blocks)";
  return w;
}

}  // namespace granwave::app
