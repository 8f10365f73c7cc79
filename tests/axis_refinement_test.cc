// The joint refinement of the axes and delta(t) (estimator/axis_refinement.cc, RefineJointly):
// one Gauss-Newton problem in both, where refining them in turns only approaches the optimum.
#include "estimator/internal/axis_refinement.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "estimator/joint_constraint.h"
#include "tests/chain_recording.h"

namespace elbowcal {
namespace {

// The joint step from axes 1 deg off, on noisy data: the axes of the joint optimum, which the
// alternation of RefineAxes and SmoothHeading only approaches (measured on five mountings: 0.02
// to 0.07 deg, against 0.11 to 0.26 after the two alternations)
TEST(AxisRefinementTest, JointRefinementReachesTheAxesOfTheData) {
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, wander, seed, &j1, &j2);
    const ConstraintData d = PrepareConstraintData(rec);
    // a start 1 deg off in both axes, delta(t) the truth's plus 1 deg
    Eigen::Vector3d a = AxisAngle(kDegToRad, j1.unitOrthogonal()) * j1;
    Eigen::Vector3d b = AxisAngle(kDegToRad, j2.unitOrthogonal()) * j2;
    std::vector<double> delta(rec.size());
    for (size_t k = 0; k < rec.size(); ++k) delta[k] = wander(rec.t_s[k]) + kDegToRad;
    bool converged = false;
    internal::RefineJointly(d, {}, 1e-3, {}, 0.01, 10, &a, &b, &delta, &converged);
    EXPECT_TRUE(converged) << seed;
    EXPECT_LT(AngleBetweenAxes(a, j1, true) * kRadToDeg, 0.15) << seed;
    EXPECT_LT(AngleBetweenAxes(b, j2, true) * kRadToDeg, 0.15) << seed;
    double e2 = 0;
    for (size_t k = 0; k < rec.size(); ++k)
      e2 += std::pow(WrapPi(delta[k] - wander(rec.t_s[k])), 2);
    EXPECT_LT(std::sqrt(e2 / rec.size()) * kRadToDeg, 0.7) << seed;
  }
}

}  // namespace
}  // namespace elbowcal
