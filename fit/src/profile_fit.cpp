// Variable-projection Levenberg-Marquardt fits of P(z) (see profile_fit.hpp).
//
// Real form: with complex basis functions f_j(z) (e^{iqz}, e^{-iqz}) and complex amplitudes
// alpha_j = a_j + i b_j, the model's real and imaginary parts are linear in (a_j, b_j) with
// design columns [Re f_j; Im f_j] and [-Im f_j; Re f_j], both rows of a point weighted by its
// 1/sigma (one sigma for Re and Im, so that the misfit |P - model|^2 / sigma^2 does not depend
// on the phase reference: see select_points). For fixed nonlinear parameters theta the
// amplitudes solve the linear least-squares problem; the projected residual r = P_perp y has
// the Jacobian (Golub & Pereyra 1973)
//   dr/dtheta_t = -( P_perp (dA/dtheta_t) alpha + A (A^T A)^{-1} (dA/dtheta_t)^T r ),
// with df_j/dtheta_t = f_j'(q) dq/dtheta_t, f' = +-i z f. The Gauss-Newton covariance of theta
// from this Jacobian equals that of the full problem's nonlinear block.
#include "granwave/fit/profile_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <functional>
#include <unsupported/Eigen/LevenbergMarquardt>

#include "granwave/continuum/dispersion.hpp"
#include "granwave/core/errors.hpp"
#include "granwave/core/format.hpp"
#include "granwave/fit/ensemble.hpp"

namespace granwave::fit {

std::string_view to_string(FitStatus s) {
  switch (s) {
    case FitStatus::converged: return "converged";
    case FitStatus::no_convergence: return "no_convergence";
    case FitStatus::invalid: return "invalid";
  }
  return "invalid";
}

namespace {
// "c = 1.234 +- 0.005" with three significant digits of the error (the value to match), and
// "(+- 0.01 misfit-scaled)" where the Birge ratio scaled it.
// "c = 0.5401 ± 0.0011 (± 0.0054 scaled by sqrt(chi2/dof))": core/format.hpp's rule.
std::string value_error(const char* name, double v, double err, double scaled, double misfit) {
  std::string s = std::string(name) + " = " + with_error(v, err);
  if (misfit > 1) {
    char buf[64];
    std::snprintf(buf, sizeof buf, " (± %.2g scaled by sqrt(chi2/dof))", scaled);
    s += buf;
  }
  return s;
}
std::string residual_text(const FitSummary& s) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "chi2/dof = %.4g/%d", s.chi2, s.dof);
  return buf;
}
}  // namespace

std::string brief_report(const ProfileFit& f) {
  const std::string r = std::string(to_string(f.model)) + " fit";
  if (!f.summary.converged()) return r + ", " + std::string(to_string(f.summary.status)) + ": " + f.summary.message;
  return r + ": " + f.summary.message + "; " + value_error("c", f.c, f.c_err, f.c_err_scaled, f.misfit_scale) + ", " +
         value_error("D", f.D, f.D_err, f.D_err_scaled, f.misfit_scale) + ", " + residual_text(f.summary);
}

