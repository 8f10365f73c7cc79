#include "estimator/flexible_heading.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "estimator/internal/kernels.h"
#include "estimator/internal/validate.h"

namespace elbowcal {

HeadingBasis HeadingBasis::Make(Kind kind, const ConstraintData& d, double spacing_s) {
  HeadingBasis b;
  b.kind = kind;
  b.spacing_s = spacing_s;
  const double t_first = d.size() ? d.t_rel_s.front() : 0.0,
               t_last = d.size() ? d.t_rel_s.back() : 0.0;
  const int segments =
      std::max(1, static_cast<int>(std::ceil((t_last - t_first) / spacing_s - 1e-9)));
  // centre the knot grid on the data
  b.t0_s = 0.5 * (t_first + t_last) - 0.5 * segments * spacing_s;
  b.size = kind == kPiecewiseLinear ? segments + 1 : segments + 3;
  return b;
}

int HeadingBasis::Evaluate(double t, double* w) const {
  const int segments = kind == kPiecewiseLinear ? size - 1 : size - 3;
  double x = (t - t0_s) / spacing_s;
  int j = std::clamp(static_cast<int>(std::floor(x)), 0, segments - 1);
  const double u = std::clamp(x - j, 0.0, 1.0);
  if (kind == kPiecewiseLinear) {
    w[0] = 1 - u;
    w[1] = u;
    return j;
  }
  const double u2 = u * u, u3 = u2 * u;
  w[0] = (1 - u) * (1 - u) * (1 - u) / 6;
  w[1] = (3 * u3 - 6 * u2 + 4) / 6;
  w[2] = (-3 * u3 + 3 * u2 + 3 * u + 1) / 6;
  w[3] = u3 / 6;
  return j;
}

double HeadingBasis::Delta(const std::vector<double>& c, double t) const {
  double w[4];
  const int i = Evaluate(t, w);
  double delta = 0;
  for (int k = 0; k < support(); ++k) delta += w[k] * c[i + k];
  return delta;
}

std::vector<double> HeadingBasis::Fit(const ConstraintData& d,
                                      const std::vector<double>& delta) const {
  // normal equations of the banded least-squares fit, with a tiny ridge on second differences
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(size, size);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(size);
  double w[4];
  for (size_t k = 0; k < d.size(); ++k) {
    const int i = Evaluate(d.t_rel_s[k], w);
    for (int a = 0; a < support(); ++a) {
      rhs[i + a] += w[a] * delta[k];
      for (int b = 0; b < support(); ++b) A(i + a, i + b) += w[a] * w[b];
    }
  }
  for (int i = 1; i + 1 < size; ++i) {
    const double r = 1e-6;
    const int idx[3] = {i - 1, i, i + 1};
    const double cf[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) A(idx[a], idx[b]) += r * cf[a] * cf[b];
  }
  A.diagonal().array() += 1e-12;
  const Eigen::VectorXd c = A.ldlt().solve(rhs);
  return std::vector<double>(c.data(), c.data() + size);
}

namespace {

// 0.5 lambda sum (c_{i+1} - 2 c_i + c_{i-1})^2
double Prior(const std::vector<double>& c, double smoothness) {
  double s = 0;
  for (size_t i = 1; i + 1 < c.size(); ++i) s += std::pow(c[i + 1] - 2 * c[i] + c[i - 1], 2);
  return 0.5 * smoothness * s;
}

// data cost, and (optionally) the normal equations as a sparse matrix and a vector
double Evaluate(const ConstraintData& d,
                const HeadingBasis& basis,
                const FlexibleHeadingParams& p,
                double smoothness,
                Eigen::SparseMatrix<double>* H,
                Eigen::VectorXd* g,
                const RobustLoss& loss = {}) {
  const int M = basis.size, n = 4 + M, sup = basis.support();
  const internal::AxesTangents ax(p.j1, p.j2);
  // blocks of J^T J: axes x axes (dense 4 x 4), axes x coefficients (4 x M), coefficient band
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::MatrixXd B;
  Eigen::MatrixXd band;  // band(i, k) = D(i, i + k), k = 0..sup-1
  Eigen::VectorXd gv;
  if (H) {
    B = Eigen::MatrixXd::Zero(4, M);
    band = Eigen::MatrixXd::Zero(M, sup);
    gv = Eigen::VectorXd::Zero(n);
  }
  double cost = 0, w[4];
  SampleDerivatives s;
  for (size_t k = 0; k < d.size(); ++k) {
    const int i0 = basis.Evaluate(d.t_rel_s[k], w);
    double delta = 0;
    for (int a = 0; a < sup; ++a) delta += w[a] * p.coeffs[i0 + a];
    double e;
    EvaluateSample(d, k, ax.j1, ax.j2, delta, &e, H ? &s : nullptr);
    double rho = e * e, drho = 1.0;
    if (loss.kind != LossKind::kNone) loss.Evaluate(e * e, &rho, &drho);
    cost += rho;
    if (!H) continue;
    // IRLS: row and residual scaled by sqrt(rho')
    const double sw = std::sqrt(drho);
    e *= sw;
    s.de_ddelta *= sw;
    const Eigen::Vector4d ja = sw * ax.Row(s);
    A.noalias() += ja * ja.transpose();
    gv.head<4>() += e * ja;
    for (int a = 0; a < sup; ++a) {
      const double jc = s.de_ddelta * w[a];
      B.col(i0 + a) += jc * ja;
      gv[4 + i0 + a] += e * jc;
      for (int b = a; b < sup; ++b) band(i0 + a, b - a) += jc * s.de_ddelta * w[b];
    }
  }
  if (!H) return cost;
  // the smoothness prior on second differences
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(16 + 8 * M + 2 * M * (sup + 2));
  Eigen::VectorXd prior_g = Eigen::VectorXd::Zero(M);
  std::vector<std::array<double, 3>> prior_band(M, {0, 0, 0});
  for (int i = 1; i + 1 < M; ++i) {
    const double r = p.coeffs[i + 1] - 2 * p.coeffs[i] + p.coeffs[i - 1];
    const int idx[3] = {i - 1, i, i + 1};
    const double cf[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a) {
      prior_g[idx[a]] += smoothness * r * cf[a];
      for (int b = a; b < 3; ++b) prior_band[idx[a]][b - a] += smoothness * cf[a] * cf[b];
    }
  }
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) trip.emplace_back(r, c, A(r, c));
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < M; ++c) {
      trip.emplace_back(r, 4 + c, B(r, c));
      trip.emplace_back(4 + c, r, B(r, c));
    }
  }
  for (int i = 0; i < M; ++i) {
    for (int k = 0; k < std::max(sup, 3); ++k) {
      if (i + k >= M) break;
      double v = (k < sup ? band(i, k) : 0.0) + (k < 3 ? prior_band[i][k] : 0.0);
      if (k == 0) {
        trip.emplace_back(4 + i, 4 + i, v + 1e-12);
      } else {  // explicit zeros too: the pattern must not change between iterations
        trip.emplace_back(4 + i, 4 + i + k, v);
        trip.emplace_back(4 + i + k, 4 + i, v);
      }
    }
  }
  H->resize(n, n);
  H->setFromTriplets(trip.begin(), trip.end());
  gv.tail(M) += prior_g;
  *g = gv;
  return cost;
}

}  // namespace

