// The estimator's options: one name table each, parsed and printed.
#include "estimator/options.h"

#include <gtest/gtest.h>

namespace elbowcal {
namespace {

TEST(OptionsTest, TablesParseWhatTheyPrintAndRefuseUnknownNames) {
  for (Solver s : {Solver::kGaussNewton, Solver::kCeres})
    EXPECT_EQ(SolverFromName(SolverName(s)), s);
  for (LossKind l : {LossKind::kNone, LossKind::kHuber, LossKind::kCauchy})
    EXPECT_EQ(LossFromName(LossName(l)), l);
  for (HeadingModel m : {HeadingModel::kLinear,
                         HeadingModel::kPwl,
                         HeadingModel::kSpline,
                         HeadingModel::kSmoother,
                         HeadingModel::kAuto})
    EXPECT_EQ(HeadingModelFromName(HeadingModelName(m)), m);
  for (GyroHeading g : {GyroHeading::kOff, GyroHeading::kOn, GyroHeading::kAuto})
    EXPECT_EQ(GyroHeadingFromName(GyroHeadingName(g)), g);
  // a typo is an error naming what is accepted, not "no loss" or "every candidate"
  try {
    LossFromName("hubber");
    FAIL() << "hubber accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("none, huber, cauchy"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SolverFromName("Ceres"), std::invalid_argument);
  EXPECT_THROW(HeadingModelFromName("splines"), std::invalid_argument);
  EXPECT_THROW(GyroHeadingFromName("yes"), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