std::string brief_report(const JointFit& f) {
  std::string r = "joint " + std::string(to_string(f.model)) + " fit of " + std::to_string(f.each.size()) + " profiles";
  if (!f.summary.converged()) return r + ", " + std::string(to_string(f.summary.status)) + ": " + f.summary.message;
  r += ": " + f.summary.message + "; " + value_error("c", f.c, f.c_err, f.c_err_scaled, f.misfit_scale) + ", " +
       value_error(f.d_power ? "D0" : "D", f.D, f.D_err, f.D_err_scaled, f.misfit_scale);
  if (f.d_power) r += ", " + value_error("beta", f.beta, f.beta_err, f.beta_err_scaled, f.misfit_scale);
  return r + ", " + residual_text(f.summary);
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

int basis_count(Model m) { return m == Model::plane ? 1 : 2; }

// The Birge ratio sqrt(reduced chi2) where weighted data misfit beyond their errors, else 1
// (unweighted fits have their errors scaled by it already).
double misfit_scale(bool weighted, double reduced_chi2) {
  return weighted && reduced_chi2 > 1 ? std::sqrt(reduced_chi2) : 1.0;
}

// A profile with its current q and dq/dtheta_t for every nonlinear parameter.
struct Block {
  const ProfileData* d;
  cplx q;
  std::vector<cplx> dq;
};

struct BlockResult {
  std::vector<cplx> alpha;
};

// Residual (and Jacobian, if J != nullptr) of all blocks, stacked.
void vp_evaluate(const std::vector<Block>& blocks, Model model, VectorXd& r, MatrixXd* J,
                 std::vector<BlockResult>* out) {
  const int p = basis_count(model);
  Eigen::Index rows = 0;
  for (const auto& b : blocks) rows += 2 * static_cast<Eigen::Index>(b.d->z.size());
  const Eigen::Index nt = blocks.empty() ? 0 : static_cast<Eigen::Index>(blocks[0].dq.size());
  r.resize(rows);
  if (J) J->setZero(rows, nt);
  if (out) out->clear();
  Eigen::Index row0 = 0;
  const cplx I(0, 1);
  for (const auto& b : blocks) {
    const auto& d = *b.d;
    const Eigen::Index n = static_cast<Eigen::Index>(d.z.size());
    MatrixXd A(2 * n, 2 * p);
    VectorXd y(2 * n);
    // f_j(z) and f_j'(q) at every point.
    std::vector<cplx> f(static_cast<std::size_t>(n * p)), fp(static_cast<std::size_t>(n * p));
    for (Eigen::Index i = 0; i < n; ++i) {
      const double z = d.z[static_cast<std::size_t>(i)];
      const double w = d.w[static_cast<std::size_t>(i)];
      for (int j = 0; j < p; ++j) {
        const double sgn = j == 0 ? 1.0 : -1.0;
        const cplx fj = std::exp(sgn * I * b.q * z);
        f[static_cast<std::size_t>(i * p + j)] = fj;
        fp[static_cast<std::size_t>(i * p + j)] = sgn * I * z * fj;
        A(i, 2 * j) = w * fj.real();
        A(n + i, 2 * j) = w * fj.imag();
        A(i, 2 * j + 1) = -w * fj.imag();
        A(n + i, 2 * j + 1) = w * fj.real();
      }
      y(i) = w * d.p[static_cast<std::size_t>(i)].real();
      y(n + i) = w * d.p[static_cast<std::size_t>(i)].imag();
    }
    const MatrixXd AtA = A.transpose() * A;
    const Eigen::LDLT<MatrixXd> G(AtA);
    const VectorXd alpha = G.solve(A.transpose() * y);
    const VectorXd res = y - A * alpha;
    r.segment(row0, 2 * n) = res;
    if (out) {
      BlockResult br;
      for (int j = 0; j < p; ++j) br.alpha.emplace_back(alpha(2 * j), alpha(2 * j + 1));
      out->push_back(br);
    }
    if (J) {
      for (Eigen::Index t = 0; t < nt; ++t) {
        MatrixXd dA(2 * n, 2 * p);
        const cplx dqt = b.dq[static_cast<std::size_t>(t)];
        for (Eigen::Index i = 0; i < n; ++i) {
          const double w = d.w[static_cast<std::size_t>(i)];
          for (int j = 0; j < p; ++j) {
            const cplx df = fp[static_cast<std::size_t>(i * p + j)] * dqt;
            dA(i, 2 * j) = w * df.real();
            dA(n + i, 2 * j) = w * df.imag();
            dA(i, 2 * j + 1) = -w * df.imag();
            dA(n + i, 2 * j + 1) = w * df.real();
          }
        }
        const VectorXd v = dA * alpha;
        const VectorXd pv = v - A * G.solve(A.transpose() * v);
        const VectorXd second = A * G.solve(dA.transpose() * res);
        J->block(row0, t, 2 * n, 1) = -(pv + second);
      }
    }
    row0 += 2 * n;
  }
}

// Eigen's LM functor over theta; `setup` maps theta to the blocks.
struct VpFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = VectorXd;
  using ValueType = VectorXd;
  using JacobianType = MatrixXd;
  using QRSolver = Eigen::ColPivHouseholderQR<MatrixXd>;
  std::function<std::vector<Block>(const VectorXd&)> setup;
  Model model;
  int n_inputs, n_values;
  int inputs() const { return n_inputs; }
  int values() const { return n_values; }
  int operator()(const VectorXd& x, VectorXd& fvec) const {
    vp_evaluate(setup(x), model, fvec, nullptr, nullptr);
    return fvec.allFinite() ? 0 : -1;
  }
  int df(const VectorXd& x, MatrixXd& fjac) const {
    VectorXd r;
    vp_evaluate(setup(x), model, r, &fjac, nullptr);
    return fjac.allFinite() ? 0 : -1;
  }
};

