// The estimator's named options: enums in the API, strings in files and on the command line,
// one table per option that parses and prints and refuses an unknown name.
#pragma once

#include <string>

namespace elbowcal {

enum class Solver { kGaussNewton, kCeres };                            // "gn", "ceres"
enum class LossKind { kNone, kHuber, kCauchy };                        // "none", "huber", "cauchy"
enum class HeadingModel { kLinear, kPwl, kSpline, kSmoother, kAuto };  // their lowercase names
enum class GyroHeading { kOff, kOn, kAuto };                           // "off", "on", "auto"

// Each From* throws std::invalid_argument naming the value and what is accepted.
Solver SolverFromName(const std::string& name);
std::string SolverName(Solver solver);
LossKind LossFromName(const std::string& name);
std::string LossName(LossKind loss);
HeadingModel HeadingModelFromName(const std::string& name);
std::string HeadingModelName(HeadingModel model);
GyroHeading GyroHeadingFromName(const std::string& name);
std::string GyroHeadingName(GyroHeading mode);

}  // namespace elbowcal
