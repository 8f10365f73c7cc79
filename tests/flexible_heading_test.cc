// Heading models beyond the seed's line: the bases, the gradient, the two solvers, and accuracy
// against the truth on disturbances the line cannot follow.
#include "estimator/flexible_heading.h"

#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "runner/trial.h"

namespace elbowcal {
namespace {

ConstraintData SimulatedData(const Scenario& sc) {
  return PrepareConstraintData(Simulate(sc).recording);
}

Scenario Sinusoid(double amplitude_deg, double period_s, uint64_t seed) {
  Scenario sc = DefaultScenario();
  sc.seed = seed;
  sc.motion.speed = "slow";  // 17 s
  sc.heading.preset = "";
  sc.heading.s2 = {.kind = "sinusoid", .amplitude_deg = amplitude_deg, .period_s = period_s};
  return sc;
}

TEST(HeadingBasisTest, PartitionOfUnityAndLinesReproduced) {
  const ConstraintData d = SimulatedData(DefaultScenario());
  for (auto kind : {HeadingBasis::kPiecewiseLinear, HeadingBasis::kCubicSpline}) {
    const HeadingBasis b = HeadingBasis::Make(kind, d, 2.0);
    double w[4];
    for (size_t k = 0; k < d.size(); k += 7) {
      const int i = b.Evaluate(d.t_rel_s[k], w);
      double sum = 0;
      for (int a = 0; a < b.support(); ++a) {
        EXPECT_GE(w[a], 0.0);
        sum += w[a];
      }
      EXPECT_NEAR(sum, 1.0, 1e-14);
      EXPECT_GE(i, 0);
      EXPECT_LE(i + b.support(), b.size);
    }
    // both bases contain straight lines: fitting one gives it back
    std::vector<double> line(d.size());
    for (size_t k = 0; k < d.size(); ++k) line[k] = 0.3 * d.t_rel_s[k] - 1.0;
    const std::vector<double> c = b.Fit(d, line);
    for (size_t k = 0; k < d.size(); k += 11) EXPECT_NEAR(b.Delta(c, d.t_rel_s[k]), line[k], 1e-6);
  }
}

TEST(FlexibleHeadingTest, GradientMatchesFiniteDifferences) {
  const ConstraintData d = SimulatedData(Sinusoid(80, 20, 1));
  for (auto kind : {HeadingBasis::kPiecewiseLinear, HeadingBasis::kCubicSpline}) {
    const HeadingBasis b = HeadingBasis::Make(kind, d, 3.0);
    FlexibleHeadingParams p;
    p.j1 = {SphericalAxis::kPoleZ, 1.1, 0.4};
    p.j2 = {SphericalAxis::kPoleX, 0.9, -2.0};
    std::mt19937_64 rng(4);
    std::normal_distribution<double> g(0, 0.5);
    for (int i = 0; i < b.size; ++i) p.coeffs.push_back(g(rng));
    const double lambda = 0.1;
    Eigen::SparseMatrix<double> H;
    Eigen::VectorXd grad;
    FlexibleNormalEquations(d, b, p, lambda, &H, &grad);
    // central differences of the objective; truncation ~h^2, rounding ~eps |f| / h
    constexpr double h = 1e-6;
    const double scale = std::max(1.0, FlexibleObjective(d, b, p, lambda));
    for (int j = 0; j < 4 + b.size; ++j) {
      auto at = [&](double step) {
        FlexibleHeadingParams q = p;
        double* x[4] = {&q.j1.theta, &q.j1.phi, &q.j2.theta, &q.j2.phi};
        if (j < 4)
          *x[j] += step;
        else
          q.coeffs[j - 4] += step;
        return FlexibleObjective(d, b, q, lambda);
      };
      const double fd = (at(h) - at(-h)) / (2 * h);
      EXPECT_NEAR(fd, grad[j], 1e-5 * scale) << b.name() << " parameter " << j;
    }
    // H is symmetric with the arrowhead-band pattern
    EXPECT_LT((Eigen::MatrixXd(H) - Eigen::MatrixXd(H).transpose()).norm(), 1e-9);
  }
}

TEST(FlexibleHeadingTest, GaussNewtonAndCeresAgree) {
  const Scenario sc = Sinusoid(80, 20, 2);
  const Simulation sim = Simulate(sc);
  const ConstraintData d = PrepareConstraintData(sim.recording);
  const HeadingBasis b = HeadingBasis::Make(HeadingBasis::kCubicSpline, d, 4.0);
  FlexibleHeadingParams start;
  start.j1 = SphericalAxis::FromVector(sim.truth.j1_S1 + Eigen::Vector3d(0.05, 0, 0));
  start.j2 = SphericalAxis::FromVector(sim.truth.j2_S2 + Eigen::Vector3d(0, 0.05, 0));
  std::vector<double> delta(d.size());
  for (size_t k = 0; k < d.size(); ++k) delta[k] = sim.truth.delta_deg[k] * kDegToRad + 0.05;
  start.coeffs = b.Fit(d, delta);
  const FlexibleOptions o;
  const FlexibleSolution a = SolveFlexibleGaussNewton(d, b, start, o);
  const FlexibleSolution c = SolveFlexibleCeres(d, b, start, o);
  EXPECT_TRUE(a.converged);
  EXPECT_TRUE(c.converged);
  EXPECT_LT(AngleBetweenAxes(a.params.j1.Vector(), c.params.j1.Vector(), true), 1e-6);
  EXPECT_LT(AngleBetweenAxes(a.params.j2.Vector(), c.params.j2.Vector(), true), 1e-6);
  for (int i = 0; i < b.size; ++i) EXPECT_NEAR(a.params.coeffs[i], c.params.coeffs[i], 1e-6);
}

// the targets: 80 deg, 20 s period: axis errors <= 1 deg, delta RMS <= 1.5 deg
constexpr double kAxisTolDeg = 1.0, kDeltaRmsTolDeg = 1.5;

TEST(FlexibleHeadingTest, FollowsAnEightyDegreeTwentySecondSinusoid) {
  double axis = 0, delta = 0, axis_linear = 0;
  const int n = 6;
  for (uint64_t seed = 1; seed <= n; ++seed) {
    Scenario sc = Sinusoid(80, 20, seed);
    // the heading models alone: the gyros' turn would take the injected sinusoid out first
    sc.estimator.gyro_heading = "off";
    sc.estimator.heading_model = "spline";
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable());
    axis += std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg);
    delta += t.metrics.delta_rms_deg;
    sc.estimator.heading_model = "linear";
    const TrialOutput l = RunTrial(sc);
    axis_linear += std::max(l.metrics.axis1_err_deg, l.metrics.axis2_err_deg);
  }
  EXPECT_LE(axis / n, kAxisTolDeg);
  EXPECT_LE(delta / n, kDeltaRmsTolDeg);
  EXPECT_GT(axis_linear / n, 5 * kAxisTolDeg) << "the seed's line should fail here";
}

