#include "sim/simulator.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <complex>
#include <filesystem>
#include <fstream>

#include "common/rotation.h"
#include "sim/motion.h"
#include "test_paths.h"
#include "test_scenarios.h"

namespace elbowcal {
namespace {

// a scenario with every sensor error switched off
Scenario Noiseless() {
  Scenario s = DefaultScenario();
  s.sensors.gyro = {0, 0, 0};
  s.sensors.orientation.inclination_deg = 0;
  s.heading.preset = HeadingPreset::kNone;
  return s;
}

TEST(SimulatorTest, AGyrosRangeClipsItsReadingsInRuns) {
  // y: 0.5, 2, 3, 1, -2.5, -2, 0 rad/s against a range of 2: clipped at 1-2 and 4-5, the rest kept
  std::vector<Eigen::Vector3d> w;
  for (double y : {0.5, 2.0, 3.0, 1.0, -2.5, -2.0, 0.0}) w.emplace_back(5.0, y, -5.0);
  const std::vector<fusion::ClippedRun> runs = ClipGyroAxis(&w, 1, 2.0);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].first, 1u);
  EXPECT_EQ(runs[0].last, 2u);
  EXPECT_EQ(runs[1].first, 4u);
  EXPECT_EQ(runs[1].last, 5u);
  EXPECT_EQ(runs[1].axis, 1);
  const std::vector<double> y = {0.5, 2.0, 2.0, 1.0, -2.0, -2.0, 0.0};
  for (size_t k = 0; k < w.size(); ++k) {
    EXPECT_EQ(w[k].y(), y[k]) << k;
    EXPECT_EQ(w[k].x(), 5.0) << k;  // the other axes as they were
    EXPECT_EQ(w[k].z(), -5.0) << k;
  }
}

TEST(SimulatorTest, MujocoGyroIsBodyRateInSiteFrame) {
  // A hinge about axis n turning at 1 rad/s, seen from a site rotated by q_BS: the body's angular
  // velocity in body coordinates is n * 1 rad/s, so the gyro must read q_BS^-1 n (site
  // coordinates).
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  const Eigen::Quaterniond q_BS = AxisAngle(0.9, Eigen::Vector3d(1, 2, 3));
  const std::string xml =
      "<mujoco><worldbody><body><joint type='hinge' axis='" + std::to_string(n.x()) + " " +
      std::to_string(n.y()) + " " + std::to_string(n.z()) +
      "'/><geom size='0.1' mass='1'/><site name='s' quat='" + std::to_string(q_BS.w()) + " " +
      std::to_string(q_BS.x()) + " " + std::to_string(q_BS.y()) + " " + std::to_string(q_BS.z()) +
      "'/></body></worldbody><sensor><gyro site='s'/></sensor></mujoco>";
  const std::string path = TempPath("simulator_test_hinge.xml");
  std::ofstream(path) << xml;
  char err[500] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  ASSERT_NE(m, nullptr) << err;
  mjData* d = mj_makeData(m);
  d->qpos[0] = 0.7;
  d->qvel[0] = 1.0;
  mj_forward(m, d);
  // the model's parsed axis and quaternion (printed with 6 digits) are what the site really has
  const Eigen::Vector3d axis(m->jnt_axis[0], m->jnt_axis[1], m->jnt_axis[2]);
  const Eigen::Quaterniond q(m->site_quat[0], m->site_quat[1], m->site_quat[2], m->site_quat[3]);
  const Eigen::Vector3d expected = q.conjugate() * axis;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(d->sensordata[i], expected[i], 1e-9);
  mj_deleteData(d);
  mj_deleteModel(m);
}

