#include "estimator/heading_smoother.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "sim/scenario.h"
#include "sim/simulator.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// the angle between two axes up to sign [deg]
double AxisErrorDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return AngleBetweenAxes(a, b, true) * kRadToDeg;
}

// The smoother's blocks are bounded by the samples, not by the length of a gap in the time
// column: a recording with a gap of a million seconds (a logger's clock jump) is calibrated as
// one with a gap of ten (before, the blocks of the gap were all kept: 1e7 of them, minutes and
// gigabytes), and both as well as without the gap.
TEST(HeadingSmootherTest, ALongTimeGapCostsNoMoreThanItsSamples) {
  Scenario sc = DefaultScenario();
  sc.seed = 5;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 20;
  const Simulation sim = Simulate(sc);
  for (double gap_s : {10.0, 1e6}) {
    Recording rec = sim.recording;
    for (size_t k = rec.size() / 2; k < rec.size(); ++k) rec.t_s[k] += gap_s;
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << gap_s << ": " << Why(r);
    EXPECT_LT(AxisErrorDeg(r.calibration.j1_S1, sim.truth.j1_S1), 1.0) << gap_s;
    EXPECT_LT(AxisErrorDeg(r.calibration.j2_S2, sim.truth.j2_S2), 1.0) << gap_s;
    ASSERT_EQ(r.heading.delta_rad.size(), rec.size());
    for (double d : r.heading.delta_rad) ASSERT_TRUE(std::isfinite(d));
  }
}

}  // namespace
}  // namespace elbowcal