TEST(FlexibleHeadingTest, NoWorseThanTheLineOnConstantAndRampOffsets) {
  for (const char* kind : {"constant", "ramp"}) {
    double auto_delta = 0, line_delta = 0, auto_axis = 0, line_axis = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      Scenario sc = DefaultScenario();
      sc.seed = seed;
      sc.heading.preset = "";
      sc.heading.s2 = {.kind = kind, .offset_deg = 30, .rate_deg_s = 5};
      const TrialOutput a = RunTrial(sc);
      sc.estimator.heading_model = "linear";
      const TrialOutput l = RunTrial(sc);
      auto_delta += a.metrics.delta_rms_deg;
      line_delta += l.metrics.delta_rms_deg;
      auto_axis += std::max(a.metrics.axis1_err_deg, a.metrics.axis2_err_deg);
      line_axis += std::max(l.metrics.axis1_err_deg, l.metrics.axis2_err_deg);
    }
    // means over the seeds, within 0.1 deg: in a few trials a richer model wins on evidence that
    // is really correlated sensor error (measured: +0.06 deg delta RMS, +0.003 deg axes)
    constexpr double kMarginDeg = 0.1, n = 8;
    EXPECT_LE(auto_delta / n, line_delta / n + kMarginDeg) << kind;
    EXPECT_LE(auto_axis / n, line_axis / n + kMarginDeg) << kind;
  }
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

