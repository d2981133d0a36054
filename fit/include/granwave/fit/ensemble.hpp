// A point of a study over seeds: its replicas' c, D and q combined into one estimate whose
// error is their scatter, the error that covers another packing (docs/studies.md).
#pragma once

#include <cstddef>
#include <vector>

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

}  // namespace granwave::fit
