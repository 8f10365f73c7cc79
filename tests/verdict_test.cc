// The verdicts: a verdict that means the same at any length, rate and time offset;
// every reason the verdict gives; no confident wrong answer on convention mistakes, loose mounts,
// degenerate motion or spikes; heading offsets that wander and jump as they do indoors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "common/rotation.h"
#include "estimator/calibration.h"
#include "estimator/heading_smoother.h"
#include "estimator/internal/axis_refinement.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"
#include "estimator/screening.h"
#include "fusion/recording_fusion.h"
#include "runner/trial.h"
#include "sim/simulator.h"
#include "test_scenarios.h"
#include "tests/chain_recording.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

double SvRatio(const CalibrationResult& c) { return c.singular_values[5] / c.singular_values[0]; }

// The verdict's condition number depends on the motion, not on how long or how fast it was
// recorded: the same kind of motion from 3 s to 1 h and 10 Hz to 2 kHz stays identifiable, with
// sigma_min / sigma_max within a factor kSvSpread of each other (measured spread: 2.6).
TEST(VerdictTest, SameAtAnyLengthAndRate) {
  constexpr double kSvSpread = 10.0;
  struct Case {
    double duration_s, rate_hz;
  };
  const Case cases[] = {{3, 2000}, {10, 10}, {20, 100}, {66, 40}, {300, 100}, {3600, 10}};
  double lo = 1, hi = 0;
  for (const Case& c : cases) {
    Scenario sc = Random(c.duration_s, c.rate_hz, 1);
    sc.estimator.heading_model = HeadingModel::kLinear;
    const TrialOutput t = RunTrial(sc);
    const CalibrationResult& r = t.result.calibration;
    EXPECT_TRUE(r.identifiable) << c.duration_s << " s at " << c.rate_hz << " Hz: " << Why(r);
    EXPECT_LT(t.metrics.axis1_err_deg, 2.0) << c.duration_s << " s at " << c.rate_hz << " Hz";
    lo = std::min(lo, SvRatio(r));
    hi = std::max(hi, SvRatio(r));
  }
  EXPECT_LT(hi / lo, kSvSpread) << "sigma ratio from " << lo << " to " << hi;
}

TEST(VerdictTest, TimeOffsetChangesNothing) {
  const Simulation sim = Simulate(Random(20, 100, 2));
  Recording shifted = sim.recording;
  for (double& t : shifted.t_s) t += 1e5;
  CalibrationParams p;
  const CalibrationResult a = Calibrate(sim.recording, p), b = Calibrate(shifted, p);
  EXPECT_EQ(a.identifiable, b.identifiable);
  EXPECT_NEAR(SvRatio(a), SvRatio(b), 1e-6 * SvRatio(a));
  EXPECT_LT(AngleBetweenAxes(a.j1_S1, b.j1_S1, true), 1e-6);
}

// every reason Diagnose gives, each from data that cause it
std::string ReasonOf(const Scenario& sc) {
  const TrialOutput t = RunTrial(sc);
  EXPECT_FALSE(t.result.calibration.usable());
  return Why(t.result);
}

TEST(VerdictTest, TooShort) {
  Scenario sc = Random(1.5, 100, 1);
  EXPECT_NE(ReasonOf(sc).find("too short"), std::string::npos);
}

TEST(VerdictTest, ElbowDoesNotMove) {
  // with the elbow still, the best fit is the degenerate j1 || j2 (any hinge rates then fit the
  // shoulder's motion): refused either for the stillness or for the implausible carrying angle
  Scenario sc = Random(20, 100, 1);
  sc.motion.kind = MotionKind::kShoulderOnly;
  const std::string reason = ReasonOf(sc);
  EXPECT_TRUE(reason.find("the elbow does not move") != std::string::npos ||
              reason.find("implausible carrying angle: -89") != std::string::npos ||
              reason.find("implausible carrying angle: 89") != std::string::npos)
      << reason;
}

TEST(VerdictTest, OneHingeOnlyIsRefusedWhateverTheShoulderDoes) {
  // flexion alone: the degenerate j1 || j2 fits perfectly (carrying ~90 deg) or PS is not excited;
  // pronation alone likewise
  for (const char* kind : {"fe_only", "fe_shoulder", "ps_only"}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      Scenario sc = Random(20, 100, seed);
      sc.motion.kind = MotionKindFromName(kind);
      sc.estimator.joint =
          JointModel::kElbow;  // (auto answers flexion with a moving shoulder as a hinge)
      const std::string reason = ReasonOf(sc);
      const bool named = reason.find("implausible carrying angle") != std::string::npos ||
                         reason.find("only") != std::string::npos ||
                         reason.find("ill-conditioned") != std::string::npos;
      EXPECT_TRUE(named) << kind << " seed " << seed << ": " << reason;
    }
  }
}