struct LmOutcome {
  VectorXd x;
  FitSummary summary;
  MatrixXd covariance;  // unscaled (J^T J)^{-1}
  std::vector<BlockResult> amplitudes;
  std::vector<Block> blocks;
};

std::string lm_message(Eigen::LevenbergMarquardtSpace::Status s, bool& converged) {
  using namespace Eigen::LevenbergMarquardtSpace;
  converged = true;
  switch (s) {
    case RelativeReductionTooSmall: return "converged: relative reduction of the misfit below ftol";
    case RelativeErrorTooSmall: return "converged: relative change of the parameters below xtol";
    case RelativeErrorAndReductionTooSmall: return "converged: misfit and parameters both settled";
    case CosinusTooSmall: return "converged: residual orthogonal to the Jacobian (gtol)";
    case FtolTooSmall: return "converged to machine precision: no further reduction of the misfit";
    case XtolTooSmall: return "converged to machine precision: no further change of the parameters";
    case GtolTooSmall: return "converged to machine precision: gradient vanishes";
    case TooManyFunctionEvaluation:
      converged = false;
      return "did not converge: too many function evaluations (the profile may not be a damped wave)";
    case ImproperInputParameters:
      converged = false;
      return "invalid: improper input to Levenberg-Marquardt";
    default:
      converged = false;
      return "did not converge: Levenberg-Marquardt stopped (user-requested or numerical failure)";
  }
}

LmOutcome run_lm(const std::function<std::vector<Block>(const VectorXd&)>& setup, Model model,
                 VectorXd x0, Eigen::Index n_values, int linear_params, bool weighted, const SolverOptions& opt) {
  VpFunctor f;
  f.setup = setup;
  f.model = model;
  f.n_inputs = static_cast<int>(x0.size());
  f.n_values = static_cast<int>(n_values);
  Eigen::LevenbergMarquardt<VpFunctor> lm(f);
  lm.setXtol(opt.x_tol);
  lm.setFtol(opt.f_tol);
  lm.setGtol(opt.g_tol);
  lm.setMaxfev(opt.max_evaluations);
  const auto status = lm.minimize(x0);
  LmOutcome o;
  o.x = x0;
  bool ok = false;
  o.summary.message = lm_message(status, ok);
  VectorXd r;
  MatrixXd J;
  o.blocks = setup(x0);
  vp_evaluate(o.blocks, model, r, &J, &o.amplitudes);
  o.summary.status = ok && r.allFinite() && J.allFinite() ? FitStatus::converged : FitStatus::no_convergence;
  if (ok && !o.summary.converged()) o.summary.message = "did not converge: non-finite residual at the solution";
  o.summary.iterations = static_cast<int>(lm.iterations());
  o.summary.evaluations = static_cast<int>(lm.nfev());
  o.summary.chi2 = r.squaredNorm();
  const int nparams = static_cast<int>(x0.size()) + linear_params;
  o.summary.dof = static_cast<int>(n_values) - nparams;
  o.summary.reduced_chi2 = o.summary.dof > 0 ? o.summary.chi2 / o.summary.dof : 0.0;
  // AIC: with known errors chi2 + 2p; with unknown ones (sigma estimated) n ln(chi2/n) + 2p.
  const double nv = static_cast<double>(n_values);
  o.summary.aic = weighted ? o.summary.chi2 + 2.0 * nparams
                           : nv * std::log(std::max(o.summary.chi2, 1e-300) / nv) + 2.0 * nparams;
  const MatrixXd JtJ = J.transpose() * J;
  Eigen::FullPivLU<MatrixXd> lu(JtJ);
  if (lu.isInvertible())
    o.covariance = lu.inverse();
  else {
    o.covariance = MatrixXd::Constant(JtJ.rows(), JtJ.cols(), std::numeric_limits<double>::quiet_NaN());
    if (o.summary.converged()) {
      o.summary.status = FitStatus::no_convergence;
      o.summary.message = "singular Jacobian at the solution: the parameters are not determined by this profile";
    }
  }
  return o;
}

