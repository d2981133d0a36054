// Fitting dominant-mode profiles P(z) with plane waves of the damped wave equation
// (docs/physics.md §8).
//
//   plane     P(z) = a e^{iqz}
//   two-wave  P(z) = a e^{iqz} + b e^{-iqz}      (a reflection from the top wall)
//
// The amplitudes a, b enter linearly and are eliminated by least squares inside a
// Levenberg-Marquardt iteration on the nonlinear parameters (variable projection, Golub &
// Pereyra 1973, with their exact Jacobian of the projected residual). One profile: the
// nonlinear parameters are (Re q, Im q), and c, D follow from the inversion of §7. Several
// profiles (different omega, k): one (c, D) shared by all, each profile with its own
// amplitudes, optionally D(omega) = D0 omega^beta. Eigen's LevenbergMarquardt; no Ceres.
#pragma once

#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "granwave/core/models.hpp"
#include "granwave/core/profile.hpp"

namespace granwave::fit {

using cplx = std::complex<double>;
using Model = granwave::FitModel;
using granwave::to_string;

// The points of one profile that enter a fit, with weights (1/sigma of each point, the same
// for its real and imaginary parts).
struct ProfileData {
  std::string name;
  double omega = 0, k = 0;
  std::vector<double> z;
  std::vector<cplx> p;
  std::vector<double> w;           // 1/sigma; all 1 when the profile has no error columns
  bool weighted = false;           // the profile carried error columns
  double z_min = 0, z_max = 0;     // the range actually used [L]
};

// Selects z in [z_min, z_max] (L) and reads omega and k from the header; InputError naming
// `where` for a profile without them, non-positive errors, or too few points for `model`.
ProfileData select_points(const Profile& profile, const std::string& where, double z_min,
                          double z_max, Model model);

// How a fit ended: converged; stopped without converging (too many evaluations, a singular
// Jacobian, a non-finite residual); or converged to a q that has no (c, D) (invalid).
enum class FitStatus { converged, no_convergence, invalid };
std::string_view to_string(FitStatus s);  // "converged", "no_convergence", "invalid"

// The Levenberg-Marquardt iteration's stopping rules (Eigen's xtol, ftol, gtol, maxfev). The
// defaults run every fit to the limit of double precision: the problems are small (2 or 3
// nonlinear parameters), so the cost is a few more evaluations.
struct SolverOptions {
  double x_tol = 1e-15;        // relative change of the parameters
  double f_tol = 1e-15;        // relative reduction of the misfit
  double g_tol = 0.0;          // cosine between the residual and the Jacobian's columns
  int max_evaluations = 2000;  // of the residual, per start
};

struct FitSummary {
  FitStatus status = FitStatus::no_convergence;
  [[nodiscard]] bool converged() const { return status == FitStatus::converged; }
  std::string message;  // in words: why it stopped
  int iterations = 0, evaluations = 0;
  double chi2 = 0;          // weighted sum of squared residuals
  int dof = 0;              // 2 N - parameters
  double reduced_chi2 = 0;  // chi2 / dof
  double aic = 0;  // chi2 + 2 p with known errors, n ln(chi2/n) + 2 p without (model comparison)
};

struct ProfileFit {
  Model model = Model::two_wave;
  FitSummary summary;
  cplx q;
  double q_re_err = 0, q_im_err = 0, q_corr = 0;  // standard errors and correlation
  std::vector<cplx> amplitudes;                   // a (and b)
  bool inversion_ok = false;
  std::string inversion_message;
  double c = 0, D = 0, c_err = 0, D_err = 0;  // model units
  double error_scale = 1;  // sqrt(reduced chi2) applied to the errors (1 for weighted data)
  // Weighted data whose misfit exceeds its errors (reduced chi2 > 1: the model misses the
  // profile, or the block errors understate its noise): the errors once more scaled by
  // misfit_scale = sqrt(reduced chi2) (the Birge ratio); otherwise misfit_scale = 1 and these
  // equal c_err and D_err. For DEM profiles they are the closer to the realisation scatter.
  double misfit_scale = 1, c_err_scaled = 0, D_err_scaled = 0;
};

ProfileFit fit_profile(const ProfileData& data, Model model, const SolverOptions& options = {});

// One line: the model, the status and why, c and D with their errors (and the misfit-scaled
// ones where those are larger), chi2 / dof. `granwave fit`, `granwave run` and the report
// print this.
std::string brief_report(const ProfileFit& f);

// Block errors of a profile fit (docs/physics.md §6: whatever is derived from P gets a block
// error): the delete-one-block jackknife over the block profiles behind the
// profile's errors. Profile b leaves block b out (the other blocks' period-weighted mean, its
// errors made from those blocks as analyse makes them) and is fitted on the same points; the
// jackknife variance of theta is (B - 1)/B sum_b (theta_b - mean)^2. It needs no assumption
// that the model fits or that the block errors are right, only that the blocks are
// independent; the weighted fit's own errors need both. Each block's own estimate, linearised
// (the pseudo-value B theta - (B - 1) theta_(b), theta_(b) with the profile's weights), and a
// straight line through those over the run (their block's middle period) tell whether c and
// D drift while the run goes on (docs/fit.md, "Block errors").
struct BlockErrors {
  std::size_t blocks = 0;
  std::size_t failed = 0;  // leave-one-out fits that gave no (c, D): the errors are then NaN
  double q_re_err = 0, q_im_err = 0, c_err = 0, D_err = 0;  // jackknife standard errors
  std::vector<double> block_c, block_D;                     // pseudo-values; NaN where a fit failed
  std::vector<double> block_period;                         // the block's middle, in periods from the first analysed
  // Least-squares line of the pseudo-values against block_period: slope per period and its
  // standard error (NaN with fewer than 3 finite values).
  double c_trend = 0, c_trend_err = 0, D_trend = 0, D_trend_err = 0;
  // The trends in units of their errors (NaN where undefined): |t| > 3 says the run is not one
  // steady state, its c or D an average over what changed.
  [[nodiscard]] double c_trend_t() const { return trend_t(c_trend, c_trend_err); }
  [[nodiscard]] double D_trend_t() const { return trend_t(D_trend, D_trend_err); }
  static double trend_t(double slope, double err) {
    return std::isfinite(slope) && err > 0 ? slope / err : std::numeric_limits<double>::quiet_NaN();
  }
};

// `profile` and `blocks` must match (check_blocks_match); points and weights as
// select_points(profile, where, z_min, z_max, model) gives them.
BlockErrors block_errors(const Profile& profile, const ProfileBlocks& blocks, const std::string& where, double z_min,
                         double z_max, Model model, const SolverOptions& options = {});

struct JointFit {
  Model model = Model::two_wave;
  bool d_power = false;  // D(omega) = D0 omega^beta fitted
  FitSummary summary;
  double c = 0, D = 0, beta = 0, c_err = 0, D_err = 0, beta_err = 0;
  double misfit_scale = 1, c_err_scaled = 0, D_err_scaled = 0, beta_err_scaled = 0;  // as ProfileFit's
  std::vector<ProfileFit> each;  // per-profile fits, beside the joint one
  std::vector<cplx> q;           // the joint model's q for each profile
};

JointFit fit_joint(const std::vector<ProfileData>& data, Model model, bool d_power, const SolverOptions& options = {});
std::string brief_report(const JointFit& f);  // as for one profile, with beta where fitted

// The jackknife of a joint fit: profile i's blocks (profiles[i], blocks[i], each pair matching)
// leave block b out together, each leave-one-out profile with its errors from its remaining
// blocks, and the joint fit is redone; (B - 1)/B sum_b (theta_b - mean)^2 as for one profile.
// The runs are independent, so which blocks go together does not matter, but every profile
// needs the same number B. Points as select_points(profiles[i], where[i], z_min[i], z_max[i]).
struct JointBlockErrors {
  bool ok = false;
  std::string message;  // why there are none, where !ok
  std::size_t blocks = 0, failed = 0;
  double c_err = 0, D_err = 0, beta_err = 0;  // beta_err: with d_power only
};
JointBlockErrors joint_block_errors(const std::vector<Profile>& profiles, const std::vector<ProfileBlocks>& blocks,
                                    const std::vector<std::string>& where, const std::vector<double>& z_min,
                                    const std::vector<double>& z_max, Model model, bool d_power,
                                    const SolverOptions& options = {});

// The projected residual (2N: weighted Re rows, then Im rows) and its Jacobian with respect to
// (Re q, Im q) at a given q; for tests and diagnostics.
void projected_residual(const ProfileData& data, Model model, cplx q, std::vector<double>& r,
                        std::vector<double>& jacobian_re, std::vector<double>& jacobian_im);

// Derivatives of q(omega, k; c, D) (physical root) with respect to c and D.
void wavenumber_derivatives(double omega, double k, double c, double D, cplx& dq_dc, cplx& dq_dD);

}  // namespace granwave::fit