TEST(VerdictTest, LooseMountGivesNoConfidentAnswer) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = Random(30, 40, seed);
    sc.mounting.s1.loose_deg = sc.mounting.s2.loose_deg = 20;
    sc.mounting.s1.loose_bandwidth_hz = sc.mounting.s2.loose_bandwidth_hz = 1;
    const TrialOutput t = RunTrial(sc);
    const double err = std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg);
    // either refused, or not wrong by more than the wobble itself
    EXPECT_TRUE(!t.result.calibration.usable() || err < 20)
        << "seed " << seed << ": axes " << err << " deg off, reported usable";
  }
}

TEST(VerdictTest, ImplausibleCarryingAngleNamesTheOption) {
  Scenario sc = Random(20, 100, 1);
  sc.model.carrying_angle_deg = 12;
  const Simulation sim = Simulate(sc);
  PipelineParams p;
  p.calibration.max_abs_carrying_deg = 5;  // a mechanical joint's range
  const PipelineResult r = RunPipeline(sim.recording, p);
  EXPECT_FALSE(r.calibration.identifiable);
  EXPECT_NE(Why(r).find("--carrying-range"), std::string::npos) << Why(r);
}

TEST(VerdictTest, ConstraintMisfitIsRefused) {
  // sensor 2's orientations from another trial: nothing fits, whatever the axes
  const Simulation a = Simulate(Random(20, 100, 1)), b = Simulate(Random(20, 100, 7));
  Recording mixed = a.recording;
  mixed.w_S2 = b.recording.w_S2;
  mixed.q_E2S2 = b.recording.q_E2S2;
  PipelineParams p;
  p.screening.check_conventions = false;  // the residual check alone
  const PipelineResult r = RunPipeline(mixed, p);
  EXPECT_FALSE(r.calibration.usable());
  EXPECT_NE(r.calibration.refusal, Refusal::kNone);
  EXPECT_FALSE(Why(r).empty());
}

// heading offsets as they are indoors
struct HeadingCase {
  double fe_rms_deg, delta_rms_deg, axis_deg;
};

HeadingCase Median(std::vector<HeadingCase> v) {
  auto med = [&](auto field) {
    std::vector<double> x;
    for (const HeadingCase& c : v) x.push_back(c.*field);
    std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
    return x[x.size() / 2];
  };
  return {
      med(&HeadingCase::fe_rms_deg), med(&HeadingCase::delta_rms_deg), med(&HeadingCase::axis_deg)};
}

// the heading model alone: without the gyros' turn (PipelineParams::gyro_heading), which takes an
// injected heading out before it is modelled (GyroHeadingTest)
HeadingCase RunHeading(Scenario sc) {
  sc.estimator.gyro_heading = GyroHeading::kOff;
  const TrialOutput t = RunTrial(sc);
  EXPECT_TRUE(t.result.calibration.usable()) << Why(t.result);
  return {t.metrics.fe_rms_deg,
          t.metrics.delta_rms_deg,
          std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg)};
}

// 30 s of pick-and-place with two jumps of 30 to 90 deg within 0.3 s on sensor 2's heading
Scenario TwoJumps(uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.duration_s = 30;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {.kind = HeadingKind::kJumps, .transition_s = 0.3};
  return sc;
}

TEST(IndoorHeadingTest, TwoSuddenJumps) {
  // two jumps of 30 to 90 deg within 0.3 s in 30 s of pick-and-place (measured over 6 seeds:
  // medians FE RMS 0.4 deg, axes 0.3 deg, delta RMS 1.0 deg; worst delta RMS 1.5 deg)
  std::vector<HeadingCase> v;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    v.push_back(RunHeading(TwoJumps(seed)));
    EXPECT_LE(v.back().delta_rms_deg, 3.0) << "seed " << seed;
  }
  const HeadingCase m = Median(v);
  EXPECT_LE(m.fe_rms_deg, 1.5);
  EXPECT_LE(m.axis_deg, 1.5);
  EXPECT_LE(m.delta_rms_deg, 2.0);
}

