#include "estimator/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "common/rotation.h"
#include "common/stats.h"
#include "runner/metrics.h"
#include "runner/trial.h"
#include "sim/scenario.h"
#include "test_scenarios.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// The angles' stated uncertainty against their true error (the truth's FE and PS), on fixed
// mounts, a loose mount (5 deg, slow) and a soft one (3 deg at up to 10 Hz): the error's std is
// of the uncertainty's size (measured ratios 0.7 to 1.9), while the axes' jackknife alone states
// a tenth to a quarter of it.
TEST(PipelineTest, TheAnglesStatedUncertaintyIsOfTheErrorsSize) {
  struct Case {
    const char* name;
    double loose_deg, bandwidth_hz, duration_s, rate_hz;
  };
  for (const Case& c :
       {Case{"fixed", 0, 1, 30, 100}, Case{"loose", 5, 1, 60, 40}, Case{"soft", 3, 10, 60, 40}}) {
    for (uint64_t seed = 2; seed <= 4; ++seed) {
      Scenario sc = DefaultScenario();
      sc.seed = seed;
      sc.motion.kind = MotionKind::kRandom;
      sc.motion.duration_s = c.duration_s;
      sc.motion.rate_hz = c.rate_hz;
      sc.mounting.s1.loose_deg = c.loose_deg;
      sc.mounting.s1.loose_bandwidth_hz = c.bandwidth_hz;
      const TrialOutput t = RunTrial(sc);
      ASSERT_TRUE(t.result.calibration.usable()) << c.name << " " << seed;
      const double fe = t.metrics.fe_std_deg, ps = t.metrics.ps_std_deg;
      const auto& u = t.result.angle_uncertainty;
      EXPECT_GT(fe / u.fe_deg, 0.5) << c.name << " seed " << seed;
      EXPECT_LT(fe / u.fe_deg, 2.5) << c.name << " seed " << seed;
      EXPECT_GT(ps / u.ps_deg, 0.5) << c.name << " seed " << seed;
      EXPECT_LT(ps / u.ps_deg, 2.5) << c.name << " seed " << seed;
      EXPECT_LT(t.result.angle_se.fe_deg, u.fe_deg);
    }
  }
}

// A loss scale far below the residuals' noise made every sample an outlier (Cauchy at 1e-6 rad/s:
// axes 4.5 to 12 deg off on seeds 1, 2, 4); the scale is floored at 3x the gyro noise floor the
// data show (measured: about 8e-3 rad/s here, axes within 0.8 deg)
TEST(RobustLossTest, ATinyScaleIsFlooredAtTheNoise) {
  constexpr double kAxisTolDeg = 1.0;
  for (uint64_t seed : {1, 2, 4}) {
    Scenario sc = DefaultScenario();
    sc.seed = seed;
    SetLoss(sc.estimator, LossKind::kCauchy);
    SetLossScale(sc.estimator, 1e-6);
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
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
    sc.estimator.screening.despike =
        false;  // the default Hampel filter would remove these spikes itself
    sc.estimator.heading_model =
        HeadingModel::kLinear;  // the robust loss is the seed's calibration's
    // the loss alone: the default gyro low-pass smears the spikes that the loss is to handle
    // (with it, all five answer, axes 0.5 to 3.8 deg off within 2.4x of their stated spread)
    sc.estimator.gyro_lowpass = GyroLowpass::kOff;
    const TrialOutput plain = RunTrial(sc);
    SetLoss(sc.estimator, LossKind::kCauchy);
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

// PipelineParams' own fields are validated before any work, each bad value named; the members'
// own Validate too. flexible_window_s = 0 made FlexibleStarts loop for ever under pwl and spline,
// tracking.step_s = 0 TrackHeading.
// The options as text have the typed options' defaults: the CLI without flags, a scenario
// without an estimator section and Python without keywords run the defaults of PipelineParams.
// Fused orientations: the accelerometer time constant whose answer keeps the carrying angle the
// most constant (the smallest stated uncertainty) is chosen. On the soft pad fitted to the real
// foam (scenarios/soft_pad.yaml, fused 6d) that lowers the true angle error on the seeds where
// another time constant is chosen and leaves it otherwise, and the rigid default is no worse.
TEST(PipelineTest, TheFusionTimeConstantIsChosenFromTheData) {
  int chosen_elsewhere = 0;
  for (const char* file : {"scenarios/soft_pad.yaml", "scenarios/default.yaml"}) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/" + file);
      sc.seed = seed;
      sc.motion.duration_s = 30;
      sc.sensors.orientation.source = OrientationSource::kFusion6d;
      const Simulation sim = Simulate(sc);
      PipelineParams choosing;
      choosing.orientation_source = fusion::Source::k6D;  // from the simulated raw signals
      PipelineParams given = choosing;
      given.fusion_tau_acc_choices_s.clear();
      const PipelineResult a = RunPipeline(sim.recording, given);
      const PipelineResult b = RunPipeline(sim.recording, choosing);
      ASSERT_TRUE(a.calibration.usable()) << file << " seed " << seed << ": " << Why(a);
      ASSERT_TRUE(b.calibration.usable()) << file << " seed " << seed << ": " << Why(b);
      EXPECT_EQ(a.fusion_tau_acc_s, given.fusion.tau_acc_s);
      const TrialMetrics ma = ComputeMetrics(sim.truth, a), mb = ComputeMetrics(sim.truth, b);
      const double err_a = std::max(ma.fe_std_deg, ma.ps_std_deg);
      const double err_b = std::max(mb.fe_std_deg, mb.ps_std_deg);
      if (b.fusion_tau_acc_s == given.fusion.tau_acc_s) {
        EXPECT_EQ(err_b, err_a) << file << " seed " << seed;
        continue;
      }
      ++chosen_elsewhere;
      // its stated uncertainty a tenth below the given one's, its true error not above it
      // (beyond the 0.15 deg a rigid mount's answers scatter by)
      EXPECT_LT(std::max(b.angle_uncertainty.fe_deg, b.angle_uncertainty.ps_deg),
                0.9 * std::max(a.angle_uncertainty.fe_deg, a.angle_uncertainty.ps_deg));
      EXPECT_LE(err_b, err_a + 0.15)
          << file << " seed " << seed << ": tau " << b.fusion_tau_acc_s << " s";
    }
  }
  EXPECT_GE(chosen_elsewhere, 1);
}

