// Options named in messages: the libraries' {--flag} tokens rendered for the CLI and for Python.
#include "common/option_text.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "estimator/pipeline.h"
#include "test_scenarios.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

TEST(OptionTextTest, TokensBecomeFlagsOrKeywords) {
  const std::string m =
      "limit 30 deg, option {--carrying-range}; leave them out ({--no-reference}); take it out: "
      "{--gyro-heading on}; give {--sensor2-lag -0.020}; {--format generic --time-scale 0.001} "
      "converts; drop them with {--drop-glitches}; {braces} stay";
  EXPECT_EQ(RenderOptions(m, Frontend::kCli),
            "limit 30 deg, option --carrying-range; leave them out (--no-reference); take it out: "
            "--gyro-heading on; give --sensor2-lag -0.020; --format generic --time-scale 0.001 "
            "converts; drop them with --drop-glitches; {braces} stay");
  EXPECT_EQ(RenderOptions(m, Frontend::kPython),
            "limit 30 deg, option carrying_range; leave them out (reference=False); take it out: "
            "gyro_heading=\"on\"; give sensor2_lag=-0.020; format=\"generic\", time_scale=0.001 "
            "converts; drop them with drop_glitches=True; {braces} stay");
  EXPECT_EQ(RenderOptions("no token", Frontend::kPython), "no token");
  EXPECT_EQ(RenderOptions("an open {--brace", Frontend::kCli), "an open {--brace");
}

// a refusal names the option that sets its limit as a token, and its numbers typed
TEST(OptionTextTest, ARefusalNamesItsOptionAndNumbers) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kFeOnly;
  PipelineParams p;
  p.joint = JointModel::kElbow;
  const PipelineResult r = RunPipeline(Simulate(sc).recording, p);
  ASSERT_FALSE(r.calibration.usable());
  EXPECT_EQ(r.calibration.refusal, Refusal::kImplausibleCarrying);
  EXPECT_STREQ(RefusalName(r.calibration.refusal), "implausible_carrying_angle");
  EXPECT_EQ(r.calibration.refusal_detail.quantity, "carrying_angle_deg");
  EXPECT_DOUBLE_EQ(r.calibration.refusal_detail.value, r.calibration.carrying_angle_deg);
  EXPECT_EQ(r.calibration.refusal_detail.limit, p.calibration.min_abs_carrying_deg);
  EXPECT_EQ(r.calibration.refusal_detail.limit_high, p.calibration.max_abs_carrying_deg);
  // the words are the front ends', made from those numbers, each naming the option its way
  const std::string cli = RefusalMessage(r.calibration, r.joint_model, Frontend::kCli);
  const std::string python = RefusalMessage(r.calibration, r.joint_model, Frontend::kPython);
  EXPECT_NE(cli.find("option --carrying-range"), std::string::npos) << cli;
  EXPECT_NE(python.find("option carrying_range"), std::string::npos) << python;
  char carrying[32];
  std::snprintf(carrying, sizeof(carrying), "%.1f deg", r.calibration.carrying_angle_deg);
  EXPECT_NE(cli.find(carrying), std::string::npos) << cli;
}

}  // namespace
}  // namespace elbowcal