// Start from the phase slope (Re q) and the log-amplitude slope (-Im q) over the points.
cplx starting_q(const ProfileData& d) {
  const std::size_t n = d.z.size();
  std::vector<double> phase(n), logamp(n);
  double prev = 0, offset = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double ph = std::arg(d.p[i]);
    if (i > 0) {
      while (ph + offset - prev > M_PI) offset -= 2 * M_PI;
      while (ph + offset - prev < -M_PI) offset += 2 * M_PI;
    }
    phase[i] = ph + offset;
    prev = phase[i];
    logamp[i] = std::log(std::max(std::abs(d.p[i]), 1e-300));
  }
  auto slope = [&](const std::vector<double>& v) {
    double sz = 0, sv = 0, szz = 0, szv = 0;
    for (std::size_t i = 0; i < n; ++i) {
      sz += d.z[i];
      sv += v[i];
      szz += d.z[i] * d.z[i];
      szv += d.z[i] * v[i];
    }
    const double nn = static_cast<double>(n);
    return (nn * szv - sz * sv) / (nn * szz - sz * sz);
  };
  double qr = slope(phase), qi = -slope(logamp);
  if (qr > 0) qr = -qr;  // the physical branch; a two-wave fit is symmetric under q -> -q
  if (std::abs(qi) < 1e-6 * std::abs(qr)) qi = 1e-3 * std::abs(qr) + 1e-6;
  return {qr, qi};
}

void fill_inversion(ProfileFit& f, double omega, double k, const MatrixXd& cov_q) {
  const auto inv = continuum::invert(f.q, omega, k);
  f.inversion_ok = inv.ok;
  f.inversion_message = inv.message;
  if (!inv.ok) return;
  f.c = inv.c;
  f.D = inv.D;
  // c = omega (qr^2 - qi^2 + k^2)^{-1/2},  D = -omega / (2 qr qi)
  const double qr = f.q.real(), qi = f.q.imag();
  const double s = qr * qr - qi * qi + k * k;
  Eigen::Matrix2d g;
  g << -omega * qr / std::pow(s, 1.5), omega * qi / std::pow(s, 1.5),
      omega / (2 * qr * qr * qi), omega / (2 * qr * qi * qi);
  const Eigen::Matrix2d cov = g * cov_q * g.transpose();
  f.c_err = std::sqrt(cov(0, 0));
  f.D_err = std::sqrt(cov(1, 1));
}

}  // namespace

