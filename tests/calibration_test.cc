// The seed's calibration, heading tracking and joint angles against the simulator's truth, and on
// recordings made without MuJoCo, so that nothing relies on this project's simulator alone.
#include "estimator/calibration.h"

#include <gtest/gtest.h>

#include <random>

#include "common/rotation.h"
#include "estimator/heading_smoother.h"
#include "estimator/internal/axis_refinement.h"
#include "estimator/internal/kernels.h"
#include "estimator/pipeline.h"
#include "runner/metrics.h"
#include "sim/simulator.h"
#include "tests/test_trial.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// the targets on the default scenario (noise, 80 deg heading ramp)
constexpr double kAxisTolDeg = 1.0;
constexpr double kDeltaRmsTolDeg = 1.0;
constexpr double kAngleRmsTolDeg = 1.5;
constexpr double kCarryingTolDeg = 1.0;
// a start strategy that found the wrong basin is off by tens of degrees; the right basin lands
// within the noise-induced error of a couple of degrees
constexpr double kRightBasinTolDeg = 3.0;

TEST(CalibrationTest, DefaultScenarioMeetsTargets) {
  const PipelineTrial t = RunPipelineTrial(DefaultScenario(), SeedMethod());
  const TrialMetrics& m = t.metrics;
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_LE(m.axis1_err_deg, kAxisTolDeg);
  EXPECT_LE(m.axis2_err_deg, kAxisTolDeg);
  EXPECT_LE(m.delta_rms_deg, kDeltaRmsTolDeg);
  EXPECT_LE(m.fe_rms_deg, kAngleRmsTolDeg);
  EXPECT_LE(m.ps_rms_deg, kAngleRmsTolDeg);
  EXPECT_LE(std::abs(m.carrying_err_deg), kCarryingTolDeg);
  EXPECT_LE(std::abs(t.result.calibration.carrying_angle_deg - 12.0), kCarryingTolDeg);
  // the heading model of the whole window: 80 deg over 12 s
  EXPECT_NEAR(t.result.calibration.a_rad_s * kRadToDeg, -80.0 / 12.0, 0.3);
  // signs resolved from the reference angles: the axes point as the truth's do
  EXPECT_GT(t.result.calibration.j1_S1.dot(t.sim.truth.j1_S1), 0.99);
  EXPECT_GT(t.result.calibration.j2_S2.dot(t.sim.truth.j2_S2), 0.99);
}

TEST(CalibrationTest, DefaultScenarioWithAutomaticHeadingModel) {
  // the default pipeline may pick a richer heading model here (the evidence cannot tell sensor
  // errors from heading changes); angles and axes keep the targets, delta stays within 1.5 deg
  const PipelineTrial t = RunPipelineTrial(DefaultScenario());
  const TrialMetrics& m = t.metrics;
  ASSERT_TRUE(t.result.calibration.usable());
  EXPECT_LE(m.axis1_err_deg, kAxisTolDeg);
  EXPECT_LE(m.axis2_err_deg, kAxisTolDeg);
  EXPECT_LE(m.delta_rms_deg, 1.5);
  EXPECT_LE(m.fe_rms_deg, kAngleRmsTolDeg);
  EXPECT_LE(m.ps_rms_deg, kAngleRmsTolDeg);
  EXPECT_LE(std::abs(m.carrying_err_deg), kCarryingTolDeg);
}

TEST(CalibrationTest, TargetsHoldOnAverageOverSeedsAndTasks) {
  double axis = 0, fe = 0, ps = 0;
  int n = 0;
  for (MotionKind kind : {MotionKind::kPickAndPlace, MotionKind::kDrinking}) {
    for (uint64_t seed = 2; seed <= 6; ++seed) {
      Scenario sc = DefaultScenario();
      sc.motion.kind = kind;
      sc.seed = seed;
      const PipelineTrial t = RunPipelineTrial(sc, SeedMethod());
      ASSERT_TRUE(t.result.calibration.usable()) << MotionKindName(kind) << " " << seed;
      axis += std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg);
      fe += t.metrics.fe_rms_deg;
      ps += t.metrics.ps_rms_deg;
      ++n;
    }
  }
  EXPECT_LE(axis / n, kAxisTolDeg);
  EXPECT_LE(fe / n, kAngleRmsTolDeg);
  EXPECT_LE(ps / n, kAngleRmsTolDeg);
}

