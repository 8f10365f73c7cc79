// The whole method on one recording: calibration (2.1-2.3), heading tracking (2.4), sign choice
// and joint angles (2.5). What the CLI's calibrate and the sweep runner both call.
#pragma once

#include <string>

#include "common/recording.h"
#include "estimator/calibration.h"
#include "estimator/heading_tracker.h"
#include "estimator/joint_angles.h"

namespace elbowcal {

struct PipelineParams {
  CalibrationParams calibration;
  HeadingTrackerParams tracking;
  // which delta(t) compensates the orientations: "tracked" (section 2.4, windows), "linear" (the
  // calibration's a (t - t_ref) + b over the whole recording), or "auto": the one with the lower
  // Bayesian information criterion N_eff ln(cost) + p ln N_eff, with N_eff = N (1 - rho) / (1 + rho)
  // the effective number of independent residuals (rho: their lag-1 correlation), p = 2 for the
  // line and p = 2 duration / window for the tracker
  std::string delta_model = "auto";
  bool use_reference = true;  // zero point and signs from the recording's reference angles
  size_t zero_index = 0;      // t_r of eqs. (14), (15): the first sample, as in the seed
};

struct PipelineResult {
  // j1, j2 and the carrying angle carry the resolved signs (signs.s1, signs.s2 applied)
  CalibrationResult calibration;
  HeadingTrack heading;  // empty unless calibration.usable(); delta_rad is the one used
  std::string delta_model;        // "tracked" or "linear": what was used
  double cost_tracked = 0, cost_linear = 0;  // sum of squared residuals with either delta(t)
  double bic_tracked = 0, bic_linear = 0;
  AxisSigns signs;
  JointAngles angles;    // empty unless calibration.usable()
  double tracking_ms = 0;
  double angles_ms = 0;
};

PipelineResult RunPipeline(const Recording& rec, const PipelineParams& params = {});

// The result JSON of `elbowcal calibrate` (see README).
std::string PipelineResultToJson(const PipelineResult& r, const PipelineParams& params,
                                 const Recording& rec);

// The angles CSV of `elbowcal calibrate`: t, fe_deg, carrying_deg, ps_deg, delta_deg (the
// tracked heading offset wrapped to (-180, 180], in the convention q_E1S2 = Rz(delta) q_E2S2).
std::string AnglesToCsv(const PipelineResult& r, const Recording& rec);

}  // namespace elbowcal
