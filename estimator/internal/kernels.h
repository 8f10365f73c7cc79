// Numerical kernels shared by the estimator's solvers: the seed's residual per sample and its
// derivatives, the phase recurrence of a linear delta(t), the chain rule from the axis vectors to
// their spherical coordinates, and one damped Gauss-Newton loop. Internal: not installed with the
// public headers.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "estimator/joint_constraint.h"

namespace elbowcal {

// The seed's residual per sample (eq. 9 with Rz(delta)), its derivatives and the axes' cosine:
// the kernels the solvers' loops run, inline; not installed.
// Residual of one sample and its derivatives w.r.t. the axis vectors and delta.
struct SampleDerivatives {
  double e;
  Eigen::Vector3d de_dj1;  // de/dj1_S1
  Eigen::Vector3d de_dj2;  // de/dj2_S2
  double de_ddelta;
};

// the same with c = cos(delta), s = sin(delta) given
inline void EvaluateSampleCS(const ConstraintData& d,
                             size_t k,
                             const Eigen::Vector3d& j1_S1,
                             const Eigen::Vector3d& j2_S2,
                             double c,
                             double s,
                             double* e,
                             SampleDerivatives* deriv) {
  auto rz = [c, s](const Eigen::Vector3d& x) {
    return Eigen::Vector3d(c * x.x() - s * x.y(), s * x.x() + c * x.y(), x.z());
  };
  const Eigen::Vector3d u = d.R_E1S1[k] * j1_S1;
  const Eigen::Vector3d v2 = d.R_E2S2[k] * j2_S2;
  const Eigen::Vector3d v = rz(v2);
  const Eigen::Vector3d w2 = rz(d.w_S2_E2[k]);
  const Eigen::Vector3d w_rel = d.w_S1_E1[k] - w2;
  const Eigen::Vector3d n = u.cross(v);
  *e = w_rel.dot(n);
  if (!deriv) return;
  deriv->e = *e;
  deriv->de_dj1 = d.R_E1S1[k].transpose() * v.cross(w_rel);
  const Eigen::Vector3d g = w_rel.cross(u);
  // Rz^T g, then R2^T
  const Eigen::Vector3d g2(c * g.x() + s * g.y(), -s * g.x() + c * g.y(), g.z());
  deriv->de_dj2 = d.R_E2S2[k].transpose() * g2;
  // ez x x = [-x_y, x_x, 0]
  const Eigen::Vector3d ez_w2(-w2.y(), w2.x(), 0.0);
  const Eigen::Vector3d ez_v(-v.y(), v.x(), 0.0);
  deriv->de_ddelta = -ez_w2.dot(n) + w_rel.dot(u.cross(ez_v));
}

inline void EvaluateSample(const ConstraintData& d,
                           size_t k,
                           const Eigen::Vector3d& j1_S1,
                           const Eigen::Vector3d& j2_S2,
                           double delta_rad,
                           double* e,
                           SampleDerivatives* deriv) {
  EvaluateSampleCS(d, k, j1_S1, j2_S2, std::cos(delta_rad), std::sin(delta_rad), e, deriv);
}

// u . Rz(delta) v2 at sample k (u = R1 j1_S1, v2 = R2 j2_S2; c = cos(delta), s = sin(delta)):
// the cosine of the axes' angle in the world, sin(carrying angle) of the seed's Fig. 1,
// constant for a 2-DoF joint; |j_n|^2 = 1 - AxesDot^2
inline double AxesDotCS(const ConstraintData& d,
                        size_t k,
                        const Eigen::Vector3d& j1_S1,
                        const Eigen::Vector3d& j2_S2,
                        double c,
                        double s) {
  const Eigen::Vector3d u = d.R_E1S1[k] * j1_S1, v2 = d.R_E2S2[k] * j2_S2;
  return u.z() * v2.z() + c * (u.x() * v2.x() + u.y() * v2.y()) +
         s * (u.y() * v2.x() - u.x() * v2.y());
}

inline double AxesDot(const ConstraintData& d,
                      size_t k,
                      const Eigen::Vector3d& j1_S1,
                      const Eigen::Vector3d& j2_S2,
                      double delta_rad) {
  return AxesDotCS(d, k, j1_S1, j2_S2, std::cos(delta_rad), std::sin(delta_rad));
}

// The same residual written on a generic scalar, for automatic differentiation cross-checks
// (Ceres AutoDiffCostFunction). p = [theta1 phi1 theta2 phi2 a b] in the given representations.
template <typename T>
T SampleResidualGeneric(const ConstraintData& d,
                        size_t k,
                        SphericalAxis::Representation rep1,
                        SphericalAxis::Representation rep2,
                        const T* p) {
  using std::cos;
  using std::sin;
  auto axis = [](SphericalAxis::Representation rep, const T& th, const T& ph) {
    Eigen::Matrix<T, 3, 1> j;
    if (rep == SphericalAxis::kPoleZ)
      j << sin(th) * cos(ph), sin(th) * sin(ph), cos(th);
    else
      j << cos(th), sin(th) * sin(ph), sin(th) * cos(ph);
    return j;
  };
  const Eigen::Matrix<T, 3, 1> j1 = axis(rep1, p[0], p[1]);
  const Eigen::Matrix<T, 3, 1> j2 = axis(rep2, p[2], p[3]);
  const T delta = p[4] * d.t_rel_s[k] + p[5];
  const T c = cos(delta), s = sin(delta);
  auto rz = [&](const Eigen::Matrix<T, 3, 1>& x) {
    Eigen::Matrix<T, 3, 1> r;
    r << c * x(0) - s * x(1), s * x(0) + c * x(1), x(2);
    return r;
  };
  const Eigen::Matrix<T, 3, 1> u = d.R_E1S1[k].template cast<T>() * j1;
  const Eigen::Matrix<T, 3, 1> v = rz(d.R_E2S2[k].template cast<T>() * j2);
  const Eigen::Matrix<T, 3, 1> w_rel =
      d.w_S1_E1[k].template cast<T>() - rz(d.w_S2_E2[k].template cast<T>());
  return w_rel.dot(u.cross(v));
}

}  // namespace elbowcal

