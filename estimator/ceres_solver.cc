// The seed's calibration on Ceres 2.1: the same residual and analytic Jacobian as the Gauss-Newton
// solver (EvaluateSample), one residual block per sample on the shared 6-parameter block.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "estimator/calibration.h"
#include "estimator/flexible_heading.h"
#include "estimator/internal/kernels.h"

namespace elbowcal {
namespace {

// the solver settings both Ceres variants share
ceres::Solver::Options SolverOptions(ceres::LinearSolverType linear_solver,
                                     int max_iterations,
                                     double cost_tolerance,
                                     double step_tolerance) {
  ceres::Solver::Options so;
  so.linear_solver_type = linear_solver;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = cost_tolerance;
  so.parameter_tolerance = step_tolerance;
  so.gradient_tolerance = 1e-16;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  return so;
}

// Ceres' counterpart of a RobustLoss; nullptr for none. One object serves all residual blocks of
// a problem, which deletes it once.
ceres::LossFunction* MakeLoss(const RobustLoss& loss) {
  if (loss.kind == LossKind::kHuber) return new ceres::HuberLoss(loss.scale);
  if (loss.kind == LossKind::kCauchy) return new ceres::CauchyLoss(loss.scale);
  return nullptr;
}

class SampleCost final : public ceres::SizedCostFunction<1, 6> {
 public:
  SampleCost(const ConstraintData* d,
             size_t k,
             SphericalAxis::Representation rep1,
             SphericalAxis::Representation rep2)
      : d_(d), k_(k), rep1_(rep1), rep2_(rep2) {}

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* p = parameters[0];
    const SphericalAxis j1{rep1_, p[0], p[1]}, j2{rep2_, p[2], p[3]};
    const double t_rel = d_->t_rel_s[k_];
    if (!jacobians || !jacobians[0]) {
      EvaluateSample(*d_, k_, j1.Vector(), j2.Vector(), p[4] * t_rel + p[5], residuals, nullptr);
      return true;
    }
    SampleDerivatives s;
    EvaluateSample(*d_, k_, j1.Vector(), j2.Vector(), p[4] * t_rel + p[5], residuals, &s);
    double* J = jacobians[0];
    Eigen::Vector4d::Map(J) = internal::AxesTangents(j1, j2).Row(s);
    J[4] = s.de_ddelta * t_rel;
    J[5] = s.de_ddelta;
    return true;
  }

 private:
  const ConstraintData* d_;
  size_t k_;
  SphericalAxis::Representation rep1_, rep2_;
};

}  // namespace

// stops the solve once the cost is still above a bound after some iterations
class AbandonCallback final : public ceres::IterationCallback {
 public:
  AbandonCallback(int after, double above) : after_(after), above_(above) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration >= after_ && 2.0 * s.cost > above_) return ceres::SOLVER_ABORT;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  int after_;
  double above_;
};

LocalSolution SolveCeres(const ConstraintData& d,
                         const LinearHeadingParams& start,
                         const CalibrationParams& options,
                         double abandon_above) {
  LocalSolution sol;
  sol.params = start;
  sol.params.j1.SwitchIfNeeded();
  sol.params.j2.SwitchIfNeeded();
  // Ceres keeps the parametrization fixed within a solve: re-solve after a representation
  // switch (the seed's |sin theta| < 0.5 rule), a few rounds at most
  for (int round = 0; round < 4; ++round) {
    double x[6] = {sol.params.j1.theta,
                   sol.params.j1.phi,
                   sol.params.j2.theta,
                   sol.params.j2.phi,
                   sol.params.a_rad_s,
                   sol.params.b_rad};
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::LossFunction* loss = MakeLoss(RobustLoss::Make(options.loss, options.loss_scale_rad_s));
    for (size_t k = 0; k < d.size(); ++k)
      problem.AddResidualBlock(
          new SampleCost(&d, k, sol.params.j1.rep, sol.params.j2.rep), loss, x);
    ceres::Solver::Options so = SolverOptions(
        ceres::DENSE_QR, options.max_iterations, options.cost_tolerance, options.step_tolerance);
    AbandonCallback abandon(options.race_iterations, abandon_above);
    if (std::isfinite(abandon_above)) so.callbacks.push_back(&abandon);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    sol.params.j1.theta = x[0];
    sol.params.j1.phi = x[1];
    sol.params.j2.theta = x[2];
    sol.params.j2.phi = x[3];
    sol.params.a_rad_s = x[4];
    sol.params.b_rad = x[5];
    sol.iterations += static_cast<int>(summary.iterations.size()) - 1;
    sol.cost = 2.0 * summary.final_cost;  // Ceres reports half the sum of squares
    sol.converged = summary.termination_type == ceres::CONVERGENCE;
    if (summary.termination_type == ceres::USER_FAILURE) break;  // abandoned
    const bool s1 = sol.params.j1.SwitchIfNeeded();
    const bool s2 = sol.params.j2.SwitchIfNeeded();
    if (!s1 && !s2) break;
  }
  return sol;
}

}  // namespace elbowcal

