// Heading models with more freedom than the seed's line, estimated jointly with the axes
// (beyond the seed: the linear model of eq. (5) biases the axes when delta(t) bends within the
// calibration window).
//
//   delta(t) = sum_i c_i B_i(t)
//
// with B_i piecewise-linear hat functions on knots every K seconds ("pwl", two non-zero per
// sample) or uniform cubic B-splines ("spline", four non-zero per sample). The parameters are
// Phi = [theta1 phi1 theta2 phi2 c_0 ... c_{M-1}]; the residual is the seed's eq. (8) with this
// delta, and the Jacobian columns of the coefficients are de/ddelta * B_i(t_k): J is four dense
// columns and a band, and so is J^T J (an arrowhead with a banded block), which the Gauss-Newton
// step solves with a sparse LDL^T. A weak second-difference prior, lambda sum (c_{i+1} - 2 c_i +
// c_{i-1})^2, keeps knots over motionless stretches defined.
#pragma once

#include <Eigen/Sparse>
#include <string>
#include <vector>

#include "estimator/calibration.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {

struct HeadingBasis {
  enum Kind { kPiecewiseLinear, kCubicSpline };
  Kind kind = kCubicSpline;
  double t0_s = 0;       // first knot, on the ConstraintData's t_rel scale
  double spacing_s = 2;  // knot spacing K
  int size = 0;          // number of coefficients M

  // covers [t_first, t_last] of the data with knots every spacing_s
  static HeadingBasis Make(Kind kind, const ConstraintData& d, double spacing_s);
  // the first coefficient index and the weights of the (2 or 4) non-zero basis functions at t
  int Evaluate(double t_rel_s, double* weights) const;
  int support() const { return kind == kPiecewiseLinear ? 2 : 4; }
  // least-squares coefficients of a given delta(t) at the samples (for starts)
  std::vector<double> Fit(const ConstraintData& d, const std::vector<double>& delta_rad) const;
  double Delta(const std::vector<double>& c, double t_rel_s) const;
  const char* name() const { return kind == kPiecewiseLinear ? "pwl" : "spline"; }
};

struct FlexibleHeadingParams {
  SphericalAxis j1, j2;
  std::vector<double> coeffs;  // [rad]
};

struct FlexibleOptions {
  double smoothness = 1e-3;  // lambda of the second-difference prior [rad^2/s^2 per rad^2]
  int max_iterations = 50;
  double cost_tolerance = 1e-12;
  double step_tolerance = 1e-10;
  RobustLoss loss;  // robust loss of the data term (none by default)

  void Validate() const;  // throws std::invalid_argument naming the field ("flexible.FIELD")
};

struct FlexibleSolution {
  FlexibleHeadingParams params;
  double cost = 0;  // data term only: sum of rho(e^2) (squared residuals without a robust loss)
  int iterations = 0;
  bool converged = false;
};

// The objective 0.5 sum e_k^2 + 0.5 lambda sum (second differences)^2, and its Gauss-Newton
// normal equations H dx = -g in [theta1 phi1 theta2 phi2 c_0 ...] (g is the exact gradient).
double FlexibleObjective(const ConstraintData& d,
                         const HeadingBasis& basis,
                         const FlexibleHeadingParams& p,
                         double smoothness);
double FlexibleNormalEquations(const ConstraintData& d,
                               const HeadingBasis& basis,
                               const FlexibleHeadingParams& p,
                               double smoothness,
                               Eigen::SparseMatrix<double>* H,
                               Eigen::VectorXd* g);

FlexibleSolution SolveFlexibleGaussNewton(const ConstraintData& d,
                                          const HeadingBasis& basis,
                                          const FlexibleHeadingParams& start,
                                          const FlexibleOptions& options);
FlexibleSolution SolveFlexibleCeres(const ConstraintData& d,
                                    const HeadingBasis& basis,
                                    const FlexibleHeadingParams& start,
                                    const FlexibleOptions& options);

// From axes and a first delta(t) per sample (a linear calibration, or tracking with its axes),
// refine axes and a flexible delta(t) by continuation: knots at spacing T/2, T/4, ... down to
// spacing_s, each stage warm-started from the previous delta(t).
FlexibleSolution CalibrateFlexible(const ConstraintData& d,
                                   const Eigen::Vector3d& j1_S1,
                                   const Eigen::Vector3d& j2_S2,
                                   std::vector<double> delta_rad,
                                   HeadingBasis::Kind kind,
                                   double spacing_s,
                                   Solver solver,
                                   const FlexibleOptions& options,
                                   HeadingBasis* basis_out);

}  // namespace elbowcal