namespace elbowcal::internal {

// cos and sin of a small angle x (|x| <= kSmallAngle) by their Taylor series: the first omitted
// terms, x^7 / 7! and x^8 / 8!, are below 3e-16 there. Returns false (c, s untouched) beyond.
constexpr double kSmallAngle = 0.02;
inline bool SmallAngleCosSin(double x, double* c, double* s) {
  if (std::abs(x) > kSmallAngle) return false;
  const double x2 = x * x;
  *c = 1 - x2 / 2 * (1 - x2 / 12 * (1 - x2 / 30));
  *s = x * (1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42)));
  return true;
}

// cos and sin of delta_k = a t_rel_k + b along consecutive samples. Each step is a rotation by
// a dt: with uniform sampling cos and sin of a dt once, otherwise per step from its small-angle
// series (exactly where a dt is beyond it, after a gap, say); recomputed exactly every kResync
// samples so that rounding stays near 1e-14.
class HeadingPhase {
 public:
  static constexpr size_t kResync = 64;
  HeadingPhase(const ConstraintData& d, double a, double b, size_t first)
      : d_(d), a_(a), b_(b), k_(first), first_(first) {
    if (d.uniform_dt_s > 0) {
      cr_ = std::cos(a * d.uniform_dt_s);
      sr_ = std::sin(a * d.uniform_dt_s);
    }
    Exact();
  }
  double c() const { return c_; }
  double s() const { return s_; }
  void Next() {
    ++k_;
    if ((k_ - first_) % kResync == 0 || k_ >= d_.size() ||
        (d_.uniform_dt_s <= 0 &&
         !SmallAngleCosSin(a_ * (d_.t_rel_s[k_] - d_.t_rel_s[k_ - 1]), &cr_, &sr_))) {
      Exact();
      return;
    }
    const double c = c_ * cr_ - s_ * sr_;
    s_ = s_ * cr_ + c_ * sr_;
    c_ = c;
  }

 private:
  void Exact() {
    if (k_ >= d_.size()) return;
    const double delta = a_ * d_.t_rel_s[k_] + b_;
    c_ = std::cos(delta);
    s_ = std::sin(delta);
  }
  const ConstraintData& d_;
  double a_, b_;
  size_t k_, first_;
  double c_ = 1, s_ = 0, cr_ = 1, sr_ = 0;
};

// The two axes at a point of their spherical parametrization, with the tangents that chain a
// sample's de/dj1, de/dj2 to the Jacobian columns [theta1 phi1 theta2 phi2].
struct AxesTangents {
  Eigen::Vector3d j1, j1_th, j1_ph, j2, j2_th, j2_ph;
  AxesTangents(const SphericalAxis& a1, const SphericalAxis& a2)
      : j1(a1.Vector()),
        j1_th(a1.DTheta()),
        j1_ph(a1.DPhi()),
        j2(a2.Vector()),
        j2_th(a2.DTheta()),
        j2_ph(a2.DPhi()) {}
  Eigen::Vector4d Row(const SampleDerivatives& s) const {
    return {s.de_dj1.dot(j1_th), s.de_dj1.dot(j1_ph), s.de_dj2.dot(j2_th), s.de_dj2.dot(j2_ph)};
  }
};