ProfileData select_points(const Profile& prof, const std::string& where, double z_min,
                          double z_max, Model model) {
  ProfileData d;
  d.name = where;
  d.omega = prof.number("omega", where);
  d.k = prof.number("k", where);
  if (!(d.omega > 0))
    throw InputError({{where, "omega", format_number(d.omega), "must be > 0 to fit a damped wave"}});
  d.weighted = prof.has_errors();
  for (std::size_t i = 0; i < prof.z.size(); ++i) {
    if (prof.z[i] < z_min || prof.z[i] > z_max) continue;
    d.z.push_back(prof.z[i]);
    d.p.push_back(prof.p[i]);
    if (d.weighted) {
      const auto e = prof.err[i];
      if (!(e.real() > 0) || !(e.imag() > 0))
        throw InputError({{where, "re_err/im_err at z = " + format_number(prof.z[i]),
                           format_number(e.real()) + "," + format_number(e.imag()),
                           "errors must be > 0 to weight a fit (or omit the error columns)"}});
      // One sigma for both parts, sigma^2 = (re_err^2 + im_err^2) / 2: the trace of the
      // point's covariance, which a turn of the phase reference leaves as it is (separate Re
      // and Im weights made the fit depend on that reference; docs/fit.md).
      d.w.push_back(1.0 / std::sqrt(0.5 * (e.real() * e.real() + e.imag() * e.imag())));
    } else {
      d.w.push_back(1.0);
    }
  }
  const std::size_t params = 2 + 2 * static_cast<std::size_t>(basis_count(model));
  if (2 * d.z.size() <= params)
    throw InputError({{where, "z-range", "[" + format_number(z_min) + ", " + format_number(z_max) + "]",
                       "holds " + std::to_string(d.z.size()) + " points; the " +
                           std::string(to_string(model)) + " model needs more than " +
                           std::to_string(params / 2) + " (widen the z-range)"}});
  d.z_min = d.z.front();
  d.z_max = d.z.back();
  return d;
}

ProfileFit fit_profile(const ProfileData& d, Model model, const SolverOptions& opt) {
  auto setup = [&](const VectorXd& x) {
    return std::vector<Block>{{&d, cplx(x(0), x(1)), {cplx(1, 0), cplx(0, 1)}}};
  };
  const Eigen::Index nvals = 2 * static_cast<Eigen::Index>(d.z.size());
  const int nlin = 2 * basis_count(model);
  std::vector<cplx> starts{starting_q(d)};
  if (model == Model::two_wave) {
    // The plane fit is a good start for the two-wave one; keep the better of both starts.
    const auto plane = fit_profile(d, Model::plane, opt);
    if (plane.summary.converged()) starts.push_back(plane.q);
  }
  LmOutcome best;
  bool have = false;
  for (const auto& q0 : starts) {
    VectorXd x0(2);
    x0 << q0.real(), q0.imag();
    auto o = run_lm(setup, model, x0, nvals, nlin, d.weighted, opt);
    if (!have || (o.summary.converged() && (!best.summary.converged() || o.summary.chi2 < best.summary.chi2))) {
      best = std::move(o);
      have = true;
    }
  }
  ProfileFit f;
  f.model = model;
  f.summary = best.summary;
  f.q = cplx(best.x(0), best.x(1));
  f.amplitudes = best.amplitudes.front().alpha;
  if (model == Model::two_wave && f.q.real() > 0) {  // same model with q -> -q, a <-> b
    f.q = -f.q;
    std::swap(f.amplitudes[0], f.amplitudes[1]);
  }
  f.error_scale = d.weighted ? 1.0 : std::sqrt(f.summary.reduced_chi2);
  const MatrixXd cov = best.covariance * (f.error_scale * f.error_scale);
  f.q_re_err = std::sqrt(cov(0, 0));
  f.q_im_err = std::sqrt(cov(1, 1));
  f.q_corr = cov(0, 1) / (f.q_re_err * f.q_im_err);
  fill_inversion(f, d.omega, d.k, cov);
  f.misfit_scale = misfit_scale(d.weighted, f.summary.reduced_chi2);
  f.c_err_scaled = f.c_err * f.misfit_scale;
  f.D_err_scaled = f.D_err * f.misfit_scale;
  if (f.summary.converged() && !f.inversion_ok) {
    f.summary.status = FitStatus::invalid;
    f.summary.message = "fitted q = " + format_number(f.q.real()) + " + " +
                        format_number(f.q.imag()) + "i has no (c, D): " + f.inversion_message;
  }
  return f;
}

