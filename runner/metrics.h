// Accuracy of one trial: the estimator's output against the simulator's truth.
// Column names are those of trials.csv.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "estimator/pipeline.h"
#include "sim/simulator.h"

namespace elbowcal {

struct TrialMetrics {
  double axis1_err_deg = 0;  // angle between estimated and true j1, up to sign
  double axis2_err_deg = 0;
  double delta_rms_deg = 0;  // tracked minus true relative heading offset, modulo 360 deg
  double delta_max_deg = 0;
  // angle errors (estimate - truth) after the zero point: mean, standard deviation, RMS
  double fe_offset_deg = 0, fe_std_deg = 0, fe_rms_deg = 0;
  double ps_offset_deg = 0, ps_std_deg = 0, ps_rms_deg = 0;
  double carrying_err_deg = 0;  // mean estimated carrying angle minus the true one
  double carrying_std_deg = 0;  // standard deviation of the estimated carrying angle
  bool signs_ok = false;        // j1 and j2 point as the truth's (not just up to sign)
  bool converged = false;
  bool identifiable = false;
  // the answer is the hinge model's (PipelineResult::joint_model): axis1 is then the hinge axis
  // against the true axis it is nearer (FE's in S1 or PS's in S2), FE the hinge angle against
  // that angle, and axis2, PS and carrying are NaN
  bool hinge = false;
  int iterations = 0;
  double solve_ms = 0;
  // online calibration (estimator.online): time until the axes stay within 2 deg of the offline
  // solution, and the mean cost of one sample; NaN when not run or never converged
  double online_convergence_s = NAN;
  double online_us_per_sample = NAN;
  double total_ms = 0;  // simulate + calibrate + track + angles + metrics

  // (name, value) in trials.csv column order
  std::vector<std::pair<std::string, double>> Columns() const;
};

// angle metrics are NaN when the result is not usable (no angles computed)
TrialMetrics ComputeMetrics(const Truth& truth, const PipelineResult& result);

}  // namespace elbowcal
