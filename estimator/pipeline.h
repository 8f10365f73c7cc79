// The whole method on one recording: calibration (2.1-2.3), heading tracking (2.4), sign choice
// and joint angles (2.5). What the CLI's calibrate and the sweep runner both call.
#pragma once

#include <string>

#include "common/recording.h"
#include "estimator/calibration.h"
#include "estimator/flexible_heading.h"
#include "estimator/heading_tracker.h"
#include "estimator/joint_angles.h"

namespace elbowcal {

struct PipelineParams {
  CalibrationParams calibration;
  HeadingTrackerParams tracking;
  // the heading model: "linear" (the seed: axes with delta = a t + b over the recording, then
  // either that line or the section 2.4 tracker, "linear+tracking"), "pwl" or "spline" (a
  // flexible delta(t) estimated jointly with the axes, flexible_heading.h), or "auto": of all of
  // them the one with the lowest Bayesian information criterion N_eff ln(cost) + p ln N_eff, with
  // N_eff = N (1 - rho) / (1 + rho) the effective number of independent residuals (rho: the lag-1
  // correlation of the best fit's residuals) and p the number of parameters (6 for the line,
  // 4 + 2 duration / window for the tracker, 4 + knots for pwl and spline)
  std::string heading_model = "auto";
  double pwl_knot_spacing_s = 2.0;     // knots of the piecewise-linear model [s]
  double spline_knot_spacing_s = 4.0;  // knots of the cubic B-spline model [s]
  FlexibleOptions flexible;
  double strong_evidence_bic = 10.0;  // a richer heading model must lower the BIC by more
  double min_mean_jn2 = 0.5;          // flexible fits with mean |j1 x j2|^2 below are degenerate
  double flexible_window_s = 6.0;     // windows whose linear calibrations start the flexible models
  bool use_reference = true;          // zero point and signs from the recording's reference angles
  size_t zero_index = 0;              // t_r of eqs. (14), (15): the first sample, as in the seed
};

struct PipelineResult {
  // j1, j2 and the carrying angle carry the resolved signs (signs.s1, signs.s2 applied)
  CalibrationResult calibration;
  HeadingTrack heading;       // empty unless calibration.usable(); delta_rad is the one used
  std::string heading_model;  // the model used: linear, linear+tracking, pwl or spline
  double knot_spacing_s = 0;  // of pwl or spline
  std::vector<std::pair<std::string, double>> model_bic;  // the candidates' criteria
  AxisSigns signs;
  JointAngles angles;  // empty unless calibration.usable()
  double tracking_ms = 0;
  double angles_ms = 0;
};

PipelineResult RunPipeline(const Recording& rec, const PipelineParams& params = {});

// The result JSON of `elbowcal calibrate` (see README).
std::string PipelineResultToJson(const PipelineResult& r,
                                 const PipelineParams& params,
                                 const Recording& rec);

// The angles CSV of `elbowcal calibrate`: t, fe_deg, carrying_deg, ps_deg, delta_deg (the
// tracked heading offset wrapped to (-180, 180], in the convention q_E1S2 = Rz(delta) q_E2S2).
std::string AnglesToCsv(const PipelineResult& r, const Recording& rec);

}  // namespace elbowcal
