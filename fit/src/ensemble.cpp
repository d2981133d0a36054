#include "granwave/fit/ensemble.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "granwave/core/errors.hpp"

namespace granwave::fit {

namespace {
// The two-sided 68.27 % quantile of Student's t with `dof` degrees of freedom: tabulated to
// 30 (to 1e-3), then its expansion 1 + (1 + z^2) / (4 dof) at z = 1 (within 1e-3 from 30 on).
double t68_quantile(std::size_t dof) {
  static const double table[] = {0,     1.837, 1.321, 1.197, 1.142, 1.111, 1.091, 1.077, 1.067, 1.059, 1.053,
                                 1.048, 1.044, 1.040, 1.037, 1.035, 1.033, 1.031, 1.029, 1.027, 1.026,
                                 1.025, 1.024, 1.023, 1.022, 1.021, 1.020, 1.020, 1.019, 1.018, 1.018};
  if (dof < std::size(table)) return table[dof];
  return 1.0 + 0.5 / static_cast<double>(dof);
}
}  // namespace

double jackknife_error(const std::vector<double>& t) {
  const auto B = static_cast<double>(t.size());
  double m = 0, v = 0;
  for (const double x : t) m += x / B;
  for (const double x : t) v += (x - m) * (x - m);
  return std::sqrt(v * (B - 1.0) / B);
}

Ensemble ensemble(const std::vector<double>& values) {
  Ensemble e;
  double sum = 0;
  for (const double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++e.n;
    }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (e.n == 0) return {0, nan, nan, nan};
  e.mean = sum / static_cast<double>(e.n);
  if (e.n < 2) {
    e.standard_error = e.t68 = nan;
    return e;
  }
  double ss = 0;
  for (const double v : values)
    if (std::isfinite(v)) ss += (v - e.mean) * (v - e.mean);
  e.standard_error = std::sqrt(ss / static_cast<double>(e.n - 1) / static_cast<double>(e.n));
  e.t68 = t68_quantile(e.n - 1);
  return e;
}

namespace {
// The mean of `use` (indices into r) on r[0]'s points; weights left to the caller.
ProfileData mean_of(const std::vector<ProfileData>& r, const std::vector<std::size_t>& use) {
  ProfileData m = r[use[0]];
  for (std::size_t i = 0; i < m.z.size(); ++i) {
    cplx sum = 0;
    for (const auto u : use) sum += r[u].p[i];
    m.p[i] = sum / static_cast<double>(use.size());
  }
  return m;
}
}  // namespace

// r's profile at height z, linear between its points (z inside its range).
cplx at_height(const ProfileData& r, double z) {
  const auto it = std::lower_bound(r.z.begin(), r.z.end(), z);
  const auto j = static_cast<std::size_t>(it - r.z.begin());
  if (j < r.z.size() && r.z[j] == z) return r.p[j];
  const double t = (z - r.z[j - 1]) / (r.z[j] - r.z[j - 1]);
  return (1.0 - t) * r.p[j - 1] + t * r.p[j];
}

MeanProfileFit fit_mean_profile(const std::vector<ProfileData>& given, const std::vector<std::string>& names,
                                Model model) {
  const std::size_t n = given.size();
  if (n < 2)
    throw InputError({{names.empty() ? "ensemble" : names[0], "replicas", std::to_string(n),
                       "a mean profile with errors from the replicas' scatter needs at least 2"}});
  // Each packing has its own height, so its cells lie at its own z: the replicas are read on
  // the first one's heights inside the range all of them cover, linearly between their points
  // (cells a small fraction of a wavelength apart).
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    if (given[i].omega != given[0].omega || given[i].k != given[0].k)
      throw InputError({{names[i], "omega, k", "", "must be those of " + names[0] + " (the replicas of one point share their drive)"}});
    if (given[i].z.size() < 2) throw InputError({{names[i], "z", "", "needs at least 2 points"}});
    lo = std::max(lo, given[i].z.front());
    hi = std::min(hi, given[i].z.back());
  }
  std::vector<ProfileData> r(n, given[0]);
  r[0].z.clear(), r[0].p.clear(), r[0].w.clear();
  for (std::size_t j = 0; j < given[0].z.size(); ++j)
    if (given[0].z[j] >= lo && given[0].z[j] <= hi) {
      r[0].z.push_back(given[0].z[j]);
      r[0].p.push_back(given[0].p[j]);
      r[0].w.push_back(given[0].w[j]);
    }
  if (r[0].z.size() < 5)
    throw InputError({{names[0], "z", "", "the replicas' heights overlap on " + std::to_string(r[0].z.size()) +
                                              " of its points; a mean profile needs at least 5"}});
  r[0].z_min = r[0].z.front(), r[0].z_max = r[0].z.back();
  for (std::size_t i = 1; i < n; ++i) {
    r[i] = r[0];
    for (std::size_t j = 0; j < r[0].z.size(); ++j) r[i].p[j] = at_height(given[i], r[0].z[j]);
  }
  MeanProfileFit out;
  out.replicas = n;
  std::vector<std::size_t> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = i;
  out.mean = mean_of(r, all);
  out.mean.weighted = true;
  for (std::size_t j = 0; j < out.mean.z.size(); ++j) {
    double ss = 0;
    for (const auto& x : r) ss += std::norm(x.p[j] - out.mean.p[j]);  // both parts: 2 (n - 1) dof
    const double se = std::sqrt(ss / (2.0 * static_cast<double>(n - 1)) / static_cast<double>(n));
    // Replicas identical at a height (a noise-free source) give it no error: weigh it as the
    // smallest nonzero error does rather than divide by zero.
    out.mean.w[j] = se;
  }
  double smallest = std::numeric_limits<double>::infinity();
  for (const double se : out.mean.w)
    if (se > 0) smallest = std::min(smallest, se);
  for (auto& w : out.mean.w) w = 1.0 / (w > 0 ? w : (std::isfinite(smallest) ? smallest : 1.0));
  out.mean.name = "mean of " + std::to_string(n) + " replicas";
  out.fit = fit_profile(out.mean, model);
  out.t68 = ensemble(std::vector<double>(n, 0.0)).t68;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.c_err = out.D_err = out.q_re_err = out.q_im_err = nan;
  if (!out.fit.summary.converged() || !out.fit.inversion_ok) return out;
  std::vector<double> c, D, qr, qi;
  for (std::size_t leave = 0; leave < n; ++leave) {
    std::vector<std::size_t> use;
    for (std::size_t i = 0; i < n; ++i)
      if (i != leave) use.push_back(i);
    ProfileData d = mean_of(r, use);
    d.w = out.mean.w;
    d.weighted = true;
    const auto f = fit_profile(d, model);
    if (!f.summary.converged() || !f.inversion_ok) continue;
    c.push_back(f.c), D.push_back(f.D), qr.push_back(f.q.real()), qi.push_back(f.q.imag());
  }
  out.jackknife_fits = c.size();
  if (c.size() != n) return out;  // a leave-one-out fit failed: no error rather than a biased one
  out.c_err = jackknife_error(c), out.D_err = jackknife_error(D);
  out.q_re_err = jackknife_error(qr), out.q_im_err = jackknife_error(qi);
  return out;
}

}  // namespace granwave::fit
