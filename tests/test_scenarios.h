// Scenarios the estimator's tests share: random motion with a slow drift, wobbling mounts, the
// seed's default with a sinusoidal heading, and constraint data prepared from a simulation.
#pragma once

#include <cstdint>

#include "estimator/joint_constraint.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace elbowcal {

// random motion of duration_s at rate_hz, sensor 2's heading drifting at 0.2 deg/s
inline Scenario Random(double duration_s, double rate_hz, uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = duration_s;
  sc.motion.rate_hz = rate_hz;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {.kind = HeadingKind::kRamp, .rate_deg_s = 0.2};
  return sc;
}

// 60 s of random motion at 40 Hz, both sensors wobbling on their segments (the simulator's loose
// mount at 10 Hz, 3 deg RMS): as the real chain's foam pads
inline Scenario WobblingMounts(uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 60;
  sc.motion.rate_hz = 40;
  for (SensorMount* m : {&sc.mounting.s1, &sc.mounting.s2}) {
    m->loose_deg = 3;
    m->loose_bandwidth_hz = 10;
  }
  return sc;
}

inline ConstraintData SimulatedData(const Scenario& sc) {
  return PrepareConstraintData(Simulate(sc).recording);
}

inline Scenario Sinusoid(double amplitude_deg, double period_s, uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.speed = MotionSpeed::kSlow;  // 17 s
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {
      .kind = HeadingKind::kSinusoid, .amplitude_deg = amplitude_deg, .period_s = period_s};
  return sc;
}

}  // namespace elbowcal
