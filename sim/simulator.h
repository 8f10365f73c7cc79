// Synthetic recordings from the MuJoCo arm model, with the truth of everything injected.
//
// The joints are prescribed kinematically (qpos, qvel, qacc from a Motion); MuJoCo computes the
// site kinematics and the gyro, accelerometer, magnetometer and framequat readings. Sensor errors
// are then added, each from its own seeded random stream:
//   gyro:        w_meas = w_true + b + b_walk(t) + n,  n ~ N(0, (density * sqrt(rate))^2)
//   accelerometer, magnetometer: a_meas = a_true + b + n, m_meas = m_true + b + n (their own
//                stream); the field is the room's (sim/magnetic.h) at the site's position
//   orientation (source injected): q_meas_i = Rz(delta_i(t)) * q_incl_i(t) * q_true_i, q_incl a
//                small Gauss-Markov rotation about a horizontal axis (inclination error only);
//   orientation (source fusion6d, fusion9d): the filter of fusion/ on the measured gyro, acc (and
//                mag); delta_i and q_incl_i are then what the filter's output shows, from the
//                decomposition q_meas_i q_true_i^-1 = Rz(delta_i) q_incl_i
// The relative heading offset in the seed's convention (eq. (1), section 2.4) is then
// delta = delta1 - delta2: q_E1S2 = Rz(delta) * q_E2S2_meas.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "common/recording.h"
#include "fusion/orientation_filter.h"
#include "sim/scenario.h"

namespace elbowcal {

struct Truth {
  Eigen::Vector3d j1_S1;  // FE axis in S1 coordinates (unit)
  Eigen::Vector3d j2_S2;  // PS axis in S2 coordinates (unit)
  double carrying_angle_deg = 0;
  Eigen::Quaterniond q_B1S1;                           // mounting of sensor 1 on the upper arm
  Eigen::Quaterniond q_B2S2;                           // mounting of sensor 2 on the forearm
  Eigen::Vector3d gyro_bias1_rad_s, gyro_bias2_rad_s;  // constant part of the gyro biases
  size_t artifact_samples = 0;   // samples hit by a spike or a dropout (both sensors counted)
  size_t gap_samples = 0;        // samples lost in gaps (rows missing from the recording)
  size_t reference_missing = 0;  // samples whose reference angles are occluded (NaN)

  // per sample
  std::vector<double> t_s;
  std::vector<double> fe_deg, carrying_deg, ps_deg;
  std::vector<double> fe_rate_rad_s, ps_rate_rad_s;  // hinge rates, as prescribed
  std::string orientation_source = "injected";       // injected, fusion6d, fusion9d
  std::vector<double> delta1_deg, delta2_deg;        // heading errors (injected or emergent)
  std::vector<double> delta_deg;                     // delta1 - delta2 (continuous, not wrapped)
  std::vector<double> incl1_err_deg, incl2_err_deg;  // inclination errors (angle of q_incl_i)
  std::vector<Eigen::Quaterniond> q_ES1, q_ES2;      // error-free orientations
  std::vector<Eigen::Vector3d> w_S1, w_S2;           // error-free angular rates [rad/s]
  std::vector<Eigen::Vector3d> acc_S1, acc_S2;       // specific force [m/s^2]
  std::vector<Eigen::Vector3d> mag_S1, mag_S2;       // magnetic field [uT]
  std::vector<Eigen::Vector3d> p_WS1, p_WS2;         // sensor positions in the world [m]
};

struct Simulation {
  Recording recording;
  Truth truth;
};

// Runs the scenario; the same scenario (seed included) gives bitwise identical output.
// Throws ConfigError or InputError for inputs that cannot be used, std::runtime_error for a
// model that fails to load or a MuJoCo warning.
Simulation Simulate(const Scenario& scenario);

// The truth as JSON (see README): axes, carrying angle, mountings and per-sample arrays.
std::string TruthToJson(const Truth& truth, const Scenario& scenario);

// Reads what TruthToJson wrote (axes, carrying angle, mountings, per-sample arrays; the error-free
// sensor signals are not in the file). Throws InputError naming the file and key.
Truth TruthFromJson(const std::string& path);

// A gyro's range applied to its readings: each value of `axis` (0, 1, 2: x, y, z) at or beyond
// +-range_rad_s is set to the range, as a gyro at its range reads. Returns the runs of samples so
// clipped, in order (fusion::FuseOffline's clipped_runs).
std::vector<fusion::ClippedRun> ClipGyroAxis(std::vector<Eigen::Vector3d>* w_S,
                                             int axis,
                                             double range_rad_s);

// The shipped arm model, models/arm.xml (ELBOWCAL_MODEL environment variable overrides it).
std::string DefaultModelPath();

}  // namespace elbowcal
