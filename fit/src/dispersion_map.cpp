// The dispersion map fit (see dispersion_map.hpp).
#include "granwave/fit/dispersion_map.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/NumericalDiff>
#include <unsupported/Eigen/LevenbergMarquardt>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/core/errors.hpp"

namespace granwave::fit {

std::string_view to_string(DiffusivityModel m) {
  switch (m) {
    case DiffusivityModel::constant: return "constant";
    case DiffusivityModel::omega_power: return "omega^beta";
    case DiffusivityModel::omega_k_power: return "omega^beta k^gamma";
  }
  return "?";
}

namespace {

int parameters(DiffusivityModel m) {
  return m == DiffusivityModel::constant ? 2 : m == DiffusivityModel::omega_power ? 3 : 4;
}

// x = (ln c, ln D0[, beta[, gamma]]): c and D0 stay positive without bounds.
struct MapFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  using QRSolver = Eigen::ColPivHouseholderQR<Eigen::MatrixXd>;
  const std::vector<MapPoint>* pts = nullptr;
  DiffusivityModel model = DiffusivityModel::constant;
  double k_ref = 1;
  int inputs() const { return parameters(model); }
  int values() const { return static_cast<int>(2 * pts->size()); }
  cplx q_at(const Eigen::VectorXd& x, const MapPoint& p) const {
    double D = std::exp(x(1));
    if (model != DiffusivityModel::constant) D *= std::pow(p.omega, x(2));
    if (model == DiffusivityModel::omega_k_power) D *= std::pow(p.k / k_ref, x(3));
    return continuum::wavenumber(p.omega, p.k, std::exp(x(0)), D);
  }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const auto n = static_cast<Eigen::Index>(pts->size());
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto& p = (*pts)[static_cast<std::size_t>(i)];
      const cplx q = q_at(x, p);
      f(i) = (q.real() - p.q.real()) / p.q_re_err;
      f(n + i) = (q.imag() - p.q.imag()) / p.q_im_err;
    }
    return f.allFinite() ? 0 : -1;
  }
};

}  // namespace

std::vector<DiffusivityModel> models_for(const std::vector<MapPoint>& points) {
  std::set<double> omegas, ks;
  bool k_positive = true;
  for (const auto& p : points) {
    omegas.insert(p.omega);
    ks.insert(p.k);
    k_positive = k_positive && p.k > 0;
  }
  std::vector<DiffusivityModel> m{DiffusivityModel::constant};
  if (omegas.size() >= 2) m.push_back(DiffusivityModel::omega_power);
  if (omegas.size() >= 2 && ks.size() >= 2 && k_positive) m.push_back(DiffusivityModel::omega_k_power);
  return m;
}

MapFit fit_dispersion_map(const std::vector<MapPoint>& pts, DiffusivityModel model) {
  const int np = parameters(model);
  if (2 * static_cast<int>(pts.size()) <= np)
    throw InputError({{"dispersion map", "points", std::to_string(pts.size()),
                       "too few for the " + std::string(to_string(model)) + " model's " + std::to_string(np) + " parameters"}});
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!(pts[i].q_re_err > 0) || !(pts[i].q_im_err > 0))
      throw InputError({{"dispersion map", "point " + std::to_string(i), "", "needs errors > 0 on Re q and Im q"}});
  MapFit out;
  out.model = model;
  double logk = 0;
  for (const auto& p : pts) logk += p.k > 0 ? std::log(p.k) : 0.0;
  out.k_ref = model == DiffusivityModel::omega_k_power ? std::exp(logk / static_cast<double>(pts.size())) : 1.0;
  // Start from the median of the points' own inversions (one (c, D) per point).
  std::vector<double> cs, Ds;
  for (const auto& p : pts) {
    const auto inv = continuum::invert(p.q, p.omega, p.k);
    if (inv.ok) cs.push_back(inv.c), Ds.push_back(inv.D);
  }
  if (cs.empty())
    throw InputError({{"dispersion map", "points", "", "none has a q with a (c, D): no damped wave to start from"}});
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(np);
  x(0) = std::log(median(cs));
  x(1) = std::log(median(Ds));
  MapFunctor f;
  f.pts = &pts;
  f.model = model;
  f.k_ref = out.k_ref;
  Eigen::NumericalDiff<MapFunctor, Eigen::Central> nd(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<MapFunctor, Eigen::Central>> lm(nd);
  lm.setXtol(1e-12);
  lm.setFtol(1e-12);
  lm.setMaxfev(4000);
  const auto status = lm.minimize(x);
  using namespace Eigen::LevenbergMarquardtSpace;
  const bool converged = status == RelativeReductionTooSmall || status == RelativeErrorTooSmall ||
                         status == RelativeErrorAndReductionTooSmall || status == CosinusTooSmall ||
                         status == FtolTooSmall || status == XtolTooSmall || status == GtolTooSmall;
  Eigen::VectorXd r(f.values());
  const bool finite = f(x, r) == 0;
  Eigen::MatrixXd J(f.values(), np);
  nd.df(x, J);
  out.summary.status = converged && finite && J.allFinite() ? FitStatus::converged : FitStatus::no_convergence;
  out.summary.message = out.summary.converged() ? "converged" : "did not converge (Levenberg-Marquardt status " +
                                                                    std::to_string(static_cast<int>(status)) + ")";
  out.summary.iterations = static_cast<int>(lm.iterations());
  out.summary.evaluations = static_cast<int>(lm.nfev());
  out.summary.chi2 = r.squaredNorm();
  out.summary.dof = f.values() - np;
  out.summary.reduced_chi2 = out.summary.chi2 / out.summary.dof;
  out.summary.aic = out.summary.chi2 + 2.0 * np;
  out.misfit_scale = std::max(1.0, std::sqrt(out.summary.reduced_chi2));
  out.c = std::exp(x(0));
  out.D0 = std::exp(x(1));
  if (np > 2) out.beta = x(2);
  if (np > 3) out.gamma = x(3);
  const Eigen::MatrixXd JtJ = J.transpose() * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(JtJ);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd cov = lu.isInvertible() ? Eigen::MatrixXd(lu.inverse()) : Eigen::MatrixXd::Constant(np, np, nan);
  if (!lu.isInvertible() && out.summary.converged()) {
    out.summary.status = FitStatus::no_convergence;
    out.summary.message = "singular Jacobian: the points do not determine the " + std::string(to_string(model)) + " model";
  }
  out.c_err = out.c * std::sqrt(cov(0, 0));
  out.D0_err = out.D0 * std::sqrt(cov(1, 1));
  if (np > 2) out.beta_err = std::sqrt(cov(2, 2));
  if (np > 3) out.gamma_err = std::sqrt(cov(3, 3));
  const auto n = pts.size();
  for (std::size_t i = 0; i < n; ++i) {
    out.q_model.push_back(f.q_at(x, pts[i]));
    out.residual_re.push_back(r(static_cast<Eigen::Index>(i)));
    out.residual_im.push_back(r(static_cast<Eigen::Index>(n + i)));
  }
  // Residual = (measured - model) / error: the functor's is (model - measured).
  for (auto& v : out.residual_re) v = -v;
  for (auto& v : out.residual_im) v = -v;
  return out;
}

}  // namespace granwave::fit
