#include "runner/trial.h"

#include <chrono>

namespace elbowcal {

PipelineParams PipelineParamsFor(const Scenario& sc) {
  PipelineParams p;
  p.calibration.solver = sc.estimator.solver;
  p.tracking.window_s = sc.estimator.window_s;
  p.tracking.step_s = sc.estimator.step_s;
  p.heading_model = sc.estimator.heading_model;
  p.calibration.loss = sc.estimator.loss;
  p.calibration.loss_scale_rad_s = sc.estimator.loss_scale_rad_s;
  p.tracking.loss = sc.estimator.loss;
  p.tracking.loss_scale_rad_s = sc.estimator.loss_scale_rad_s;
  return p;
}

TrialOutput RunTrial(const Scenario& sc) {
  const auto t0 = std::chrono::steady_clock::now();
  TrialOutput out;
  out.simulation = Simulate(sc);
  out.params = PipelineParamsFor(sc);
  out.result = RunPipeline(out.simulation.recording, out.params);
  out.metrics = ComputeMetrics(out.simulation.truth, out.result);
  out.metrics.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace elbowcal