void projected_residual(const ProfileData& d, Model model, cplx q, std::vector<double>& r,
                        std::vector<double>& jre, std::vector<double>& jim) {
  VectorXd rv;
  MatrixXd J;
  vp_evaluate({{&d, q, {cplx(1, 0), cplx(0, 1)}}}, model, rv, &J, nullptr);
  r.assign(rv.data(), rv.data() + rv.size());
  jre.resize(static_cast<std::size_t>(rv.size()));
  jim.resize(static_cast<std::size_t>(rv.size()));
  for (Eigen::Index i = 0; i < rv.size(); ++i) {
    jre[static_cast<std::size_t>(i)] = J(i, 0);
    jim[static_cast<std::size_t>(i)] = J(i, 1);
  }
}

void wavenumber_derivatives(double omega, double k, double c, double D, cplx& dq_dc, cplx& dq_dD) {
  const cplx q = continuum::wavenumber(omega, k, c, D);
  dq_dc = -omega * omega / (c * c * c * q);
  dq_dD = cplx(0, omega) / (2.0 * q * D * D);
}

JointFit fit_joint(const std::vector<ProfileData>& data, Model model, bool d_power, const SolverOptions& opt) {
  JointFit jf;
  jf.model = model;
  jf.d_power = d_power;
  double lc = 0, lD = 0;
  int n_ok = 0;
  for (const auto& d : data) {
    jf.each.push_back(fit_profile(d, model, opt));
    if (jf.each.back().summary.converged()) {
      lc += std::log(jf.each.back().c);
      lD += std::log(jf.each.back().D);
      ++n_ok;
    }
  }
  if (n_ok == 0) {
    jf.summary.status = FitStatus::no_convergence;
    jf.summary.message = "no single profile could be fitted, so the joint fit has no start";
    return jf;
  }
  // theta = (ln c, ln D0 [, beta]) with D_i = D0 omega_i^beta: positivity for free.
  auto setup = [&](const VectorXd& x) {
    std::vector<Block> blocks;
    const double c = std::exp(x(0)), D0 = std::exp(x(1)), beta = d_power ? x(2) : 0.0;
    for (const auto& d : data) {
      const double Di = D0 * std::pow(d.omega, beta);
      cplx dc, dD;
      wavenumber_derivatives(d.omega, d.k, c, Di, dc, dD);
      std::vector<cplx> dq{c * dc, Di * dD};
      if (d_power) dq.push_back(Di * std::log(d.omega) * dD);
      blocks.push_back({&d, continuum::wavenumber(d.omega, d.k, c, Di), dq});
    }
    return blocks;
  };
  VectorXd x0(d_power ? 3 : 2);
  x0(0) = lc / n_ok;
  x0(1) = lD / n_ok;
  if (d_power) x0(2) = 0.0;
  Eigen::Index nvals = 0;
  bool weighted = true;
  for (const auto& d : data) {
    nvals += 2 * static_cast<Eigen::Index>(d.z.size());
    weighted = weighted && d.weighted;
  }
  const int nlin = 2 * basis_count(model) * static_cast<int>(data.size());
  const auto o = run_lm(setup, model, x0, nvals, nlin, weighted, opt);
  jf.summary = o.summary;
  const double scale2 = weighted ? 1.0 : o.summary.reduced_chi2;
  const MatrixXd cov = o.covariance * scale2;
  jf.c = std::exp(o.x(0));
  jf.D = std::exp(o.x(1));
  jf.c_err = jf.c * std::sqrt(cov(0, 0));
  jf.D_err = jf.D * std::sqrt(cov(1, 1));
  if (d_power) {
    jf.beta = o.x(2);
    jf.beta_err = std::sqrt(cov(2, 2));
  }
  jf.misfit_scale = misfit_scale(weighted, o.summary.reduced_chi2);
  jf.c_err_scaled = jf.c_err * jf.misfit_scale;
  jf.D_err_scaled = jf.D_err * jf.misfit_scale;
  jf.beta_err_scaled = jf.beta_err * jf.misfit_scale;
  for (const auto& b : o.blocks) jf.q.push_back(b.q);
  return jf;
}