TEST(CalibrationTest, StartDoesNotMatterOverRandomMountings) {
  // the README's figure is measured over 1000 mountings; this runs a sample of it
  int right = 0;
  const int n = 60;
  for (int seed = 100; seed < 100 + n; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = static_cast<uint64_t>(seed);
    sc.motion.kind = seed % 2 ? MotionKind::kPickAndPlace : MotionKind::kDrinking;
    const PipelineTrial t = RunPipelineTrial(sc);
    if (t.metrics.axis1_err_deg < kRightBasinTolDeg && t.metrics.axis2_err_deg < kRightBasinTolDeg)
      ++right;
    else
      ADD_FAILURE() << "seed " << seed << ": axis errors " << t.metrics.axis1_err_deg << ", "
                    << t.metrics.axis2_err_deg;
  }
  EXPECT_EQ(right, n);
}

TEST(CalibrationTest, CostNeverIncreasesAndGaussNewtonConvergesFromAFarStart) {
  const Simulation sim = Simulate(DefaultScenario());
  const ConstraintData d = PrepareConstraintData(sim.recording);
  LinearHeadingParams far;
  far.j1 = SphericalAxis::FromVector(sim.truth.j1_S1 + Eigen::Vector3d(0.3, -0.2, 0.1));
  far.j2 = SphericalAxis::FromVector(sim.truth.j2_S2 + Eigen::Vector3d(-0.2, 0.2, 0.3));
  far.b_rad = -0.5;
  const double start_cost = EvaluateNormalEquations(d, far, nullptr, nullptr);
  const LocalSolution s = SolveGaussNewton(d, far, CalibrationParams{});
  EXPECT_LT(s.cost, start_cost);
  EXPECT_TRUE(s.converged);
  EXPECT_LT(AngleBetweenAxes(s.params.j1.Vector(), sim.truth.j1_S1, true) * kRadToDeg, kAxisTolDeg);
}

class DegenerateMotionTest : public ::testing::TestWithParam<const char*> {};

TEST_P(DegenerateMotionTest, IsFlaggedNotIdentifiable) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKindFromName(GetParam());
  const Simulation sim = Simulate(sc);
  const CalibrationResult r = Calibrate(sim.recording);
  EXPECT_FALSE(r.identifiable) << "axes " << r.j1_S1.transpose() << " / " << r.j2_S2.transpose();
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.refusal, Refusal::kNone);
  EXPECT_FALSE(Why(r).empty());
}

INSTANTIATE_TEST_SUITE_P(Motions,
                         DegenerateMotionTest,
                         ::testing::Values("fe_only", "ps_only", "shoulder_only"));

TEST(CalibrationTest, TooShortIsFlagged) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 1.5;
  const CalibrationResult r = Calibrate(Simulate(sc).recording);
  EXPECT_FALSE(r.identifiable);
  EXPECT_NE(Why(r).find("too short"), std::string::npos) << Why(r);
}

// A recording made without MuJoCo: analytic segment orientations, rates by exact differentiation
// of a smooth motion (high-rate finite differences), resampled at the given rate, with its own
// noise. Same conventions, different generator, motion, rate and noise.
Recording AnalyticRecording(double rate_hz,
                            double duration_s,
                            const Eigen::Quaterniond& q_B1S1,
                            const Eigen::Quaterniond& q_B2S2,
                            double carrying_rad,
                            double delta_rate,
                            uint64_t seed,
                            std::vector<double>* delta_out) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  auto pose = [&](double t, Eigen::Quaterniond* q1, Eigen::Quaterniond* q2) {
    const Eigen::Quaterniond q_EB1 =
        AxisAngle(0.4 * std::sin(0.7 * t), Eigen::Vector3d(1, 0.2, 0)) *
        AxisAngle(0.5 * std::sin(0.31 * t) + 0.2 * t, Eigen::Vector3d::UnitZ());
    const double fe = 1.3 + 0.9 * std::sin(1.1 * t) * std::cos(0.23 * t);
    const double ps = 0.9 * std::sin(0.8 * t + 1.0);
    *q1 = q_EB1 * q_B1S1;
    *q2 = Rz(-delta_rate * t) * q_EB1 * QuaternionFromEulerZXY({fe, carrying_rad, ps}) * q_B2S2;
  };
  Recording rec;
  const double h = 1e-5;
  for (int k = 0; k < static_cast<int>(duration_s * rate_hz); ++k) {
    const double t = k / rate_hz;
    Eigen::Quaterniond q1, q2, a1, a2, b1, b2;
    pose(t, &q1, &q2);
    pose(t - h, &a1, &a2);
    pose(t + h, &b1, &b2);
    auto rate = [h](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
      const Eigen::AngleAxisd aa(a.conjugate() * b);
      return Eigen::Vector3d(aa.axis() * aa.angle() / (2 * h));
    };
    const Eigen::Vector3d n1(g(rng), g(rng), g(rng)), n2(g(rng), g(rng), g(rng));
    rec.t_s.push_back(t);
    rec.w_S1.push_back(rate(a1, b1) + 0.005 * n1);
    rec.w_S2.push_back(rate(a2, b2) + 0.005 * n2);
    rec.q_E1S1.push_back(q1);
    rec.q_E2S2.push_back(q2);
    delta_out->push_back(delta_rate * t);
  }
  return rec;
}