double FlexibleNormalEquations(const ConstraintData& d,
                               const HeadingBasis& basis,
                               const FlexibleHeadingParams& p,
                               double smoothness,
                               Eigen::SparseMatrix<double>* H,
                               Eigen::VectorXd* g) {
  return Evaluate(d, basis, p, smoothness, H, g);
}

double FlexibleObjective(const ConstraintData& d,
                         const HeadingBasis& basis,
                         const FlexibleHeadingParams& p,
                         double smoothness) {
  return 0.5 * Evaluate(d, basis, p, smoothness, nullptr, nullptr) + Prior(p.coeffs, smoothness);
}

void FlexibleOptions::Validate() const {
  const internal::FieldCheck need("flexible");
  need(smoothness >= 0 && std::isfinite(smoothness), "smoothness", "must be finite, >= 0");
  need(max_iterations >= 1, "max_iterations", "must be at least 1");
  need(cost_tolerance >= 0 && step_tolerance >= 0,
       "cost_tolerance/step_tolerance",
       "must not be negative");
}

FlexibleSolution SolveFlexibleGaussNewton(const ConstraintData& d,
                                          const HeadingBasis& basis,
                                          const FlexibleHeadingParams& start,
                                          const FlexibleOptions& o) {
  o.Validate();
  // the problem of internal::MinimizeGaussNewton: f = cost / 2 + prior (the prior carries its
  // own 1/2); the sparse LDL^T's pattern is analyzed once (it is the same in either spherical
  // representation)
  struct Problem {
    Problem(const ConstraintData& d, const HeadingBasis& basis, const FlexibleOptions& o)
        : d(d), basis(basis), o(o) {}
    const ConstraintData& d;
    const HeadingBasis& basis;
    const FlexibleOptions& o;
    FlexibleHeadingParams params, trial;
    double cost = 0, trial_cost = 0;
    Eigen::SparseMatrix<double> H;
    Eigen::VectorXd g;
    mutable Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
    mutable bool analyzed = false;
    double Objective() const { return 0.5 * cost + Prior(params.coeffs, o.smoothness); }
    bool Direction(Eigen::VectorXd* dx) const {
      if (!analyzed) ldlt.analyzePattern(H);
      analyzed = true;
      ldlt.factorize(H);
      if (ldlt.info() != Eigen::Success) return false;
      *dx = -ldlt.solve(g);
      return true;
    }
    double Slope(const Eigen::VectorXd& dx) const { return g.dot(dx); }
    double Try(double alpha, const Eigen::VectorXd& dx) {
      const Eigen::VectorXd step = alpha * dx;
      trial = params;
      internal::StepAxes(step.data(), &trial.j1, &trial.j2);
      for (int i = 0; i < basis.size; ++i) trial.coeffs[i] += step[4 + i];
      trial_cost = Evaluate(d, basis, trial, o.smoothness, nullptr, nullptr, o.loss);
      return 0.5 * trial_cost + Prior(trial.coeffs, o.smoothness);
    }
    void Accept() {
      params = trial;
      params.j1.SwitchIfNeeded();
      params.j2.SwitchIfNeeded();
      cost = Evaluate(d, basis, params, o.smoothness, &H, &g, o.loss);
    }
    double StepSize(double alpha, const Eigen::VectorXd& dx) const {
      return alpha * dx.cwiseAbs().maxCoeff();
    }
    bool Abandon(int) const { return false; }
  };
  Problem p(d, basis, o);
  p.params = start;
  p.params.j1.SwitchIfNeeded();
  p.params.j2.SwitchIfNeeded();
  p.cost = Evaluate(d, basis, p.params, o.smoothness, &p.H, &p.g, o.loss);
  internal::GaussNewtonControls controls;
  controls.max_iterations = o.max_iterations;
  controls.max_halvings = 30;
  controls.cost_tolerance = o.cost_tolerance;
  controls.step_tolerance = o.step_tolerance;
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<Problem, Eigen::VectorXd>(p, controls);
  FlexibleSolution sol;
  sol.params = p.params;
  sol.cost = p.cost;
  sol.iterations = out.iterations;
  sol.converged = out.converged;
  return sol;
}