// Within a jump the blocks' line fits poorly and the path search passed through the other branch
// of the periodic cost for 0.2 s (seed 10 of the heading_jumps sweep: delta RMS 10.5 deg, FE RMS
// 7.5 deg); at the ends of a fast sinusoid it started on the other branch (heading_period, 10 s,
// seed 3: FE RMS 119 deg, answered). Measured now: delta 1.2 / 1.4 deg, FE 0.9 deg.
TEST(IndoorHeadingTest, NoOtherBranchInAJumpOrAtTheEnds) {
  for (double size_deg : {60.0, 90.0}) {
    Scenario sc = DefaultScenario();
    sc.seed = 10;
    sc.motion.duration_s = 30;
    sc.heading.preset = HeadingPreset::kNone;
    sc.heading.s2 = {.kind = HeadingKind::kJumps, .transition_s = 0.3, .jump_min_deg = size_deg};
    const HeadingCase c = RunHeading(sc);
    EXPECT_LT(c.delta_rms_deg, 2.5) << size_deg;
    EXPECT_LT(c.fe_rms_deg, 1.0) << size_deg;
  }
  Scenario sc = DefaultScenario();
  sc.seed = 3;
  sc.motion.speed = MotionSpeed::kSlow;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {.kind = HeadingKind::kSinusoid, .amplitude_deg = 80, .period_s = 10};
  const HeadingCase c = RunHeading(sc);
  EXPECT_LT(c.delta_rms_deg, 3.0);
  EXPECT_LT(c.fe_rms_deg, 3.0);
}

TEST(IndoorHeadingTest, WanderingHeadingWithinOneAndAHalfOfASlowDrift) {
  std::vector<HeadingCase> wander, drift;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    Scenario sc = Random(66, 40, seed);
    drift.push_back(RunHeading(sc));
    sc.heading.s1 = {.kind = HeadingKind::kWander, .amplitude_deg = 60};
    sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
    wander.push_back(RunHeading(sc));
  }
  // 1.5x, plus 0.1 deg: both are a few tenths of a degree, where a ratio alone is noise
  // (measured medians: 0.41 vs 0.27 deg)
  const HeadingCase w = Median(wander), d = Median(drift);
  EXPECT_LE(w.fe_rms_deg, 1.5 * d.fe_rms_deg + 0.1) << "drift " << d.fe_rms_deg;
  EXPECT_LE(w.axis_deg, 1.5);
}

TEST(IndoorHeadingTest, CleanDriftIsTheSeedsLine) {
  // the heading model never makes a clean drift worse than the seed's line: it is the line there
  // (the gyro heading off, as the seed)
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Scenario sc = Random(66, 40, seed);
    sc.estimator.gyro_heading = GyroHeading::kOff;
    const TrialOutput a = RunTrial(sc);
    sc.estimator.heading_model = HeadingModel::kLinear;
    const TrialOutput l = RunTrial(sc);
    EXPECT_EQ(a.result.heading_model, "linear") << "seed " << seed;
    EXPECT_LE(a.metrics.delta_rms_deg, l.metrics.delta_rms_deg + 1e-9) << "seed " << seed;
  }
}

// The gyro heading under auto is taken out unless the orientations as given fit the seed's line
// better on strong evidence. A clean drift injected into the orientations is the magnetometer's
// kind of error (the gyros do not see it): where the line fits both about equally it is taken
// out, and the line then fits the gyros' bias drift, which carries their noise integrated. That
// costs a little (measured over seeds 1 to 4: delta RMS 0.03-0.13 -> 0.03-0.28 deg, FE RMS
// within 1.34x); where it is taken out the answer stays within these bounds of the seed's.
TEST(IndoorHeadingTest, CleanDriftWithTheGyroHeadingCostsLittle) {
  constexpr double kDeltaExtraDeg = 0.25, kFeRatio = 1.5;
  int taken_out = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Scenario sc = Random(66, 40, seed);
    const TrialOutput a = RunTrial(sc);
    sc.estimator.gyro_heading = GyroHeading::kOff;
    const TrialOutput off = RunTrial(sc);
    ASSERT_TRUE(a.result.calibration.usable()) << Why(a.result);
    taken_out += !a.result.gyro_heading_rad.empty();
    EXPECT_LE(a.metrics.delta_rms_deg, off.metrics.delta_rms_deg + kDeltaExtraDeg) << seed;
    EXPECT_LE(a.metrics.fe_rms_deg, kFeRatio * off.metrics.fe_rms_deg) << seed;
  }
  EXPECT_GE(taken_out, 2);  // (3 of 4)
}

