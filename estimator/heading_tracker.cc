#include "estimator/heading_tracker.h"

#include <algorithm>
#include <cmath>

#include "common/rotation.h"
#include "estimator/internal/kernels.h"
#include "estimator/internal/validate.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {

void HeadingTrackerParams::Validate() const {
  const internal::FieldCheck need("tracking");
  need(window_s > 0, "window_s", "must be positive [s]");
  // (0 s: the window centres never advanced, and TrackHeading looped for ever)
  need(step_s > 0 && step_s <= window_s, "step_s", "must be positive and at most window_s [s]");
  need(prior_rad_s >= 0 && std::isfinite(prior_rad_s), "prior_rad_s", "must be finite, >= 0");
  need(max_iterations >= 1, "max_iterations", "must be at least 1");
  need(loss_scale_rad_s > 0, "loss_scale_rad_s", "must be positive [rad/s]");
}

namespace {

// One window's line delta = a (t - t_c) + b, x = [a, b], for internal::MinimizeGaussNewton:
// f = (sum_k rho(e_k^2) + lambda ((half a - half a_pred)^2 + (b - b_pred)^2)) / 2 over the
// window's samples, the prior pulling towards the previous window's prediction (the slope counted
// over the half window). A step moves b by at most 0.5 rad: the cost is periodic in b.
struct WindowFit : internal::DenseLeastSquares<2> {
  WindowFit(const ConstraintData& d,
            const std::vector<double>& t_s,
            const FixedAxesResidual& f,
            const RobustLoss& loss,
            size_t lo,
            size_t hi,
            double t_center_s,
            double half_s)
      : d(d), t_s(t_s), f(f), loss(loss), lo(lo), hi(hi), t_center_s(t_center_s), half_s(half_s) {}
  const ConstraintData& d;
  const std::vector<double>& t_s;  // the recording's times [s]
  const FixedAxesResidual& f;
  const RobustLoss loss;
  const size_t lo, hi;
  const double t_center_s, half_s;
  double lambda = 0;
  Eigen::Vector2d prior, x, trial_x;
  // a prior of any information matrix instead of lambda's (general_prior), and the data's weight
  bool general_prior = false;
  Eigen::Matrix2d prior_information = Eigen::Matrix2d::Zero();
  double data_weight = 1.0;
  double trial_cost = 0;
  Eigen::Matrix2d H_trial;
  Eigen::Vector2d g_trial;

  // the cost at x and its normal equations
  double Evaluate(const Eigen::Vector2d& at, Eigen::Matrix2d* H_out, Eigen::Vector2d* g_out) const {
    const double a_scale = half_s * half_s;
    const Eigen::Vector2d dp = at - prior;
    double cost = lambda * (a_scale * dp[0] * dp[0] + dp[1] * dp[1]);
    double h00 = lambda * a_scale, h01 = 0, h11 = lambda;
    double g0 = lambda * a_scale * dp[0], g1 = lambda * dp[1];
    if (general_prior) {
      const Eigen::Vector2d g = prior_information * dp;
      cost = dp.dot(g);
      h00 = prior_information(0, 0), h01 = prior_information(0, 1), h11 = prior_information(1, 1);
      g0 = g[0], g1 = g[1];
    }
    const double w = data_weight;
    // delta_k = a (t_k - t_c) + b = a t_rel_k + (b - a (t_c - t_ref)); e = alpha + beta cos + gamma
    // sin
    internal::HeadingPhase phase(d, at[0], at[1] - at[0] * (t_center_s - d.t_ref_s), lo);
    for (size_t k = lo; k < hi; ++k, phase.Next()) {
      const double c = phase.c(), sn = phase.s(), tau = t_s[k] - t_center_s;
      const double e = f.alpha[k] + f.beta[k] * c + f.gamma[k] * sn;
      const double de = -f.beta[k] * sn + f.gamma[k] * c;
      // the IRLS weight rho'(e^2) of the robust loss (1 without one)
      double rho = e * e, wgt = 1.0;
      if (loss.kind != LossKind::kNone) loss.Evaluate(e * e, &rho, &wgt);
      cost += w * rho;
      const double wde2 = w * wgt * de * de;
      h00 += wde2 * tau * tau;
      h01 += wde2 * tau;
      h11 += wde2;
      g0 += w * wgt * e * de * tau;
      g1 += w * wgt * e * de;
    }
    *H_out << h00, h01, h01, h11;
    *g_out << g0, g1;
    return cost;
  }
  bool Direction(Eigen::Vector2d* dx) const {
    *dx = internal::DenseStep<2>(H, g);
    *dx *= std::min(1.0, 0.5 / std::max(1e-12, std::abs((*dx)[1])));
    return true;
  }
  double Try(double alpha, const Eigen::Vector2d& dx) {
    trial_x = x + alpha * dx;
    trial_cost = Evaluate(trial_x, &H_trial, &g_trial);
    return 0.5 * trial_cost;
  }
  void Accept() {
    x = trial_x;
    cost = trial_cost;
    H = H_trial;
    g = g_trial;
  }
  // in rad: the slope counts with its effect over the half window
  double StepSize(double alpha, const Eigen::Vector2d& dx) const {
    return alpha * std::max(std::abs(dx[1]), std::abs(dx[0]) * half_s);
  }
};

// The window's fit minimized from fit.x, as a HeadingWindow
HeadingWindow Minimize(WindowFit& fit, const HeadingTrackerParams& p) {
  fit.cost = fit.Evaluate(fit.x, &fit.H, &fit.g);
  internal::GaussNewtonControls controls;
  controls.max_iterations = p.max_iterations;
  controls.step_tolerance = 1e-7;  // [rad]: far below any heading error that matters
  HeadingWindow w;
  w.t_center_s = fit.t_center_s;
  w.samples = static_cast<int>(fit.hi - fit.lo);
  w.converged = internal::MinimizeGaussNewton<WindowFit, Eigen::Vector2d>(fit, controls).converged;
  w.a_rad_s = fit.x[0];
  w.b_rad = fit.x[1];
  w.cost = fit.cost;
  return w;
}

}  // namespace

