// The estimator's options as text: what the CLI's flags, a scenario's `estimator` section and the
// Python module's keywords hold, each named as there. PipelineParamsFrom (estimator/pipeline.h)
// turns them into the typed PipelineParams, the options' one mapping; the numeric defaults are the
// typed structs' own, the named ones their names (PipelineTest pins that the defaults map to
// PipelineParams{}).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "estimator/calibration.h"
#include "estimator/heading_tracker.h"

namespace elbowcal {

struct CalibrateSettings {
  std::string solver = "gn";                          // gn, ceres
  double window_s = HeadingTrackerParams{}.window_s;  // heading tracking window [s]
  double step_s = HeadingTrackerParams{}.step_s;      // heading tracking step [s]
  std::string joint = "auto";                         // elbow, hinge, auto (PipelineParams::joint)
  bool use_reference = true;  // zero point and signs from the reference angles
  double zero_at_s = std::numeric_limits<double>::quiet_NaN();  // t_r [s]; NaN: the first sample
  std::string heading_model = "auto";  // linear, pwl, spline, smoother, auto
  std::string gyro_heading = "auto";   // off, on, auto (PipelineParams::gyro_heading)
  std::string gyro_lowpass = "auto";   // off, auto, or a cut-off in Hz (PipelineParams)
  double knots_s = 0;                  // knot spacing of pwl and spline; 0: their defaults
  std::string loss = "none";           // none, huber, cauchy
  double loss_scale_rad_s = CalibrationParams{}.loss_scale_rad_s;  // the robust loss's [rad/s]
  std::vector<double> carrying_range;  // empty, or {min, max} of |carrying angle| [deg]
  double max_axis_spread_deg = CalibrationParams{}.max_axis_spread_deg;  // [deg]
  bool despike = true;       // the Hampel filter on the gyros (PipelineParams::screening)
  std::string fusion;        // file, 6d, 9d; empty: file when it has quaternions
  double sensor2_lag_s = 0;  // sensor 2's samples this much late [s]: WithSensor2Lag first
  bool online = false;       // the online calibrator instead (CLI), or also (a sweep's trials)
};

}  // namespace elbowcal