TEST(ArtifactsTest, SimulatorInjectsSpikesAndDropoutsAndCountsThem) {
  Scenario sc = DefaultScenario();
  const Simulation clean = Simulate(sc);
  sc.sensors.artifacts.spikes_per_s = 1.0;
  sc.sensors.artifacts.dropouts_per_s = 0.5;
  const Simulation dirty = Simulate(sc);
  EXPECT_GT(dirty.truth.artifact_samples, 0u);
  EXPECT_EQ(clean.truth.artifact_samples, 0u);
  // the motion and the error-free truth are the same; only samples hit by artefacts differ
  EXPECT_EQ(clean.truth.fe_deg, dirty.truth.fe_deg);
  size_t changed = 0;
  for (size_t k = 0; k < clean.recording.size(); ++k) {
    changed += clean.recording.w_S1[k] != dirty.recording.w_S1[k];
    changed += clean.recording.w_S2[k] != dirty.recording.w_S2[k];
  }
  EXPECT_EQ(changed, dirty.truth.artifact_samples);
}

// A loss scale far below the residuals' noise made every sample an outlier (Cauchy at 1e-6 rad/s:
// axes 4.5 to 12 deg off on seeds 1, 2, 4); the scale is floored at 3x the gyro noise floor the
// data show (measured: about 8e-3 rad/s here, axes within 0.8 deg)
TEST(RobustLossTest, ATinyScaleIsFlooredAtTheNoise) {
  constexpr double kAxisTolDeg = 1.0;
  for (uint64_t seed : {1, 2, 4}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.estimator.loss = "cauchy";
    sc.estimator.loss_scale_rad_s = 1e-6;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << t.result.calibration.reason;
    EXPECT_GT(t.result.loss_scale_rad_s, 1e-3) << seed;
    EXPECT_LT(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg), kAxisTolDeg) << seed;
  }
}

TEST(RobustLossTest, CauchyRecoversTheAxesDespiteGyroSpikes) {
  // one 2 rad/s spike every two seconds per sensor ruins least squares; the robust loss (with
  // a reweighted start scan) keeps the axes
  int plain_ok = 0, robust_ok = 0;
  const int n = 5;
  for (uint64_t seed = 1; seed <= n; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.sensors.artifacts.spikes_per_s = 0.5;
    sc.estimator.despike = false;  // the default Hampel filter would remove these spikes itself
    sc.estimator.heading_model = "linear";  // the robust loss is the seed's calibration's
    // the loss alone: the default gyro low-pass smears the spikes that the loss is to handle
    // (with it, all five answer, axes 0.5 to 3.8 deg off within 2.4x of their stated spread)
    sc.estimator.gyro_lowpass = "off";
    const TrialOutput plain = RunTrial(sc);
    sc.estimator.loss = "cauchy";
    const TrialOutput robust = RunTrial(sc);
    plain_ok += std::max(plain.metrics.axis1_err_deg, plain.metrics.axis2_err_deg) < 2.0;
    robust_ok += std::max(robust.metrics.axis1_err_deg, robust.metrics.axis2_err_deg) < 2.0;
  }
  EXPECT_EQ(robust_ok, n);
  EXPECT_LT(plain_ok, n);
}

TEST(RobustLossTest, GaussNewtonIrlsAndCeresLossAgree) {
  Scenario sc = DefaultScenario();
  sc.sensors.artifacts.spikes_per_s = 0.5;
  const Simulation sim = Simulate(sc);
  CalibrationParams gn, ce;
  gn.loss = ce.loss = LossKind::kHuber;
  ce.solver = Solver::kCeres;
  const CalibrationResult a = Calibrate(sim.recording, gn), b = Calibrate(sim.recording, ce);
  EXPECT_LT(AngleBetweenAxes(a.j1_S1, b.j1_S1, true), 1e-6);
  EXPECT_LT(AngleBetweenAxes(a.j2_S2, b.j2_S2, true), 1e-6);
}

}  // namespace
}  // namespace elbowcal

#include "estimator/online.h"

