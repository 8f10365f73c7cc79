#include "runner/trial.h"

#include <chrono>

#include "estimator/online.h"

namespace elbowcal {

TrialOutput RunTrial(const Scenario& sc) {
  const auto t0 = std::chrono::steady_clock::now();
  TrialOutput out;
  out.simulation = Simulate(sc);
  out.params = sc.estimator;
  out.result = RunPipeline(out.simulation.recording, out.params);
  out.metrics = ComputeMetrics(out.simulation.truth, out.result);
  if (sc.online && out.result.calibration.usable()) {
    const OnlineParams op = OnlineParamsFrom(out.params);
    const OnlineRun run = RunOnline(
        out.simulation.recording, op, out.result.calibration.j1_S1, out.result.calibration.j2_S2);
    out.metrics.online_convergence_s = run.convergence_s;
    out.metrics.online_us_per_sample = run.mean_push_us;
  }
  out.metrics.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace elbowcal
