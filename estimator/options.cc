#include "estimator/options.h"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "common/names.h"

namespace elbowcal {
namespace {

constexpr NameTable<Solver, 2> kSolvers = {
    {{Solver::kGaussNewton, "gn"}, {Solver::kCeres, "ceres"}}};
constexpr NameTable<LossKind, 3> kLosses = {
    {{LossKind::kNone, "none"}, {LossKind::kHuber, "huber"}, {LossKind::kCauchy, "cauchy"}}};
constexpr NameTable<HeadingModel, 5> kHeadingModels = {{{HeadingModel::kLinear, "linear"},
                                                        {HeadingModel::kPwl, "pwl"},
                                                        {HeadingModel::kSpline, "spline"},
                                                        {HeadingModel::kSmoother, "smoother"},
                                                        {HeadingModel::kAuto, "auto"}}};
constexpr NameTable<GyroHeading, 3> kGyroHeadings = {
    {{GyroHeading::kOff, "off"}, {GyroHeading::kOn, "on"}, {GyroHeading::kAuto, "auto"}}};

constexpr NameTable<JointModel, 3> kJointModels = {
    {{JointModel::kElbow, "elbow"}, {JointModel::kHinge, "hinge"}, {JointModel::kAuto, "auto"}}};

}  // namespace

Solver SolverFromName(const std::string& name) { return ParseName(kSolvers, name, "solver"); }
std::string SolverName(Solver s) { return PrintName(kSolvers, s); }
LossKind LossFromName(const std::string& name) { return ParseName(kLosses, name, "loss"); }
std::string LossName(LossKind l) { return PrintName(kLosses, l); }
HeadingModel HeadingModelFromName(const std::string& name) {
  return ParseName(kHeadingModels, name, "heading model");
}
std::string HeadingModelName(HeadingModel m) { return PrintName(kHeadingModels, m); }
GyroHeading GyroHeadingFromName(const std::string& name) {
  return ParseName(kGyroHeadings, name, "gyro heading");
}
std::string GyroHeadingName(GyroHeading g) { return PrintName(kGyroHeadings, g); }
JointModel JointModelFromName(const std::string& name) {
  return ParseName(kJointModels, name, "joint model");
}
std::string JointModelName(JointModel m) { return PrintName(kJointModels, m); }
GyroLowpass GyroLowpassFromName(const std::string& name, double* cutoff_hz) {
  if (name == "off") return GyroLowpass::kOff;
  if (name == "auto") return GyroLowpass::kAuto;
  char* end = nullptr;
  const double hz = std::strtod(name.c_str(), &end);
  if (name.empty() || end != name.c_str() + name.size() || !(hz > 0) || !std::isfinite(hz))
    throw std::invalid_argument("unknown gyro low-pass '" + name +
                                "': expected off, auto or a positive cut-off in Hz");
  *cutoff_hz = hz;
  return GyroLowpass::kFixed;
}

}  // namespace elbowcal