namespace elbowcal {
namespace {

TEST(OnlineTest, ConvergesToTheOfflineSolutionInConstantMemory) {
  for (const char* kind : {"pick_and_place", "random"}) {
    Scenario sc = DefaultScenario();
    sc.motion.kind = kind;
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    const CalibrationResult offline = Calibrate(sim.recording);
    ASSERT_TRUE(offline.usable());
    OnlineParams p;
    const OnlineRun run = RunOnline(sim.recording, p, offline.j1_S1, offline.j2_S2);
    // converged once and stayed: the first refit after min_duration_s is already within 2 deg
    ASSERT_FALSE(std::isnan(run.convergence_s)) << kind;
    EXPECT_LE(run.convergence_s, p.calibration.min_duration_s + 2 * p.update_s) << kind;
    const OnlineEstimate& last = run.estimates.back();
    EXPECT_TRUE(last.ready);
    // an 8 s window sees less motion than the whole recording: within 2 deg of the truth
    constexpr double kOnlineAxisTolDeg = 2.0;
    EXPECT_LT(AngleBetweenAxes(last.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, kOnlineAxisTolDeg)
        << kind;
    EXPECT_LT(AngleBetweenAxes(last.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, kOnlineAxisTolDeg)
        << kind;
    // delta follows the injected drift (modulo 360 deg)
    const size_t k = sim.recording.size() - 1;
    EXPECT_LT(std::abs(Wrap180(last.delta_rad * kRadToDeg - sim.truth.delta_deg[k])), 3.0) << kind;
    // signs stay continuous from refit to refit
    for (size_t i = 1; i < run.estimates.size(); ++i) {
      if (!run.estimates[i - 1].ready || !run.estimates[i].ready) continue;
      ASSERT_GT(run.estimates[i].j1_S1.dot(run.estimates[i - 1].j1_S1), 0.9) << i;
    }
  }
}

// with reference angles the online angles carry the offline zero point and signs (eqs. 14, 15):
// after convergence they agree with the truth, not just up to an arbitrary offset
TEST(OnlineTest, UsesTheReferenceAnglesForSignsAndZeroPoint) {
  constexpr double kAngleTolDeg = 2.0;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = "drinking";  // the anatomical sign rule fails on drinking (README)
    sc.motion.duration_s = 30;
    const Simulation sim = Simulate(sc);
    const CalibrationResult offline = Calibrate(sim.recording);
    const OnlineRun run = RunOnline(sim.recording, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    double fe2 = 0, ps2 = 0;
    size_t n = 0;
    for (size_t k = sim.recording.size() / 2; k < sim.recording.size(); ++k) {
      const OnlineEstimate& e = run.estimates[k];
      ASSERT_TRUE(e.ready && e.zeroed_from_reference) << "seed " << seed << " sample " << k;
      fe2 += std::pow(Wrap180(e.fe_deg - sim.truth.fe_deg[k]), 2);
      ps2 += std::pow(Wrap180(e.ps_deg - sim.truth.ps_deg[k]), 2);
      ++n;
    }
    EXPECT_LT(std::sqrt(fe2 / n), kAngleTolDeg) << "seed " << seed;
    EXPECT_LT(std::sqrt(ps2 / n), kAngleTolDeg) << "seed " << seed;
    // without them: the neutral pose, an arbitrary zero point
    Recording bare = sim.recording;
    bare.has_reference = false;
    const OnlineRun b = RunOnline(bare, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    EXPECT_FALSE(b.estimates.back().zeroed_from_reference);
  }
}

// A 9D-like wandering heading (120 deg range, which the gyros do not see) defeats the window's
// line: without the gyro heading the last window is refused and the angles are lost; with it
// (the default) the online estimate follows the truth (measured on three seeds: axes 0.04 to
// 0.57 deg off at the end, FE 0.42 to 0.47 deg RMS and delta 0.26 to 0.48 deg RMS over the second
// half, against FE 46 to 73 deg without it)
TEST(OnlineTest, GyroHeadingTakesOutAWanderingHeading) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    sc.motion.kind = "random";
    sc.motion.duration_s = 40;
    sc.motion.rate_hz = 40;
    sc.heading.preset = "";
    sc.heading.s2 = {.kind = "wander", .amplitude_deg = 120};
    const Simulation sim = Simulate(sc);
    const Truth& t = sim.truth;
    OnlineParams off;
    off.gyro_heading = false;
    const OnlineRun without = RunOnline(sim.recording, off, t.j1_S1, t.j2_S2);
    const OnlineRun with = RunOnline(sim.recording, OnlineParams{}, t.j1_S1, t.j2_S2);
    const OnlineEstimate& last = with.estimates.back();
    ASSERT_TRUE(last.ready) << "seed " << seed;
    EXPECT_LT(AngleBetweenAxes(last.j1_S1, t.j1_S1, true) * kRadToDeg, 1.0) << "seed " << seed;
    EXPECT_LT(AngleBetweenAxes(last.j2_S2, t.j2_S2, true) * kRadToDeg, 1.0) << "seed " << seed;
    auto rms_second_half = [&](const OnlineRun& run, bool delta) {
      double e2 = 0;
      size_t n = 0;
      for (size_t k = sim.recording.size() / 2; k < sim.recording.size(); ++k, ++n) {
        const OnlineEstimate& e = run.estimates[k];
        const double err =
            delta ? e.delta_rad * kRadToDeg - t.delta_deg[k] : e.fe_deg - t.fe_deg[k];
        e2 += std::pow(Wrap180(err), 2);
      }
      return std::sqrt(e2 / n);
    };
    EXPECT_LT(rms_second_half(with, false), 1.5) << "seed " << seed;
    EXPECT_LT(rms_second_half(with, true), 1.5) << "seed " << seed;
    EXPECT_GT(rms_second_half(without, false), 3 * rms_second_half(with, false)) << "seed " << seed;
  }
}

// exchanged sensors (the forearm's signals as sensor 1's) fit the constraint as well as the right
// ones; the window's reference angles tell, as offline (ScreeningTest.ExchangedSensorsAreNamed):
// not ready. Before this check the last estimate was ready, its FE angle 37 deg RMS off.
TEST(OnlineTest, ExchangedSensorsAreNotReady) {
  for (uint64_t seed : {1, 2}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    Recording rec = Simulate(sc).recording;
    const CalibrationResult offline = Calibrate(rec);
    const OnlineEstimate right =
        RunOnline(rec, OnlineParams{}, offline.j1_S1, offline.j2_S2).estimates.back();
    EXPECT_TRUE(right.ready) << "seed " << seed;
    EXPECT_FALSE(right.sensors_exchanged) << "seed " << seed;
    std::swap(rec.w_S1, rec.w_S2);
    std::swap(rec.q_E1S1, rec.q_E2S2);
    const OnlineRun run = RunOnline(rec, OnlineParams{}, offline.j2_S2, offline.j1_S1);
    size_t ready = 0;
    for (const OnlineEstimate& e : run.estimates) ready += e.ready;
    EXPECT_EQ(ready, 0u) << "seed " << seed;
    EXPECT_TRUE(run.estimates.back().sensors_exchanged) << "seed " << seed;
  }
}

// the reference angles' other mistakes, as offline (ScreeningTest.ReferenceAnglesInRadiansAreNamed,
// ScreeningTest.ReferenceFarFromTheAnglesIsRefused): in radians, or 0.5 s ahead of the IMUs (an
// optical system's clock). Before, the online estimate was ready with every angle off by the
// zero point's error; now no window is ready, and the reason names the mistake.
TEST(OnlineTest, ReferenceMistakesAreNotReady) {
  const Recording rec = Simulate(DefaultScenario()).recording;
  const CalibrationResult offline = Calibrate(rec);
  Recording radians = rec, ahead = rec;
  for (size_t k = 0; k < rec.size(); ++k) {
    radians.ref_fe_deg[k] *= kDegToRad;
    radians.ref_carrying_deg[k] *= kDegToRad;
    radians.ref_ps_deg[k] *= kDegToRad;
  }
  const size_t shift = std::lround(0.5 * rec.rate_hz());
  for (size_t k = 0; k < rec.size(); ++k) {
    const size_t j = std::min(rec.size() - 1, k + shift);
    ahead.ref_fe_deg[k] = rec.ref_fe_deg[j];
    ahead.ref_carrying_deg[k] = rec.ref_carrying_deg[j];
    ahead.ref_ps_deg[k] = rec.ref_ps_deg[j];
  }
  const OnlineRun right = RunOnline(rec, OnlineParams{}, offline.j1_S1, offline.j2_S2);
  EXPECT_TRUE(right.estimates.back().ready);
  EXPECT_FALSE(right.estimates.back().reference_mistake);
  EXPECT_EQ(right.reference_reason, "");
  const struct {
    const Recording* rec;
    const char* reason;
  } cases[] = {{&radians, "look like radians"}, {&ahead, "0.50 s earlier"}};
  for (const auto& c : cases) {
    const OnlineRun run = RunOnline(*c.rec, OnlineParams{}, offline.j1_S1, offline.j2_S2);
    size_t ready = 0;
    for (const OnlineEstimate& e : run.estimates) ready += e.ready;
    EXPECT_EQ(ready, 0u) << c.reason;
    EXPECT_TRUE(run.estimates.back().reference_mistake) << c.reason;
    EXPECT_FALSE(run.estimates.back().sensors_exchanged) << c.reason;
    EXPECT_NE(run.reference_reason.find(c.reason), std::string::npos) << run.reference_reason;
  }
}

// the offline verdict's axis spread on each window: rigid mounts are ready with a spread of a few
// tenths of a degree; a loose mount (2 deg RMS, seed 2: its windows pass the other checks) is not
// ready where its axes spread beyond a limit of 3 deg, and no ready estimate has a spread above it
TEST(OnlineTest, AxisSpreadIsPartOfTheVerdict) {
  constexpr double kLimitDeg = 3.0;  // (the default is 5: this loose mount's windows spread 3 to 5)
  auto run = [](double loose_deg) {
    Scenario sc = DefaultScenario();
    sc.seed = 2;
    sc.motion.kind = "random";
    sc.motion.duration_s = 30;
    sc.heading.preset = "";
    sc.mounting.s2.loose_deg = loose_deg;
    const Simulation sim = Simulate(sc);
    OnlineParams params;
    params.calibration.max_axis_spread_deg = kLimitDeg;
    return RunOnline(sim.recording, params, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
  };
  const OnlineRun rigid = run(0);
  EXPECT_TRUE(rigid.estimates.back().ready);
  EXPECT_LT(rigid.estimates.back().axis_spread.max_deg(), 1.0);
  const OnlineRun loose = run(2);
  const double limit = kLimitDeg;
  int refused_by_spread = 0;
  for (const OnlineEstimate& e : loose.estimates) {
    if (e.ready) {
      EXPECT_LE(e.axis_spread.max_deg(), limit);
    }
    if (e.updated && !e.identifiable && e.axis_spread.max_deg() > limit) ++refused_by_spread;
  }
  EXPECT_GT(refused_by_spread, 0);
  EXPECT_FALSE(loose.estimates.back().ready);
}

// A sample the offline reader would refuse is refused per sample, naming it, and leaves the
// calibrator as it was (before: one NaN gyro sample made fe_deg NaN for the rest of the stream
// while ready was true; non-unit quaternions and time going back were taken silently)
TEST(OnlineTest, BadSamplesAreRefusedAndLeaveNoTrace) {
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& rec = sim.recording;
  auto sample = [&](size_t k) {
    OnlineSample s;
    s.t_s = rec.t_s[k];
    s.w_S1 = rec.w_S1[k];
    s.w_S2 = rec.w_S2[k];
    s.q_E1S1 = rec.q_E1S1[k];
    s.q_E2S2 = rec.q_E2S2[k];
    return s;
  };
  OnlineCalibrator clean, dirty;
  const size_t bad_at = rec.size() / 2;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, std::function<void(OnlineSample*)>>> faults = {
      {"gyr1 [rad/s] is not finite", [&](OnlineSample* s) { s->w_S1.x() = nan; }},
      {"gyr2 [rad/s] is out of range", [](OnlineSample* s) { s->w_S2.y() = 1e308; }},
      {"quat1 is not finite", [&](OnlineSample* s) { s->q_E1S1.w() = nan; }},
      {"quat2 is not a unit quaternion", [](OnlineSample* s) { s->q_E2S2.coeffs() *= 0.5; }},
      {"t must increase", [](OnlineSample* s) { s->t_s -= 1.0; }},
      {"t is not finite", [](OnlineSample* s) { s->t_s = INFINITY; }},
  };
  OnlineEstimate last_clean, last_dirty;
  for (size_t k = 0; k < rec.size(); ++k) {
    last_clean = clean.Push(sample(k));
    if (k == bad_at) {
      for (const auto& [message, fault] : faults) {
        OnlineSample s = sample(k + 1);
        fault(&s);
        try {
          dirty.Push(s);
          ADD_FAILURE() << "accepted: " << message;
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
          EXPECT_NE(std::string(e.what()).find("online sample " + std::to_string(k)),
                    std::string::npos)
              << e.what();
        }
      }
    }
    last_dirty = dirty.Push(sample(k));
    if (last_dirty.ready) {
      ASSERT_TRUE(std::isfinite(last_dirty.fe_deg)) << k;
    }
  }
  // the refused samples left nothing: the same estimate as the clean stream's, bit for bit
  EXPECT_TRUE(last_dirty.ready);
  EXPECT_EQ(last_dirty.fe_deg, last_clean.fe_deg);
  EXPECT_EQ(last_dirty.j1_S1, last_clean.j1_S1);
}

// a bad option is named when the calibrator is made, not at its first refit mid-stream
TEST(OnlineTest, BadOptionsAreNamedAtConstruction) {
  auto message = [](auto change) {
    OnlineParams p;
    change(p);
    try {
      OnlineCalibrator calibrator(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message([](OnlineParams& p) { p.window_s = 0; }).rfind("online.window_s", 0), 0u);
  EXPECT_EQ(message([](OnlineParams& p) {
              p.calibration.max_starts = 0;
            }).rfind("calibration.max_starts", 0),
            0u);
}

TEST(OnlineTest, ResetEqualsAFreshInstance) {
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& r = sim.recording;
  OnlineCalibrator used, fresh;
  for (size_t k = 0; k < r.size(); ++k)
    used.Push({r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]});
  used.Reset();
  EXPECT_EQ(used.buffered(), 0u);
  EXPECT_EQ(used.updates(), 0);
  for (size_t k = 0; k < r.size(); ++k) {
    const OnlineSample s{r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]};
    const OnlineEstimate a = used.Push(s), b = fresh.Push(s);
    ASSERT_EQ(a.ready, b.ready) << k;
    ASSERT_EQ(a.identifiable, b.identifiable) << k;
    ASSERT_EQ(a.fe_deg, b.fe_deg) << k;
    ASSERT_EQ(a.j1_S1, b.j1_S1) << k;
  }
}

TEST(OnlineTest, BufferHoldsExactlyTheLastWindow) {
  // the buffer holds the samples no older than window_s before the newest, counted here from
  // the time stamps independently of the ring buffer
  OnlineParams p;
  p.window_s = 2.0;
  p.max_rate_hz = 100;
  OnlineCalibrator cal(p);
  const Simulation sim = Simulate(DefaultScenario());
  const Recording& r = sim.recording;
  for (size_t k = 0; k < r.size(); ++k) {
    cal.Push({r.t_s[k], r.w_S1[k], r.w_S2[k], r.q_E1S1[k], r.q_E2S2[k]});
    size_t expected = 0;
    for (size_t i = 0; i <= k; ++i)
      if (r.t_s[k] - r.t_s[i] <= p.window_s) ++expected;
    ASSERT_EQ(cal.buffered(),
              std::min(expected, static_cast<size_t>(p.window_s * p.max_rate_hz) + 1))
        << "sample " << k;
  }
  EXPECT_GT(cal.updates(), 0);
}

TEST(OnlineTest, FusesRawSamples) {
  // raw gyro and accelerometer in, no quaternions: the calibrator's own 6D filters
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  sc.motion.duration_s = 30;
  const Simulation sim = Simulate(sc);
  Recording raw = sim.recording;
  raw.q_E1S1.clear();
  raw.q_E2S2.clear();
  OnlineParams p;
  EXPECT_THROW(RunOnline(raw, p, sim.truth.j1_S1, sim.truth.j2_S2), InputError);
  p.orientation_source = fusion::Source::k6D;
  EXPECT_THROW(OnlineCalibrator{p}, std::invalid_argument);  // no sample time
  p.sample_time_s = 1.0 / sc.motion.rate_hz;
  const OnlineRun run = RunOnline(raw, p, sim.truth.j1_S1, sim.truth.j2_S2, 3.0);
  EXPECT_FALSE(std::isnan(run.convergence_s));
  const OnlineEstimate& last = run.estimates.back();
  ASSERT_TRUE(last.ready);
  EXPECT_LT(AngleBetweenAxes(last.j1_S1, sim.truth.j1_S1, true) * kRadToDeg, 3.0);
  EXPECT_LT(AngleBetweenAxes(last.j2_S2, sim.truth.j2_S2, true) * kRadToDeg, 3.0);
}

}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {

// PipelineParams' own fields are validated before any work, each bad value named; the members'
// own Validate too. flexible_window_s = 0 made FlexibleStarts loop for ever under pwl and spline,
// tracking.step_s = 0 TrackHeading.
TEST(PipelineParamsTest, DefaultIsValidAndEachBadValueIsNamed) {
  EXPECT_NO_THROW(PipelineParams{}.Validate());
  const Recording rec = Simulate(DefaultScenario()).recording;
  auto message = [&](auto change) {
    PipelineParams p;
    change(p);
    try {
      RunPipeline(rec, p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::pair<std::string, std::string> cases[] = {
      {"pipeline.flexible_window_s", message([](PipelineParams& p) {
         p.heading_model = HeadingModel::kPwl;
         p.flexible_window_s = 0;
       })},
      {"pipeline.smoother_axes_rounds",
       message([](PipelineParams& p) { p.smoother_axes_rounds = 0; })},
      {"pipeline.smoother_window_s", message([](PipelineParams& p) { p.smoother_window_s = -8; })},
      {"pipeline.smoother_start_windows",
       message([](PipelineParams& p) { p.smoother_start_windows = -1; })},
      {"pipeline.smoother_window_heading_grid",
       message([](PipelineParams& p) { p.smoother_window_heading_grid = 0; })},
      {"pipeline.pwl_knot_spacing_s",
       message([](PipelineParams& p) { p.pwl_knot_spacing_s = std::nan(""); })},
      {"pipeline.spline_knot_spacing_s",
       message([](PipelineParams& p) { p.spline_knot_spacing_s = 0; })},
      {"pipeline.strong_evidence_bic",
       message([](PipelineParams& p) { p.strong_evidence_bic = -1; })},
      {"pipeline.min_mean_jn2", message([](PipelineParams& p) { p.min_mean_jn2 = 2; })},
      {"calibration.max_starts", message([](PipelineParams& p) { p.calibration.max_starts = 0; })},
      {"heading smoother: block_s", message([](PipelineParams& p) { p.smoother.block_s = 0; })},
      // (tracking.step_s = 0 made TrackHeading loop for ever too)
      {"tracking.step_s", message([](PipelineParams& p) { p.tracking.step_s = 0; })},
      {"flexible.smoothness", message([](PipelineParams& p) { p.flexible.smoothness = -1; })},
  };
  for (const auto& [field, what] : cases) EXPECT_EQ(what.rfind(field, 0), 0u) << what;
}

// when a flexible model wins, the result's a, b describe it (its least-squares line), not the
// seed's line that preceded it; its singular values and rates are its own (DiagnoseTrack)
TEST(PipelineResultTest, FlexibleWinnerHasItsOwnSummaryLine) {
  Scenario sc = DefaultScenario();
  sc.motion.speed = "slow";
  sc.heading.preset.clear();
  sc.heading.s2.kind = "sinusoid";
  sc.heading.s2.amplitude_deg = 80;
  sc.heading.s2.period_s = 20;
  const Simulation sim = Simulate(sc);
  PipelineParams p;
  p.heading_model = HeadingModel::kPwl;
  p.gyro_heading = GyroHeading::kOff;  // the heading model's own delta(t)
  const PipelineResult r = RunPipeline(sim.recording, p);
  ASSERT_EQ(r.heading_model, "pwl");
  const ConstraintData d = PrepareConstraintData(sim.recording);
  double st = 0, sd = 0, stt = 0, std_ = 0;
  const size_t n = d.size();
  for (size_t k = 0; k < n; ++k) {
    st += d.t_rel_s[k];
    sd += r.heading.delta_rad[k];
    stt += d.t_rel_s[k] * d.t_rel_s[k];
    std_ += d.t_rel_s[k] * r.heading.delta_rad[k];
  }
  const double a = (n * std_ - st * sd) / (n * stt - st * st);
  EXPECT_NEAR(r.calibration.a_rad_s, a, 1e-9);
  EXPECT_NEAR(WrapPi(r.calibration.b_rad - (sd - a * st) / n), 0.0, 1e-9);
  // the seed's line of the same recording is a different line
  PipelineParams lin;
  lin.heading_model = HeadingModel::kLinear;
  lin.gyro_heading = GyroHeading::kOff;
  EXPECT_GT(std::abs(RunPipeline(sim.recording, lin).calibration.a_rad_s - a), 1e-3);
}

}  // namespace
}  // namespace elbowcal
