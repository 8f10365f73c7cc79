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

}  // namespace
}  // namespace elbowcal
