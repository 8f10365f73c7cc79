// Joint-angle trajectories of the arm model: smooth, with analytic velocity and acceleration.
//
// The five joints, in qpos order: shoulder flexion, shoulder abduction, shoulder rotation,
// elbow flexion/extension (fe), forearm pronation/supination (ps). Angles in rad.
#pragma once

#include <array>
#include <memory>
#include <random>
#include <string>

#include "sim/scenario.h"

namespace elbowcal {

constexpr int kNumJoints = 5;
enum JointIndex { kShoulderFlexion = 0, kShoulderAbduction, kShoulderRotation, kFe, kPs };

// anatomical ranges the generators respect [deg]
constexpr double kFeMinDeg = 0.0, kFeMaxDeg = 150.0;
constexpr double kPsMinDeg = -80.0, kPsMaxDeg = 80.0;

struct JointState {
  std::array<double, kNumJoints> q{};    // [rad]
  std::array<double, kNumJoints> qd{};   // [rad/s]
  std::array<double, kNumJoints> qdd{};  // [rad/s^2]
};

class Motion {
 public:
  virtual ~Motion() = default;
  virtual JointState Evaluate(double t_s) const = 0;
  virtual double duration_s() const = 0;
};

// Builds the motion a scenario asks for, drawing its randomness from `rng` (the motion stream).
// Throws ConfigError for a replay file that cannot be used.
std::unique_ptr<Motion> MakeMotion(const Scenario& scenario, std::mt19937_64& rng);

}  // namespace elbowcal
