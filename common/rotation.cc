#include "common/rotation.h"

#include <algorithm>
#include <cmath>

namespace elbowcal {

Eigen::Quaterniond Rz(double angle_rad) {
  return Eigen::Quaterniond(std::cos(0.5 * angle_rad), 0, 0, std::sin(0.5 * angle_rad));
}

Eigen::Quaterniond AxisAngle(double angle_rad, const Eigen::Vector3d& u) {
  const double n = u.norm();
  if (n < 1e-12) return Eigen::Quaterniond::Identity();
  const Eigen::Vector3d v = std::sin(0.5 * angle_rad) * u / n;
  return Eigen::Quaterniond(std::cos(0.5 * angle_rad), v.x(), v.y(), v.z());
}

Eigen::Quaterniond ShortestRotation(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  // Eigen's FromTwoVectors handles the antiparallel case by picking a perpendicular axis
  return Eigen::Quaterniond::FromTwoVectors(from, to);
}

EulerZXY EulerZXYFromQuaternion(const Eigen::Quaterniond& q) {
  // R = Rz(a) Rx(b) Ry(c): R(2,1) = sin b, R(0,1) = -sin a cos b, R(1,1) = cos a cos b,
  // R(2,0) = -cos b sin c, R(2,2) = cos b cos c
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  EulerZXY e;
  e.beta_rad = std::asin(std::clamp(R(2, 1), -1.0, 1.0));
  e.alpha_rad = std::atan2(-R(0, 1), R(1, 1));
  e.gamma_rad = std::atan2(-R(2, 0), R(2, 2));
  return e;
}

Eigen::Quaterniond QuaternionFromEulerZXY(const EulerZXY& e) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(e.alpha_rad, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(e.beta_rad, Eigen::Vector3d::UnitX()) *
                            Eigen::AngleAxisd(e.gamma_rad, Eigen::Vector3d::UnitY()));
}

double HeadingOf(const Eigen::Quaterniond& q_ES) {
  // twist about earth z of the swing-twist decomposition q = twist * swing
  return WrapPi(2.0 * std::atan2(q_ES.z(), q_ES.w()));
}

double InclinationOf(const Eigen::Quaterniond& q_ES) {
  // q = twist * swing with twist = (ca, 0, 0, sa), swing = (cs, sx, sy, 0) gives |(w, z)| = cs
  // and |(x, y)| = |(sx, sy)| = sin(angle / 2); atan2 stays accurate for small angles
  return 2 * std::atan2(std::hypot(q_ES.x(), q_ES.y()), std::hypot(q_ES.w(), q_ES.z()));
}

Eigen::Vector3d RotationVector(Eigen::Quaterniond q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  return s > 1e-15 ? Eigen::Vector3d(q.vec() / s * 2 * std::atan2(s, q.w()))
                   : Eigen::Vector3d(2 * q.vec());
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

double AngleBetweenAxes(const Eigen::Vector3d& a, const Eigen::Vector3d& b, bool up_to_sign) {
  double c = a.normalized().dot(b.normalized());
  if (up_to_sign) c = std::abs(c);
  // atan2 of cross and dot is accurate for small angles where acos is not
  const double s = a.normalized().cross(b.normalized()).norm();
  return std::atan2(s, c);
}

double WrapPi(double angle_rad) {
  double a = std::remainder(angle_rad, 2.0 * kPi);
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

double Wrap180(double angle_deg) { return WrapPi(angle_deg * kDegToRad) * kRadToDeg; }

}  // namespace elbowcal
