#include "estimator/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "common/stats.h"
#include "runner/trial.h"
#include "sim/scenario.h"

namespace elbowcal {
namespace {

// The angles' stated uncertainty against their true error (the truth's FE and PS), on fixed
// mounts, a loose mount (5 deg, slow) and a soft one (3 deg at up to 10 Hz): the error's std is
// of the uncertainty's size (measured ratios 0.7 to 1.9), while the axes' jackknife alone states
// a tenth to a quarter of it.
TEST(PipelineTest, TheAnglesStatedUncertaintyIsOfTheErrorsSize) {
  struct Case {
    const char* name;
    double loose_deg, bandwidth_hz, duration_s, rate_hz;
  };
  for (const Case& c :
       {Case{"fixed", 0, 1, 30, 100}, Case{"loose", 5, 1, 60, 40}, Case{"soft", 3, 10, 60, 40}}) {
    for (uint64_t seed = 2; seed <= 4; ++seed) {
      Scenario sc = DefaultScenario();
      sc.seed = seed;
      sc.motion.kind = "random";
      sc.motion.duration_s = c.duration_s;
      sc.motion.rate_hz = c.rate_hz;
      sc.mounting.s1.loose_deg = c.loose_deg;
      sc.mounting.s1.loose_bandwidth_hz = c.bandwidth_hz;
      const TrialOutput t = RunTrial(sc);
      ASSERT_TRUE(t.result.calibration.usable()) << c.name << " " << seed;
      const double fe = t.metrics.fe_std_deg, ps = t.metrics.ps_std_deg;
      const auto& u = t.result.angle_uncertainty;
      EXPECT_GT(fe / u.fe_deg, 0.5) << c.name << " seed " << seed;
      EXPECT_LT(fe / u.fe_deg, 2.5) << c.name << " seed " << seed;
      EXPECT_GT(ps / u.ps_deg, 0.5) << c.name << " seed " << seed;
      EXPECT_LT(ps / u.ps_deg, 2.5) << c.name << " seed " << seed;
      EXPECT_LT(t.result.angle_se.fe_deg, u.fe_deg);
    }
  }
}

}  // namespace
}  // namespace elbowcal
