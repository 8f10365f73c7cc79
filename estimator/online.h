// Online calibration (beyond the seed, which names it as future work): samples arrive one at a
// time; axes and the heading offset are re-estimated over a sliding window with warm starts.
//
// Push() stores the sample (already rotated into its earth frame: the per-sample part of
// ConstraintData) in a ring buffer of fixed capacity, so memory stays constant. Every update_s it
// refits the seed's model on the last window_s seconds: Gauss-Newton warm-started from the
// previous solution (its heading line moved to the new window centre), and the full start
// strategy when there is no usable previous solution or the warm fit got worse than a fresh one
// would (every restart_every updates, or when the warm fit's RMS residual jumps). Between updates
// the estimate is the last fit's: delta(t) extrapolated along its line, the angles from the
// current axes (neutral-pose zero point of eqs. (11), (12); the axes' signs are kept continuous
// from update to update, the first from anatomy: carrying angle positive).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "common/recording.h"
#include "estimator/calibration.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {

struct OnlineParams {
  double window_s = 8.0;      // sliding window [s]
  double update_s = 0.5;      // refit interval [s]
  double max_rate_hz = 1000;  // sizes the ring buffer: window_s * max_rate_hz samples
  int warm_iterations = 10;   // Gauss-Newton iterations of a warm refit
  int restart_every = 10;     // a full start scan every this many updates as a check
  CalibrationParams calibration;
};

struct OnlineSample {
  double t_s = 0;
  Eigen::Vector3d w_S1, w_S2;
  Eigen::Quaterniond q_E1S1, q_E2S2;
};

struct OnlineEstimate {
  bool ready = false;         // a usable fit exists
  bool identifiable = false;  // of the last fit
  Eigen::Vector3d j1_S1 = Eigen::Vector3d::Zero(), j2_S2 = Eigen::Vector3d::Zero();
  double delta_rad = 0;
  double fe_deg = 0, carrying_deg = 0, ps_deg = 0;
  bool updated = false;  // this Push refitted
};

class OnlineCalibrator {
 public:
  explicit OnlineCalibrator(const OnlineParams& params = {});
  OnlineEstimate Push(const OnlineSample& s);
  void Reset();
  size_t buffered() const { return count_; }
  int updates() const { return updates_; }

 private:
  void Refit();
  OnlineParams params_;
  // ring buffer of the parameter-independent per-sample data
  std::vector<double> t_;
  std::vector<Eigen::Matrix3d> R1_, R2_;
  std::vector<Eigen::Vector3d> w1_, w2_;
  std::vector<Eigen::Quaterniond> q1_, q2_;
  size_t head_ = 0, count_ = 0;
  ConstraintData window_;  // reused between refits (no reallocation after the first)
  double next_update_s_ = 0;
  int updates_ = 0;
  bool have_fit_ = false;
  double fit_rms_ = 0;
  LinearHeadingParams fit_;
  double fit_t_ref_s_ = 0;
  bool identifiable_ = false;
  Eigen::Vector3d j1_ = Eigen::Vector3d::Zero(), j2_ = Eigen::Vector3d::Zero();
};

// A whole recording pushed through an OnlineCalibrator, measured against reference axes (the
// offline solution, say).
struct OnlineRun {
  std::vector<OnlineEstimate> estimates;  // per sample
  double convergence_s = NAN;  // first time after which the axes stay within tol of the reference
  double mean_push_us = 0;     // wall time per Push, mean and worst [us]
  double max_push_us = 0;
  int updates = 0;
};
OnlineRun RunOnline(const Recording& rec,
                    const OnlineParams& params,
                    const Eigen::Vector3d& ref_j1,
                    const Eigen::Vector3d& ref_j2,
                    double tol_deg = 2.0);

}  // namespace elbowcal
