// The estimator's named options: enums in the API, strings in files and on the command line,
// one table per option that parses and prints and refuses an unknown name.
#pragma once

#include <string>

namespace elbowcal {

enum class Solver { kGaussNewton, kCeres };                            // "gn", "ceres"
enum class LossKind { kNone, kHuber, kCauchy };                        // "none", "huber", "cauchy"
enum class HeadingModel { kLinear, kPwl, kSpline, kSmoother, kAuto };  // their lowercase names
enum class GyroHeading { kOff, kOn, kAuto };                           // "off", "on", "auto"
// the constraint's gyros low-passed (soft mounts): "off", "auto", or a cut-off in Hz (kFixed)
enum class GyroLowpass { kOff, kAuto, kFixed };
// the joint model: the 2-DoF elbow, a 1-DoF hinge, or the elbow where it is identifiable and the
// hinge where the elbow's answer is degenerate and a hinge fits ("elbow", "hinge", "auto")
enum class JointModel { kElbow, kHinge, kAuto };

// Each From* throws std::invalid_argument naming the value and what is accepted.
Solver SolverFromName(const std::string& name);
std::string SolverName(Solver solver);
LossKind LossFromName(const std::string& name);
std::string LossName(LossKind loss);
HeadingModel HeadingModelFromName(const std::string& name);
std::string HeadingModelName(HeadingModel model);
GyroHeading GyroHeadingFromName(const std::string& name);
std::string GyroHeadingName(GyroHeading mode);
JointModel JointModelFromName(const std::string& name);
std::string JointModelName(JointModel model);
// "off", "auto", or a positive cut-off in Hz ("4", "2.5"): *cutoff_hz is set for the latter
GyroLowpass GyroLowpassFromName(const std::string& name, double* cutoff_hz);

}  // namespace elbowcal
