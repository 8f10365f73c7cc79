// The orientation filter of fusion/ against hand-derived cases and the simulator's truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "common/rotation.h"
#include "common/stats.h"
#include "fusion/orientation_filter.h"
#include "fusion/recording_fusion.h"
#include "sim/magnetic.h"
#include "sim/simulator.h"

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

TEST(FusionParamsTest, DefaultIsValidAndBadValuesAreNamed) {
  EXPECT_NO_THROW(FilterParams{}.Validate());
  FilterParams p;
  p.tau_acc_s = 0;
  try {
    p.Validate();
    FAIL() << "tau_acc_s = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tau_acc_s"), std::string::npos) << e.what();
  }
  p = FilterParams{};
  p.mag_rejection_factor = 0.5;
  try {
    p.Validate();
    FAIL() << "mag_rejection_factor = 0.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mag_rejection_factor"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OrientationFilter(0.0), std::invalid_argument);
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
std::vector<Simulation> PaperTrials(const std::string& source) {
  std::vector<Simulation> out;
  for (const char* kind : {"pick_and_place", "drinking"})
    for (const char* speed : {"slow", "medium", "fast"})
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
  for (const Simulation& s : PaperTrials("fusion6d")) {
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
  sc.motion.kind = "random";
  sc.motion.duration_s = 60;
  sc.sensors.gyro.bias_walk_rad_s2_sqrthz = 0;  // a constant bias, known exactly
  sc.sensors.orientation.source = "fusion6d";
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
  for (const Simulation& s : PaperTrials("fusion9d")) {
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
  sc.motion.speed = "fast";
  sc.sensors.orientation.source = "fusion6d";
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

TEST(MagneticFieldTest, DipoleFieldIsTheTextbooks) {
  // on the axis of a dipole m = 1 A m^2 along z, 0.5 m away: B = 0.1 * 2 m / r^3 = 1.6 uT along z;
  // in its equatorial plane: -0.1 m / r^3 = -0.8 uT
  MagneticParams p;
  MagneticDisturbance d;
  d.kind = "dipole";
  d.center_m = {0, 0, 1};
  d.moment_am2 = {0, 0, 1};
  p.disturbances.push_back(d);
  const MagneticField f(p);
  EXPECT_NEAR(f.DisturbanceAt({0, 0, 1.5}).z(), 1.6, 1e-12);
  EXPECT_NEAR(f.DisturbanceAt({0.5, 0, 1}).z(), -0.8, 1e-12);
  EXPECT_NEAR(f.earth_W().norm(), p.earth_ut, 1e-12);
  EXPECT_NEAR(std::asin(-f.earth_W().z() / f.earth_W().norm()) * kRadToDeg, p.dip_deg, 1e-9);
}

TEST(MagneticFieldTest, TheSimulatedMagnetometerSeesTheRoomsFieldAtTheSensor) {
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  sc.mounting.s1.soft_tissue_deg = sc.mounting.s2.soft_tissue_deg = 0;
  const Simulation sim = Simulate(sc);
  const MagneticField field(sc.magnetic);
  for (size_t k = 0; k < sim.truth.t_s.size(); k += 97) {
    const Eigen::Vector3d expected = sim.truth.q_ES2[k].conjugate() *
                                     (field.earth_W() + field.DisturbanceAt(sim.truth.p_WS2[k]));
    EXPECT_LT((sim.truth.mag_S2[k] - expected).norm(), 1e-9) << "sample " << k;
  }
  EXPECT_EQ(sim.truth.orientation_source, "fusion9d");
  EXPECT_TRUE(sim.recording.has_acc() && sim.recording.has_mag());
}

TEST(MagneticFieldTest, TheLabsDisturbanceGrowsTowardsTheTableAndFloor) {
  // the heading error of a level sensor: a few degrees a metre above the floor, tens of degrees
  // close to the floor and to the table top
  const Scenario sc =
      LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  const MagneticField f(sc.magnetic);
  auto heading_error_deg = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d b = f.earth_W() + f.DisturbanceAt(p);
    return std::abs(std::atan2(b.y(), b.x()) - std::atan2(f.earth_W().y(), f.earth_W().x())) *
           kRadToDeg;
  };
  double far = 0, near_floor = 0;
  // away from the table (x 0.1 to 0.9, y -0.7 to 0.5) and the cabinet
  for (double x : {-0.6, -0.3}) {
    for (double y : {0.3, 0.6}) {
      far = std::max(far, heading_error_deg({x, y, 1.0}));
      near_floor = std::max(near_floor, heading_error_deg({x, y, 0.05}));
    }
  }
  double near_table = 0;
  for (double x : {0.3, 0.5, 0.7})
    near_table = std::max(near_table, heading_error_deg({x, 0.0, 0.85}));
  EXPECT_GT(near_table, 10.0);
  EXPECT_LT(far, 8.0);
  EXPECT_GT(far, 0.3);
  EXPECT_GT(near_floor, 10.0);
}

TEST(RecordingFusionTest, CalibrateFusesRawSignalsWhenTheFileHasNoQuaternions) {
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  Simulation sim = Simulate(sc);
  Recording raw = sim.recording;
  raw.q_E1S1.clear();
  raw.q_E2S2.clear();
  EXPECT_EQ(fusion::DefaultSource(raw), fusion::Source::k6D);
  EXPECT_THROW(fusion::RequireColumns(raw, fusion::Source::kFile, "x.csv"), InputError);
  Recording nine = raw;
  fusion::FuseOrientations(nine, fusion::Source::k9D, "x.csv");
  // what the simulator wrote is the same filter on the same signals (the sample time, from the
  // time stamps here, differs in its last bits, and the filter's timers with it)
  for (size_t k = 0; k < nine.size(); k += 50)
    EXPECT_LT(AngleBetween(nine.q_E1S1[k], sim.recording.q_E1S1[k]), 1e-4);
  Recording no_mag = raw;
  no_mag.mag_S1.clear();
  no_mag.mag_S2.clear();
  EXPECT_THROW(fusion::RequireColumns(no_mag, fusion::Source::k9D, "x.csv"), InputError);
  EXPECT_THROW(fusion::SourceFromName("9D"), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
