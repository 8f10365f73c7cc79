// One trial: simulate a scenario, run the estimator with the scenario's options, measure.
#pragma once

#include "estimator/pipeline.h"
#include "runner/metrics.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace elbowcal {

struct TrialOutput {
  Simulation simulation;
  PipelineParams params;
  PipelineResult result;
  TrialMetrics metrics;
};

TrialOutput RunTrial(const Scenario& scenario);

}  // namespace elbowcal