TEST(SimulatorTest, GyroReadingsEqualAnalyticHingeRates) {
  // q_B1B2 = Rz(fe) Rx(beta) Ry(ps) gives the angular velocity of B2 relative to B1, in B2:
  //   w_rel_B2 = fe' Ry(-ps) Rx(-beta) z + ps' y,
  // and in S2 coordinates w_S2 - R_S2S1 w_S1 = q_B2S2^-1 w_rel_B2.
  Scenario sc = Noiseless();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 5;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  const double beta = t.carrying_angle_deg * kDegToRad;
  for (size_t k = 0; k < t.t_s.size(); ++k) {
    const Eigen::Quaterniond q_S2S1 = t.q_ES2[k].conjugate() * t.q_ES1[k];
    const Eigen::Vector3d measured = t.w_S2[k] - q_S2S1 * t.w_S1[k];
    const Eigen::Vector3d w_rel_B2 =
        t.fe_rate_rad_s[k] *
            (AxisAngle(-t.ps_deg[k] * kDegToRad, Eigen::Vector3d::UnitY()) *
             AxisAngle(-beta, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ()) +
        t.ps_rate_rad_s[k] * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d expected = t.q_B2S2.conjugate() * w_rel_B2;
    ASSERT_LT((measured - expected).norm(), 1e-9) << "sample " << k;
  }
}

TEST(SimulatorTest, IntegratedGyroReproducesOrientation) {
  // second-order integration q_{k+1} = q_k Exp((w_k + w_{k+1}) dt / 4 ...) of the error-free gyro;
  // at 1 kHz the local error is O(dt^3 |w'|^2) and the drift over 5 s stays far below 0.01 deg
  Scenario sc = Noiseless();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 5;
  sc.motion.rate_hz = 1000;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  Eigen::Quaterniond q1 = t.q_ES1[0], q2 = t.q_ES2[0];
  double worst = 0;
  for (size_t k = 0; k + 1 < t.t_s.size(); ++k) {
    const double dt = t.t_s[k + 1] - t.t_s[k];
    auto step = [dt](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      const Eigen::Vector3d w = 0.5 * (a + b) + dt / 12.0 * a.cross(b);  // with the coning term
      return AxisAngle(w.norm() * dt, w);
    };
    q1 = (q1 * step(t.w_S1[k], t.w_S1[k + 1])).normalized();
    q2 = (q2 * step(t.w_S2[k], t.w_S2[k + 1])).normalized();
    worst = std::max({worst, AngleBetween(q1, t.q_ES1[k + 1]), AngleBetween(q2, t.q_ES2[k + 1])});
  }
  EXPECT_LT(worst * kRadToDeg, 0.01);
}

TEST(SimulatorTest, HeadingErrorsAreExactAndLeaveInclinationUntouched) {
  Scenario sc = Noiseless();
  sc.heading.s1 = {
      .kind = HeadingKind::kSinusoid, .offset_deg = 5, .amplitude_deg = 80, .period_s = 20};
  sc.heading.s2 = {.kind = HeadingKind::kRamp, .offset_deg = -10, .rate_deg_s = 6};
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  const Recording& r = sim.recording;
  for (size_t k = 0; k < r.size(); ++k) {
    const double d1 = 5 + 80 * std::sin(2 * kPi * t.t_s[k] / 20), d2 = -10 + 6 * t.t_s[k];
    ASSERT_NEAR(t.delta1_deg[k], d1, 1e-9);
    ASSERT_NEAR(t.delta2_deg[k], d2, 1e-9);
    ASSERT_NEAR(t.delta_deg[k], d1 - d2, 1e-9);
    ASSERT_LT(AngleBetween(r.q_E1S1[k], Rz(d1 * kDegToRad) * t.q_ES1[k]), 1e-9);
    ASSERT_LT(AngleBetween(r.q_E2S2[k], Rz(d2 * kDegToRad) * t.q_ES2[k]), 1e-9);
    // inclination: the vertical in sensor coordinates is unchanged
    const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
    ASSERT_LT((r.q_E1S1[k].conjugate() * ez - t.q_ES1[k].conjugate() * ez).norm(), 1e-12);
    ASSERT_LT((r.q_E2S2[k].conjugate() * ez - t.q_ES2[k].conjugate() * ez).norm(), 1e-12);
    // the seed's convention: Rz(delta) q_E2S2 is sensor 2 in sensor 1's earth frame
    ASSERT_LT(
        AngleBetween(Rz(t.delta_deg[k] * kDegToRad) * r.q_E2S2[k], Rz(d1 * kDegToRad) * t.q_ES2[k]),
        1e-9);
  }
}

TEST(SimulatorTest, AxesInWorldKeepNinetyMinusCarryingAngle) {
  for (double carrying : {0.0, 12.0, -8.0}) {
    Scenario sc = DefaultScenario();  // with all sensor errors: the truth is error-free
    sc.model.carrying_angle_deg = carrying;
    sc.motion.kind = MotionKind::kRandom;
    const Simulation sim = Simulate(sc);
    const Truth& t = sim.truth;
    for (size_t k = 0; k < t.t_s.size(); ++k) {
      const double angle = AngleBetweenAxes(t.q_ES1[k] * t.j1_S1, t.q_ES2[k] * t.j2_S2, false);
      ASSERT_NEAR(angle * kRadToDeg, 90 - carrying, 1e-9) << "sample " << k;
    }
  }
}

void ExpectSameRecording(const Recording& a, const Recording& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a.t_s[k], b.t_s[k]);
    ASSERT_EQ(a.w_S1[k], b.w_S1[k]);
    ASSERT_EQ(a.w_S2[k], b.w_S2[k]);
    ASSERT_EQ(a.q_E1S1[k].coeffs(), b.q_E1S1[k].coeffs());
    ASSERT_EQ(a.q_E2S2[k].coeffs(), b.q_E2S2[k].coeffs());
  }
}