TEST(CalibrationTest, WorksOnRecordingsFromAnotherGenerator) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0, 1);
  for (double rate : {50.0, 400.0}) {
    const Eigen::Quaterniond q_B1S1 =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
    const Eigen::Quaterniond q_B2S2 =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
    std::vector<double> delta;
    const Recording rec = AnalyticRecording(rate, 15.0, q_B1S1, q_B2S2, 0.15, 0.05, 3, &delta);
    const CalibrationResult r = Calibrate(rec);
    ASSERT_TRUE(r.usable()) << rate << ": " << Why(r);
    EXPECT_LT(
        AngleBetweenAxes(r.j1_S1, q_B1S1.conjugate() * Eigen::Vector3d::UnitZ(), true) * kRadToDeg,
        kAxisTolDeg)
        << rate;
    EXPECT_LT(
        AngleBetweenAxes(r.j2_S2, q_B2S2.conjugate() * Eigen::Vector3d::UnitY(), true) * kRadToDeg,
        kAxisTolDeg)
        << rate;
    EXPECT_NEAR(r.a_rad_s, 0.05, 2e-3) << rate;
    EXPECT_NEAR(std::abs(r.carrying_angle_deg), 0.15 * kRadToDeg, kAxisTolDeg) << rate;
  }
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

TEST(CalibrationParamsTest, DefaultIsValidAndEachBadValueIsNamed) {
  EXPECT_NO_THROW(CalibrationParams{}.Validate());
  auto message = [](auto change) {
    CalibrationParams p;
    change(p);
    try {
      p.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // scan_fresh_every = 0 was a modulo by zero
  EXPECT_NE(message([](CalibrationParams& p) { p.scan_fresh_every = 0; }).find("scan_fresh_every"),
            std::string::npos);
  EXPECT_NE(message([](CalibrationParams& p) { p.loss_scale_rad_s = 0; }).find("loss_scale_rad_s"),
            std::string::npos);
  EXPECT_NE(message([](CalibrationParams& p) { p.max_abs_carrying_deg = -1; }).find("carrying"),
            std::string::npos);
  // and Calibrate calls it where the options enter
  CalibrationParams bad;
  bad.max_starts = 0;
  EXPECT_THROW(Calibrate(Simulate(DefaultScenario()).recording, bad), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

Scenario LooseMount(double loose_deg, int seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 30;
  sc.motion.rate_hz = 40;
  sc.mounting.s2.loose_deg = loose_deg;
  sc.mounting.s2.loose_bandwidth_hz = 1;
  return sc;
}

// the linearized jackknife against the real one: each tenth of the recording left out and the
// axes refitted (Gauss-Newton to convergence, delta(t) fixed); on a 2 deg loose mount, where the
// spread is a degree or two, the two standard errors agree within 20%
TEST(AxisSpreadTest, LinearizedJackknifeMatchesRefitting) {
  const PipelineTrial t = RunPipelineTrial(LooseMount(2, 1));
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  const ConstraintData d = PrepareConstraintData(t.result.screening.recording);
  Eigen::Vector3d j1 = t.result.calibration.j1_S1, j2 = t.result.calibration.j2_S2;
  const std::vector<double>& delta = t.result.heading.delta_rad;
  internal::RefineAxes(
      d, delta, 50, &j1, &j2, nullptr);  // the least-squares axes for this delta(t)
  const AxisSpread linear =
      AxisSpreadOf(d, j1, j2, delta, t.result.angles.fe_deg, t.result.angles.ps_deg);
  const int K = 10;
  const size_t n = d.size();
  std::vector<Eigen::Vector3d> d1, d2;
  Eigen::Vector3d m1 = Eigen::Vector3d::Zero(), m2 = Eigen::Vector3d::Zero();
  for (int c = 0; c < K; ++c) {
    ConstraintData rest;
    std::vector<double> rest_delta;
    for (size_t k = 0; k < n; ++k) {
      if (static_cast<int>(k * K / n) == c) continue;
      rest.t_rel_s.push_back(d.t_rel_s[k]);
      rest.R_E1S1.push_back(d.R_E1S1[k]);
      rest.R_E2S2.push_back(d.R_E2S2[k]);
      rest.w_S1_E1.push_back(d.w_S1_E1[k]);
      rest.w_S2_E2.push_back(d.w_S2_E2[k]);
      rest_delta.push_back(delta[k]);
    }
    Eigen::Vector3d a = j1, b = j2;
    bool converged = false;
    internal::RefineAxes(rest, rest_delta, 50, &a, &b, &converged);
    EXPECT_TRUE(converged);
    d1.push_back(a - j1);
    d2.push_back(b - j2);
    m1 += d1.back() / K;
    m2 += d2.back() / K;
  }
  double v1 = 0, v2 = 0;
  for (int c = 0; c < K; ++c) v1 += (d1[c] - m1).squaredNorm(), v2 += (d2[c] - m2).squaredNorm();
  const double exact = std::sqrt((K - 1.0) / K * std::max(v1, v2)) * kRadToDeg;
  EXPECT_GT(exact, 0.5);
  EXPECT_NEAR(linear.time_deg, exact, 0.2 * exact) << "linearized " << linear.time_deg;
}

// rigid mounts give spreads of tenths of a degree and are answered; a 5 deg loose mount, whose
// axes come out 4 to 10 deg off, is refused with the spread as the reason (where the residual
// check alone answered)
// A loose forearm mount (a random turn of the sensor on its segment within the arm's own band,
// 1 Hz): the jackknife spread is the answer's stated uncertainty. Rigid: a few tenths of a degree.
// 5 deg RMS: answered where the spread is a few degrees, refused where the fit is degenerate
// (measured over seeds 1 to 8: 6 answered, spreads 2.1 to 4.8 deg, axis error / spread 0.6 to
// 4.2, median 1.8; 2 refused for their carrying angle). 10 deg: all refused (axes 20 to 60 deg
// off, carrying angles 36 to 69 deg).
TEST(AxisSpreadTest, StatesTheUncertaintyOfALooseMount) {
  constexpr double kRigidSpreadDeg = 0.5, kLooseMinSpreadDeg = 2.0, kMedianRatio = 2.5;
  std::vector<double> ratio;
  for (int seed = 1; seed <= 8; ++seed) {
    const PipelineTrial rigid = RunPipelineTrial(LooseMount(0, seed));
    ASSERT_TRUE(rigid.result.calibration.usable()) << Why(rigid.result);
    EXPECT_LT(rigid.result.calibration.axis_spread.max_deg(), kRigidSpreadDeg);
    const PipelineTrial loose = RunPipelineTrial(LooseMount(5, seed));
    if (loose.result.calibration.usable()) {
      const double spread = loose.result.calibration.axis_spread.max_deg();
      EXPECT_GT(spread, kLooseMinSpreadDeg) << seed;
      ratio.push_back(std::max(loose.metrics.axis1_err_deg, loose.metrics.axis2_err_deg) / spread);
    } else {
      EXPECT_TRUE(loose.result.angles.fe_deg.empty());
    }
    const PipelineTrial very_loose = RunPipelineTrial(LooseMount(10, seed));
    EXPECT_FALSE(very_loose.result.calibration.usable()) << seed;
  }
  ASSERT_GE(ratio.size(), 4u);
  std::sort(ratio.begin(), ratio.end());
  EXPECT_LE(ratio[ratio.size() / 2], kMedianRatio);
}

// at 10 Hz the smoother's 0.1 s blocks hold one sample each and its fit fails (RMS residual
// 0.4 rad/s, not converged); auto keeps the usable line instead of refusing the recording
TEST(CalibrationTest, AutoKeepsAUsableLineWhereTheSmootherFails) {
  Scenario sc = DefaultScenario();
  sc.seed = 2;
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 40;
  sc.motion.rate_hz = 10;
  const PipelineTrial line = RunPipelineTrial(sc, SeedMethod());
  ASSERT_TRUE(line.result.calibration.usable()) << Why(line.result);
  const PipelineTrial automatic = RunPipelineTrial(sc);
  ASSERT_TRUE(automatic.result.calibration.usable()) << Why(automatic.result);
  EXPECT_LT(automatic.metrics.axis1_err_deg, kAxisTolDeg);
  EXPECT_LT(automatic.metrics.axis2_err_deg, kAxisTolDeg);
  EXPECT_LE(automatic.result.calibration.rms_residual, line.result.calibration.rms_residual);
}

}  // namespace
}  // namespace elbowcal
