// The Ceres variant of the seed's solver (estimator/ceres_solver.cc): from the same data and the
// same start it reaches the Gauss-Newton solver's axes, heading line and cost.
#include <gtest/gtest.h>

#include "common/rotation.h"
#include "estimator/calibration.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

TEST(CeresSolverTest, GaussNewtonAndCeresAgree) {
  const Simulation sim = Simulate(DefaultScenario());
  CalibrationParams gn, ceres;
  ceres.solver = Solver::kCeres;
  const CalibrationResult a = Calibrate(sim.recording, gn), b = Calibrate(sim.recording, ceres);
  ASSERT_TRUE(a.usable() && b.usable());
  constexpr double kAgree = 1e-6;
  const double s1 = a.j1_S1.dot(b.j1_S1) > 0 ? 1 : -1, s2 = a.j2_S2.dot(b.j2_S2) > 0 ? 1 : -1;
  EXPECT_LT((a.j1_S1 - s1 * b.j1_S1).norm(), kAgree);
  EXPECT_LT((a.j2_S2 - s2 * b.j2_S2).norm(), kAgree);
  EXPECT_NEAR(a.a_rad_s, b.a_rad_s, kAgree);
  EXPECT_NEAR(a.b_rad, b.b_rad, kAgree);
  EXPECT_NEAR(a.cost, b.cost, kAgree * a.cost);
  EXPECT_EQ(b.solver, "ceres");
}

TEST(CeresSolverTest, LocalSolversAgreeFromTheSameStart) {
  const Simulation sim = Simulate(DefaultScenario());
  const ConstraintData d = PrepareConstraintData(sim.recording);
  const CalibrationParams options;
  const std::vector<LinearHeadingParams> starts = GlobalStarts(d, options);
  ASSERT_FALSE(starts.empty());
  const LocalSolution a = SolveGaussNewton(d, starts[0], options),
                      b = SolveCeres(d, starts[0], options);
  EXPECT_TRUE(a.converged);
  EXPECT_TRUE(b.converged);
  EXPECT_LT(AngleBetweenAxes(a.params.j1.Vector(), b.params.j1.Vector(), true), 1e-6);
  EXPECT_LT(AngleBetweenAxes(a.params.j2.Vector(), b.params.j2.Vector(), true), 1e-6);
}

}  // namespace
}  // namespace elbowcal
