// The joint angles of eq. (13), their zero point at t_r and the axes' signs.
#include "estimator/joint_angles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "estimator/pipeline.h"
#include "sim/simulator.h"
#include "tests/test_trial.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

constexpr double kAngleRmsTolDeg = 1.5;  // the seed's angles on the default scenario

TEST(JointAnglesTest, ZeroPointFromReferenceMakesAnglesMatchAtTr) {
  const PipelineTrial t = RunPipelineTrial(DefaultScenario());
  const JointAngles& a = t.result.angles;
  ASSERT_TRUE(a.zeroed_from_reference);
  EXPECT_NEAR(a.fe_deg[0], t.sim.recording.ref_fe_deg[0], 1e-9);
  EXPECT_NEAR(a.ps_deg[0], t.sim.recording.ref_ps_deg[0], 1e-9);
}

TEST(JointAnglesTest, WithoutReferenceCarryingIsPositiveAndOffsetsAreConstant) {
  PipelineParams p = SeedMethod();
  p.use_reference = false;
  const PipelineTrial t = RunPipelineTrial(DefaultScenario(), p);
  ASSERT_TRUE(t.result.calibration.usable());
  EXPECT_FALSE(t.result.angles.zeroed_from_reference);
  EXPECT_GT(t.result.calibration.carrying_angle_deg, 0);
  // the neutral pose of the axes shifts FE and PS by constants: the error's spread stays small
  EXPECT_LE(t.metrics.fe_std_deg, kAngleRmsTolDeg);
  EXPECT_LE(t.metrics.ps_std_deg, kAngleRmsTolDeg);
}

// with reference angles the signs come from them; a long recording (beyond the 2000 samples
// the rule looks at) is decided the same, for each of the four sign flips of the true axes
TEST(AxisSignsTest, ReferenceAnglesFixTheSignsOfLongRecordingsToo) {
  for (double duration : {10.0, 60.0}) {
    Scenario sc = DefaultScenario();
    sc.motion.kind = MotionKind::kRandom;
    sc.motion.duration_s = duration;
    const Simulation sim = Simulate(sc);
    ASSERT_TRUE(sim.recording.has_reference);
    const Recording& rec = sim.recording;
    std::vector<double> delta(rec.size());
    for (size_t k = 0; k < rec.size(); ++k) delta[k] = sim.truth.delta_deg[k] * kDegToRad;
    for (double f1 : {1.0, -1.0}) {
      for (double f2 : {1.0, -1.0}) {
        const AxisSigns s =
            ResolveAxisSigns(rec, f1 * sim.truth.j1_S1, f2 * sim.truth.j2_S2, delta, 7);
        EXPECT_EQ(s.s1, f1) << duration << " s";
        EXPECT_EQ(s.s2, f2) << duration << " s";
        EXPECT_EQ(s.how, "reference angles");
      }
    }
  }
}

}  // namespace
// The simulator's reference angles are the truth, on the IMUs' clock: shifted by a known lag (a
// motion-capture system's latency, linearly interpolated), the answer's angles find it.
TEST(ReferenceClockTest, TheReferencesLagIsFoundToAFractionOfASample) {
  const Simulation sim = Simulate(DefaultScenario());  // 100 Hz, reference angles on
  for (double lag_s : {0.0, 0.025, -0.013, 0.0437}) {
    Recording rec = sim.recording;
    for (std::vector<double>* ref : {&rec.ref_fe_deg, &rec.ref_carrying_deg, &rec.ref_ps_deg}) {
      const std::vector<double> orig = *ref;
      for (size_t k = 0; k < rec.size(); ++k) {
        // the reference sample k holds the truth at t_k - lag (late for a positive lag)
        const double at = rec.t_s[k] - lag_s, u = (at - rec.t_s[0]) / 0.01;
        const long i = std::clamp(static_cast<long>(std::floor(u)), 0L, long(rec.size()) - 2);
        (*ref)[k] = orig[i] + (u - i) * (orig[i + 1] - orig[i]);
      }
    }
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << "lag " << lag_s << ": " << Why(r);
    ASSERT_TRUE(r.angles.zeroed_from_reference);
    // within a fifth of the 10 ms sample period
    EXPECT_NEAR(r.reference_clock.lag_s, lag_s, 0.002) << "lag " << lag_s;
    EXPECT_LE(r.reference_clock.spread_at_lag_deg, r.reference_clock.spread_at_zero_deg + 1e-9);
    if (lag_s != 0) {  // the lag is most of the disagreement as recorded
      EXPECT_LT(r.reference_clock.spread_at_lag_deg, 0.6 * r.reference_clock.spread_at_zero_deg)
          << "lag " << lag_s;
    }
  }
  // without reference angles nothing is claimed
  Recording none = sim.recording;
  none.has_reference = false;
  EXPECT_TRUE(std::isnan(RunPipeline(none).reference_clock.lag_s));
}

}  // namespace elbowcal
