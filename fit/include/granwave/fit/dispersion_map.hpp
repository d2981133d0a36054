// The dispersion map of a study: measured complex wavenumbers q at several (omega, k), each
// with its error, against the damped wave's q(omega, k; c, D) (continuum/dispersion.hpp) for
// one c and a diffusivity that is constant, a power of omega, or a power of omega and of k.
// Fitted in q itself, each point weighted by its own errors (a study's: the ensemble's over
// seeds), so a point's residual reads in units of the error that covers another packing.
#pragma once

#include <complex>
#include <string>
#include <vector>

#include "granwave/fit/profile_fit.hpp"

namespace granwave::fit {

struct MapPoint {
  double omega = 0, k = 0;  // model units
  cplx q;
  double q_re_err = 0, q_im_err = 0;  // > 0
};

// D(omega, k) = D0 omega^beta (k / k_ref)^gamma, with beta = 0 and gamma = 0 fixed where the
// model has not them. k_ref is the geometric mean of the points' k.
enum class DiffusivityModel { constant, omega_power, omega_k_power };
std::string_view to_string(DiffusivityModel m);  // "constant", "omega^beta", "omega^beta k^gamma"

struct MapFit {
  DiffusivityModel model = DiffusivityModel::constant;
  FitSummary summary;  // chi2 in units of the points' errors; aic = chi2 + 2 p
  double c = 0, D0 = 0, beta = 0, gamma = 0, k_ref = 1;
  double c_err = 0, D0_err = 0, beta_err = 0, gamma_err = 0;  // from the errors of q
  // sqrt(reduced chi2) where above 1 (the points scatter beyond their errors), else 1: the
  // errors times this are the scaled ones.
  double misfit_scale = 1;
  std::vector<cplx> q_model;                    // at each point
  std::vector<double> residual_re, residual_im;  // (measured - model) / error, per point
};

// Which models the points can determine: omega_power needs two frequencies, omega_k_power
// also two wavenumbers, all of them > 0.
std::vector<DiffusivityModel> models_for(const std::vector<MapPoint>& points);

// InputError for fewer points than parameters, or a point with a non-positive error.
MapFit fit_dispersion_map(const std::vector<MapPoint>& points, DiffusivityModel model);

}  // namespace granwave::fit
