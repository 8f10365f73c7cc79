// One trial (runner/trial.h): the scenario simulated, the estimator run with the scenario's
// options, the metrics against its truth; the online calibrator only where the scenario asks.
#include "runner/trial.h"

#include <gtest/gtest.h>

#include <cmath>

namespace elbowcal {
namespace {

TEST(TrialTest, TheScenariosOptionsAreTheEstimators) {
  Scenario sc = DefaultScenario();
  sc.estimator.heading_model = HeadingModel::kLinear;
  const TrialOutput t = RunTrial(sc);
  EXPECT_EQ(t.params.heading_model, HeadingModel::kLinear);
  ASSERT_TRUE(t.result.calibration.usable());
  EXPECT_EQ(t.result.heading_model.rfind("linear", 0), 0u) << t.result.heading_model;
  // the metrics are the result's against this trial's truth
  const TrialMetrics again = ComputeMetrics(t.simulation.truth, t.result);
  EXPECT_EQ(t.metrics.fe_rms_deg, again.fe_rms_deg);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.0);  // the seed's worst case, drift 80 deg (measured 0.31)
  EXPECT_GT(t.metrics.total_ms, 0);
  EXPECT_TRUE(std::isnan(t.metrics.online_convergence_s));  // not asked
}

TEST(TrialTest, TheOnlineCalibratorRunsWhereTheScenarioAsks) {
  Scenario sc = DefaultScenario();
  sc.online = true;
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable());
  EXPECT_GT(t.metrics.online_us_per_sample, 0);
}

}  // namespace
}  // namespace elbowcal
