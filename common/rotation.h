// Rotation conventions shared by the simulator and the estimator.
//
// Quaternions are Hamilton, stored [w, x, y, z]. A quaternion q_AB maps B coordinates to A
// coordinates: v_A = q_AB * v_B * q_AB^-1 (Eigen: v_A = q_AB * v_B). Earth frames have z up.
// The heading offset of the seed paper, eq. (1): q_E1S2 = Rz(delta) * q_E2S2.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <numbers>

namespace elbowcal {

constexpr double kPi = std::numbers::pi;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

// Rotation about the earth's vertical z axis by angle_rad.
Eigen::Quaterniond Rz(double angle_rad);

// (alpha, u) of the seed's eq. (10): rotation by angle_rad about the unit direction of u.
// u = 0 (or near it) gives the identity.
Eigen::Quaterniond AxisAngle(double angle_rad, const Eigen::Vector3d& u);

// Shortest rotation that maps unit vector `from` onto unit vector `to` (the seed's (11), (12)).
Eigen::Quaterniond ShortestRotation(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

// Intrinsic z-x'-y'' Euler angles of q: q = Rz(alpha) * Rx(beta) * Ry(gamma), the ISB elbow
// sequence (FE alpha, carrying beta, PS gamma). beta in [-pi/2, pi/2].
struct EulerZXY {
  double alpha_rad = 0;
  double beta_rad = 0;
  double gamma_rad = 0;
};
EulerZXY EulerZXYFromQuaternion(const Eigen::Quaterniond& q);
Eigen::Quaterniond QuaternionFromEulerZXY(const EulerZXY& e);

// Heading of q_ES: the twist angle about earth z of the swing-twist decomposition
// q_ES = Rz(heading) * swing, where swing rotates about a horizontal axis.
double HeadingOf(const Eigen::Quaterniond& q_ES);
// The swing's angle in [0, pi] of the same decomposition: how far q_ES tilts earth z (an
// orientation error's inclination part).
double InclinationOf(const Eigen::Quaterniond& q_ES);

// Angle of the rotation between two orientations, in [0, pi].
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);
// The rotation vector of a unit quaternion (angle times axis, the shorter way round) [rad].
Eigen::Vector3d RotationVector(Eigen::Quaterniond q);

// Angle between two directions, in [0, pi]; with up_to_sign, in [0, pi/2] (v and -v are equal).
double AngleBetweenAxes(const Eigen::Vector3d& a, const Eigen::Vector3d& b, bool up_to_sign);

// Wraps an angle to (-pi, pi].
double WrapPi(double angle_rad);
// Wraps an angle to (-180, 180].
double Wrap180(double angle_deg);

}  // namespace elbowcal
