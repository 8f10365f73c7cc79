// The joint constraint: the analytic Jacobian of the seed's eq. (9) against central finite
// differences and against Ceres' automatic differentiation of the same residual, at named points
// (random, near the poles of both spherical representations, across delta = +-pi); the robust
// loss; the constraint's data prepared from a recording and sliced.
#include "estimator/joint_constraint.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

#include "common/rotation.h"
#include "estimator/internal/kernels.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

// random but plausible data: orientations and rates of unit order
ConstraintData RandomData(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  Recording rec;
  for (size_t k = 0; k < n; ++k) {
    rec.t_s.push_back(0.01 * k);
    rec.w_S1.emplace_back(g(rng), g(rng), g(rng));
    rec.w_S2.emplace_back(g(rng), g(rng), g(rng));
    rec.q_E1S1.push_back(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized());
    rec.q_E2S2.push_back(Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized());
  }
  return PrepareConstraintData(rec);
}

struct JacobianCase {
  const char* name;
  SphericalAxis::Representation rep1, rep2;
  double theta1, phi1, theta2, phi2, a, b;
};

struct AutoDiffResidual {
  const ConstraintData* d;
  size_t k;
  SphericalAxis::Representation r1, r2;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    residual[0] = SampleResidualGeneric(*d, k, r1, r2, x);
    return true;
  }
};

class JacobianTest : public ::testing::TestWithParam<JacobianCase> {};

LinearHeadingParams ParamsOf(const JacobianCase& c) {
  LinearHeadingParams p;
  p.j1 = {c.rep1, c.theta1, c.phi1};
  p.j2 = {c.rep2, c.theta2, c.phi2};
  p.a_rad_s = c.a;
  p.b_rad = c.b;
  return p;
}

LinearHeadingParams Perturbed(LinearHeadingParams p, int i, double h) {
  double* x[6] = {&p.j1.theta, &p.j1.phi, &p.j2.theta, &p.j2.phi, &p.a_rad_s, &p.b_rad};
  *x[i] += h;
  return p;
}

TEST_P(JacobianTest, MatchesCentralDifferences) {
  const ConstraintData d = RandomData(50, 11);
  const LinearHeadingParams p = ParamsOf(GetParam());
  Eigen::VectorXd e;
  Eigen::MatrixXd J;
  EvaluateResiduals(d, p, &e, &J);
  // central differences: truncation O(h^2) and rounding O(eps/h); h = 1e-6 balances them near
  // 1e-10 for residuals of unit order, so 1e-7 leaves a wide margin
  constexpr double kStep = 1e-6, kTol = 1e-7;
  for (int i = 0; i < 6; ++i) {
    Eigen::VectorXd ep, em;
    EvaluateResiduals(d, Perturbed(p, i, kStep), &ep, nullptr);
    EvaluateResiduals(d, Perturbed(p, i, -kStep), &em, nullptr);
    const Eigen::VectorXd fd = (ep - em) / (2 * kStep);
    EXPECT_LT((fd - J.col(i)).cwiseAbs().maxCoeff(), kTol) << "column " << i;
  }
}

