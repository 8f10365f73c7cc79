// Heading models beyond the seed's line: the bases, the gradient, the two solvers, and accuracy
// against the truth on disturbances the line cannot follow.
#include "estimator/flexible_heading.h"

#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "common/rotation.h"
#include "estimator/pipeline.h"
#include "runner/trial.h"
#include "test_scenarios.h"

namespace elbowcal {
namespace {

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
    sc.estimator.gyro_heading = GyroHeading::kOff;
    sc.estimator.heading_model = HeadingModel::kSpline;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable());
    axis += std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg);
    delta += t.metrics.delta_rms_deg;
    sc.estimator.heading_model = HeadingModel::kLinear;
    const TrialOutput l = RunTrial(sc);
    axis_linear += std::max(l.metrics.axis1_err_deg, l.metrics.axis2_err_deg);
  }
  EXPECT_LE(axis / n, kAxisTolDeg);
  EXPECT_LE(delta / n, kDeltaRmsTolDeg);
  EXPECT_GT(axis_linear / n, 5 * kAxisTolDeg) << "the seed's line should fail here";
}

TEST(FlexibleHeadingTest, NoWorseThanTheLineOnConstantAndRampOffsets) {
  for (HeadingKind kind : {HeadingKind::kConstant, HeadingKind::kRamp}) {
    double auto_delta = 0, line_delta = 0, auto_axis = 0, line_axis = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      Scenario sc = DefaultScenario();
      sc.seed = seed;
      sc.heading.preset = HeadingPreset::kNone;
      sc.heading.s2 = {.kind = kind, .offset_deg = 30, .rate_deg_s = 5};
      const TrialOutput a = RunTrial(sc);
      sc.estimator.heading_model = HeadingModel::kLinear;
      const TrialOutput l = RunTrial(sc);
      auto_delta += a.metrics.delta_rms_deg;
      line_delta += l.metrics.delta_rms_deg;
      auto_axis += std::max(a.metrics.axis1_err_deg, a.metrics.axis2_err_deg);
      line_axis += std::max(l.metrics.axis1_err_deg, l.metrics.axis2_err_deg);
    }
    // means over the seeds, within 0.1 deg: in a few trials a richer model wins on evidence that
    // is really correlated sensor error (measured: +0.06 deg delta RMS, +0.003 deg axes)
    constexpr double kMarginDeg = 0.1, n = 8;
    EXPECT_LE(auto_delta / n, line_delta / n + kMarginDeg) << HeadingKindName(kind);
    EXPECT_LE(auto_axis / n, line_axis / n + kMarginDeg) << HeadingKindName(kind);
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

}  // namespace
}  // namespace elbowcal

#include "estimator/online.h"

namespace elbowcal {
namespace {}  // namespace
}  // namespace elbowcal

namespace elbowcal {
namespace {}  // namespace
}  // namespace elbowcal