TEST(IndoorHeadingTest, LongRecordingIsCalibrated) {
  Scenario sc = Random(600, 100, 1);
  sc.estimator.gyro_heading = GyroHeading::kOff;  // the smoother's cost on a long recording
  sc.heading.s1 = {.kind = HeadingKind::kWander, .amplitude_deg = 60};
  sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
  const TrialOutput t = RunTrial(sc);
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_EQ(t.result.heading_model, "smoother");
  EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), 1.0);
  EXPECT_LT(t.metrics.fe_rms_deg, 1.5);
}

double Rms(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t k = 0; k < a.size(); ++k) s += std::pow(Wrap180(a[k] - b[k]), 2);
  return std::sqrt(s / a.size());
}

// Many gaps in a long recording, fused here: the fusion restarts after each, so delta may step
// there, and the smoother tests a jump at each. On the whole recording each test cost a run over
// all of it (10 min at 100 Hz with 61 jumps: 7 s); now each runs on the blocks within
// jump_test_window_s of its jump, and the answer is the one the whole recording's tests give.
TEST(IndoorHeadingTest, JumpTestsOnWindowsAgreeWithTestsOnTheWholeRecording) {
  // seed 1: the line between the jumps is chosen (q = 0: a window holds the rate at the whole
  // recording's); seed 3: a wandering rate (q = 1e-4)
  for (uint64_t seed : {1, 3}) {
    Scenario sc = Random(240, 50, seed);
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    sc.sensors.artifacts.gaps_per_s = 0.1;
    sc.sensors.artifacts.gap_s = 0.5;
    const Recording rec = Simulate(sc).recording;
    PipelineParams params = sc.estimator;
    params.orientation_source = fusion::Source::k6D;
    // the smoother's jump tests alone: the orientations as fused, the gyros as recorded
    params.gyro_heading = GyroHeading::kOff;
    params.gyro_lowpass = GyroLowpass::kOff;
    const PipelineResult windows = RunPipeline(rec, params);
    params.smoother.jump_test_window_s = 1e6;  // every test on the whole recording
    const PipelineResult whole = RunPipeline(rec, params);
    ASSERT_TRUE(windows.calibration.usable()) << seed << ": " << Why(windows);
    ASSERT_TRUE(whole.calibration.usable()) << seed << ": " << Why(whole);
    EXPECT_EQ(windows.smoother.q_rad2_s3, seed == 1 ? 0.0 : 1e-4) << seed;
    EXPECT_GT(windows.smoother.jump_t_rel_s.size(), 10u) << seed;  // 25 and 18
    EXPECT_EQ(windows.smoother.jump_t_rel_s, whole.smoother.jump_t_rel_s) << seed;
    const double j1 = AngleBetweenAxes(windows.calibration.j1_S1, whole.calibration.j1_S1, true),
                 j2 = AngleBetweenAxes(windows.calibration.j2_S2, whole.calibration.j2_S2, true);
    EXPECT_LT(std::max(j1, j2) * kRadToDeg, 0.01) << seed;  // 1e-6 and 2e-4 deg
    EXPECT_LT(Rms(windows.angles.fe_deg, whole.angles.fe_deg), 0.01) << seed;
    EXPECT_LT(Rms(windows.angles.ps_deg, whole.angles.ps_deg), 0.01) << seed;
    EXPECT_LT(Rms(windows.angles.fe_deg, rec.ref_fe_deg), 2.5) << seed;  // 1.9 and 1.2 deg
    EXPECT_LT(Rms(windows.angles.ps_deg, rec.ref_ps_deg), 2.5) << seed;
  }
}