namespace {
// Slope of y against x (least squares) and its standard error, over the finite y.
void trend(const std::vector<double>& x, const std::vector<double>& y, double& slope, double& err) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> xs, ys;
  for (std::size_t i = 0; i < y.size(); ++i)
    if (std::isfinite(y[i])) {
      xs.push_back(x[i]);
      ys.push_back(y[i]);
    }
  const auto n = static_cast<double>(xs.size());
  slope = err = nan;
  if (xs.size() < 3) return;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    mx += xs[i] / n;
    my += ys[i] / n;
  }
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    sxx += (xs[i] - mx) * (xs[i] - mx);
    sxy += (xs[i] - mx) * (ys[i] - my);
  }
  if (!(sxx > 0)) return;
  slope = sxy / sxx;
  double rss = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) rss += std::pow(ys[i] - my - slope * (xs[i] - mx), 2);
  err = std::sqrt(rss / (n - 2.0) / sxx);
}

// `profile` without block b: P the other blocks' period-weighted mean and, for a weighted
// profile, errors as analyse makes them from those blocks alone (their spread about that mean
// over sqrt(n (n - 1))), so that a leave-one-out fit redoes the whole estimate, weights
// included (with the full profile's weights held fixed, the jackknife missed the weights' own
// scatter: 55 % coverage where 65 % is due). b >= B: the profile as it is.
Profile leave_out(const Profile& profile, const ProfileBlocks& blocks, std::size_t b) {
  const std::size_t B = blocks.blocks();
  if (b >= B) return profile;
  Profile pb = profile;
  pb.p = blocks.mean_without(b);
  if (profile.has_errors()) {
    const double n = static_cast<double>(B - 1);
    for (std::size_t j = 0; j < pb.p.size(); ++j) {
      double vr = 0, vi = 0;
      for (std::size_t o = 0; o < B; ++o) {
        if (o == b) continue;
        vr += std::norm(blocks.p[o][j].real() - pb.p[j].real());
        vi += std::norm(blocks.p[o][j].imag() - pb.p[j].imag());
      }
      pb.err[j] = {std::sqrt(vr / (n * (n - 1.0))), std::sqrt(vi / (n * (n - 1.0)))};
    }
  }
  return pb;
}

}  // namespace