HeadingWindow FitHeadingWindow(const ConstraintData& d,
                               const std::vector<double>& t_s,
                               const FixedAxesResidual& f,
                               size_t lo,
                               size_t hi,
                               double t_center_s,
                               const Eigen::Vector2d& start,
                               const HeadingLinePrior& prior,
                               double data_weight,
                               const HeadingTrackerParams& p,
                               Eigen::Matrix2d* information) {
  const RobustLoss loss = RobustLoss::Make(p.loss, p.loss_scale_rad_s);
  WindowFit fit(d, t_s, f, loss, lo, hi, t_center_s, 0.5 * p.window_s);
  fit.general_prior = true;
  fit.prior_information = prior.information;
  fit.prior = prior.x;
  fit.data_weight = data_weight;
  fit.x = start;
  const HeadingWindow w = Minimize(fit, p);
  if (information) *information = fit.H;
  return w;
}

HeadingTrack TrackHeading(const Recording& rec,
                          const Eigen::Vector3d& j1,
                          const Eigen::Vector3d& j2,
                          double a0,
                          double b0,
                          double t_ref0,
                          const HeadingTrackerParams& p) {
  p.Validate();
  HeadingTrack track;
  const size_t n = rec.size();
  track.delta_rad.assign(n, 0.0);
  if (n == 0) return track;
  const ConstraintData d = PrepareConstraintData(rec);  // t_rel relative to d.t_ref_s
  const FixedAxesResidual f = PrepareFixedAxes(d, j1, j2);
  const RobustLoss loss = RobustLoss::Make(p.loss, p.loss_scale_rad_s);
  const double t0 = rec.t_s.front(), t1 = rec.t_s.back(), half = 0.5 * p.window_s;

  double a = a0, b = b0 + a0 * (t0 - t_ref0);  // prediction for the first window centre
  double prev_c = t0;
  for (double c = t0;; c += p.step_s) {
    const double cc = std::min(c, t1);
    // predict from the previous window
    b += a * (cc - prev_c);
    prev_c = cc;
    const double a_pred = a, b_pred = b;
    const size_t lo = std::lower_bound(rec.t_s.begin(), rec.t_s.end(), cc - half) - rec.t_s.begin();
    const size_t hi = std::upper_bound(rec.t_s.begin(), rec.t_s.end(), cc + half) - rec.t_s.begin();
    WindowFit fit(d, rec.t_s, f, loss, lo, hi, cc, half);
    fit.lambda = std::max(1.0, double(hi - lo)) * p.prior_rad_s * p.prior_rad_s;
    fit.prior = Eigen::Vector2d(a_pred, b_pred);
    fit.x = fit.prior;
    const HeadingWindow w = Minimize(fit, p);
    a = w.a_rad_s;
    b = w.b_rad;
    track.windows.push_back(w);
    if (cc >= t1) break;
  }

  // blend the windows' lines with Hann weights
  std::vector<double> wsum(n, 0.0);
  for (const HeadingWindow& w : track.windows) {
    const size_t lo =
        std::lower_bound(rec.t_s.begin(), rec.t_s.end(), w.t_center_s - half) - rec.t_s.begin();
    const size_t hi =
        std::upper_bound(rec.t_s.begin(), rec.t_s.end(), w.t_center_s + half) - rec.t_s.begin();
    for (size_t k = lo; k < hi; ++k) {
      const double tau = rec.t_s[k] - w.t_center_s;
      const double weight = 0.5 * (1 + std::cos(kPi * tau / half)) + 1e-9;
      track.delta_rad[k] += weight * (w.a_rad_s * tau + w.b_rad);
      wsum[k] += weight;
    }
  }
  for (size_t k = 0; k < n; ++k) {
    if (wsum[k] > 0) track.delta_rad[k] /= wsum[k];
  }
  return track;
}

}  // namespace elbowcal