double SmoothStep(double t, double t0, double duration) {
  const double u = std::clamp((t - t0) / duration, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

// the heading model alone on the independent generator: without the gyros' turn
PipelineParams WithoutGyroHeading(HeadingModel model = HeadingModel::kAuto) {
  PipelineParams p;
  p.gyro_heading = GyroHeading::kOff;
  p.heading_model = model;
  return p;
}

TEST(OtherGeneratorTest, MechanicalChainWithNineDimensionalHeading) {
  // a slow drift, and what 9D fusion gave indoors on the real chain: a heading wandering over about
  // 100 deg in the minute at up to about 16 deg/s (0.04 and 0.1 Hz), with a 60 deg jump within 0.25
  // s
  double (*drift)(double) = [](double t) { return 0.004 * t + 0.3; };
  double (*indoor)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1) +
           60 * kDegToRad * SmoothStep(t, 31.0, 0.25);
  };
  Eigen::Vector3d j1, j2;
  auto check = [&](const Recording& rec, const PipelineResult& r, const char* what) {
    EXPECT_TRUE(r.calibration.usable()) << what << ": " << Why(r);
    if (!r.calibration.usable()) return 1e9;
    EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 0.5) << what;
    EXPECT_LT(AngleBetweenAxes(r.calibration.j2_S2, j2, true) * kRadToDeg, 0.5) << what;
    EXPECT_LT(std::abs(r.calibration.carrying_angle_deg), 2.0) << what;
    EXPECT_LT(Rms(r.angles.ps_deg, rec.ref_ps_deg), 3.0) << what;
    return Rms(r.angles.fe_deg, rec.ref_fe_deg);
  };
  const Recording slow = ChainRecording(66, drift, 4, &j1, &j2);
  const double fe_drift = check(slow, RunPipeline(slow), "drift");
  const Recording rec = ChainRecording(66, indoor, 4, &j1, &j2);
  // the heading models alone (the seed's line: FE 34 deg); measured: FE RMS 0.14 deg with the
  // drift, 1.6 deg with the indoor heading: delta is 1.1 deg RMS off, most of it in the jump's
  // 0.25 s and at the ends, and its error at the first sample (the smoother's edge) becomes a
  // constant FE offset of 1.2 deg through the zero point of eqs. (14), (15)
  const PipelineResult line = RunPipeline(rec, WithoutGyroHeading(HeadingModel::kLinear));
  const double fe_line = line.angles.fe_deg.empty() ? 1e9 : Rms(line.angles.fe_deg, rec.ref_fe_deg);
  const double fe_model = check(rec, RunPipeline(rec, WithoutGyroHeading()), "without the turn");
  EXPECT_LT(fe_drift, 1.0);
  EXPECT_LT(fe_model, 2.5);
  EXPECT_LT(fe_model, fe_line / 2) << "the seed's line: " << fe_line;
  // by default the heading the orientations turn by without the gyros is taken out first: what
  // is left is the gyros' noise integrated (0.5 deg over the minute), and the wander and the
  // jump are gone (measured: FE RMS 0.27 deg against the drift's 0.14: within 1.5x plus 0.1 deg,
  // as IndoorHeadingTest.WanderingHeadingWithinOneAndAHalfOfASlowDrift asks; over five mountings
  // the ratio is 1.2 to 4.6, median 2.0, README known limits)
  const PipelineResult turned = RunPipeline(rec);
  EXPECT_FALSE(turned.gyro_heading_rad.empty());
  EXPECT_LT(check(rec, turned, "with the turn"), 1.5 * fe_drift + 0.1) << "drift " << fe_drift;
}

// Without noise the independent generator's wandering heading is answered exactly. It was not:
// the axes and delta(t) were refined in turns (axes with delta fixed, then delta), and each round
// moved the axes by about a third of their remaining error, as a change of the axes is partly
// taken up by delta: 0.13 / 0.08 deg after the two rounds, FE RMS 0.55 deg, where the smoother
// with the true axes is exact to 0.002 deg. A joint Gauss-Newton step (RefineJointly) ends there.
TEST(OtherGeneratorTest, NoiseFreeWanderingHeadingIsExact) {
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  Eigen::Vector3d j1, j2;
  const Recording rec = ChainRecording(66, wander, 1, &j1, &j2, 0.0, false, 0.0);
  const PipelineResult r = RunPipeline(rec, WithoutGyroHeading());
  ASSERT_TRUE(r.calibration.usable()) << Why(r);
  EXPECT_EQ(r.heading_model, "smoother");
  EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 0.01);
  EXPECT_LT(AngleBetweenAxes(r.calibration.j2_S2, j2, true) * kRadToDeg, 0.01);
  EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 0.05);
  EXPECT_LT(Rms(r.angles.ps_deg, rec.ref_ps_deg), 0.05);
}

