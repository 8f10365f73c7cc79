// The heading tracker: delta(t) over sliding windows with the axes known.
#include "estimator/heading_tracker.h"

#include <gtest/gtest.h>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

TEST(HeadingTrackerTest, FollowsAnEightyDegreeSinusoidWithTrueAxes) {
  // 80 deg amplitude, 30 s period on sensor 2, through +-180 deg thanks to an offset of 150 deg
  Scenario sc = DefaultScenario();
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {
      .kind = HeadingKind::kSinusoid, .offset_deg = 150, .amplitude_deg = 80, .period_s = 30};
  sc.motion.duration_s = 60;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  const HeadingTrack track =
      TrackHeading(sim.recording, t.j1_S1, t.j2_S2, 0.0, t.delta_deg[0] * kDegToRad, t.t_s[0]);
  double sum2 = 0;
  for (size_t k = 0; k < t.t_s.size(); ++k)
    sum2 += std::pow(Wrap180(track.delta_rad[k] * kRadToDeg - t.delta_deg[k]), 2);
  const double rms = std::sqrt(sum2 / t.t_s.size());
  EXPECT_LE(rms, 2.0);
  // and the wrap through +-180 deg left it continuous
  for (size_t k = 1; k < t.t_s.size(); ++k)
    ASSERT_LT(std::abs(track.delta_rad[k] - track.delta_rad[k - 1]), 0.05) << k;
}

// each window's line is fitted by the shared Gauss-Newton kernel: every window of a clean trial
// converges (within the default 20 iterations), with the robust losses too, and a start half a
// turn away is still brought to the same heading (the steps capped at 0.5 rad, the line search
// never raising the cost)
TEST(HeadingTrackerTest, EveryWindowConvergesAndAFarStartIsPulledBack) {
  Scenario sc = DefaultScenario();
  sc.motion.duration_s = 30;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  const double b0 = t.delta_deg[0] * kDegToRad;
  for (LossKind loss : {LossKind::kNone, LossKind::kHuber, LossKind::kCauchy}) {
    HeadingTrackerParams p;
    p.loss = loss;
    const HeadingTrack track = TrackHeading(sim.recording, t.j1_S1, t.j2_S2, 0.0, b0, t.t_s[0], p);
    ASSERT_FALSE(track.windows.empty());
    for (const HeadingWindow& w : track.windows)
      EXPECT_TRUE(w.converged) << LossName(loss) << " window at " << w.t_center_s << " s";
    double worst = 0;
    for (size_t k = 0; k < t.t_s.size(); ++k)
      worst = std::max(worst, std::abs(Wrap180(track.delta_rad[k] * kRadToDeg - t.delta_deg[k])));
    EXPECT_LT(worst, 3.0) << LossName(loss);
  }
  const HeadingTrack far = TrackHeading(sim.recording, t.j1_S1, t.j2_S2, 0.0, b0 + 1.5, t.t_s[0]);
  const size_t last = t.t_s.size() - 1;
  EXPECT_LT(std::abs(Wrap180(far.delta_rad[last] * kRadToDeg - t.delta_deg[last])), 3.0);
}

}  // namespace
}  // namespace elbowcal