FlexibleSolution CalibrateFlexible(const ConstraintData& d,
                                   const Eigen::Vector3d& j1,
                                   const Eigen::Vector3d& j2,
                                   std::vector<double> delta,
                                   HeadingBasis::Kind kind,
                                   double spacing_s,
                                   Solver solver,
                                   const FlexibleOptions& options,
                                   HeadingBasis* basis_out) {
  options.Validate();
  FlexibleHeadingParams p;
  p.j1 = SphericalAxis::FromVector(j1);
  p.j2 = SphericalAxis::FromVector(j2);
  const double T = d.size() ? d.t_rel_s.back() - d.t_rel_s.front() : 0.0;
  // continuation over knot spacings T/2, T/4, ..., spacing_s
  std::vector<double> spacings;
  for (double s = T / 2; s > spacing_s * 1.01; s /= 2) spacings.push_back(s);
  spacings.push_back(spacing_s);
  FlexibleSolution sol;
  HeadingBasis basis;
  for (double s : spacings) {
    basis = HeadingBasis::Make(kind, d, s);
    p.coeffs = basis.Fit(d, delta);
    sol = solver == Solver::kCeres ? SolveFlexibleCeres(d, basis, p, options)
                                   : SolveFlexibleGaussNewton(d, basis, p, options);
    p = sol.params;
    for (size_t k = 0; k < d.size(); ++k) delta[k] = basis.Delta(p.coeffs, d.t_rel_s[k]);
  }
  if (basis_out) *basis_out = basis;
  return sol;
}

}  // namespace elbowcal
