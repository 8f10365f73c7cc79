// The refusals' words, made by the front ends from the estimator's data: every refusal a broken
// recording draws is named by its kind and case, and its words quote the numbers the estimator
// measured (a number its detail lacks would read "nan"), for the CLI and for Python alike.
#include "frontend/refusal_messages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "sim/simulator.h"
#include "test_scenarios.h"

namespace elbowcal {
namespace {

struct Case {
  const char* what;
  Recording rec;
  PipelineParams params;
  Refusal refusal;
  Finding finding;
};

std::vector<Case> BrokenRecordings() {
  const Recording good = Simulate(DefaultScenario()).recording;
  std::vector<Case> cases;
  auto add = [&](const char* what, Refusal refusal, Finding finding, auto&& edit) {
    Case c{what, good, PipelineParams{}, refusal, finding};
    edit(&c.rec, &c.params);
    cases.push_back(std::move(c));
  };
  add("100 samples", Refusal::kTooShort, Finding::kNone, [](Recording* r, PipelineParams*) {
    *r = r->Slice(0, 100);
  });
  add("carrying range 20 to 30",
      Refusal::kImplausibleCarrying,
      Finding::kNone,
      [](Recording*, PipelineParams* p) {
        p->calibration.min_abs_carrying_deg = 20;
        p->calibration.max_abs_carrying_deg = 30;
      });
  add("quaternions x, y, z, w",
      Refusal::kConvention,
      Finding::kQuaternionsXyzw,
      [](Recording* r, PipelineParams*) {
        for (auto* qs : {&r->q_E1S1, &r->q_E2S2})
          for (Eigen::Quaterniond& q : *qs) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
      });
  add("gyro in deg/s",
      Refusal::kConvention,
      Finding::kGyroInDegS,
      [](Recording* r, PipelineParams*) {
        for (auto* ws : {&r->w_S1, &r->w_S2})
          for (Eigen::Vector3d& w : *ws) w *= kRadToDeg;
      });
  add("sensors exchanged",
      Refusal::kExchangedSensors,
      Finding::kNone,
      [](Recording* r, PipelineParams*) {
        std::swap(r->w_S1, r->w_S2);
        std::swap(r->q_E1S1, r->q_E2S2);
      });
  add("reference in radians",
      Refusal::kReferenceMistake,
      Finding::kReferenceInRadians,
      [](Recording* r, PipelineParams*) {
        for (auto* ref : {&r->ref_fe_deg, &r->ref_carrying_deg, &r->ref_ps_deg})
          for (double& x : *ref) x *= kDegToRad;
      });
  add("sensor 2 five samples late",
      Refusal::kSensorsOffsetInTime,
      Finding::kNone,
      [](Recording* r, PipelineParams*) { *r = r->PairSensor2Later(-5); });
  add("axis spread limit 0.01 deg",
      Refusal::kAxisSpread,
      Finding::kNone,
      [](Recording*, PipelineParams* p) { p->calibration.max_axis_spread_deg = 0.01; });
  add("a hinge asked of an elbow",
      Refusal::kNotAHinge,
      Finding::kNone,
      [](Recording*, PipelineParams* p) { p->joint = JointModel::kHinge; });
  return cases;
}

TEST(RefusalMessagesTest, EachRefusalIsNamedAndItsWordsQuoteItsNumbers) {
  for (const Case& c : BrokenRecordings()) {
    const PipelineResult r = RunPipeline(c.rec, c.params);
    const CalibrationResult& cal = r.calibration;
    ASSERT_FALSE(cal.usable()) << c.what;
    EXPECT_EQ(cal.refusal, c.refusal) << c.what << ": " << RefusalName(cal.refusal);
    EXPECT_EQ(cal.refusal_detail.finding, c.finding) << c.what;
    for (const auto& [name, value] : cal.refusal_detail.numbers)
      EXPECT_TRUE(std::isfinite(value)) << c.what << ": " << name;
    for (Frontend f : {Frontend::kCli, Frontend::kPython}) {
      const std::string words = RefusalMessage(cal, r.joint_model, f);
      EXPECT_GT(words.size(), 40u) << c.what << ": " << words;
      EXPECT_EQ(words.find("nan"), std::string::npos) << c.what << ": " << words;
      EXPECT_EQ(words.find("{--"), std::string::npos) << c.what << ": " << words;
      if (f == Frontend::kPython) {  // options as keyword arguments, not flags
        EXPECT_EQ(words.find("--"), std::string::npos) << c.what << ": " << words;
      }
    }
  }
}

// a usable answer has no words, and the kinds' names are result.json's
TEST(RefusalMessagesTest, AUsableAnswerHasNone) {
  const PipelineResult r = RunPipeline(Simulate(DefaultScenario()).recording);
  ASSERT_TRUE(r.calibration.usable());
  EXPECT_EQ(RefusalMessage(r.calibration, r.joint_model), "");
  EXPECT_STREQ(RefusalName(Refusal::kNone), "none");
  EXPECT_STREQ(FindingName(Finding::kQuaternionsXyzw), "quaternions_xyzw");
}

}  // namespace
}  // namespace elbowcal