BlockErrors block_errors(const Profile& profile, const ProfileBlocks& blocks, const std::string& where, double z_min,
                         double z_max, Model model, const SolverOptions& opt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  BlockErrors be;
  const std::size_t B = blocks.blocks();
  be.blocks = B;
  // Fits of `pb`; (c, D, q) NaN where there is none.
  auto fit_of = [&](const Profile& pb, double& c, double& D, cplx& q) {
    ProfileFit f;
    try {
      f = fit_profile(select_points(pb, where, z_min, z_max, model), model, opt);
    } catch (const InputError&) {  // blocks alike at a height (a zero error): no fit, not bad input
      f.summary.status = FitStatus::no_convergence;
    }
    const bool ok = f.summary.converged() && f.inversion_ok && std::isfinite(f.c) && std::isfinite(f.D);
    c = ok ? f.c : nan;
    D = ok ? f.D : nan;
    q = ok ? f.q : cplx(nan, nan);
    return ok;
  };
  std::vector<double> jc(B), jD(B), jqr(B), jqi(B);
  double c_all = nan, D_all = nan;
  cplx q;
  const bool all_ok = fit_of(profile, c_all, D_all, q);  // the profile's own fit
  double period = 0;
  for (std::size_t b = 0; b < B; ++b) {
    const Profile without = leave_out(profile, blocks, b);
    if (!fit_of(without, jc[b], jD[b], q)) ++be.failed;
    jqr[b] = q.real();
    jqi[b] = q.imag();
    // Block b's own estimate, linearised: the pseudo-value B theta - (B - 1) theta_(b), with
    // theta_(b) fitted with the profile's weights (weights from the other blocks pull a
    // drifting block's pseudo-value towards the rest: the slope came out 45 % low; and a fit
    // of one block alone is B times noisier, its D through -omega / Im q^2 skewed: a line
    // through such fits gave trend errors 10 % too small for D).
    double cw = nan, Dw = nan;
    Profile fixed = without;
    fixed.err = profile.err;
    fit_of(fixed, cw, Dw, q);
    const double Bd = static_cast<double>(B);
    be.block_c.push_back(all_ok ? Bd * c_all - (Bd - 1.0) * cw : nan);
    be.block_D.push_back(all_ok ? Bd * D_all - (Bd - 1.0) * Dw : nan);
    be.block_period.push_back(period + 0.5 * blocks.periods[b]);
    period += blocks.periods[b];
  }
  auto jackknife = [&](const std::vector<double>& t) {
    return be.failed > 0 || (profile.has_errors() && B < 3) ? nan : jackknife_error(t);  // (no errors from one block)
  };
  be.c_err = jackknife(jc);
  be.D_err = jackknife(jD);
  be.q_re_err = jackknife(jqr);
  be.q_im_err = jackknife(jqi);
  trend(be.block_period, be.block_c, be.c_trend, be.c_trend_err);
  trend(be.block_period, be.block_D, be.D_trend, be.D_trend_err);
  return be;
}

JointBlockErrors joint_block_errors(const std::vector<Profile>& profiles, const std::vector<ProfileBlocks>& blocks,
                                    const std::vector<std::string>& where, const std::vector<double>& z_min,
                                    const std::vector<double>& z_max, Model model, bool d_power,
                                    const SolverOptions& opt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  JointBlockErrors je;
  const std::size_t B = blocks.empty() ? 0 : blocks.front().blocks();
  for (std::size_t i = 0; i < blocks.size(); ++i)
    if (blocks[i].blocks() != B) {
      je.message = where[i] + " has " + std::to_string(blocks[i].blocks()) + " blocks, " + where[0] + " " +
                   std::to_string(B) + ": the joint jackknife leaves one block of each out together";
      return je;
    }
  if (B < 3) {
    je.message = "fewer than 3 blocks";
    return je;
  }
  je.blocks = B;
  std::vector<double> jc, jD, jb;
  for (std::size_t b = 0; b < B; ++b) {
    std::vector<ProfileData> data;
    JointFit jf;
    try {
      for (std::size_t i = 0; i < profiles.size(); ++i)
        data.push_back(select_points(leave_out(profiles[i], blocks[i], b), where[i], z_min[i], z_max[i], model));
      jf = fit_joint(data, model, d_power, opt);
    } catch (const InputError&) {  // a zero error where blocks are alike: no fit
      jf.summary.status = FitStatus::no_convergence;
    }
    if (!jf.summary.converged()) {
      ++je.failed;
      continue;
    }
    jc.push_back(jf.c);
    jD.push_back(jf.D);
    jb.push_back(jf.beta);
  }
  je.ok = je.failed == 0;
  if (!je.ok) je.message = std::to_string(je.failed) + " of " + std::to_string(B) + " leave-one-out joint fits failed";
  je.c_err = je.ok ? jackknife_error(jc) : nan;
  je.D_err = je.ok ? jackknife_error(jD) : nan;
  je.beta_err = je.ok && d_power ? jackknife_error(jb) : nan;
  return je;
}

}  // namespace granwave::fit
