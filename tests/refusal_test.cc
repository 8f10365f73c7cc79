// The refusals as data (estimator/refusal.h): each kind and case has its own name in
// result.json, and the automatic low-pass is tried on the refusals a wobbling sensor causes.
#include "estimator/refusal.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace elbowcal {
namespace {

TEST(RefusalTest, EachKindAndCaseHasItsOwnName) {
  std::set<std::string> refusals, findings;
  for (int i = 0; i <= static_cast<int>(Refusal::kHeadingUnobservable); ++i) {
    const std::string name = RefusalName(static_cast<Refusal>(i));
    EXPECT_FALSE(name.empty()) << i;
    EXPECT_EQ(name.find(' '), std::string::npos) << name;  // a key, not words
    EXPECT_TRUE(refusals.insert(name).second) << "two refusals named " << name;
  }
  for (int i = 0; i <= static_cast<int>(Finding::kHingeMirrorFitsAsWell); ++i) {
    const std::string name = FindingName(static_cast<Finding>(i));
    EXPECT_FALSE(name.empty()) << i;
    EXPECT_EQ(name.find(' '), std::string::npos) << name;
    EXPECT_TRUE(findings.insert(name).second) << "two findings named " << name;
  }
  EXPECT_STREQ(RefusalName(Refusal::kNone), "none");
  EXPECT_STREQ(FindingName(Finding::kNone), "none");
}

TEST(RefusalTest, TheLowpassIsTriedOnWhatAWobblingSensorCauses) {
  // a sensor that moves on its segment: a degenerate or poorly pinned fit
  for (Refusal r : {Refusal::kImplausibleCarrying,
                    Refusal::kConstraintDoesNotFit,
                    Refusal::kIllConditioned,
                    Refusal::kNotConverged,
                    Refusal::kAxisSpread,
                    Refusal::kAnglesUncertain})
    EXPECT_TRUE(LowpassMayHelp(r)) << RefusalName(r);
  // what no filter of the gyros changes: the recording itself, a convention, the reference
  for (Refusal r : {Refusal::kNone,
                    Refusal::kTooShort,
                    Refusal::kNotMoving,
                    Refusal::kFlexionOnly,
                    Refusal::kConvention,
                    Refusal::kSensorsOffsetInTime,
                    Refusal::kExchangedSensors,
                    Refusal::kReferenceMistake})
    EXPECT_FALSE(LowpassMayHelp(r)) << RefusalName(r);
}

}  // namespace
}  // namespace elbowcal
