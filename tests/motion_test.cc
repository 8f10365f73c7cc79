// The simulator's motions: in the arm's range, of the speed's duration.
#include "sim/motion.h"

#include <gtest/gtest.h>

#include "sim/simulator.h"

namespace elbowcal {
namespace {

TEST(MotionTest, MotionsStayInAnatomicalRange) {
  for (const char* kind :
       {"pick_and_place", "drinking", "random", "fe_only", "ps_only", "shoulder_only"}) {
    for (const char* speed : {"slow", "fast"}) {
      Scenario sc = DefaultScenario();
      sc.motion.kind = MotionKindFromName(kind);
      sc.motion.speed = MotionSpeedFromName(speed);
      sc.motion.amplitude_deg = 90;
      const Simulation sim = Simulate(sc);
      for (size_t k = 0; k < sim.truth.t_s.size(); ++k) {
        ASSERT_GE(sim.truth.fe_deg[k], kFeMinDeg) << kind;
        ASSERT_LE(sim.truth.fe_deg[k], kFeMaxDeg) << kind;
        ASSERT_GE(sim.truth.ps_deg[k], kPsMinDeg) << kind;
        ASSERT_LE(sim.truth.ps_deg[k], kPsMaxDeg) << kind;
      }
    }
  }
}

TEST(MotionTest, TaskDurationsFollowSpeed) {
  for (auto [speed, duration] : {std::pair{"slow", 17.0}, {"medium", 12.0}, {"fast", 7.0}}) {
    Scenario sc = DefaultScenario();
    sc.motion.speed = MotionSpeedFromName(speed);
    EXPECT_NEAR(Simulate(sc).recording.duration_s(), duration, 1e-9);
  }
}

}  // namespace
}  // namespace elbowcal