TEST_P(JacobianTest, MatchesCeresAutoDiff) {
  const ConstraintData d = RandomData(20, 5);
  const JacobianCase c = GetParam();
  const LinearHeadingParams p = ParamsOf(c);
  Eigen::VectorXd e;
  Eigen::MatrixXd J;
  EvaluateResiduals(d, p, &e, &J);
  for (size_t k = 0; k < d.size(); ++k) {
    ceres::AutoDiffCostFunction<AutoDiffResidual, 1, 6> cost(
        new AutoDiffResidual{&d, k, c.rep1, c.rep2});
    const double x[6] = {c.theta1, c.phi1, c.theta2, c.phi2, c.a, c.b};
    const double* params[1] = {x};
    double r = 0, jac[6];
    double* jacs[1] = {jac};
    ASSERT_TRUE(cost.Evaluate(params, &r, jacs));
    // both are exact derivatives of the same expression: agreement to rounding
    EXPECT_NEAR(r, e[k], 1e-12);
    for (int i = 0; i < 6; ++i)
      EXPECT_NEAR(jac[i], J(k, i), 1e-11) << "sample " << k << " column " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(
    NamedPoints,
    JacobianTest,
    ::testing::Values(
        JacobianCase{
            "random", SphericalAxis::kPoleZ, SphericalAxis::kPoleX, 1.1, -0.4, 2.0, 2.5, 0.05, 0.7},
        JacobianCase{"near_pole_z_of_rep6",
                     SphericalAxis::kPoleZ,
                     SphericalAxis::kPoleZ,
                     1e-3,
                     0.3,
                     kPi - 1e-3,
                     -2.0,
                     -0.1,
                     -1.2},
        JacobianCase{"near_pole_x_of_rep7",
                     SphericalAxis::kPoleX,
                     SphericalAxis::kPoleX,
                     2e-3,
                     1.0,
                     kPi - 2e-3,
                     0.2,
                     0.2,
                     2.0},
        JacobianCase{"delta_just_below_pi",
                     SphericalAxis::kPoleZ,
                     SphericalAxis::kPoleX,
                     0.8,
                     1.9,
                     1.3,
                     -0.7,
                     0.0,
                     kPi - 1e-9},
        JacobianCase{"delta_just_above_minus_pi",
                     SphericalAxis::kPoleX,
                     SphericalAxis::kPoleZ,
                     0.8,
                     1.9,
                     1.3,
                     -0.7,
                     0.3,
                     -kPi + 1e-9},
        JacobianCase{"delta_crossing_pi_within_window",
                     SphericalAxis::kPoleZ,
                     SphericalAxis::kPoleZ,
                     2.2,
                     0.1,
                     0.6,
                     3.0,
                     10.0,
                     kPi - 0.1}),
    [](const ::testing::TestParamInfo<JacobianCase>& info) {
      return std::string(info.param.name);
    });

TEST(SphericalAxisTest, BothRepresentationsAndTheirDerivatives) {
  for (auto rep : {SphericalAxis::kPoleZ, SphericalAxis::kPoleX}) {
    const SphericalAxis a{rep, 0.7, -1.3};
    const Eigen::Vector3d j = a.Vector();
    EXPECT_NEAR(j.norm(), 1.0, 1e-15);
    const SphericalAxis b = SphericalAxis::FromVector(j, rep);
    EXPECT_LT((b.Vector() - j).norm(), 1e-14);
    constexpr double h = 1e-6;
    const Eigen::Vector3d dth =
        (SphericalAxis{rep, 0.7 + h, -1.3}.Vector() - SphericalAxis{rep, 0.7 - h, -1.3}.Vector()) /
        (2 * h);
    const Eigen::Vector3d dph =
        (SphericalAxis{rep, 0.7, -1.3 + h}.Vector() - SphericalAxis{rep, 0.7, -1.3 - h}.Vector()) /
        (2 * h);
    EXPECT_LT((dth - a.DTheta()).norm(), 1e-9);
    EXPECT_LT((dph - a.DPhi()).norm(), 1e-9);
  }
  // the seed's eq. (6) and (7) literally
  const SphericalAxis z{SphericalAxis::kPoleZ, 0.5, 0.25}, x{SphericalAxis::kPoleX, 0.5, 0.25};
  EXPECT_LT((z.Vector() - Eigen::Vector3d(std::sin(0.5) * std::cos(0.25),
                                          std::sin(0.5) * std::sin(0.25),
                                          std::cos(0.5)))
                .norm(),
            1e-15);
  EXPECT_LT((x.Vector() - Eigen::Vector3d(std::cos(0.5),
                                          std::sin(0.5) * std::sin(0.25),
                                          std::sin(0.5) * std::cos(0.25)))
                .norm(),
            1e-15);
}

TEST(SphericalAxisTest, SwitchKeepsTheAxisAndLeavesTheSingularity) {
  for (auto rep : {SphericalAxis::kPoleZ, SphericalAxis::kPoleX}) {
    for (double theta : {0.01, 0.4, kPi - 0.3, kPi - 1e-4}) {
      SphericalAxis a{rep, theta, 2.1};
      const Eigen::Vector3d before = a.Vector();
      ASSERT_TRUE(a.SwitchIfNeeded()) << theta;  // |sin theta| < 0.5
      EXPECT_NE(a.rep, rep);
      EXPECT_LT((a.Vector() - before).norm(), 1e-14) << "the axis must not jump";
      EXPECT_GE(std::abs(std::sin(a.theta)), 0.5);
      EXPECT_FALSE(a.SwitchIfNeeded());
    }
    SphericalAxis well{rep, 1.2, 0.3};
    EXPECT_FALSE(well.SwitchIfNeeded());
  }
}

TEST(ConstraintTest, VanishesForAnIdealTwoDofJoint) {
  // construct exact data: B1 rotates freely, B2 = B1 Rz(fe) Rx(beta) Ry(ps); the residual at the
  // true axes and heading offset must vanish to rounding
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Quaterniond q_B1S1 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  const Eigen::Quaterniond q_B2S2 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  const double beta = 0.2, delta = 2.5;
  Recording rec;
  const double dt = 1e-3;
  auto pose = [&](double t, Eigen::Quaterniond* q1, Eigen::Quaterniond* q2) {
    const Eigen::Quaterniond q_EB1 = AxisAngle(0.5 * std::sin(t), Eigen::Vector3d(1, 0.3, 0.2)) *
                                     AxisAngle(0.3 * t, Eigen::Vector3d(0, 0, 1));
    const Eigen::Quaterniond q_EB2 =
        q_EB1 *
        QuaternionFromEulerZXY({1.0 + 0.8 * std::sin(1.7 * t), beta, 0.6 * std::cos(1.1 * t)});
    *q1 = q_EB1 * q_B1S1;
    *q2 = Rz(-delta) * q_EB2 * q_B2S2;  // sensor 2's earth frame is off by delta
  };
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    Eigen::Quaterniond a0, b0, a1, b1;
    pose(t - dt, &a0, &b0);
    pose(t + dt, &a1, &b1);
    Eigen::Quaterniond q1, q2;
    pose(t, &q1, &q2);
    // body rates by central differences of the orientation: w_S = 2 log(q(t-dt)^-1 q(t+dt)) / 2dt
    auto rate = [dt](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
      const Eigen::AngleAxisd aa(a.conjugate() * b);
      return Eigen::Vector3d(aa.axis() * aa.angle() / (2 * dt));
    };
    rec.t_s.push_back(t);
    rec.q_E1S1.push_back(q1);
    rec.q_E2S2.push_back(q2);
    rec.w_S1.push_back(rate(a0, a1));
    rec.w_S2.push_back(rate(b0, b1));
  }
  const ConstraintData d = PrepareConstraintData(rec);
  LinearHeadingParams p;
  p.j1 = SphericalAxis::FromVector(q_B1S1.conjugate() * Eigen::Vector3d::UnitZ());
  p.j2 = SphericalAxis::FromVector(q_B2S2.conjugate() * Eigen::Vector3d::UnitY());
  p.b_rad = delta;
  Eigen::VectorXd e;
  EvaluateResiduals(d, p, &e, nullptr);
  // finite-difference rates carry O(dt^2) errors of about 1e-6 rad/s
  EXPECT_LT(e.cwiseAbs().maxCoeff(), 1e-5);
  p.b_rad = delta + 0.1;
  EvaluateResiduals(d, p, &e, nullptr);
  EXPECT_GT(e.cwiseAbs().maxCoeff(), 1e-2);  // and a wrong heading offset does not fit
}

TEST(RobustLossTest, EvaluateMatchesItsFormulaAndDerivative) {
  // rho(s) and rho'(s) of each loss at points below and above the scale, rho' against a central
  // difference (step 1e-6 relative: error O(h^2) ~ 1e-12, tolerance 1e-6 relative)
  for (LossKind kind : {LossKind::kNone, LossKind::kHuber, LossKind::kCauchy}) {
    const RobustLoss loss = RobustLoss::Make(kind, 0.05);
    for (double e : {0.001, 0.03, 0.07, 0.5, 3.0}) {
      const double s = e * e;
      double rho = 0, drho = 0;
      loss.Evaluate(s, &rho, &drho);
      const double c2 = 0.0025;
      const double expected = kind == LossKind::kNone ? s
                              : kind == LossKind::kHuber
                                  ? (s <= c2 ? s : 2 * 0.05 * std::sqrt(s) - c2)
                                  : c2 * std::log1p(s / c2);
      EXPECT_NEAR(rho, expected, 1e-15 + 1e-12 * expected) << LossName(kind) << " e " << e;
      const double h = 1e-6 * s;
      double rp = 0, rm = 0, unused = 0;
      loss.Evaluate(s + h, &rp, &unused);
      loss.Evaluate(s - h, &rm, &unused);
      EXPECT_NEAR(drho, (rp - rm) / (2 * h), 1e-6 * std::max(1.0, drho))
          << LossName(kind) << " e " << e;
    }
  }
}

// a window cut from prepared data equals the window prepared from the recording: the same
// samples, its own middle as t_ref, the same spacing flag
TEST(ConstraintDataTest, SliceEqualsTheWindowPreparedAgain) {
  const Recording rec = Simulate(DefaultScenario()).recording;
  const ConstraintData d = PrepareConstraintData(rec);
  const auto [lo, hi] = d.Within(rec.t_s[100], rec.t_s[600]);
  EXPECT_EQ(lo, 100u);
  EXPECT_EQ(hi, 601u);
  const ConstraintData a = d.Slice(lo, hi), b = PrepareConstraintData(rec.Slice(lo, hi));
  ASSERT_EQ(a.size(), b.size());
  EXPECT_NEAR(a.t_ref_s, b.t_ref_s, 1e-12);
  EXPECT_NEAR(a.half_window_s, b.half_window_s, 1e-12);
  EXPECT_NEAR(a.uniform_dt_s, b.uniform_dt_s, 1e-12);
  EXPECT_GT(a.uniform_dt_s, 0);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(a.t_rel_s[k], b.t_rel_s[k], 1e-12);
    EXPECT_EQ(a.R_E1S1[k], b.R_E1S1[k]);
    EXPECT_EQ(a.w_S2_E2[k], b.w_S2_E2[k]);
  }
  EXPECT_EQ(d.Slice(5, 5).size(), 0u);
}

}  // namespace
}  // namespace elbowcal
