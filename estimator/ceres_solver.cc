// The seed's calibration on Ceres 2.1: the same residual and analytic Jacobian as the Gauss-Newton
// solver (EvaluateSample), one residual block per sample on the shared 6-parameter block.
#include <ceres/ceres.h>

#include <cmath>

#include "estimator/calibration.h"

namespace elbowcal {
namespace {

class SampleCost final : public ceres::SizedCostFunction<1, 6> {
 public:
  SampleCost(const ConstraintData* d, size_t k, SphericalAxis::Representation rep1,
             SphericalAxis::Representation rep2)
      : d_(d), k_(k), rep1_(rep1), rep2_(rep2) {}

  bool Evaluate(double const* const* parameters, double* residuals,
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
    J[0] = s.de_dj1.dot(j1.DTheta());
    J[1] = s.de_dj1.dot(j1.DPhi());
    J[2] = s.de_dj2.dot(j2.DTheta());
    J[3] = s.de_dj2.dot(j2.DPhi());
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

LocalSolution SolveCeres(const ConstraintData& d, const LinearHeadingParams& start,
                         const CalibrationParams& options, double abandon_above) {
  LocalSolution sol;
  sol.params = start;
  sol.params.j1.SwitchIfNeeded();
  sol.params.j2.SwitchIfNeeded();
  // Ceres keeps the parametrization fixed within a solve: re-solve after a representation
  // switch (the seed's |sin theta| < 0.5 rule), a few rounds at most
  for (int round = 0; round < 4; ++round) {
    double x[6] = {sol.params.j1.theta, sol.params.j1.phi,     sol.params.j2.theta,
                   sol.params.j2.phi,   sol.params.a_rad_s, sol.params.b_rad};
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    for (size_t k = 0; k < d.size(); ++k)
      problem.AddResidualBlock(new SampleCost(&d, k, sol.params.j1.rep, sol.params.j2.rep), nullptr, x);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = options.max_iterations;
    so.function_tolerance = options.cost_tolerance;
    so.parameter_tolerance = options.step_tolerance;
    so.gradient_tolerance = 1e-16;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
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
