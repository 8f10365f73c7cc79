// A 1-DoF joint (a hinge): its axis in each sensor's coordinates, the heading offset between the
// sensors' earth frames, and the hinge angle, from the orientations (after Laidig, Schauer, Seel
// 2017, "Exploiting kinematic constraints to compensate magnetometer disturbances when
// calculating joint angles of approximate hinge joints from orientation estimates of inertial
// sensors").
//
// The hinge axis is fixed in both segments, so it is one direction of the world seen from either
// sensor: with R1 = R(q_E1S1), R2 = R(q_E2S2), Rz = Rz(delta_k) (eq. 1 of the elbow's seed),
//
//   r_k = R1 j1_S1 - Rz R2 j2_S2 = 0                                  (3 rows, 2 independent)
//
// For delta(t) fixed the best unit axes maximize sum_k (R1 j1) . (Rz R2 j2) = j1^T M j2 with
// M = sum_k R1^T Rz R2: j1, j2 are M's first singular vectors (closed form), and with
// Rz = ez ez^T + cos (I - ez ez^T) + sin [ez]x, M is a first-order trigonometric polynomial in
// delta. The start: a scan over the seed's line delta = a (t - t_ref) + b (slopes as the elbow's
// scan, offsets every 5 deg) for the largest singular value; then Gauss-Newton on
// [theta1 phi1 theta2 phi2 a b] (spherical axes, eqs. 6, 7 of the seed) on all r_k.
//
// Observability: the axis's horizontal part carries the heading, e_k(delta) = ez . (R1 j1 x Rz R2
// j2) = |u_h| |v_h| sin(delta - delta_k*): where the axis is vertical the hinge cannot tell the
// heading offset from a turn about itself, and the angle takes up the heading's error. The axis
// is identified where the hinge turns (the second singular value of M is N |mean e^{i angle}|,
// below the first by the angle's circular spread).
//
// With the axes fixed, e_k above is the elbow smoother's FixedAxesResidual (alpha = 0) and
// u . Rz v2 = 1 its "carrying angle" (beta = 90 deg), which tells the aligned branch from the
// opposite one: heading_smoother.h follows a wandering delta(t) for the hinge as for the elbow.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "estimator/calibration.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {

struct HingeParams {
  int heading_grid = 72;  // the start scan's offsets (5 deg spacing)
  int max_iterations = 50;
  // identifiability (the duration and sample minima are CalibrationParams')
  double min_hinge_rate_deg_s = 5.0;  // RMS rate about the hinge below this: not moving
  double min_angle_spread_deg = 5.0;  // circular spread of the hinge angle below this: axis unknown
  // the RMS angle between the axis seen from either sensor above this: not a hinge [deg]
  double max_misfit_deg = 5.0;
  // the axis's RMS tilt from the vertical below this: the heading offset is not observable [deg]
  double min_axis_tilt_deg = 15.0;
  // the axis's RMS tilt from the horizontal below this: its mirror answer is not told apart from
  // it, whatever the fit says (the two differ in the sign of the axis's vertical part, which the
  // orientations' own inclination error, half a degree to a degree in motion, moves; on a
  // simulated planar swing a 0.12 deg tilt chose the wrong one on strong evidence) [deg]
  double min_mirror_tilt_deg = 0.5;
  // HingeResult::relative_singular_value below this: the axis in S1 and delta(t) are not
  // identifiable apart (about the angle in rad by which sensor 1's segment tilts)
  double min_relative_singular_value = 0.01;
  void Validate() const;  // throws std::invalid_argument naming the field ("hinge.FIELD")
};