TEST(PipelineTest, TheFusionTimeConstantIsNotChosenWhereTheFusionRestarts) {
  // sweeps/gaps.yaml's 2 s gaps, on the seeds whose answers had chosen another time constant
  // (two of the three with their FE error std up by 0.2 and 1.0 deg): the fusion restarts after
  // each gap, and the restarts' settling favoured the shortest
  for (uint64_t seed : {1, 3, 4}) {
    Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
    sc.seed = seed;
    sc.motion.kind = MotionKind::kRandom;
    sc.motion.duration_s = 60;
    sc.motion.rate_hz = 100;
    sc.sensors.orientation.source = OrientationSource::kFusion6d;
    sc.sensors.artifacts.gaps_per_s = 0.1;
    sc.sensors.artifacts.gap_s = 2;
    const Simulation sim = Simulate(sc);
    int long_gaps = 0;
    for (const TimeGap& g : sim.recording.TimeGaps()) long_gaps += g.is_long();
    ASSERT_GE(long_gaps, 1) << "seed " << seed;
    PipelineParams params;
    params.orientation_source = fusion::Source::k6D;
    const PipelineResult r = RunPipeline(sim.recording, params);
    ASSERT_TRUE(r.calibration.usable()) << "seed " << seed << ": " << Why(r);
    EXPECT_EQ(r.fusion_tau_acc_s, params.fusion.tau_acc_s) << "seed " << seed;
  }
}

TEST(PipelineParamsTest, TheDefaultScenarioFileSpellsOutTheDefaults) {
  const PipelineParams d;
  const Scenario file = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/default.yaml");
  for (const PipelineParams& p : {DefaultScenario().estimator, file.estimator}) {
    EXPECT_EQ(p.calibration.solver, d.calibration.solver);
    EXPECT_EQ(p.tracking.window_s, d.tracking.window_s);
    EXPECT_EQ(p.tracking.step_s, d.tracking.step_s);
    EXPECT_EQ(p.use_reference, d.use_reference);
    EXPECT_TRUE(std::isnan(p.zero_at_s) && std::isnan(d.zero_at_s));
    EXPECT_EQ(p.heading_model, d.heading_model);
    EXPECT_EQ(p.gyro_heading, d.gyro_heading);
    EXPECT_EQ(p.gyro_lowpass, d.gyro_lowpass);
    EXPECT_EQ(p.joint, d.joint);
    EXPECT_EQ(p.calibration.loss, d.calibration.loss);
    EXPECT_EQ(p.tracking.loss, d.tracking.loss);
    EXPECT_EQ(p.calibration.loss_scale_rad_s, d.calibration.loss_scale_rad_s);
    EXPECT_EQ(p.tracking.loss_scale_rad_s, d.tracking.loss_scale_rad_s);
    EXPECT_EQ(p.pwl_knot_spacing_s, d.pwl_knot_spacing_s);
    EXPECT_EQ(p.spline_knot_spacing_s, d.spline_knot_spacing_s);
    EXPECT_EQ(p.calibration.min_abs_carrying_deg, d.calibration.min_abs_carrying_deg);
    EXPECT_EQ(p.calibration.max_abs_carrying_deg, d.calibration.max_abs_carrying_deg);
    EXPECT_EQ(p.calibration.max_axis_spread_deg, d.calibration.max_axis_spread_deg);
    EXPECT_EQ(p.screening.despike, d.screening.despike);
    EXPECT_EQ(p.orientation_source, d.orientation_source);
  }
}

TEST(PipelineParamsTest, TheFrontEndsOneOptionSetsBothFields) {
  PipelineParams p;
  SetLoss(p, LossKind::kHuber);
  SetLossScale(p, 0.3);
  SetKnotSpacing(p, 1.5);
  EXPECT_EQ(p.calibration.loss, LossKind::kHuber);
  EXPECT_EQ(p.tracking.loss, LossKind::kHuber);
  EXPECT_EQ(p.calibration.loss_scale_rad_s, 0.3);
  EXPECT_EQ(p.tracking.loss_scale_rad_s, 0.3);
  EXPECT_EQ(p.pwl_knot_spacing_s, 1.5);
  EXPECT_EQ(p.spline_knot_spacing_s, 1.5);
  // and a scenario's keys as the CLI's flags
  const Scenario sc = ScenarioFromYaml(
      YAML::Load("estimator: {loss: cauchy, loss_scale_rad_s: 0.2, gyro_lowpass: 3, fusion: 6d}"),
      "<test>");
  EXPECT_EQ(sc.estimator.tracking.loss, LossKind::kCauchy);
  EXPECT_EQ(sc.estimator.tracking.loss_scale_rad_s, 0.2);
  EXPECT_EQ(sc.estimator.gyro_lowpass, GyroLowpass::kFixed);
  EXPECT_EQ(sc.estimator.gyro_lowpass_hz, 3);
  EXPECT_EQ(sc.estimator.orientation_source, fusion::Source::k6D);
}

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
  sc.motion.speed = MotionSpeed::kSlow;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2.kind = HeadingKind::kSinusoid;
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
