// Heading tracking, section 2.4 of the seed: with the joint axes fixed, the linear heading model
// delta(t) = a (t - t_c) + b is fitted again on short overlapping windows (centres t_c every
// step_s, length window_s), each warm-started from its predecessor so that delta stays continuous
// through +-180 deg. The per-sample delta(t) blends the windows' lines with Hann weights.
//
// A window with little motion carries little information about delta: a weak prior towards the
// prediction from the previous window (weight prior_rad_s^2 per sample, i.e. one rad of delta
// costs as much as a residual of prior_rad_s on every sample) keeps it defined there.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/recording.h"
#include "estimator/joint_constraint.h"
#include "estimator/options.h"

namespace elbowcal {

struct HeadingTrackerParams {
  double window_s = 4.0;      // window length [s]
  double step_s = 0.25;       // spacing of window centres [s]
  double prior_rad_s = 0.05;  // strength of the continuity prior [rad/s]
  int max_iterations = 20;    // Gauss-Newton iterations per window
  LossKind loss =
      LossKind::kNone;  // robust loss of the window fits (RobustLoss), as in calibration
  double loss_scale_rad_s = 0.05;

  void Validate() const;  // throws std::invalid_argument naming the field ("tracking.FIELD")
};

struct HeadingWindow {
  double t_center_s = 0;
  double a_rad_s = 0;  // slope of delta within the window
  double b_rad = 0;    // delta at the centre (continuous, not wrapped)
  int samples = 0;
  bool converged = false;
  double cost = 0;  // the fit's cost, the prior's term included
};

struct HeadingTrack {
  std::vector<double> delta_rad;  // per sample, continuous (unwrapped)
  std::vector<HeadingWindow> windows;
};

// One window's line with the axes fixed (f, PrepareFixedAxes of d), x = [a, b] for delta = a (t -
// t_center_s) + b on d's samples [lo, hi) (times t_s [s], on d's clock): Gauss-Newton from start
// on
//   sum_k data_weight rho(e_k^2) + (x - prior.x)^T prior.information (x - prior.x),
// rho the loss of p (and p's iterations; p.window_s the window's length). *information
// (optional): that cost's Gauss-Newton Hessian at the answer, the prior's and the weighted data's
// information together, for a next window's prior. The tracker below is the special case of a
// diagonal prior towards the previous window's prediction.
struct HeadingLinePrior {
  Eigen::Vector2d x = Eigen::Vector2d::Zero();            // [a rad/s, b rad]
  Eigen::Matrix2d information = Eigen::Matrix2d::Zero();  // in the cost's units per [a, b]^2
};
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
                               Eigen::Matrix2d* information = nullptr);

// Tracks delta(t) over the whole recording with fixed axes j1_S1, j2_S2, starting from the
// calibration's linear model delta0(t) = a0 (t - t_ref0) + b0.
HeadingTrack TrackHeading(const Recording& rec,
                          const Eigen::Vector3d& j1_S1,
                          const Eigen::Vector3d& j2_S2,
                          double a0_rad_s,
                          double b0_rad,
                          double t_ref0_s,
                          const HeadingTrackerParams& params = {});

}  // namespace elbowcal
