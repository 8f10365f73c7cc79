#include "common/rotation.h"

#include <gtest/gtest.h>

#include <random>

#include "common/stats.h"

namespace elbowcal {
namespace {

constexpr double kTol = 1e-12;

TEST(RotationTest, EulerZXYRoundTrip) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ang(-3.0, 3.0), beta(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const EulerZXY e{ang(rng), beta(rng), ang(rng)};
    const EulerZXY back = EulerZXYFromQuaternion(QuaternionFromEulerZXY(e));
    EXPECT_NEAR(back.alpha_rad, e.alpha_rad, 1e-9);
    EXPECT_NEAR(back.beta_rad, e.beta_rad, 1e-9);
    EXPECT_NEAR(back.gamma_rad, e.gamma_rad, 1e-9);
  }
}

TEST(RotationTest, EulerZXYIsIntrinsicZThenXThenY) {
  // Rz(a) Rx(b) Ry(c) maps B2's y axis to [-sin a cos b, cos a cos b, sin b] in B1
  const double a = 0.3, b = 0.2, c = -0.7;
  const Eigen::Vector3d y = QuaternionFromEulerZXY({a, b, c}) * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(y.x(), -std::sin(a) * std::cos(b), kTol);
  EXPECT_NEAR(y.y(), std::cos(a) * std::cos(b), kTol);
  EXPECT_NEAR(y.z(), std::sin(b), kTol);
}

TEST(RotationTest, RzIsHamiltonAboutEarthZ) {
  // Rz(90 deg) maps x to y (right-handed, active)
  const Eigen::Vector3d v = Rz(kPi / 2) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((v - Eigen::Vector3d::UnitY()).norm(), 0, kTol);
  EXPECT_NEAR(Rz(0.4).w(), std::cos(0.2), kTol);
  EXPECT_NEAR(Rz(0.4).z(), std::sin(0.2), kTol);
}

TEST(RotationTest, HeadingOfSeparatesTwistAboutZ) {
  const Eigen::Quaterniond swing = AxisAngle(0.3, Eigen::Vector3d(1, 2, 0));
  for (double h : {-3.0, -1.0, 0.0, 0.5, 3.1}) {
    EXPECT_NEAR(HeadingOf(Rz(h) * swing), h, 1e-12);
    // the swing's angle, whatever the twist and the quaternion's sign
    EXPECT_NEAR(InclinationOf(Rz(h) * swing), 0.3, 1e-12);
    EXPECT_NEAR(InclinationOf(Eigen::Quaterniond(-(Rz(h) * swing).coeffs())), 0.3, 1e-12);
  }
  EXPECT_NEAR(InclinationOf(Rz(1.0)), 0.0, 1e-12);
}

TEST(RotationTest, WrapAndAxisAngles) {
  EXPECT_NEAR(WrapPi(3 * kPi), kPi, kTol);
  EXPECT_NEAR(WrapPi(-kPi), kPi, kTol);
  EXPECT_NEAR(Wrap180(190), -170, 1e-9);
  const Eigen::Vector3d a(1, 0, 0), b(-1, 1e-4, 0);
  EXPECT_NEAR(AngleBetweenAxes(a, b, true), 1e-4, 1e-9);
  EXPECT_NEAR(AngleBetweenAxes(a, b, false), kPi - 1e-4, 1e-9);
}

// the shared statistics: medians of odd and even counts, NaN skipped, and the sample standard
// deviation (n - 1), against values worked by hand
TEST(StatsTest, MedianAndSummaryAgainstHandValues) {
  const double nan = std::nan("");
  EXPECT_EQ(Median({3, 1, 2}), 2);
  EXPECT_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(Median({nan, 5, nan, 1}), 3);
  EXPECT_TRUE(std::isnan(Median({nan})));
  EXPECT_EQ(Median5(9, -1, 4, 4, 0), 4);
  const Summary s = Summarize({2, 4, 4, 4, 5, 5, 7, 9, nan});
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(32.0 / 7));  // sum of squared deviations 32
  EXPECT_DOUBLE_EQ(s.rms, std::sqrt(232.0 / 8));
  EXPECT_EQ(s.min, 2);
  EXPECT_EQ(s.max, 9);
  EXPECT_EQ(s.max_abs, 9);
  EXPECT_EQ(s.median, 4.5);
  EXPECT_EQ(Summarize({-3}).std, 0);
  EXPECT_EQ(Summarize({-3}).max_abs, 3);
  EXPECT_TRUE(std::isnan(Summarize({}).mean));
}

}  // namespace
}  // namespace elbowcal
