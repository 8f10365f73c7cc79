#include "estimator/hinge.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "estimator/pipeline.h"

namespace elbowcal {
namespace {

// Two sensors on a hinge about world axis h: sensor 1 swinging about h as well as tilting, sensor
// 2 turned by theta(t) relative to it about the hinge; q2 in its own earth frame, which differs by
// delta: q_E2S2 = Rz(-delta) q_E1S2.
struct HingeRecording {
  Recording rec;
  Eigen::Vector3d j1_S1, j1_S2;
  std::vector<double> theta_rad;
  double delta_rad = 0;
};

HingeRecording MakeHinge(double delta_rad) {
  HingeRecording out;
  out.delta_rad = delta_rad;
  const Eigen::Quaterniond q_S1B1(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond q_S2B2(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(3, -1, 2).normalized()));
  // the hinge is x of both segment frames B1, B2
  out.j1_S1 = q_S1B1 * Eigen::Vector3d::UnitX();
  out.j1_S2 = q_S2B2 * Eigen::Vector3d::UnitX();
  const double rate = 100;
  for (int k = 0; k < 2000; ++k) {
    const double t = k / rate;
    const double theta = 0.8 * std::sin(1.3 * t) + 0.3 * std::sin(3.1 * t);
    // the proximal segment: tilting about y and turning about z
    const Eigen::Quaterniond q_E1B1 =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.4 * t, Eigen::Vector3d::UnitZ())) *
        Eigen::AngleAxisd(0.5 * std::sin(0.9 * t), Eigen::Vector3d::UnitY());
    const Eigen::Quaterniond q_E1B2 = q_E1B1 * Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX());
    const Eigen::Quaterniond q_E1S1 = q_E1B1 * q_S1B1.conjugate();
    const Eigen::Quaterniond q_E2S2 = Rz(-delta_rad) * q_E1B2 * q_S2B2.conjugate();
    out.rec.t_s.push_back(t);
    out.rec.q_E1S1.push_back(q_E1S1.normalized());
    out.rec.q_E2S2.push_back(q_E2S2.normalized());
    out.rec.w_S1.push_back(Eigen::Vector3d::Zero());
    out.rec.w_S2.push_back(Eigen::Vector3d::Zero());
    out.theta_rad.push_back(theta);
  }
  return out;
}

// the angle between two axes up to sign [deg]
double AxisErrorDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return AngleBetweenAxes(a, b, true) * kRadToDeg;
}

// On exact orientations the closed-form scan and Gauss-Newton find the axis in both sensors and
// the heading offset, and the hinge angle is the relative turn about the axis.
TEST(HingeTest, ExactOrientationsGiveTheAxisTheOffsetAndTheAngle) {
  const HingeRecording h = MakeHinge(1.2);
  const ConstraintData d = PrepareConstraintData(h.rec);
  const HingeResult r = FitHingeLine(d, CalibrationParams{}, HingeParams{});
  ASSERT_TRUE(r.converged);
  EXPECT_LT(AxisErrorDeg(r.j1_S1, h.j1_S1), 1e-4);
  EXPECT_LT(AxisErrorDeg(r.j1_S2, h.j1_S2), 1e-4);
  EXPECT_NEAR(r.line.a_rad_s, 0.0, 1e-7);
  EXPECT_NEAR(std::remainder(r.line.b_rad - h.delta_rad, 2 * kPi), 0.0, 1e-6);
  EXPECT_LT(r.rms_misfit_deg, 1e-4);
  EXPECT_GT(r.relative_singular_value,
            HingeParams{}.min_relative_singular_value);  // sensor 1 tilts
  std::vector<double> delta(d.size(), r.line.b_rad);
  const std::vector<double> angle = HingeAngleDeg(d, r.j1_S1, r.j1_S2, delta, 0);
  const double sign = r.j1_S1.dot(h.j1_S1) > 0 ? 1 : -1;
  double worst = 0;
  for (size_t k = 0; k < d.size(); ++k)
    worst =
        std::max(worst, std::abs(sign * angle[k] - (h.theta_rad[k] - h.theta_rad[0]) * kRadToDeg));
  EXPECT_LT(worst, 1e-4);
  // the jackknife of exact data: no spread
  const AxisSpread spread = HingeAxisSpread(d, delta, angle);
  EXPECT_LT(spread.max_deg(), 1e-4);
}

}  // namespace
}  // namespace elbowcal
