#include "estimator/gyro_lowpass.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "runner/trial.h"
#include "sim/scenario.h"
#include "test_scenarios.h"
#include "tests/why.h"

namespace elbowcal {
namespace {

// a recording of n samples at rate_hz whose gyros carry f(t) on every axis of both sensors
template <typename F>
Recording GyroSignal(size_t n, double rate_hz, F f) {
  Recording r;
  for (size_t k = 0; k < n; ++k) {
    const double t = k / rate_hz;
    r.t_s.push_back(t);
    r.w_S1.push_back(Eigen::Vector3d::Constant(f(t)));
    r.w_S2.push_back(Eigen::Vector3d::Constant(-f(t)));
  }
  return r;
}

// amplitude of the sinusoid at f_hz in x over the middle half (least squares on sin and cos)
double Amplitude(const Recording& r, double f_hz) {
  double ss = 0, sc = 0, cc = 0, xs = 0, xc = 0;
  for (size_t k = r.size() / 4; k < 3 * r.size() / 4; ++k) {
    const double s = std::sin(2 * M_PI * f_hz * r.t_s[k]), c = std::cos(2 * M_PI * f_hz * r.t_s[k]);
    ss += s * s, sc += s * c, cc += c * c;
    xs += r.w_S1[k].x() * s, xc += r.w_S1[k].x() * c;
  }
  const double det = ss * cc - sc * sc;
  const double a = (xs * cc - xc * sc) / det, b = (xc * ss - xs * sc) / det;
  return std::hypot(a, b);
}

// The zero-phase Butterworth pair: the second-order filter's |H(f)|^2 = 1 / (1 + (f / fc)^4),
// forwards and backwards, is an amplitude gain of 1 / (1 + (f / fc)^4) with no phase at any
// frequency; DC is kept, and each stretch between long gaps is filtered on its own.
TEST(GyroLowpassTest, ZeroPhaseButterworthResponse) {
  constexpr double kRateHz = 100, kCutoffHz = 4;
  constexpr double kTol = 0.01;  // the bilinear transform's warping at these frequencies
  for (double f : {1.0, 4.0, 16.0}) {
    Recording r = GyroSignal(4000, kRateHz, [&](double t) { return std::sin(2 * M_PI * f * t); });
    LowPassGyros(kCutoffHz, &r);
    const double expected = 1.0 / (1.0 + std::pow(f / kCutoffHz, 4));
    EXPECT_NEAR(Amplitude(r, f), expected, kTol) << f << " Hz";
    // zero phase: the filtered sinusoid is in phase with the input (no cosine component)
    double xc = 0, xs = 0;
    for (size_t k = 1000; k < 3000; ++k) {
      xc += r.w_S1[k].x() * std::cos(2 * M_PI * f * r.t_s[k]);
      xs += r.w_S1[k].x() * std::sin(2 * M_PI * f * r.t_s[k]);
    }
    if (expected > 0.1) {
      EXPECT_LT(std::abs(xc), 1e-3 * std::abs(xs)) << f << " Hz";
    }
    EXPECT_NEAR(r.w_S2[2000].x(), -r.w_S1[2000].x(), 1e-12);  // both sensors, every axis
  }
  Recording dc = GyroSignal(500, kRateHz, [](double) { return 0.7; });
  LowPassGyros(kCutoffHz, &dc);
  for (const Eigen::Vector3d& w : dc.w_S1) EXPECT_NEAR(w.x(), 0.7, 1e-12);
  // a step across a long gap stays a step: the two stretches are filtered apart
  Recording step = GyroSignal(400, kRateHz, [](double t) { return t < 2.0 ? 0.0 : 1.0; });
  for (size_t k = 200; k < step.size(); ++k) step.t_s[k] += 1.0;
  LowPassGyros(kCutoffHz, &step);
  EXPECT_NEAR(step.w_S1[199].x(), 0.0, 1e-12);
  EXPECT_NEAR(step.w_S1[200].x(), 1.0, 1e-12);
  // at or above 0.45 times the rate: unchanged; a bad cut-off is refused
  Recording same = GyroSignal(100, kRateHz, [](double t) { return std::sin(t * 50); });
  const Recording before = same;
  LowPassGyros(45, &same);
  EXPECT_EQ(same.w_S1, before.w_S1);
  EXPECT_THROW(LowPassGyros(0, &same), std::invalid_argument);
  EXPECT_THROW(LowPassGyros(std::nan(""), &same), std::invalid_argument);
  EXPECT_EQ(LowpassCandidatesHz({8, 4, 2}, 10), (std::vector<double>{4, 2}));
}

// A sensor that wobbles on its segment (the simulator's loose mount at 10 Hz, 3 deg RMS, both
// sensors: as the real chain's foam pads, whose fits give carrying angles of 60 to 68 deg):
// with the gyros as recorded every trial is refused for an implausible carrying angle, the
// degenerate answer; the default low-passes the constraint's gyros and answers, the spread
// a stated uncertainty of a few degrees (measured over seeds 2 to 6: FE / PS error std 2.9-4.3 /
// 3.5-6.2 deg, axes 1.9-12.4 deg off with spreads 1.7-2.6 deg, error / spread median 2.7; the
// bias a wobble leaves in every part of the recording alike is what no jackknife sees).
TEST(GyroLowpassTest, WobblingSensorsAreAnsweredWithTheirUncertainty) {
  constexpr double kMaxAngleStdDeg = 7.0, kMaxMedianRatio = 3.5;
  std::vector<double> ratio;
  for (uint64_t seed = 2; seed <= 6; ++seed) {
    Scenario sc = WobblingMounts(seed);
    sc.estimator.gyro_lowpass = GyroLowpass::kOff;
    const TrialOutput off = RunTrial(sc);
    EXPECT_FALSE(off.result.calibration.usable()) << seed;
    EXPECT_EQ(off.result.calibration.refusal, Refusal::kImplausibleCarrying) << seed;
    sc.estimator.gyro_lowpass = GyroLowpass::kAuto;
    const TrialOutput t = RunTrial(sc);
    ASSERT_TRUE(t.result.calibration.usable()) << seed << ": " << Why(t.result);
    EXPECT_GT(t.result.gyro_lowpass_hz, 0) << seed;
    EXPECT_FALSE(t.result.gyro_lowpass_tried.empty()) << seed;
    EXPECT_LT(t.metrics.fe_std_deg, kMaxAngleStdDeg) << seed;
    EXPECT_LT(t.metrics.ps_std_deg, kMaxAngleStdDeg) << seed;
    ratio.push_back(std::max(t.metrics.axis1_err_deg, t.metrics.axis2_err_deg) /
                    t.result.calibration.axis_spread.max_deg());
  }
  std::sort(ratio.begin(), ratio.end());
  EXPECT_LE(ratio[ratio.size() / 2], kMaxMedianRatio);
}

// rigid mounts are not low-passed: their answer is pinned to a few tenths of a degree already
TEST(GyroLowpassTest, RigidMountsKeepTheGyrosAsRecorded) {
  const TrialOutput t = RunTrial(DefaultScenario());
  ASSERT_TRUE(t.result.calibration.usable()) << Why(t.result);
  EXPECT_EQ(t.result.gyro_lowpass_hz, 0.0);
  EXPECT_TRUE(t.result.gyro_lowpass_tried.empty());
}

TEST(GyroLowpassTest, OptionNamesAndValidation) {
  double hz = 0;
  EXPECT_EQ(GyroLowpassFromName("off", &hz), GyroLowpass::kOff);
  EXPECT_EQ(GyroLowpassFromName("auto", &hz), GyroLowpass::kAuto);
  EXPECT_EQ(GyroLowpassFromName("2.5", &hz), GyroLowpass::kFixed);
  EXPECT_EQ(hz, 2.5);
  for (const char* bad : {"", "0", "-1", "nan", "inf", "4Hz", "on"})
    EXPECT_THROW(GyroLowpassFromName(bad, &hz), std::invalid_argument) << bad;
  PipelineParams p;
  p.gyro_lowpass = GyroLowpass::kFixed;
  p.gyro_lowpass_hz = 0;
  EXPECT_THROW(p.Validate(), std::invalid_argument);
  p.gyro_lowpass_hz = 3;
  EXPECT_NO_THROW(p.Validate());
  p.gyro_lowpass_grid_hz = {4, -1};
  EXPECT_THROW(p.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
