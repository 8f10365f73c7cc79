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
};

struct HeadingTrack {
  std::vector<double> delta_rad;  // per sample, continuous (unwrapped)
  std::vector<HeadingWindow> windows;
};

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
