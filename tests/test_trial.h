// A simulated trial through the pipeline with given options, and its metrics against the truth
// (the runner's RunTrial takes its options from the scenario instead).
#pragma once

#include "estimator/pipeline.h"
#include "runner/metrics.h"
#include "sim/simulator.h"

namespace elbowcal {

struct PipelineTrial {
  Simulation sim;
  PipelineResult result;
  TrialMetrics metrics;
};

inline PipelineTrial RunPipelineTrial(const Scenario& sc, const PipelineParams& params = {}) {
  PipelineTrial t;
  t.sim = Simulate(sc);
  t.result = RunPipeline(t.sim.recording, params);
  t.metrics = ComputeMetrics(t.sim.truth, t.result);
  return t;
}

// the seed's method (heading_model linear: the line, then the line or tracking)
inline PipelineParams SeedMethod() {
  PipelineParams p;
  p.heading_model = HeadingModel::kLinear;
  return p;
}

}  // namespace elbowcal
