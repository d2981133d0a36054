// A point of a study over seeds: its replicas' c, D and q combined into one estimate whose
// error is their scatter, the error that covers another packing (docs/studies.md).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "granwave/fit/profile_fit.hpp"

namespace granwave::fit {

// The mean of n values and its standard error sd / sqrt(n) (sd with n - 1), NaN where n < 2:
// one replica says nothing of the scatter between packings. With few replicas mean ± 1
// standard error covers the truth less often than 68 % (Student's t: 61 % at n = 4, 65 % at
// n = 8); `t68` is the factor that makes it a 68 % interval for that n.
struct Ensemble {
  std::size_t n = 0;
  double mean = 0, standard_error = 0, t68 = 0;
};
Ensemble ensemble(const std::vector<double>& values);

// The delete-one jackknife standard error of leave-one-out estimates t (NaN if any is):
// sqrt((n - 1)/n sum (t_i - mean)^2). Block errors (over a run's blocks) and the mean
// profile's error (over a point's replicas) both take it.
double jackknife_error(const std::vector<double>& t);

// A point's replicas' mean profile fitted as one profile. P(z) is the replicas' mean and each
// height's weight 1/sigma its standard error over them (sd/sqrt(n) of the real and imaginary
// parts pooled, sd with n - 1). The fit's own errors take the heights as independent; another
// packing moves the whole profile together, so they understate the scatter. The error that
// covers another packing is the jackknife over the replicas: the mean of the n - 1 others
// fitted with the same weights, var = (n - 1)/n sum (theta_i - mean)^2.
struct MeanProfileFit {
  std::size_t replicas = 0;
  ProfileData mean;  // the mean profile on the replicas' points, as fitted
  ProfileFit fit;
  double c_err = 0, D_err = 0, q_re_err = 0, q_im_err = 0;  // jackknife over the replicas
  std::size_t jackknife_fits = 0;  // leave-one-out fits that gave a (c, D); all n or no errors
  double t68 = 0;                  // as Ensemble's, for n replicas
};
// Each packing's cells lie at its own heights: the replicas are read on the first one's points
// inside the range all cover, linearly between their own. InputError for fewer than 2
// replicas, another omega or k, or fewer than 5 common points; `names` name them.
MeanProfileFit fit_mean_profile(const std::vector<ProfileData>& replicas, const std::vector<std::string>& names,
                                Model model);

}  // namespace granwave::fit