namespace elbowcal {
namespace {

// residual and Jacobian blocks of one sample of the flexible heading model (p[0]: axes,
// p[1..support]: the coefficients with weights w)
bool EvaluateFlexible(const ConstraintData& d,
                      size_t k,
                      const double* w,
                      int support,
                      SphericalAxis::Representation r1,
                      SphericalAxis::Representation r2,
                      double const* const* p,
                      double* residual,
                      double** J) {
  const SphericalAxis j1{r1, p[0][0], p[0][1]}, j2{r2, p[0][2], p[0][3]};
  double delta = 0;
  for (int a = 0; a < support; ++a) delta += w[a] * p[1 + a][0];
  if (!J) {
    EvaluateSample(d, k, j1.Vector(), j2.Vector(), delta, residual, nullptr);
    return true;
  }
  SampleDerivatives s;
  EvaluateSample(d, k, j1.Vector(), j2.Vector(), delta, residual, &s);
  if (J[0]) Eigen::Vector4d::Map(J[0]) = internal::AxesTangents(j1, j2).Row(s);
  for (int a = 0; a < support; ++a)
    if (J[1 + a]) J[1 + a][0] = s.de_ddelta * w[a];
  return true;
}

// one sample of the flexible heading model: parameter blocks [theta1 phi1 theta2 phi2] and the
// kSupport (2 or 4) coefficients the sample depends on
template <int kSupport>
using FlexibleBase = std::conditional_t<kSupport == 2,
                                        ceres::SizedCostFunction<1, 4, 1, 1>,
                                        ceres::SizedCostFunction<1, 4, 1, 1, 1, 1>>;

template <int kSupport>
class FlexibleSampleCost final : public FlexibleBase<kSupport> {
 public:
  FlexibleSampleCost(const ConstraintData* d,
                     size_t k,
                     const double* w,
                     SphericalAxis::Representation r1,
                     SphericalAxis::Representation r2)
      : d_(d), k_(k), r1_(r1), r2_(r2) {
    std::copy(w, w + kSupport, w_);
  }
  bool Evaluate(double const* const* p, double* residual, double** J) const override {
    return EvaluateFlexible(*d_, k_, w_, kSupport, r1_, r2_, p, residual, J);
  }

 private:
  const ConstraintData* d_;
  size_t k_;
  SphericalAxis::Representation r1_, r2_;
  double w_[kSupport];
};

// the smoothness prior sqrt(lambda) (c_{i+1} - 2 c_i + c_{i-1})
class SecondDifferenceCost final : public ceres::SizedCostFunction<1, 1, 1, 1> {
 public:
  explicit SecondDifferenceCost(double sqrt_lambda) : s_(sqrt_lambda) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = s_ * (p[0][0] - 2 * p[1][0] + p[2][0]);
    if (J) {
      if (J[0]) J[0][0] = s_;
      if (J[1]) J[1][0] = -2 * s_;
      if (J[2]) J[2][0] = s_;
    }
    return true;
  }

 private:
  double s_;
};

}  // namespace

FlexibleSolution SolveFlexibleCeres(const ConstraintData& d,
                                    const HeadingBasis& basis,
                                    const FlexibleHeadingParams& start,
                                    const FlexibleOptions& o) {
  o.Validate();
  FlexibleSolution sol;
  sol.params = start;
  sol.params.j1.SwitchIfNeeded();
  sol.params.j2.SwitchIfNeeded();
  for (int round = 0; round < 4; ++round) {
    double axes[4] = {
        sol.params.j1.theta, sol.params.j1.phi, sol.params.j2.theta, sol.params.j2.phi};
    std::vector<double> c = sol.params.coeffs;
    ceres::Problem problem;
    ceres::LossFunction* loss = MakeLoss(o.loss);
    double w[4];
    for (size_t k = 0; k < d.size(); ++k) {
      const int i = basis.Evaluate(d.t_rel_s[k], w);
      if (basis.support() == 2)
        problem.AddResidualBlock(
            new FlexibleSampleCost<2>(&d, k, w, sol.params.j1.rep, sol.params.j2.rep),
            loss,
            axes,
            &c[i],
            &c[i + 1]);
      else
        problem.AddResidualBlock(
            new FlexibleSampleCost<4>(&d, k, w, sol.params.j1.rep, sol.params.j2.rep),
            loss,
            axes,
            &c[i],
            &c[i + 1],
            &c[i + 2],
            &c[i + 3]);
    }
    for (int i = 1; i + 1 < basis.size; ++i)
      problem.AddResidualBlock(
          new SecondDifferenceCost(std::sqrt(o.smoothness)), nullptr, &c[i - 1], &c[i], &c[i + 1]);
    // sparse normal equations: the banded structure of the coefficients
    const ceres::Solver::Options so = SolverOptions(
        ceres::SPARSE_NORMAL_CHOLESKY, o.max_iterations, o.cost_tolerance, o.step_tolerance);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    sol.params.j1 = {sol.params.j1.rep, axes[0], axes[1]};
    sol.params.j2 = {sol.params.j2.rep, axes[2], axes[3]};
    sol.params.coeffs = c;
    sol.iterations += static_cast<int>(summary.iterations.size()) - 1;
    sol.converged = summary.termination_type == ceres::CONVERGENCE;
    const bool s1 = sol.params.j1.SwitchIfNeeded(), s2 = sol.params.j2.SwitchIfNeeded();
    if (!s1 && !s2) break;
  }
  // the data cost alone
  sol.cost = 0;
  const Eigen::Vector3d j1 = sol.params.j1.Vector(), j2 = sol.params.j2.Vector();
  for (size_t k = 0; k < d.size(); ++k) {
    double e;
    EvaluateSample(d, k, j1, j2, basis.Delta(sol.params.coeffs, d.t_rel_s[k]), &e, nullptr);
    double rho = e * e, drho;
    if (o.loss.kind != LossKind::kNone) o.loss.Evaluate(e * e, &rho, &drho);
    sol.cost += rho;
  }
  return sol;
}

}  // namespace elbowcal
