#include "estimator/internal/axis_refinement.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "common/recording.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/internal/heading_blocks.h"
#include "estimator/internal/kernels.h"

namespace elbowcal::internal {

namespace {

using Mat35 = Eigen::Matrix<double, 3, 5>;
using Mat34 = Eigen::Matrix<double, 3, 4>;

// RefineJointly's problem: the blocks' path states x ([delta, rate, sin(beta)] per block) and
// the four axis parameters, the smoother's transition between the blocks, and the data's cost.
class JointRefinement {
 public:
  JointRefinement(const ConstraintData& d,
                  const HeadingSmootherParams& p,
                  double q,
                  const std::vector<double>& jump_t_rel_s,
                  double sigma_rad_s,
                  const Eigen::Vector3d& j1,
                  const Eigen::Vector3d& j2,
                  const std::vector<double>& delta);

  // the data's cost at the axes u1, u2 and the current states, sum e^2 / (2 sigma2) plus the
  // carrying angle's (the path's prior is not in it: the steps it accepts are the joint
  // Gauss-Newton steps', halved where they would raise it)
  double Nats(const Eigen::Vector3d& u1, const Eigen::Vector3d& u2) const;
  // The joint Gauss-Newton step at axes a1, a2 from the current states: the axis parameters'
  // step (non-finite where the system is singular) and the states it moves to, *xs.
  Eigen::Vector4d Step(const SphericalAxis& a1, const SphericalAxis& a2, std::vector<Vec3>* xs);
  std::vector<Vec3>& states() { return x_; }
  // delta per sample from the states
  void DeltaPerSample(std::vector<double>* delta) const;

