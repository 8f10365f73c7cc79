// The orientation filter of fusion/ against hand-derived cases and the simulator's truth.
#include "fusion/orientation_filter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "common/rotation.h"
#include "common/stats.h"
#include "fusion/recording_fusion.h"
#include "sim/magnetic.h"
#include "sim/simulator.h"
#include "test_scenarios.h"

namespace elbowcal {
namespace {

using fusion::FilterParams;
using fusion::OrientationFilter;

constexpr double kG = 9.81;
const Eigen::Vector3d kEarthField_W(20.0, 0.0, -45.0);  // uT, x north, dip 66 deg

// heading and inclination error of an estimate against the truth: est truth^-1 = Rz(h) q_incl
struct Errors {
  double heading_deg, incl_deg;
};
Errors ErrorsOf(const Eigen::Quaterniond& est, const Eigen::Quaterniond& truth) {
  const Eigen::Quaterniond e = (est * truth.conjugate()).normalized();
  return {HeadingOf(e) * kRadToDeg, InclinationOf(e) * kRadToDeg};
}

TEST(FusionTest, StaticTiltIsTheAccelerometersAndHeadingTheMagnetometers) {
  // a sensor at rest, rotated by q_ES: a_S = R_ES^T (0, 0, g), m_S = R_ES^T B_W
  const Eigen::Quaterniond q_ES = AxisAngle(0.7, Eigen::Vector3d(1, -2, 0.5));
  const Eigen::Vector3d a_S = q_ES.conjugate() * Eigen::Vector3d(0, 0, kG);
  const Eigen::Vector3d m_S = q_ES.conjugate() * kEarthField_W;
  OrientationFilter f(0.01);
  for (int k = 0; k < 1000; ++k) f.Update(Eigen::Vector3d::Zero(), a_S, m_S);
  EXPECT_LT(ErrorsOf(f.quat6d(), q_ES).incl_deg, 1e-6);
  const Errors e9 = ErrorsOf(f.quat9d(), q_ES);
  EXPECT_LT(e9.incl_deg, 1e-6);
  EXPECT_LT(std::abs(e9.heading_deg), 1e-6);
}

TEST(FusionTest, StrapdownIntegratesAConstantRateExactly) {
  // no accelerometer information beyond gravity along the rotation axis: 1 rad/s about earth z
  // for 1 s from the identity gives Rz(1 rad)
  FilterParams none;
  none.motion_bias_estimation = none.rest_bias_estimation = false;
  OrientationFilter g(0.001, none);
  for (int k = 0; k < 1000; ++k) g.Update(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, kG));
  EXPECT_LT(AngleBetween(g.quat6d(), Rz(1.0)), 1e-9);
}

TEST(FusionTest, RestEstimatesTheGyroBias) {
  const Eigen::Vector3d bias = Eigen::Vector3d(0.3, -0.5, 0.2) * kDegToRad;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sigma = 1.75e-4 * std::sqrt(100.0);  // MTw noise at 100 Hz
  OrientationFilter f(0.01);
  const Eigen::Vector3d a_S =
      AxisAngle(0.4, Eigen::Vector3d(1, 1, 0)).conjugate() * Eigen::Vector3d(0, 0, kG);
  for (int k = 0; k < 3000; ++k)
    f.Update(bias + sigma * Eigen::Vector3d(n(rng), n(rng), n(rng)), a_S);
  EXPECT_TRUE(f.rest());
  EXPECT_LT((f.bias_rad_s() - bias).norm() * kRadToDeg, 0.02)
      << "estimate " << f.bias_rad_s().transpose() * kRadToDeg << " deg/s";
}

// the seed's twelve trials (paper.yaml) with fusion on the simulated raw signals
std::vector<Simulation> PaperTrials(OrientationSource source) {
  std::vector<Simulation> out;
  for (MotionKind kind : {MotionKind::kPickAndPlace, MotionKind::kDrinking})
    for (MotionSpeed speed : {MotionSpeed::kSlow, MotionSpeed::kMedium, MotionSpeed::kFast})
      for (uint64_t seed = 1; seed <= 2; ++seed) {
        Scenario sc = DefaultScenario();
        sc.motion.kind = kind;
        sc.motion.speed = speed;
        sc.seed = seed;
        sc.sensors.orientation.source = source;
        out.push_back(Simulate(sc));
      }
  return out;
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

TEST(FusionTest, InclinationErrorOfThePapersMotionsIsBelowOneDegree) {
  // MTw-like gyro, accelerometer and magnetometer errors (default.yaml); the truth's emergent
  // inclination errors are the filter's against the error-free orientations
  constexpr double kMedianTolDeg = 1.0, kWorstTolDeg = 1.5;
  std::vector<double> rms;
  for (const Simulation& s : PaperTrials(OrientationSource::kFusion6d)) {
    ASSERT_EQ(s.truth.incl1_err_deg.size(), s.recording.size());
    rms.push_back(Rms(s.truth.incl1_err_deg));
    rms.push_back(Rms(s.truth.incl2_err_deg));
  }
  EXPECT_LT(Median(rms), kMedianTolDeg);
  EXPECT_LT(*std::max_element(rms.begin(), rms.end()), kWorstTolDeg);
}

TEST(FusionTest, SixDHeadingDriftIsTheResidualBiasIntegrated) {
  // the 6D heading changes only through the vertical component of the residual bias:
  // d heading / dt = e_z . R_ES (b_true - b_est(t)); integrate that along the trial and compare
  // with the heading error the filter shows
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 60;
  sc.sensors.gyro.bias_walk_rad_s2_sqrthz = 0;  // a constant bias, known exactly
  sc.sensors.orientation.source = OrientationSource::kFusion6d;
  const Simulation sim = Simulate(sc);
  const Recording& r = sim.recording;
  const double dt = 1.0 / sc.motion.rate_hz;
  OrientationFilter f(dt);
  double predicted = 0, first = 0, last = 0;
  for (size_t k = 0; k < r.size(); ++k) {
    f.Update(r.w_S1[k], r.acc_S1[k]);
    const Eigen::Vector3d residual = sim.truth.gyro_bias1_rad_s - f.bias_rad_s();
    if (k > 0) predicted += (sim.truth.q_ES1[k] * residual).z() * dt;
    const double h = ErrorsOf(f.quat6d(), sim.truth.q_ES1[k]).heading_deg * kDegToRad;
    if (k == 0) first = h;
    last = first + WrapPi(h - first);
  }
  const double drift = last - first;
  // the drift must be there to be compared, and agree within a fifth (tilt corrections about
  // changing horizontal axes turn the heading a little too)
  EXPECT_GT(std::abs(predicted) * kRadToDeg, 1.0);
  EXPECT_NEAR(drift * kRadToDeg, predicted * kRadToDeg, 0.2 * std::abs(predicted) * kRadToDeg + 0.5)
      << "drift " << drift * kRadToDeg << " deg, predicted " << predicted * kRadToDeg << " deg";
}

TEST(FusionTest, NineDHeadingConvergesInAHomogeneousField) {
  constexpr double kHeadingTolDeg = 2.0;
  std::vector<double> rms;
  for (const Simulation& s : PaperTrials(OrientationSource::kFusion9d)) {
    rms.push_back(Rms(s.truth.delta1_deg));
    rms.push_back(Rms(s.truth.delta2_deg));
  }
  EXPECT_LT(Median(rms), kHeadingTolDeg);
}

TEST(FusionTest, DisturbedSamplesAreRejectedAndTheHeadingDegradesGracefully) {
  // a sensor turning slowly about the vertical past a magnet: for 6 s of 40 the field is
  // disturbed by 30 uT along y. With rejection the heading error stays small; without it, the
  // heading follows the disturbed field
  auto run = [](bool reject) {
    FilterParams p;
    p.mag_disturbance_rejection = reject;
    OrientationFilter f(0.01, p);
    double worst = 0;
    for (int k = 0; k < 4000; ++k) {
      const double t = k * 0.01;
      const Eigen::Quaterniond q_ES =
          Rz(0.3 * std::sin(0.5 * t)) * AxisAngle(0.3, Eigen::Vector3d::UnitX());
      const Eigen::Vector3d w_S(
          0.3 * 0.5 * std::cos(0.5 * t) *
          (AxisAngle(0.3, Eigen::Vector3d::UnitX()).conjugate() * Eigen::Vector3d::UnitZ()));
      Eigen::Vector3d b_W = kEarthField_W;
      if (t > 20 && t < 26) b_W += Eigen::Vector3d(0, 30, 0);
      f.Update(w_S, q_ES.conjugate() * Eigen::Vector3d(0, 0, kG), q_ES.conjugate() * b_W);
      if (t > 5) worst = std::max(worst, std::abs(ErrorsOf(f.quat9d(), q_ES).heading_deg));
    }
    return worst;
  };
  const double with = run(true), without = run(false);
  EXPECT_LT(with, 1.0);
  EXPECT_GT(without, 5.0);
}

TEST(FusionTest, WarmStartFusesTheFirstSecondsAsWell) {
  // offline, the backward pass gives the first samples a settled inclination
  Scenario sc = DefaultScenario();
  sc.motion.speed = MotionSpeed::kFast;
  sc.sensors.orientation.source = OrientationSource::kFusion6d;
  const Simulation sim = Simulate(sc);
  const Recording& r = sim.recording;
  OrientationFilter causal(0.01);
  const std::vector<Eigen::Quaterniond> offline =
      fusion::FuseOffline(r.w_S2, r.acc_S2, nullptr, 0.01);
  std::vector<double> c, o;
  for (size_t k = 0; k < 200; ++k) {
    causal.Update(r.w_S2[k], r.acc_S2[k]);
    c.push_back(ErrorsOf(causal.quat6d(), sim.truth.q_ES2[k]).incl_deg);
    o.push_back(ErrorsOf(offline[k], sim.truth.q_ES2[k]).incl_deg);
  }
  EXPECT_LT(Rms(o), 1.0);
  EXPECT_LT(Rms(o), Rms(c));
}

TEST(FusionTest, TheInclinationLostInClippedRunsIsTakenBack) {
  // sensor 2's z clipped at 60 % of its peak in a minute of arbitrary motion: each run loses
  // rotation, which the forward pass carries out of the run; the backward pass after it and the
  // rates completed from the inclination either side take it back
  double shares = 0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = Random(60, 100, seed);
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    const Simulation sim = Simulate(sc);
    std::vector<Eigen::Vector3d> w = sim.recording.w_S2;
    double peak = 0;
    for (const Eigen::Vector3d& v : w) peak = std::max(peak, std::abs(v.z()));
    const std::vector<fusion::ClippedRun> runs = ClipGyroAxis(&w, 2, 0.6 * peak);
    ASSERT_GE(runs.size(), 3u) << seed;
    const std::vector<Eigen::Vector3d>& acc = sim.recording.acc_S2;
    const double dt = 1.0 / sc.motion.rate_hz;
    auto incl_rms = [&](const std::vector<Eigen::Quaterniond>& q) {
      std::vector<double> e;
      for (size_t k = 0; k < q.size(); ++k)
        e.push_back(ErrorsOf(q[k], sim.truth.q_ES2[k]).incl_deg);
      return Rms(e);
    };
    const double clean = incl_rms(fusion::FuseOffline(sim.recording.w_S2, acc, nullptr, dt));
    const double forward = incl_rms(fusion::FuseOffline(w, acc, nullptr, dt));
    const double both =
        incl_rms(fusion::FuseOffline(w, acc, nullptr, dt, {}, fusion::kWarmStartS, runs));
    // (the runs given in reverse order and twice over: the same answer)
    std::vector<fusion::ClippedRun> shuffled(runs.rbegin(), runs.rend());
    shuffled.insert(shuffled.end(), runs.begin(), runs.end());
    EXPECT_EQ(incl_rms(fusion::FuseOffline(w, acc, nullptr, dt, {}, fusion::kWarmStartS, shuffled)),
              both)
        << seed;
    // the runs given where the gyro did not clip: next to nothing to take back, and nothing added
    // (measured: 0.98 to 0.99 times the clean fusion's error)
    const double unclipped = incl_rms(
        fusion::FuseOffline(sim.recording.w_S2, acc, nullptr, dt, {}, fusion::kWarmStartS, runs));
    EXPECT_LT(unclipped, 1.05 * clean) << seed;
    // the share of the clipped runs' inclination error taken back (measured: 0.68 to 0.89 with
    // 14 to 19 runs a minute; 0.24 to 0.46 with the backward pass alone, whose passes have
    // recovered from the run behind them by the middle only to e^-1 of the accelerometer's 2 s
    // time constant)
    const double share = (forward - both) / (forward - clean);
    EXPECT_GT(share, 0.5) << seed;
    shares += share;
  }
  EXPECT_GT(shares / 3, 0.7);
}

}  // namespace
}  // namespace elbowcal