// the independent generator's pure drift with white 0.5 deg orientation noise: the
// convention check compared 0.1 s intervals, where the noise of the slow upper arm made gyro and
// orientations "disagree" (mismatch 0.7, refused as a convention mistake); over longer intervals
// they agree. auto keeps the seed's line there (measured axis errors 0.03 to 0.09 deg)
TEST(OtherGeneratorTest, WhiteOrientationNoiseIsNoConventionMistake) {
  double (*drift)(double) = [](double t) { return 0.004 * t + 0.3; };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, drift, seed, &j1, &j2, 0.5 * kDegToRad, true);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.screening.conventions_ok) << Why(r.screening);
    ASSERT_TRUE(r.calibration.usable()) << Why(r);
    PipelineParams seed_method;
    seed_method.heading_model = HeadingModel::kLinear;
    const PipelineResult l = RunPipeline(rec, seed_method);
    auto worst = [&](const PipelineResult& x) {
      return std::max(AngleBetweenAxes(x.calibration.j1_S1, j1, true),
                      AngleBetweenAxes(x.calibration.j2_S2, j2, true)) *
             kRadToDeg;
    };
    EXPECT_LT(worst(r), 0.3) << "seed " << seed;
    EXPECT_LE(worst(r), worst(l) + 0.02) << "seed " << seed;
    // and the same noisy orientations stored x, y, z, w are still named as such
    Recording xyzw = rec;
    for (Eigen::Quaterniond& q : xyzw.q_E1S1) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
    for (Eigen::Quaterniond& q : xyzw.q_E2S2) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
    const ScreeningResult bad = ScreenRecording(xyzw);
    EXPECT_FALSE(bad.conventions_ok) << "seed " << seed;
    EXPECT_NE(Why(bad).find("x, y, z, w"), std::string::npos) << Why(bad);
  }
}

// the held-out cases on the independent generator, with white 0.5 deg orientation noise
// (the screening refused them as a convention mistake) and without: two jumps of +50 and -80 deg
// within 0.3 s in 30 s (measured: FE 0.32 to 0.44 deg with the gyro heading taken out, delta RMS
// 0.72 to 0.76 deg, which is the orientations' own heading noise; the heading models alone: delta
// 1.3 deg, FE 1.5 deg; axes < 0.15 deg either way); a wandering heading, seeds 1 and 3 (FE RMS 4.7
// and 5.1 deg while the axis rounds kept the first fit's q, chosen on a window's worse axes; 1.9
// and 2.2 deg with the heading models alone, most of it the zero point's offset)
TEST(OtherGeneratorTest, HeldOutCasesWithNoisyOrientations) {
  double (*jumps)(double) = [](double t) {
    return 0.004 * t + 0.3 + 50 * kDegToRad * SmoothStep(t, 9, 0.3) -
           80 * kDegToRad * SmoothStep(t, 21, 0.3);
  };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(30, jumps, seed, &j1, &j2, 0.5 * kDegToRad, true);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << Why(r);
    EXPECT_LT(std::max(AngleBetweenAxes(r.calibration.j1_S1, j1, true),
                       AngleBetweenAxes(r.calibration.j2_S2, j2, true)) *
                  kRadToDeg,
              0.5)
        << "seed " << seed;
    double e2 = 0;
    for (size_t k = 0; k < rec.size(); ++k)
      e2 += std::pow(Wrap180((r.heading.delta_rad[k] - jumps(rec.t_s[k])) * kRadToDeg), 2);
    EXPECT_LT(std::sqrt(e2 / rec.size()), 2.0) << "seed " << seed;
    EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 2.0) << "seed " << seed;
  }
  double (*wander)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1);
  };
  for (uint64_t seed : {1, 3}) {
    Eigen::Vector3d j1, j2;
    const Recording rec = ChainRecording(66, wander, seed, &j1, &j2);
    const PipelineResult r = RunPipeline(rec);
    ASSERT_TRUE(r.calibration.usable()) << Why(r);
    EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 3.0) << "seed " << seed;
  }
}

// a 9D filter's heading can jump within a sample (the magnetic lab at 8x, seed 2: 90 deg between
// two samples). The blocks' lines cannot step: the fit overshot beyond both levels for a block
// (delta 123 deg off, FE RMS 5.6 deg). Here: an instant 90 deg step inside a block, on the
// independent generator (measured: FE RMS 0.20 deg, worst delta error 1.8 deg; without the step
// 3.4 deg and 104 deg)
TEST(OtherGeneratorTest, HeadingStepWithinOneSample) {
  double (*step)(double) = [](double t) { return 0.004 * t + 0.3 + (t > 20.03 ? kPi / 2 : 0.0); };
  Eigen::Vector3d j1, j2;
  const Recording rec = ChainRecording(40, step, 5, &j1, &j2);
  const PipelineResult r = RunPipeline(rec);
  ASSERT_TRUE(r.calibration.usable()) << Why(r);
  EXPECT_LT(AngleBetweenAxes(r.calibration.j1_S1, j1, true) * kRadToDeg, 1.0);
  EXPECT_LT(Rms(r.angles.fe_deg, rec.ref_fe_deg), 0.5);
  double worst = 0;
  for (size_t k = 0; k < rec.size(); ++k)
    worst =
        std::max(worst, std::abs(Wrap180((r.heading.delta_rad[k] - step(rec.t_s[k])) * kRadToDeg)));
  EXPECT_LT(worst, 10.0) << "the heading's worst error";
}

