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
  bool use_reference = true;  // zero point and signs from the recording's reference angles
  size_t zero_index = 0;      // t_r of eqs. (14), (15): the first sample, as in the seed
};

struct PipelineResult {
  // j1, j2 and the carrying angle carry the resolved signs (signs.s1, signs.s2 applied)
  CalibrationResult calibration;
  HeadingTrack heading;  // empty unless calibration.usable()
  AxisSigns signs;
  JointAngles angles;    // empty unless calibration.usable()
  double tracking_ms = 0;
  double angles_ms = 0;
};

PipelineResult RunPipeline(const Recording& rec, const PipelineParams& params = {});

// The result JSON of `elbowcal calibrate` (see README).
std::string PipelineResultToJson(const PipelineResult& r, const PipelineParams& params,
                                 const Recording& rec);

}  // namespace elbowcal
