// Automatic anatomical calibration, sections 2.1 to 2.3 of the seed: identifies the FE axis j1 (in
// S1), the PS axis j2 (in S2) and the heading offset delta(t) = a (t - t_ref) + b from arbitrary
// arm motion, by least squares on the joint constraint (joint_constraint.h).
//
// The start does not matter (no prior on the mounting): for delta held constant the residual is
// bilinear in the axes, e_k = j1^T M_k(delta) j2 with M_k(delta) = M0_k + cos(delta) Mc_k +
// sin(delta) Ms_k, so sum_k e_k^2 is a quadratic form in vec(j1 j2^T) whose 27 x 27 moments are
// accumulated once (per time block of about a second, so that a heading slope can be scanned as
// well). Over a grid of heading offsets and slopes, alternating least squares finds the rank-one
// j1 j2^T that fits best (each half step a 3 x 3 eigenproblem); the lowest local minima over the
// grid are the starts, each refined by Gauss-Newton (or Ceres) on all six parameters, keeping the
// best.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "common/recording.h"
#include "estimator/joint_constraint.h"
#include "estimator/refusal.h"

namespace elbowcal {

struct CalibrationParams {
  Solver solver = Solver::kGaussNewton;  // Gauss-Newton on Eigen, or Ceres 2.1
  LossKind loss = LossKind::kNone;       // RobustLoss; IRLS in Gauss-Newton
  double loss_scale_rad_s = 0.05;        // the robust loss's residual scale [rad/s]
  int max_iterations = 100;              // per start
  double cost_tolerance = 1e-12;  // stop when the cost decreases by less than this, relatively
  double step_tolerance = 1e-10;  // stop when the step is shorter than this [rad]
  int heading_grid = 24;          // start-strategy grid over delta (15 deg spacing)
  int scan_als_iterations = 5;    // alternating least squares steps from a fresh start
  int scan_als_continued_iterations = 2;  // from the neighbouring grid point's solution
  int scan_fresh_every = 3;               // a fresh start at every this many offsets
  int max_starts = 4;                     // refined starts (lowest local minima over the grid)
  int race_iterations = 4;         // a later start is abandoned when after this many iterations
  double race_factor = 3.0;        // its cost is still above this times the best cost so far
  size_t scan_max_samples = 2000;  // the start scan subsamples longer recordings to this
  int scan_blocks = 16;            // time blocks of the scan (about one per second, at most this)
  // heading slopes scanned, as total change of delta over the window [deg] (each sign, and 0)
  std::vector<double> scan_heading_change_deg = {45.0, 90.0, 180.0, 360.0, 720.0};
  double scan_max_rate_deg_s = 60.0;  // slopes faster than this are not scanned

  // identifiability
  double min_duration_s = 3.0;                // shorter recordings are "too short"
  size_t min_samples = 100;                   // fewer samples are "too short"
  double min_joint_rate_deg_s = 5.0;          // RMS FE and PS angular rates below this: not excited
  double min_relative_singular_value = 1e-3;  // sigma_min / sigma_max of J (scaled) below this
  // plausibility: a converged fit can still be wrong
  // |carrying angle| outside [min, max] is refused: human elbows have 5 to 20 deg, mechanical
  // 2-DoF joints with perpendicular axes 0; the margin covers estimation error
  double min_abs_carrying_deg = 0.0;
  double max_abs_carrying_deg = 30.0;
  // the fit is refused when its RMS residual is above this fraction of the RMS relative angular
  // rate and above max_residual_to_noise times the gyro noise floor the data show (both)
  double max_relative_residual = 0.3;
  double max_residual_to_noise = 30.0;
  // the pipeline refuses axes whose jackknife spread (AxisSpread::max_deg) exceeds this [deg]
  double max_axis_spread_deg = 5.0;

  void Validate() const;  // throws std::invalid_argument naming the field
};

// How much the axes depend on which part of the data they come from: the jackknife standard
// error of each axis over K clusters of samples, linearized about the solution with delta(t)
// fixed (leaving cluster c out is one Gauss-Newton step with the normal equations of the other
// clusters, exact to first order), for three clusterings: K consecutive time blocks, and K
// quantile bins of FE and of PS. For a rigid 2-DoF joint all three are of the order of the
// noise-induced axis error; a sensor that moves on its segment moves the axes with the part of
// the data left out (soft tissue with the joint angles, a loose mount with the motion).
struct AxisSpread {
  double time_deg = 0, fe_deg = 0, ps_deg = 0;  // the larger of the two axes' standard errors
  double max_deg() const { return std::max({time_deg, fe_deg, ps_deg}); }
};
struct CalibrationResult {
  Eigen::Vector3d j1_S1 = Eigen::Vector3d::UnitZ();  // unit FE axis in S1 coordinates
  Eigen::Vector3d j2_S2 = Eigen::Vector3d::UnitY();  // unit PS axis in S2 coordinates
  double a_rad_s = 0;                                // heading offset rate
  double b_rad = 0;                                  // heading offset at t_ref, in (-pi, pi]
  double t_ref_s = 0;                                // middle of the calibration window
  double carrying_angle_deg = 0;  // 90 deg minus the angle between j1 and j2 (mean over samples)

