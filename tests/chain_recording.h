// A generator that is not the simulator, for tests of the estimator on recordings it did not
// make (tests/verdict_test.cc, tests/axis_refinement_test.cc).
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>

#include "common/recording.h"
#include "common/rotation.h"

namespace elbowcal {

// A generator that is not the simulator: a mechanical 2-DoF chain (perpendicular hinges, carrying
// angle 0, as the real chain's recordings), analytic orientations, rates from central
// differences at 1e-5 s, 40 Hz, its own noise on the gyros and orientations, and a 9D-like
// relative heading given as a function of time. Reference angles are the chain's own.
// orientation noise: white per sample, std jitter_rad per axis (about the horizontal axes only
// unless jitter_heading); gyro noise: white, std gyro_noise_rad_s per axis
inline Recording ChainRecording(double duration_s,
                                double (*delta_rad)(double),
                                uint64_t seed,
                                Eigen::Vector3d* j1_S1,
                                Eigen::Vector3d* j2_S2,
                                double jitter_rad = 0.003,
                                bool jitter_heading = false,
                                double gyro_noise_rad_s = 0.005) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Quaterniond q_B1S1 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  const Eigen::Quaterniond q_B2S2 = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  *j1_S1 = q_B1S1.conjugate() * Eigen::Vector3d::UnitZ();
  *j2_S2 = q_B2S2.conjugate() * Eigen::Vector3d::UnitY();
  auto joints = [](double t, double* fe, double* ps) {
    *fe = 1.2 + 0.8 * std::sin(0.9 * t) + 0.3 * std::sin(2.3 * t + 1);
    *ps = 0.7 * std::sin(0.6 * t + 0.5) + 0.3 * std::sin(1.9 * t);
  };
  auto pose = [&](double t, Eigen::Quaterniond* q1, Eigen::Quaterniond* q2) {
    const Eigen::Quaterniond q_EB1 =
        AxisAngle(0.5 * std::sin(0.4 * t), Eigen::Vector3d(1, 0.3, 0)) *
        AxisAngle(0.3 * std::sin(0.23 * t), Eigen::Vector3d(0, 1, 0.2)) *
        AxisAngle(0.6 * std::sin(0.17 * t), Eigen::Vector3d::UnitZ());
    double fe, ps;
    joints(t, &fe, &ps);
    *q1 = q_EB1 * q_B1S1;
    *q2 = q_EB1 * QuaternionFromEulerZXY({fe, 0.0, ps}) * q_B2S2;
  };
  Recording rec;
  rec.has_reference = true;
  constexpr double kRate = 40, h = 1e-5;
  for (int k = 0; k <= static_cast<int>(duration_s * kRate); ++k) {
    const double t = k / kRate;
    Eigen::Quaterniond q1, q2, a1, a2, b1, b2;
    pose(t, &q1, &q2);
    pose(t - h, &a1, &a2);
    pose(t + h, &b1, &b2);
    auto rate = [](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
      const Eigen::AngleAxisd aa(a.conjugate() * b);
      return Eigen::Vector3d(aa.axis() * aa.angle() / (2 * h));
    };
    auto jitter = [&](double std_rad) {
      const Eigen::Vector3d v(g(rng), g(rng), jitter_heading ? g(rng) : 0.0);
      return AxisAngle(std_rad * v.norm(), v);
    };
    rec.t_s.push_back(t);
    rec.w_S1.push_back(rate(a1, b1) + gyro_noise_rad_s * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    rec.w_S2.push_back(rate(a2, b2) + gyro_noise_rad_s * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    rec.q_E1S1.push_back(jitter(jitter_rad) * q1);
    rec.q_E2S2.push_back(Rz(-delta_rad(t)) * jitter(jitter_rad) * q2);  // q_E1S2 = Rz(delta) q_E2S2
    double fe, ps;
    joints(t, &fe, &ps);
    rec.ref_fe_deg.push_back(fe * kRadToDeg);
    rec.ref_carrying_deg.push_back(0.0);
    rec.ref_ps_deg.push_back(ps * kRadToDeg);
  }
  return rec;
}

}  // namespace elbowcal