// adds dx[0..3] to the axes' spherical coordinates
inline void StepAxes(const double* dx, SphericalAxis* j1, SphericalAxis* j2) {
  j1->theta += dx[0];
  j1->phi += dx[1];
  j2->theta += dx[2];
  j2->phi += dx[3];
}

// Controls and outcome of MinimizeGaussNewton.
struct GaussNewtonControls {
  int max_iterations = 50;
  int max_halvings = 40;          // backtracking steps of the line search
  double cost_tolerance = 1e-12;  // converged: decrease <= cost_tolerance * objective
  double step_tolerance = 1e-10;  // converged: the step's size (Problem::StepSize) below this
  // Armijo's constant: a step is taken where f falls by at least this times alpha * slope. 0
  // takes any step that does not raise f; with it, a line search that finds none ends the
  // iteration converged (for a problem whose objective is not the one its direction minimizes,
  // so that its slope is no measure of how close the minimum is)
  double sufficient_decrease = 1e-4;
};
struct GaussNewtonOutcome {
  int iterations = 0;
  bool converged = false;
};

// Gauss-Newton on an objective f (half a sum of squares, plus any prior) with a backtracking
// (Armijo) line search along the Gauss-Newton direction: f never increases, so the iteration
// cannot diverge. The problem holds the current point and its normal equations:
//   double Objective() const                   f at the current point
//   bool Direction(Vector* dx) const            dx = -H^-1 g; false when H cannot be factored
//   double Slope(const Vector& dx) const        g . dx, the directional derivative of f
//   double Try(double alpha, const Vector& dx)  f at current + alpha dx, kept as the trial
//   void Accept()                               the trial becomes the current point
//   double StepSize(double alpha, const Vector& dx) const
//   bool Abandon(int iteration) const           stop early (another basin), not converged
template <class Problem, class Vector>
GaussNewtonOutcome MinimizeGaussNewton(Problem& p, const GaussNewtonControls& c) {
  GaussNewtonOutcome out;
  Vector dx;
  for (int it = 1; it <= c.max_iterations; ++it) {
    out.iterations = it;
    if (!p.Direction(&dx)) break;
    const double f0 = p.Objective(), slope = p.Slope(dx);
    double alpha = 1.0, trial = f0;
    bool accepted = false;
    for (int ls = 0; ls < c.max_halvings && slope < 0; ++ls, alpha *= 0.5) {
      trial = p.Try(alpha, dx);
      if (trial <= f0 + c.sufficient_decrease * alpha * slope) {
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      // no descent left along the Gauss-Newton direction: a minimum up to rounding
      out.converged = c.sufficient_decrease == 0 ||
                      std::abs(slope) <= 1e-9 * std::max(f0, 1e-300) || f0 < 1e-28;
      break;
    }
    const double step = p.StepSize(alpha, dx);
    p.Accept();
    if (f0 - trial <= c.cost_tolerance * p.Objective() || step < c.step_tolerance ||
        p.Objective() < 1e-28) {
      out.converged = true;
      break;
    }
    if (p.Abandon(it)) break;
  }
  return out;
}

// the Gauss-Newton step of small dense normal equations; a tiny ridge keeps it defined where
// the Jacobian loses rank
template <int N>
Eigen::Matrix<double, N, 1> DenseStep(const Eigen::Matrix<double, N, N>& H,
                                      const Eigen::Matrix<double, N, 1>& g) {
  const double ridge = 1e-12 * std::max(H.diagonal().maxCoeff(), 1e-300);
  return -(H + ridge * Eigen::Matrix<double, N, N>::Identity()).ldlt().solve(g);
}

// The part of a MinimizeGaussNewton problem that small dense least squares share: the current
// sum of squares and its normal equations J^T J, J^T e; f = cost / 2. A problem adds Try,
// Accept and StepSize (and Abandon to stop early).
template <int N>
struct DenseLeastSquares {
  using Vector = Eigen::Matrix<double, N, 1>;
  double cost = 0;
  Eigen::Matrix<double, N, N> H;
  Vector g;
  double Objective() const { return 0.5 * cost; }
  bool Direction(Vector* dx) const {
    *dx = DenseStep<N>(H, g);
    return true;
  }
  double Slope(const Vector& dx) const { return g.dot(dx); }
  bool Abandon(int) const { return false; }
};

}  // namespace elbowcal::internal