 private:
  const ConstraintData& d_;
  const Blocks b_;
  const size_t nb_;
  const double sigma2_, carrying_var_;
  const std::vector<bool> jump_;  // blocks a jump enters
  std::vector<bool> use_;         // blocks that inform the axes
  // the smoother's, the jumps' variance spread as there
  const Transition transition_;
  std::vector<Vec3> x_;
  // per block: the states' information and [y_x, Y_xa], the right-hand sides of the filter
  std::vector<Mat3> Yxx_;
  std::vector<Mat35> V_;
  RtsPass<Mat35> pass_;
};

std::vector<bool> JumpBlocks(const Blocks& b, const std::vector<double>& jump_t_rel_s) {
  std::vector<bool> jump(b.size(), false);
  MarkJumpBlocks(b, jump_t_rel_s, &jump);
  return jump;
}

JointRefinement::JointRefinement(const ConstraintData& d,
                                 const HeadingSmootherParams& p,
                                 double q,
                                 const std::vector<double>& jump_t_rel_s,
                                 double sigma_rad_s,
                                 const Eigen::Vector3d& j1,
                                 const Eigen::Vector3d& j2,
                                 const std::vector<double>& delta)
    : d_(d),
      b_(MakeBlocks(d, nullptr, p.block_s, MaxEmptyBlocks(p))),
      nb_(b_.size()),
      sigma2_(std::max(sigma_rad_s * sigma_rad_s, 1e-300)),
      carrying_var_(std::pow(p.carrying_std_deg * kDegToRad, 2)),
      jump_(JumpBlocks(b_, jump_t_rel_s)),
      use_(nb_, true),
      transition_(b_, q, &jump_, std::pow(p.jump_std_deg * kDegToRad, 2)),
      x_(nb_),
      Yxx_(nb_),
      V_(nb_),
      pass_(nb_) {
  // a jump's blocks and their neighbours do not inform the axes: the blocks' line cannot follow
  // a jump (within a sample, say), and its residuals there would pull the axes (a jump after a
  // gap is in the gap)
  for (size_t i = 0; i < nb_; ++i)
    if (jump_[i] && !b_.after_gap[i])
      for (size_t j = i >= 1 ? i - 1 : 0; j <= std::min(nb_ - 1, i + 1); ++j) use_[j] = false;
  // the path's state per block from delta per sample and the carrying angle's median
  std::vector<double> sb;
  for (size_t k = 0; k < d.size(); ++k) sb.push_back(AxesDot(d, k, j1, j2, delta[k]));
  const double sin_beta = Median(std::move(sb));
  for (size_t i = 0; i < nb_; ++i) {
    const size_t k0 = b_.begin[i], k1 = b_.begin[i + 1];
    if (k1 == k0) {
      x_[i] = i > 0 ? x_[i - 1] : Vec3::Zero();
      continue;
    }
    // delta at the block time and its rate, from the block's first and last samples
    const double rate = k1 - k0 >= 2 ? (delta[k1 - 1] - delta[k0]) /
                                           std::max(1e-9, d.t_rel_s[k1 - 1] - d.t_rel_s[k0])
                                     : 0.0;
    x_[i] = Vec3(delta[k0] + rate * (b_.t[i] - d.t_rel_s[k0]), rate, sin_beta);
  }
}

double JointRefinement::Nats(const Eigen::Vector3d& u1, const Eigen::Vector3d& u2) const {
  double nats = 0;
  BlockPhase phase(d_);
  for (size_t i = 0; i < nb_; ++i) {
    if (!use_[i]) {
      phase.Break();
      continue;
    }
    double carrying = 0;
    phase.Begin(x_[i][0], x_[i][1], b_.t[i]);
    for (size_t k = b_.begin[i]; k < b_.begin[i + 1]; ++k) {
      phase.Next(k);
      const double c = phase.c(), sn = phase.s();
      double e;
      EvaluateSampleCS(d_, k, u1, u2, c, sn, &e, nullptr);
      nats += e * e / (2 * sigma2_);
      const double r = AxesDotCS(d_, k, u1, u2, c, sn) - x_[i][2];
      carrying += r * r;
    }
    if (carrying_var_ > 0 && b_.count(i) > 0) nats += carrying / (2 * carrying_var_ * b_.count(i));
  }
  return nats;
}

// The joint linear system, path states x and axis steps a, is block tridiagonal in x with a
// dense border in a. It is solved by the smoother's recursions with five right-hand sides (the
// path's information and the four columns of its coupling to a, through the same gains), then
// the 4 x 4 Schur complement in a: x(a) = x_hat - M a, (D - B^T M) a = y_a - B^T x_hat.
Eigen::Vector4d JointRefinement::Step(const SphericalAxis& a1,
                                      const SphericalAxis& a2,
                                      std::vector<Vec3>* xs) {
  const internal::AxesTangents ax(a1, a2);
  Eigen::Matrix4d D = Eigen::Matrix4d::Identity() * 1e-2;  // the axis steps' vague prior
  Eigen::Vector4d y_a = Eigen::Vector4d::Zero();
  // each block's samples linearized at its state and the current axes (steps 0): a row
  // [H_x, H_a] adds H_x H_x^T to Y_xx, H_x H_a^T to Y_xa, H_a H_a^T to D
  auto add = [&](size_t i, const Vec3& hx, const Eigen::Vector4d& ha, double r, double var) {
    const double z = hx.dot(x_[i]) - r;
    Yxx_[i] += hx * hx.transpose() / var;
    V_[i].col(0) += hx * z / var;
    V_[i].rightCols<4>() += hx * ha.transpose() / var;
    D += ha * ha.transpose() / var;
    y_a += ha * z / var;
  };
  BlockPhase phase(d_);
  for (size_t i = 0; i < nb_; ++i) {
    Yxx_[i].setZero();
    V_[i].setZero();
    if (!use_[i]) {
      phase.Break();
      continue;
    }
    const double carrying_n = carrying_var_ * b_.count(i);
    phase.Begin(x_[i][0], x_[i][1], b_.t[i]);
    for (size_t k = b_.begin[i]; k < b_.begin[i + 1]; ++k) {
      const double tau = d_.t_rel_s[k] - b_.t[i];
      phase.Next(k);
      const double c = phase.c(), sn = phase.s();
      double e;
      SampleDerivatives sd;
      EvaluateSampleCS(d_, k, ax.j1, ax.j2, c, sn, &e, &sd);
      add(i, Vec3(sd.de_ddelta, sd.de_ddelta * tau, 0), ax.Row(sd), e, sigma2_);
      if (carrying_var_ <= 0) continue;
      // h = u . Rz(delta) v2 - sin(beta), its derivatives in delta and the axes
      const Eigen::Vector3d u = d_.R_E1S1[k] * ax.j1, v2 = d_.R_E2S2[k] * ax.j2;
      const Eigen::Vector3d v(c * v2.x() - sn * v2.y(), sn * v2.x() + c * v2.y(), v2.z());
      const Eigen::Vector3d ut(c * u.x() + sn * u.y(), -sn * u.x() + c * u.y(), u.z());
      const double dh = u.x() * -v.y() + u.y() * v.x();  // u . (ez x v)
      const Eigen::Vector3d dh_dj1 = d_.R_E1S1[k].transpose() * v;
      const Eigen::Vector3d dh_dj2 = d_.R_E2S2[k].transpose() * ut;
      const Eigen::Vector4d ga(
          dh_dj1.dot(ax.j1_th), dh_dj1.dot(ax.j1_ph), dh_dj2.dot(ax.j2_th), dh_dj2.dot(ax.j2_ph));
      add(i, Vec3(dh, dh * tau, -1), ga, u.dot(v) - x_[i][2], carrying_n);
    }
  }
  // filtered and smoothed: the path's prior mean in column 0, none for the coupling's columns
  Mat35 prior = Mat35::Zero();
  prior.col(0) = x_[0];
  Mat3 P0 = Mat3::Zero();
  P0.diagonal() << 1e2, 1e2, 1.0;
  auto information = [&](size_t i, Mat3* Y, Mat35* y) {
    if (!use_[i] || b_.count(i) == 0) return false;
    *Y = Yxx_[i];
    *y = V_[i];
    return true;
  };
  RunRts(transition_, prior, P0, information, false, &pass_);
  const std::vector<Mat35>& Ms = pass_.smoothed;
  Eigen::Vector4d g = y_a;
  for (size_t i = 0; i < nb_; ++i) {
    const Mat34 B = V_[i].rightCols<4>();
    D -= B.transpose() * Ms[i].rightCols<4>();
    g -= B.transpose() * Ms[i].col(0);
  }
  const Eigen::Vector4d step = (0.5 * (D + D.transpose())).ldlt().solve(g);
  xs->resize(nb_);
  if (step.allFinite())
    for (size_t i = 0; i < nb_; ++i) (*xs)[i] = Ms[i].col(0) - Ms[i].rightCols<4>() * step;
  return step;
}

void JointRefinement::DeltaPerSample(std::vector<double>* delta) const {
  for (size_t i = 0; i < nb_; ++i)
    for (size_t k = b_.begin[i]; k < b_.begin[i + 1]; ++k)
      (*delta)[k] = x_[i][0] + x_[i][1] * (d_.t_rel_s[k] - b_.t[i]);
}

}  // namespace

double RefineJointly(const ConstraintData& d,
                     const HeadingSmootherParams& p,
                     double q,
                     const std::vector<double>& jump_t_rel_s,
                     double sigma_rad_s,
                     int iterations,
                     Eigen::Vector3d* j1,
                     Eigen::Vector3d* j2,
                     std::vector<double>* delta,
                     bool* converged) {
  const size_t n = d.size();
  if (converged) *converged = false;
  if (n < 2 || delta->size() != n) return std::numeric_limits<double>::quiet_NaN();
  p.Validate();
  // the problem of internal::MinimizeGaussNewton: f = Nats, the data's cost; the direction is the
  // joint Gauss-Newton step, whose objective has the path's prior too, so a step is taken where
  // it lowers f (sufficient_decrease 0) and only the slope's sign counts
  struct Problem {
    using Vector = Eigen::Vector4d;
    Problem(JointRefinement&& r, const Eigen::Vector3d& u1, const Eigen::Vector3d& u2)
        : refinement(std::move(r)),
          a1(SphericalAxis::FromVector(u1)),
          a2(SphericalAxis::FromVector(u2)),
          x(refinement.states()),
          nats(refinement.Nats(u1, u2)) {}
    JointRefinement refinement;
    SphericalAxis a1, a2, trial1, trial2;
    std::vector<Vec3> x, xs;  // the current states, and those the step moves them to
    double nats = 0, trial = 0;
    double Objective() const { return nats; }
    bool Direction(Vector* dx) {
      refinement.states() = x;
      *dx = refinement.Step(a1, a2, &xs);
      return dx->allFinite();
    }
    double Slope(const Vector&) const { return -1; }
    double Try(double alpha, const Vector& dx) {
      trial1 = a1;
      trial2 = a2;
      const Vector step = alpha * dx;
      internal::StepAxes(step.data(), &trial1, &trial2);
      std::vector<Vec3>& states = refinement.states();
      for (size_t i = 0; i < x.size(); ++i) states[i] = x[i] + alpha * (xs[i] - x[i]);
      return trial = refinement.Nats(trial1.Vector(), trial2.Vector());
    }
    void Accept() {
      a1 = trial1;
      a2 = trial2;
      a1.SwitchIfNeeded();
      a2.SwitchIfNeeded();
      x = refinement.states();
      nats = trial;
    }
    double StepSize(double alpha, const Vector& dx) const { return alpha * dx.norm(); }
    bool Abandon(int) const { return false; }
  };
  Problem problem(JointRefinement(d, p, q, jump_t_rel_s, sigma_rad_s, *j1, *j2, *delta), *j1, *j2);
  internal::GaussNewtonControls controls;
  controls.max_iterations = iterations;
  controls.max_halvings = 10;  // down to alpha = 2^-9
  controls.cost_tolerance = 1e-6;
  controls.step_tolerance = 0;
  controls.sufficient_decrease = 0;
  const bool done =
      internal::MinimizeGaussNewton<Problem, Eigen::Vector4d>(problem, controls).converged;
  if (converged) *converged = done;
  problem.refinement.states() = problem.x;  // (a rejected trial's are there)
  *j1 = problem.a1.Vector();
  *j2 = problem.a2.Vector();
  problem.refinement.DeltaPerSample(delta);
  return problem.nats;
}

double RefineAxes(const ConstraintData& d,
                  const std::vector<double>& delta,
                  int iterations,
                  Eigen::Vector3d* j1,
                  Eigen::Vector3d* j2,
                  bool* converged) {
  using Vec4 = Eigen::Vector4d;
  // the problem of internal::MinimizeGaussNewton: f = cost / 2 in the axes alone
  struct Problem : internal::DenseLeastSquares<4> {
    Problem(const ConstraintData& d, const std::vector<double>& delta) : d(d) {
      for (double x : delta) c.push_back(std::cos(x)), s.push_back(std::sin(x));
    }
    const ConstraintData& d;
    std::vector<double> c, s;  // cos and sin of delta_k
    SphericalAxis a1, a2, b1, b2;
    double trial_cost = 0;
    double Evaluate(const SphericalAxis& p1, const SphericalAxis& p2, bool normal_equations) {
      const internal::AxesTangents ax(p1, p2);
      double f = 0;
      if (normal_equations) H.setZero(), g.setZero();
      SampleDerivatives sd;
      for (size_t k = 0; k < d.size(); ++k) {
        double e;
        EvaluateSampleCS(d, k, ax.j1, ax.j2, c[k], s[k], &e, normal_equations ? &sd : nullptr);
        f += e * e;
        if (!normal_equations) continue;
        const Vec4 row = ax.Row(sd);
        H.selfadjointView<Eigen::Lower>().rankUpdate(row);
        g += row * e;
      }
      if (normal_equations) H = H.selfadjointView<Eigen::Lower>();
      return f;
    }
    double Try(double alpha, const Vec4& dx) {
      const Vec4 step = alpha * dx;
      b1 = a1;
      b2 = a2;
      internal::StepAxes(step.data(), &b1, &b2);
      trial_cost = Evaluate(b1, b2, false);
      return 0.5 * trial_cost;
    }
    void Accept() {
      a1 = b1;
      a2 = b2;
      a1.SwitchIfNeeded();
      a2.SwitchIfNeeded();
      cost = Evaluate(a1, a2, true);
    }
    double StepSize(double alpha, const Vec4& dx) const { return alpha * dx.cwiseAbs().maxCoeff(); }
  };
  Problem p(d, delta);
  p.a1 = SphericalAxis::FromVector(*j1);
  p.a2 = SphericalAxis::FromVector(*j2);
  p.cost = p.Evaluate(p.a1, p.a2, true);
  internal::GaussNewtonControls controls;
  controls.max_iterations = iterations;
  controls.max_halvings = 20;
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<Problem, Vec4>(p, controls);
  if (converged) *converged = out.converged;
  *j1 = p.a1.Vector();
  *j2 = p.a2.Vector();
  return p.cost;
}

}  // namespace elbowcal::internal
