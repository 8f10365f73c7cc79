// The whole method on one recording: calibration (2.1-2.3), heading tracking (2.4), sign choice
// and joint angles (2.5). What the CLI's calibrate and the sweep runner both call.
#pragma once

#include <limits>
#include <optional>
#include <string>

#include "common/recording.h"
#include "estimator/calibration.h"
#include "estimator/flexible_heading.h"
#include "estimator/heading_smoother.h"
#include "estimator/heading_tracker.h"
#include "estimator/hinge.h"
#include "estimator/joint_angles.h"
#include "estimator/screening.h"
#include "fusion/recording_fusion.h"

namespace elbowcal {

struct PipelineParams {
  // where the orientations come from (fusion/recording_fusion.h); unset: the file's quaternions
  // when the recording has them, else 6d. Fusion runs on the despiked gyros, and the convention
  // check, which compares the gyros with another program's orientations, is then skipped.
  std::optional<fusion::Source> orientation_source;
  fusion::FilterParams fusion;
  // Fused orientations (6d, 9d): the accelerometer time constants tried besides
  // fusion.tau_acc_s [s]. A sensor on a soft pad tilts with the site's acceleration, a rigid one
  // does not, and what suits one does not suit the other; the data tell which by how constant
  // the carrying angle stays: the answer whose stated angle uncertainty (angle_uncertainty) is
  // the smallest is kept where it is at least kFusionTauMargin (a tenth) below fusion.tau_acc_s's
  // (or where that one is refused). Not where the fusion restarts after a long time gap (each
  // restart's settling favours the short ones). Empty: fusion.tau_acc_s only.
  std::vector<double> fusion_tau_acc_choices_s = {0.5, 1.0, 4.0};
  ScreeningParams screening;  // despiking and the convention check, before anything else
  CalibrationParams calibration;
  HeadingTrackerParams tracking;
  // the heading model:
  // - "linear": the seed, axes with delta = a t + b over the recording, then either that line or
  //   the section 2.4 tracker ("linear+tracking"), whichever has the lower Bayesian information
  //   criterion N_eff ln(cost) + p ln N_eff (N_eff = N (1 - rho) / (1 + rho), rho the lag-1
  //   correlation of the line's residuals; p = 6 for the line, 4 + 2 duration / window for the
  //   tracker);
  // - "pwl", "spline": a flexible delta(t) estimated jointly with the axes (flexible_heading.h);
  // - "smoother": the state-space smoother of delta(t) (heading_smoother.h) alternating with the
  //   axes, which follows wandering and jumping offsets;
  // - "auto" (default): the smoother, whose evidence falls back to the seed's line (and then the
  //   line's joint estimate is used) unless the data clearly show more than a straight delta(t).
  HeadingModel heading_model = HeadingModel::kAuto;
  HeadingSmootherParams smoother;
  int smoother_axes_rounds = 2;    // alternations of the smoother with the axes
  double smoother_window_s = 8.0;  // windows whose lines give more starts of the axes [s]
  int smoother_start_windows = 4;  // how many (spread over recordings of two windows or more)
  int smoother_window_heading_grid = 12;  // their start scans' grid over delta (30 deg spacing)
  double pwl_knot_spacing_s = 2.0;        // knots of the piecewise-linear model [s]
  double spline_knot_spacing_s = 4.0;     // knots of the cubic B-spline model [s]
  FlexibleOptions flexible;
  double strong_evidence_bic = 10.0;  // a richer heading model must lower the BIC by more
  double min_mean_jn2 = 0.5;          // flexible fits with mean |j1 x j2|^2 below are degenerate
  double flexible_window_s = 6.0;     // windows whose linear calibrations start the flexible models
  // the heading each sensor's orientations turn by without its gyro (UnexplainedHeading: a 9D
  // filter's magnetometer corrections, which the gyro does not see) taken out of delta(t) before
  // it is modelled: the heading model sees Rz(eps1 - eps2) q_E2S2 and fits the rest (the gyros'
  // bias and noise integrated), and the result's delta(t) is the sum. kAuto: where the seed's
  // line fits the recording so turned better on strong evidence (strong_evidence_bic; a 6D
  // filter's heading follows its gyro, so there is little to take out and the line decides).
  GyroHeading gyro_heading = GyroHeading::kAuto;
  // the constraint's gyros low-passed (gyro_lowpass.h: soft mounts, a sensor that wobbles on its
  // segment). kOff: as recorded. kFixed: at gyro_lowpass_hz. kAuto (default): as recorded, and
  // where that answer is refused or its axis spread is above gyro_lowpass_try_above_spread_deg,
  // also at each cut-off of gyro_lowpass_grid_hz below 0.45 times the sample rate; the answer
  // with the smallest axis spread is kept (PipelineResult::gyro_lowpass_tried lists them).
  GyroLowpass gyro_lowpass = GyroLowpass::kAuto;
  double gyro_lowpass_hz = 0;                                              // kFixed's cut-off [Hz]
  std::vector<double> gyro_lowpass_grid_hz = {8.0, 5.66, 4.0, 2.83, 2.0};  // half octaves [Hz]
  double gyro_lowpass_try_above_spread_deg = 1.0;                          // [deg]
  // where the gyro heading is left in (off, or auto keeping the orientations as given): refuse
  // when the heading model's delta(t) is further than this RMS from the orientations' own turns
  // beyond a line on each 20 s (the gyros' bias integrated) [deg]
  double max_heading_missed_deg = 5.0;
  // refuse where the angles' stated uncertainty (PipelineResult::angle_uncertainty, FE or PS)
  // is above this [deg]: the carrying angle then varies by tens of degrees, which no elbow does
  // (human arms: about 10 deg of soft tissue)
  double max_angle_uncertainty_deg = 20.0;
  // the joint model (options.h): kAuto (default) answers with the 2-DoF elbow where it is
  // identifiable, and with the hinge (hinge.h) where the elbow's answer is refused as degenerate
  // (parallel axes, one hinge not excited, ill-conditioned, not converged, or axes that depend on
  // the part of the recording) and the hinge passes its own checks. The hinge takes the heading
  // models linear, smoother and auto (pwl and spline are the elbow's).
  JointModel joint = JointModel::kAuto;
  HingeParams hinge;
  bool use_reference = true;  // zero point and signs from the recording's reference angles
  size_t zero_index = 0;      // t_r of eqs. (14), (15): the first sample, as in the seed
  // t_r as a time [s, the recording's clock] instead: the nearest sample (NaN: zero_index).
  // Outside the recording's span RunPipeline throws std::invalid_argument naming zero_at.
  double zero_at_s = std::numeric_limits<double>::quiet_NaN();

