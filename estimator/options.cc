#include "estimator/options.h"

#include <array>
#include <stdexcept>
#include <utility>

namespace elbowcal {
namespace {

// parse and print through one table per option
template <typename E, size_t N>
E Parse(const std::array<std::pair<E, const char*>, N>& table,
        const std::string& name,
        const char* what) {
  std::string accepted;
  for (const auto& [value, text] : table) {
    if (name == text) return value;
    accepted += (accepted.empty() ? "" : ", ") + std::string(text);
  }
  throw std::invalid_argument(std::string("unknown ") + what + " '" + name +
                              "' (accepted: " + accepted + ")");
}

template <typename E, size_t N>
std::string Print(const std::array<std::pair<E, const char*>, N>& table, E value) {
  for (const auto& [v, text] : table)
    if (v == value) return text;
  throw std::logic_error("an option value without a name");
}

constexpr std::array<std::pair<Solver, const char*>, 2> kSolvers = {
    {{Solver::kGaussNewton, "gn"}, {Solver::kCeres, "ceres"}}};
constexpr std::array<std::pair<LossKind, const char*>, 3> kLosses = {
    {{LossKind::kNone, "none"}, {LossKind::kHuber, "huber"}, {LossKind::kCauchy, "cauchy"}}};
constexpr std::array<std::pair<HeadingModel, const char*>, 5> kHeadingModels = {
    {{HeadingModel::kLinear, "linear"},
     {HeadingModel::kPwl, "pwl"},
     {HeadingModel::kSpline, "spline"},
     {HeadingModel::kSmoother, "smoother"},
     {HeadingModel::kAuto, "auto"}}};

}  // namespace

Solver SolverFromName(const std::string& name) { return Parse(kSolvers, name, "solver"); }
std::string SolverName(Solver s) { return Print(kSolvers, s); }
LossKind LossFromName(const std::string& name) { return Parse(kLosses, name, "loss"); }
std::string LossName(LossKind l) { return Print(kLosses, l); }
HeadingModel HeadingModelFromName(const std::string& name) {
  return Parse(kHeadingModels, name, "heading model");
}
std::string HeadingModelName(HeadingModel m) { return Print(kHeadingModels, m); }

}  // namespace elbowcal
