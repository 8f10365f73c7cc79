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
    HeadingWindow w;
    w.t_center_s = cc;
    w.samples = static_cast<int>(hi - lo);
    const double lambda = std::max(1.0, double(hi - lo)) * p.prior_rad_s * p.prior_rad_s;
    const double a_scale = half * half;  // the prior on a counts over the half window
    for (int it = 0; it < p.max_iterations; ++it) {
      // normal equations of [a b] with the prior; e = alpha + beta cos + gamma sin
      Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
      Eigen::Vector2d g = Eigen::Vector2d::Zero();
      H(0, 0) = lambda * a_scale;
      H(1, 1) = lambda;
      g << lambda * a_scale * (a - a_pred), lambda * (b - b_pred);
      // delta_k = a (t_k - cc) + b = a t_rel_k + (b - a (cc - t_ref))
      internal::HeadingPhase phase(d, a, b - a * (cc - d.t_ref_s), lo);
      double h00 = 0, h01 = 0, h11 = 0, g0 = 0, g1 = 0;
      for (size_t k = lo; k < hi; ++k, phase.Next()) {
        const double c = phase.c(), sn = phase.s(), tau = rec.t_s[k] - cc;
        const double e = f.alpha[k] + f.beta[k] * c + f.gamma[k] * sn;
        const double de = -f.beta[k] * sn + f.gamma[k] * c;
        // IRLS weight rho'(e^2) of the robust loss (1 without one)
        double rho = 0, wgt = 1.0;
        if (loss.kind != LossKind::kNone) loss.Evaluate(e * e, &rho, &wgt);
        const double wde2 = wgt * de * de;
        h00 += wde2 * tau * tau;
        h01 += wde2 * tau;
        h11 += wde2;
        g0 += wgt * e * de * tau;
        g1 += wgt * e * de;
      }
      H(0, 0) += h00;
      H(0, 1) += h01;
      H(1, 0) += h01;
      H(1, 1) += h11;
      g += Eigen::Vector2d(g0, g1);
      const Eigen::Vector2d dx = -H.ldlt().solve(g);
      // keep steps moderate: the cost is periodic in b
      const double scale = std::min(1.0, 0.5 / std::max(1e-12, std::abs(dx[1])));
      a += scale * dx[0];
      b += scale * dx[1];
      if (std::abs(dx[1]) < 1e-9 && std::abs(dx[0]) * half < 1e-9) {
        w.converged = true;
        break;
      }
    }
    w.a_rad_s = a;
    w.b_rad = b;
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
