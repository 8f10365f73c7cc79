// The estimator's shared numerical kernels: the Gauss-Newton loop and the heading phase recurrence.
#include "estimator/internal/kernels.h"

#include <gtest/gtest.h>

#include "estimator/joint_constraint.h"

namespace elbowcal {
namespace {

// the shared Gauss-Newton loop on Rosenbrock's function as least squares, r = [10 (y - x^2),
// 1 - x], from the textbook start: the minimum (1, 1) to 1e-8 and the objective never rising;
// a direction that cannot be computed stops it unconverged
struct Rosenbrock {
  Eigen::Vector2d x{-1.2, 1.0}, trial;
  bool singular = false;
  std::vector<double> objectives;
  static Eigen::Vector2d R(const Eigen::Vector2d& p) {
    return {10 * (p.y() - p.x() * p.x()), 1 - p.x()};
  }
  static Eigen::Matrix2d J(const Eigen::Vector2d& p) {
    Eigen::Matrix2d m;
    m << -20 * p.x(), 10, -1, 0;
    return m;
  }
  double Objective() const { return 0.5 * R(x).squaredNorm(); }
  bool Direction(Eigen::Vector2d* dx) const {
    if (singular) return false;
    *dx = internal::DenseStep<2>(J(x).transpose() * J(x), J(x).transpose() * R(x));
    return true;
  }
  double Slope(const Eigen::Vector2d& dx) const { return (J(x).transpose() * R(x)).dot(dx); }
  double Try(double alpha, const Eigen::Vector2d& dx) {
    trial = x + alpha * dx;
    return 0.5 * R(trial).squaredNorm();
  }
  void Accept() {
    x = trial;
    objectives.push_back(Objective());
  }
  double StepSize(double alpha, const Eigen::Vector2d& dx) const {
    return alpha * dx.cwiseAbs().maxCoeff();
  }
  bool Abandon(int) const { return false; }
};

TEST(HeadingPhaseTest, RecurrenceStaysOnTheExactPhaseAcrossResyncs) {
  // cos and sin of a t + b along 1000 samples, by the rotation recurrence with a resync every
  // kResync samples: within 1e-13 of the exact values, also right after each resync. Uniform
  // samples rotate by one a dt; jittered ones (with a 0.5 s gap) by each step's small-angle
  // series (a = 1.5: a dt = 0.015) or exactly beyond it (a = 2.3: 0.023, and the gap)
  for (bool uniform : {true, false}) {
    for (double a : {2.3, 1.5}) {
      ConstraintData d;
      for (size_t k = 0; k < 1000; ++k)
        d.t_rel_s.push_back(0.01 * k - 5.0 +
                            (uniform ? 0.0 : 1e-4 * std::sin(k * 1.0) + (k >= 500 ? 0.5 : 0.0)));
      d.uniform_dt_s = uniform ? 0.01 : 0.0;
      const double b = -0.7;
      internal::HeadingPhase phase(d, a, b, 3);
      double worst = 0;
      for (size_t k = 3; k < d.size(); ++k, phase.Next()) {
        const double delta = a * d.t_rel_s[k] + b;
        worst = std::max(
            {worst, std::abs(phase.c() - std::cos(delta)), std::abs(phase.s() - std::sin(delta))});
      }
      EXPECT_LT(worst, 1e-13) << (uniform ? "uniform" : "non-uniform") << ", a = " << a;
    }
  }
  double c, s;
  EXPECT_TRUE(internal::SmallAngleCosSin(internal::kSmallAngle, &c, &s));
  EXPECT_NEAR(c, std::cos(internal::kSmallAngle), 1e-16);
  EXPECT_NEAR(s, std::sin(internal::kSmallAngle), 1e-16);
  EXPECT_FALSE(internal::SmallAngleCosSin(-1.01 * internal::kSmallAngle, &c, &s));
}

TEST(GaussNewtonLoopTest, FindsRosenbrocksMinimumWithoutEverRising) {
  Rosenbrock p;
  const double f0 = p.Objective();
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<Rosenbrock, Eigen::Vector2d>(p, {});
  EXPECT_TRUE(out.converged);
  EXPECT_NEAR(p.x.x(), 1.0, 1e-8);
  EXPECT_NEAR(p.x.y(), 1.0, 1e-8);
  double previous = f0;
  for (double f : p.objectives) {
    EXPECT_LE(f, previous);
    previous = f;
  }
  Rosenbrock stuck;
  stuck.singular = true;
  EXPECT_FALSE((internal::MinimizeGaussNewton<Rosenbrock, Eigen::Vector2d>(stuck, {}).converged));
}

}  // namespace
}  // namespace elbowcal