TEST(SimulatorTest, SeedsAreRepeatableAndIndependent) {
  const Scenario sc = DefaultScenario();
  const Simulation a = Simulate(sc), b = Simulate(sc);
  ExpectSameRecording(a.recording, b.recording);

  Scenario other = sc;
  other.seed = 2;
  const Simulation c = Simulate(other);
  EXPECT_NE(a.recording.w_S1[10], c.recording.w_S1[10]);
  EXPECT_NE(a.truth.j1_S1, c.truth.j1_S1);

  // a new noise seed: same motion, mounting and disturbance, different measurements
  Scenario noise = sc;
  noise.seeds.noise = 99;
  const Simulation e = Simulate(noise);
  EXPECT_EQ(a.truth.fe_deg, e.truth.fe_deg);
  EXPECT_EQ(a.truth.ps_deg, e.truth.ps_deg);
  EXPECT_EQ(a.truth.j1_S1, e.truth.j1_S1);
  EXPECT_EQ(a.truth.delta_deg, e.truth.delta_deg);
  for (size_t k = 0; k < a.truth.t_s.size(); ++k) ASSERT_EQ(a.truth.w_S1[k], e.truth.w_S1[k]);
  EXPECT_NE(a.recording.w_S1[10], e.recording.w_S1[10]);
}

// occluded markers: the reference angles NaN over the first second and over random 0.5 s spans,
// as many as the truth counts; the other samples' reference is as without occlusions
TEST(SimulatorTest, ReferenceOcclusionsLeaveNaN) {
  Scenario sc = DefaultScenario();
  const Simulation clean = Simulate(sc);
  sc.reference.occlusions_per_s = 0.2;
  sc.reference.occlusion_s = 0.5;
  sc.reference.occluded_start_s = 1.0;
  const Simulation sim = Simulate(sc);
  const Recording& r = sim.recording;
  ASSERT_TRUE(r.has_reference);
  EXPECT_EQ(r.ReferenceMissing(), sim.truth.reference_missing);
  EXPECT_GT(sim.truth.reference_missing, 100u);  // the first second and more
  for (size_t k = 0; k < r.size(); ++k) {
    if (r.t_s[k] - r.t_s[0] < 1.0) {
      EXPECT_FALSE(r.HasReferenceAt(k)) << k;
    }
    if (r.HasReferenceAt(k)) {
      EXPECT_EQ(r.ref_fe_deg[k], clean.recording.ref_fe_deg[k]) << k;
    }
  }
  EXPECT_EQ(clean.truth.reference_missing, 0u);
}