  // throws std::invalid_argument naming the field ("pipeline.FIELD", or the member's own
  // Validate's "calibration.FIELD", ...); RunPipeline calls it first
  void Validate() const;
};

// one cut-off the automatic gyro low-pass tried, and the axis spread of its answer
struct LowpassTrial {
  double cutoff_hz = 0;        // 0: the gyros as recorded
  double axis_spread_deg = 0;  // AxisSpread::max_deg; infinity where the answer was refused
};

struct PipelineResult {
  // the model of the answer; for kHinge, calibration.j1_S1 and j2_S2 are the hinge axis in S1
  // and in S2, calibration.carrying_angle_deg is NaN, angles.fe_deg is the hinge angle (PS and
  // carrying NaN), and `hinge` holds its diagnostics
  JointModel joint_model = JointModel::kElbow;
  HingeResult hinge;
  fusion::Source orientation_source = fusion::Source::kFile;  // the orientations used
  double fusion_tau_acc_s = 0;  // fused: the accelerometer time constant chosen [s] (0: file)
  // what the checks found; the screened recording is what was used (heading.delta_rad is its
  // delta(t), also where the gyro heading was taken out before the heading model)
  ScreeningResult screening;
  // j1, j2 and the carrying angle carry the resolved signs (signs.s1, signs.s2 applied)
  CalibrationResult calibration;
  HeadingTrack heading;  // empty unless calibration.usable(); delta_rad is the one used
  // eps1 - eps2 per sample where it was taken out (PipelineParams::gyro_heading), else empty;
  // heading.delta_rad and (where the answer is usable) the calibration's summary line then
  // include it; a refused answer's line and the smoother's delta_rad do not
  std::vector<double> gyro_heading_rad;
  std::string heading_model;  // the model used: linear, linear+tracking, pwl, spline or smoother
  HeadingSmootherResult smoother;  // the smoother's fit (heading models smoother and auto)
  double knot_spacing_s = 0;       // of pwl or spline
  std::vector<std::pair<std::string, double>> model_bic;  // the candidates' criteria
  double gyro_lowpass_hz = 0;  // the constraint's gyros low-passed at this cut-off (0: not)
  // the robust loss's scale used [rad/s]: the given one, or 3x the gyro noise floor the data
  // show where that is larger (a scale below the noise makes every sample an outlier)
  double loss_scale_rad_s = 0;
  std::vector<LowpassTrial> gyro_lowpass_tried;  // under GyroLowpass::kAuto, where it tried
  AxisSigns signs;
  size_t zero_index = 0;  // the sample t_r whose reference angles set the zero point
  JointAngles angles;     // empty unless calibration.usable()
  // the reference's clock against the IMUs' that the angles show (EstimateReferenceClock), where
  // the recording's reference angles set the signs and zero point; NaN otherwise
  ReferenceClock reference_clock;
  // how well the data pin the angles: the jackknife standard error of the FE and PS series
  // (AngleSpreadOf, with the axes of the axis spread's folds) [deg]. The part of the angles'
  // error that the axes carry; the orientations' own errors add to it. For a hinge: fe_deg is
  // the hinge angle's, ps_deg 0.
  struct {
    double fe_deg = 0, ps_deg = 0;
  } angle_se;
  // the angles' stated uncertainty [deg]: sqrt(angle_se^2 + s^2) with s the orientations' error
  // the data show in the one angle that must be constant, the carrying angle's standard
  // deviation over the recording (elbow), or the hinge's RMS misfit / sqrt 2 (the axis seen
  // from the two sensors differs in two directions); taken as the same about the other axes;
  // and, in quadrature, the orientations' error a gyro's clipped runs leave (saturation_deg:
  // their own correction after each run, SaturationErrorRms). Measured: the true angle error
  // std is 0.7 to 1.5 times it on simulated loose and soft mounts and on the real chain
  // recordings (docs/verdicts.md).
  struct {
    double fe_deg = 0, ps_deg = 0;
    double saturation_deg = 0;
  } angle_uncertainty;
  double tracking_ms = 0;
  double angles_ms = 0;
};

PipelineResult RunPipeline(const Recording& rec, const PipelineParams& params = {});

// the range of r.gyro_heading_rad over the recording [rad]; 0 where it was not taken out
double GyroHeadingRangeRad(const PipelineResult& r);

// The selection rule of the heading models linear, pwl and spline, a pure function:
//   rho   = lag-1 correlation of the reference candidate's residuals (clamped to [0, 0.99]),
//   N_eff = max(2, N (1 - rho) / (1 + rho))  (effectively independent residuals),
//   BIC_i = N_eff ln(cost_i) + p_i ln(N_eff),
// and from the fewest parameters up, a candidate replaces the current choice only when its BIC is
// lower by more than strong_evidence (strong evidence for the richer model).
struct BicCandidate {
  const std::vector<double>* residuals = nullptr;  // per sample (weighted by sqrt(rho') if robust)
  double cost = 0;                                 // sum of rho(e^2)
  double parameters = 0;                           // effective number of parameters
};
struct BicChoice {
  std::vector<double> bic;  // per candidate
  size_t chosen = 0;
  double lag1_correlation = 0;
  double n_eff = 0;
};
BicChoice SelectByBic(const std::vector<BicCandidate>& candidates,
                      size_t reference,
                      double strong_evidence);

// The options the front ends (the CLI's flags, a scenario's `estimator` keys, Python's keywords)
// set as one and PipelineParams holds twice, each set here alone: the robust loss and its scale
// are the calibration's and the heading tracker's; the knot spacing is pwl's and spline's.
void SetLoss(PipelineParams& params, LossKind loss);
void SetLossScale(PipelineParams& params, double scale_rad_s);
void SetKnotSpacing(PipelineParams& params, double spacing_s);

// Sensor 2's samples lag_s late (two clocks not synchronized; negative: early): each sample of
// sensor 1 paired with sensor 2's lag_s later (Recording::PairSensor2Later), the rows left
// unpaired at the ends dropped. Throws std::invalid_argument naming sensor2_lag unless lag_s is
// a whole number of samples of a time column without gaps. 0: the recording as it is.
Recording WithSensor2Lag(const Recording& rec, double lag_s);

}  // namespace elbowcal