  bool converged = false;
  bool identifiable = false;
  Refusal refusal = Refusal::kNone;  // why not identifiable or not converged (refusal.h)
  RefusalDetail refusal_detail;      // and its numbers
  // --joint auto: the hinge model's refusal too, where the 2-DoF answer is refused and the
  // hinge model was tried and refused as well (other than kNotAHinge)
  Verdict as_hinge;
  int iterations = 0;       // of the start that won
  int starts = 0;           // starts refined
  double cost = 0;          // sum of squared residuals [rad^2/s^2]
  double rms_residual = 0;  // [rad/s]
  // singular values of J, descending, with the a column divided by half the window length so
  // that all six parameters are in rad (a recording's length does not change their ratio)
  Eigen::Matrix<double, 6, 1> singular_values = Eigen::Matrix<double, 6, 1>::Zero();
  double rms_fe_rate_deg_s = 0;  // excitation of each hinge, from the identified axes
  double rms_ps_rate_deg_s = 0;
  double noise_floor_rad_s =
      0;  // gyro white noise as it reaches e, from the data's 2nd differences
  double relative_residual = 0;   // RMS residual / RMS |w_rel|
  AxisSpread axis_spread;         // set by the pipeline, once the angles are known
  double heading_missed_deg = 0;  // set by the pipeline where it refuses for it
  std::string solver;
  double solve_ms = 0;

  double Delta(double t_s) const { return a_rad_s * (t_s - t_ref_s) + b_rad; }
  bool usable() const { return converged && identifiable; }
};

// A local solve from one start.
struct LocalSolution {
  LinearHeadingParams params;
  double cost = 0;
  int iterations = 0;
  bool converged = false;
};

// abandon_above: stop (not converged) when the cost is still above it after
// options.race_iterations iterations
LocalSolution SolveGaussNewton(const ConstraintData& data,
                               const LinearHeadingParams& start,
                               const CalibrationParams& options,
                               double abandon_above = std::numeric_limits<double>::infinity());
LocalSolution SolveCeres(const ConstraintData& data,
                         const LinearHeadingParams& start,
                         const CalibrationParams& options,
                         double abandon_above = std::numeric_limits<double>::infinity());

// The start strategy alone: up to options.max_starts starting points, best first.
// weights: optional per-sample weights of the scan's moments (robust reweighting)
std::vector<LinearHeadingParams> GlobalStarts(const ConstraintData& data,
                                              const CalibrationParams& options,
                                              const std::vector<double>& weights = {});

// The jackknife spread of the axes; zero when there are fewer than 4 samples per cluster.
// fold_axes (optional): the axes with each cluster left out (unit vectors, j1 then j2), of the
// clustering whose spread is the largest: what the angles' jackknife (AngleSpreadOf) uses.
AxisSpread AxisSpreadOf(
    const ConstraintData& data,
    const Eigen::Vector3d& j1_S1,
    const Eigen::Vector3d& j2_S2,
    const std::vector<double>& delta_rad,
    const std::vector<double>& fe_deg,
    const std::vector<double>& ps_deg,
    int clusters = 10,
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>* fold_axes = nullptr);

// The jackknife standard error of an angle series [deg] from its series with each cluster left
// out (fold[c], computed with that fold's axes): per sample sqrt((K - 1) / K sum_c (x_c - mean)^2)
// of the folds' differences from `full`, each fold's mean difference taken out first (the
// angles' offsets are a matter of the zero point), as the RMS over the samples; 0 without folds.
double AngleSpreadOf(const std::vector<double>& full, const std::vector<std::vector<double>>& fold);

// The angles' stated uncertainty [deg]: the axes' part, the angles' jackknife over the axis
// spread's folds (AngleSpreadOf; fe_folds[c], ps_folds[c]: the angles with fold c's axes), in
// quadrature with the orientations' error, which the carrying angle's std over the samples shows
// (an elbow's carrying angle does not change): sqrt(se^2 + std(carrying)^2). Offline and online
// answers state it alike.
struct AngleUncertainty {
  double fe_deg = 0, ps_deg = 0;        // the stated uncertainty
  double fe_se_deg = 0, ps_se_deg = 0;  // the axes' part
  double carrying_std_deg = 0;          // the orientations' part
  double max_deg() const { return std::max(fe_deg, ps_deg); }
};
AngleUncertainty AngleUncertaintyOf(const std::vector<double>& fe_deg,
                                    const std::vector<double>& ps_deg,
                                    const std::vector<double>& carrying_deg,
                                    const std::vector<std::vector<double>>& fe_folds,
                                    const std::vector<std::vector<double>>& ps_folds);

// Calibrates on the whole recording. Never throws for data it cannot support: the result says
// so through converged / identifiable / reason.
CalibrationResult Calibrate(const Recording& rec, const CalibrationParams& options = {});
// The same on data already prepared (PrepareConstraintData), for callers that need them too.
CalibrationResult Calibrate(const ConstraintData& data, const CalibrationParams& options = {});

// Fills the diagnostics (carrying angle, singular values, excitation, identifiability) of a
// result whose axes and heading are set; shared by the solvers and by callers that fix the axes.
void Diagnose(const ConstraintData& data, const CalibrationParams& options, CalibrationResult* r);
// The same for any delta(t), given per sample (the axes in r; a, b ignored): the Jacobian's heading
// columns are a local offset and slope about that delta(t).
void DiagnoseTrack(const ConstraintData& data,
                   const CalibrationParams& options,
                   const std::vector<double>& delta_rad,
                   CalibrationResult* r);
// The gyro white noise as it reaches the residual [rad/s], from the data's second differences.
double NoiseFloor(const ConstraintData& data);

}  // namespace elbowcal