TEST(SimulatorTest, GyroWhiteNoiseScalesWithSampleRate) {
  // std of white noise = density * sqrt(rate): compare two rates
  for (double rate : {100.0, 400.0}) {
    Scenario sc = Noiseless();
    sc.sensors.gyro.noise_density_rad_s_sqrthz = 1e-3;
    sc.motion.rate_hz = rate;
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    double sum2 = 0;
    size_t n = 0;
    for (size_t k = 0; k < sim.recording.size(); ++k) {
      sum2 += (sim.recording.w_S1[k] - sim.truth.w_S1[k]).squaredNorm();
      n += 3;
    }
    const double expected = 1e-3 * std::sqrt(rate);
    // 3 n samples of a chi-square: relative std of the std is 1/sqrt(2 * 3n) < 1%
    EXPECT_NEAR(std::sqrt(sum2 / n), expected, 0.05 * expected) << rate;
  }
}

TEST(SimulatorTest, AccelerometerAtRestReadsGravityUp) {
  Scenario sc = Noiseless();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.amplitude_deg = 0;  // still
  const Simulation sim = Simulate(sc);
  const Eigen::Vector3d up = sim.truth.q_ES1[0].conjugate() * Eigen::Vector3d(0, 0, 9.81);
  EXPECT_LT((sim.truth.acc_S1[0] - up).norm(), 1e-9);
}

TEST(SimulatorTest, ReplayDrivesTheModelThroughTheFile) {
  const std::string path = TempPath("simulator_test_replay.csv");
  {
    std::ofstream f(path);
    f.precision(17);
    f << "t,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,fe_deg,ps_deg\n";
    for (int i = 0; i <= 50; ++i) {
      const double t = 0.1 * i;
      f << t << "," << 20 + 10 * std::sin(t) << ",15,0," << 70 + 50 * std::sin(1.3 * t) << ","
        << 60 * std::cos(0.7 * t) << "\n";
    }
  }
  Scenario sc = Noiseless();
  sc.motion.kind = MotionKind::kReplay;
  sc.motion.file = path;
  const Simulation sim = Simulate(sc);
  EXPECT_NEAR(sim.recording.duration_s(), 5.0, 1e-9);
  // the spline passes through the knots: every 10th sample (100 Hz) is a row of the file
  for (int i = 0; i <= 50; ++i) {
    const double t = 0.1 * i;
    EXPECT_NEAR(sim.truth.fe_deg[10 * i], 70 + 50 * std::sin(1.3 * t), 1e-9);
    EXPECT_NEAR(sim.truth.ps_deg[10 * i], 60 * std::cos(0.7 * t), 1e-9);
  }

  // and a file that leaves the anatomical range is refused, naming line and column
  std::ofstream(path)
      << "t,shoulder_flexion_deg,shoulder_abduction_deg,shoulder_rotation_deg,fe_deg,ps_deg\n"
      << "0,0,0,0,10,0\n0.1,0,0,0,170,0\n0.2,0,0,0,10,0\n0.3,0,0,0,10,0\n";
  try {
    Simulate(sc);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), "fe_deg");
  }
}

// a pad under sensor 1 as scenarios/soft_pad.yaml's (the real foam pads fitted)
Scenario PaddedSensor1(double rate_hz, double duration_s, double natural_hz) {
  Scenario sc = Noiseless();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = duration_s;
  sc.motion.rate_hz = rate_hz;
  sc.mounting.s1.pad = {.natural_hz = natural_hz,
                        .damping_ratio = 0.1,
                        .inertial = {2, 0.3, 0.2},
                        .tilt_per_m_s2 = {-34, -6, 0},
                        .drive_rad_s2_sqrthz = 4};
  return sc;
}

