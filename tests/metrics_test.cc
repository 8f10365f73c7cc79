// A trial's accuracy against the truth (runner/metrics.h), on answers built by hand so that
// every column has a known value.
#include "runner/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"

namespace elbowcal {
namespace {

// four samples of truth, the axes x and z
Truth FourSamples() {
  Truth t;
  t.j1_S1 = Eigen::Vector3d::UnitX();
  t.j2_S2 = Eigen::Vector3d::UnitZ();
  t.carrying_angle_deg = 10;
  t.t_s = {0, 1, 2, 3};
  t.fe_deg = {0, 10, 20, 179};
  t.ps_deg = {0, 0, 0, 0};
  t.carrying_deg = {10, 10, 10, 10};
  t.delta_deg = {0, 0, 360, 0};
  return t;
}

TEST(MetricsTest, ErrorsAgainstTheTruthWrapAndIgnoreTheAxesSigns) {
  const Truth truth = FourSamples();
  PipelineResult r;
  r.calibration.converged = r.calibration.identifiable = true;
  r.calibration.j1_S1 = -Eigen::Vector3d(1, 0.01, 0).normalized();  // flipped, tilted
  r.calibration.j2_S2 = Eigen::Vector3d::UnitZ();
  // FE 1 deg too high at each sample (across +-180 at the last), PS off by +-2
  r.angles.fe_deg = {1, 11, 21, -180};
  r.angles.ps_deg = {2, -2, 2, -2};
  r.angles.carrying_deg = {11, 13, 11, 13};
  // delta: 1 deg off, the truth's 360 the same heading as 0
  r.heading.delta_rad = {kDegToRad, kDegToRad, kDegToRad, -kDegToRad};
  const TrialMetrics m = ComputeMetrics(truth, r);
  EXPECT_NEAR(m.axis1_err_deg, std::atan(0.01) * kRadToDeg, 1e-9);
  EXPECT_NEAR(m.axis2_err_deg, 0, 1e-9);
  EXPECT_FALSE(m.signs_ok);  // j1 points against the truth's
  EXPECT_NEAR(m.fe_offset_deg, 1, 1e-9);
  EXPECT_NEAR(m.fe_std_deg, 0, 1e-9);
  EXPECT_NEAR(m.fe_rms_deg, 1, 1e-9);
  EXPECT_NEAR(m.ps_offset_deg, 0, 1e-9);
  EXPECT_NEAR(m.ps_rms_deg, 2, 1e-9);
  EXPECT_NEAR(m.ps_std_deg, std::sqrt(16.0 / 3), 1e-9);  // the sample std (n - 1)
  EXPECT_NEAR(m.delta_rms_deg, 1, 1e-9);
  EXPECT_NEAR(m.delta_max_deg, 1, 1e-9);
  EXPECT_NEAR(m.carrying_err_deg, 2, 1e-9);
  EXPECT_NEAR(m.carrying_std_deg, std::sqrt(4.0 / 3), 1e-9);
  EXPECT_TRUE(m.identifiable && m.converged && !m.hinge);
}

TEST(MetricsTest, ARefusedAnswerHasNoAngleMetrics) {
  PipelineResult r;  // no angles, no delta(t)
  r.calibration.j1_S1 = Eigen::Vector3d::UnitX();
  r.calibration.j2_S2 = Eigen::Vector3d::UnitZ();
  const TrialMetrics m = ComputeMetrics(FourSamples(), r);
  EXPECT_EQ(m.axis1_err_deg, 0);
  EXPECT_TRUE(m.signs_ok);
  for (double x : {m.delta_rms_deg, m.fe_std_deg, m.ps_rms_deg, m.carrying_std_deg})
    EXPECT_TRUE(std::isnan(x));
}

TEST(MetricsTest, AHingeIsJudgedAgainstTheHingeItIsNearer) {
  // the PS hinge answered (its axis in S2): compared with j2 and PS, nothing else claimed
  const Truth truth = FourSamples();
  PipelineResult r;
  r.joint_model = JointModel::kHinge;
  r.calibration.j1_S1 = Eigen::Vector3d::UnitY();  // far from j1
  r.calibration.j2_S2 = Eigen::Vector3d::UnitZ();
  r.angles.fe_deg = {0.5, 0.5, 0.5, 0.5};  // the hinge angle against PS (0)
  r.angles.ps_deg = r.angles.carrying_deg = std::vector<double>(4, NAN);
  r.heading.delta_rad = {0, 0, 0, 0};
  const TrialMetrics m = ComputeMetrics(truth, r);
  EXPECT_TRUE(m.hinge);
  EXPECT_NEAR(m.axis1_err_deg, 0, 1e-9);
  EXPECT_NEAR(m.fe_rms_deg, 0.5, 1e-9);
  EXPECT_TRUE(std::isnan(m.axis2_err_deg) && std::isnan(m.ps_rms_deg) &&
              std::isnan(m.carrying_std_deg));
}

TEST(MetricsTest, TheColumnsAreTrialsCsvs) {
  TrialMetrics m;
  m.fe_rms_deg = 1.5;
  const auto columns = m.Columns();
  ASSERT_FALSE(columns.empty());
  EXPECT_EQ(columns.front().first, "axis1_err_deg");
  bool found = false;
  for (const auto& [name, value] : columns) found |= name == "fe_rms_deg" && value == 1.5;
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace elbowcal
