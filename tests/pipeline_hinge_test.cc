// The hinge model in the pipeline (estimator/pipeline_hinge.cc): --joint auto answers flexion
// with a moving shoulder as a hinge, keeps the elbow where both hinges move, and refuses what
// neither model can answer.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "estimator/pipeline.h"
#include "runner/trial.h"
#include "sim/scenario.h"
#include "tests/test_paths.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// Flexion alone with the shoulder moving: the elbow model refuses it as degenerate, the default
// joint model answers with the hinge, its angle as accurate as FE is on random motion.
TEST(PipelineHingeTest, FlexionWithTheShoulderMovingIsAnsweredAsAHinge) {
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = MotionKind::kFeShoulder;
    sc.motion.duration_s = 30;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
    EXPECT_EQ(t.result.joint_model, JointModel::kHinge);
    EXPECT_LT(t.metrics.axis1_err_deg, 0.5);
    EXPECT_LT(t.metrics.fe_rms_deg, 0.8);
    EXPECT_TRUE(std::isnan(t.metrics.ps_rms_deg));
    sc.estimator.joint = JointModel::kElbow;
    EXPECT_FALSE(RunTrial(sc).result.calibration.usable());
  }
}

// A planar swing (shoulder flexion and FE about parallel horizontal axes, the pendulum's): the
// hinge's mirror answer fits the constraint as well, so without reference angles the heading
// offset is not observable (refused, saying so); with them, the branch whose angle follows them
// is taken, as accurate as the hinge is elsewhere.
TEST(PipelineHingeTest, ReferenceAnglesTellAPlanarSwingFromItsMirror) {
  const std::string path = TempPath("pipeline_hinge_test_planar.csv");
  {
    std::ofstream f(path);
    f.precision(10);
    f << "t,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,fe_deg,ps_deg\n";
    for (int i = 0; i <= 3000; ++i) {
      const double t = 0.01 * i;
      f << t << "," << 20 * std::sin(2 * kPi * 0.7 * t) << ",0,0,"
        << 60 + 35 * std::sin(2 * kPi * 1.1 * t + 0.8) << ",0\n";
    }
  }
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = MotionKind::kReplay;
    sc.motion.file = path;
    sc.estimator.joint = JointModel::kHinge;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << seed << ": " << Why(t.result);
    EXPECT_LT(t.metrics.axis1_err_deg, 0.5) << seed;
    EXPECT_LT(t.metrics.fe_rms_deg, 0.8) << seed;  // (measured 0.29 to 0.35)
    sc.reference.enabled = false;
    const TrialOutput bare = RunTrial(sc);
    EXPECT_EQ(bare.result.calibration.refusal, Refusal::kHeadingUnobservable) << seed;
    // the orientations of a 9D filter on the simulated signals: the axis 0.1 deg from the
    // horizontal, which their inclination error (0.4 to 0.9 deg RMS) moves, so its mirror is
    // not told apart (before, the mirror's worse fit decided, wrongly: the angle 18 to 36 deg off
    // at a stated 0.03); fused here with the magnetometer, their common heading tells it
    sc.sensors.orientation.source = OrientationSource::kFusion9d;
    const TrialOutput from_file = RunTrial(sc);
    EXPECT_EQ(from_file.result.calibration.refusal, Refusal::kHeadingUnobservable)
        << seed << ": " << Why(from_file.result);
    sc.estimator.orientation_source = fusion::Source::k9D;
    const TrialOutput fused = RunTrial(sc);
    ASSERT_TRUE(fused.result.calibration.usable()) << seed << ": " << Why(fused.result);
    EXPECT_EQ(fused.result.joint_model, JointModel::kHinge);
    EXPECT_LT(fused.metrics.fe_std_deg, 2.0) << seed;
  }
  std::filesystem::remove(path);
}

// With the upper arm still, the axis in sensor 1 and the heading offset trade off: refused, and
// the reason says so.
TEST(PipelineHingeTest, AStillUpperArmIsRefused) {
  Scenario sc = DefaultScenario();
  sc.seed = 2;
  sc.motion.kind = MotionKind::kFeOnly;
  sc.estimator.joint = JointModel::kHinge;
  const TrialOutput t = RunTrial(sc);
  EXPECT_FALSE(t.result.calibration.usable());
  EXPECT_EQ(t.result.calibration.refusal, Refusal::kIllConditioned) << Why(t.result);
}

// Both hinges moving: the hinge does not fit and auto keeps the elbow's answer.
TEST(PipelineHingeTest, BothHingesMovingStayWithTheElbow) {
  Scenario sc = DefaultScenario();
  sc.seed = 3;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 20;
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable());
  EXPECT_EQ(t.result.joint_model, JointModel::kElbow);
  sc.estimator.joint = JointModel::kHinge;
  const TrialOutput h = RunTrial(sc);
  EXPECT_EQ(h.result.calibration.refusal, Refusal::kNotAHinge) << Why(h.result);
}

// The seed's pick-and-place, whose PS moves little: a hinge fits it to a few degrees, with an axis
// that is neither FE's nor PS's (at a misfit limit of 10 deg one seed answered 45 deg off, FE 75
// deg RMS off). Forced to the hinge model, it is refused.
TEST(PipelineHingeTest, AnElbowWhosePronationMovesLittleIsNotAHinge) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.duration_s = 15;
    sc.estimator.joint = JointModel::kHinge;
    const TrialOutput t = RunTrial(sc);
    EXPECT_FALSE(t.result.calibration.usable())
        << "seed " << seed << ": axis " << t.metrics.axis1_err_deg << " deg off";
  }
}

}  // namespace
}  // namespace elbowcal