// The soft pad turns its sensor on the segment at the pad's resonance and leaves the rest as the
// rigid twin has it: the motion, the truth's axes, the other sensor; its rate is the derivative
// of its orientation (the turn's rate J_r(theta) theta' included).
TEST(SimulatorTest, SoftPadRingsAtItsResonanceAndKeepsTheMotion) {
  const Simulation pad = Simulate(PaddedSensor1(100, 30, 11));
  const Simulation rigid = Simulate(PaddedSensor1(100, 30, 0));
  const Truth &p = pad.truth, &r = rigid.truth;
  ASSERT_EQ(p.t_s.size(), r.t_s.size());
  EXPECT_EQ(p.fe_deg, r.fe_deg);
  EXPECT_EQ(p.j1_S1, r.j1_S1);
  EXPECT_EQ(pad.recording.w_S2, rigid.recording.w_S2);
  // the wobble's rate: its power's peak over 1 to 20 Hz, and its size
  const size_t n = p.t_s.size();
  double best_power = 0, peak_hz = 0, sum2 = 0, max_turn = 0;
  for (size_t k = 0; k < n; ++k) {
    sum2 += (p.w_S1[k] - r.w_S1[k]).squaredNorm();
    max_turn = std::max(max_turn, AngleBetween(p.q_ES1[k], r.q_ES1[k]));
  }
  for (double f = 1.0; f <= 20.0; f += 0.25) {
    double power = 0;
    for (int axis = 0; axis < 3; ++axis) {
      std::complex<double> s = 0;
      for (size_t k = 0; k < n; ++k)
        s += (p.w_S1[k][axis] - r.w_S1[k][axis]) * std::polar(1.0, -2 * kPi * f * p.t_s[k]);
      power += std::norm(s);
    }
    if (power > best_power) best_power = power, peak_hz = f;
  }
  EXPECT_NEAR(peak_hz, 11.0, 1.5);
  EXPECT_GT(std::sqrt(sum2 / n), 0.3);  // rad/s: the real pads' 0.8 to 1.1
  EXPECT_LT(max_turn * kRadToDeg, 10.0);
  EXPECT_GT(max_turn * kRadToDeg, 0.5);

  // the padded sensor's rate integrates to its orientation (as the rigid one's does)
  const Truth t = Simulate(PaddedSensor1(1000, 5, 11)).truth;
  Eigen::Quaterniond q = t.q_ES1[0];
  double worst = 0;
  for (size_t k = 0; k + 1 < t.t_s.size(); ++k) {
    const double dt = t.t_s[k + 1] - t.t_s[k];
    const Eigen::Vector3d w =
        0.5 * (t.w_S1[k] + t.w_S1[k + 1]) + dt / 12.0 * t.w_S1[k].cross(t.w_S1[k + 1]);
    q = (q * AxisAngle(w.norm() * dt, w)).normalized();
    worst = std::max(worst, AngleBetween(q, t.q_ES1[k + 1]));
  }
  EXPECT_LT(worst * kRadToDeg, 0.05);
}

// the soft-tissue simulation is consistent: its gyro integrates to its orientations
TEST(SoftTissueTest, GyroIntegratesToTheWobblingOrientation) {
  Scenario sc = Random(5, 1000, 1);
  sc.mounting.s2.soft_tissue_deg = 8;
  sc.mounting.s2.loose_deg = 2;
  const Simulation sim = Simulate(sc);
  const Truth& t = sim.truth;
  Eigen::Quaterniond q = t.q_ES2.front();
  for (size_t k = 0; k + 1 < t.t_s.size(); ++k) {
    const Eigen::Vector3d w = 0.5 * (t.w_S2[k] + t.w_S2[k + 1]);
    const double dt = t.t_s[k + 1] - t.t_s[k];
    q = (q * AxisAngle(w.norm() * dt, w)).normalized();
  }
  EXPECT_LT(AngleBetween(q, t.q_ES2.back()) * kRadToDeg, 0.05);
  // and it does wobble: the sensor's orientation differs from the rigid mount's
  Scenario rigid = sc;
  rigid.mounting.s2.soft_tissue_deg = rigid.mounting.s2.loose_deg = 0;
  const Simulation r = Simulate(rigid);
  double worst = 0;
  for (size_t k = 0; k < t.t_s.size(); ++k)
    worst = std::max(worst, AngleBetween(t.q_ES2[k], r.truth.q_ES2[k]) * kRadToDeg);
  EXPECT_GT(worst, 2.0);
}

}  // namespace
}  // namespace elbowcal