// The heading the orientations turn by without their gyros (UnexplainedHeading) is the heading
// injected into them: exactly without noise; with white orientation noise about the vertical the
// error does not accumulate (each sample's noise enters two steps, with opposite signs); across
// a time gap no turn is counted
TEST(GyroHeadingTest, UnexplainedHeadingIsTheInjectedTurn) {
  double (*indoor)(double) = [](double t) {
    return 0.7 * std::sin(2 * kPi * 0.04 * t) + 0.2 * std::sin(2 * kPi * 0.1 * t + 1) +
           60 * kDegToRad * SmoothStep(t, 31.0, 0.25);
  };
  Eigen::Vector3d j1, j2;
  const double gap_s = 1.5 / 40;
  // (ChainRecording turns sensor 2 by -delta: eps2 = -(delta(t) - delta(0)), eps1 = 0)
  auto worst_error = [&](const Recording& rec, size_t from, size_t to) {
    const std::vector<double> e1 = UnexplainedHeading(rec.t_s, rec.w_S1, rec.q_E1S1, gap_s);
    const std::vector<double> e2 = UnexplainedHeading(rec.t_s, rec.w_S2, rec.q_E2S2, gap_s);
    double worst = 0;
    for (size_t k = from; k < to; ++k)
      worst =
          std::max(worst, std::abs(e1[k] - e2[k] - indoor(rec.t_s[k]) + indoor(rec.t_s.front())));
    return worst * kRadToDeg;
  };
  const Recording exact = ChainRecording(66, indoor, 1, &j1, &j2, 0.0, false, 0.0);
  // (measured 0.018 deg over the 66 s: the rates' curvature between samples at 40 Hz; 0.027 deg
  // without the coning term of the gyro's step)
  EXPECT_LT(worst_error(exact, 0, exact.size()), 0.05);
  // 0.5 deg white noise about every axis: the error of each sample is its own noise and the first
  // sample's, whether early or late in the recording
  const Recording noisy = ChainRecording(66, indoor, 1, &j1, &j2, 0.5 * kDegToRad, true, 0.0);
  const size_t n = noisy.size();
  EXPECT_LT(worst_error(noisy, n - n / 10, n), 4.0);
  EXPECT_LT(worst_error(noisy, n - n / 10, n), 2 * worst_error(noisy, 0, n / 10) + 0.5);
  // 0.5 s lost during the jump: the turn over the gap is not known, and counted as none
  std::vector<size_t> kept;
  for (size_t k = 0; k < exact.size(); ++k)
    if (exact.t_s[k] < 31.0 || exact.t_s[k] > 31.5) kept.push_back(k);
  const Recording gapped = exact.Select(kept);
  const std::vector<double> e2 = UnexplainedHeading(gapped.t_s, gapped.w_S2, gapped.q_E2S2, gap_s);
  const size_t after =
      std::find_if(gapped.t_s.begin(), gapped.t_s.end(), [](double t) { return t > 31.5; }) -
      gapped.t_s.begin();
  EXPECT_EQ(e2[after], e2[after - 1]);
  EXPECT_LT(worst_error(gapped, 0, after), 0.05);
}

// By default the turn is taken out unless the seed's line fits worse then: a 9D-like heading
// injected into the orientations (the simulator's gyros do not see it) is gone before the heading
// model, which fits the gyros' bias drift that is left. The targets, on the simulator:
// two jumps of 30 to 90 deg within 0.3 s in 30 s (medians delta RMS <= 2 deg, FE <= 1.5 deg,
// axes <= 1.5 deg) and a wandering heading within 1.5x of a slow drift (measured medians: jumps
// delta 0.3 deg, FE 0.3 deg; wander FE 0.35 deg against 0.27 deg with the drift)
TEST(GyroHeadingTest, JumpsAndWanderAreTakenOut) {
  auto run = [](const Scenario& sc, bool turned) {
    const TrialOutput t = RunTrial(sc);
    EXPECT_TRUE(t.result.calibration.usable()) << Why(t.result);
    EXPECT_EQ(!t.result.gyro_heading_rad.empty(), turned) << "seed " << sc.seed;
    return HeadingCase{t.metrics.fe_rms_deg,
                       t.metrics.delta_rms_deg,
                       std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg)};
  };
  std::vector<HeadingCase> jumps, wander, drift;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    jumps.push_back(run(TwoJumps(seed), true));
    Scenario r = Random(66, 40, seed);
    r.estimator.gyro_heading =
        GyroHeading::kOff;  // the reference: the seed's line on the clean drift
    drift.push_back(run(r, false));
    r.estimator.gyro_heading = GyroHeading::kAuto;
    r.heading.s1 = {.kind = HeadingKind::kWander, .amplitude_deg = 60};
    r.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
    wander.push_back(run(r, true));
  }
  const HeadingCase j = Median(jumps), w = Median(wander), d = Median(drift);
  EXPECT_LE(j.delta_rms_deg, 1.0);
  EXPECT_LE(j.fe_rms_deg, 1.0);
  EXPECT_LE(j.axis_deg, 0.5);
  EXPECT_LE(w.fe_rms_deg, 1.5 * d.fe_rms_deg) << "drift " << d.fe_rms_deg;
  EXPECT_LE(w.axis_deg, 0.5);
}