struct HingeResult {
  Eigen::Vector3d j1_S1 = Eigen::Vector3d::UnitX();  // the hinge axis in S1 coordinates
  Eigen::Vector3d j1_S2 = Eigen::Vector3d::UnitX();  // the same axis in S2 coordinates
  LinearHeadingParams line;                          // (axes unused) a, b of delta's line
  double t_ref_s = 0;
  bool converged = false;
  int iterations = 0;
  double cost = 0;              // sum_k |r_k|^2
  double rms_misfit_deg = 0;    // RMS angle between R1 j1 and Rz R2 j2
  double rms_rate_deg_s = 0;    // RMS relative rate about the hinge
  double angle_spread_deg = 0;  // circular spread of the hinge angle (from M's singular values)
  double axis_tilt_deg = 0;     // RMS angle of the axis from the vertical (asin of |u_h| RMS)
  // sqrt(lambda_min / lambda_max) of the line fit's J^T J (the slope's column divided by half the
  // window): small where the axis in S1 and the heading offset trade off, as when sensor 1's
  // segment does not tilt (still, or turning about the vertical only)
  double relative_singular_value = 0;
  // the mirror answer's RMS misfit [deg]: the axis in S2 reversed and delta(t) turned by 180 deg,
  // which fits as well wherever the axis is horizontal (a planar swing seen without a common
  // heading: the two are told apart by the axis's vertical part only)
  double mirror_misfit_deg = 0;
};

// Sum over samples of R1^T Rz(delta_k) R2 (the matrix M above).
Eigen::Matrix3d HingeMoment(const ConstraintData& d, const std::vector<double>& delta_rad);

// The axes that fit delta(t) best (M's first singular vectors, j1 . M j2 > 0) and the spread
// measure 1 - sigma2 / sigma1.
void HingeAxesFor(const Eigen::Matrix3d& M,
                  Eigen::Vector3d* j1_S1,
                  Eigen::Vector3d* j1_S2,
                  double* gap = nullptr);

// The line's fit: scan (the slopes, sample limit and tolerances of the elbow's `scan`), then
// Gauss-Newton; diagnostics filled. Never throws for data.
HingeResult FitHingeLine(const ConstraintData& d,
                         const CalibrationParams& scan,
                         const HingeParams& params);

// Diagnostics of axes with delta(t) per sample: misfit, rate, spread, tilt (*r's axes used).
void DiagnoseHinge(const ConstraintData& d, const std::vector<double>& delta_rad, HingeResult* r);

// delta(t) of the smoother (heading_smoother.h's FixedAxesResidual) for fixed hinge axes.
FixedAxesResidual PrepareHingeFixedAxes(const ConstraintData& d,
                                        const Eigen::Vector3d& j1_S1,
                                        const Eigen::Vector3d& j1_S2);

// A unit direction perpendicular to the (unit) axis: the axis crossed with the coordinate axis
// it is least along. The hinge angle's reference direction.
Eigen::Vector3d PerpendicularTo(const Eigen::Vector3d& axis);

// The hinge angle per sample [deg]: the rotation of sensor 2 relative to sensor 1 about the axis,
// R_S1S2 = R1^T Rz(delta) R2, measured as the turn of a direction perpendicular to the axis,
// zero at sample zero_index; the sign is that of a right-handed turn about j1_S1.
std::vector<double> HingeAngleDeg(const ConstraintData& d,
                                  const Eigen::Vector3d& j1_S1,
                                  const Eigen::Vector3d& j1_S2,
                                  const std::vector<double>& delta_rad,
                                  size_t zero_index);

// The jackknife spread of the axes (with delta(t) fixed; leaving a cluster out is exact: M less
// the cluster's part): K time blocks (time_deg) and K quantile bins of the hinge angle (fe_deg);
// ps_deg stays 0.
// fold_axes (optional): the axes (in S1, in S2) with each cluster left out, of the clustering
// whose spread is the largest (for the angle's jackknife, AngleSpreadOf).
AxisSpread HingeAxisSpread(
    const ConstraintData& d,
    const std::vector<double>& delta_rad,
    const std::vector<double>& angle_deg,
    int clusters = 10,
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>* fold_axes = nullptr);

}  // namespace elbowcal