// What is reported is delta(t) of the orientations as given: the turn plus the model's, and the
// result's line is the least-squares line through it; forced on, a clean drift is still answered
// (the line then fits the gyros' bias drift), off leaves the orientations as they are
TEST(GyroHeadingTest, ReportedHeadingIsOfTheGivenOrientations) {
  Scenario sc = Random(66, 40, 2);
  sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 120};
  const Simulation sim = Simulate(sc);
  PipelineParams on;
  on.gyro_heading = GyroHeading::kOn;
  const PipelineResult r = RunPipeline(sim.recording, on);
  ASSERT_TRUE(r.calibration.usable()) << Why(r);
  ASSERT_EQ(r.gyro_heading_rad.size(), sim.recording.size());
  double e2 = 0, st = 0, sd = 0, stt = 0, std_ = 0;
  const size_t n = sim.recording.size();
  const double t0 = r.calibration.t_ref_s;
  for (size_t k = 0; k < n; ++k) {
    const double t = sim.recording.t_s[k] - t0, delta = r.heading.delta_rad[k];
    e2 += std::pow(Wrap180(delta * kRadToDeg - sim.truth.delta_deg[k]), 2);
    st += t, sd += delta, stt += t * t, std_ += t * delta;
  }
  EXPECT_LT(std::sqrt(e2 / n), 1.0);  // against 120 deg of wander
  const double a = (n * std_ - st * sd) / (n * stt - st * st);
  EXPECT_NEAR(r.calibration.a_rad_s, a, 1e-9);
  EXPECT_NEAR(WrapPi(r.calibration.b_rad - (sd - a * st) / n), 0.0, 1e-9);

  Scenario clean = Random(66, 40, 2);
  const Simulation c = Simulate(clean);
  const PipelineResult forced = RunPipeline(c.recording, on);
  ASSERT_TRUE(forced.calibration.usable()) << Why(forced);
  EXPECT_FALSE(forced.gyro_heading_rad.empty());
  PipelineParams off;
  off.gyro_heading = GyroHeading::kOff;
  EXPECT_TRUE(RunPipeline(sim.recording, off).gyro_heading_rad.empty());
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// With the gyro heading left in, a heading model that cannot follow the turns the orientations
// make without their gyros is refused, naming them: the seed's line under a 40 deg wandering
// heading (before: answered with delta 9 deg RMS off, the residual check and the axis spread
// passed). The smoother follows the same wander and is answered.
TEST(GyroHeadingTest, AModelThatMissesTheTurnsIsRefused) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = Random(66, 40, seed);
    sc.heading.s2 = {.kind = HeadingKind::kWander, .amplitude_deg = 40};
    sc.estimator.gyro_heading = GyroHeading::kOff;
    sc.estimator.heading_model = HeadingModel::kLinear;
    const TrialOutput line = RunTrial(sc);
    EXPECT_FALSE(line.result.calibration.usable()) << seed;
    EXPECT_EQ(line.result.calibration.refusal, Refusal::kHeadingNotFollowed)
        << seed << ": " << Why(line.result);
    EXPECT_GT(line.result.calibration.heading_missed_deg, 5.0) << seed;
    EXPECT_NE(Why(line.result).find("--gyro-heading on"), std::string::npos);
    sc.estimator.heading_model = HeadingModel::kAuto;
    const TrialOutput smoother = RunTrial(sc);
    EXPECT_TRUE(smoother.result.calibration.usable()) << Why(smoother.result);
  }
}

}  // namespace
}  // namespace elbowcal
